//! The normal equations and their Schur reduction.
//!
//! Whitened residuals ẽ(x) and Jacobians J̃ give the normal equations N δ = b with
//! N = J̃ᵀJ̃, b = −J̃ᵀẽ; the cost is ½ ẽᵀẽ. With eliminable blocks p (points) and reduced
//! blocks c (cameras, calibration):
//!
//! ```text
//! [ U   W ] [δc]   [bc]        S = U − W V⁻¹ Wᵀ              (Schur complement)
//! [ Wᵀ  V ] [δp] = [bp]   ⇒    S δc = bc − W V⁻¹ bp
//!                              δp = V⁻¹ (bp − Wᵀ δc)
//! ```
//!
//! V is block diagonal (one small block per point, inverted by Cholesky), so S is
//! assembled point by point: S(c, c') −= (W_cp V_p⁻¹) W_c'pᵀ for every pair of cameras
//! seeing p. W is not kept: each point's W_cp = J̃_cᵀ J̃_p is as large as the Jacobians
//! it comes from, and is recomputed from them where the cofactors need it; the
//! back-substitution forms Wᵀ δc = Σ_k J̃_kpᵀ (J̃_kc δc) observation by observation.
//! S is stored upper-triangular CSC with a pattern fixed for the solve (while it is
//! summed, each thread holds its block pairs as contiguous tiles: [`TileLayout`]); faer's
//! sparse Cholesky does the symbolic analysis once ([`System::new`]) and a numeric
//! factorisation per iteration. The plain path puts every block in the reduced system.
//!
//! Levenberg–Marquardt damping with Marquardt's scaling, N + λ diag(N), is applied to U and
//! to each V_p before elimination.

use super::dense::{atb_add, spd_inverse_into, zeroed};
use super::error::AdjustError;
use super::evaluate::{evaluate, evaluate_block, evaluate_into, BlockScratch, Derived, Evaluation};
use super::factor::{Factor, Factoriser};
use super::problem::Problem;
use super::rank::diagnose_defect;
use super::structure::{split_at_boundaries, Layout, ResLayout, Role};
use rayon::prelude::*;

/// The normal equations of a problem: the block layout (reduced and eliminated blocks, the
/// pattern of S), the storage offsets of the eliminated blocks and the sparse Cholesky
/// factoriser with its symbolic analysis — built once, used by every iteration and by the
/// covariance pass.
pub(crate) struct System {
    pub layout: Layout,
    pub offs: ElimOffsets,
    pub fac: Factoriser,
    /// Where the assembly's partial sums hold S's block pairs.
    tiles: TileLayout,
}

impl System {
    /// Lays out the problem (`schur`: eliminate the eliminable blocks) and analyses S.
    pub fn new(problem: &Problem, schur: bool) -> Result<System, AdjustError> {
        let layout = Layout::build(problem, schur)?;
        let offs = ElimOffsets::new(&layout);
        let bounds: Vec<usize> = layout
            .reduced
            .iter()
            .map(|b| b.offset)
            .chain(std::iter::once(layout.n))
            .collect();
        let fac = Factoriser::with_blocks(layout.n, &layout.col_ptr, &layout.row_idx, &bounds)
            .map_err(AdjustError::Numerical)?;
        let tiles = TileLayout::new(&layout)?;
        Ok(System {
            layout,
            offs,
            fac,
            tiles,
        })
    }

    /// Whitened residuals (and Jacobians) of every active observation block.
    pub fn evaluate(
        &self,
        problem: &Problem,
        with_jacobians: bool,
    ) -> Result<Evaluation, AdjustError> {
        evaluate(problem, &self.layout, with_jacobians)
    }

    /// [`Self::evaluate`] into the buffers of an earlier evaluation.
    pub fn evaluate_into(
        &self,
        problem: &Problem,
        with_jacobians: bool,
        out: &mut Evaluation,
    ) -> Result<(), AdjustError> {
        evaluate_into(problem, &self.layout, with_jacobians, out)
    }

    /// S and its right-hand side at damping λ.
    pub fn assemble(
        &self,
        problem: &Problem,
        ev: &Evaluation,
        lambda: f64,
    ) -> Result<Assembled, AdjustError> {
        let mut a = Assembled::default();
        assemble(problem, self, ev, lambda, &mut a)?;
        Ok(a)
    }

    /// [`Self::assemble`] into the buffers of an earlier assembly (zeroed, not
    /// reallocated).
    pub fn assemble_into(
        &self,
        problem: &Problem,
        ev: &Evaluation,
        lambda: f64,
        a: &mut Assembled,
    ) -> Result<(), AdjustError> {
        assemble(problem, self, ev, lambda, a)
    }

    /// The numeric factorisation of S, or the rank defect that prevents it.
    pub fn factor(&self, problem: &Problem, s: &[f64]) -> Result<Factor, AdjustError> {
        self.fac
            .factor(s)
            .ok_or_else(|| diagnose_defect(problem, &self.layout, &self.fac, s))
    }

    /// δ for the reduced and the eliminated blocks (tangent space) of an assembled system
    /// (with its factor when already computed), and the factor of S it was solved with
    /// (None when there are no reduced blocks); hand it back with `fac.recycle` when done.
    pub fn solve_step(
        &self,
        problem: &Problem,
        ev: &Evaluation,
        a: &Assembled,
        factor: Option<Factor>,
    ) -> Result<Step, AdjustError> {
        let layout = &self.layout;
        let (dc, factor) = if layout.n > 0 {
            let f = match factor {
                Some(f) => f,
                None => self.factor(problem, &a.s)?,
            };
            (self.fac.solve(&f, &a.rhs, 1), Some(f))
        } else {
            (Vec::new(), None)
        };
        if dc.iter().any(|v| !v.is_finite()) {
            return Err(diagnose_defect(problem, layout, &self.fac, &a.s));
        }
        let dp = back_substitute(layout, &self.offs, ev, a, &dc)?;
        Ok(Step { dc, dp, factor })
    }
}

/// A step of [`System::solve_step`]: δ of the reduced blocks (`dc`, in `Layout::reduced`
/// order) and of the eliminated ones (`dp`), and the factor of S it was solved with.
pub(crate) struct Step {
    pub dc: Vec<f64>,
    pub dp: Vec<f64>,
    pub factor: Option<Factor>,
}

/// Offsets of the per-eliminated-block storage (V⁻¹). W is not stored: it is as large as
/// the Jacobians it is computed from ([`CouplingBlocks`]).
#[derive(Clone, Debug)]
pub(crate) struct ElimOffsets {
    /// Start of V_p⁻¹ (t × t) per eliminated block.
    pub vinv: Vec<usize>,
    pub vinv_len: usize,
}

