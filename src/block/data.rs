//! A block's data: its images with their cameras and exposure records, the points measured
//! at least twice, the image measurements in mm, EO observations and the full trajectory
//! log, as read and cross-checked at the border ([`crate::io::project::block`]).

use crate::block::tables::{ImageRow, PointKind, PointRow};
use crate::frames::MappingFrame;
use crate::ingest::table::ExposureRecord;
use crate::trajectory::validate::{Limits, Report};
use crate::trajectory::Trajectory;
use std::path::PathBuf;

/// An image measurement, in mm in the camera frame, by index into the block's images and
/// points.
#[derive(Clone, Debug, PartialEq)]
pub struct Measurement {
    pub image: usize,
    pub point: usize,
    pub x_mm: f64,
    pub y_mm: f64,
    pub line: usize,
}

/// The full trajectory log of a project, validated and with its missing derivatives filled.
#[derive(Clone, Debug)]
pub struct FullTrajectory {
    pub trajectory: Trajectory,
    pub validation: Report,
    pub limits: Limits,
}

/// All tables of a block.
#[derive(Clone, Debug)]
pub struct BlockData {
    pub frame: MappingFrame,
    pub images: Vec<ImageRow>,
    /// Each image's camera: an index into the project's `[[cameras]]` (checked on reading).
    pub camera_of: Vec<usize>,
    /// Exposure record of each image (same order as `images`).
    pub exposures: Vec<ExposureRecord>,
    /// The points measured at least twice.
    pub points: Vec<PointRow>,
    /// The image measurements, point by point (each point's in the file's order), the points
    /// by the first image that measures them.
    pub measurements: Vec<Measurement>,
    /// External EO observations per image: (X, Y, Z m, ω, φ, κ rad) and their σ's.
    pub eo_observations: Vec<Option<EoObserved>>,
    /// The project's full trajectory log (`[files] trajectory`), when it names one.
    pub trajectory: Option<FullTrajectory>,
    /// The file each table was read from (for messages).
    pub points_path: PathBuf,
    /// What was converted or assumed while reading, for the outputs.
    pub notes: Vec<String>,
}

/// An EO observation: X, Y, Z (m), ω, φ, κ (rad) and their σ's; centre only when
/// `attitude` is false (`values[3..]`, `sigmas[3..]` unused).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EoObserved {
    pub values: [f64; 6],
    pub sigmas: [f64; 6],
    pub attitude: bool,
}

/// The kinds of the block's points, counted.
pub fn count_kind(points: &[PointRow], kind: PointKind) -> usize {
    points.iter().filter(|p| p.kind == kind).count()
}
