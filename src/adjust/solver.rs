//! Gauss–Newton / Levenberg–Marquardt on the block-sparse normal equations of
//! `schur`.
//!
//! Levenberg–Marquardt damping with Marquardt's scaling: N + λ diag(N), Nielsen's update
//! of λ from the gain ratio ρ = (cost − cost')/(½ δᵀ(λ D δ + b)); a rejected step
//! multiplies λ by ν and doubles ν. λ = 0 gives Gauss–Newton (a step that raises the cost
//! then switches damping on). How a solve ends is a [`Termination`]: ‖δ‖ ≤ tol_step
//! (‖x‖ + tol_step), |Δcost| ≤ tol_cost · cost, ‖b‖∞ ≤ tol_gradient, the iteration limit,
//! or damping beyond 1e16 with no step that lowers the cost.
//!
//! At the minimum rounding makes the cost of any further step look higher: a step below the
//! step tolerance whose cost is within rounding (10⁻¹²) of the current one is taken and ends
//! the solve; a rejected step below the tolerance, or one that predicts less reduction than
//! the cost tolerance, ends it too — as converged, not with more damping.
//!
//! A Gauss–Newton step (λ = 0) below the step tolerance is the last: the undamped N it was
//! solved with is the cofactor matrix's, as in the classic adjustment (Q_xx = N⁻¹ of the
//! last iteration, whose corrections are negligible). Its factor and assembly are kept for
//! the covariance pass ([`SystemAtSolution::undamped_factor`]) with the Jacobians they were built
//! from, and the trial is evaluated for its residuals only: the values, residuals and cost
//! are those of the step taken; the cofactors come from the linearisation one step below
//! the tolerance before them, with no second assembly and factorisation of N.
//!
//! Once, in the first iteration, the undamped reduced system is checked for a rank defect
//! hidden by rounding (`rank`).

use super::error::AdjustError;
use super::evaluate::Evaluation;
use super::factor::Factor;
use super::problem::Problem;
use super::rank::check_conditioning;
use super::schur::{Assembled, Step, System};
use super::structure::Layout;

/// Linear solver choice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LinearSolver {
    /// Schur elimination when the problem has eliminable blocks, plain otherwise.
    #[default]
    Auto,
    Schur,
    Plain,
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
    /// factorisation + solve + back-substitution, evaluation (the trial, with its Jacobians).
    pub assemble_s: f64,
    pub solve_s: f64,
    pub evaluate_s: f64,
}

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Termination {
    /// The step was below `tol_step` relative to ‖x‖.
    StepTolerance { step: f64 },
    /// The relative cost change was below `tol_cost`.
    CostTolerance { relative_change: f64 },
    /// ‖b‖∞ was below `tol_gradient` before a step was taken.
    GradientTolerance { gradient: f64 },
    /// `max_iterations` iterations ran without meeting a tolerance.
    IterationLimit { iterations: usize },
    /// No step lowered the cost even with λ > 1e16; `small_step` when the last step was
    /// already negligible (the minimum was reached within rounding).
    DampingExhausted { small_step: bool },
}

impl Termination {
    /// Whether the solve met a convergence test.
    pub fn converged(&self) -> bool {
        match *self {
            Termination::StepTolerance { .. }
            | Termination::CostTolerance { .. }
            | Termination::GradientTolerance { .. } => true,
            Termination::IterationLimit { .. } => false,
            Termination::DampingExhausted { small_step } => small_step,
        }
    }
}

impl std::fmt::Display for Termination {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Termination::StepTolerance { step } => write!(f, "step {step:.2e} below tolerance"),
            Termination::CostTolerance { relative_change } => write!(
                f,
                "relative cost change {relative_change:.2e} below tolerance"
            ),
            Termination::GradientTolerance { gradient } => {
                write!(f, "gradient {gradient:.2e} below tolerance")
            }
            Termination::IterationLimit { iterations } => {
                write!(f, "iteration limit ({iterations}) reached")
            }
            Termination::DampingExhausted { .. } => {
                write!(f, "no step reduces the cost (damping exhausted)")
            }
        }
    }
}

