//! Gauss–Newton / Levenberg–Marquardt on the block-sparse normal equations.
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
//! sparse Cholesky does the symbolic analysis once and a numeric factorisation per
//! iteration. The plain path puts every block in the reduced system.
//!
//! Levenberg–Marquardt damping with Marquardt's scaling: N + λ diag(N) (applied to U and
//! to each V_p before elimination), Nielsen's update of λ from the gain ratio
//! ρ = (cost − cost')/(½ δᵀ(λ D δ + b)). λ = 0 gives Gauss–Newton (a step that raises
//! the cost then switches damping on). Convergence: ‖δ‖ ≤ tol_step (‖x‖ + tol_step), or
//! |Δcost| ≤ tol_cost · cost, or ‖b‖∞ ≤ tol_gradient.
//!
//! Rank defects: a free block no observation involves, a singular point block V_p, or a
//! reduced system whose factorisation fails or whose Jacobi-scaled smallest eigenvalue
//! (three inverse iterations) is below 1e-12 are reported as
//! [`AdjustError::RankDefect`], naming the blocks that carry the null-space vector.

use super::dense::{atb_add, spd_inverse};
pub(crate) use super::factor::{Factor, Factoriser};
use super::problem::{Problem, Whitening};
use super::structure::{Layout, Role};
use super::AdjustError;
use rayon::prelude::*;

/// Linear solver choice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LinearSolver {
    /// Schur elimination when the problem has eliminable blocks, plain otherwise.
    #[default]
    Auto,
    Schur,
    Plain,
}

/// Robust re-weighting (iteratively reweighted least squares), off by default.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Robust {
    /// Huber: blocks with ‖ẽ‖ > k get weight k/‖ẽ‖.
    Huber { k: f64 },
}

/// Solver options.
#[derive(Clone, Debug)]
pub struct SolverOptions {
    pub max_iterations: usize,
    /// Starting λ of Levenberg–Marquardt; 0 starts as Gauss–Newton.
    pub initial_lambda: f64,
    pub tol_step: f64,
    pub tol_cost: f64,
    pub tol_gradient: f64,
    pub linear_solver: LinearSolver,
    pub robust: Option<Robust>,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            max_iterations: 50,
            initial_lambda: 1e-4,
            tol_step: 1e-10,
            tol_cost: 1e-14,
            tol_gradient: 1e-12,
            linear_solver: LinearSolver::Auto,
            robust: None,
        }
    }
}

/// Progress of one iteration (for a progress display).
#[derive(Clone, Debug, PartialEq)]
pub struct IterationInfo {
    pub iteration: usize,
    pub cost: f64,
    pub step_norm: f64,
    pub lambda: f64,
    pub accepted: bool,
    /// Wall time of the phases of this iteration (s): assembly with elimination,
    /// factorisation + solve + back-substitution, evaluation (trial and Jacobians).
    pub assemble_s: f64,
    pub solve_s: f64,
    pub evaluate_s: f64,
}

/// Outcome of a solve.
#[derive(Clone, Debug)]
pub struct Summary {
    pub iterations: usize,
    pub initial_cost: f64,
    pub final_cost: f64,
    pub converged: bool,
    pub reason: String,
    pub history: Vec<IterationInfo>,
    /// Whether the Schur path was used.
    pub schur: bool,
}

/// Whitened residuals and Jacobians of all active observations at one point.
pub(crate) struct Evaluation {
    pub e: Vec<f64>,
    pub j: Vec<f64>,
    pub cost: f64,
}

fn robust_scale(robust: Option<Robust>, e: &[f64]) -> (f64, f64) {
    let s2: f64 = e.iter().map(|v| v * v).sum();
    match robust {
        Some(Robust::Huber { k }) => {
            let s = s2.sqrt();
            if s > k {
                ((k / s).sqrt(), 2.0 * k * s - k * k)
            } else {
                (1.0, s2)
            }
        }
        None => (1.0, s2),
    }
}