impl ElimOffsets {
    pub fn new(layout: &Layout) -> Self {
        let mut vinv = Vec::with_capacity(layout.eliminated.len());
        let mut vo = 0;
        for info in &layout.eliminated {
            vinv.push(vo);
            vo += info.size * info.size;
        }
        ElimOffsets { vinv, vinv_len: vo }
    }
}

/// Where the assembly's partial sums of S hold its block pairs: each pair (a ≤ b) of
/// reduced blocks one contiguous tile, size_a × size_b column-major (a diagonal pair the
/// whole square, of which S keeps the upper triangle), block column after block column,
/// in the order of S's rows. A point's update of a pair then writes one run of memory
/// instead of size_b pieces of S's columns, size_a × 8 bytes each, a column's length
/// apart (which is what the elimination waited for most). The tiles are gathered into
/// S's columns once per assembly, when the threads' partial sums are added.
///
/// The tile of row block a in block column b starts at `base[b] + off · size_b`, `off`
/// being a's offset in b's columns of S (`Layout::pair_pos`): the tiles of a column
/// follow each other as S's row blocks do.
struct TileLayout {
    /// Start of each block column's tiles.
    base: Vec<usize>,
    /// Entries of all tiles.
    len: usize,
    /// Per block column: its row blocks and their offsets in its columns (the diagonal
    /// block last), `rows[rows_ptr[b]..rows_ptr[b + 1]]`.
    rows_ptr: Vec<usize>,
    rows: Vec<(usize, usize)>,
}

impl TileLayout {
    /// From S's pattern (each block column's first column lists its row blocks).
    fn new(layout: &Layout) -> Result<TileLayout, AdjustError> {
        let bad = || AdjustError::Numerical("internal: S's pattern is not block-shaped".into());
        let red = &layout.reduced;
        let mut t = TileLayout {
            base: Vec::with_capacity(red.len()),
            len: 0,
            rows_ptr: vec![0],
            rows: Vec::new(),
        };
        for (b, info) in red.iter().enumerate() {
            let j0 = info.offset;
            let (from, to) = (layout.col_ptr[j0], layout.col_ptr[j0 + 1]);
            let mut i = from;
            while i < to {
                let r = layout.row_idx[i];
                let a = red.partition_point(|x| x.offset + x.size <= r);
                let ai = red.get(a).filter(|ai| ai.offset == r).ok_or_else(bad)?;
                t.rows.push((a, i - from));
                i += if a == b { 1 } else { ai.size };
            }
            match t.rows.last() {
                Some(&(a, off)) if a == b && i == to => {
                    t.base.push(t.len);
                    t.len += (off + info.size) * info.size;
                }
                _ => return Err(bad()),
            }
            t.rows_ptr.push(t.rows.len());
        }
        Ok(t)
    }

    /// Start of the tile of the row block at offset `off` in block column b.
    #[inline]
    fn start(&self, layout: &Layout, b: usize, off: u32) -> usize {
        self.base[b] + off as usize * layout.reduced[b].size
    }

    /// Start of block b's diagonal tile.
    fn diagonal(&self, layout: &Layout, b: usize) -> Option<usize> {
        let &(a, off) = self.rows[..self.rows_ptr[b + 1]].last()?;
        (a == b).then(|| self.base[b] + off * layout.reduced[b].size)
    }
}

/// One eliminated block's W_cp = Σ_k J̃_kcᵀ J̃_kp, for each of its cameras c (in
/// `Layout::elim_cams` order) row-major size_c × t, one after the other; `off[i]` is where
/// camera i's block starts (and `off[cams]` the total).
#[derive(Default)]
pub(crate) struct CouplingBlocks {
    pub w: Vec<f64>,
    pub off: Vec<usize>,
}

impl CouplingBlocks {
    /// Zeroed storage for eliminated block p (of size t).
    fn reset(&mut self, layout: &Layout, p: usize, t: usize) {
        self.off.clear();
        self.off.push(0);
        let mut o = 0;
        for &c in layout.elim_cams(p) {
            o += layout.reduced[c].size * t;
            self.off.push(o);
        }
        self.w.clear();
        self.w.resize(o, 0.0);
    }

    /// W_cp += J̃_cᵀ J̃_p of observation k for each of its reduced blocks c (`jk` its
    /// Jacobian storage, `jp` in it the m × t Jacobian of block p). False if one of them is
    /// not among p's cameras, or its slices do not have the sizes they claim (a layout that
    /// contradicts itself).
    #[inline(always)]
    fn add<const T: usize>(
        &mut self,
        layout: &Layout,
        (k, p, t): (usize, usize, usize),
        jk: &[f64],
        jp: &[f64],
    ) -> bool {
        let cams = layout.elim_cams(p);
        let rl = &layout.residuals[k];
        let m = rl.m;
        for (c, jc) in reduced_jac_of(layout, rl, jk) {
            let Ok(local) = cams.binary_search(&c) else {
                return false;
            };
            let sc = layout.reduced[c].size;
            let w = &mut self.w[self.off[local]..self.off[local] + sc * t];
            if T == 3 && sc == 6 && m == 2 {
                // An image observation of a point: the fixed-size product, same order.
                if !add_atb_2x6x3(w, jc, jp) {
                    return false;
                }
                continue;
            }
            for i in 0..m {
                let (jr, pr) = (&jc[i * sc..(i + 1) * sc], &jp[i * t..(i + 1) * t]);
                for (r, &a) in jr.iter().enumerate() {
                    for l in 0..t {
                        w[r * t + l] += a * pr[l];
                    }
                }
            }
        }
        true
    }

    /// W of eliminated block p, recomputed from the Jacobians of its observations (the
    /// same sums in the same order as the assembly's): the evaluation's, or, once those
    /// are freed, evaluated afresh for p's observations at the problem's current values
    /// (the evaluation's own code, so the same values at the same point).
    pub fn compute(
        &mut self,
        layout: &Layout,
        source: JacobianSource,
        p: usize,
    ) -> Result<(), AdjustError> {
        let t = layout.eliminated[p].size;
        self.reset(layout, p, t);
        let mut scratch = BlockScratch::default();
        // Without derived quantities: the models compute them, to the same values.
        let derived = Derived::default();
        let (mut e, mut fresh) = (Vec::new(), Vec::new());
        for &k in layout.elim_residuals(p) {
            let rl = &layout.residuals[k];
            let jk: &[f64] = match source {
                JacobianSource::Stored(ev) => &ev.j[rl.j_offset..],
                JacobianSource::Evaluate(problem) => {
                    e.clear();
                    e.resize(rl.m, 0.0);
                    fresh.clear();
                    fresh.resize(layout.jac_len_of(rl), 0.0);
                    evaluate_block(
                        problem,
                        layout,
                        &derived,
                        rl,
                        &mut e,
                        Some(&mut fresh),
                        &mut scratch,
                    )?;
                    &fresh
                }
            };
            let jp = eliminated_jac_of(layout, rl, jk, p, t)?;
            // A point (t = 3) takes the fixed-size product where its shapes allow.
            let added = if t == 3 {
                self.add::<3>(layout, (k, p, t), jk, jp)
            } else {
                self.add::<0>(layout, (k, p, t), jk, jp)
            };
            if !added {
                return Err(camera_missing());
            }
        }
        Ok(())
    }
}

