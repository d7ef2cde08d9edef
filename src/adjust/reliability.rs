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

use super::covariance::{ContextScratch, Covariance, ElimContext, GroupStats};
use super::error::AdjustError;
use super::problem::{Problem, ResidualId};
use super::solver::{solve_keeping_system, IterationInfo, SolverOptions, Summary};
use super::structure::{split_at_boundaries, Layout, Role};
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
#[inline(always)]
fn fill_h(adj: &Covariance, k: usize, ctx: Option<&ElimContext>, h: &mut [f64]) {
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
                    add_diagonal_column(h, ja, sa, q, &z[col..col + q + 1]);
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
        add_camera_point(
            h,
            (jac(fa), fa.tangent()),
            (jp, t),
            ctx.reduced_point_cofactor(ci),
        );
    }
    add_point(h, jp, t, ctx.qpp);
}

/// h += the terms of column q of a diagonal pair's upper triangle (`zc`, rows 0..=q) for
/// the rows of J (`ja`, row-major m × sa): off-diagonal terms twice.
#[inline(always)]
fn add_diagonal_column(h: &mut [f64], ja: &[f64], sa: usize, q: usize, zc: &[f64]) {
    for (i, hv) in h.iter_mut().enumerate() {
        let row = &ja[i * sa..(i + 1) * sa];
        let off_diag: f64 = zc[..q].iter().zip(row).map(|(z, a)| z * a).sum();
        *hv += row[q] * (2.0 * off_diag + zc[q] * row[q]);
    }
}

/// h += 2 J_c Q_cp J_pᵀ (per row) for a reduced block's J_c (m × sa), the point's J_p
/// (m × t) and Q_cp (sa × t, row-major).
#[inline(always)]
fn add_camera_point(
    h: &mut [f64],
    (ja, sa): (&[f64], usize),
    (jp, t): (&[f64], usize),
    qcp: &[f64],
) {
    for (i, hv) in h.iter_mut().enumerate() {
        let prow = &jp[i * t..(i + 1) * t];
        let mut acc = 0.0;
        for (r, &a) in ja[i * sa..(i + 1) * sa].iter().enumerate() {
            let s: f64 = qcp[r * t..(r + 1) * t]
                .iter()
                .zip(prow)
                .map(|(x, y)| x * y)
                .sum();
            acc += a * s;
        }
        *hv += 2.0 * acc;
    }
}

/// h += J_p Q_pp J_pᵀ (per row) for the point's J_p (m × t) and Q_pp (t × t).
#[inline(always)]
fn add_point(h: &mut [f64], jp: &[f64], t: usize, qpp: &[f64]) {
    for (i, hv) in h.iter_mut().enumerate() {
        let prow = &jp[i * t..(i + 1) * t];
        let mut acc = 0.0;
        for (a, &pa) in prow.iter().enumerate() {
            let s: f64 = qpp[a * t..(a + 1) * t]
                .iter()
                .zip(prow)
                .map(|(x, y)| x * y)
                .sum();
            acc += pa * s;
        }
        *hv += acc;
    }
}

