//! What the report shows of the INS/GPS beside the adjustment: the state at each exposure
//! ([`ExposureSummary`]) and the full trajectory log thinned for plotting, with its gaps
//! ([`TrajectoryProfile`]). Both come from the block's tables as the adjustment read them
//! (the log is not read again).

use crate::block::BlockData;
use serde::{Deserialize, Serialize};

/// What the INS/GPS said at one exposure (from the exposure table).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExposureSummary {
    pub image_id: String,
    pub strip_id: String,
    pub camera_id: String,
    /// Seconds after the first exposure.
    pub t_s: f64,
    pub position_map_m: [f64; 3],
    pub speed_mps: f64,
    /// Course over ground, clockwise from north (deg).
    pub course_deg: f64,
    pub heading_deg: Option<f64>,
    /// |ω| of the gyro rates (deg/s).
    pub rate_degps: Option<f64>,
    pub velocity_source: String,
}

/// The full trajectory log, thinned for plotting, with its gaps. A value the log does not
/// carry (no velocity, attitude or rates) is `None`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryProfile {
    pub source: String,
    /// Seconds after the first exposure.
    pub t_s: Vec<f64>,
    pub map_en_m: Vec<[f64; 2]>,
    pub speed_mps: Vec<Option<f64>>,
    /// Heading from the attitude, else the course from the velocity (deg).
    pub heading_deg: Vec<Option<f64>>,
    pub rate_degps: Vec<Option<f64>>,
    /// (start s after the first exposure, length s).
    pub gaps: Vec<[f64; 2]>,
    pub velocity_source: String,
    pub samples: usize,
}

/// Samples kept for the plots.
const MAX_SAMPLES: usize = 3000;

/// The exposure table's state at each image.
pub fn exposure_summaries(data: &BlockData) -> Vec<ExposureSummary> {
    let t0 = data.exposures.first().map(|e| e.epoch);
    data.images
        .iter()
        .zip(&data.exposures)
        .map(|(img, e)| {
            let v = e.velocity_map_mps;
            ExposureSummary {
                image_id: img.image_id.clone(),
                strip_id: img.strip_id.clone(),
                camera_id: img.camera_id.clone(),
                t_s: t0.map_or(0.0, |t| e.epoch.seconds_since(t)),
                position_map_m: [
                    e.position_map_m[0],
                    e.position_map_m[1],
                    e.position_map_m[2],
                ],
                speed_mps: v.norm(),
                course_deg: v[0].atan2(v[1]).to_degrees(),
                heading_deg: e.attitude.map(|a| a.heading_rad.to_degrees()),
                rate_degps: e.gyro_radps.map(|w| w.norm().to_degrees()),
                velocity_source: e.velocity_source.as_str().to_string(),
            }
        })
        .collect()
}

/// The project's full trajectory log thinned to ≤ 3000 samples, with its gaps.
pub fn trajectory_profile(data: &BlockData) -> Option<TrajectoryProfile> {
    let full = data.trajectory.as_ref()?;
    let traj = &full.trajectory;
    let t0 = data.exposures.first().map_or(traj.t_ref, |e| e.epoch);
    let step = (traj.len() / MAX_SAMPLES).max(1);
    let mut p = TrajectoryProfile {
        source: traj.source.display().to_string(),
        t_s: Vec::new(),
        map_en_m: Vec::new(),
        speed_mps: Vec::new(),
        heading_deg: Vec::new(),
        rate_degps: Vec::new(),
        gaps: full
            .validation
            .gaps
            .iter()
            .map(|g| {
                [
                    traj.epoch(0)
                        .saturating_plus_seconds(g.start_s)
                        .seconds_since(t0),
                    g.length_s,
                ]
            })
            .collect(),
        velocity_source: traj
            .velocity_source
            .map_or("none", |s| s.as_str())
            .to_string(),
        samples: traj.len(),
    };
    for i in (0..traj.len()).step_by(step) {
        p.t_s.push(traj.epoch(i).seconds_since(t0));
        let m = data.frame.geodetic_to_map(&traj.position[i]);
        p.map_en_m.push([m[0], m[1]]);
        let v = traj.velocity_ned_mps.as_ref().map(|v| v[i]);
        p.speed_mps.push(v.map(|v| v.norm()));
        let heading = match (&traj.attitude, v) {
            (Some(a), _) => Some(a[i].heading_rad.to_degrees()),
            (None, Some(v)) => Some(v[1].atan2(v[0]).to_degrees()),
            _ => None,
        };
        p.heading_deg.push(heading);
        p.rate_degps
            .push(traj.gyro_radps.as_ref().map(|w| w[i].norm().to_degrees()));
    }
    Some(p)
}
