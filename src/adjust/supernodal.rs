//! The numeric supernodal Cholesky factorisation of P S Pᵀ = L Lᵀ on faer's symbolic
//! structure, with independent subtrees of the elimination tree on separate threads.
//!
//! faer's supernodal factorisation visits the supernodes one after the other and uses a
//! second thread only inside dense products large enough to split; on the reduced camera
//! system of a block most of the work is in thousands of small supernodes, so it runs on
//! one core. The same left-looking algorithm is done here tree-wise.
//!
//! **Left-looking supernodal Cholesky.** A supernode J (columns J, rows R below its
//! diagonal block) is updated by every earlier supernode D whose rows meet J's columns:
//! with D's rows split into those in J (`mid`) and those after (`bot`),
//!
//! ```text
//! [L_JJ; L_RJ] -= [L_mid,D; L_bot,D] · L_mid,Dᵀ      (scattered by row and column)
//! L_JJ = chol(L_JJ),   L_RJ = L_RJ L_JJ⁻ᵀ
//! ```
//!
//! The product is formed dense, then subtracted into J's storage through the map of D's
//! rows to J's rows (D's rows after J are a subset of R: both are cliques of the filled
//! graph).
//!
//! **Parallelism.** A supernode reads only its descendants in the supernodal elimination
//! tree (parent: the supernode of its first row below the diagonal block). With the
//! supernodes in postorder each subtree is a contiguous range of supernodes and of the
//! factor's storage, so disjoint subtrees can be factorised at once on disjoint slices.
//! The tree is cut into a *top* (done last, one supernode after the other, the dense
//! kernels on all threads) and subtrees below it (one task each): starting from the
//! roots, the heaviest subtree is split into its root (moved to the top) and its children
//! as long as that lowers the estimated time, the longest-processing-time schedule of the
//! subtrees on the threads plus the top's work.
//!
//! The work of a supernode of width k and r rows below is estimated by its flops
//! k r² + k² r + k³ / 3 (the update it sends, its triangular solve, its own Cholesky).
//!
//! **Solves** L Lᵀ x = b use the same cut: the forward substitution (y_J = L_JJ⁻¹ y_J,
//! y_R −= L_RJ y_J) subtree by subtree at once, each subtree's updates of the top's rows
//! collected apart and summed before the top; the backward substitution
//! (x_J = L_JJ⁻ᵀ (x_J − L_RJᵀ x_R)) the top first, then the subtrees at once.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{cholesky_in_place, cholesky_in_place_scratch};
use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self, BlockStructure};
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::sparse::linalg::cholesky::supernodal::SymbolicSupernodalCholesky;
use faer::{Accum, MatMut, MatRef, Par};
use rayon::prelude::*;

/// What the numeric factorisation needs beyond faer's symbolic structure; built once per
/// symbolic analysis.
pub(crate) struct Plan {
    /// First column of each supernode, then n.
    start: Vec<usize>,
    /// Offset of each supernode's values (column-major, its k + r rows by k columns),
    /// then the length of the factor.
    val_ptr: Vec<usize>,
    /// The supernodes updating each supernode (CSR, ascending).
    desc_ptr: Vec<usize>,
    desc: Vec<usize>,
    /// The stored entries of S (upper CSC, original indices) by supernode: for entries
    /// a_ptr[s]..a_ptr[s + 1], the index in S's values and the offset in the supernode's.
    a_ptr: Vec<usize>,
    a_src: Vec<u32>,
    a_dst: Vec<u32>,
    /// Subtrees factorised as one task each: first and last supernode, heaviest first.
    subtrees: Vec<(usize, usize)>,
    /// The supernodes above the subtrees, ascending.
    top: Vec<usize>,
}

impl Plan {
    /// The plan for faer's supernodal structure `sn` of P S Pᵀ, S given by its upper CSC
    /// pattern in original indices and `inv` the position of each original index; None
    /// when the supernodes are not in postorder or S's pattern is not in the factor's.
    pub fn new(
        sn: &SymbolicSupernodalCholesky<usize>,
        col_ptr: &[usize],
        row_idx: &[usize],
        inv: &[usize],
        threads: usize,
    ) -> Option<Plan> {
        let ns = sn.n_supernodes();
        let n = sn.nrows();
        let mut start = sn.supernode_begin().to_vec();
        start.push(n);
        let val_ptr = sn.col_ptr_for_val().to_vec();
        let mut sup_of = vec![0usize; n];
        for s in 0..ns {
            sup_of[start[s]..start[s + 1]].fill(s);
        }
        let parent: Vec<Option<usize>> = (0..ns)
            .map(|s| sn.supernode(s).pattern().first().map(|&r| sup_of[r]))
            .collect();
        let first = postorder_firsts(&parent)?;
        // Descendants updating each supernode: d updates every supernode its rows fall in.
        let mut counts = vec![0usize; ns + 1];
        let each = |f: &mut dyn FnMut(usize, usize)| {
            for d in 0..ns {
                let mut last = usize::MAX;
                for &row in sn.supernode(d).pattern() {
                    let s = sup_of[row];
                    if s != last {
                        f(s, d);
                        last = s;
                    }
                }
            }
        };
        each(&mut |s, _| counts[s + 1] += 1);
        for s in 0..ns {
            counts[s + 1] += counts[s];
        }
        let desc_ptr = counts.clone();
        let mut desc = vec![0usize; desc_ptr[ns]];
        each(&mut |s, d| {
            desc[counts[s]] = d;
            counts[s] += 1;
        });
        let (a_ptr, a_src, a_dst) = entry_positions(sn, &start, &sup_of, col_ptr, row_idx, inv)?;
        let work: Vec<f64> = (0..ns)
            .map(|s| {
                let k = (start[s + 1] - start[s]) as f64;
                let r = sn.supernode(s).pattern().len() as f64;
                k * r * r + k * k * r + k * k * k / 3.0
            })
            .collect();
        let (subtrees, top) = split_tree(&parent, &first, &work, threads.max(1));
        Some(Plan {
            start,
            val_ptr,
            desc_ptr,
            desc,
            a_ptr,
            a_src,
            a_dst,
            subtrees,
            top,
        })
    }