/// [`fill_h`] for an image observation of a point (m = 2; free: one 6-component reduced
/// block and the 3-component point, nothing else) whose context kept its camera's Q_cc:
/// the same products summed in the same order, on fixed sizes, and Q_cc read from the
/// context instead of from S⁻¹ again. False (h untouched) for any other shape.
#[inline(always)]
fn fill_h_image(adj: &Covariance, k: usize, ctx: &ElimContext, h: &mut [f64]) -> bool {
    let layout = &adj.layout;
    let rl = &layout.residuals[k];
    let free = layout.free_of(rl);
    if rl.m != 2 || free.len() != 2 || ctx.qcc.is_empty() {
        return false;
    }
    let (fc, fp, c) = match (free[0].role, free[1].role) {
        (Role::Reduced(c), Role::Eliminated(_)) => (&free[0], &free[1], c),
        (Role::Eliminated(_), Role::Reduced(c)) => (&free[1], &free[0], c),
        _ => return false,
    };
    let Ok(ci) = ctx.cams.binary_search(&c) else {
        return false;
    };
    let fixed = |f: &super::structure::FreeParam, len: usize| {
        let start = rl.j_offset + f.jac_offset();
        (f.tangent() * 2 == len)
            .then(|| adj.ev.j.get(start..start + len))
            .flatten()
    };
    let (Some(ja), Some(jp), Some(qcc), Ok(h)) = (
        fixed(fc, 12).and_then(|j| <&[f64; 12]>::try_from(j).ok()),
        fixed(fp, 6).and_then(|j| <&[f64; 6]>::try_from(j).ok()),
        ctx.qcc.get(ci),
        <&mut [f64; 2]>::try_from(h),
    ) else {
        return false;
    };
    let (Ok(q), Ok(qpp)) = (
        <&[f64; 18]>::try_from(ctx.reduced_point_cofactor(ci)),
        <&[f64; 9]>::try_from(ctx.qpp),
    ) else {
        return false;
    };
    // The camera's own pair, column q of its upper triangle at a time; then the point's
    // terms, as fill_h adds them (fixed sizes: the helpers unroll). Summed in a local
    // copy, which stays in registers (through `h`, every term was stored back).
    let mut hl = *h;
    for (qi, zc) in qcc.iter().enumerate() {
        add_diagonal_column(&mut hl, ja, 6, qi, &zc[..=qi]);
    }
    add_camera_point(&mut hl, (ja, 6), (jp, 3), q);
    add_point(&mut hl, jp, 3, qpp);
    *h = hl;
    true
}

/// h_i = (J̃ Q J̃ᵀ)_ii of every scalar observation (in the layout's order), and the Q_pp
/// of every eliminated block (laid out as V⁻¹), on S⁻¹'s pattern (after
/// `compute_pattern`). In parallel: observations without an eliminated block, then point
/// by point, each point's cofactor context computed once.
fn leverages(problem: &Problem, adj: &Covariance) -> Result<(Vec<f64>, Vec<f64>), AdjustError> {
    let n = adj.layout.n_residuals;
    let mut h = vec![0.0; n];
    let direct: Vec<(usize, Vec<f64>)> = adj
        .layout
        .direct
        .par_iter()
        .map(|&k| {
            let rl = &adj.layout.residuals[k];
            let mut loc = vec![0.0; rl.m];
            fill_h(adj, k, None, &mut loc);
            (rl.e_offset, loc)
        })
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
    // Each point's Q_pp written to its place, laid out as V⁻¹.
    let offs = &adj.offs;
    let mut qpp = vec![0.0; offs.vinv_len];
    let vinv_bounds: Vec<usize> = offs.vinv.iter().copied().chain([offs.vinv_len]).collect();
    let qpp_parts = split_at_boundaries(&mut qpp, &vinv_bounds);
    let arch = pulp::Arch::new();
    stretches
        .into_par_iter()
        .zip(qpp_parts)
        .enumerate()
        .try_for_each_init(
            ContextScratch::default,
            |scratch, (p, (stretch, qpp_out))| {
                arch.dispatch(PointLeverages {
                    problem,
                    adj,
                    p,
                    start: bounds[p],
                    stretch,
                    qpp_out,
                    scratch,
                })
            },
        )
        .map_err(|()| {
            AdjustError::Numerical(
                "internal: a point's observations are not consecutive in the layout, or its \
                 Q_pp is not laid out as V⁻¹"
                    .into(),
            )
        })?;
    for (off, v) in direct {
        h[off..off + v.len()].copy_from_slice(&v);
    }
    Ok((h, qpp))
}