/// Evaluates every active observation block (in parallel): whitened residuals and, if
/// asked, whitened tangent-space Jacobians.
pub(crate) fn evaluate(
    problem: &Problem,
    layout: &Layout,
    with_jacobians: bool,
    robust: Option<Robust>,
) -> Result<Evaluation, AdjustError> {
    let mut e = vec![0.0; layout.n_residuals];
    let mut j = if with_jacobians {
        vec![0.0; layout.j_len]
    } else {
        Vec::new()
    };
    // Split the buffers into disjoint chunks of whole observation blocks.
    let nres = layout.residuals.len();
    let chunk = nres
        .div_ceil(4 * rayon::current_num_threads().max(1))
        .max(256);
    let mut parts = Vec::new();
    let (mut e_rest, mut j_rest): (&mut [f64], &mut [f64]) = (&mut e, &mut j);
    let mut start = 0;
    while start < nres {
        let end = (start + chunk).min(nres);
        let e_end = layout
            .residuals
            .get(end)
            .map_or(layout.n_residuals, |r| r.e_offset);
        let j_end = if with_jacobians {
            layout
                .residuals
                .get(end)
                .map_or(layout.j_len, |r| r.j_offset)
        } else {
            0
        };
        let e_len = e_end - layout.residuals[start].e_offset;
        let j_len = if with_jacobians {
            j_end - layout.residuals[start].j_offset
        } else {
            0
        };
        let (ea, eb) = std::mem::take(&mut e_rest).split_at_mut(e_len);
        let (ja, jb) = std::mem::take(&mut j_rest).split_at_mut(j_len);
        parts.push((start, end, ea, ja));
        e_rest = eb;
        j_rest = jb;
        start = end;
    }
    let costs: Result<Vec<f64>, AdjustError> = parts
        .into_par_iter()
        .map(|(s, t, ebuf, jbuf)| {
            let e0 = layout.residuals[s].e_offset;
            let j0 = if with_jacobians {
                layout.residuals[s].j_offset
            } else {
                0
            };
            let mut amb = Vec::new();
            let mut pj = Vec::new();
            let mut cost = 0.0;
            for rl in &layout.residuals[s..t] {
                let r = &problem.residuals[rl.index];
                let m = rl.m;
                let params: Vec<&[f64]> = r
                    .params
                    .iter()
                    .map(|p| problem.blocks[p.0].values.as_slice())
                    .collect();
                let er = &mut ebuf[rl.e_offset - e0..rl.e_offset - e0 + m];
                if with_jacobians {
                    let total: usize = r.params.iter().map(|p| problem.blocks[p.0].size()).sum();
                    amb.resize(m * total, 0.0);
                    r.model.evaluate(&params, er, Some(&mut amb));
                } else {
                    r.model.evaluate(&params, er, None);
                }
                if er.iter().any(|v| !v.is_finite()) {
                    return Err(AdjustError::Numerical(format!(
                        "observation block (group '{}', tag {}) evaluated to a non-finite residual",
                        problem.groups[r.group.0], r.tag
                    )));
                }
                r.whitening.apply(er);
                let (scale, c) = robust_scale(robust, er);
                cost += 0.5 * c;
                if scale != 1.0 {
                    er.iter_mut().for_each(|v| *v *= scale);
                }
                if !with_jacobians {
                    continue;
                }
                // Ambient Jacobian offsets per parameter position.
                let mut amb_off = Vec::with_capacity(r.params.len());
                let mut o = 0;
                for p in &r.params {
                    amb_off.push(o);
                    o += m * problem.blocks[p.0].size();
                }
                for f in &rl.free {
                    let blk = &problem.blocks[r.params[f.position].0];
                    let size = blk.size();
                    let src = &amb[amb_off[f.position]..amb_off[f.position] + m * size];
                    let dst_start = rl.j_offset - j0 + f.jac_offset;
                    let dst = &mut jbuf[dst_start..dst_start + m * f.tangent];
                    match &blk.manifold {
                        None => dst.copy_from_slice(src),
                        Some(man) => {
                            pj.resize(size * f.tangent, 0.0);
                            man.plus_jacobian(&blk.values, &mut pj);
                            for i in 0..m {
                                for c in 0..f.tangent {
                                    dst[i * f.tangent + c] = (0..size)
                                        .map(|a| src[i * size + a] * pj[a * f.tangent + c])
                                        .sum();
                                }
                            }
                        }
                    }
                    r.whitening.apply_jacobian(dst, f.tangent);
                    if scale != 1.0 {
                        dst.iter_mut().for_each(|v| *v *= scale);
                    }
                    if dst.iter().any(|v| !v.is_finite()) {
                        return Err(AdjustError::Numerical(format!(
                            "observation block (group '{}', tag {}) has a non-finite Jacobian",
                            problem.groups[r.group.0], r.tag
                        )));
                    }
                }
            }
            Ok(cost)
        })
        .collect();
    let cost = costs?.iter().sum();
    Ok(Evaluation { e, j, cost })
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
pub(crate) fn assemble(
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

/// Names of the blocks that carry a (near) null vector x of S (Jacobi-scaled).
fn blocks_of_vector(problem: &Problem, layout: &Layout, x: &[f64]) -> Vec<String> {
    let norms: Vec<f64> = layout
        .reduced
        .iter()
        .map(|b| {
            x[b.offset..b.offset + b.size]
                .iter()
                .map(|v| v * v)
                .sum::<f64>()
                .sqrt()
        })
        .collect();
    let max = norms.iter().cloned().fold(0.0, f64::max);
    let mut idx: Vec<usize> = (0..norms.len())
        .filter(|&i| norms[i] > 0.05 * max)
        .collect();
    idx.sort_by(|&a, &b| norms[b].total_cmp(&norms[a]));
    idx.iter()
        .map(|&i| problem.blocks[layout.reduced[i].param].name.clone())
        .collect()
}

/// Smallest eigenvalue (and vector) of the Jacobi-scaled S by inverse iteration on a
/// factorisation of S + shift·diag(S).
fn smallest_scaled_eigen(
    layout: &Layout,
    fac: &Factoriser,
    f: &Factor,
    s: &[f64],
) -> (f64, Vec<f64>) {
    let n = layout.n;
    let d: Vec<f64> = (0..n)
        .map(|c| s[layout.col_ptr[c + 1] - 1].max(f64::MIN_POSITIVE).sqrt())
        .collect();
    // Deterministic start with all components present.
    let mut x: Vec<f64> = (0..n)
        .map(|i| 1.0 + 0.37 * ((i * 7919) % 13) as f64)
        .collect();
    let mut lam = f64::INFINITY;
    for _ in 0..4 {
        let nx = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        x.iter_mut().for_each(|v| *v /= nx);
        // y = S̃⁻¹ x = D S⁻¹ D x.
        let rhs: Vec<f64> = x.iter().zip(&d).map(|(a, b)| a * b).collect();
        let y = fac.solve(f, &rhs, 1);
        let y: Vec<f64> = y.iter().zip(&d).map(|(a, b)| a * b).collect();
        let ny = y.iter().map(|v| v * v).sum::<f64>().sqrt();
        lam = if ny.is_finite() && ny > 0.0 {
            1.0 / ny
        } else {
            0.0
        };
        x = y;
    }
    // The scaled vector x̃ (the null vector of S is D⁻¹ x̃): dimensionless, so its block
    // norms say which blocks take part regardless of their units.
    let nx = x
        .iter()
        .map(|v| v * v)
        .sum::<f64>()
        .sqrt()
        .max(f64::MIN_POSITIVE);
    (lam, x.iter().map(|a| a / nx).collect())
}

/// Explains a failed or near-singular factorisation as a rank defect.
pub(crate) fn diagnose_defect(
    problem: &Problem,
    layout: &Layout,
    fac: &Factoriser,
    s: &[f64],
) -> AdjustError {
    let n = layout.n;
    // Unobserved directions first: zero diagonal.
    let zero: Vec<String> = layout
        .reduced
        .iter()
        .filter(|b| (0..b.size).any(|q| s[layout.col_ptr[b.offset + q + 1] - 1] <= 0.0))
        .map(|b| problem.blocks[b.param].name.clone())
        .collect();
    if !zero.is_empty() {
        return AdjustError::RankDefect {
            blocks: zero,
            detail: "a component of these blocks has no weight in the normal equations".into(),
        };
    }
    let mut reg = s.to_vec();
    for c in 0..n {
        reg[layout.col_ptr[c + 1] - 1] *= 1.0 + 1e-9;
    }
    match fac.factor(&reg) {
        Some(f) => {
            let (lam, x) = smallest_scaled_eigen(layout, fac, &f, &reg);
            AdjustError::RankDefect {
                blocks: blocks_of_vector(problem, layout, &x),
                detail: format!(
                    "the normal matrix is singular (smallest scaled eigenvalue {lam:.1e}): these blocks move together without changing any observation — fix the datum or an unobservable parameter"
                ),
            }
        }
        None => AdjustError::RankDefect {
            blocks: layout
                .reduced
                .iter()
                .map(|b| problem.blocks[b.param].name.clone())
                .collect(),
            detail: "the normal matrix is not positive definite even when regularised".into(),
        },
    }
}

/// Checks a successful factorisation for near-singularity (rank defects hidden by rounding).
pub(crate) fn check_conditioning(
    problem: &Problem,
    layout: &Layout,
    fac: &Factoriser,
    f: &Factor,
    s: &[f64],
) -> Result<(), AdjustError> {
    if layout.n == 0 {
        return Ok(());
    }
    let (lam, x) = smallest_scaled_eigen(layout, fac, f, s);
    if lam < 1e-12 {
        return Err(AdjustError::RankDefect {
            blocks: blocks_of_vector(problem, layout, &x),
            detail: format!(
                "the normal matrix is numerically singular (smallest scaled eigenvalue {lam:.1e}): these blocks are not determined by the observations — fix the datum or an unobservable parameter"
            ),
        });
    }
    Ok(())
}

/// Solves the assembled system: δ for reduced and eliminated blocks (tangent space).
pub(crate) fn solve_step(
    problem: &Problem,
    layout: &Layout,
    offs: &ElimOffsets,
    fac: &Factoriser,
    a: &Assembled,
) -> Result<(Vec<f64>, Vec<f64>), AdjustError> {
    let dc = if layout.n > 0 {
        let f = fac
            .factor(&a.s)
            .ok_or_else(|| diagnose_defect(problem, layout, fac, &a.s))?;
        fac.solve(&f, &a.rhs, 1)
    } else {
        Vec::new()
    };
    if dc.iter().any(|v| !v.is_finite()) {
        return Err(diagnose_defect(problem, layout, fac, &a.s));
    }
    let dp = back_substitute(layout, offs, a, &dc);
    Ok((dc, dp))
}

/// δp = V⁻¹ (bp − Σ_c W_cᵀ δc).
pub(crate) fn back_substitute(
    layout: &Layout,
    offs: &ElimOffsets,
    a: &Assembled,
    dc: &[f64],
) -> Vec<f64> {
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

/// Applies δ to the free blocks (x ⊞ δ); returns the previous values for a rollback.
fn apply_step(
    problem: &mut Problem,
    layout: &Layout,
    dc: &[f64],
    dp: &[f64],
) -> Vec<(usize, Vec<f64>)> {
    let mut saved = Vec::with_capacity(layout.reduced.len() + layout.eliminated.len());
    let mut apply = |problem: &mut Problem, param: usize, delta: &[f64]| {
        let blk = &mut problem.blocks[param];
        saved.push((param, blk.values.clone()));
        match &blk.manifold {
            None => blk.values.iter_mut().zip(delta).for_each(|(x, d)| *x += d),
            Some(m) => {
                let mut out = vec![0.0; blk.values.len()];
                m.plus(&blk.values, delta, &mut out);
                blk.values = out;
            }
        }
    };
    for b in &layout.reduced {
        apply(problem, b.param, &dc[b.offset..b.offset + b.size]);
    }
    for b in &layout.eliminated {
        apply(problem, b.param, &dp[b.offset..b.offset + b.size]);
    }
    saved
}

fn rollback(problem: &mut Problem, saved: Vec<(usize, Vec<f64>)>) {
    for (p, v) in saved {
        problem.blocks[p].values = v;
    }
}

/// Whether the Schur path applies to this problem with these options.
pub(crate) fn use_schur(problem: &Problem, opts: &SolverOptions) -> bool {
    match opts.linear_solver {
        LinearSolver::Plain => false,
        LinearSolver::Schur => true,
        LinearSolver::Auto => problem.blocks.iter().any(|b| b.eliminable && !b.fixed),
    }
}

/// Runs Gauss–Newton / Levenberg–Marquardt on the problem, updating its values.
pub fn solve(
    problem: &mut Problem,
    opts: &SolverOptions,
    progress: &mut dyn FnMut(&IterationInfo),
) -> Result<Summary, AdjustError> {
    let schur = use_schur(problem, opts);
    let layout = Layout::build(problem, schur)?;
    let offs = ElimOffsets::new(&layout);
    let fac = Factoriser::new(layout.n, &layout.col_ptr, &layout.row_idx)
        .map_err(AdjustError::Numerical)?;
    let mut ev = evaluate(problem, &layout, true, opts.robust)?;
    let initial_cost = ev.cost;
    let mut lambda = opts.initial_lambda;
    let mut nu = 2.0;
    let mut history = Vec::new();
    let mut reason = format!("iteration limit ({}) reached", opts.max_iterations);
    let mut converged = false;
    let mut iterations = 0;
    let mut checked = false;
    for it in 1..=opts.max_iterations {
        iterations = it;
        let t_asm = std::time::Instant::now();
        let a = assemble(problem, &layout, &offs, &ev, lambda)?;
        let assemble_s = t_asm.elapsed().as_secs_f64();
        let grad_inf = a
            .b_red
            .iter()
            .chain(&a.b_elim)
            .fold(0.0f64, |m, v| m.max(v.abs()));
        if grad_inf <= opts.tol_gradient {
            converged = true;
            reason = format!("gradient {grad_inf:.2e} below tolerance");
            iterations = it - 1;
            break;
        }
        if !checked && layout.n > 0 {
            // Once: a rank defect hidden by rounding shows as a tiny scaled eigenvalue.
            let undamped = if lambda > 0.0 {
                assemble(problem, &layout, &offs, &ev, 0.0)?
            } else {
                a.clone_values()
            };
            match fac.factor(&undamped.s) {
                Some(f) => check_conditioning(problem, &layout, &fac, &f, &undamped.s)?,
                None => return Err(diagnose_defect(problem, &layout, &fac, &undamped.s)),
            }
            checked = true;
        }
        let t_solve = std::time::Instant::now();
        let (dc, dp) = solve_step(problem, &layout, &offs, &fac, &a)?;
        let solve_s = t_solve.elapsed().as_secs_f64();
        let t_eval = std::time::Instant::now();
        let step_norm = dc.iter().chain(&dp).map(|v| v * v).sum::<f64>().sqrt();
        // Predicted reduction ½ δᵀ(λ D δ + b).
        let pred: f64 = 0.5
            * (dc
                .iter()
                .zip(&a.b_red)
                .zip(&a.d_red)
                .map(|((d, b), dd)| d * (lambda * dd * d + b))
                .sum::<f64>()
                + dp.iter()
                    .zip(&a.b_elim)
                    .zip(&a.d_elim)
                    .map(|((d, b), dd)| d * (lambda * dd * d + b))
                    .sum::<f64>());
        let x_norm: f64 = problem
            .blocks
            .iter()
            .filter(|b| !b.fixed)
            .flat_map(|b| b.values.iter())
            .map(|v| v * v)
            .sum::<f64>()
            .sqrt();
        let saved = apply_step(problem, &layout, &dc, &dp);
        let trial = evaluate(problem, &layout, false, opts.robust);
        let new_cost = match &trial {
            Ok(t) => t.cost,
            Err(_) => f64::INFINITY,
        };
        let accepted = new_cost <= ev.cost
            || (lambda == 0.0 && new_cost.is_finite() && new_cost <= ev.cost * (1.0 + 1e-12));
        let info = IterationInfo {
            iteration: it,
            cost: if accepted { new_cost } else { ev.cost },
            step_norm,
            lambda,
            accepted,
            assemble_s,
            solve_s,
            evaluate_s: 0.0,
        };
        let mut info = info;
        if accepted {
            let old_cost = ev.cost;
            ev = evaluate(problem, &layout, true, opts.robust)?;
            info.evaluate_s = t_eval.elapsed().as_secs_f64();
            progress(&info);
            history.push(info);
            if lambda > 0.0 {
                let rho = if pred > 0.0 {
                    (old_cost - new_cost) / pred
                } else {
                    1.0
                };
                lambda *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
                nu = 2.0;
            }
            if step_norm <= opts.tol_step * (x_norm + opts.tol_step) {
                converged = true;
                reason = format!("step {step_norm:.2e} below tolerance");
                break;
            }
            if (old_cost - new_cost).abs() <= opts.tol_cost * old_cost.max(f64::MIN_POSITIVE) {
                converged = true;
                reason = format!(
                    "relative cost change {:.2e} below tolerance",
                    (old_cost - new_cost).abs() / old_cost.max(f64::MIN_POSITIVE)
                );
                break;
            }
        } else {
            info.evaluate_s = t_eval.elapsed().as_secs_f64();
            progress(&info);
            history.push(info);
            rollback(problem, saved);
            if lambda == 0.0 {
                lambda = 1e-4;
            } else {
                lambda *= nu;
                nu *= 2.0;
            }
            if lambda > 1e16 {
                reason = "no step reduces the cost (damping exhausted)".into();
                converged = step_norm <= 1e-6 * (x_norm + 1e-6);
                break;
            }
        }
    }
    Ok(Summary {
        iterations,
        initial_cost,
        final_cost: ev.cost,
        converged,
        reason,
        history,
        schur,
    })
}

impl Assembled {
    fn clone_values(&self) -> Assembled {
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

/// Whitening is used by the statistics modules.
pub(crate) fn sigmas_of(w: &Whitening) -> Option<Vec<f64>> {
    w.sigmas()
}
