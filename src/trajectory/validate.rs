//! Validation of a trajectory as read: every value finite, time strictly increasing
//! (a repeated stamp and a stamp going backwards are errors, each naming the sample's
//! place in its file), a fix (φ = λ = 0 exactly is a logger's placeholder before its first
//! fix, refused), plausible values (|φ| ≤ 90°, |λ| ≤ 180°, height within
//! [−1 km, 100 km], speeds — from the log's velocities and from position differences —
//! below a bound), and gaps above a maximum (reported; exposures inside them are refused
//! by the interpolator).

use super::Trajectory;
use crate::error::{Error, Result};
use crate::frames::geodesy::geodetic_to_ecef;

/// Default longest sample interval that is not a gap (s).
pub const DEFAULT_MAX_GAP_S: f64 = 1.0;
/// Default largest plausible speed (m/s): an airliner at altitude; a faster log is an error.
pub const DEFAULT_MAX_SPEED_MPS: f64 = 400.0;

/// Limits of validation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// A sample interval longer than this is a gap (s).
    pub max_gap_s: f64,
    /// Largest plausible speed (m/s).
    pub max_speed_mps: f64,
}

impl Limits {
    /// Both limits are finite and positive.
    pub fn check(&self) -> Result<()> {
        for (name, v) in [
            ("max_gap_s", self.max_gap_s),
            ("max_speed_mps", self.max_speed_mps),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::Config(format!(
                    "{name} = {v}: a limit must be a finite positive number"
                )));
            }
        }
        Ok(())
    }
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_gap_s: DEFAULT_MAX_GAP_S,
            max_speed_mps: DEFAULT_MAX_SPEED_MPS,
        }
    }
}

/// A gap in the trajectory: between samples `index` and `index + 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gap {
    pub index: usize,
    pub start_s: f64,
    pub length_s: f64,
}

/// What validation found that is not an error.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Report {
    pub gaps: Vec<Gap>,
}

fn check_finite(traj: &Trajectory, i: usize, field: &str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Error::input(
            traj.location(i),
            field,
            format!("value {v} is not finite"),
        ))
    }
}

/// Validates a trajectory; errors name the file, the sample's line or byte offset and the field.
pub fn validate(traj: &Trajectory, limits: &Limits) -> Result<Report> {
    if traj.is_empty() {
        return Err(Error::input_at(
            crate::error::Location::file(&traj.source),
            "no trajectory records",
        ));
    }
    let n = traj.len();
    for i in 0..n {
        check_finite(traj, i, "time", traj.t_s[i])?;
        let p = &traj.position[i];
        check_finite(traj, i, "latitude", p.lat_rad)?;
        check_finite(traj, i, "longitude", p.lon_rad)?;
        check_finite(traj, i, "height", p.h_m)?;
        if p.lat_rad == 0.0 && p.lon_rad == 0.0 {
            return Err(Error::input(
                traj.location(i),
                "position",
                "latitude = longitude = 0: no fix (a logger's placeholder before its first fix); --min-time drops the records before a given time",
            ));
        }
        if p.lat_rad.abs() > std::f64::consts::FRAC_PI_2 + 1e-12 {
            return Err(Error::input(
                traj.location(i),
                "latitude",
                format!("{:.9} deg is outside [-90, 90]", p.lat_rad.to_degrees()),
            ));
        }
        if p.lon_rad.abs() > std::f64::consts::PI + 1e-12 {
            return Err(Error::input(
                traj.location(i),
                "longitude",
                format!("{:.9} deg is outside [-180, 180]", p.lon_rad.to_degrees()),
            ));
        }
        if !(-1_000.0..=100_000.0).contains(&p.h_m) {
            return Err(Error::input(
                traj.location(i),
                "height",
                format!("{} m is outside [-1000, 100000] m", p.h_m),
            ));
        }
        if let Some(v) = &traj.velocity_ned_mps {
            for (k, name) in ["velocity north", "velocity east", "velocity down"]
                .iter()
                .enumerate()
            {
                check_finite(traj, i, name, v[i][k])?;
            }
            let speed = v[i].norm();
            if speed > limits.max_speed_mps {
                return Err(Error::input(
                    traj.location(i),
                    "velocity",
                    format!(
                        "speed {speed:.1} m/s is above the plausible bound {} m/s",
                        limits.max_speed_mps
                    ),
                ));
            }
        }
        if let Some(a) = &traj.attitude {
            check_finite(traj, i, "heading", a[i].heading_rad)?;
            check_finite(traj, i, "pitch", a[i].pitch_rad)?;
            check_finite(traj, i, "roll", a[i].roll_rad)?;
        }
        if let Some(w) = &traj.gyro_radps {
            for (k, name) in ["gyro x", "gyro y", "gyro z"].iter().enumerate() {
                check_finite(traj, i, name, w[i][k])?;
            }
        }
    }
    let mut report = Report::default();
    let mut prev_ecef = geodetic_to_ecef(&traj.position[0]);
    for i in 1..n {
        let dt = traj.t_s[i] - traj.t_s[i - 1];
        if dt == 0.0 {
            return Err(Error::input(
                traj.location(i),
                "time",
                format!(
                    "duplicate time stamp {} (same as the previous record)",
                    traj.epoch(i).describe()
                ),
            ));
        }
        if dt < 0.0 {
            return Err(Error::input(
                traj.location(i),
                "time",
                format!(
                    "time goes backwards by {:.9} s (to {})",
                    -dt,
                    traj.epoch(i).describe()
                ),
            ));
        }
        let ecef = geodetic_to_ecef(&traj.position[i]);
        let jump_speed = (ecef - prev_ecef).norm() / dt;
        // Allow for position noise on very short intervals: 1 m of slack.
        if ((ecef - prev_ecef).norm() - 1.0) / dt > limits.max_speed_mps {
            return Err(Error::input(
                traj.location(i),
                "position",
                format!(
                    "position jumps {:.3} m in {dt:.6} s ({jump_speed:.1} m/s, above the plausible bound {} m/s)",
                    (ecef - prev_ecef).norm(),
                    limits.max_speed_mps
                ),
            ));
        }
        prev_ecef = ecef;
        if dt > limits.max_gap_s {
            report.gaps.push(Gap {
                index: i - 1,
                start_s: traj.t_s[i - 1],
                length_s: dt,
            });
        }
    }
    Ok(report)
}