/// One point's leverages (the h of its observations, into `stretch`, which starts at
/// `start` in h) and its Q_pp (into `qpp_out`). Run through [`pulp::Arch::dispatch`], its
/// kernels (inlined: the cofactor context's products and those of [`fill_h_image`] and
/// [`fill_h`]) are compiled for AVX2 as well and take that code where the processor has
/// it: the same operations in the same order, so the same bits as the baseline code.
struct PointLeverages<'a, 's> {
    problem: &'a Problem,
    adj: &'a Covariance,
    p: usize,
    start: usize,
    stretch: &'a mut [f64],
    qpp_out: &'a mut [f64],
    scratch: &'s mut ContextScratch,
}

impl pulp::WithSimd for PointLeverages<'_, '_> {
    type Output = Result<(), ()>;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Self::Output {
        let PointLeverages {
            problem,
            adj,
            p,
            start,
            stretch,
            qpp_out,
            scratch,
        } = self;
        let ctx = adj.elim_context(problem, p, scratch);
        for &k in adj.layout.elim_residuals(p) {
            let rl = &adj.layout.residuals[k];
            let at = rl.e_offset.checked_sub(start).ok_or(())?;
            let out = stretch.get_mut(at..at + rl.m).ok_or(())?;
            if !fill_h_image(adj, k, &ctx, out) {
                fill_h(adj, k, Some(&ctx), out);
            }
        }
        (qpp_out.len() == ctx.qpp.len())
            .then(|| qpp_out.copy_from_slice(ctx.qpp))
            .ok_or(())
    }
}

/// The layout's observation blocks (their indices in `layout.residuals`) in the
/// problem's order: placed by the problem's index (linear; the active observations are a
/// subset of the problem's).
fn in_problem_order(problem: &Problem, layout: &Layout) -> Result<Vec<u32>, AdjustError> {
    let res = &layout.residuals;
    let internal = || {
        AdjustError::Numerical(
            "internal: the layout lists an observation twice or one the problem lacks".into(),
        )
    };
    let n = u32::try_from(res.len()).map_err(|_| internal())?;
    if res.windows(2).all(|w| w[0].index < w[1].index) {
        return Ok((0..n).collect());
    }
    let mut slot = vec![u32::MAX; problem.residuals.len()];
    for (k, rl) in (0..n).zip(res) {
        *slot.get_mut(rl.index).ok_or_else(internal)? = k;
    }
    slot.retain(|&k| k != u32::MAX);
    if slot.len() != res.len() {
        return Err(internal());
    }
    Ok(slot)
}

