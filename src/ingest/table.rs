//! The exposure-epoch table: the INS/GPS state at each exposure's recorded epoch, in the
//! mapping frame — what ingestion makes and the adjustment reads (its CSV layout is
//! [`crate::io::project::exposures`]).

use crate::frames::{Geodetic, GpsTime, HeadingPitchRoll, MappingFrame};
use crate::trajectory::Source;
use nalgebra::{Matrix3, Vector3};
use std::path::PathBuf;

/// One row of an exposure table: the INS/GPS state at an exposure's recorded epoch.
#[derive(Clone, Debug, PartialEq)]
pub struct ExposureRecord {
    pub image_id: String,
    pub epoch: GpsTime,
    pub position: Geodetic,
    pub position_map_m: Vector3<f64>,
    pub velocity_map_mps: Vector3<f64>,
    /// INS attitude χ of R_b'^l', when the log has attitude.
    pub attitude: Option<HeadingPitchRoll>,
    /// Gyro rates ω_ib'^b' (rad/s).
    pub gyro_radps: Option<Vector3<f64>>,
    pub velocity_source: Source,
    pub rates_source: Option<Source>,
    /// ω_il'^l' (NED, rad/s).
    pub nav_rate_radps: Vector3<f64>,
    /// Ṙ_b'^l' (1/s).
    pub nav_from_body_rate: Option<Matrix3<f64>>,
    /// 1-based line in the table (0 for rows not read from a file).
    pub line: usize,
    /// The antenna → camera offset applied to this exposure's position (north, east, down;
    /// m), where the events gave one (DJI MRK); None otherwise.
    pub camera_offset_ned_m: Option<[f64; 3]>,
}

/// An exposure table: the mapping frame, where the states came from, and the rows.
#[derive(Clone, Debug, PartialEq)]
pub struct ExposureTable {
    pub frame: MappingFrame,
    /// The trajectory log the states were interpolated from.
    pub trajectory_source: PathBuf,
    /// The trajectory reader's notes (conversions done at the border).
    pub notes: Vec<String>,
    pub rows: Vec<ExposureRecord>,
}

impl ExposureTable {
    /// The table in another mapping frame: positions from the geodetic ones, velocities
    /// rotated through ECEF (all a row needs to change frames).
    pub fn reframe(&mut self, frame: MappingFrame) {
        let rotate = frame.map_from_ecef() * self.frame.map_from_ecef().transpose();
        for e in self.rows.iter_mut() {
            e.position_map_m = frame.geodetic_to_map(&e.position);
            e.velocity_map_mps = rotate * e.velocity_map_mps;
        }
        self.frame = frame;
    }
}
