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
//! seeing p. S is stored upper-triangular CSC with a pattern fixed for the solve; faer's
//! sparse Cholesky does the symbolic analysis once ([`System::new`]) and a numeric
//! factorisation per iteration. The plain path puts every block in the reduced system.
//!
//! Levenberg–Marquardt damping with Marquardt's scaling, N + λ diag(N), is applied to U and
//! to each V_p before elimination.

use super::dense::{atb_add, spd_inverse};
use super::evaluate::{evaluate, Evaluation};
use super::factor::{Factor, Factoriser};
use super::problem::Problem;
use super::rank::diagnose_defect;
use super::structure::{Layout, Role};
use super::AdjustError;
use rayon::prelude::*;

/// The normal equations of a problem: the block layout (reduced and eliminated blocks, the
/// pattern of S), the storage offsets of the eliminated blocks and the sparse Cholesky
/// factoriser with its symbolic analysis — built once, used by every iteration and by the
/// covariance pass.
pub(crate) struct System {
    pub layout: Layout,
    pub offs: ElimOffsets,
    pub fac: Factoriser,
}

impl System {
    /// Lays out the problem (`schur`: eliminate the eliminable blocks) and analyses S.
    pub fn new(problem: &Problem, schur: bool) -> Result<System, AdjustError> {
        let layout = Layout::build(problem, schur)?;
        let offs = ElimOffsets::new(&layout);
        let fac = Factoriser::new(layout.n, &layout.col_ptr, &layout.row_idx)
            .map_err(AdjustError::Numerical)?;
        Ok(System { layout, offs, fac })
    }

    /// Whitened residuals (and Jacobians) of every active observation block.
    pub fn evaluate(
        &self,
        problem: &Problem,
        with_jacobians: bool,
    ) -> Result<Evaluation, AdjustError> {
        evaluate(problem, &self.layout, with_jacobians)
    }

    /// S and its right-hand side at damping λ.
    pub fn assemble(
        &self,
        problem: &Problem,
        ev: &Evaluation,
        lambda: f64,
    ) -> Result<Assembled, AdjustError> {
        assemble(problem, &self.layout, &self.offs, ev, lambda)
    }

    /// The numeric factorisation of S, or the rank defect that prevents it.
    pub fn factor(&self, problem: &Problem, s: &[f64]) -> Result<Factor, AdjustError> {
        self.fac
            .factor(s)
            .ok_or_else(|| diagnose_defect(problem, &self.layout, &self.fac, s))
    }

    /// δ for the reduced and the eliminated blocks (tangent space) of an assembled system.
    pub fn solve_step(
        &self,
        problem: &Problem,
        a: &Assembled,
    ) -> Result<(Vec<f64>, Vec<f64>), AdjustError> {
        let layout = &self.layout;
        let dc = if layout.n > 0 {
            let f = self.factor(problem, &a.s)?;
            self.fac.solve(&f, &a.rhs, 1)
        } else {
            Vec::new()
        };
        if dc.iter().any(|v| !v.is_finite()) {
            return Err(diagnose_defect(problem, layout, &self.fac, &a.s));
        }
        let dp = back_substitute(layout, &self.offs, a, &dc);
        Ok((dc, dp))
    }
}

/// Offsets of the per-eliminated-block storage (V⁻¹, W blocks).
#[derive(Clone, Debug)]
pub(crate) struct ElimOffsets {
    /// Start of V_p⁻¹ (t × t) per eliminated block.
    pub vinv: Vec<usize>,
    /// Start of W_cp (size_c × t) per entry of `layout.elim_cam`.
    pub w: Vec<usize>,
    pub vinv_len: usize,
    pub w_len: usize,
}

impl ElimOffsets {
    pub fn new(layout: &Layout) -> Self {
        let mut vinv = Vec::with_capacity(layout.eliminated.len());
        let mut w = Vec::with_capacity(layout.elim_cam.len());
        let (mut vo, mut wo) = (0, 0);
        for (e, info) in layout.eliminated.iter().enumerate() {
            vinv.push(vo);
            vo += info.size * info.size;
            for &c in layout.elim_cams(e) {
                w.push(wo);
                wo += layout.reduced[c].size * info.size;
            }
        }
        ElimOffsets {
            vinv,
            w,
            vinv_len: vo,
            w_len: wo,
        }
    }
}

/// The (damped) normal equations after elimination.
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
    /// V_p⁻¹ (damped) and W_cp.
    pub vinv: Vec<f64>,
    pub w: Vec<f64>,
}

