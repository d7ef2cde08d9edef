//! The [`Document`] of an adjustment: what every output is drawn from.

use super::profile::{self, ExposureSummary, TrajectoryProfile};
use crate::block::{BlockData, Outcome};
use serde::{Deserialize, Serialize};

/// Everything the outputs are made of: the outcome, the INS/GPS state at the exposures and
/// the thinned trajectory log. Written as `outcome.json` (its layout follows the program's
/// version, `tool_version`, not `report.json`'s schema).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Document {
    /// The syncal version that wrote it.
    pub tool_version: String,
    pub outcome: Outcome,
    pub exposures: Vec<ExposureSummary>,
    pub trajectory: Option<TrajectoryProfile>,
    /// Phase wall times for report.json (`adjust --timings`); not kept in outcome.json.
    #[serde(skip)]
    pub timings: Option<crate::block::outcome::Timings>,
}

impl Document {
    /// The document of an adjusted block (its outcome moved in, not copied: at 10,000
    /// images it is the largest structure of a run).
    pub fn new(outcome: Outcome, data: &BlockData) -> Document {
        Document {
            tool_version: env!("CARGO_PKG_VERSION").to_string(),
            outcome,
            exposures: profile::exposure_summaries(data),
            trajectory: profile::trajectory_profile(data),
            timings: None,
        }
    }
}