/// Outcome of a solve.
#[derive(Clone, Debug)]
pub struct Summary {
    pub iterations: usize,
    pub initial_cost: f64,
    pub final_cost: f64,
    pub termination: Termination,
    pub history: Vec<IterationInfo>,
    /// Whether the Schur path was used.
    pub schur: bool,
    /// Wall times of the solve outside its iterations (s).
    pub setup: SetupTimes,
}

/// Wall times of a solve outside its iterations (s).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SetupTimes {
    /// Layout of the normal equations and the symbolic analysis of S.
    pub symbolic_s: f64,
    /// The evaluation at the starting values.
    pub first_evaluation_s: f64,
    /// The one-off conditioning check of the first iteration (undamped S).
    pub rank_check_s: f64,
}

impl Summary {
    /// Whether the solve met a convergence test.
    pub fn converged(&self) -> bool {
        self.termination.converged()
    }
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

/// Predicted cost reduction ½ δᵀ(λ D δ + b) of a damped step.
fn predicted_reduction(a: &Assembled, dc: &[f64], dp: &[f64], lambda: f64) -> f64 {
    let part = |d: &[f64], b: &[f64], dd: &[f64]| {
        d.iter()
            .zip(b)
            .zip(dd)
            .map(|((d, b), dd)| d * (lambda * dd * d + b))
            .sum::<f64>()
    };
    0.5 * (part(dc, &a.b_red, &a.d_red) + part(dp, &a.b_elim, &a.d_elim))
}

/// ‖x‖ over the free blocks.
fn free_norm(problem: &Problem) -> f64 {
    problem
        .blocks
        .iter()
        .filter(|b| !b.fixed)
        .flat_map(|b| b.values.iter())
        .map(|v| v * v)
        .sum::<f64>()
        .sqrt()
}

/// Once: a rank defect hidden by rounding shows as a tiny scaled eigenvalue of the
/// undamped S. At λ = 0 the factor of `a` itself, for the step.
fn check_rank(
    problem: &Problem,
    sys: &System,
    ev: &super::evaluate::Evaluation,
    a: &Assembled,
    lambda: f64,
) -> Result<Option<super::factor::Factor>, AdjustError> {
    if lambda > 0.0 {
        let undamped = sys.assemble(problem, ev, 0.0)?;
        let f = sys.factor(problem, &undamped.s)?;
        check_conditioning(problem, &sys.layout, &sys.fac, &f, &undamped.s)?;
        sys.fac.recycle(f);
        Ok(None)
    } else {
        let f = sys.factor(problem, &a.s)?;
        check_conditioning(problem, &sys.layout, &sys.fac, &f, &a.s)?;
        Ok(Some(f))
    }
}

/// Levenberg–Marquardt's state between iterations.
struct Damping {
    lambda: f64,
    nu: f64,
}

impl Damping {
    /// After an accepted step with gain ratio ρ.
    fn accept(&mut self, rho: f64) {
        if self.lambda > 0.0 {
            self.lambda *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
            self.nu = 2.0;
        }
    }
    /// After a rejected step.
    fn reject(&mut self) {
        if self.lambda == 0.0 {
            self.lambda = 1e-4;
        } else {
            self.lambda *= self.nu;
            self.nu *= 2.0;
        }
    }
}

/// A step from the current values, with what the solver knows of it before the trial.
struct Trial {
    dc: Vec<f64>,
    dp: Vec<f64>,
    step_norm: f64,
    /// Predicted cost reduction.
    pred: f64,
    /// ‖x‖ before the step.
    x_norm: f64,
    /// Below the step tolerance.
    small_step: bool,
    /// Whether the trial evaluates Jacobians (not when the last linearisation's are kept).
    with_jacobians: bool,
}

/// Takes the step, evaluates the trial, and keeps it or rolls back (Levenberg–Marquardt's
/// update of λ); returns the iteration's record (`info` completed) and how the solve ends,
/// if it does.
fn try_step(
    problem: &mut Problem,
    sys: &System,
    ev: &mut Evaluation,
    opts: &SolverOptions,
    damping: &mut Damping,
    trial: &Trial,
    mut info: IterationInfo,
) -> Result<(IterationInfo, Option<Termination>), AdjustError> {
    let t_eval = std::time::Instant::now();
    let lambda = info.lambda;
    let saved = apply_step(problem, &sys.layout, &trial.dc, &trial.dp);
    // The trial is evaluated with its Jacobians, into the buffers of the current
    // evaluation: a step is nearly always accepted, and then the trial is the next
    // iteration's evaluation; a rejected step is evaluated again at the restored values.
    // One set of Jacobians in memory instead of two (390 MB at 10,000 images).
    let old_cost = ev.cost;
    let new_cost = sys
        .evaluate_into(problem, trial.with_jacobians, ev)
        .map_or(f64::INFINITY, |()| ev.cost);
    // A cost within rounding of the current one is accepted for a Gauss–Newton step and
    // for a step already below the tolerance (which then ends the solve).
    let accepted = new_cost <= old_cost
        || ((lambda == 0.0 || trial.small_step)
            && new_cost.is_finite()
            && new_cost <= old_cost * (1.0 + 1e-12));
    info.accepted = accepted;
    let step = Termination::StepTolerance {
        step: trial.step_norm,
    };
    if accepted {
        info.cost = new_cost;
        info.evaluate_s = t_eval.elapsed().as_secs_f64();
        let rho = if trial.pred > 0.0 {
            (old_cost - new_cost) / trial.pred
        } else {
            1.0
        };
        damping.accept(rho);
        if trial.small_step {
            return Ok((info, Some(step)));
        }
        let scale = old_cost.max(f64::MIN_POSITIVE);
        let change = (old_cost - new_cost).abs();
        let ended = (change <= opts.tol_cost * scale).then_some(Termination::CostTolerance {
            relative_change: change / scale,
        });
        return Ok((info, ended));
    }
    rollback(problem, saved);
    sys.evaluate_into(problem, trial.with_jacobians, ev)?;
    info.evaluate_s = t_eval.elapsed().as_secs_f64();
    // At the minimum rounding makes every further step "raise" the cost: a step already
    // below the step tolerance, or one that predicts less than the cost tolerance, means
    // convergence, not more damping.
    if trial.small_step || trial.pred.abs() <= opts.tol_cost * ev.cost.max(f64::MIN_POSITIVE) {
        return Ok((info, Some(step)));
    }
    damping.reject();
    let ended = (damping.lambda > 1e16).then_some(Termination::DampingExhausted {
        small_step: trial.step_norm <= 1e-6 * (trial.x_norm + 1e-6),
    });
    Ok((info, ended))
}

/// Runs Gauss–Newton / Levenberg–Marquardt on the problem, updating its values.
pub fn solve(
    problem: &mut Problem,
    opts: &SolverOptions,
    progress: &mut dyn FnMut(&IterationInfo),
) -> Result<Summary, AdjustError> {
    solve_keeping_system(problem, opts, progress).map(|(summary, _)| summary)
}

/// What [`solve_keeping_system`] leaves for the covariance pass, beside the summary.
pub(crate) struct SystemAtSolution {
    /// The system the solver built (layout and symbolic analysis); valid for the
    /// covariance pass as long as no observation is switched off.
    pub system: System,
    /// Residuals and Jacobians at the values the problem is left with (the Jacobians one
    /// step before them with `undamped_factor`).
    pub ev: Evaluation,
    /// The buffers of the last assembly (to be assembled into again).
    pub buffers: Assembled,
    /// When the solve ended on a Gauss–Newton step below the step tolerance: the factor of
    /// the undamped S that step was solved with. Then `buffers` hold that undamped
    /// assembly and `ev.j` the Jacobians it was built from (`ev.e` and `ev.cost` are at
    /// the values after the step).
    pub undamped_factor: Option<Factor>,
}

/// [`solve`], also returning the system it built, its evaluation and its last assembly
/// ([`SystemAtSolution`]).
pub(crate) fn solve_keeping_system(
    problem: &mut Problem,
    opts: &SolverOptions,
    progress: &mut dyn FnMut(&IterationInfo),
) -> Result<(Summary, SystemAtSolution), AdjustError> {
    let schur = use_schur(problem, opts);
    let clock = std::time::Instant::now();
    let sys = System::new(problem, schur)?;
    let mut setup = SetupTimes {
        symbolic_s: clock.elapsed().as_secs_f64(),
        ..Default::default()
    };
    let layout: &Layout = &sys.layout;
    let clock = std::time::Instant::now();
    let mut ev = sys.evaluate(problem, true)?;
    setup.first_evaluation_s = clock.elapsed().as_secs_f64();
    let initial_cost = ev.cost;
    let mut damping = Damping {
        lambda: opts.initial_lambda,
        nu: 2.0,
    };
    let mut history = Vec::new();
    let mut termination = Termination::IterationLimit {
        iterations: opts.max_iterations,
    };
    let mut iterations = 0;
    let mut undamped_factor = None;
    // Buffers kept across iterations: the assembled system.
    let mut a = Assembled::default();
    for it in 1..=opts.max_iterations {
        iterations = it;
        let lambda = damping.lambda;
        let t_asm = std::time::Instant::now();
        sys.assemble_into(problem, &ev, lambda, &mut a)?;
        let assemble_s = t_asm.elapsed().as_secs_f64();
        let grad_inf = a
            .b_red
            .iter()
            .chain(&a.b_elim)
            .fold(0.0f64, |m, v| m.max(v.abs()));
        if grad_inf <= opts.tol_gradient {
            termination = Termination::GradientTolerance { gradient: grad_inf };
            iterations = it - 1;
            break;
        }
        // The first iteration checks the undamped S's conditioning; at λ = 0 that is the
        // step's own matrix, factorised once for both.
        let mut first_factor = None;
        if it == 1 && layout.n > 0 {
            let clock = std::time::Instant::now();
            first_factor = check_rank(problem, &sys, &ev, &a, lambda)?;
            setup.rank_check_s = clock.elapsed().as_secs_f64();
        }
        let t_solve = std::time::Instant::now();
        let Step { dc, dp, factor } = sys.solve_step(problem, &ev, &a, first_factor)?;
        let solve_s = t_solve.elapsed().as_secs_f64();
        let step_norm = dc.iter().chain(&dp).map(|v| v * v).sum::<f64>().sqrt();
        let pred = predicted_reduction(&a, &dc, &dp, lambda);
        let x_norm = free_norm(problem);
        let small_step = step_norm <= opts.tol_step * (x_norm + opts.tol_step);
        // A Gauss–Newton step below the tolerance ends the solve: its factor is kept for
        // the covariance, and the Jacobians it was computed from with it, so the trial
        // needs only its residuals.
        let last = small_step && lambda == 0.0;
        let keep = factor.and_then(|f| {
            if last {
                return Some(f);
            }
            sys.fac.recycle(f);
            None
        });
        let trial = Trial {
            dc,
            dp,
            step_norm,
            pred,
            x_norm,
            small_step,
            with_jacobians: keep.is_none(),
        };
        undamped_factor = keep;
        let info = IterationInfo {
            iteration: it,
            cost: ev.cost,
            step_norm,
            lambda,
            accepted: false,
            assemble_s,
            solve_s,
            evaluate_s: 0.0,
        };
        let (info, ended) = try_step(problem, &sys, &mut ev, opts, &mut damping, &trial, info)?;
        progress(&info);
        history.push(info);
        if let Some(t) = ended {
            termination = t;
            break;
        }
    }
    let summary = Summary {
        iterations,
        initial_cost,
        final_cost: ev.cost,
        termination,
        history,
        schur,
        setup,
    };
    let solved = SystemAtSolution {
        system: sys,
        ev,
        buffers: a,
        undamped_factor,
    };
    Ok((summary, solved))
}