/// Where [`CouplingBlocks::compute`] takes the Jacobians from.
#[derive(Clone, Copy)]
pub(crate) enum JacobianSource<'a> {
    /// An evaluation that kept them.
    Stored(&'a Evaluation),
    /// Evaluated again from the problem, observation by observation.
    Evaluate(&'a Problem),
}

/// A fixed-size kernel given slices of other sizes (a layout that contradicts itself).
fn kernel_sizes() -> AdjustError {
    AdjustError::Numerical("internal: block sizes of a fixed-size kernel".into())
}

fn camera_missing() -> AdjustError {
    AdjustError::Numerical("internal: camera missing".into())
}

/// The m × t Jacobian with respect to eliminated block p of observation `rl`, in its
/// Jacobian storage `jk`.
fn eliminated_jac_of<'a>(
    layout: &Layout,
    rl: &ResLayout,
    jk: &'a [f64],
    p: usize,
    t: usize,
) -> Result<&'a [f64], AdjustError> {
    let fp = layout
        .free_of(rl)
        .iter()
        .find(|f| f.role == Role::Eliminated(p))
        .ok_or_else(|| AdjustError::Numerical("internal: eliminated block missing".into()))?;
    let start = fp.jac_offset();
    Ok(&jk[start..start + rl.m * t])
}

/// An image observation of point p (of size t = 3): two free blocks, the exterior
/// orientation of [`image_observation_eo`] and the point. The camera's position among
/// the point's cameras `cams` (tried at `hint` first: a point's observations usually
/// come in its cameras' order), and the 2 × 6 and 2 × 3 Jacobians in its storage `jk`.
/// None for any other observation.
#[inline(always)]
fn image_observation<'a>(
    layout: &Layout,
    rl: &ResLayout,
    jk: &'a [f64],
    (p, t): (usize, usize),
    cams: &[usize],
    hint: usize,
) -> Option<(usize, &'a [f64; 12], &'a [f64; 6])> {
    let [a, b] = layout.free_of(rl) else {
        return None;
    };
    let fp = [a, b].into_iter().find(|f| f.role == Role::Eliminated(p))?;
    if t != 3 || fp.tangent() != 3 {
        return None;
    }
    let (c, jc) = image_observation_eo(layout, rl, jk)?;
    let local = if cams.get(hint) == Some(&c) {
        hint
    } else {
        cams.binary_search(&c).ok()?
    };
    let jp = jk.get(fp.jac_offset()..fp.jac_offset() + 6)?;
    Some((local, jc, jp.try_into().ok()?))
}

/// V += J̃_pᵀ J̃_p, b_p −= J̃_pᵀ ẽ and W_cp += J̃_cᵀ J̃_p of a two-row observation of a
/// point (V 3 × 3 and W 6 × 3 row-major, J̃_c 2 × 6 and J̃_p 2 × 3), entry by entry in
/// the order of the general loop of [`eliminate_one`] and [`CouplingBlocks::add`]. False, and
/// nothing changed, if a slice does not have its size.
#[inline(always)]
fn add_image_observation(
    v: &mut [f64],
    bp: Option<&mut [f64]>,
    w: Option<&mut [f64]>,
    (jc, jp): (&[f64; 12], &[f64; 6]),
    e: &[f64],
) -> bool {
    let (Ok(v), Some(Ok(bp)), Some(w), Ok(e)) = (
        <&mut [f64; 9]>::try_from(v),
        bp.map(<&mut [f64; 3]>::try_from),
        w.filter(|w| w.len() == 18),
        <&[f64; 2]>::try_from(e),
    ) else {
        return false;
    };
    for i in 0..2 {
        let row = [jp[i * 3], jp[i * 3 + 1], jp[i * 3 + 2]];
        for a in 0..3 {
            bp[a] -= row[a] * e[i];
            for c in 0..3 {
                v[a * 3 + c] += row[a] * row[c];
            }
        }
    }
    add_atb_2x6x3(w, jc, jp)
}

/// The (damped) normal equations after elimination.
#[derive(Default)]
pub(crate) struct Assembled {
    /// Values of S, upper CSC in the layout's pattern.
    pub s: Vec<f64>,
    /// Right-hand side of the reduced system (after elimination).
    pub rhs: Vec<f64>,
    /// b = −J̃ᵀẽ of the reduced and eliminated blocks (before elimination).
    pub b_red: Vec<f64>,
    pub b_elim: Vec<f64>,
    /// Undamped diagonals of U and V.
    pub d_red: Vec<f64>,
    pub d_elim: Vec<f64>,
    /// V_p⁻¹ (damped).
    pub vinv: Vec<f64>,
    /// Per-thread partial sums, kept for the next assembly.
    partials: Vec<Partial>,
}

/// Adds aᵀb of two Jacobian blocks into the tile of block pair (ca, cb) (a ≤ b after
/// ordering; the upper triangle of a diagonal one).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn add_pair(
    (layout, tiles): (&Layout, &TileLayout),
    s: &mut [f64],
    off: u32,
    ca: usize,
    cb: usize,
    ja: &[f64],
    jb: &[f64],
    m: usize,
    sign: f64,
    tmp: &mut Vec<f64>,
) {
    // Ordered so that the row block precedes the column block.
    let (ra, rb, ja, jb) = if ca <= cb {
        (ca, cb, ja, jb)
    } else {
        (cb, ca, jb, ja)
    };
    let (pa, pb) = (layout.reduced[ra].size, layout.reduced[rb].size);
    tmp.clear();
    tmp.resize(pa * pb, 0.0);
    atb_add(ja, jb, m, pa, pb, tmp);
    let tile = tiles.start(layout, rb, off);
    for q in 0..pb {
        let base = tile + q * pa;
        let rows = if ra == rb { q + 1 } else { pa };
        for p in 0..rows {
            s[base + p] += sign * tmp[p * pb + q];
        }
    }
}