    /// L's values for S's values `a` (upper CSC, the pattern of [`Plan::new`]) into
    /// `values` (the factor's length, any content), the top's dense kernels with `par`;
    /// false if S is not positive definite.
    pub fn factor(
        &self,
        sn: &SymbolicSupernodalCholesky<usize>,
        a: &[f64],
        values: &mut [f64],
        par: Par,
    ) -> bool {
        if values.len() != self.val_ptr[self.val_ptr.len() - 1] || a.len() != self.a_src.len() {
            return false;
        }
        // Disjoint slices of the subtrees' storage, one task each.
        let ranges: Vec<(usize, usize)> = self
            .subtrees
            .iter()
            .map(|&(f, l)| (self.val_ptr[f], self.val_ptr[l + 1]))
            .collect();
        let ok = split_ranges(values, &ranges)
            .into_par_iter()
            .with_max_len(1)
            .map(|(t, chunk)| {
                let (f, l) = self.subtrees[t];
                let base = self.val_ptr[f];
                let mut scratch = Scratch::default();
                (f..=l).all(|s| {
                    let (prior, own) = chunk.split_at_mut(self.val_ptr[s] - base);
                    let own = &mut own[..self.val_ptr[s + 1] - self.val_ptr[s]];
                    self.factor_node(sn, s, own, prior, base, a, &mut scratch, Par::Seq)
                })
            })
            .all(|ok| ok);
        if !ok {
            return false;
        }
        let mut scratch = Scratch::default();
        self.top.iter().all(|&s| {
            let (prior, own) = values.split_at_mut(self.val_ptr[s]);
            let own = &mut own[..self.val_ptr[s + 1] - self.val_ptr[s]];
            self.factor_node(sn, s, own, prior, 0, a, &mut scratch, par)
        })
    }

    /// Solves L Lᵀ X = B in place for `R` right-hand sides (`x`: B in the factor's order
    /// on entry, row i of the R columns at `x[i R..(i + 1) R]`; X on return) with the
    /// factor's values: the forward substitution ([`Self::forward_columns_in_place`]),
    /// then the backward substitution, the top first, then the subtrees on separate
    /// threads. Each read of L serves all R columns; each column gets the products of a
    /// single solve in the same order, but for the triangular solves within a supernode
    /// (faer's, on a k × R block). False (nothing done) if `x` does not hold R columns of
    /// the factor's n rows.
    pub fn solve_columns_in_place<const R: usize>(
        &self,
        sn: &SymbolicSupernodalCholesky<usize>,
        values: &[f64],
        x: &mut [f64],
    ) -> bool {
        if !self.forward_columns_in_place::<R>(sn, values, x) {
            return false;
        }
        // x_J = L_JJ⁻ᵀ (x_J − L_RJᵀ x_R), x_R gathered from the chunk (rows from `lo`) or
        // `far`.
        let backward = |s: usize, chunk: &mut [f64], lo: usize, far: &[f64], t: &mut Vec<f64>| {
            let (k, pat, l) = self.node(sn, values, s);
            let st = self.start[s] - lo;
            let near = pat.partition_point(|&r| r < lo + chunk.len() / R);
            t.clear();
            for &r in &pat[..near] {
                t.extend_from_slice(&chunk[(r - lo) * R..(r - lo + 1) * R]);
            }
            for &r in &pat[near..] {
                t.extend_from_slice(&far[r * R..(r + 1) * R]);
            }
            for j in 0..k {
                if let Some(col) = l.col(j).try_as_col_major() {
                    let mut dot = [0.0; R];
                    for (&a, tv) in col.as_slice()[k..].iter().zip(t.chunks_exact(R)) {
                        for c in 0..R {
                            dot[c] += a * tv[c];
                        }
                    }
                    for c in 0..R {
                        chunk[(st + j) * R + c] -= dot[c];
                    }
                }
            }
            let xj = rows_block::<R>(&mut chunk[st * R..(st + k) * R], k);
            solve_upper_triangular_in_place(l.subrows(0, k).transpose(), xj, Par::Seq);
        };
        let ranges = self.column_ranges::<R>();
        // The top, then the subtrees reading the top's x from a copy.
        let mut tmp = Vec::new();
        for &s in self.top.iter().rev() {
            backward(s, x, 0, &[], &mut tmp);
        }
        let top_x = x.to_vec();
        split_ranges(x, &ranges)
            .into_par_iter()
            .for_each(|(t, chunk)| {
                let (f, l) = self.subtrees[t];
                let mut tmp = Vec::new();
                for s in (f..=l).rev() {
                    backward(s, chunk, ranges[t].0 / R, &top_x, &mut tmp);
                }
            });
        true
    }

