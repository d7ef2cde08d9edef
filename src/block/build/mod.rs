//! Builds the integrated sensor orientation problem of a block, phase by phase:
//!
//! 1. [`start`] — parameter blocks with starting values: exterior orientations from the
//!    INS/GPS control, R_c^l = R_l'^l R_b'^l'(χ) R_b^b' R_c^b(Υ0), X0 = x − R_c^l (A + N)
//!    (eqs. 1–2 without shift); GCPs at their surveyed values; tie and check points by
//!    least-squares intersection of their rays, P = (Σ (I − d dᵀ))⁻¹ Σ (I − d dᵀ) X with
//!    d = R_c^l (x − x0, y − y0, −c)/|·|.
//! 2. [`calibration`] — the calibration blocks: GPS shifts (none, block, strip) and their
//!    drifts, lever arm and boresight per camera, Δt (per block, strip or camera),
//!    interior orientation and distortion; fixed where the settings do not estimate them.
//! 3. [`observations`] — image coordinates (collinearity, with self-calibration when
//!    asked), ground control, EO observations of an external triangulation.
//! 4. [`control`] — the aerial control of the chosen model: absolute first order
//!    (eqs. 1–4), absolute with the exact time offset, or relative (eqs. 5–8).
//! 5. [`observations::add_priors`] — priors on the estimated calibration parameters.
//!
//! The order of the blocks and observations is part of the result (it fixes the
//! summation order of the normal equations), so phases run in this order.

mod calibration;
mod control;
mod observations;
pub mod problem;
mod start;

use problem::Setup;
pub use problem::{BlockProblem, CameraBlocks, ObservationKind, PriorKind};

use crate::adjust::Problem;
use crate::block::data::BlockData;
use crate::block::project::Project;
use crate::error::Result;

/// Builds the problem of a block.
pub fn build(project: &Project, data: &BlockData) -> Result<BlockProblem> {
    let setup = Setup::new(project, data)?;
    let mut problem = Problem::new();
    let starts = start::add_blocks(&setup, &mut problem)?;
    let cal = calibration::add_blocks(&setup, &mut problem)?;
    let mut obs = observations::Observer::new(problem);
    obs.add_photogrammetry(&setup, &starts, &cal)?;
    control::add(&setup, &starts, &cal, &mut obs)?;
    observations::add_priors(&setup, &cal, &mut obs)?;
    let cameras = cal.camera_blocks(&setup);
    let dts = cal.estimated_dts(&setup);
    let (problem, obs) = obs.finish();
    Ok(BlockProblem {
        problem,
        eo: starts.eo,
        points: starts.points,
        shifts: cal.shifts,
        drifts: cal.drifts,
        shift_names: cal.shift_names,
        cameras,
        dts,
        obs,
    })
}
