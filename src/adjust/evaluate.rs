//! Evaluation of every active observation block at the current parameter values: the
//! whitened residuals ẽ = L⁻¹ e and, on request, the whitened tangent-space Jacobians
//! J̃ = L⁻¹ J P (P = ∂(x ⊞ δ)/∂δ of a block on a manifold), both scaled by √ρ'(ẽᵀẽ) where
//! the block's group has a robust [`super::Loss`]. The cost is ½ Σ ρ(ẽᵀẽ).
//!
//! Blocks are evaluated in parallel chunks of whole observation blocks writing into
//! disjoint slices of one residual and one Jacobian buffer laid out by [`Layout`].

use super::dense::resize_fresh;
use super::loss::weigh;
use super::problem::Problem;
use super::structure::{Layout, ResLayout};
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
    resize_fresh(e, layout.n_residuals);
    let j = &mut out.j;
    if with_jacobians {
        resize_fresh(j, layout.j_len);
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
            let mut scratch = BlockScratch::default();
            let mut cost = 0.0;
            for rl in &layout.residuals[s..t] {
                let er = &mut ebuf[rl.e_offset - e0..rl.e_offset - e0 + rl.m];
                let jr = if with_jacobians {
                    Some(&mut jbuf[rl.j_offset - j0..])
                } else {
                    None
                };
                cost += evaluate_block(problem, layout, rl, er, jr, &mut scratch)?;
            }
            Ok(cost)
        })
        .collect();
    out.cost = costs?.iter().sum();
    Ok(())
}

/// Scratch of [`evaluate_block`], kept across blocks (no allocation per block).
#[derive(Default)]
pub(crate) struct BlockScratch<'p> {
    amb: Vec<f64>,
    pj: Vec<f64>,
    params: Vec<&'p [f64]>,
    amb_off: Vec<usize>,
}

/// Evaluates one observation block: its whitened residuals into `er` (length m) and, if
/// `jr` is given, its whitened tangent-space Jacobians into `jr`, the block's own
/// Jacobian storage (each free block at its `jac_offset`); returns its cost ½ ρ(ẽᵀẽ).
pub(crate) fn evaluate_block<'p>(
    problem: &'p Problem,
    layout: &Layout,
    rl: &ResLayout,
    er: &mut [f64],
    jr: Option<&mut [f64]>,
    sc: &mut BlockScratch<'p>,
) -> Result<f64, AdjustError> {
    let r = &problem.residuals[rl.index];
    let m = rl.m;
    sc.params.clear();
    sc.params.extend(
        r.params
            .iter()
            .map(|p| problem.blocks[p.0].values.as_slice()),
    );
    if jr.is_some() {
        let total: usize = r.params.iter().map(|p| problem.blocks[p.0].size()).sum();
        sc.amb.resize(m * total, 0.0);
        r.model.evaluate(&sc.params, er, Some(&mut sc.amb));
    } else {
        r.model.evaluate(&sc.params, er, None);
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
    if scale != 1.0 {
        er.iter_mut().for_each(|v| *v *= scale);
    }
    let Some(jbuf) = jr else {
        return Ok(0.5 * c);
    };
    // Ambient Jacobian offsets per parameter position.
    sc.amb_off.clear();
    let mut o = 0;
    for p in &r.params {
        sc.amb_off.push(o);
        o += m * problem.blocks[p.0].size();
    }
    for f in layout.free_of(rl) {
        let (pos, tangent) = (f.position(), f.tangent());
        let blk = &problem.blocks[r.params[pos].0];
        let size = blk.size();
        let src = &sc.amb[sc.amb_off[pos]..sc.amb_off[pos] + m * size];
        let dst = &mut jbuf[f.jac_offset()..f.jac_offset() + m * tangent];
        match &blk.manifold {
            None => dst.copy_from_slice(src),
            Some(man) => {
                sc.pj.resize(size * tangent, 0.0);
                man.plus_jacobian(&blk.values, &mut sc.pj);
                for i in 0..m {
                    for c in 0..tangent {
                        dst[i * tangent + c] = (0..size)
                            .map(|a| src[i * size + a] * sc.pj[a * tangent + c])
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
    Ok(0.5 * c)
}
