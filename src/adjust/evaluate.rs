//! Evaluation of every active observation block at the current parameter values: the
//! whitened residuals ẽ = L⁻¹ e and, on request, the whitened tangent-space Jacobians
//! J̃ = L⁻¹ J P (P = ∂(x ⊞ δ)/∂δ of a block on a manifold), both scaled by √ρ'(ẽᵀẽ) where
//! the block's group has a robust [`super::Loss`]. The cost is ½ Σ ρ(ẽᵀẽ).
//!
//! Blocks are evaluated in parallel chunks of whole observation blocks writing into
//! disjoint slices of one residual and one Jacobian buffer laid out by [`Layout`].

use super::loss::weigh;
use super::problem::Problem;
use super::structure::Layout;
use super::AdjustError;
use rayon::prelude::*;

/// Whitened residuals and Jacobians of all active observations at one point.
#[derive(Default)]
pub(crate) struct Evaluation {
    pub e: Vec<f64>,
    pub j: Vec<f64>,
    pub cost: f64,
}

/// Evaluates every active observation block (in parallel): whitened residuals and, if
/// asked, whitened tangent-space Jacobians.
pub(crate) fn evaluate(
    problem: &Problem,
    layout: &Layout,
    with_jacobians: bool,
) -> Result<Evaluation, AdjustError> {
    let mut ev = Evaluation {
        e: Vec::new(),
        j: Vec::new(),
        cost: 0.0,
    };
    evaluate_into(problem, layout, with_jacobians, &mut ev)?;
    Ok(ev)
}

/// [`evaluate`] into the buffers of an earlier evaluation (every entry is overwritten;
/// reusing them spares a 10,000-image block hundreds of MB of fresh pages per
/// iteration). Without Jacobians, `out.j` is left as it was.
pub(crate) fn evaluate_into(
    problem: &Problem,
    layout: &Layout,
    with_jacobians: bool,
    out: &mut Evaluation,
) -> Result<(), AdjustError> {
    let e = &mut out.e;
    e.resize(layout.n_residuals, 0.0);
    let j = &mut out.j;
    if with_jacobians {
        j.resize(layout.j_len, 0.0);
    }
    // Split the buffers into disjoint chunks of whole observation blocks.
    let nres = layout.residuals.len();
    let chunk = nres
        .div_ceil(4 * rayon::current_num_threads().max(1))
        .max(256);
    let mut parts = Vec::new();
    let mut no_j: [f64; 0] = [];
    let j_all: &mut [f64] = if with_jacobians { j } else { &mut no_j };
    let (mut e_rest, mut j_rest): (&mut [f64], &mut [f64]) = (e, j_all);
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
            // Scratch kept across the chunk's blocks (no allocation per block).
            let mut amb = Vec::new();
            let mut pj = Vec::new();
            let mut params: Vec<&[f64]> = Vec::new();
            let mut amb_off: Vec<usize> = Vec::new();
            let mut cost = 0.0;
            for rl in &layout.residuals[s..t] {
                let r = &problem.residuals[rl.index];
                let m = rl.m;
                params.clear();
                params.extend(
                    r.params
                        .iter()
                        .map(|p| problem.blocks[p.0].values.as_slice()),
                );
                let er = &mut ebuf[rl.e_offset - e0..rl.e_offset - e0 + m];
                if with_jacobians {
                    let total: usize = r.params.iter().map(|p| problem.blocks[p.0].size()).sum();
                    amb.resize(m * total, 0.0);
                    r.model.evaluate(&params, er, Some(&mut amb));
                } else {
                    r.model.evaluate(&params, er, None);
                }
                if er.iter().any(|v| !v.is_finite()) {
                    return Err(AdjustError::NonFinite {
                        group: problem.groups[r.group.0].clone(),
                        tag: r.tag,
                        what: "residual",
                    });
                }
                r.whitening.apply(er);
                let (scale, c) = weigh(problem.loss_of(r.group), er);
                cost += 0.5 * c;
                if scale != 1.0 {
                    er.iter_mut().for_each(|v| *v *= scale);
                }
                if !with_jacobians {
                    continue;
                }
                // Ambient Jacobian offsets per parameter position.
                amb_off.clear();
                let mut o = 0;
                for p in &r.params {
                    amb_off.push(o);
                    o += m * problem.blocks[p.0].size();
                }
                for f in layout.free_of(rl) {
                    let (pos, tangent) = (f.position(), f.tangent());
                    let blk = &problem.blocks[r.params[pos].0];
                    let size = blk.size();
                    let src = &amb[amb_off[pos]..amb_off[pos] + m * size];
                    let dst_start = rl.j_offset - j0 + f.jac_offset();
                    let dst = &mut jbuf[dst_start..dst_start + m * tangent];
                    match &blk.manifold {
                        None => dst.copy_from_slice(src),
                        Some(man) => {
                            pj.resize(size * tangent, 0.0);
                            man.plus_jacobian(&blk.values, &mut pj);
                            for i in 0..m {
                                for c in 0..tangent {
                                    dst[i * tangent + c] = (0..size)
                                        .map(|a| src[i * size + a] * pj[a * tangent + c])
                                        .sum();
                                }
                            }
                        }
                    }
                    r.whitening.apply_jacobian(dst, tangent);
                    if scale != 1.0 {
                        dst.iter_mut().for_each(|v| *v *= scale);
                    }
                    if dst.iter().any(|v| !v.is_finite()) {
                        return Err(AdjustError::NonFinite {
                            group: problem.groups[r.group.0].clone(),
                            tag: r.tag,
                            what: "Jacobian",
                        });
                    }
                }
            }
            Ok(cost)
        })
        .collect();
    out.cost = costs?.iter().sum();
    Ok(())
}
