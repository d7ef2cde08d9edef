//! The border of `syncal sync`: a read trajectory, events and AT/SfM model in the terms of
//! [`crate::sync`] (seconds after the trajectory's reference epoch, the mapping frame), the
//! paired events re-timed for ingestion, and `sync.json` (docs/FORMATS.md §3.11).

use crate::error::{Error, Location, Result};
use crate::frames::{GpsTime, MappingFrame};
use crate::ingest::event::{EventTime, ExposureEvent};
use crate::sync::track::Track;
use crate::sync::{SyncEvent, SyncImage, Synced};
use crate::trajectory::Trajectory;
use nalgebra::Vector3;
use std::path::Path;

/// The schema of sync.json.
pub const SYNC_SCHEMA: &str = "syncal.sync/1";

/// The trajectory in the mapping frame (velocities derived where the log has none).
pub fn track_of(traj: &mut Trajectory, frame: &MappingFrame, radius_m: f64) -> Track {
    traj.derive_missing();
    let p: Vec<Vector3<f64>> = traj
        .position
        .iter()
        .map(|g| frame.geodetic_to_map(g))
        .collect();
    let v: Vec<Vector3<f64>> = match &traj.velocity_ned_mps {
        Some(v) => traj
            .position
            .iter()
            .zip(v)
            .map(|(g, v)| {
                let ecef_from_ned =
                    crate::frames::geodesy::ned_from_ecef(g.lat_rad, g.lon_rad).transpose();
                frame.map_from_ecef() * (ecef_from_ned * v)
            })
            .collect(),
        None => vec![Vector3::zeros(); p.len()],
    };
    Track::new(traj.t_s.clone(), p, v, radius_m)
}

/// The events' epochs (s after `t_ref`), refused where they are not in time order.
pub fn events_of(
    events: &[ExposureEvent],
    path: &Path,
    t_ref: GpsTime,
    middle: GpsTime,
) -> Result<Vec<SyncEvent>> {
    let mut out: Vec<SyncEvent> = Vec::with_capacity(events.len());
    for (k, ev) in events.iter().enumerate() {
        let at = Location::line(path, ev.line);
        let epoch = ev
            .epoch(middle)
            .map_err(|e| Error::input(at.clone(), "time", e.to_string()))?;
        let t_s = epoch.seconds_since(t_ref);
        if let Some(prev) = out.last() {
            if t_s < prev.t_s {
                return Err(Error::input(
                    at,
                    "time",
                    format!(
                        "event '{}' at {} is earlier than the event before it, '{}': the events must be in time order to be paired",
                        ev.id,
                        epoch.describe(),
                        events[k - 1].id
                    ),
                ));
            }
        }
        out.push(SyncEvent {
            id: ev.id.clone(),
            t_s,
        });
    }
    if out.is_empty() {
        return Err(Error::input_at(Location::file(path), "no events to pair"));
    }
    Ok(out)
}

/// The paired events re-timed to their exposures (tag + offset) and named by their images.
pub fn retimed(events: &[ExposureEvent], images: &[SyncImage], s: &Synced) -> Vec<ExposureEvent> {
    s.pairs
        .iter()
        .filter_map(|&(i, j, _)| {
            let ev = &events[j];
            let t = match ev.time {
                EventTime::Gps(t) => EventTime::Gps(t.saturating_plus_seconds(s.offset_s)),
                EventTime::SecondsOfWeek(w) => EventTime::SecondsOfWeek(w + s.offset_s),
            };
            Some(ExposureEvent {
                id: images.get(i)?.name.clone(),
                time: t,
                line: ev.line,
                camera_offset_ned_m: ev.camera_offset_ned_m,
            })
        })
        .collect()
}

/// sync.json.
pub fn report_json(
    s: &Synced,
    images: &[SyncImage],
    events: &[SyncEvent],
    model_frame: &str,
    windows: &[(f64, f64)],
) -> serde_json::Value {
    use serde_json::json;
    let name = |i: usize| images[i].name.clone();
    let id = |j: usize| events[j].id.clone();
    json!({
        "schema": SYNC_SCHEMA,
        "offset_s": s.offset_s,
        "sigma_offset_s": s.sigma_offset_s,
        "confidence": s.confidence,
        "pairs": s.pairs.iter().map(|&(i, j, r)| json!({
            "image": name(i), "event": id(j), "residual_m": r})).collect::<Vec<_>>(),
        "unpaired_images": s.unpaired_images.iter().map(|&i| name(i)).collect::<Vec<_>>(),
        "ambiguous_images": s.ambiguous_images.iter().map(|&i| name(i)).collect::<Vec<_>>(),
        "unpaired_events": s.unpaired_events.iter().map(|&j| id(j)).collect::<Vec<_>>(),
        "cost": s.cost,
        "runner_up": s.runner_up.map(|(o, c)| json!({"offset_s": o, "cost": c})),
        "signal": match s.signal { crate::sync::Signal::Centres => "centres", crate::sync::Signal::Times => "times" },
        "alignment_offset_s": s.alignment_offset_s,
        "clock_offset_s": s.clock_offset_s,
        "model_frame": model_frame,
        "similarity": s.similarity.map(|t| json!({
            "scale": t.scale,
            "rotation": [t.rotation.row(0).iter().collect::<Vec<_>>(), t.rotation.row(1).iter().collect::<Vec<_>>(), t.rotation.row(2).iter().collect::<Vec<_>>()],
            "translation_m": [t.translation.x, t.translation.y, t.translation.z]})),
        "residual_rms_m": s.rms_m,
        "search_windows_s": windows.iter().map(|w| [w.0, w.1]).collect::<Vec<_>>(),
        "cost_curve": s.curve.iter().map(|(o, c)| json!({"offset_s": o, "cost": c})).collect::<Vec<_>>(),
        "notes": s.notes,
    })
}