    /// The forward substitution alone, Y = L⁻¹ B in place (`x` as in
    /// [`Self::solve_columns_in_place`]): subtree by subtree on separate threads, each
    /// collecting its updates of the top's rows apart, summed before the top. Enough for a
    /// quadratic form bᵀ S⁻¹ b = ‖L⁻¹ b‖², at half a solve's reads of L. False (nothing
    /// done) if `x` does not hold R columns of the factor's n rows.
    pub fn forward_columns_in_place<const R: usize>(
        &self,
        sn: &SymbolicSupernodalCholesky<usize>,
        values: &[f64],
        x: &mut [f64],
    ) -> bool {
        let n = x.len() / R;
        if R == 0 || n * R != x.len() || Some(&n) != self.start.last() {
            return false;
        }
        // y_J = L_JJ⁻¹ y_J, then y_R −= L_RJ y_J (t = L_RJ y_J dense, then scattered:
        // rows from `lo` on the chunk, the rest in `far`).
        let forward =
            |s: usize, chunk: &mut [f64], lo: usize, far: &mut [f64], t: &mut Vec<f64>| {
                let (k, pat, l) = self.node(sn, values, s);
                let st = self.start[s] - lo;
                let yj = rows_block::<R>(&mut chunk[st * R..(st + k) * R], k);
                solve_lower_triangular_in_place(l.subrows(0, k), yj, Par::Seq);
                t.clear();
                t.resize(pat.len() * R, 0.0);
                for j in 0..k {
                    let v: [f64; R] = std::array::from_fn(|c| chunk[(st + j) * R + c]);
                    if let Some(col) = l.col(j).try_as_col_major() {
                        for (tv, &lv) in t.chunks_exact_mut(R).zip(&col.as_slice()[k..]) {
                            for c in 0..R {
                                tv[c] += lv * v[c];
                            }
                        }
                    }
                }
                let near = pat.partition_point(|&r| r < lo + chunk.len() / R);
                for (&r, tv) in pat[..near].iter().zip(t.chunks_exact(R)) {
                    for c in 0..R {
                        chunk[(r - lo) * R + c] -= tv[c];
                    }
                }
                for (&r, tv) in pat[near..].iter().zip(t[near * R..].chunks_exact(R)) {
                    for c in 0..R {
                        far[r * R + c] -= tv[c];
                    }
                }
            };
        let ranges = self.column_ranges::<R>();
        // The subtrees, their updates of the top's rows summed, then the top.
        let far: Vec<Vec<f64>> = split_ranges(x, &ranges)
            .into_par_iter()
            .map(|(t, chunk)| {
                let (f, l) = self.subtrees[t];
                let (mut far, mut tmp) = (vec![0.0; n * R], Vec::new());
                for s in f..=l {
                    forward(s, chunk, ranges[t].0 / R, &mut far, &mut tmp);
                }
                far
            })
            .collect();
        for f in &far {
            for &s in &self.top {
                for i in self.start[s] * R..self.start[s + 1] * R {
                    x[i] += f[i];
                }
            }
        }
        let (mut none, mut tmp) = (Vec::new(), Vec::new());
        for &s in &self.top {
            forward(s, x, 0, &mut none, &mut tmp);
        }
        true
    }

