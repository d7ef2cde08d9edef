//! Reliability after convergence, apart from the solver loop: for every observation its
//! residual, redundancy number, standardized residual and minimal detectable bias, and
//! Baarda's data snooping.
//!
//! In whitened space (ẽ = W e, J̃ = W J, P̃ = I) the cofactor of the residuals is
//! Q_ṽṽ = I − J̃ Q_xx J̃ᵀ, so the redundancy number of (whitened) observation i is
//! r_i = 1 − (J̃ Q_xx J̃ᵀ)_ii — for independent observations exactly (Q_vv P)_ii — with
//! Σ r_i = n − u. Only the blocks of Q_xx among the parameters of one observation block
//! are needed (see [`super::covariance`]).
//!
//! - Standardized residual (Baarda's w-test, a-priori σ0 = 1): w_i = ṽ_i / √r_i.
//! - Minimal detectable bias: ∇_i = δ0 / √r_i in σ units (× σ_i in the observation's
//!   unit for independent observations), δ0 = 4.13 (α0 = 0.1 %, β0 = 80 %).
//! - Data snooping: adjust, test, reject the observation block with the largest |w| above
//!   the critical value (3.29 by default, α0 = 0.1 % two-sided), re-adjust; until no |w|
//!   exceeds it or the rejection limit is reached.

use super::covariance::{Adjusted, ElimContext, GroupStats};
use super::problem::{Problem, ResidualId};
use super::solver::{solve_keeping_system, IterationInfo, SolverOptions, Summary};
use super::structure::{split_at_boundaries, Role};
use super::AdjustError;
use rayon::prelude::*;

/// Reliability of one scalar observation.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ObservationReliability {
    pub residual_block: usize,
    pub component: usize,
    /// Residual v = f(x̂) − l in the observation's unit (for independent observations;
    /// the whitened residual × σ otherwise undefined, then NaN).
    pub residual: f64,
    /// Whitened residual ṽ (σ units).
    pub whitened: f64,
    pub redundancy: f64,
    /// w = ṽ/√r; NaN where r ≈ 0 (an uncontrolled observation).
    pub standardized: f64,
    /// MDB in σ units.
    pub mdb_sigma: f64,
    /// MDB in the observation's unit (independent observations), else NaN.
    pub mdb: f64,
}

/// The reliability of every scalar observation, held compactly: per scalar its redundancy
/// number, whitened residual and σ (24 bytes, where a record takes 64: 5.4 M scalars at
/// 10,000 images), per observation block its index, in the problem's order. The records
/// ([`ObservationReliability`]) are formed as they are read ([`Reliabilities::iter`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Reliabilities {
    /// (observation block, its first scalar), in the problem's order.
    blocks: Vec<(usize, usize)>,
    redundancy: Vec<f64>,
    whitened: Vec<f64>,
    /// The σ of an independent observation, NaN for correlated ones.
    sigma: Vec<f64>,
    delta0: f64,
}

impl Reliabilities {
    /// Number of scalar observations.
    pub fn len(&self) -> usize {
        self.redundancy.len()
    }

    pub fn is_empty(&self) -> bool {
        self.redundancy.is_empty()
    }

    /// Every scalar observation's record, in the problem's order of observation blocks and
    /// by component within each.
    pub fn iter(&self) -> impl Iterator<Item = ObservationReliability> + '_ {
        let ends = self.blocks.iter().skip(1).map(|b| b.1).chain([self.len()]);
        self.blocks
            .iter()
            .zip(ends)
            .flat_map(move |(&(block, start), end)| {
                (start..end).map(move |k| self.record(block, k - start, k))
            })
    }

    /// The record of scalar `k`, component `component` of observation block `block`.
    fn record(&self, block: usize, component: usize, k: usize) -> ObservationReliability {
        let (r, wv, s) = (self.redundancy[k], self.whitened[k], self.sigma[k]);
        let controlled = r > 1e-9;
        let sqrt_r = r.sqrt();
        ObservationReliability {
            residual_block: block,
            component,
            residual: wv * s,
            whitened: wv,
            redundancy: r,
            standardized: if controlled { wv / sqrt_r } else { f64::NAN },
            mdb_sigma: if controlled {
                self.delta0 / sqrt_r
            } else {
                f64::INFINITY
            },
            mdb: if controlled {
                self.delta0 / sqrt_r * s
            } else {
                f64::NAN
            },
        }
    }
}

