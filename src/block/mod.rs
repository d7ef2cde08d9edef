//! Integrated sensor orientation of a block: read the project's tables ([`data`]), build
//! the problem ([`build`]), adjust with the engine (optionally with Baarda's data
//! snooping), summarise the calibration, precision and check-point accuracy
//! ([`outcome`]), and make the findings every output carries ([`diagnose`], [`diagnostic`]).
//!
//! Nothing here writes files or formats reports: [`adjust`] returns the [`Outcome`] with
//! the [`BlockData`] it came from, for `crate::report` to present.

pub mod build;
pub mod data;
pub mod diagnose;
pub mod diagnostic;
pub mod outcome;
pub mod project;
pub mod tables;

use crate::adjust::{adjust_with_snooping, IterationInfo, SnoopingOptions, SolverOptions};
use crate::block::project::Project;
use crate::error::Result;

pub use data::BlockData;
pub use diagnostic::{Diagnostic, Severity};
pub use outcome::{
    CameraCalibration, CheckPoints, CorrelationMatrix, Distortion, DtEstimate, Estimate3, Group,
    ImageResult, Outcome, PointResult, Rejected, ResidualRow, ShiftEstimate,
};

/// An adjusted block: the outcome and the tables it was computed from.
pub struct Adjustment {
    pub outcome: Outcome,
    pub data: BlockData,
    /// Wall times of the phases (`syncal adjust --timings`; not in the outcome, so that the
    /// outputs of a run do not depend on the machine).
    pub timings: outcome::Timings,
}

/// Adjusts a project's block (its tables as read at the border,
/// [`crate::io::project::block::load_block`]); `progress` sees every iteration.
pub fn adjust(
    project: &Project,
    data: BlockData,
    progress: &mut dyn FnMut(&IterationInfo),
) -> Result<Adjustment> {
    let clock = std::time::Instant::now();
    let t = std::time::Instant::now();
    let mut built = build::build(project, &data)?;
    let build_s = t.elapsed().as_secs_f64();
    let mut iterations = Vec::new();
    // Gauss–Newton first (λ = 0): the first iteration's conditioning check then shares
    // the step's factorisation; a step that raises the cost switches to Levenberg–Marquardt.
    let opts = SolverOptions {
        max_iterations: project
            .adjustment
            .max_iterations
            .unwrap_or(project::DEFAULT_MAX_ITERATIONS),
        initial_lambda: 0.0,
        ..Default::default()
    };
    let snoop = SnoopingOptions {
        critical: project.snooping.critical,
        ..Default::default()
    };
    let mut snooped = adjust_with_snooping(
        &mut built.problem,
        &opts,
        project.snooping.enabled.then_some(&snoop),
        &mut |it: &IterationInfo| {
            iterations.push(outcome::IterationTiming {
                iteration: it.iteration,
                assemble_s: it.assemble_s,
                solve_s: it.solve_s,
                evaluate_s: it.evaluate_s,
            });
            progress(it)
        },
    )
    .map_err(|e| name_the_observation(e, project, &data, &built.obs))?;
    let t = std::time::Instant::now();
    let mut outcome = outcome::summarise(project, &data, &built, &mut snooped)?;
    outcome.diagnostics = diagnose::diagnose(&outcome, &data);
    let p = snooped.phases;
    let timings = outcome::Timings {
        // The caller that read the tables says how long it took.
        read_s: 0.0,
        build_s,
        iterations,
        symbolic_s: p.setup.symbolic_s,
        first_evaluation_s: p.setup.first_evaluation_s,
        rank_check_s: p.setup.rank_check_s,
        solve_s: p.solve_s,
        covariance_s: p.covariance_s,
        reliability_s: p.reliability_s,
        selected_inverse_s: p.selected_inverse_s,
        snooping_rounds: p.rounds,
        sigmas_and_summary_s: t.elapsed().as_secs_f64(),
        total_s: clock.elapsed().as_secs_f64(),
        write_s: None,
    };
    Ok(Adjustment {
        outcome,
        data,
        timings,
    })
}

/// A non-finite residual or Jacobian named by its observation (image, point) instead of
/// the solver's tag; with the exact time offset, what usually causes it.
fn name_the_observation(
    e: crate::adjust::AdjustError,
    project: &Project,
    data: &BlockData,
    obs: &[build::ObservationKind],
) -> crate::error::Error {
    let crate::adjust::AdjustError::NonFinite { group, tag, what } = &e else {
        return e.into();
    };
    let name = outcome::describe(data, obs, *tag as usize);
    let exact = project.adjustment.time_offset == crate::block::project::TimeOffsetModel::Exact
        && matches!(
            obs.get(*tag as usize),
            Some(build::ObservationKind::Position { .. } | build::ObservationKind::Attitude { .. })
        );
    let hint = if exact {
        format!(
            ": with time_offset = \"exact\" the log is re-interpolated at t + Δt, and for this exposure t + Δt left the log or fell into a gap longer than trajectory_max_gap_s = {} s ([files] in the project; a low-rate log needs a larger value)",
            data.trajectory.as_ref().map_or(f64::NAN, |t| t.limits.max_gap_s)
        )
    } else {
        String::new()
    };
    crate::error::Error::Config(format!(
        "the adjustment failed: {group} observation of {name} has a non-finite {what}{hint}"
    ))
}