/// Adds aᵀb of two Jacobian blocks into S at block pair (ca, cb) (a ≤ b after ordering).
#[inline]
#[allow(clippy::too_many_arguments)]
fn add_pair(
    layout: &Layout,
    s: &mut [f64],
    off: usize,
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
    for q in 0..pb {
        let base = layout.col_start(rb, q, off);
        let rows = if ra == rb { q + 1 } else { pa };
        for p in 0..rows {
            s[base + p] += sign * tmp[p * pb + q];
        }
    }
}

/// Adds a dense product block (pa × pb, row-major) into S at (ra ≤ rb).
#[inline]
fn add_dense(
    layout: &Layout,
    s: &mut [f64],
    off: usize,
    ra: usize,
    rb: usize,
    block: &[f64],
    sign: f64,
) {
    let (pa, pb) = (layout.reduced[ra].size, layout.reduced[rb].size);
    for q in 0..pb {
        let base = layout.col_start(rb, q, off);
        let rows = if ra == rb { q + 1 } else { pa };
        for p in 0..rows {
            s[base + p] += sign * block[p * pb + q];
        }
    }
}

fn reduced_jac<'a>(
    layout: &'a Layout,
    ev: &'a Evaluation,
    k: usize,
) -> impl Iterator<Item = (usize, &'a [f64])> + 'a {
    let rl = &layout.residuals[k];
    let m = rl.m;
    rl.free.iter().filter_map(move |f| match f.role {
        Role::Reduced(c) => Some((
            c,
            &ev.j[rl.j_offset + f.jac_offset..rl.j_offset + f.jac_offset + m * f.tangent],
        )),
        _ => None,
    })
}

/// Splits `buf` into consecutive mutable pieces at the given (increasing) boundaries.
fn split_at_boundaries<'a>(mut buf: &'a mut [f64], bounds: &[usize]) -> Vec<&'a mut [f64]> {
    let mut out = Vec::with_capacity(bounds.len().saturating_sub(1));
    for w in bounds.windows(2) {
        let (a, b) = std::mem::take(&mut buf).split_at_mut(w[1] - w[0]);
        out.push(a);
        buf = b;
    }
    out
}

/// Thread-local accumulators of one assembly chunk.
struct Partial {
    s: Vec<f64>,
    rhs: Vec<f64>,
    b_red: Vec<f64>,
    /// diag(U): the direct contributions only, for Marquardt's scaling.
    d_red: Vec<f64>,
}