    /// Supernode s of the factor: its column count k, its rows R below them, and its
    /// block of L ((k + |R|) × k, column-major).
    fn node<'v>(
        &self,
        sn: &'v SymbolicSupernodalCholesky<usize>,
        values: &'v [f64],
        s: usize,
    ) -> (usize, &'v [usize], MatRef<'v, f64>) {
        let k = self.start[s + 1] - self.start[s];
        let pat = sn.supernode(s).pattern();
        let l = MatRef::from_column_major_slice(
            &values[self.val_ptr[s]..self.val_ptr[s + 1]],
            k + pat.len(),
            k,
        );
        (k, pat, l)
    }

    /// Each subtree's stretch of R columns' rows (as laid out for the substitutions).
    fn column_ranges<const R: usize>(&self) -> Vec<(usize, usize)> {
        self.subtrees
            .iter()
            .map(|&(f, l)| (self.start[f] * R, self.start[l + 1] * R))
            .collect()
    }

    /// Supernode `s`: S's entries into its values `own`, the updates of its descendants
    /// (in `prior`, which starts at the factor's offset `base`), its dense Cholesky and
    /// triangular solve. With more than one thread in `par` the updates are split by
    /// columns, the threads sharing the work of the rows below the diagonal.
    #[allow(clippy::too_many_arguments)]
    fn factor_node(
        &self,
        sn: &SymbolicSupernodalCholesky<usize>,
        s: usize,
        own: &mut [f64],
        prior: &[f64],
        base: usize,
        a: &[f64],
        scratch: &mut Scratch,
        par: Par,
    ) -> bool {
        let k = self.start[s + 1] - self.start[s];
        let nrows = own.len() / k.max(1);
        own.fill(0.0);
        for e in self.a_ptr[s]..self.a_ptr[s + 1] {
            own[self.a_dst[e] as usize] = a[self.a_src[e] as usize];
        }
        let threads = par.degree();
        let updated = if threads > 1 && k >= 4 * threads {
            // Column ranges with about equal update work: a descendant of width kd
            // sends column j of its rows' square kd × (its rows from j on).
            let (st, en) = (self.start[s], self.start[s + 1]);
            let mut col_work = vec![0.0f64; k];
            for &d in &self.desc[self.desc_ptr[s]..self.desc_ptr[s + 1]] {
                let pd = sn.supernode(d).pattern();
                let kd = (self.start[d + 1] - self.start[d]) as f64;
                let p0 = pd.partition_point(|&r| r < st);
                let m = pd.len() - p0;
                for (i, &r) in pd[p0..].iter().take_while(|&&r| r < en).enumerate() {
                    col_work[r - st] += kd * (m - i) as f64;
                }
            }
            let total: f64 = col_work.iter().sum();
            let mut cuts = vec![0];
            let mut acc = 0.0;
            for (j, w) in col_work.iter().enumerate() {
                acc += w;
                if acc * threads as f64 >= total * cuts.len() as f64 && cuts.len() < threads {
                    cuts.push(j + 1);
                }
            }
            cuts.push(k);
            cuts.dedup();
            let mut parts = Vec::with_capacity(threads);
            let mut rest = &mut own[..];
            for w in cuts.windows(2) {
                let (part, tail) = std::mem::take(&mut rest).split_at_mut((w[1] - w[0]) * nrows);
                parts.push((w[0], w[1], part));
                rest = tail;
            }
            parts
                .into_par_iter()
                .map(|(c0, c1, part)| {
                    let mut scratch = Scratch::default();
                    self.update(sn, s, (c0, c1), part, prior, base, &mut scratch)
                })
                .all(|ok| ok)
        } else {
            self.update(sn, s, (0, k), own, prior, base, scratch)
        };
        if !updated {
            return false;
        }
        let l = MatMut::from_column_major_slice_mut(own, nrows, k);
        let (mut top, bot) = l.split_at_row_mut(k);
        let req = cholesky_in_place_scratch::<f64>(k, par, Default::default());
        let Ok(mut mem) = MemBuffer::try_new(req) else {
            return false;
        };
        let factored = cholesky_in_place(
            top.as_mut(),
            Default::default(),
            par,
            MemStack::new(&mut mem),
            Default::default(),
        );
        if factored.is_err() {
            return false;
        }
        solve_lower_triangular_in_place(top.as_ref(), bot.transpose_mut(), par);
        true
    }

    /// Subtracts from columns c0..c1 of supernode `s` (`part`: those columns, each with
    /// all of the supernode's rows) the updates of its descendants (in `prior`, from the
    /// factor's offset `base`); false if a descendant's row is not in the supernode's.
    #[allow(clippy::too_many_arguments)]
    fn update(
        &self,
        sn: &SymbolicSupernodalCholesky<usize>,
        s: usize,
        (c0, c1): (usize, usize),
        part: &mut [f64],
        prior: &[f64],
        base: usize,
        scratch: &mut Scratch,
    ) -> bool {
        let (st, en) = (self.start[s], self.start[s + 1]);
        let k = en - st;
        let pat = sn.supernode(s).pattern();
        let nrows = k + pat.len();
        for &d in &self.desc[self.desc_ptr[s]..self.desc_ptr[s + 1]] {
            let pd = sn.supernode(d).pattern();
            let kd = self.start[d + 1] - self.start[d];
            let ld = MatRef::from_column_major_slice(
                &prior[self.val_ptr[d] - base..self.val_ptr[d + 1] - base],
                kd + pd.len(),
                kd,
            );
            // D's rows from p0: nmid in J's columns (j0..j1 of them in c0..c1), then R's.
            let p0 = pd.partition_point(|&r| r < st);
            let nmid = pd[p0..].partition_point(|&r| r < en);
            let mid_rows = &pd[p0..p0 + nmid];
            let j0 = mid_rows.partition_point(|&r| r < st + c0);
            let j1 = mid_rows.partition_point(|&r| r < st + c1);
            if j0 == j1 {
                continue;
            }
            let (m, w) = (pd.len() - p0 - j0, j1 - j0);
            let below = ld.subrows(kd + p0 + j0, m);
            let mid = ld.subrows(kd + p0 + j0, w);
            if scratch.c.len() < m * w {
                scratch.c.resize(m * w, 0.0);
            }
            // C = below · midᵀ: the lower triangle of its top square, and the rows under it.
            let c = MatMut::from_column_major_slice_mut(&mut scratch.c[..m * w], m, w);
            let (c_top, c_bot) = c.split_at_row_mut(w);
            triangular::matmul(
                c_top,
                BlockStructure::TriangularLower,
                Accum::Replace,
                mid,
                BlockStructure::Rectangular,
                mid.transpose(),
                BlockStructure::Rectangular,
                1.0,
                Par::Seq,
            );
            if m > w {
                let rest = below.subrows(w, m - w);
                matmul(c_bot, Accum::Replace, rest, mid.transpose(), 1.0, Par::Seq);
            }
            scratch.rows.clear();
            scratch.rows.extend(mid_rows[j0..].iter().map(|&r| r - st));
            let mut q = 0;
            for &r in &pd[p0 + nmid..] {
                q += pat[q..].partition_point(|&x| x < r);
                if pat.get(q) != Some(&r) {
                    return false;
                }
                scratch.rows.push(k + q);
            }
            for j in 0..w {
                let col = &mut part[(scratch.rows[j] - c0) * nrows..][..nrows];
                let cj = &scratch.c[j * m..][..m];
                for (&row, &v) in scratch.rows[j..].iter().zip(&cj[j..]) {
                    col[row] -= v;
                }
            }
        }
        true
    }
}

/// Rows st..st + k of R columns laid out row by row, as a k × R block.
fn rows_block<const R: usize>(rows: &mut [f64], k: usize) -> MatMut<'_, f64> {
    if R == 1 {
        MatMut::from_column_major_slice_mut(rows, k, 1)
    } else {
        MatMut::from_row_major_slice_mut(rows, k, R)
    }
}

/// Disjoint mutable pieces of `x` for disjoint ranges given in any order: (index of the
/// range, its piece), in the ranges' order.
fn split_ranges<'a>(x: &'a mut [f64], ranges: &[(usize, usize)]) -> Vec<(usize, &'a mut [f64])> {
    let mut order: Vec<usize> = (0..ranges.len()).collect();
    order.sort_by_key(|&t| ranges[t].0);
    let mut out = Vec::with_capacity(ranges.len());
    let mut rest = x;
    let mut at = 0;
    for t in order {
        let (lo, hi) = ranges[t];
        let (_, tail) = std::mem::take(&mut rest).split_at_mut(lo - at);
        let (piece, tail) = tail.split_at_mut(hi - lo);
        out.push((t, piece));
        rest = tail;
        at = hi;
    }
    out.sort_by_key(|p| p.0);
    out
}