fn reduced_jac<'a>(
    layout: &'a Layout,
    ev: &'a Evaluation,
    k: usize,
) -> impl Iterator<Item = (usize, &'a [f64])> + 'a {
    let rl = &layout.residuals[k];
    reduced_jac_of(layout, rl, &ev.j[rl.j_offset..])
}

/// The reduced blocks of observation `rl` and their Jacobians, in its Jacobian storage
/// `jk`.
fn reduced_jac_of<'a>(
    layout: &'a Layout,
    rl: &'a ResLayout,
    jk: &'a [f64],
) -> impl Iterator<Item = (usize, &'a [f64])> + 'a {
    let m = rl.m;
    layout.free_of(rl).iter().filter_map(move |f| match f.role {
        Role::Reduced(c) => {
            let start = f.jac_offset();
            Some((c, &jk[start..start + m * f.tangent()]))
        }
        _ => None,
    })
}

/// Thread-local accumulators of one assembly chunk.
#[derive(Default)]
struct Partial {
    s: Vec<f64>,
    rhs: Vec<f64>,
    b_red: Vec<f64>,
    /// diag(U): the direct contributions only, for Marquardt's scaling.
    d_red: Vec<f64>,
    /// The 6 × 6 diagonal blocks of S that image observations of an exterior orientation
    /// update — their J̃_cᵀ J̃_c and the points' −Y_c W_cᵀ —, [`BLOCK_6`] entries per
    /// reduced block (column-major), added into the blocks' diagonal tiles in `s` once at
    /// the end of the chunk (S takes their upper triangles): summed here they stay in
    /// cache, where the tiles, visited in the observations' order (point by point), do
    /// not. Whole columns are kept so that the points' updates take the same six-row
    /// kernel as the blocks off the diagonal.
    diagonal_blocks_6x6: Vec<f64>,
}

/// Entries of a 6 × 6 block.
const BLOCK_6: usize = 36;

/// Direct contributions J̃_cᵀ J̃_c' and b_c of observations `range` (all observations,
/// including those that also touch an eliminated block).
#[inline(always)]
fn assemble_direct(
    (layout, tiles): (&Layout, &TileLayout),
    ev: &Evaluation,
    range: std::ops::Range<usize>,
    part: &mut Partial,
) {
    let mut tmp = Vec::new();
    let mut blocks: Vec<(usize, &[f64])> = Vec::with_capacity(8);
    for k in range {
        let rl = &layout.residuals[k];
        let m = rl.m;
        let e = &ev.e[rl.e_offset..rl.e_offset + m];
        if let Some((c, jc)) = image_observation_eo(layout, rl, &ev.j[rl.j_offset..]) {
            // An image observation: its exterior orientation alone, fixed sizes, the same
            // sums in the same order as the general loop below.
            let o = layout.reduced[c].offset;
            if let (Some(u), Some(b), Some(d), Ok(e)) = (
                part.diagonal_blocks_6x6
                    .get_mut(c * BLOCK_6..(c + 1) * BLOCK_6),
                part.b_red.get_mut(o..o + 6),
                part.d_red.get_mut(o..o + 6),
                <&[f64; 2]>::try_from(e),
            ) {
                if add_gram_upper_2x6(u, |q| 6 * q, jc) {
                    for (r, &ev_) in e.iter().enumerate() {
                        for q in 0..6 {
                            let j = jc[r * 6 + q];
                            b[q] -= j * ev_;
                            d[q] += j * j;
                        }
                    }
                    continue;
                }
            }
        }
        blocks.clear();
        blocks.extend(reduced_jac(layout, ev, k));
        let mut pi = rl.pair_start();
        for (i, &(ca, ja)) in blocks.iter().enumerate() {
            for &(cb, jb) in &blocks[i..] {
                let off = layout.pair_pos[pi];
                pi += 1;
                // An image observation's exterior orientation: the fixed-size kernel, into
                // its block in `diagonal_blocks_6x6`.
                if ca == cb
                    && m == 2
                    && layout.reduced[ca].size == 6
                    && part
                        .diagonal_blocks_6x6
                        .get_mut(ca * BLOCK_6..(ca + 1) * BLOCK_6)
                        .is_some_and(|u| add_gram_upper_2x6(u, |q| 6 * q, ja))
                {
                    continue;
                }
                let lt = (layout, tiles);
                add_pair(lt, &mut part.s, off, ca, cb, ja, jb, m, 1.0, &mut tmp);
            }
            let info = layout.reduced[ca];
            let b = &mut part.b_red[info.offset..info.offset + info.size];
            let d = &mut part.d_red[info.offset..info.offset + info.size];
            for (r, &ev_) in e.iter().enumerate() {
                let row = &ja[r * info.size..(r + 1) * info.size];
                for (q, (bq, dq)) in b.iter_mut().zip(d.iter_mut()).enumerate() {
                    *bq -= row[q] * ev_;
                    *dq += row[q] * row[q];
                }
            }
        }
    }
}

/// An observation of two rows whose only reduced block is an exterior orientation (6
/// components; an image observation of a point, eliminated or held): that block and its
/// 2 × 6 Jacobian in the observation's storage `jk`.
#[inline(always)]
fn image_observation_eo<'a>(
    layout: &Layout,
    rl: &ResLayout,
    jk: &'a [f64],
) -> Option<(usize, &'a [f64; 12])> {
    if rl.m != 2 {
        return None;
    }
    let mut found = None;
    for f in layout.free_of(rl) {
        if let Role::Reduced(c) = f.role {
            if found.is_some() || f.tangent() != 6 || layout.reduced.get(c)?.size != 6 {
                return None;
            }
            found = Some((c, f.jac_offset()));
        }
    }
    let (c, at) = found?;
    let jc = jk.get(at..at + 12)?;
    Some((c, jc.try_into().ok()?))
}

/// Adds the blocks `part.diagonal_blocks_6x6` into the diagonal tiles of the partial sum (`part.s`).
#[inline(always)]
fn add_diagonal_6(layout: &Layout, tiles: &TileLayout, part: &mut Partial) {
    for (c, u) in part.diagonal_blocks_6x6.chunks_exact(BLOCK_6).enumerate() {
        let Some(info) = layout.reduced.get(c) else {
            break;
        };
        if info.size != 6 || u.iter().all(|&v| v == 0.0) {
            continue;
        }
        let Some(at) = tiles.diagonal(layout, c) else {
            continue;
        };
        for (sv, uv) in part.s[at..at + BLOCK_6].iter_mut().zip(u) {
            *sv += uv;
        }
    }
}