/// Direct contributions J̃_cᵀ J̃_c' and b_c of observations `range` (all observations,
/// including those that also touch an eliminated block).
fn assemble_direct(
    layout: &Layout,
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
        blocks.clear();
        blocks.extend(reduced_jac(layout, ev, k));
        let mut pi = rl.pairs.0;
        for (i, &(ca, ja)) in blocks.iter().enumerate() {
            for &(cb, jb) in &blocks[i..] {
                let (_, _, off) = layout.pair_pos[pi];
                pi += 1;
                add_pair(layout, &mut part.s, off, ca, cb, ja, jb, m, 1.0, &mut tmp);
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

/// Elimination of the eliminated blocks `range`: V_p, W_cp, b_p into their slices;
/// S −= W V⁻¹ Wᵀ and rhs −= W V⁻¹ b_p into the partial sums.
#[allow(clippy::too_many_arguments)]
fn assemble_eliminated(
    problem: &Problem,
    layout: &Layout,
    offs: &ElimOffsets,
    ev: &Evaluation,
    lambda: f64,
    range: std::ops::Range<usize>,
    part: &mut Partial,
    vinv_out: &mut [f64],
    w_out: &mut [f64],
    b_out: &mut [f64],
    d_out: &mut [f64],
) -> Result<(), AdjustError> {
    let (vinv0, w0, b0) = match layout.eliminated.get(range.start) {
        Some(info) => (
            offs.vinv[range.start],
            offs.w[layout.elim_cam_ptr[range.start]],
            info.offset,
        ),
        None => return Ok(()),
    };
    let mut ys: Vec<f64> = Vec::new();
    let mut y_off: Vec<usize> = Vec::new();
    let mut prod: Vec<f64> = Vec::new();
    for p in range {
        let info = layout.eliminated[p];
        let t = info.size;
        let cams = layout.elim_cams(p);
        let mut v = [0.0f64; 81];
        let v = &mut v[..t * t];
        let bp = &mut b_out[info.offset - b0..info.offset - b0 + t];
        for &k in layout.elim_residuals(p) {
            let rl = &layout.residuals[k];
            let m = rl.m;
            let e = &ev.e[rl.e_offset..rl.e_offset + m];
            let fp = rl
                .free
                .iter()
                .find(|f| f.role == Role::Eliminated(p))
                .ok_or_else(|| {
                    AdjustError::Numerical("internal: eliminated block missing".into())
                })?;
            let jp = &ev.j[rl.j_offset + fp.jac_offset..rl.j_offset + fp.jac_offset + m * t];
            atb_add(jp, jp, m, t, t, v);
            for (r, &ev_) in e.iter().enumerate() {
                for q in 0..t {
                    bp[q] -= jp[r * t + q] * ev_;
                }
            }
            for (c, jc) in reduced_jac(layout, ev, k) {
                let local = cams
                    .binary_search(&c)
                    .map_err(|_| AdjustError::Numerical("internal: camera missing".into()))?;
                let wo = offs.w[layout.elim_cam_ptr[p] + local] - w0;
                let sc = layout.reduced[c].size;
                atb_add(jc, jp, m, sc, t, &mut w_out[wo..wo + sc * t]);
            }
        }
        for q in 0..t {
            d_out[info.offset - b0 + q] = v[q * t + q];
            v[q * t + q] *= 1.0 + lambda;
        }
        let vinv = spd_inverse(v, t).ok_or_else(|| AdjustError::RankDefect {
            blocks: vec![problem.blocks[info.param].name.clone()],
            detail: format!(
                "its normal matrix is singular: the block is determined by too few or degenerate observations ({} observation block(s))",
                layout.elim_residuals(p).len()
            ),
        })?;
        let vo = offs.vinv[p] - vinv0;
        vinv_out[vo..vo + t * t].copy_from_slice(&vinv);
        // Y_c = W_c V⁻¹.
        ys.clear();
        y_off.clear();
        for (i, &c) in cams.iter().enumerate() {
            let sc = layout.reduced[c].size;
            let wo = offs.w[layout.elim_cam_ptr[p] + i] - w0;
            y_off.push(ys.len());
            let w = &w_out[wo..wo + sc * t];
            for r in 0..sc {
                for l in 0..t {
                    ys.push((0..t).map(|k| w[r * t + k] * vinv[k * t + l]).sum());
                }
            }
        }
        let bp = &b_out[info.offset - b0..info.offset - b0 + t];
        let mut pi = layout.elim_pairs[p].0;
        for (i, &ca) in cams.iter().enumerate() {
            let sa = layout.reduced[ca].size;
            let y = &ys[y_off[i]..y_off[i] + sa * t];
            for (jj, &cb) in cams.iter().enumerate().skip(i) {
                let sb = layout.reduced[cb].size;
                let wo = offs.w[layout.elim_cam_ptr[p] + jj] - w0;
                let w = &w_out[wo..wo + sb * t];
                // prod = Y_a W_bᵀ (sa × sb).
                prod.clear();
                prod.resize(sa * sb, 0.0);
                for r in 0..sa {
                    for c in 0..sb {
                        prod[r * sb + c] = (0..t).map(|k| y[r * t + k] * w[c * t + k]).sum();
                    }
                }
                let (_, _, off) = layout.pair_pos[pi];
                pi += 1;
                add_dense(layout, &mut part.s, off, ca, cb, &prod, -1.0);
            }
            let oa = layout.reduced[ca].offset;
            for q in 0..sa {
                part.rhs[oa + q] -= (0..t).map(|k| y[q * t + k] * bp[k]).sum::<f64>();
            }
        }
    }
    Ok(())
}

/// Assembles S and its right-hand side at damping λ, eliminating the eliminable blocks.
/// Observations and eliminated blocks are processed in parallel chunks with
/// thread-local sums of S.
fn assemble(
    problem: &Problem,
    layout: &Layout,
    offs: &ElimOffsets,
    ev: &Evaluation,
    lambda: f64,
) -> Result<Assembled, AdjustError> {
    let nnz = layout.row_idx.len();
    let n = layout.n;
    let ne = layout.n_eliminated;
    let nel = layout.eliminated.len();
    let nres = layout.residuals.len();
    let threads = rayon::current_num_threads().max(1);
    let mut a = Assembled {
        s: vec![0.0; nnz],
        rhs: vec![0.0; n],
        b_red: vec![0.0; n],
        b_elim: vec![0.0; ne],
        d_red: vec![0.0; n],
        d_elim: vec![0.0; ne],
        vinv: vec![0.0; offs.vinv_len],
        w: vec![0.0; offs.w_len],
    };
    let chunks = threads;
    let res_bounds: Vec<usize> = (0..=chunks).map(|i| i * nres / chunks).collect();
    let el_bounds: Vec<usize> = (0..=chunks).map(|i| i * nel / chunks).collect();
    let at =
        |p: usize, f: &dyn Fn(usize) -> usize, total: usize| if p < nel { f(p) } else { total };
    let vb: Vec<usize> = el_bounds
        .iter()
        .map(|&p| at(p, &|p| offs.vinv[p], offs.vinv_len))
        .collect();
    let wb: Vec<usize> = el_bounds
        .iter()
        .map(|&p| at(p, &|p| offs.w[layout.elim_cam_ptr[p]], offs.w_len))
        .collect();
    let bb: Vec<usize> = el_bounds
        .iter()
        .map(|&p| at(p, &|p| layout.eliminated[p].offset, ne))
        .collect();
    let mut d_elim = vec![0.0; ne];
    let vinv_parts = split_at_boundaries(&mut a.vinv, &vb);
    let w_parts = split_at_boundaries(&mut a.w, &wb);
    let b_parts = split_at_boundaries(&mut a.b_elim, &bb);
    let d_parts = split_at_boundaries(&mut d_elim, &bb);
    let jobs: Vec<_> = (0..chunks)
        .zip(vinv_parts)
        .zip(w_parts)
        .zip(b_parts)
        .zip(d_parts)
        .map(|((((i, v), w), b), d)| (i, v, w, b, d))
        .collect();
    let partials: Result<Vec<Partial>, AdjustError> = jobs
        .into_par_iter()
        .map(|(i, vinv_out, w_out, b_out, d_out)| {
            let mut part = Partial {
                s: vec![0.0; nnz],
                rhs: vec![0.0; n],
                b_red: vec![0.0; n],
                d_red: vec![0.0; n],
            };
            assemble_direct(layout, ev, res_bounds[i]..res_bounds[i + 1], &mut part);
            assemble_eliminated(
                problem,
                layout,
                offs,
                ev,
                lambda,
                el_bounds[i]..el_bounds[i + 1],
                &mut part,
                vinv_out,
                w_out,
                b_out,
                d_out,
            )?;
            Ok(part)
        })
        .collect();
    let partials = partials?;
    for part in &partials {
        for (x, y) in a.d_red.iter_mut().zip(&part.d_red) {
            *x += y;
        }
        for (x, y) in a.s.iter_mut().zip(&part.s) {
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
    for c in 0..n {
        a.rhs[c] += a.b_red[c];
        a.s[layout.col_ptr[c + 1] - 1] += lambda * a.d_red[c];
    }
    Ok(a)
}

/// δp = V⁻¹ (bp − Σ_c W_cᵀ δc).
fn back_substitute(layout: &Layout, offs: &ElimOffsets, a: &Assembled, dc: &[f64]) -> Vec<f64> {
    let mut dp = vec![0.0; layout.n_eliminated];
    for (p, info) in layout.eliminated.iter().enumerate() {
        let t = info.size;
        let mut r: Vec<f64> = a.b_elim[info.offset..info.offset + t].to_vec();
        for (i, &c) in layout.elim_cams(p).iter().enumerate() {
            let ci = layout.reduced[c];
            let wo = offs.w[layout.elim_cam_ptr[p] + i];
            let w = &a.w[wo..wo + ci.size * t];
            for q in 0..ci.size {
                let d = dc[ci.offset + q];
                for (k, rv) in r.iter_mut().enumerate() {
                    *rv -= w[q * t + k] * d;
                }
            }
        }
        let vinv = &a.vinv[offs.vinv[p]..offs.vinv[p] + t * t];
        for k in 0..t {
            dp[info.offset + k] = (0..t).map(|l| vinv[k * t + l] * r[l]).sum();
        }
    }
    dp
}

impl Assembled {
    pub fn clone_values(&self) -> Assembled {
        Assembled {
            s: self.s.clone(),
            rhs: self.rhs.clone(),
            b_red: self.b_red.clone(),
            b_elim: self.b_elim.clone(),
            d_red: self.d_red.clone(),
            d_elim: self.d_elim.clone(),
            vinv: self.vinv.clone(),
            w: self.w.clone(),
        }
    }
}
