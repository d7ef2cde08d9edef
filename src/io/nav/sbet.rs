//! Applanix SBET (Smoothed Best Estimate of Trajectory) reader and writer.
//!
//! Layout (docs/FORMATS.md §1.1): a headerless array of 136-byte records of
//! 17 little-endian f64: time (GPS seconds of week), latitude, longitude (rad), height
//! (m), x, y, z velocity (m/s, wander-azimuth frame, z up), roll, pitch, platform
//! heading, wander angle α (rad), body accelerations (m/s²), body angular rates (rad/s).
//!
//! Conversion to the project's conventions, done here at the border:
//! - v_N = v_x cos α − v_y sin α, v_E = −v_x sin α − v_y cos α, v_D = −v_z;
//! - true heading ψ = platform heading − α (wrapped to (−π, π]); pitch and roll as is;
//! - body angular rates are the gyro rates in b' (forward-right-down);
//! - seconds of week + the GPS week given by the caller → GPS time; a week rollover
//!   inside the file (time falling by more than half a week) advances the week.
//!
//! A file whose size is not a multiple of 136 is refused, naming the byte offset of the
//! incomplete record.

use crate::error::{Error, Location, Result};
use crate::frames::rotation::wrap_pi;
use crate::frames::time::WeekRollover;
use crate::frames::{Geodetic, HeadingPitchRoll};
use crate::trajectory::{Columns, SampleLocator, Trajectory};
use nalgebra::Vector3;
use std::path::Path;

/// Bytes per SBET record.
pub const RECORD_BYTES: usize = 136;

/// One SBET record, fields in file order and units.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SbetRecord {
    pub time_sow_s: f64,
    pub lat_rad: f64,
    pub lon_rad: f64,
    pub h_m: f64,
    pub vx_mps: f64,
    pub vy_mps: f64,
    pub vz_mps: f64,
    pub roll_rad: f64,
    pub pitch_rad: f64,
    pub platform_heading_rad: f64,
    pub wander_rad: f64,
    pub accel_mps2: [f64; 3],
    pub rate_radps: [f64; 3],
}

impl SbetRecord {
    fn from_fields(f: &[f64; 17]) -> Self {
        SbetRecord {
            time_sow_s: f[0],
            lat_rad: f[1],
            lon_rad: f[2],
            h_m: f[3],
            vx_mps: f[4],
            vy_mps: f[5],
            vz_mps: f[6],
            roll_rad: f[7],
            pitch_rad: f[8],
            platform_heading_rad: f[9],
            wander_rad: f[10],
            accel_mps2: [f[11], f[12], f[13]],
            rate_radps: [f[14], f[15], f[16]],
        }
    }

    /// The 17 fields in file order.
    pub fn fields(&self) -> [f64; 17] {
        let a = self.accel_mps2;
        let w = self.rate_radps;
        [
            self.time_sow_s,
            self.lat_rad,
            self.lon_rad,
            self.h_m,
            self.vx_mps,
            self.vy_mps,
            self.vz_mps,
            self.roll_rad,
            self.pitch_rad,
            self.platform_heading_rad,
            self.wander_rad,
            a[0],
            a[1],
            a[2],
            w[0],
            w[1],
            w[2],
        ]
    }

    /// NED velocity (m/s) after removing the wander angle.
    pub fn velocity_ned_mps(&self) -> Vector3<f64> {
        let (s, c) = self.wander_rad.sin_cos();
        Vector3::new(
            self.vx_mps * c - self.vy_mps * s,
            -self.vx_mps * s - self.vy_mps * c,
            -self.vz_mps,
        )
    }

    /// True heading (clockwise from north), pitch and roll.
    pub fn attitude(&self) -> HeadingPitchRoll {
        HeadingPitchRoll::new(
            wrap_pi(self.platform_heading_rad - self.wander_rad),
            self.pitch_rad,
            self.roll_rad,
        )
    }

    /// A record from NED velocity and true heading at wander angle α (the inverse of the above).
    #[allow(clippy::too_many_arguments)]
    pub fn from_nav(
        time_sow_s: f64,
        position: &Geodetic,
        velocity_ned_mps: &Vector3<f64>,
        attitude: &HeadingPitchRoll,
        wander_rad: f64,
        accel_mps2: [f64; 3],
        rate_radps: [f64; 3],
    ) -> Self {
        let (s, c) = wander_rad.sin_cos();
        let (vn, ve) = (velocity_ned_mps[0], velocity_ned_mps[1]);
        SbetRecord {
            time_sow_s,
            lat_rad: position.lat_rad,
            lon_rad: position.lon_rad,
            h_m: position.h_m,
            vx_mps: vn * c - ve * s,
            vy_mps: -vn * s - ve * c,
            vz_mps: -velocity_ned_mps[2],
            roll_rad: attitude.roll_rad,
            pitch_rad: attitude.pitch_rad,
            platform_heading_rad: wrap_pi(attitude.heading_rad + wander_rad),
            wander_rad,
            accel_mps2,
            rate_radps,
        }
    }
}

