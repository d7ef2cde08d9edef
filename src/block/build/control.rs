//! Phase 4: the aerial control (module docs of [`super`]; the equations are in
//! [`crate::model::aerial`]).
//!
//! - Absolute, first order: per exposure a position observation (eq. 1, or eq. 3 with a
//!   velocity nuisance block and Δt) and an attitude observation (eq. 2, or eq. 4 with Ṙ Δt
//!   when `attitude_rate`).
//! - Absolute, exact time offset: the full log re-interpolated at t + Δt in every
//!   evaluation (spatio-temporal absolute control only).
//! - Relative (eqs. 5–8): consecutive exposures of one camera in one strip, in time order.

use super::calibration::Calibration;
use super::observations::Observer;
use super::problem::{ObservationKind, Setup};
use super::start::Starts;
use crate::block::project::{ControlModel, TimeOffsetModel};
use crate::error::{Error, Location, Result};
use crate::model::aerial::{
    AttitudeControl, AttitudeControlExact, PositionControl, PositionControlExact,
    RelativeAttitudeControl, RelativePositionControl,
};
use crate::trajectory::interpolate::Interpolator;
use std::sync::Arc;

/// Adds the control observations of the project's model.
pub(super) fn add(
    setup: &Setup,
    starts: &Starts,
    cal: &Calibration,
    obs: &mut Observer,
) -> Result<()> {
    if setup.relative {
        relative(setup, starts, cal, obs)
    } else if setup.control != ControlModel::None
        && setup.project.adjustment.time_offset == TimeOffsetModel::Exact
    {
        absolute_exact(setup, starts, cal, obs)
    } else if setup.control != ControlModel::None {
        absolute(setup, starts, cal, obs)
    } else {
        Ok(())
    }
}

fn attitude_sigmas_rad(mdeg: [f64; 3]) -> [f64; 3] {
    mdeg.map(|v| (v * 1e-3).to_radians())
}

/// The error of a missing Ṙ in the exposure table.
fn missing_rate(setup: &Setup, line: usize) -> Error {
    Error::input(
        Location::line(&setup.project.files.exposures, line),
        "rdot_00_per_s",
        "attitude_rate needs Ṙ in the exposure table",
    )
}

/// Absolute control to first order in Δt (eqs. 1–4).
fn absolute(setup: &Setup, starts: &Starts, cal: &Calibration, obs: &mut Observer) -> Result<()> {
    let sg = &setup.project.sigmas;
    let (sp, sa, sv) = (
        sg.position_m,
        attitude_sigmas_rad(sg.attitude_mdeg),
        sg.velocity_mps,
    );
    let temporal = setup.temporal;
    for (i, e) in setup.data.exposures.iter().enumerate() {
        let x = e.position_map_m;
        let model = PositionControl {
            observed_m: [x[0], x[1], x[2]],
            nodal_m: setup.camera(i).nodal_m,
            temporal,
            drift_tau_s: cal.has_drift().then_some(cal.drift_tau_s[i]),
        };
        let mut params = vec![starts.eo[i], cal.shift_of(i), cal.lever_of(setup, i)];
        if cal.has_drift() {
            params.push(cal.drifts[cal.shift_of_image[i]]);
        }
        if temporal {
            params.push(obs.velocity_block(setup, i, sv)?);
            params.push(cal.dt_of(i));
        }
        let kind = ObservationKind::Position { image: i };
        obs.observe("INS/GPS position", Arc::new(model), &sp, &params, kind)?;
        let Some(att) = e.attitude else {
            continue;
        };
        let rate = if setup.project.adjustment.attitude_rate {
            Some(
                e.nav_from_body_rate
                    .ok_or_else(|| missing_rate(setup, e.line))?,
            )
        } else {
            None
        };
        let model = AttitudeControl {
            observed_rad: [att.heading_rad, att.pitch_rad, att.roll_rad],
            map_from_nav: setup.map_from_nav(i),
            attitude_rate: rate,
        };
        let mut params = vec![starts.eo[i], cal.boresight_of(setup, i)];
        if rate.is_some() {
            params.push(cal.dt_of(i));
        }
        let kind = ObservationKind::Attitude { image: i };
        obs.observe("INS/GPS attitude", Arc::new(model), &sa, &params, kind)?;
    }
    Ok(())
}