/// S(c, c) += J̃_cᵀ J̃_c of a two-row observation of a 6-component block c, its upper
/// triangle into storage column by column (column q's rows from `col(q)`: 6 q in a block
/// of `diagonal_blocks_6x6`), each entry's two products added as [`add_pair`] adds them.
/// False, and nothing changed, if a slice is shorter than that.
#[inline(always)]
fn add_gram_upper_2x6(s: &mut [f64], col: impl Fn(usize) -> usize, j: &[f64]) -> bool {
    let Some(j) = j.get(..12).and_then(|j| <&[f64; 12]>::try_from(j).ok()) else {
        return false;
    };
    if (0..6).any(|q| col(q) + q + 1 > s.len()) {
        return false;
    }
    for q in 0..6 {
        let c = col(q);
        let (a, b) = (j[q], j[6 + q]);
        for (p, sv) in s[c..c + q + 1].iter_mut().enumerate() {
            *sv += j[p] * a + j[6 + p] * b;
        }
    }
    true
}

/// Where one chunk's eliminated-block storage starts (V⁻¹, W, b_p offsets of its first block).
#[derive(Clone, Copy)]
struct ChunkBase {
    vinv: usize,
    b: usize,
}

/// The slices one chunk of eliminated blocks writes.
struct ElimOut<'a> {
    vinv: &'a mut [f64],
    b: &'a mut [f64],
    d: &'a mut [f64],
}

/// Elimination of the eliminated blocks `range`: V_p⁻¹, b_p into their slices;
/// S −= W V⁻¹ Wᵀ and rhs −= W V⁻¹ b_p into the partial sums. Points (t = 3) take a
/// kernel compiled for that size; other sizes the same code with t at run time.
#[inline(always)]
fn assemble_eliminated(
    (problem, sys, ev, lambda): (&Problem, &System, &Evaluation, f64),
    range: std::ops::Range<usize>,
    part: &mut Partial,
    out: ElimOut,
) -> Result<(), AdjustError> {
    let (layout, offs) = (&sys.layout, &sys.offs);
    let base = match layout.eliminated.get(range.start) {
        Some(info) => ChunkBase {
            vinv: offs.vinv[range.start],
            b: info.offset,
        },
        None => return Ok(()),
    };
    let mut out = out;
    let mut ys: Vec<f64> = Vec::new();
    let mut w = CouplingBlocks::default();
    for p in range {
        let args = (problem, sys, ev, lambda);
        let scratch = (&mut w, &mut ys);
        if layout.eliminated[p].size == 3 {
            eliminate_one::<3>(args, p, base, part, &mut out, scratch)?;
        } else {
            eliminate_one::<0>(args, p, base, part, &mut out, scratch)?;
        }
    }
    Ok(())
}

/// The elimination of block p, of size T (or, with T = 0, its size at run time).
#[inline(always)]
fn eliminate_one<const T: usize>(
    (problem, sys, ev, lambda): (&Problem, &System, &Evaluation, f64),
    p: usize,
    base: ChunkBase,
    part: &mut Partial,
    out: &mut ElimOut,
    (pw, ys): (&mut CouplingBlocks, &mut Vec<f64>),
) -> Result<(), AdjustError> {
    let (layout, offs, tiles) = (&sys.layout, &sys.offs, &sys.tiles);
    let info = layout.eliminated[p];
    let t = if T > 0 { T } else { info.size };
    let cams = layout.elim_cams(p);
    pw.reset(layout, p, t);
    let mut v = [0.0f64; 81];
    let v = &mut v[..t * t];
    let bo = info.offset - base.b;
    let mut hint = 0;
    for &k in layout.elim_residuals(p) {
        let rl = &layout.residuals[k];
        let m = rl.m;
        let e = &ev.e[rl.e_offset..rl.e_offset + m];
        let jk = &ev.j[rl.j_offset..];
        // An image observation: fixed-size kernels, the same sums in the same order.
        if let Some((local, jc, jp)) = image_observation(layout, rl, jk, (p, t), cams, hint) {
            let wo = pw.off[local];
            let (bp, w) = (out.b.get_mut(bo..bo + 3), pw.w.get_mut(wo..wo + 18));
            if !add_image_observation(v, bp, w, (jc, jp), e) {
                return Err(kernel_sizes());
            }
            hint = local + 1;
            continue;
        }
        let jp = eliminated_jac_of(layout, rl, jk, p, t)?;
        let bp = &mut out.b[bo..bo + t];
        for i in 0..m {
            let row = &jp[i * t..(i + 1) * t];
            for a in 0..t {
                bp[a] -= row[a] * e[i];
                for c in 0..t {
                    v[a * t + c] += row[a] * row[c];
                }
            }
        }
        if !pw.add::<T>(layout, (k, p, t), jk, jp) {
            return Err(camera_missing());
        }
    }
    for q in 0..t {
        out.d[bo + q] = v[q * t + q];
        v[q * t + q] *= 1.0 + lambda;
    }
    let vo = offs.vinv[p] - base.vinv;
    let vinv = &mut out.vinv[vo..vo + t * t];
    if !spd_inverse_into(v, t, vinv) {
        return Err(AdjustError::RankDefect {
            blocks: vec![problem.blocks[info.param].name.clone()],
            detail: format!(
                "its normal matrix is singular: the block is determined by too few or degenerate observations ({} observation block(s))",
                layout.elim_residuals(p).len()
            ),
        });
    }
    let vinv: &[f64] = vinv;
    // Y_c = W_c V⁻¹, stored transposed (t × size_c) per camera at the W offsets: the
    // updates of S below then run along contiguous rows of both Yᵀ and S's columns.
    ys.clear();
    for (i, &c) in cams.iter().enumerate() {
        let sc = layout.reduced[c].size;
        let wo = pw.off[i];
        let w = &pw.w[wo..wo + sc * t];
        if T == 3 && sc == 6 {
            if !push_y_6x3(ys, w, vinv) {
                return Err(kernel_sizes());
            }
            continue;
        }
        for l in 0..t {
            for r in 0..sc {
                let mut acc = 0.0;
                for k in 0..t {
                    acc += w[r * t + k] * vinv[k * t + l];
                }
                ys.push(acc);
            }
        }
    }
    let bp = &out.b[bo..bo + t];
    let mut pi = layout.elim_pairs[p].0;
    for (i, &ca) in cams.iter().enumerate() {
        let sa = layout.reduced[ca].size;
        let yo = pw.off[i];
        let yt = &ys[yo..yo + sa * t];
        for (jj, &cb) in cams.iter().enumerate().skip(i) {
            let sb = layout.reduced[cb].size;
            let wo = pw.off[jj];
            let w = &pw.w[wo..wo + sb * t];
            let off = layout.pair_pos[pi];
            pi += 1;
            // S(ca, cb) −= Y_a W_bᵀ, into the pair's tile (ca ≤ cb).
            let tile = tiles.start(layout, cb, off);
            if T == 3 && sa == 6 && sb == 6 {
                // Exterior orientations of a point: a fixed-size kernel, column by
                // column, into the tile or, for a diagonal block, its block of `diagonal_blocks_6x6`.
                let block = if ca == cb {
                    part.diagonal_blocks_6x6
                        .get_mut(ca * BLOCK_6..(ca + 1) * BLOCK_6)
                } else {
                    part.s.get_mut(tile..tile + BLOCK_6)
                };
                if !block.is_some_and(|u| sub_block_6x6(u, yt, w)) {
                    return Err(kernel_sizes());
                }
                continue;
            }
            for q in 0..sb {
                let col = tile + q * sa;
                let rows = if ca == cb { q + 1 } else { sa };
                let wq = &w[q * t..(q + 1) * t];
                let sc = &mut part.s[col..col + rows];
                for k in 0..t {
                    let (yk, wk) = (&yt[k * sa..k * sa + rows], wq[k]);
                    for (sv, &yv) in sc.iter_mut().zip(yk) {
                        *sv -= yv * wk;
                    }
                }
            }
        }
        let oa = layout.reduced[ca].offset;
        let rhs = &mut part.rhs[oa..oa + sa];
        if T == 3 && sub_rhs_6x3(rhs, yt, bp) {
            continue;
        }
        for k in 0..t {
            for (rv, &yv) in rhs.iter_mut().zip(&yt[k * sa..(k + 1) * sa]) {
                *rv -= yv * bp[k];
            }
        }
    }
    Ok(())
}