/// h (length m) of observation k: (J̃ Q J̃ᵀ)_ii over its free blocks, with the point's
/// cofactor context when it has one, S⁻¹ read on S's pattern.
fn fill_h(adj: &Adjusted, k: usize, ctx: Option<&ElimContext>, h: &mut [f64]) {
    let (z, layout) = (adj.z_pattern(), &adj.layout);
    let rl = &layout.residuals[k];
    let m = rl.m;
    let free = layout.free_of(rl);
    let jac = |f: &super::structure::FreeParam| {
        let start = rl.j_offset + f.jac_offset();
        &adj.ev.j[start..start + m * f.tangent()]
    };
    // Pairs of reduced blocks, in the order of their pair positions: Q(a, b) read from
    // S⁻¹ on S's pattern, column q of block b at a time (a ≤ b).
    let mut pi = rl.pair_start();
    for (ia, fa) in free.iter().enumerate() {
        let Role::Reduced(ca) = fa.role else { continue };
        for fb in &free[ia..] {
            let Role::Reduced(cb) = fb.role else { continue };
            let off = layout.pair_pos[pi];
            pi += 1;
            let (ra, rb, ja, jb) = if ca <= cb {
                (ca, cb, jac(fa), jac(fb))
            } else {
                (cb, ca, jac(fb), jac(fa))
            };
            let (sa, sb) = (layout.reduced[ra].size, layout.reduced[rb].size);
            for q in 0..sb {
                let col = layout.col_start(rb, q, off);
                if ra == rb {
                    // Upper triangle of a diagonal block: off-diagonal terms twice.
                    let zc = &z[col..col + q + 1];
                    for (i, hv) in h.iter_mut().enumerate() {
                        let row = &ja[i * sa..(i + 1) * sa];
                        let off_diag: f64 = zc[..q].iter().zip(row).map(|(z, a)| z * a).sum();
                        *hv += row[q] * (2.0 * off_diag + zc[q] * row[q]);
                    }
                } else {
                    let zc = &z[col..col + sa];
                    for (i, hv) in h.iter_mut().enumerate() {
                        let row = &ja[i * sa..(i + 1) * sa];
                        let s: f64 = zc.iter().zip(row).map(|(z, a)| z * a).sum();
                        *hv += 2.0 * jb[i * sb + q] * s;
                    }
                }
            }
        }
    }
    // The point's terms: 2 J_c Q_cp J_pᵀ for each reduced block, J_p Q_pp J_pᵀ.
    let (Some(ctx), Some(fp)) = (
        ctx,
        free.iter().find(|f| matches!(f.role, Role::Eliminated(_))),
    ) else {
        return;
    };
    let (jp, t) = (jac(fp), fp.tangent());
    for fa in free {
        let Role::Reduced(c) = fa.role else { continue };
        let Ok(ci) = ctx.cams.binary_search(&c) else {
            continue;
        };
        let (ja, sa, q) = (jac(fa), fa.tangent(), ctx.qcp_of(ci));
        for (i, hv) in h.iter_mut().enumerate() {
            let prow = &jp[i * t..(i + 1) * t];
            let mut acc = 0.0;
            for (r, &a) in ja[i * sa..(i + 1) * sa].iter().enumerate() {
                let s: f64 = q[r * t..(r + 1) * t]
                    .iter()
                    .zip(prow)
                    .map(|(x, y)| x * y)
                    .sum();
                acc += a * s;
            }
            *hv += 2.0 * acc;
        }
    }
    for (i, hv) in h.iter_mut().enumerate() {
        let prow = &jp[i * t..(i + 1) * t];
        let mut acc = 0.0;
        for (a, &pa) in prow.iter().enumerate() {
            let s: f64 = ctx.qpp[a * t..(a + 1) * t]
                .iter()
                .zip(prow)
                .map(|(x, y)| x * y)
                .sum();
            acc += pa * s;
        }
        *hv += acc;
    }
}

