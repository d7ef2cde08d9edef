//! The sparse Cholesky factorisation of the reduced normal matrix S and its *selected
//! inverse*.
//!
//! A fill-reducing ordering P (of S's block graph: AMD or nested dissection, whichever
//! needs fewer flops — see [`super::ordering`]) and faer's supernodal factor
//! P S Pᵀ = L Lᵀ; the symbolic analysis is done once per solve, the numeric
//! factorisation every iteration — with independent subtrees of the elimination tree on
//! separate threads ([`super::supernodal`]), faer's own where that plan does not apply.
//!
//! **Selected inversion** (Takahashi's equations, in supernodal form): the entries of
//! Z = S⁻¹ on the pattern of L — which contains the pattern of S — follow from Z L = L⁻ᵀ.
//! For a supernode J with diagonal block L_JJ and below-diagonal rows R (block L_RJ),
//! with L̂ = L_RJ L_JJ⁻¹, processed from the last supernode to the first:
//!
//! ```text
//! Z_RJ = −Z_RR L̂          (rows R of the columns of J)
//! Z_JJ = (L_JJ L_JJᵀ)⁻¹ − L̂ᵀ Z_RJ
//! ```
//!
//! Z_RR lies on the pattern of later supernodes (R is a clique of the filled graph), so
//! every entry needed is already known. Only its lower triangle is gathered: Z_RR L̂ is
//! taken as (tril Z_RR) L̂ + (stril Z_RR)ᵀ L̂. The cost is of the order of the
//! factorisation, instead of n solves for the columns of S⁻¹.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::matmul::triangular::{self, BlockStructure};
use faer::linalg::triangular_inverse::invert_lower_triangular;
use faer::sparse::linalg::cholesky::supernodal::SupernodalLltRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Accum, Conj, Mat, MatMut, MatRef, Side};
use rayon::prelude::*;
use std::cell::RefCell;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::OnceLock;

/// Symbolic analysis of S (pattern fixed for a solve).
pub(crate) struct Factoriser {
    sym: SymbolicSparseColMat<usize>,
    chol: Option<SymbolicCholesky<usize>>,
    /// The tree-parallel numeric factorisation's plan (supernodal structure in postorder).
    plan: Option<super::supernodal::Plan>,
    n: usize,
    /// The values of a factor no longer needed, reused by the next factorisation (a
    /// fresh buffer of hundreds of MB costs its page faults every iteration).
    spare: std::sync::Mutex<Vec<f64>>,
}

/// Numeric values of a factor L.
pub(crate) struct Factor {
    values: Vec<f64>,
}

impl Factoriser {
    /// The symbolic analysis with faer's AMD ordering of the scalar pattern.
    #[cfg(test)]
    pub fn new(n: usize, col_ptr: &[usize], row_idx: &[usize]) -> Result<Self, String> {
        Self::with_blocks(n, col_ptr, row_idx, &[])
    }

