//! Ingestion: a validated trajectory and exposure events → the exposure-epoch table.
//!
//! 1. Validate the trajectory ([`crate::trajectory::validate`]).
//! 2. Derive what the log lacks on its own samples (stencil velocities, gyro rates).
//! 3. Resolve each event's epoch (seconds of week against the trajectory's middle) and
//!    interpolate the state there; an event before, after or inside a gap of the
//!    trajectory is refused — an error naming the events file, line, id and time, or,
//!    with `skip_refused`, a listed omission.
//! 4. Optionally (the paper's approach, for logs without velocities) replace velocities
//!    by the three-point stencil on the positions at the exposure epochs, per run of
//!    exposures (a run breaks where the interval exceeds 2.5× the median interval).
//! 5. Express position and velocity in the mapping frame l at the origin (given, or the
//!    first exposure's position), and form Ω_il'^b' and Ṙ_b'^l'.

pub mod event;
pub mod table;

use crate::error::{Error, Location, Result};
use crate::frames::geodesy::{geodetic_to_ecef, ned_from_ecef};
use crate::frames::navigation::{nav_from_body_rate, nav_rate_wrt_inertial_in_nav};
use crate::frames::{Geodetic, GpsTime, MappingFrame};
use crate::ingest::event::ExposureEvent;
use crate::ingest::table::{ExposureRecord, ExposureTable};
use crate::trajectory::interpolate::{AttitudeMethod, Interpolator, Refusal, State};
use crate::trajectory::validate::{validate, Limits, Report};
use crate::trajectory::{stencil, Source, Trajectory};
use nalgebra::Vector3;
use std::path::Path;

/// Where exposure velocities come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum VelocityFrom {
    /// The log's velocities (or the stencil on the log's own samples when it has none).
    #[default]
    Log,
    /// Three-point stencil on the positions at the exposure epochs.
    Exposures,
}

/// Options of ingestion.
#[derive(Clone, Debug, Default)]
pub struct IngestOptions {
    pub limits: Limits,
    pub origin: Option<Geodetic>,
    pub velocity_from: VelocityFrom,
    pub attitude_method: AttitudeMethod,
    /// List refused events instead of failing.
    pub skip_refused: bool,
    /// Implausible trajectories ([`crate::trajectory::plausibility`]) are errors, not warnings.
    pub strict: bool,
}

/// One exposure's interpolated state, before it becomes a row of the table.
#[derive(Clone, Debug)]
struct ExposureRow {
    pub image_id: String,
    pub epoch: GpsTime,
    pub state: State,
    pub position_map_m: Vector3<f64>,
    pub velocity_map_mps: Vector3<f64>,
    pub velocity_source: Source,
    pub rates_source: Option<Source>,
    pub camera_offset_ned_m: Option<[f64; 3]>,
}

/// An event that has no state.
#[derive(Clone, Debug)]
pub struct Refused {
    pub event: ExposureEvent,
    pub epoch: Option<GpsTime>,
    pub reason: String,
}

/// What ingestion produced.
#[derive(Clone, Debug)]
pub struct Ingested {
    /// The exposure table (mapping frame, provenance, one row per matched exposure).
    pub table: ExposureTable,
    pub refused: Vec<Refused>,
    pub validation: Report,
    pub trajectory_records: usize,
    pub trajectory_span: (GpsTime, GpsTime),
    pub trajectory_rate_hz: f64,
}

impl ExposureRow {
    fn into_record(self) -> ExposureRecord {
        let s = self.state;
        ExposureRecord {
            image_id: self.image_id,
            epoch: self.epoch,
            position: s.position,
            position_map_m: self.position_map_m,
            velocity_map_mps: self.velocity_map_mps,
            attitude: s.attitude(),
            gyro_radps: s.gyro_radps,
            velocity_source: self.velocity_source,
            rates_source: self.rates_source,
            nav_rate_radps: s.nav_rate_radps,
            nav_from_body_rate: s.nav_from_body_rate,
            line: 0,
            camera_offset_ned_m: self.camera_offset_ned_m,
        }
    }
}