/// Checks an SBET's size (from the file system, before reading): not empty, a whole
/// number of records.
fn check_size(len: u64, path: &Path) -> Result<()> {
    if len == 0 {
        return Err(Error::input_at(
            Location::file(path),
            "empty SBET file (no records)",
        ));
    }
    let rem = len % RECORD_BYTES as u64;
    if rem != 0 {
        return Err(Error::input_at(
            Location::byte(path, len - rem),
            format!(
                "truncated SBET record: {rem} of {RECORD_BYTES} bytes (file size {len} is not a multiple of {RECORD_BYTES})"
            ),
        ));
    }
    Ok(())
}

/// The records of SBET bytes, decoded one by one.
fn records(bytes: &[u8]) -> impl ExactSizeIterator<Item = SbetRecord> + '_ {
    bytes.chunks_exact(RECORD_BYTES).map(|rec| {
        let mut f = [0.0f64; 17];
        for (k, v) in rec.chunks_exact(8).enumerate() {
            let mut b = [0u8; 8];
            b.copy_from_slice(v);
            f[k] = f64::from_le_bytes(b);
        }
        SbetRecord::from_fields(&f)
    })
}

/// Decodes SBET bytes into records.
pub fn decode(bytes: &[u8], path: &Path) -> Result<Vec<SbetRecord>> {
    check_size(bytes.len() as u64, path)?;
    Ok(records(bytes).collect())
}

/// Encodes records as SBET bytes.
pub fn encode(records: &[SbetRecord]) -> Vec<u8> {
    let mut out = Vec::with_capacity(records.len() * RECORD_BYTES);
    for r in records {
        for v in r.fields() {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// Converts decoded records to a trajectory, with the GPS week of the first record.
pub fn to_trajectory(records: &[SbetRecord], gps_week: i64, path: &Path) -> Result<Trajectory> {
    build(records.iter().copied(), gps_week, path)
}

/// A trajectory from records as they come (no copy of the file is kept).
fn build(
    records: impl ExactSizeIterator<Item = SbetRecord>,
    gps_week: i64,
    path: &Path,
) -> Result<Trajectory> {
    let mut records = records.peekable();
    if records.peek().is_none() {
        return Err(Error::input_at(
            Location::file(path),
            "empty SBET file (no records)",
        ));
    }
    let field_err = |i: usize, field: &str, e: crate::frames::time::TimeError| {
        Error::input(
            Location::byte(path, (i * RECORD_BYTES) as u64),
            field,
            e.to_string(),
        )
    };
    let mut clock = WeekRollover::new(gps_week);
    let mut epochs = Vec::with_capacity(records.len());
    let mut position = Vec::with_capacity(records.len());
    let mut vel = Vec::with_capacity(records.len());
    let mut att = Vec::with_capacity(records.len());
    let mut gyro = Vec::with_capacity(records.len());
    let mut notes = vec![
        format!("SBET seconds of week placed in GPS week {gps_week}"),
        "SBET wander angle removed: velocities rotated to NED, heading = platform heading - wander"
            .to_string(),
    ];
    for (i, r) in records.enumerate() {
        if !r.time_sow_s.is_finite() {
            return Err(Error::input(
                Location::byte(path, (i * RECORD_BYTES) as u64),
                "time",
                format!("value {} is not finite", r.time_sow_s),
            ));
        }
        let (t, rolled) = clock
            .epoch(r.time_sow_s)
            .map_err(|e| field_err(i, "time", e))?;
        if rolled {
            notes.push(format!(
                "GPS week rollover to week {} at record {i}",
                clock.week()
            ));
        }
        epochs.push(t);
        position.push(Geodetic {
            lat_rad: r.lat_rad,
            lon_rad: r.lon_rad,
            h_m: r.h_m,
        });
        vel.push(r.velocity_ned_mps());
        att.push(r.attitude());
        gyro.push(Vector3::from(r.rate_radps));
    }
    let columns = Columns {
        epochs,
        position,
        velocity_ned_mps: Some(vel),
        attitude: Some(att),
        gyro_radps: Some(gyro),
    };
    let records = SampleLocator::Records {
        record_bytes: RECORD_BYTES as u64,
    };
    Trajectory::new(path, records, columns, notes)
}

/// Reads an SBET file as a trajectory: its size checked first, then mapped and decoded
/// record by record.
pub fn read_trajectory(path: &Path, gps_week: i64) -> Result<Trajectory> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    check_size(len, path)?;
    let map = crate::io::mapped::file_bytes(&file, path)?;
    build(records(&map), gps_week, path)
}