/// rhs −= Y b_p for a point's exterior orientation (Yᵀ 3 × 6 row-major), term by term
/// in the order of the general loop. False, and nothing changed, if a slice does not
/// have its size.
#[inline(always)]
fn sub_rhs_6x3(rhs: &mut [f64], yt: &[f64], bp: &[f64]) -> bool {
    let (Ok(rhs), Ok(yt), Ok(bp)) = (
        <&mut [f64; 6]>::try_from(rhs),
        <&[f64; 18]>::try_from(yt),
        <&[f64; 3]>::try_from(bp),
    ) else {
        return false;
    };
    for k in 0..3 {
        for r in 0..6 {
            rhs[r] -= yt[k * 6 + r] * bp[k];
        }
    }
    true
}

/// W (6 × 3, row-major) += J_cᵀ J_p of one image observation (J_c 2 × 6, J_p 2 × 3,
/// row-major), row by row of the observation as the general loop adds them.
#[inline(always)]
fn add_atb_2x6x3(w: &mut [f64], jc: &[f64], jp: &[f64]) -> bool {
    let (Ok(w), Some(jc), Some(jp)) = (
        <&mut [f64; 18]>::try_from(w),
        jc.get(..12).and_then(|j| <&[f64; 12]>::try_from(j).ok()),
        jp.get(..6).and_then(|j| <&[f64; 6]>::try_from(j).ok()),
    ) else {
        return false;
    };
    for i in 0..2 {
        for r in 0..6 {
            let a = jc[i * 6 + r];
            for l in 0..3 {
                w[r * 3 + l] += a * jp[i * 3 + l];
            }
        }
    }
    true
}

/// Appends Yᵀ = (W V⁻¹)ᵀ (3 × 6, row-major) of a 6 × 3 W and a 3 × 3 V⁻¹, each entry
/// summed over k in order as the general loop sums it.
#[inline(always)]
fn push_y_6x3(ys: &mut Vec<f64>, w: &[f64], vinv: &[f64]) -> bool {
    let (Ok(w), Some(vi)) = (
        <&[f64; 18]>::try_from(w),
        vinv.get(..9).and_then(|v| <&[f64; 9]>::try_from(v).ok()),
    ) else {
        return false;
    };
    // W's columns, contiguous: each row of Yᵀ is then a sum of three whole columns.
    let wc: [[f64; 6]; 3] = std::array::from_fn(|k| std::array::from_fn(|r| w[r * 3 + k]));
    let mut y = [0.0f64; 18];
    for l in 0..3 {
        for r in 0..6 {
            let mut acc = 0.0;
            for (k, col) in wc.iter().enumerate() {
                acc += col[r] * vi[k * 3 + l];
            }
            y[l * 6 + r] = acc;
        }
    }
    ys.extend_from_slice(&y);
    true
}

/// u −= Y Wᵀ for a 6 × 6 block (column-major), column by column with
/// [`sub_column_6x3`], W 6 × 3 row-major. False, and nothing changed, if a slice is
/// shorter than that (the column kernel takes fixed-size arrays, with no checks of its
/// own).
#[inline(always)]
fn sub_block_6x6(u: &mut [f64], yt: &[f64], w: &[f64]) -> bool {
    let (Some(u), Some(yt), Some(w)) = (
        u.get_mut(..BLOCK_6),
        yt.get(..18).and_then(|y| <&[f64; 18]>::try_from(y).ok()),
        w.get(..18),
    ) else {
        return false;
    };
    for (col, wq) in u.chunks_exact_mut(6).zip(w.chunks_exact(3)) {
        if let (Ok(col), Ok(wq)) = (<&mut [f64; 6]>::try_from(col), <&[f64; 3]>::try_from(wq)) {
            sub_column_6x3(col, yt, wq);
        }
    }
    true
}

/// s −= Σ_k Y[k] w[k] for a column of 6 rows of a 6 × 6 block of S, with Yᵀ 3 × 6
/// row-major: the three products summed first, then subtracted (independent of s until
/// the last operation, so the loads of s, which miss the cache most, wait for nothing).
#[inline(always)]
fn sub_column_6x3(s: &mut [f64; 6], yt: &[f64; 18], w: &[f64; 3]) {
    for r in 0..6 {
        s[r] -= yt[r] * w[0] + yt[6 + r] * w[1] + yt[12 + r] * w[2];
    }
}

