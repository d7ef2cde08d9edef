//! Integrated sensor orientation of a block: read the project's tables ([`data`]), build
//! the problem ([`build`]), adjust with the engine (optionally with Baarda's data
//! snooping), summarise the calibration, precision and check-point accuracy
//! ([`outcome`]), and make the findings every output carries ([`diagnostics`]).
//!
//! Nothing here writes files or formats reports: [`adjust`] returns the [`Outcome`] with
//! the [`BlockData`] it came from, for `crate::report` to present.

pub mod build;
pub mod data;
pub mod diagnostics;
pub mod outcome;

use crate::adjust::{adjust_with_snooping, IterationInfo, SnoopingOptions, SolverOptions};
use crate::error::Result;
use crate::io::project::Project;
use std::path::Path;

pub use data::BlockData;
pub use diagnostics::{Diagnostic, Severity};
pub use outcome::{
    CameraCalibration, CheckPoints, CorrelationMatrix, Distortion, DtEstimate, Estimate3, Group,
    ImageResult, Outcome, PointResult, Rejected, ResidualRow, ShiftEstimate,
};

/// An adjusted block: the outcome and the tables it was computed from.
pub struct Adjustment {
    pub outcome: Outcome,
    pub data: BlockData,
}

/// Adjusts a project; `progress` sees every iteration.
pub fn adjust(project: &Project, progress: &mut dyn FnMut(&IterationInfo)) -> Result<Adjustment> {
    let data = data::load(project)?;
    let mut built = build::build(project, &data)?;
    let opts = SolverOptions {
        max_iterations: 30,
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
        progress,
    )?;
    let mut outcome = outcome::summarise(project, &data, &built, &mut snooped)?;
    outcome.diagnostics = diagnostics::diagnose(&outcome, &data);
    Ok(Adjustment { outcome, data })
}

/// Loads a project file and adjusts it; the outcome only.
pub fn adjust_file(path: &Path, progress: &mut dyn FnMut(&IterationInfo)) -> Result<Outcome> {
    let project = Project::load(path)?;
    adjust(&project, progress).map(|a| a.outcome)
}