/// Runs ingestion (see the module docs).
pub fn ingest(
    mut traj: Trajectory,
    events: &[ExposureEvent],
    events_path: &Path,
    opts: &IngestOptions,
) -> Result<Ingested> {
    opts.limits.check()?;
    if let Some(o) = &opts.origin {
        o.check()
            .map_err(|e| Error::Config(format!("mapping-frame origin: {e}")))?;
    }
    let validation = validate(&traj, &opts.limits)?;
    low_rate_check(&traj, &validation, opts.limits.max_gap_s)?;
    if traj.len() < 3 && (traj.velocity_ned_mps.is_none() || traj.len() < 2) {
        return Err(Error::input_at(
            Location::file(&traj.source),
            format!(
                "{} trajectory record(s): at least 3 are needed to interpolate",
                traj.len()
            ),
        ));
    }
    traj.derive_missing();
    for finding in crate::trajectory::plausibility::check(&traj, opts.limits.max_gap_s) {
        if opts.strict {
            return Err(Error::input_at(
                Location::file(&traj.source),
                format!("{finding} (--strict)"),
            ));
        }
        traj.notes.push(format!("warning: {finding}"));
    }
    let (first, last) = traj
        .span()
        .ok_or_else(|| Error::input_at(Location::file(&traj.source), "no trajectory records"))?;
    let middle = first
        .plus_ns((last.ns() - first.ns()) / 2)
        .map_err(|e| Error::input(Location::file(&traj.source), "time", e.to_string()))?;
    let interp = Interpolator::new(&traj, opts.limits.max_gap_s, opts.attitude_method)?;
    let (mut states, refused) = interpolate_events(&interp, &traj, events, events_path, middle)?;
    let beside_gap = beside_gap_notes(&interp, &traj, &states);
    if let Some(r) = refused.first() {
        if !opts.skip_refused {
            return Err(Error::input(
                Location::line(events_path, r.event.line),
                "time",
                format!(
                    "exposure '{}' at {} is refused: {}; the trajectory spans {} to {}{}",
                    r.event.id,
                    r.epoch.map(|e| e.describe()).unwrap_or_default(),
                    r.reason,
                    first.describe(),
                    last.describe(),
                    if refused.len() > 1 {
                        format!(
                            " ({} exposures refused in all; --skip-refused lists and omits them)",
                            refused.len()
                        )
                    } else {
                        " (--skip-refused lists and omits such exposures)".to_string()
                    }
                ),
            ));
        }
    }
    if states.is_empty() {
        let first = refused.first().map_or(String::new(), |r| {
            format!(
                " — the first, '{}' at {}: {}",
                r.event.id,
                r.epoch.map(|e| e.describe()).unwrap_or_default(),
                r.reason
            )
        });
        return Err(Error::input_at(
            Location::file(events_path),
            format!(
                "no exposure could be interpolated: all {} refused{first}",
                refused.len()
            ),
        ));
    }
    states.sort_by_key(|(_, epoch, _)| *epoch);
    for w in states.windows(2) {
        if w[0].1 == w[1].1 {
            return Err(Error::input(
                Location::line(events_path, w[1].0.line),
                "time",
                format!(
                    "exposures '{}' and '{}' have the same time tag",
                    w[0].0.id, w[1].0.id
                ),
            ));
        }
    }
    let origin = match (opts.origin, states.first()) {
        (Some(o), _) => o,
        (None, Some((_, _, s))) => s.position,
        (None, None) => traj.position[0],
    };
    let frame = MappingFrame::new(origin);
    let vel_source = traj.velocity_source.unwrap_or(Source::StencilLog);
    let mut rows: Vec<ExposureRow> = states
        .into_iter()
        .map(|(ev, epoch, state)| {
            let position_map_m = frame.ecef_to_map(&state.position_ecef_m);
            let velocity_map_mps = frame.map_from_ecef() * state.velocity_ecef_mps;
            ExposureRow {
                image_id: ev.id.clone(),
                epoch,
                state,
                position_map_m,
                velocity_map_mps,
                velocity_source: vel_source,
                rates_source: traj.rates_source,
                camera_offset_ned_m: ev.camera_offset_ned_m,
            }
        })
        .collect();
    if opts.velocity_from == VelocityFrom::Exposures {
        velocities_from_exposures(&mut rows, &frame)?;
    }
    let mut notes = traj.notes.clone();
    notes.extend(beside_gap);
    Ok(Ingested {
        table: ExposureTable {
            frame,
            trajectory_source: traj.source.clone(),
            notes,
            rows: rows.into_iter().map(ExposureRow::into_record).collect(),
        },
        refused,
        validation,
        trajectory_records: traj.len(),
        trajectory_span: (first, last),
        trajectory_rate_hz: traj.median_interval_s().map_or(0.0, |d| 1.0 / d),
    })
}