    /// The symbolic analysis with the ordering of the *block* graph when `bounds`
    /// (block starts, then n) groups the scalar columns into blocks: each block's columns
    /// stay together, in their order, so that the ordering works on a graph as many times
    /// smaller as the blocks are large and the supernodes follow the blocks.
    pub fn with_blocks(
        n: usize,
        col_ptr: &[usize],
        row_idx: &[usize],
        bounds: &[usize],
    ) -> Result<Self, String> {
        let sym = SymbolicSparseColMat::<usize>::new_checked(
            n,
            n,
            col_ptr.to_vec(),
            None,
            row_idx.to_vec(),
        );
        let chol = if n > 0 {
            let params = CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
                ..Default::default()
            };
            let perm = super::ordering::block_ordering(n, col_ptr, row_idx, bounds);
            let ordering = match &perm {
                Some((fwd, inv)) => {
                    SymmetricOrdering::Custom(faer::perm::PermRef::new_checked(fwd, inv, n))
                }
                None => SymmetricOrdering::Amd,
            };
            Some(
                factorize_symbolic_cholesky(sym.as_ref(), Side::Upper, ordering, params)
                    .map_err(|e| format!("symbolic Cholesky failed: {e:?}"))?,
            )
        } else {
            None
        };
        let plan = chol.as_ref().and_then(|c| {
            let SymbolicCholeskyRaw::Supernodal(sn) = c.raw() else {
                return None;
            };
            let identity: Vec<usize>;
            let inv = match c.perm() {
                Some(p) => p.arrays().1,
                None => {
                    identity = (0..n).collect();
                    &identity
                }
            };
            super::supernodal::Plan::new(sn, col_ptr, row_idx, inv, rayon::current_num_threads())
        });
        Ok(Factoriser {
            sym,
            chol,
            plan,
            n,
            spare: Default::default(),
        })
    }

    /// Numeric factorisation of S (upper-triangular values in the pattern); None if S is
    /// not numerically positive definite.
    pub fn factor(&self, s: &[f64]) -> Option<Factor> {
        let chol = self.chol.as_ref()?;
        let par = faer::get_global_parallelism();
        let mut values = match self.spare.lock() {
            Ok(mut spare) => std::mem::take(&mut *spare),
            Err(_) => Vec::new(),
        };
        let done =
            if let (Some(plan), SymbolicCholeskyRaw::Supernodal(sn)) = (&self.plan, chol.raw()) {
                values.resize(chol.len_val(), 0.0);
                plan.factor(sn, s, &mut values, par)
            } else {
                super::dense::zeroed(&mut values, chol.len_val());
                let mut mem = MemBuffer::try_new(
                    chol.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
                )
                .ok()?;
                chol.factorize_numeric_llt(
                    &mut values,
                    SparseColMatRef::new(self.sym.as_ref(), s),
                    Side::Upper,
                    Default::default(),
                    par,
                    MemStack::new(&mut mem),
                    Default::default(),
                )
                .is_ok()
            };
        (done && !values.par_iter().any(|v| !v.is_finite())).then_some(Factor { values })
    }

    /// Gives back a factor no longer needed: its buffer serves the next factorisation.
    pub fn recycle(&self, f: Factor) {
        if let Ok(mut spare) = self.spare.lock() {
            *spare = f.values;
        }
    }

    /// bᵀ S⁻¹ b for each of the k columns b of `rhs` (column-major, n × k): ‖L⁻¹ P b‖²
    /// from the tree-parallel forward substitution alone, four columns at a time, at
    /// half a solve's reads of the factor; bᵀ x from a whole solve where that plan does
    /// not apply. NaN for a column if the factor is missing or the solve fails.
    pub fn inverse_quadratic_forms(&self, f: &Factor, rhs: &[f64], k: usize) -> Vec<f64> {
        let n = self.n;
        if let (Some(chol), Some(plan)) = (&self.chol, &self.plan) {
            if let SymbolicCholeskyRaw::Supernodal(sn) = chol.raw() {
                let mut out = Vec::with_capacity(k);
                for c0 in (0..k).step_by(4) {
                    let r = (k - c0).min(4);
                    let mut y = side_by_side(chol, rhs, n, c0..c0 + r);
                    let done = match r {
                        1 => plan.forward_columns_in_place::<1>(sn, &f.values, &mut y),
                        2 => plan.forward_columns_in_place::<2>(sn, &f.values, &mut y),
                        3 => plan.forward_columns_in_place::<3>(sn, &f.values, &mut y),
                        _ => plan.forward_columns_in_place::<4>(sn, &f.values, &mut y),
                    };
                    out.extend((0..r).map(|c| match done {
                        true => y.iter().skip(c).step_by(r).map(|v| v * v).sum(),
                        false => f64::NAN,
                    }));
                }
                return out;
            }
        }
        let x = self.solve(f, rhs, k);
        (0..k)
            .map(
                |c| match (rhs.get(c * n..(c + 1) * n), x.get(c * n..(c + 1) * n)) {
                    (Some(b), Some(x)) => b.iter().zip(x).map(|(a, b)| a * b).sum(),
                    _ => f64::NAN,
                },
            )
            .collect()
    }

    /// Solves S X = B for k right-hand sides (column-major n × k).
    pub fn solve(&self, f: &Factor, rhs: &[f64], k: usize) -> Vec<f64> {
        let n = self.n;
        let Some(chol) = &self.chol else {
            return Vec::new();
        };
        if let (true, Some(plan), SymbolicCholeskyRaw::Supernodal(sn)) =
            ((1..=4).contains(&k), &self.plan, chol.raw())
        {
            // Up to four right-hand sides: the tree-parallel substitutions (more take
            // faer's path below).
            let mut y = side_by_side(chol, rhs, n, 0..k);
            let fwd = chol.perm().map(|p| p.arrays().0);
            let at = |i: usize| fwd.map_or(i, |f| f[i]);
            let solved = match k {
                1 => plan.solve_columns_in_place::<1>(sn, &f.values, &mut y),
                2 => plan.solve_columns_in_place::<2>(sn, &f.values, &mut y),
                3 => plan.solve_columns_in_place::<3>(sn, &f.values, &mut y),
                4 => plan.solve_columns_in_place::<4>(sn, &f.values, &mut y),
                _ => false,
            };
            if solved {
                let mut out = vec![0.0; n * k];
                for (e, v) in y.into_iter().enumerate() {
                    out[(e % k) * n + at(e / k)] = v;
                }
                return out;
            }
        }
        let par = faer::get_global_parallelism();
        let mut m = Mat::<f64>::from_fn(n, k, |i, j| rhs[j * n + i]);
        let llt = LltRef::<usize, f64>::new(chol, &f.values);
        if let Ok(mut mem) = MemBuffer::try_new(chol.solve_in_place_scratch::<f64>(k, par)) {
            llt.solve_in_place_with_conj(Conj::No, m.as_mut(), par, MemStack::new(&mut mem));
        } else {
            return vec![f64::NAN; n * k];
        }
        let mut out = vec![0.0; n * k];
        for j in 0..k {
            for i in 0..n {
                out[j * n + i] = m[(i, j)];
            }
        }
        out
    }

    /// The selected inverse of S: Z = S⁻¹ on the pattern of the factor.
    pub fn selected_inverse(&self, f: &Factor) -> Option<SelectedInverse> {
        let chol = self.chol.as_ref()?;
        let SymbolicCholeskyRaw::Supernodal(sn) = chol.raw() else {
            return None;
        };
        let l = SupernodalLltRef::<usize, f64>::new(sn, &f.values);
        let nsup = sn.n_supernodes();
        let n = self.n;
        // Supernode of each (permuted) column.
        let mut sup_of = vec![0usize; n];
        for s in 0..nsup {
            let node = l.supernode(s);
            let k = node.val().ncols();
            sup_of[node.start()..node.start() + k].fill(s);
        }
        // The supernodal elimination tree (parent: the supernode of the first row below
        // the diagonal block). A supernode needs Z only on its ancestors' columns: each
        // is a task started when its parent is done.
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); nsup];
        let mut roots = Vec::new();
        for s in 0..nsup {
            match l.supernode(s).pattern().first() {
                Some(&row) => children[sup_of[row]].push(s),
                None => roots.push(s),
            }
        }
        let tree = Tree {
            l: &l,
            sup_of: &sup_of,
            children: &children,
            z: (0..nsup).map(|_| OnceLock::new()).collect(),
            failed: AtomicBool::new(false),
            par: faer::get_global_parallelism(),
        };
        rayon::scope(|sc| {
            for &r in &roots {
                tree.spawn(sc, r);
            }
        });
        // The threads' scratch is let go (it is as large as the largest Z_RR).
        rayon::broadcast(|_| {
            SCRATCH.with(|cell| {
                if let Ok(mut b) = cell.try_borrow_mut() {
                    *b = Vec::new();
                }
            })
        });
        if tree.failed.load(Ordering::Relaxed) {
            return None;
        }
        let z: Vec<Vec<f64>> = tree
            .z
            .into_iter()
            .map(|c| c.into_inner())
            .collect::<Option<_>>()?;
        let inv = match chol.perm() {
            Some(p) => p.arrays().1.to_vec(),
            None => (0..n).collect(),
        };
        Some(SelectedInverse {
            z,
            sup_of,
            starts: (0..nsup).map(|s| l.supernode(s).start()).collect(),
            ncols: (0..nsup).map(|s| l.supernode(s).val().ncols()).collect(),
            patterns: (0..nsup)
                .map(|s| l.supernode(s).pattern().to_vec())
                .collect(),
            inv,
        })
    }
}