/// One chunk of an assembly: the direct contributions of observations `ranges.0`, the
/// elimination of blocks `ranges.1`, the diagonal blocks into the tiles. Run through
/// [`pulp::Arch::dispatch`], its kernels (all inlined) are compiled for AVX2 as well and
/// take that code where the processor has it: the same operations in the same order,
/// so the same bits as the baseline code.
struct Chunk<'a, 'o> {
    args: (&'a Problem, &'a System, &'a Evaluation, f64),
    ranges: (std::ops::Range<usize>, std::ops::Range<usize>),
    part: &'a mut Partial,
    out: ElimOut<'o>,
}

impl pulp::WithSimd for Chunk<'_, '_> {
    type Output = Result<(), AdjustError>;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Self::Output {
        let Chunk {
            args,
            ranges,
            part,
            out,
        } = self;
        let (layout, tiles) = (&args.1.layout, &args.1.tiles);
        assemble_direct((layout, tiles), args.2, ranges.0, part);
        assemble_eliminated(args, ranges.1, part, out)?;
        add_diagonal_6(layout, tiles, part);
        Ok(())
    }
}

/// Assembles S and its right-hand side at damping λ, eliminating the eliminable blocks.
/// Observations and eliminated blocks are processed in parallel chunks with
/// thread-local sums of S, in [`TileLayout`].
fn assemble(
    problem: &Problem,
    sys: &System,
    ev: &Evaluation,
    lambda: f64,
    a: &mut Assembled,
) -> Result<(), AdjustError> {
    let (layout, offs, tiles) = (&sys.layout, &sys.offs, &sys.tiles);
    let nnz = layout.row_idx.len();
    let n = layout.n;
    let ne = layout.n_eliminated;
    let nel = layout.eliminated.len();
    let nres = layout.residuals.len();
    let threads = rayon::current_num_threads().max(1);
    zeroed(&mut a.rhs, n);
    zeroed(&mut a.b_red, n);
    zeroed(&mut a.b_elim, ne);
    zeroed(&mut a.d_red, n);
    zeroed(&mut a.d_elim, ne);
    zeroed(&mut a.vinv, offs.vinv_len);
    let chunks = threads;
    let arch = pulp::Arch::new();
    let mut partials = std::mem::take(&mut a.partials);
    partials.resize_with(chunks, Partial::default);
    let res_bounds: Vec<usize> = (0..=chunks).map(|i| i * nres / chunks).collect();
    let el_bounds: Vec<usize> = (0..=chunks).map(|i| i * nel / chunks).collect();
    let at =
        |p: usize, f: &dyn Fn(usize) -> usize, total: usize| if p < nel { f(p) } else { total };
    let vb: Vec<usize> = el_bounds
        .iter()
        .map(|&p| at(p, &|p| offs.vinv[p], offs.vinv_len))
        .collect();
    let bb: Vec<usize> = el_bounds
        .iter()
        .map(|&p| at(p, &|p| layout.eliminated[p].offset, ne))
        .collect();
    let mut d_elim = std::mem::take(&mut a.d_elim);
    let vinv_parts = split_at_boundaries(&mut a.vinv, &vb);
    let b_parts = split_at_boundaries(&mut a.b_elim, &bb);
    let d_parts = split_at_boundaries(&mut d_elim, &bb);
    let jobs: Vec<_> = (0..chunks)
        .zip(partials.iter_mut())
        .zip(vinv_parts)
        .zip(b_parts)
        .zip(d_parts)
        .map(|((((i, part), v), b), d)| (i, part, v, b, d))
        .collect();
    let done: Result<Vec<()>, AdjustError> = jobs
        .into_par_iter()
        .map(|(i, part, vinv_out, b_out, d_out)| {
            // Each thread zeroes its own partial sums (in parallel, and its own pages).
            zeroed(&mut part.s, tiles.len);
            zeroed(&mut part.rhs, n);
            zeroed(&mut part.b_red, n);
            zeroed(&mut part.d_red, n);
            zeroed(
                &mut part.diagonal_blocks_6x6,
                layout.reduced.len() * BLOCK_6,
            );
            let res = res_bounds[i]..res_bounds[i + 1];
            let out = ElimOut {
                vinv: vinv_out,
                b: b_out,
                d: d_out,
            };
            let elim = el_bounds[i]..el_bounds[i + 1];
            arch.dispatch(Chunk {
                args: (problem, sys, ev, lambda),
                ranges: (res, elim),
                part,
                out,
            })
        })
        .collect();
    done?;
    gather_tiles((layout, tiles), &partials, &mut a.s, nnz, threads);
    for part in &partials {
        for (x, y) in a.d_red.iter_mut().zip(&part.d_red) {
            *x += y;
        }
        for (x, y) in a.rhs.iter_mut().zip(&part.rhs) {
            *x += y;
        }
        for (x, y) in a.b_red.iter_mut().zip(&part.b_red) {
            *x += y;
        }
    }
    a.d_elim = d_elim;
    a.partials = partials;
    for c in 0..n {
        a.rhs[c] += a.b_red[c];
        a.s[layout.col_ptr[c + 1] - 1] += lambda * a.d_red[c];
    }
    Ok(())
}

/// S = the sum of the chunks' partial sums, gathered from their tiles into S's columns,
/// in parallel over ranges of block columns (each entry summed in the chunks' order, as
/// a serial sum would).
fn gather_tiles(
    (layout, tiles): (&Layout, &TileLayout),
    partials: &[Partial],
    s: &mut Vec<f64>,
    nnz: usize,
    threads: usize,
) {
    if s.len() != nnz {
        zeroed(s, nnz);
    }
    let nb = layout.reduced.len();
    let groups = (4 * threads).min(nb).max(1);
    let first: Vec<usize> = (0..=groups).map(|g| g * nb / groups).collect();
    let bounds: Vec<usize> = first
        .iter()
        .map(|&b| {
            layout
                .reduced
                .get(b)
                .map_or(nnz, |i| layout.col_ptr[i.offset])
        })
        .collect();
    let pieces = split_at_boundaries(s, &bounds);
    pieces.into_par_iter().enumerate().for_each(|(g, out)| {
        let origin = bounds[g];
        for b in first[g]..first[g + 1] {
            let info = layout.reduced[b];
            let rows = &tiles.rows[tiles.rows_ptr[b]..tiles.rows_ptr[b + 1]];
            for q in 0..info.size {
                let col = layout.col_ptr[info.offset + q] - origin;
                for &(a, off) in rows {
                    let sa = layout.reduced[a].size;
                    let len = if a == b { q + 1 } else { sa };
                    let tile = tiles.base[b] + off * info.size + q * sa;
                    let dst = &mut out[col + off..col + off + len];
                    dst.fill(0.0);
                    for part in partials {
                        for (x, y) in dst.iter_mut().zip(&part.s[tile..tile + len]) {
                            *x += y;
                        }
                    }
                }
            }
        }
    });
}

/// δp = V⁻¹ (bp − Σ_c W_cᵀ δc), block by block in parallel, with Σ_c W_cᵀ δc =
/// Σ_k J̃_kpᵀ (Σ_c J̃_kc δc) formed observation by observation from the stored Jacobians
/// (W itself is not needed: half the products of forming it).
fn back_substitute(
    layout: &Layout,
    offs: &ElimOffsets,
    ev: &Evaluation,
    a: &Assembled,
    dc: &[f64],
) -> Result<Vec<f64>, AdjustError> {
    let mut dp = vec![0.0; layout.n_eliminated];
    let bounds: Vec<usize> = layout
        .eliminated
        .iter()
        .map(|b| b.offset)
        .chain(std::iter::once(layout.n_eliminated))
        .collect();
    let pieces = split_at_boundaries(&mut dp, &bounds);
    let pieces: Vec<(usize, &mut [f64])> = pieces.into_iter().enumerate().collect();
    let per_chunk = pieces
        .len()
        .div_ceil(4 * rayon::current_num_threads().max(1))
        .max(1);
    pieces
        .into_par_iter()
        .chunks(per_chunk)
        .try_for_each(|chunk| {
            let mut u = Vec::new();
            for (p, out) in chunk {
                let info = layout.eliminated[p];
                let t = info.size;
                let mut r = [0.0f64; 9];
                let r = &mut r[..t];
                r.copy_from_slice(&a.b_elim[info.offset..info.offset + t]);
                // r −= Σ_c W_cpᵀ Δc_c = Σ_k J̃_kpᵀ (Σ_c J̃_kc Δc_c), observation by observation.
                let (cams, mut hint) = (layout.elim_cams(p), 0);
                for &k in layout.elim_residuals(p) {
                    let rl = &layout.residuals[k];
                    let jk = &ev.j[rl.j_offset..];
                    let image = image_observation(layout, rl, jk, (p, t), cams, hint);
                    if let Some((local, jc, jp)) = image {
                        // An image observation: fixed sizes, the same sums in the same order.
                        let ci = layout.reduced[cams[local]];
                        let (Some(d), Ok(r)) = (
                            dc.get(ci.offset..ci.offset + 6),
                            <&mut [f64; 3]>::try_from(&mut *r),
                        ) else {
                            return Err(kernel_sizes());
                        };
                        let mut u = [0.0f64; 2];
                        for (uv, row) in u.iter_mut().zip(jc.chunks_exact(6)) {
                            *uv += row.iter().zip(d).map(|(j, d)| j * d).sum::<f64>();
                        }
                        for (row, &uv) in jp.chunks_exact(3).zip(&u) {
                            for (rv, &j) in r.iter_mut().zip(row) {
                                *rv -= j * uv;
                            }
                        }
                        hint = local + 1;
                        continue;
                    }
                    let jp = eliminated_jac_of(layout, rl, jk, p, t)?;
                    u.clear();
                    u.resize(rl.m, 0.0);
                    for (c, jc) in reduced_jac_of(layout, rl, jk) {
                        let ci = layout.reduced[c];
                        let d = &dc[ci.offset..ci.offset + ci.size];
                        for (uv, row) in u.iter_mut().zip(jc.chunks_exact(ci.size)) {
                            *uv += row.iter().zip(d).map(|(j, d)| j * d).sum::<f64>();
                        }
                    }
                    for (row, &uv) in jp.chunks_exact(t).zip(&u) {
                        for (rv, &j) in r.iter_mut().zip(row) {
                            *rv -= j * uv;
                        }
                    }
                }
                let vinv = &a.vinv[offs.vinv[p]..offs.vinv[p] + t * t];
                for (k, o) in out.iter_mut().enumerate() {
                    *o = (0..t).map(|l| vinv[k * t + l] * r[l]).sum();
                }
            }
            Ok(())
        })?;
    Ok(dp)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::adjust::problem::{Model, Noise};
    use std::sync::Arc;

    /// One residual, the sum of every component of its blocks (sizes as given).
    struct Sum(Vec<usize>);
    impl Model for Sum {
        fn residual_count(&self) -> usize {
            1
        }
        fn parameter_sizes(&self) -> &[usize] {
            &self.0
        }
        fn evaluate(&self, p: &[&[f64]], r: &mut [f64], j: Option<&mut [f64]>) {
            r[0] = p.iter().flat_map(|b| b.iter()).sum();
            if let Some(j) = j {
                j.fill(1.0);
            }
        }
    }

    #[test]
    fn every_entry_of_s_has_its_own_tile_entry_and_is_gathered_from_it() {
        // Blocks of sizes 2, 3, 2 and 1 coupled in pairs (the last to three others).
        let sizes = [2usize, 3, 2, 1];
        let mut prob = Problem::new();
        let ids: Vec<_> = sizes
            .iter()
            .enumerate()
            .map(|(i, &s)| prob.add_block(format!("b{i}"), &vec![0.0; s]).unwrap())
            .collect();
        for (k, &(a, b)) in [(0, 1), (1, 2), (0, 3), (2, 3), (1, 3)].iter().enumerate() {
            let model = Arc::new(Sum(vec![sizes[a], sizes[b]]));
            let noise = Noise::Sigmas(vec![1.0]);
            prob.add_residual("obs", k as u64, model, &noise, &[ids[a], ids[b]])
                .unwrap();
        }
        let layout = Layout::build(&prob, false).unwrap();
        let tiles = TileLayout::new(&layout).unwrap();
        // Each pair's entry (row r of block a, column q of block b), written where the
        // kernels write it, as a code of its scalar row and column.
        let code = |i: usize, j: usize| (1000 * i + j) as f64;
        let mut part = Partial {
            s: vec![f64::NAN; tiles.len],
            ..Partial::default()
        };
        let mut written = vec![false; tiles.len];
        for (&(a, b), &off) in layout.pair_offset.iter() {
            let (ia, ib) = (layout.reduced[a as usize], layout.reduced[b as usize]);
            let tile = tiles.start(&layout, b as usize, off);
            for q in 0..ib.size {
                let rows = if a == b { q + 1 } else { ia.size };
                for r in 0..rows {
                    let at = tile + q * ia.size + r;
                    assert!(!written[at], "two entries of S share tile entry {at}");
                    written[at] = true;
                    part.s[at] = code(ia.offset + r, ib.offset + q);
                }
            }
        }
        let nnz = layout.row_idx.len();
        assert_eq!(written.iter().filter(|&&w| w).count(), nnz);
        let mut s = Vec::new();
        gather_tiles((&layout, &tiles), &[part], &mut s, nnz, 3);
        for j in 0..layout.n {
            let range = layout.col_ptr[j]..layout.col_ptr[j + 1];
            for (&v, &i) in s[range.clone()].iter().zip(&layout.row_idx[range]) {
                assert_eq!(v, code(i, j), "row {i} of column {j}");
            }
        }
    }
}