/// The state at each event's epoch (moved to the camera where the event gives an offset),
/// and the events the trajectory cannot serve.
#[allow(clippy::type_complexity)]
fn interpolate_events<'e>(
    interp: &Interpolator,
    traj: &Trajectory,
    events: &'e [ExposureEvent],
    events_path: &Path,
    middle: GpsTime,
) -> Result<(Vec<(&'e ExposureEvent, GpsTime, State)>, Vec<Refused>)> {
    let mut states = Vec::with_capacity(events.len());
    let mut refused = Vec::new();
    for ev in events {
        let epoch = ev.epoch(middle).map_err(|e| {
            Error::input(Location::line(events_path, ev.line), "time", e.to_string())
        })?;
        match interp.at(epoch.seconds_since(traj.t_ref)) {
            Ok(mut s) => {
                if let Some(o) = ev.camera_offset_ned_m {
                    move_to_camera(&mut s, o);
                }
                states.push((ev, epoch, s))
            }
            Err(r) => refused.push(Refused {
                event: ev.clone(),
                epoch: Some(epoch),
                reason: refusal_text(&r, traj.t_ref),
            }),
        }
    }
    Ok((states, refused))
}

/// Notes for exposures exactly on a record beside a gap: their position and attitude are
/// the record's, but a velocity or rates the stencil derived reach across the gap.
fn beside_gap_notes(
    interp: &Interpolator,
    traj: &Trajectory,
    states: &[(&ExposureEvent, GpsTime, State)],
) -> Vec<String> {
    let mut derived = Vec::new();
    if traj.velocity_source != Some(Source::Log) {
        derived.push("velocity");
    }
    if traj.rates_source == Some(Source::StencilLog) {
        derived.push("rates");
    }
    let hits: Vec<(&str, f64)> = states
        .iter()
        .filter_map(|(ev, _, s)| interp.beside_gap(s.t_s).map(|g| (ev.id.as_str(), g)))
        .collect();
    let Some(&(first, gap_s)) = hits.first() else {
        return Vec::new();
    };
    let what = if derived.is_empty() {
        "its velocity and rates are the log's too".to_string()
    } else {
        format!(
            "its {} (three-point stencil) reach across the gap: treat them with care",
            derived.join(" and ")
        )
    };
    vec![format!(
        "warning: {} exposure(s) fall exactly on a log record beside a gap (the first, '{first}', beside a {gap_s:.3} s gap): position and attitude are the record's; {what}",
        hits.len()
    )]
}

/// Moves an interpolated (antenna) state to the camera: the position plus the event's offset
/// in the local NED frame (docs/CONVENTIONS.md §3: DJI's `N`, `E`, `V` with V positive down,
/// already rotated by the gimbal attitude). Velocity and attitude are the vehicle's.
fn move_to_camera(s: &mut State, offset_ned_m: [f64; 3]) {
    let ecef_from_ned = ned_from_ecef(s.position.lat_rad, s.position.lon_rad).transpose();
    s.position_ecef_m += ecef_from_ned * Vector3::from(offset_ned_m);
    s.position = crate::frames::geodesy::ecef_to_geodetic(&s.position_ecef_m);
}

fn refusal_text(r: &Refusal, t_ref: GpsTime) -> String {
    match r {
        Refusal::InGap { length_s, start_s } => format!(
            "inside a {length_s:.3} s trajectory gap from {} (if the log may be interpolated over {length_s:.3} s, raise --max-gap-s above it)",
            t_ref.saturating_plus_seconds(*start_s).describe()
        ),
        _ => r.to_string(),
    }
}

/// A log whose every interval is longer than the gap limit is a low-rate log, not a log
/// full of gaps: say so, with the figure to give `--max-gap-s`.
fn low_rate_check(traj: &Trajectory, v: &Report, max_gap_s: f64) -> Result<()> {
    let n = traj.len();
    if n < 2 || v.gaps.len() < n - 1 {
        return Ok(());
    }
    let shortest = v
        .gaps
        .iter()
        .map(|g| g.length_s)
        .fold(f64::INFINITY, f64::min);
    let median = traj.median_interval_s().unwrap_or(shortest);
    Err(Error::input_at(
        Location::file(&traj.source),
        format!(
            "every one of the log's {} sample intervals is longer than the gap limit of {max_gap_s} s (shortest {shortest:.3} s, median {median:.3} s): a low-rate log — give --max-gap-s a value above its interval (e.g. --max-gap-s {:.1}) to interpolate across it",
            n - 1,
            (median * 1.5).max(shortest * 1.01)
        ),
    ))
}

/// Splits exposures into runs at intervals above 2.5× the median and differentiates
/// positions within each run by the three-point stencil.
fn velocities_from_exposures(rows: &mut [ExposureRow], frame: &MappingFrame) -> Result<()> {
    if rows.len() < 3 {
        return Err(Error::Config(
            "velocities from exposures need at least 3 exposures in a run".into(),
        ));
    }
    let mut d: Vec<f64> = rows
        .windows(2)
        .map(|w| w[1].epoch.seconds_since(w[0].epoch))
        .collect();
    let mid = d.len() / 2;
    let median = *d.select_nth_unstable_by(mid, f64::total_cmp).1;
    let mut start = 0;
    for i in 1..=rows.len() {
        let breaks =
            i == rows.len() || rows[i].epoch.seconds_since(rows[i - 1].epoch) > 2.5 * median;
        if !breaks {
            continue;
        }
        let run = &mut rows[start..i];
        if run.len() < 3 {
            return Err(Error::Config(format!(
                "velocities from exposures: the run of exposures starting at '{}' has only {} exposure(s); 3 are needed",
                run[0].image_id,
                run.len()
            )));
        }
        let t0 = run[0].epoch;
        let t: Vec<f64> = run.iter().map(|r| r.epoch.seconds_since(t0)).collect();
        let p: Vec<Vector3<f64>> = run
            .iter()
            .map(|r| geodetic_to_ecef(&r.state.position))
            .collect();
        let v = stencil::derivative(&t, &p);
        for (r, v_ecef) in run.iter_mut().zip(v) {
            let pos = r.state.position;
            r.state.velocity_ecef_mps = v_ecef;
            r.state.velocity_ned_mps = ned_from_ecef(pos.lat_rad, pos.lon_rad) * v_ecef;
            r.state.nav_rate_radps =
                nav_rate_wrt_inertial_in_nav(pos.lat_rad, pos.h_m, &r.state.velocity_ned_mps);
            if let (Some(rb), Some(w)) = (&r.state.nav_from_body, &r.state.gyro_radps) {
                r.state.nav_from_body_rate =
                    Some(nav_from_body_rate(rb, w, &r.state.nav_rate_radps));
            }
            r.velocity_map_mps = frame.map_from_ecef() * v_ecef;
            r.velocity_source = Source::StencilExposures;
        }
        start = i;
    }
    Ok(())
}