/// The selected inversion's shared state: Z of each supernode once it is done.
struct Tree<'a> {
    l: &'a SupernodalLltRef<'a, usize, f64>,
    sup_of: &'a [usize],
    children: &'a [Vec<usize>],
    z: Vec<OnceLock<Vec<f64>>>,
    failed: AtomicBool,
    /// The dense kernels' parallelism for the large supernodes.
    par: faer::Par,
}

impl<'a> Tree<'a> {
    /// Inverts supernode s, then starts its children.
    fn spawn<'s>(&'s self, sc: &rayon::Scope<'s>, s: usize) {
        sc.spawn(move |sc| {
            if self.failed.load(Ordering::Relaxed) {
                return;
            }
            let node = self.l.supernode(s);
            let (k, r) = (node.val().ncols(), node.pattern().len());
            let par = if (k + r) * k >= BIG_SUPERNODE {
                self.par
            } else {
                faer::Par::Seq
            };
            let done = invert_supernode(self.l, s, self.sup_of, &self.z, par)
                .is_some_and(|v| self.z[s].set(v).is_ok());
            if !done {
                self.failed.store(true, Ordering::Relaxed);
                return;
            }
            for &c in &self.children[s] {
                self.spawn(sc, c);
            }
        });
    }
}

/// Entries of a supernode's storage above which its dense kernels are split.
const BIG_SUPERNODE: usize = 40_000;