/// The reliability pass: per-observation values and per-group redundancy and σ̂0.
pub fn reliability(
    problem: &Problem,
    adj: &mut Adjusted,
    delta0: f64,
) -> Result<(Reliabilities, Vec<GroupStats>), AdjustError> {
    adj.compute_pattern();
    let adj_mut = adj;
    let adj = &*adj_mut;
    let n = adj.layout.n_residuals;
    // h_i = (J̃ Q J̃ᵀ)_ii per scalar observation, filled block by block.
    let mut h = vec![0.0; n];
    // In parallel: observations without an eliminated block, then point by point (each
    // point's cofactor context computed once).
    let one = |k: usize, ctx: Option<&ElimContext>| {
        let rl = &adj.layout.residuals[k];
        let mut loc = vec![0.0; rl.m];
        fill_h(adj, k, ctx, &mut loc);
        (rl.e_offset, loc)
    };
    let direct: Vec<(usize, Vec<f64>)> = adj
        .layout
        .direct
        .par_iter()
        .map(|&k| one(k, None))
        .collect();
    // Point by point, each writing the h of its own observations in place, and its Q_pp,
    // kept for its σ's: the layout keeps a point's observations together and the points in
    // order (direct ones may sit between them, written after), so h splits into one
    // stretch per point, from its first observation to the next point's.
    let np = adj.layout.eliminated.len();
    let mut bounds = Vec::with_capacity(np + 1);
    bounds.push(0);
    for p in 1..np {
        let first = adj.layout.elim_residuals(p).first();
        let start = first.map_or(0, |&k| adj.layout.residuals[k].e_offset);
        bounds.push(start.max(bounds[p - 1]));
    }
    bounds.push(n);
    let stretches = split_at_boundaries(&mut h, &bounds);
    let per_point: Option<Vec<Vec<f64>>> = stretches
        .into_par_iter()
        .zip(0..np)
        .map(|(stretch, p)| {
            let ctx = adj.elim_context(problem, p);
            for &k in adj.layout.elim_residuals(p) {
                let rl = &adj.layout.residuals[k];
                let at = rl.e_offset.checked_sub(bounds[p])?;
                fill_h(adj, k, Some(&ctx), stretch.get_mut(at..at + rl.m)?);
            }
            Some(ctx.qpp)
        })
        .collect();
    let qpp = per_point
        .ok_or_else(|| {
            AdjustError::Numerical(
                "internal: a point's observations are not consecutive in the layout".into(),
            )
        })?
        .concat();
    for (off, v) in direct {
        h[off..off + v.len()].copy_from_slice(&v);
    }
    // The records need no Jacobian: those of the solution are freed before they are
    // gathered (where a large block's memory peaks); later cofactors of a point evaluate
    // its own observations' again.
    adj_mut.free_jacobians();
    let adj = &*adj_mut;
    // In the order of the observations (the problem's: the layout groups them by eliminated
    // block, and keeps the problem's order where it already does).
    let mut in_order: Vec<&super::structure::ResLayout> = adj.layout.residuals.iter().collect();
    if in_order.windows(2).any(|w| w[0].index > w[1].index) {
        // Placed by index (linear; the active observations are a subset of the problem's).
        let mut slot: Vec<Option<&super::structure::ResLayout>> =
            vec![None; problem.residuals.len()];
        for rl in &adj.layout.residuals {
            if let Some(s) = slot.get_mut(rl.index) {
                *s = Some(rl);
            }
        }
        in_order = slot.into_iter().flatten().collect();
        if in_order.len() != adj.layout.residuals.len() {
            return Err(AdjustError::Numerical(
                "internal: the layout lists an observation twice or one the problem lacks".into(),
            ));
        }
    }
    let mut blocks = Vec::with_capacity(in_order.len());
    let mut at = 0;
    for rl in &in_order {
        blocks.push((rl.index, at));
        at += rl.m;
    }
    let mut rel = Reliabilities {
        blocks,
        redundancy: vec![0.0; at],
        whitened: vec![0.0; at],
        sigma: vec![0.0; at],
        delta0,
    };
    // Filled and summed per group in fixed chunks of blocks, in parallel; the chunks' sums
    // added in chunk order (the same sums whatever the threads do).
    const CHUNK: usize = 1 << 14;
    let bounds: Vec<usize> = (0..in_order.len())
        .step_by(CHUNK)
        .map(|b| rel.blocks[b].1)
        .chain([at])
        .collect();
    let mut groups = adj.group_stats(problem);
    let ng = groups.len();
    let e = &adj.ev.e;
    let per_chunk: Vec<Vec<f64>> = split_at_boundaries(&mut rel.redundancy, &bounds)
        .into_par_iter()
        .zip(split_at_boundaries(&mut rel.whitened, &bounds))
        .zip(split_at_boundaries(&mut rel.sigma, &bounds))
        .zip(in_order.par_chunks(CHUNK))
        .map(|(((r_out, w_out), s_out), chunk)| {
            let mut sums = vec![0.0; ng];
            let mut o = 0;
            for rl in chunk {
                let res = &problem.residuals[rl.index];
                for i in 0..rl.m {
                    let r = (1.0 - h[rl.e_offset + i]).clamp(0.0, 1.0);
                    r_out[o] = r;
                    w_out[o] = e[rl.e_offset + i];
                    s_out[o] = res.whitening.sigma(i).unwrap_or(f64::NAN);
                    sums[res.group.0] += r;
                    o += 1;
                }
            }
            sums
        })
        .collect();
    for sums in per_chunk {
        for (g, v) in groups.iter_mut().zip(sums) {
            g.redundancy += v;
        }
    }
    for g in groups.iter_mut() {
        g.sigma0 = if g.redundancy > 1e-9 {
            (g.vtpv / g.redundancy).sqrt()
        } else {
            f64::NAN
        };
    }
    adj_mut.keep_point_cofactors(qpp);
    Ok((rel, groups))
}