/// Scratch of one task: the dense update and the row map.
#[derive(Default)]
struct Scratch {
    c: Vec<f64>,
    rows: Vec<usize>,
}

/// The first supernode of each supernode's subtree, if the supernodes are in postorder:
/// every parent after its children, and the children of each supernode, ascending, fill
/// the range before it one subtree after the other.
pub(super) fn postorder_firsts(parent: &[Option<usize>]) -> Option<Vec<usize>> {
    let ns = parent.len();
    let mut size = vec![1usize; ns];
    for s in 0..ns {
        if let Some(p) = parent[s] {
            if p <= s || p >= ns {
                return None;
            }
            size[p] += size[s];
        }
    }
    let first: Vec<usize> = (0..ns).map(|s| s + 1 - size[s]).collect();
    // Where the next child of each supernode must begin.
    let mut next = first.clone();
    for s in 0..ns {
        if let Some(p) = parent[s] {
            if first[s] != next[p] {
                return None;
            }
            next[p] = s + 1;
        }
    }
    (0..ns).all(|s| next[s] == s).then_some(first)
}

/// The stored entries of S (upper CSC, original indices; `inv` maps them to the factor's)
/// grouped by the supernode they fall in: pointers per supernode, each entry's index in
/// S's values and its offset in the supernode's values; None if one is outside the
/// factor's pattern or the indices do not fit in 32 bits.
fn entry_positions(
    sn: &SymbolicSupernodalCholesky<usize>,
    start: &[usize],
    sup_of: &[usize],
    col_ptr: &[usize],
    row_idx: &[usize],
    inv: &[usize],
) -> Option<(Vec<usize>, Vec<u32>, Vec<u32>)> {
    let ns = sn.n_supernodes();
    let n = sup_of.len();
    let nnz = row_idx.len();
    let fits = |v: usize| u32::try_from(v).ok();
    fits(nnz)?;
    fits(n)?;
    // The factor's column and row of each entry, and the pointers of the supernodes.
    let ncols = col_ptr.len().saturating_sub(1);
    if inv.len() != n
        || ncols != n
        || col_ptr.windows(2).any(|w| w[0] > w[1])
        || col_ptr.last() != Some(&nnz)
        || row_idx.par_iter().any(|&i| i >= n)
    {
        return None;
    }
    let entries: Vec<(u32, u32)> = (0..ncols)
        .into_par_iter()
        .flat_map_iter(|j| {
            let b = inv[j];
            row_idx[col_ptr[j]..col_ptr[j + 1]].iter().map(move |&i| {
                let a = inv[i];
                (a.min(b) as u32, a.max(b) as u32)
            })
        })
        .collect();
    let mut ptr = vec![0usize; ns + 1];
    for &(col, _) in &entries {
        ptr[sup_of[col as usize] + 1] += 1;
    }
    for s in 0..ns {
        ptr[s + 1] += ptr[s];
    }
    let mut next = ptr.clone();
    let mut src = vec![0u32; nnz];
    for (e, &(col, _)) in entries.iter().enumerate() {
        let s = sup_of[col as usize];
        src[next[s]] = e as u32;
        next[s] += 1;
    }
    // Offsets, supernode by supernode: a map of the rows of its pattern.
    let mut dst = vec![0u32; nnz];
    let mut chunks = Vec::with_capacity(ns);
    let mut rest = &mut dst[..];
    for s in 0..ns {
        let (chunk, tail) = std::mem::take(&mut rest).split_at_mut(ptr[s + 1] - ptr[s]);
        chunks.push((s, chunk));
        rest = tail;
    }
    let ok = chunks
        .into_par_iter()
        .map_init(
            || vec![u32::MAX; n],
            |map, (s, chunk)| {
                let (st, en) = (start[s], start[s + 1]);
                let k = en - st;
                let pat = sn.supernode(s).pattern();
                let nrows = k + pat.len();
                fits(k * nrows)?;
                for (i, &r) in pat.iter().enumerate() {
                    map[r] = (k + i) as u32;
                }
                let mut ok = Some(());
                for (d, &e) in chunk.iter_mut().zip(&src[ptr[s]..ptr[s + 1]]) {
                    let (col, row) = entries[e as usize];
                    let (col, row) = (col as usize, row as usize);
                    let local = if row < en {
                        (row - st) as u32
                    } else {
                        map[row]
                    };
                    if local == u32::MAX {
                        ok = None;
                        break;
                    }
                    *d = ((col - st) * nrows) as u32 + local;
                }
                for &r in pat {
                    map[r] = u32::MAX;
                }
                ok
            },
        )
        .all(|ok| ok.is_some());
    ok.then_some((ptr, src, dst))
}