/// Z of supernode s's columns (column-major, its rows J then R, as the factor stores
/// them), from its block of L and Z of the later supernodes (`z`, set for all of its
/// ancestors); the dense kernels with `par`.
fn invert_supernode(
    l: &SupernodalLltRef<'_, usize, f64>,
    s: usize,
    sup_of: &[usize],
    z: &[OnceLock<Vec<f64>>],
    par: faer::Par,
) -> Option<Vec<f64>> {
    let node = l.supernode(s);
    let lv = node.val();
    let k = lv.ncols();
    let pattern = node.pattern();
    let r = pattern.len();
    let nrows = k + r;
    let ljj = lv.get(..k, ..k);
    // M = L_JJ⁻¹ (lower) and the diagonal term (L_JJ L_JJᵀ)⁻¹ = Mᵀ M, its lower triangle.
    let mut minv = Mat::<f64>::zeros(k, k);
    invert_lower_triangular(minv.as_mut(), ljj, par);
    let mut zjj = Mat::<f64>::zeros(k, k);
    triangular::matmul(
        zjj.as_mut(),
        BlockStructure::TriangularLower,
        Accum::Replace,
        minv.transpose(),
        BlockStructure::TriangularUpper,
        minv.as_ref(),
        BlockStructure::TriangularLower,
        1.0,
        par,
    );
    // Z_RR and Z_RJ in this thread's scratch (a fresh buffer should a nested job of the
    // dense kernels' hold it): reused from one supernode to the next, so neither zeroed
    // nor faulted in anew; every entry is written before it is read.
    let mut own = Vec::new();
    SCRATCH.with(|cell| {
        let mut held = cell.try_borrow_mut();
        let buf: &mut Vec<f64> = match held.as_mut() {
            Ok(b) => b,
            Err(_) => &mut own,
        };
        if buf.len() < r * (r + k) {
            buf.resize(r * (r + k), 0.0);
        }
        let (zrr_s, rest) = buf.split_at_mut(r * r);
        let zrj_s = &mut rest[..r * k];
        if r > 0 {
            // L̂ = L_RJ L_JJ⁻¹ = L_RJ M, M lower triangular (a triangular product runs at
            // the rate of a matrix product, twice that of the triangular solve it replaces).
            let mut lhat = Mat::<f64>::zeros(r, k);
            triangular::matmul(
                lhat.as_mut(),
                BlockStructure::Rectangular,
                Accum::Replace,
                lv.get(k.., ..),
                BlockStructure::Rectangular,
                minv.as_ref(),
                BlockStructure::TriangularLower,
                1.0,
                par,
            );
            let lhat_t = lhat.transpose();
            gather_zrr(l, pattern, sup_of, z, zrr_s)?;
            let zrr = MatRef::from_column_major_slice(zrr_s, r, r);
            let mut zrj = MatMut::from_column_major_slice_mut(zrj_s, r, k);
            // Z_RJ = −Z_RR L̂ from Z_RR's lower triangle: −(tril Z_RR) L̂ − (stril Z_RR)ᵀ L̂;
            // then Z_JJ −= L̂ᵀ Z_RJ (its lower triangle).
            triangular::matmul(
                zrj.as_mut(),
                BlockStructure::Rectangular,
                Accum::Replace,
                zrr,
                BlockStructure::TriangularLower,
                lhat_t.transpose(),
                BlockStructure::Rectangular,
                -1.0,
                par,
            );
            triangular::matmul(
                zrj.as_mut(),
                BlockStructure::Rectangular,
                Accum::Add,
                zrr.transpose(),
                BlockStructure::StrictTriangularUpper,
                lhat_t.transpose(),
                BlockStructure::Rectangular,
                -1.0,
                par,
            );
            triangular::matmul(
                zjj.as_mut(),
                BlockStructure::TriangularLower,
                Accum::Add,
                lhat_t,
                BlockStructure::Rectangular,
                zrj.as_ref(),
                BlockStructure::Rectangular,
                -1.0,
                par,
            );
        }
        // Column j: Z_JJ (its lower triangle mirrored), then Z_RJ.
        let mut out = Vec::with_capacity(nrows * k);
        for j in 0..k {
            out.extend((0..k).map(|i| if i >= j { zjj[(i, j)] } else { zjj[(j, i)] }));
            out.extend_from_slice(&zrj_s[j * r..(j + 1) * r]);
        }
        Some(out)
    })
}

