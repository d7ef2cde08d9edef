//! # syncal — spatio-temporal calibration of airborne camera + INS/GPS systems
//!
//! From a mission's INS/GPS trajectory and camera exposure events, syncal builds the
//! exposure-epoch control (position, velocity, attitude, rates, Ṙ) used to estimate the
//! camera's time offset Δt, GPS shifts, boresight and lever arm (Blázquez 2008).
//!
//! Layout (the pipeline, borders outermost):
//! - [`frames`]: the conventions of `CONVENTIONS.md` — time scales, WGS84, rotations.
//! - [`io`]: readers and writers at the border (CSV via polars, SBET, events, exposure table).
//! - [`trajectory`]: the validated trajectory, stencil derivatives, interpolation.
//! - [`ingest`]: trajectory + events → exposure table.
//! - [`adjust`]: the sparse least-squares engine (Schur, LM, σ0, covariance, reliability).
//! - [`error`]: typed errors naming file, position and field.

pub mod adjust;
pub mod block;
pub mod error;
pub mod frames;
pub mod ingest;
pub mod io;
pub mod model;
pub mod report;
pub mod simulate;
pub mod trajectory;

pub use error::{Error, Result};