/// The subtrees done as tasks (first and last supernode, heaviest first) and the top
/// (ascending): the roots are split, heaviest subtree first, while the estimated time —
/// the larger of the heaviest subtree and an even share of the subtrees' work, plus the
/// top's work — keeps falling (the best prefix of the splits is kept).
fn split_tree(
    parent: &[Option<usize>],
    first: &[usize],
    work: &[f64],
    threads: usize,
) -> (Vec<(usize, usize)>, Vec<usize>) {
    use std::collections::BinaryHeap;
    let ns = parent.len();
    let mut sub = work.to_vec();
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); ns];
    for s in 0..ns {
        if let Some(p) = parent[s] {
            sub[p] += sub[s];
            children[p].push(s);
        }
    }
    // Non-negative f64s order like their bit patterns.
    let key = |s: usize| (sub[s].max(0.0).to_bits(), s);
    let mut heap: BinaryHeap<(u64, usize)> =
        (0..ns).filter(|&s| parent[s].is_none()).map(key).collect();
    let mut below: f64 = heap.iter().map(|&(_, s)| sub[s]).sum();
    let mut top_work = 0.0;
    let estimate = |heap: &BinaryHeap<(u64, usize)>, below: f64, top: f64| -> f64 {
        let heaviest = heap.peek().map_or(0.0, |&(_, s)| sub[s]);
        heaviest.max(below / threads as f64) + top
    };
    let mut best = (estimate(&heap, below, top_work), 0);
    let mut splits = Vec::new();
    if threads > 1 {
        while let Some((_, h)) = heap.pop() {
            splits.push(h);
            top_work += work[h];
            below -= sub[h];
            for &c in &children[h] {
                heap.push(key(c));
                below += sub[c];
            }
            let t = estimate(&heap, below, top_work);
            if t < best.0 {
                best = (t, splits.len());
            }
            // Past an even share, further splits only add to the top.
            if heap
                .peek()
                .is_none_or(|&(_, s)| (sub[s] * (4 * threads) as f64) < below)
            {
                break;
            }
        }
    }
    let mut in_top = vec![false; ns];
    for &h in &splits[..best.1] {
        in_top[h] = true;
    }
    let mut subtrees: Vec<(usize, usize)> = (0..ns)
        .filter(|&s| !in_top[s] && parent[s].is_none_or(|p| in_top[p]))
        .map(|s| (first[s], s))
        .collect();
    subtrees.sort_by(|a, b| sub[b.1].total_cmp(&sub[a.1]).then(a.1.cmp(&b.1)));
    let top = (0..ns).filter(|&s| in_top[s]).collect();
    (subtrees, top)
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::sparse::linalg::cholesky::{
        factorize_symbolic_cholesky, CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw,
        SymmetricOrdering,
    };
    use faer::sparse::linalg::SupernodalThreshold;
    use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
    use faer::Side;

    /// A block grid like a block's camera graph (blocks of 6 coupled to their neighbours
    /// up to two apart) and one block of 3 coupled to all (a shared calibration): upper
    /// CSC pattern and values, and the block bounds.
    fn camera_grid(nx: usize, ny: usize) -> (usize, Vec<usize>, Vec<usize>, Vec<f64>, Vec<usize>) {
        let nb = nx * ny;
        let size = |b: usize| if b == nb { 3 } else { 6 };
        let mut bounds = vec![0];
        for b in 0..=nb {
            bounds.push(bounds[b] + size(b));
        }
        let n = bounds[nb + 1];
        let coupled = |a: usize, b: usize| {
            if a == nb || b == nb {
                return true;
            }
            let (ax, ay, bx, by) = (a % nx, a / nx, b % nx, b / nx);
            ax.abs_diff(bx) <= 2 && ay.abs_diff(by) <= 1
        };
        let mut dense = vec![0.0; n * n];
        for b in 0..=nb {
            for a in 0..=b {
                if !coupled(a, b) {
                    continue;
                }
                for j in bounds[b]..bounds[b + 1] {
                    for i in bounds[a]..bounds[a + 1] {
                        let v = if i == j {
                            60.0 + (i % 7) as f64
                        } else {
                            0.1 * ((i * 31 + j * 17) % 13) as f64 - 0.6
                        };
                        dense[i + j * n] = v;
                        dense[j + i * n] = v;
                    }
                }
            }
        }
        let (mut col_ptr, mut row_idx, mut vals) = (vec![0], Vec::new(), Vec::new());
        for j in 0..n {
            for i in 0..=j {
                if dense[i + j * n] != 0.0 {
                    row_idx.push(i);
                    vals.push(dense[i + j * n]);
                }
            }
            col_ptr.push(row_idx.len());
        }
        (n, col_ptr, row_idx, vals, bounds)
    }

    /// S's pattern (upper CSC) as faer's symbolic matrix.
    fn pattern(n: usize, col_ptr: &[usize], row_idx: &[usize]) -> SymbolicSparseColMat<usize> {
        SymbolicSparseColMat::<usize>::new_checked(n, n, col_ptr.to_vec(), None, row_idx.to_vec())
    }

    /// The supernodal structure of a factor analysed with `FORCE_SUPERNODAL`.
    fn supernodes(chol: &SymbolicCholesky<usize>) -> &SymbolicSupernodalCholesky<usize> {
        match chol.raw() {
            SymbolicCholeskyRaw::Supernodal(sn) => sn,
            SymbolicCholeskyRaw::Simplicial(_) => panic!("forced supernodal"),
        }
    }

    fn symbolic(
        n: usize,
        col_ptr: &[usize],
        row_idx: &[usize],
        bounds: &[usize],
    ) -> SymbolicCholesky<usize> {
        let sym = pattern(n, col_ptr, row_idx);
        let (fwd, inv) =
            super::super::ordering::block_ordering(n, col_ptr, row_idx, bounds).unwrap();
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
            ..Default::default()
        };
        let perm = faer::perm::PermRef::new_checked(&fwd, &inv, n);
        factorize_symbolic_cholesky(
            sym.as_ref(),
            Side::Upper,
            SymmetricOrdering::Custom(perm),
            params,
        )
        .unwrap()
    }

    fn faer_factor(
        chol: &SymbolicCholesky<usize>,
        n: usize,
        col_ptr: &[usize],
        row_idx: &[usize],
        vals: &[f64],
    ) -> Vec<f64> {
        let sym = pattern(n, col_ptr, row_idx);
        let mut values = vec![0.0; chol.len_val()];
        let mut mem =
            MemBuffer::new(chol.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()));
        chol.factorize_numeric_llt(
            &mut values,
            SparseColMatRef::new(sym.as_ref(), vals),
            Side::Upper,
            Default::default(),
            Par::Seq,
            MemStack::new(&mut mem),
            Default::default(),
        )
        .unwrap();
        values
    }

    #[test]
    fn the_tree_parallel_factor_equals_faers_for_any_number_of_threads() {
        let (n, col_ptr, row_idx, vals, bounds) = camera_grid(14, 12);
        let chol = symbolic(n, &col_ptr, &row_idx, &bounds);
        let sn = supernodes(&chol);
        let inv = chol.perm().unwrap().arrays().1;
        let want = faer_factor(&chol, n, &col_ptr, &row_idx, &vals);
        let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for threads in [1, 2, 4] {
            let plan =
                Plan::new(sn, &col_ptr, &row_idx, inv, threads).expect("a postordered factor");
            if threads == 1 {
                assert!(plan.top.is_empty());
            } else {
                assert!(
                    plan.subtrees.len() >= threads && !plan.top.is_empty(),
                    "{threads}: {} subtrees, top {:?}",
                    plan.subtrees.len(),
                    plan.top
                );
            }
            for par in [Par::Seq, Par::rayon(3)] {
                // Stale content in the buffer must not matter.
                let mut got = vec![f64::NAN; want.len()];
                assert!(plan.factor(sn, &vals, &mut got, par));
                let worst = got
                    .iter()
                    .zip(&want)
                    .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                assert!(
                    worst <= 1e-13 * scale,
                    "{threads} threads, {par:?}: {worst:e}"
                );
            }
        }
    }

    #[test]
    fn the_tree_parallel_substitutions_solve_like_faer() {
        use faer::sparse::linalg::cholesky::LltRef;
        let (n, col_ptr, row_idx, vals, bounds) = camera_grid(13, 11);
        let chol = symbolic(n, &col_ptr, &row_idx, &bounds);
        let sn = supernodes(&chol);
        let (fwd, inv) = chol.perm().unwrap().arrays();
        let values = faer_factor(&chol, n, &col_ptr, &row_idx, &vals);
        let b: Vec<f64> = (0..n).map(|i| (0.7 * i as f64).sin() + 0.1).collect();
        let mut want = faer::Mat::<f64>::from_fn(n, 1, |i, _| b[i]);
        let mut mem = MemBuffer::new(chol.solve_in_place_scratch::<f64>(1, Par::Seq));
        LltRef::<usize, f64>::new(&chol, &values).solve_in_place_with_conj(
            faer::Conj::No,
            want.as_mut(),
            Par::Seq,
            MemStack::new(&mut mem),
        );
        let scale = (0..n).fold(0.0f64, |m, i| m.max(want[(i, 0)].abs()));
        for threads in [1, 2, 4] {
            let plan = Plan::new(sn, &col_ptr, &row_idx, inv, threads).unwrap();
            // In the factor's order.
            let mut x: Vec<f64> = (0..n).map(|i| b[fwd[i]]).collect();
            assert!(plan.solve_columns_in_place::<1>(sn, &values, &mut x));
            let worst = (0..n).fold(0.0f64, |m, i| m.max((x[inv[i]] - want[(i, 0)]).abs()));
            assert!(worst <= 1e-13 * scale, "{threads} threads: {worst:e}");
        }
    }

    #[test]
    fn several_right_hand_sides_solve_like_one_at_a_time() {
        let (n, col_ptr, row_idx, vals, bounds) = camera_grid(13, 11);
        let chol = symbolic(n, &col_ptr, &row_idx, &bounds);
        let sn = supernodes(&chol);
        let inv = chol.perm().unwrap().arrays().1;
        let values = faer_factor(&chol, n, &col_ptr, &row_idx, &vals);
        let col = |c: usize| -> Vec<f64> {
            (0..n)
                .map(|i| (0.3 * (c + 1) as f64 * i as f64).cos() - 0.2 * c as f64)
                .collect()
        };
        for threads in [1, 2] {
            let plan = Plan::new(sn, &col_ptr, &row_idx, inv, threads).unwrap();
            let single: Vec<Vec<f64>> = (0..3)
                .map(|c| {
                    let mut x = col(c);
                    assert!(plan.solve_columns_in_place::<1>(sn, &values, &mut x));
                    x
                })
                .collect();
            let mut x: Vec<f64> = (0..3 * n).map(|e| col(e % 3)[e / 3]).collect();
            assert!(plan.solve_columns_in_place::<3>(sn, &values, &mut x));
            let scale = single.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
            let worst = (0..3 * n).fold(0.0f64, |m, e| m.max((x[e] - single[e % 3][e / 3]).abs()));
            assert!(worst <= 1e-13 * scale, "{threads} threads: {worst:e}");
            // Columns that do not fit the factor are refused, untouched.
            let mut short = vec![1.0; 3 * n - 1];
            assert!(!plan.solve_columns_in_place::<3>(sn, &values, &mut short));
            assert!(short.iter().all(|&v| v == 1.0));
        }
    }

    #[test]
    fn the_forward_substitution_gives_the_inverse_quadratic_form() {
        let (n, col_ptr, row_idx, vals, bounds) = camera_grid(13, 11);
        let chol = symbolic(n, &col_ptr, &row_idx, &bounds);
        let sn = supernodes(&chol);
        let inv = chol.perm().unwrap().arrays().1;
        let values = faer_factor(&chol, n, &col_ptr, &row_idx, &vals);
        let b: Vec<f64> = (0..n).map(|i| (0.45 * i as f64).cos() - 0.3).collect();
        for threads in [1, 2, 4] {
            let plan = Plan::new(sn, &col_ptr, &row_idx, inv, threads).unwrap();
            // bᵀ S⁻¹ b (in the factor's order) from a whole solve, and as ‖L⁻¹ b‖².
            let mut x = b.clone();
            assert!(plan.solve_columns_in_place::<1>(sn, &values, &mut x));
            let want: f64 = b.iter().zip(&x).map(|(u, v)| u * v).sum();
            let mut y = b.clone();
            assert!(plan.forward_columns_in_place::<1>(sn, &values, &mut y));
            let got: f64 = y.iter().map(|v| v * v).sum();
            assert!(want > 1e-3);
            assert!(
                (got - want).abs() <= 1e-12 * want,
                "{threads} threads: {got} vs {want}"
            );
            // Columns that do not fit the factor are refused, untouched.
            let mut short = vec![1.0; n - 1];
            assert!(!plan.forward_columns_in_place::<1>(sn, &values, &mut short));
            assert!(short.iter().all(|&v| v == 1.0));
        }
    }

    #[test]
    fn a_matrix_that_is_not_positive_definite_does_not_factor() {
        let (n, col_ptr, row_idx, mut vals, bounds) = camera_grid(8, 6);
        let chol = symbolic(n, &col_ptr, &row_idx, &bounds);
        let sn = supernodes(&chol);
        let plan = Plan::new(sn, &col_ptr, &row_idx, chol.perm().unwrap().arrays().1, 2).unwrap();
        let mut values = vec![0.0; chol.len_val()];
        assert!(plan.factor(sn, &vals, &mut values, Par::rayon(2)));
        // A diagonal entry in the middle of the grid, then the shared block's last.
        for col in [n / 2, n - 1] {
            let d = col_ptr[col + 1] - 1;
            assert_eq!(row_idx[d], col);
            let keep = vals[d];
            vals[d] = -1.0;
            assert!(!plan.factor(sn, &vals, &mut values, Par::rayon(2)));
            vals[d] = keep;
        }
        // And values that do not fit the pattern are refused.
        assert!(!plan.factor(sn, &vals[1..], &mut values, Par::Seq));
    }

    #[test]
    fn an_entry_outside_the_factors_pattern_refuses_the_plan() {
        let (n, col_ptr, row_idx, _, bounds) = camera_grid(8, 6);
        let chol = symbolic(n, &col_ptr, &row_idx, &bounds);
        let sn = supernodes(&chol);
        let inv = chol.perm().unwrap().arrays().1;
        assert!(Plan::new(sn, &col_ptr, &row_idx, inv, 2).is_some());
        // S with every entry: far more than the factor of the sparse S holds.
        let full_ptr: Vec<usize> = (0..=n).map(|j| j * (j + 1) / 2).collect();
        let full_rows: Vec<usize> = (0..n).flat_map(|j| 0..=j).collect();
        assert!(Plan::new(sn, &full_ptr, &full_rows, inv, 2).is_none());
        // A row index out of range.
        let mut bad = row_idx.clone();
        bad[3] = n;
        assert!(Plan::new(sn, &col_ptr, &bad, inv, 2).is_none());
    }

    #[test]
    fn postorder_firsts_accepts_postorders_only() {
        // 0 → 2, 1 → 2, 2 → 4, 3 → 4: subtrees [0], [1], [0, 2], [3], [0, 4].
        let tree = [Some(2), Some(2), Some(4), Some(4), None];
        assert_eq!(postorder_firsts(&tree), Some(vec![0, 1, 0, 3, 0]));
        // A forest of two postordered trees.
        assert_eq!(
            postorder_firsts(&[Some(1), None, None]),
            Some(vec![0, 0, 2])
        );
        // 0 → 2, 1 → 3, 2 → 3: the subtree of 2 is {0, 2}, not a range.
        assert_eq!(postorder_firsts(&[Some(2), Some(3), Some(3), None]), None);
        // A parent before its child.
        assert_eq!(postorder_firsts(&[None, Some(0)]), None);
    }

    #[test]
    fn the_split_covers_every_supernode_once_and_the_top_is_closed_upwards() {
        // A complete binary tree of depth 6 in postorder; work 4^depth (the root's as
        // much as the rest) or the same everywhere.
        fn build(depth: u32, parent: &mut Vec<Option<usize>>, work: &mut Vec<f64>) -> usize {
            let kids: Vec<usize> = if depth == 0 {
                Vec::new()
            } else {
                vec![
                    build(depth - 1, parent, work),
                    build(depth - 1, parent, work),
                ]
            };
            let me = parent.len();
            parent.push(None);
            work.push(f64::from(4u32.pow(depth)));
            for k in kids {
                parent[k] = Some(me);
            }
            me
        }
        let (mut parent, mut heavy) = (Vec::new(), Vec::new());
        let root = build(6, &mut parent, &mut heavy);
        let even = vec![1.0; parent.len()];
        let first = postorder_firsts(&parent).unwrap();
        for (work, name) in [(&heavy, "root-heavy"), (&even, "even")] {
            for threads in [1, 2, 3, 8] {
                let (subtrees, top) = split_tree(&parent, &first, work, threads);
                let mut seen = vec![0; parent.len()];
                for &(f, l) in &subtrees {
                    assert_eq!(f, first[l]);
                    assert!(parent[l].is_none_or(|p| top.contains(&p)));
                    seen[f..=l].iter_mut().for_each(|c| *c += 1);
                }
                for &t in &top {
                    seen[t] += 1;
                    assert!(parent[t].is_none_or(|p| top.contains(&p)));
                }
                assert!(seen.iter().all(|&c| c == 1), "{name} {threads}: {seen:?}");
                match (threads, name) {
                    (1, _) => assert!(top.is_empty()),
                    // Splitting below the root's two children only adds to the top.
                    (_, "root-heavy") => assert_eq!(top, vec![root]),
                    _ => assert!(subtrees.len() >= threads, "{threads}: {subtrees:?}"),
                }
            }
        }
    }
}