thread_local! {
    /// The selected inversion's Z_RR and Z_RJ of the supernode a thread is inverting.
    static SCRATCH: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
}

/// The lower triangle of Z_RR (column-major r × r in `zrr`; the upper is left as it was)
/// for the rows R (`pattern`) of a supernode, from the later supernodes' columns of Z,
/// column by column. Rows pattern[b..] of column
/// pattern[b] lie in the columns' supernode s2 (R is a clique of the filled graph); where
/// their storage is in s2 is found once for a run of columns in the same supernode, by
/// one merge with its pattern, and kept as stretches of rows stored one after the other
/// (a separator's rows mostly are): each column is then copied stretch by stretch.
fn gather_zrr(
    l: &SupernodalLltRef<'_, usize, f64>,
    pattern: &[usize],
    sup_of: &[usize],
    z: &[OnceLock<Vec<f64>>],
    zrr: &mut [f64],
) -> Option<()> {
    let r = pattern.len();
    if zrr.len() != r * r {
        return None;
    }
    let (mut run_sup, mut run_start) = (usize::MAX, 0);
    // The run's stretches: (first row of R, from run_start; first storage row in s2's
    // columns; length), in order; `first` is the stretch column b starts in.
    let mut stretches: Vec<(usize, usize, usize)> = Vec::new();
    let mut first = 0;
    for b in 0..r {
        let col = pattern[b];
        let s2 = sup_of[col];
        let node2 = l.supernode(s2);
        let (st2, k2, pat2) = (node2.start(), node2.val().ncols(), node2.pattern());
        if s2 != run_sup {
            (run_sup, run_start, first) = (s2, b, 0);
            stretches.clear();
            let mut p2 = 0;
            for (q, &row) in pattern[b..].iter().enumerate() {
                let at = if row < st2 + k2 {
                    row - st2
                } else {
                    p2 += pat2[p2..].partition_point(|&x| x < row);
                    if pat2.get(p2) != Some(&row) {
                        return None;
                    }
                    k2 + p2
                };
                match stretches.last_mut() {
                    Some((q0, a0, n)) if *q0 + *n == q && *a0 + *n == at => *n += 1,
                    _ => stretches.push((q, at, 1)),
                }
            }
        }
        let z2 = &z[s2].get()?[(col - st2) * (k2 + pat2.len())..];
        let zcol = &mut zrr[b * r..(b + 1) * r];
        // Rows pattern[b..] are the run's from q = b − run_start on.
        let q = b - run_start;
        while stretches.get(first).is_some_and(|&(q0, _, n)| q0 + n <= q) {
            first += 1;
        }
        for &(q0, a0, n) in stretches.get(first..)? {
            let skip = q.saturating_sub(q0);
            let (dst, src) = (b + q0 + skip - q, a0 + skip);
            let len = n - skip;
            zcol.get_mut(dst..dst + len)?
                .copy_from_slice(z2.get(src..src + len)?);
        }
    }
    Some(())
}

/// Columns `cols` of `rhs` (column-major, n rows each) in the factor's order, row i of the
/// columns side by side, as the tree-parallel substitutions take them.
fn side_by_side(
    chol: &SymbolicCholesky<usize>,
    rhs: &[f64],
    n: usize,
    cols: std::ops::Range<usize>,
) -> Vec<f64> {
    let fwd = chol.perm().map(|p| p.arrays().0);
    let r = cols.len();
    (0..n * r)
        .map(|e| rhs[(cols.start + e % r) * n + fwd.map_or(e / r, |f| f[e / r])])
        .collect()
}

/// Entries of S⁻¹ on the pattern of the factor.
pub(crate) struct SelectedInverse {
    /// Z of each supernode's columns, stored as the factor stores them.
    z: Vec<Vec<f64>>,
    sup_of: Vec<usize>,
    starts: Vec<usize>,
    ncols: Vec<usize>,
    patterns: Vec<Vec<usize>>,
    /// Permuted index of each original index.
    inv: Vec<usize>,
}