/// The reliability pass: per-observation values and per-group redundancy and σ̂0.
pub fn reliability(
    problem: &Problem,
    adj: &mut Covariance,
    delta0: f64,
) -> Result<(Reliabilities, Vec<GroupStats>), AdjustError> {
    adj.compute_pattern();
    let (h, qpp) = leverages(problem, adj)?;
    let adj_mut = adj;
    // The records need no Jacobian: those of the solution are freed before they are
    // gathered (where a large block's memory peaks); later cofactors of a point evaluate
    // its own observations' again.
    adj_mut.free_jacobians();
    let adj = &*adj_mut;
    let layout = &adj.layout;
    // In the order of the observations (the problem's: the layout groups them by
    // eliminated block, and keeps the problem's order where it already does).
    let order = in_problem_order(problem, layout)?;
    let mut blocks = Vec::with_capacity(order.len());
    let mut at = 0;
    for &k in &order {
        let rl = &layout.residuals[k as usize];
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
    // Filled and summed per group (observations, vᵀPv, Σr) in fixed chunks of blocks, in
    // parallel; the chunks' sums added in chunk order (the same sums whatever the threads
    // do).
    const CHUNK: usize = 1 << 14;
    let bounds: Vec<usize> = (0..order.len())
        .step_by(CHUNK)
        .map(|b| rel.blocks[b].1)
        .chain([at])
        .collect();
    let mut groups: Vec<GroupStats> = problem
        .group_names()
        .iter()
        .map(|n| GroupStats {
            name: n.clone(),
            observations: 0,
            vtpv: 0.0,
            redundancy: 0.0,
            sigma0: f64::NAN,
        })
        .collect();
    let ng = groups.len();
    let e = &adj.ev.e;
    let per_chunk: Vec<Vec<(usize, f64, f64)>> = split_at_boundaries(&mut rel.redundancy, &bounds)
        .into_par_iter()
        .zip(split_at_boundaries(&mut rel.whitened, &bounds))
        .zip(split_at_boundaries(&mut rel.sigma, &bounds))
        .zip(order.par_chunks(CHUNK))
        .map(|(((r_out, w_out), s_out), chunk)| {
            let mut sums = vec![(0, 0.0, 0.0); ng];
            let mut o = 0;
            for &k in chunk {
                let rl = &layout.residuals[k as usize];
                let res = &problem.residuals[rl.index];
                let sum = &mut sums[res.group.0];
                sum.0 += rl.m;
                for i in 0..rl.m {
                    let r = (1.0 - h[rl.e_offset + i]).clamp(0.0, 1.0);
                    let ei = e[rl.e_offset + i];
                    r_out[o] = r;
                    w_out[o] = ei;
                    s_out[o] = res.whitening.sigma(i).unwrap_or(f64::NAN);
                    sum.1 += ei * ei;
                    sum.2 += r;
                    o += 1;
                }
            }
            sums
        })
        .collect();
    for sums in per_chunk {
        for (g, (m, vtpv, r)) in groups.iter_mut().zip(sums) {
            g.observations += m;
            g.vtpv += vtpv;
            g.redundancy += r;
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
    pub adjusted: Covariance,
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
    /// The assembly and factorisation for the covariance (`Covariance::with_system`); near 0
    /// when the solve's last Gauss–Newton factor is taken.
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
        let (summary, solved) = solve_keeping_system(problem, opts, progress)?;
        phases.solve_s += t.elapsed().as_secs_f64();
        phases.setup.symbolic_s += summary.setup.symbolic_s;
        phases.setup.first_evaluation_s += summary.setup.first_evaluation_s;
        phases.setup.rank_check_s += summary.setup.rank_check_s;
        let t = std::time::Instant::now();
        let mut adjusted = Covariance::with_system(problem, solved)?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::adjust::problem::{Model, Noise, ParamId};
    use nalgebra::DMatrix;
    use std::sync::Arc;

    /// e = A x + B p − l: a 6-component block x and a 3-component point p, two rows (the
    /// shape of an image observation); or, with no A, e = p − l (a ground control point).
    struct Linear {
        a: Option<[f64; 12]>,
        b: Vec<f64>,
        l: Vec<f64>,
    }
    impl Model for Linear {
        fn residual_count(&self) -> usize {
            self.l.len()
        }
        fn parameter_sizes(&self) -> &[usize] {
            if self.a.is_some() {
                &[6, 3]
            } else {
                &[3]
            }
        }
        fn evaluate(&self, p: &[&[f64]], r: &mut [f64], j: Option<&mut [f64]>) {
            let m = self.l.len();
            let pt = p[p.len() - 1];
            for (i, ri) in r.iter_mut().enumerate() {
                let ax: f64 = self
                    .a
                    .map_or(0.0, |a| (0..6).map(|k| a[i * 6 + k] * p[0][k]).sum());
                let bp: f64 = (0..3).map(|k| self.b[i * 3 + k] * pt[k]).sum();
                *ri = ax + bp - self.l[i];
            }
            if let Some(j) = j {
                match self.a {
                    Some(a) => {
                        j[..12].copy_from_slice(&a);
                        j[12..12 + 3 * m].copy_from_slice(&self.b);
                    }
                    None => j[..3 * m].copy_from_slice(&self.b),
                }
            }
        }
    }

    /// Six 6-component blocks, twelve points each seen from four of them (two rows each),
    /// three points also with a 3-row control observation; every row's σ 0.5. Returns the
    /// problem and the whitened dense Jacobian (rows in the problem's order, columns the
    /// blocks in the order added). The observations are added point by point, or with
    /// `by_image` image by image (the control ones last), as an SfM export lists them.
    fn block_of(by_image: bool) -> (Problem, DMatrix<f64>) {
        let f = |k: usize| ((k as f64 * 0.7548).sin() * 1000.0).fract();
        let mut prob = Problem::new();
        let xs: Vec<ParamId> = (0..6)
            .map(|i| {
                prob.add_block(format!("x{i}"), &[0.1 * i as f64; 6])
                    .unwrap()
            })
            .collect();
        let (n_x, n_u) = (36, 36 + 36);
        // (group, sort key, model, blocks, dense rows)
        type Obs = (
            &'static str,
            usize,
            Linear,
            Vec<ParamId>,
            Vec<Vec<(usize, f64)>>,
        );
        let mut all: Vec<Obs> = Vec::new();
        let mut k = 0;
        for pi in 0..12 {
            let p = prob.add_block(format!("p{pi}"), &[0.0; 3]).unwrap();
            prob.set_eliminable(p, true).unwrap();
            let pcol = n_x + 3 * pi;
            for c in 0..4 {
                let xi = (pi + 2 * c) % 6;
                let a: [f64; 12] =
                    std::array::from_fn(|i| f(k + i) + if i % 7 == 0 { 1.0 } else { 0.0 });
                let b: Vec<f64> = (0..6)
                    .map(|i| f(k + 12 + i) + if i % 4 == 0 { 1.0 } else { 0.0 })
                    .collect();
                let rows = (0..2)
                    .map(|i| {
                        let mut row: Vec<(usize, f64)> =
                            (0..6).map(|q| (6 * xi + q, a[i * 6 + q] / 0.5)).collect();
                        row.extend((0..3).map(|q| (pcol + q, b[i * 3 + q] / 0.5)));
                        row
                    })
                    .collect();
                let model = Linear {
                    a: Some(a),
                    b,
                    l: vec![f(k + 18), f(k + 19)],
                };
                all.push(("image", xi, model, vec![xs[xi], p], rows));
                k += 20;
            }
            if pi % 5 == 0 {
                let model = Linear {
                    a: None,
                    b: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                    l: vec![0.1, -0.2, 0.3],
                };
                let rows = (0..3).map(|q| vec![(pcol + q, 2.0)]).collect();
                all.push(("gcp", usize::MAX, model, vec![p], rows));
            }
        }
        if by_image {
            all.sort_by_key(|o| o.1);
        }
        let mut rows: Vec<Vec<(usize, f64)>> = Vec::new();
        for (tag, (group, _, model, blocks, r)) in all.into_iter().enumerate() {
            let noise = Noise::Sigmas(vec![0.5; model.l.len()]);
            prob.add_residual(group, tag as u64, Arc::new(model), &noise, &blocks)
                .unwrap();
            rows.extend(r);
        }
        let mut j = DMatrix::zeros(rows.len(), n_u);
        for (r, row) in rows.iter().enumerate() {
            for &(c, v) in row {
                j[(r, c)] = v;
            }
        }
        (prob, j)
    }

    fn block() -> (Problem, DMatrix<f64>) {
        block_of(false)
    }

    #[test]
    fn records_follow_the_problems_order_when_the_layout_regroups_the_observations() {
        let (prob, j) = block_of(true);
        let mut adj = Covariance::new(&prob, &SolverOptions::default()).unwrap();
        let regrouped = adj
            .layout
            .residuals
            .windows(2)
            .any(|w| w[0].index > w[1].index);
        assert!(
            regrouped,
            "the layout keeps a point's observations together"
        );
        let whitened_e: Vec<f64> = {
            let mut e = vec![0.0; adj.ev.e.len()];
            // The layout's e, laid out in the problem's order of the blocks.
            let mut order: Vec<_> = adj.layout.residuals.iter().collect();
            order.sort_by_key(|rl| rl.index);
            let mut o = 0;
            for rl in order {
                e[o..o + rl.m].copy_from_slice(&adj.ev.e[rl.e_offset..rl.e_offset + rl.m]);
                o += rl.m;
            }
            e
        };
        let (rel, groups) = reliability(&prob, &mut adj, 4.13).unwrap();
        let q = (j.transpose() * &j).try_inverse().unwrap();
        let h = &j * q * j.transpose();
        let recs: Vec<ObservationReliability> = rel.iter().collect();
        assert_eq!(recs.len(), j.nrows());
        let mut last = 0;
        for (i, o) in recs.iter().enumerate() {
            assert!(o.residual_block >= last, "blocks in the problem's order");
            last = o.residual_block;
            assert!((o.redundancy - (1.0 - h[(i, i)])).abs() < 1e-10, "r[{i}]");
            assert_eq!(o.whitened, whitened_e[i]);
            assert_eq!(o.residual, whitened_e[i] * 0.5);
        }
        // Per group: its rows, vᵀPv and Σr.
        for g in &groups {
            let rows: Vec<usize> = (0..recs.len())
                .filter(|&i| prob.groups[prob.residuals[recs[i].residual_block].group.0] == g.name)
                .collect();
            assert_eq!(g.observations, rows.len(), "{}", g.name);
            let vtpv: f64 = rows.iter().map(|&i| whitened_e[i] * whitened_e[i]).sum();
            let r: f64 = rows.iter().map(|&i| 1.0 - h[(i, i)]).sum();
            assert!((g.vtpv - vtpv).abs() <= 1e-12 * vtpv, "{}", g.name);
            assert!((g.redundancy - r).abs() < 1e-9, "{}", g.name);
            assert!((g.sigma0 - (vtpv / r).sqrt()).abs() <= 1e-9 * g.sigma0);
        }
        assert_eq!(
            groups.iter().map(|g| g.observations).sum::<usize>(),
            j.nrows()
        );
    }

    #[test]
    fn image_observations_of_points_take_the_fixed_kernel_with_the_same_bits_and_true_redundancy() {
        let (prob, j) = block();
        let mut adj = Covariance::new(&prob, &SolverOptions::default()).unwrap();
        adj.compute_pattern();
        // The fixed kernel is taken for every image observation and gives fill_h's bits.
        let mut fixed = 0;
        for p in 0..adj.layout.eliminated.len() {
            let mut scratch = ContextScratch::default();
            let ctx = adj.elim_context(&prob, p, &mut scratch);
            for &k in adj.layout.elim_residuals(p) {
                let m = adj.layout.residuals[k].m;
                let (mut a, mut b) = (vec![0.0; m], vec![0.0; m]);
                fill_h(&adj, k, Some(&ctx), &mut a);
                if fill_h_image(&adj, k, &ctx, &mut b) {
                    assert_eq!(m, 2);
                    assert_eq!(a, b);
                    fixed += 1;
                } else {
                    assert_eq!(m, 3, "only the control observations take the general loop");
                }
            }
        }
        assert_eq!(fixed, 48);
        // Redundancy numbers against the dense r = 1 − diag(J (JᵀJ)⁻¹ Jᵀ).
        let (rel, groups) = reliability(&prob, &mut adj, 4.13).unwrap();
        let q = (j.transpose() * &j).try_inverse().unwrap();
        let h = &j * q * j.transpose();
        let got: Vec<f64> = rel.iter().map(|o| o.redundancy).collect();
        assert_eq!(got.len(), j.nrows());
        for (i, r) in got.iter().enumerate() {
            assert!(
                (r - (1.0 - h[(i, i)])).abs() < 1e-10,
                "r[{i}] {r} vs {}",
                1.0 - h[(i, i)]
            );
        }
        let total: f64 = groups.iter().map(|g| g.redundancy).sum();
        assert!((total - (j.nrows() - j.ncols()) as f64).abs() < 1e-9);
    }
}