/// Absolute control with the exact time offset: the log is re-interpolated at t + Δt.
fn absolute_exact(
    setup: &Setup,
    starts: &Starts,
    cal: &Calibration,
    obs: &mut Observer,
) -> Result<()> {
    if setup.control != ControlModel::SpatioTemporalAbsolute {
        return Err(Error::Config(
            "time_offset = \"exact\" applies to spatio-temporal-absolute control".into(),
        ));
    }
    let full = setup.data.trajectory.as_ref().ok_or_else(|| {
        Error::Config("time_offset = \"exact\" needs [files] trajectory (the full log)".into())
    })?;
    let traj = &full.trajectory;
    let interp = Arc::new(Interpolator::new(
        traj,
        full.limits.max_gap_s,
        Default::default(),
    )?);
    let sg = &setup.project.sigmas;
    let (sp, sa) = (sg.position_m, attitude_sigmas_rad(sg.attitude_mdeg));
    for (i, e) in setup.data.exposures.iter().enumerate() {
        let t = e.epoch.seconds_since(traj.t_ref);
        if let Err(r) = interp.at(t) {
            return Err(Error::Config(format!(
                "time_offset = \"exact\": image '{}' (exposure at {}) cannot be interpolated in the log {}: {r}; trajectory_max_gap_s = {} s ([files] in the project) is the longest interval interpolated across",
                setup.data.images[i].image_id,
                e.epoch.describe(),
                traj.source.display(),
                full.limits.max_gap_s
            )));
        }
        let model = PositionControlExact {
            trajectory: interp.clone(),
            frame: setup.data.frame,
            t_recorded_s: t,
            nodal_m: setup.camera(i).nodal_m,
        };
        let params = [
            starts.eo[i],
            cal.shift_of(i),
            cal.lever_of(setup, i),
            cal.dt_of(i),
        ];
        let kind = ObservationKind::Position { image: i };
        obs.observe("INS/GPS position", Arc::new(model), &sp, &params, kind)?;
        if e.attitude.is_none() {
            continue;
        }
        let model = AttitudeControlExact {
            trajectory: interp.clone(),
            t_recorded_s: t,
            map_from_nav: setup.map_from_nav(i),
        };
        let params = [starts.eo[i], cal.boresight_of(setup, i), cal.dt_of(i)];
        let kind = ObservationKind::Attitude { image: i };
        obs.observe("INS/GPS attitude", Arc::new(model), &sa, &params, kind)?;
    }
    Ok(())
}

/// Consecutive exposures of one camera in one strip (the boresight cancels only there),
/// each run in time order.
fn strip_runs(setup: &Setup) -> Vec<Vec<usize>> {
    let data = setup.data;
    let mut strips: Vec<((String, usize), Vec<usize>)> = Vec::new();
    for (i, im) in data.images.iter().enumerate() {
        let key = (im.strip_id.clone(), setup.cam_of[i]);
        match strips.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(i),
            None => strips.push((key, vec![i])),
        }
    }
    strips
        .into_iter()
        .map(|(_, mut imgs)| {
            imgs.sort_by_key(|&i| data.exposures[i].epoch);
            imgs
        })
        .collect()
}

/// Relative control (eqs. 5–8) between consecutive exposures of every strip.
fn relative(setup: &Setup, starts: &Starts, cal: &Calibration, obs: &mut Observer) -> Result<()> {
    let sg = &setup.project.sigmas;
    let sp = sg.relative_position_m.unwrap_or(sg.position_m);
    let sa = attitude_sigmas_rad(sg.relative_attitude_mdeg.unwrap_or(sg.attitude_mdeg));
    for imgs in strip_runs(setup) {
        for w in imgs.windows(2) {
            relative_pair(setup, starts, cal, obs, (w[0], w[1]), sp, sa)?;
        }
    }
    Ok(())
}

/// The relative position and attitude observations of one pair (t1 = i1 < t2 = i2).
fn relative_pair(
    setup: &Setup,
    starts: &Starts,
    cal: &Calibration,
    obs: &mut Observer,
    (i1, i2): (usize, usize),
    sp: [f64; 3],
    sa: [f64; 3],
) -> Result<()> {
    let data = setup.data;
    let (e1, e2) = (&data.exposures[i1], &data.exposures[i2]);
    let (p1, p2, v1) = (e1.position_map_m, e2.position_map_m, e1.velocity_map_mps);
    let model = RelativePositionControl {
        x1_m: [p1[0], p1[1], p1[2]],
        x2_m: [p2[0], p2[1], p2[2]],
        v1_mps: [v1[0], v1[1], v1[2]],
        nodal_m: setup.camera(i2).nodal_m,
        temporal: setup.temporal,
    };
    let mut params = vec![starts.eo[i1], starts.eo[i2], cal.lever_of(setup, i2)];
    if setup.temporal {
        params.push(obs.velocity_block(setup, i2, setup.project.sigmas.velocity_mps)?);
        params.push(cal.dt_of(i2));
    }
    let kind = ObservationKind::RelativePosition {
        from: i1,
        image: i2,
    };
    obs.observe(
        "INS/GPS relative position",
        Arc::new(model),
        &sp,
        &params,
        kind,
    )?;
    let (Some(a1), Some(a2)) = (e1.attitude, e2.attitude) else {
        return Err(Error::Config(
            "relative attitude control needs attitudes in the exposure table".into(),
        ));
    };
    let rates = if setup.project.adjustment.attitude_rate {
        match (e1.nav_from_body_rate, e2.nav_from_body_rate) {
            (Some(a), Some(b)) => Some((a, b)),
            _ => return Err(missing_rate(setup, e1.line)),
        }
    } else {
        None
    };
    let model = RelativeAttitudeControl {
        nav_from_body1: a1.nav_from_body(),
        observed2_rad: [a2.heading_rad, a2.pitch_rad, a2.roll_rad],
        map_from_nav1: setup.map_from_nav(i1),
        map_from_nav2: setup.map_from_nav(i2),
        rates,
    };
    let mut params = vec![starts.eo[i1], starts.eo[i2]];
    if rates.is_some() {
        params.push(cal.dt_of(i2));
    }
    let kind = ObservationKind::RelativeAttitude {
        from: i1,
        image: i2,
    };
    obs.observe(
        "INS/GPS relative attitude",
        Arc::new(model),
        &sa,
        &params,
        kind,
    )?;
    Ok(())
}