impl SelectedInverse {
    /// (S⁻¹)_ij for original indices i, j, if on the factor's pattern.
    pub fn get(&self, i: usize, j: usize) -> Option<f64> {
        let (pi, pj) = (self.inv[i], self.inv[j]);
        let (row, col) = if pi >= pj { (pi, pj) } else { (pj, pi) };
        let s = self.sup_of[col];
        let (st, k) = (self.starts[s], self.ncols[s]);
        let pat = &self.patterns[s];
        let nrows = k + pat.len();
        let z = &self.z[s][(col - st) * nrows..];
        if row < st + k {
            return Some(z[row - st]);
        }
        pat.binary_search(&row).ok().map(|p| z[k + p])
    }

    /// [`Self::get`] for every (original) row of `rows`, increasing, in column j, into
    /// `out`; false if one is off the factor's pattern. Rows that follow each other in
    /// both orders (a block's components) and lie on one side of the diagonal are read as
    /// a run, with one search where each entry would take one.
    pub fn get_rows(&self, rows: &[usize], j: usize, out: &mut [f64]) -> bool {
        if rows.len() != out.len() {
            return false;
        }
        let Some(&pj) = self.inv.get(j) else {
            return false;
        };
        let mut t = 0;
        while t < rows.len() {
            let Some(&pi) = self.inv.get(rows[t]) else {
                return false;
            };
            let below = pi >= pj;
            let mut len = 1;
            while t + len < rows.len()
                && rows[t + len] == rows[t] + len
                && self.inv.get(rows[t + len]) == Some(&(pi + len))
                && (pi + len >= pj) == below
            {
                len += 1;
            }
            let run = &mut out[t..t + len];
            let ok = if below {
                self.column_run(pj, pi, run)
            } else {
                self.row_run(pj, pi, run)
            };
            if !ok {
                return false;
            }
            t += len;
        }
        true
    }

    /// Z(row0 + r, col) for r < out.len() (permuted indices, rows ≥ col): entries of one
    /// column, the pattern searched once and then followed.
    fn column_run(&self, col: usize, row0: usize, out: &mut [f64]) -> bool {
        let s = self.sup_of[col];
        let (st, k, pat) = (self.starts[s], self.ncols[s], &self.patterns[s]);
        let nrows = k + pat.len();
        let Some(z) = self.z[s].get((col - st) * nrows..(col - st + 1) * nrows) else {
            return false;
        };
        let mut next = 0;
        for (r, o) in out.iter_mut().enumerate() {
            let row = row0 + r;
            let at = if row < st + k {
                row - st
            } else {
                let pos = if pat.get(next) == Some(&row) {
                    next
                } else {
                    match pat.binary_search(&row) {
                        Ok(pos) => pos,
                        Err(_) => return false,
                    }
                };
                next = pos + 1;
                k + pos
            };
            match z.get(at) {
                Some(&v) => *o = v,
                None => return false,
            }
        }
        true
    }