/// Options of data snooping.
#[derive(Clone, Debug)]
pub struct SnoopingOptions {
    /// Critical value of |w| (3.29: α0 = 0.1 % two-sided).
    pub critical: f64,
    /// Non-centrality for the MDB (4.13: α0 = 0.1 %, β0 = 80 %).
    pub delta0: f64,
    pub max_rejections: usize,
    /// Observation groups never rejected (e.g. "prior").
    pub protected_groups: Vec<String>,
}

impl Default for SnoopingOptions {
    fn default() -> Self {
        SnoopingOptions {
            critical: 3.29,
            delta0: 4.13,
            max_rejections: 100,
            protected_groups: vec!["prior".into()],
        }
    }
}

/// One rejection.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Rejection {
    pub residual_block: usize,
    pub group: String,
    pub tag: u64,
    pub component: usize,
    pub standardized: f64,
    /// Adjustment round in which it was rejected (1 = after the first adjustment).
    pub round: usize,
}

/// Outcome of an adjustment with data snooping.
pub struct Snooped {
    pub summary: Summary,
    pub adjusted: Adjusted,
    pub observations: Reliabilities,
    pub groups: Vec<GroupStats>,
    pub rejected: Vec<Rejection>,
    /// Wall times over every round (s).
    pub phases: EnginePhases,
}

/// Wall times of the engine's phases, summed over the snooping rounds (s).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnginePhases {
    /// The Gauss–Newton / LM iterations (the set-up below included).
    pub solve_s: f64,
    /// Of which: layout and symbolic analysis, the first evaluation, the first
    /// iteration's conditioning check.
    pub setup: super::solver::SetupTimes,
    /// The factorisation for the covariance (`Adjusted::new`).
    pub covariance_s: f64,
    /// Redundancy numbers, w-tests, group σ̂0's.
    pub reliability_s: f64,
    /// Of which: the selected inversion of S (the cofactors on S's pattern).
    pub selected_inverse_s: f64,
    pub rounds: usize,
}

/// Adjusts, then repeatedly rejects the observation block with the largest |w| above the
/// critical value and re-adjusts. With `snoop = false`, one adjustment and its reliability.
pub fn adjust_with_snooping(
    problem: &mut Problem,
    opts: &SolverOptions,
    snoop: Option<&SnoopingOptions>,
    progress: &mut dyn FnMut(&IterationInfo),
) -> Result<Snooped, AdjustError> {
    let defaults = SnoopingOptions::default();
    let so = snoop.unwrap_or(&defaults);
    let mut rejected = Vec::new();
    let mut round = 0;
    let mut phases = EnginePhases::default();
    loop {
        round += 1;
        let t = std::time::Instant::now();
        let (summary, system, ev, buffers) = solve_keeping_system(problem, opts, progress)?;
        phases.solve_s += t.elapsed().as_secs_f64();
        phases.setup.symbolic_s += summary.setup.symbolic_s;
        phases.setup.first_evaluation_s += summary.setup.first_evaluation_s;
        phases.setup.rank_check_s += summary.setup.rank_check_s;
        let t = std::time::Instant::now();
        let mut adjusted = Adjusted::with_system(problem, system, ev, buffers)?;
        phases.covariance_s += t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        let (obs, groups) = reliability(problem, &mut adjusted, so.delta0)?;
        phases.reliability_s += t.elapsed().as_secs_f64();
        phases.selected_inverse_s += adjusted.selected_inverse_s;
        phases.rounds = round;
        let worst = obs
            .iter()
            .filter(|o| o.standardized.is_finite())
            .filter(|o| {
                let g = &problem.groups[problem.residuals[o.residual_block].group.0];
                !so.protected_groups.contains(g)
            })
            .max_by(|a, b| a.standardized.abs().total_cmp(&b.standardized.abs()));
        match (snoop, worst) {
            (Some(_), Some(w))
                if w.standardized.abs() > so.critical && rejected.len() < so.max_rejections =>
            {
                let r = &problem.residuals[w.residual_block];
                rejected.push(Rejection {
                    residual_block: w.residual_block,
                    group: problem.groups[r.group.0].clone(),
                    tag: r.tag,
                    component: w.component,
                    standardized: w.standardized,
                    round,
                });
                problem.set_active(ResidualId(w.residual_block), false);
            }
            _ => {
                return Ok(Snooped {
                    summary,
                    adjusted,
                    observations: obs,
                    groups,
                    rejected,
                    phases,
                })
            }
        }
    }
}
