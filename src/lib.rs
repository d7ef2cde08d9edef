//! # syncal — spatio-temporal calibration of airborne camera + INS/GPS systems
//!
//! From a mission's INS/GPS trajectory and camera exposure events, syncal builds the
//! exposure-epoch control (position, velocity, attitude, rates, Ṙ) and estimates the
//! camera's time offset Δt, GPS shifts, boresight and lever arm with their precision
//! (Blázquez 2008). Frames, angles, units and signs are fixed in `docs/CONVENTIONS.md`;
//! the file formats in `docs/FORMATS.md`.
//!
//! The modules, in pipeline order (borders outermost):
//! - [`frames`]: the conventions — time scales, WGS84 and the mapping frame, rotations and
//!   Euler angles, navigation rates.
//! - [`io`]: readers and writers at the border — trajectory logs (CSV via polars, SBET,
//!   MCAP), exposure events, the exposure table, the block tables, the project file.
//! - [`trajectory`]: the validated trajectory, stencil derivatives, interpolation.
//! - [`ingest`]: trajectory + events → exposure table.
//! - [`model`]: observation models with analytic Jacobians (collinearity, aerial control
//!   eqs. 1–8, GCP and EO observations).
//! - [`adjust`]: the sparse least-squares engine (Schur, LM, σ̂0, covariance, reliability)
//!   — no photogrammetry.
//! - [`block`]: a block project → the engine's problem → its [`block::Outcome`].
//! - [`report`]: report.json, report.txt, the result CSVs, report.html, QA checks.
//! - [`simulate`]: missions with known truth, written as ready projects.
//! - [`error`]: typed errors naming file, position and field.

pub mod adjust;
pub mod block;
pub mod error;
pub mod frames;
#[cfg(feature = "fuzzing")]
#[doc(hidden)]
pub mod fuzzing;
pub mod ingest;
pub mod io;
pub mod model;
pub mod report;
pub mod simulate;
pub mod sync;
pub mod trajectory;

pub use error::{Error, Result};