    /// Z(row, col0 + r) for r < out.len() (permuted indices, columns < row): one entry in
    /// each column, the row's place searched once per supernode.
    fn row_run(&self, row: usize, col0: usize, out: &mut [f64]) -> bool {
        let mut place: Option<(usize, usize)> = None;
        for (r, o) in out.iter_mut().enumerate() {
            let col = col0 + r;
            let s = self.sup_of[col];
            let (st, k, pat) = (self.starts[s], self.ncols[s], &self.patterns[s]);
            let at = match place {
                Some((ps, at)) if ps == s => at,
                _ => {
                    let at = if row < st + k {
                        row - st
                    } else {
                        match pat.binary_search(&row) {
                            Ok(pos) => k + pos,
                            Err(_) => return false,
                        }
                    };
                    place = Some((s, at));
                    at
                }
            };
            match self.z[s].get((col - st) * (k + pat.len()) + at) {
                Some(&v) => *o = v,
                None => return false,
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    /// A sparse SPD matrix: a 2-D grid Laplacian plus a diagonal shift and a few long links.
    fn grid(nx: usize, ny: usize) -> (usize, Vec<usize>, Vec<usize>, Vec<f64>, DMatrix<f64>) {
        let n = nx * ny;
        let mut dense = DMatrix::<f64>::zeros(n, n);
        let id = |x: usize, y: usize| y * nx + x;
        for y in 0..ny {
            for x in 0..nx {
                let i = id(x, y);
                dense[(i, i)] += 4.5 + 0.01 * i as f64;
                let mut link = |j: usize, w: f64| {
                    dense[(i, j)] -= w;
                    dense[(j, i)] -= w;
                };
                if x + 1 < nx {
                    link(id(x + 1, y), 1.0);
                }
                if y + 1 < ny {
                    link(id(x, y + 1), 0.9);
                }
            }
        }
        // A long-range coupling (like a shared calibration parameter).
        for i in (0..n).step_by(7).skip(1) {
            dense[(0, i)] -= 0.05;
            dense[(i, 0)] -= 0.05;
            dense[(0, 0)] += 0.05;
            dense[(i, i)] += 0.05;
        }
        let mut col_ptr = vec![0];
        let mut row_idx = vec![];
        let mut vals = vec![];
        for j in 0..n {
            for i in 0..=j {
                if dense[(i, j)] != 0.0 {
                    row_idx.push(i);
                    vals.push(dense[(i, j)]);
                }
            }
            col_ptr.push(row_idx.len());
        }
        (n, col_ptr, row_idx, vals, dense)
    }

    #[test]
    fn selected_inverse_equals_the_dense_inverse_on_the_pattern() {
        let (n, col_ptr, row_idx, vals, dense) = grid(9, 7);
        let fac = Factoriser::new(n, &col_ptr, &row_idx).unwrap();
        let f = fac.factor(&vals).unwrap();
        let z = fac.selected_inverse(&f).unwrap();
        let inv = dense.try_inverse().unwrap();
        let mut checked = 0;
        for j in 0..n {
            for &i in &row_idx[col_ptr[j]..col_ptr[j + 1]] {
                let got = z
                    .get(i, j)
                    .expect("every entry of S's pattern is on the factor's");
                assert!(
                    (got - inv[(i, j)]).abs() < 1e-13,
                    "({i},{j}) {got} vs {}",
                    inv[(i, j)]
                );
                assert_eq!(z.get(j, i), Some(got));
                checked += 1;
            }
            // A column's rows read as runs give the same entries.
            let rows = &row_idx[col_ptr[j]..col_ptr[j + 1]];
            let mut col = vec![0.0; rows.len()];
            assert!(z.get_rows(rows, j, &mut col));
            let one_by_one: Vec<f64> = rows.iter().map(|&i| z.get(i, j).unwrap()).collect();
            assert_eq!(col, one_by_one);
        }
        assert!(checked > 100);
        // And the solve agrees with the inverse.
        let rhs: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let x = fac.solve(&f, &rhs, 1);
        for i in 0..n {
            let want: f64 = (0..n).map(|k| inv[(i, k)] * rhs[k]).sum();
            assert!((x[i] - want).abs() < 1e-12);
        }
    }

    #[test]
    fn inverse_quadratic_forms_equal_those_of_the_dense_inverse() {
        let (n, col_ptr, row_idx, vals, dense) = grid(9, 7);
        let fac = Factoriser::new(n, &col_ptr, &row_idx).unwrap();
        assert!(
            fac.plan.is_some(),
            "the test is of the forward substitution's path"
        );
        let f = fac.factor(&vals).unwrap();
        let inv = dense.try_inverse().unwrap();
        let col = |c: usize| -> Vec<f64> {
            (0..n)
                .map(|i| ((c + 2) as f64 * 0.37 * i as f64).sin() + 0.1 * c as f64)
                .collect()
        };
        // One, three, six columns (four and two, in two passes).
        for k in [1, 3, 6] {
            let rhs: Vec<f64> = (0..k).flat_map(col).collect();
            let got = fac.inverse_quadratic_forms(&f, &rhs, k);
            assert_eq!(got.len(), k);
            for (c, g) in got.iter().enumerate() {
                let b = col(c);
                let want: f64 = (0..n)
                    .map(|i| (0..n).map(|j| b[i] * inv[(i, j)] * b[j]).sum::<f64>())
                    .sum();
                assert!(want > 1e-3);
                assert!(
                    (g - want).abs() <= 1e-12 * want,
                    "{k} columns, {c}: {g} vs {want}"
                );
            }
        }
    }

    #[test]
    fn a_block_ordering_factors_and_solves_like_the_dense_inverse() {
        let (n, col_ptr, row_idx, vals, dense) = grid(9, 8);
        // Blocks of 3 columns (and one of 3 at the end: 72 = 24 × 3).
        let bounds: Vec<usize> = (0..=n / 3).map(|b| 3 * b).collect();
        assert!(super::super::ordering::block_ordering(n, &col_ptr, &row_idx, &bounds).is_some());
        let fac = Factoriser::with_blocks(n, &col_ptr, &row_idx, &bounds).unwrap();
        let f = fac.factor(&vals).unwrap();
        let inv = dense.clone().try_inverse().unwrap();
        let rhs: Vec<f64> = (0..n).map(|i| (0.3 * i as f64).cos()).collect();
        let x = fac.solve(&f, &rhs, 1);
        for i in 0..n {
            let want: f64 = (0..n).map(|k| inv[(i, k)] * rhs[k]).sum();
            assert!((x[i] - want).abs() < 1e-12);
        }
        let z = fac.selected_inverse(&f).unwrap();
        for j in 0..n {
            let rows = &row_idx[col_ptr[j]..col_ptr[j + 1]];
            for &i in rows {
                assert!((z.get(i, j).unwrap() - inv[(i, j)]).abs() < 1e-13);
            }
            // The rows read as runs (a block's rows follow each other in both orders).
            let mut col = vec![0.0; rows.len()];
            assert!(z.get_rows(rows, j, &mut col));
            for (&i, v) in rows.iter().zip(&col) {
                assert_eq!(Some(*v), z.get(i, j));
            }
        }
        // Bounds that do not cover the matrix fall back to the scalar ordering.
        assert!(
            super::super::ordering::block_ordering(n, &col_ptr, &row_idx, &[0, 3, n - 1]).is_none()
        );
        assert!(super::super::ordering::block_ordering(n, &col_ptr, &row_idx, &[0, n]).is_none());
    }

    #[test]
    fn the_selected_inverse_of_large_supernodes_equals_solves() {
        // 6-component blocks on a 24 × 24 grid, each coupled to the blocks up to two steps
        // away: separators of a few hundred columns, inverted with the dense kernels split
        // (above BIG_SUPERNODE) and nested jobs of those kernels on the same threads.
        let (nx, ny, b) = (24usize, 24usize, 6usize);
        let nb = nx * ny;
        let n = nb * b;
        let id = |x: usize, y: usize| y * nx + x;
        let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
        for y in 0..ny {
            for x in 0..nx {
                let bj = id(x, y);
                for y2 in y.saturating_sub(2)..=y {
                    for x2 in x.saturating_sub(2)..(x + 3).min(nx) {
                        let bi = id(x2, y2);
                        if bi > bj {
                            continue;
                        }
                        for q in 0..b {
                            for p in 0..b {
                                let (i, j) = (bi * b + p, bj * b + q);
                                if i > j {
                                    continue;
                                }
                                let v = if i == j {
                                    30.0 + 0.01 * (i % 7) as f64
                                } else {
                                    -0.1 * (((i * 31 + j * 17) % 11) as f64 / 11.0)
                                };
                                cols[j].push((i, v));
                            }
                        }
                    }
                }
            }
        }
        let mut col_ptr = vec![0];
        let (mut row_idx, mut vals) = (vec![], vec![]);
        for c in &mut cols {
            c.sort_by_key(|e| e.0);
            row_idx.extend(c.iter().map(|e| e.0));
            vals.extend(c.iter().map(|e| e.1));
            col_ptr.push(row_idx.len());
        }
        let bounds: Vec<usize> = (0..=nb).map(|k| k * b).collect();
        let fac = Factoriser::with_blocks(n, &col_ptr, &row_idx, &bounds).unwrap();
        let f = fac.factor(&vals).unwrap();
        let z = fac.selected_inverse(&f).unwrap();
        assert!(
            z.ncols
                .iter()
                .zip(&z.patterns)
                .any(|(&k, p)| (k + p.len()) * k >= BIG_SUPERNODE),
            "no supernode takes the split kernels"
        );
        // Columns of S⁻¹ by solves, compared on S's pattern.
        let mut checked = 0;
        for j in (0..n).step_by(97) {
            let mut e = vec![0.0; n];
            e[j] = 1.0;
            let x = fac.solve(&f, &e, 1);
            let rows = &row_idx[col_ptr[j]..col_ptr[j + 1]];
            let mut col = vec![0.0; rows.len()];
            assert!(z.get_rows(rows, j, &mut col));
            for (&i, v) in rows.iter().zip(&col) {
                assert!(
                    (v - x[i]).abs() < 1e-12 * x[j].abs(),
                    "({i},{j}) {v} vs {}",
                    x[i]
                );
                checked += 1;
            }
        }
        assert!(checked > 1000);
    }

    #[test]
    fn an_indefinite_matrix_does_not_factor() {
        let (n, col_ptr, row_idx, mut vals, _) = grid(4, 4);
        vals[0] = -1.0;
        let fac = Factoriser::new(n, &col_ptr, &row_idx).unwrap();
        assert!(fac.factor(&vals).is_none());
    }
}
