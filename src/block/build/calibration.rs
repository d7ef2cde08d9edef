//! Phase 2: the calibration blocks — GPS shifts and drifts, lever arm and boresight per
//! camera, time offsets, interior orientation and distortion (module docs of [`super`]).
//!
//! A block the settings do not estimate is still created, held fixed at its known value,
//! so that every model sees the same parameters whatever is estimated. A shift drift D
//! (m/s) of a strip enters as D τ with τ the exposure epoch minus the strip's mean epoch.

use super::problem::{CameraBlocks, Setup};
use crate::adjust::{ParamId, Problem};
use crate::block::project::{CameraSection, ShiftModel, TimeOffsetModel};
use crate::error::{Error, Result};

/// The calibration blocks and which image uses which.
pub(super) struct Calibration {
    pub shifts: Vec<ParamId>,
    /// Strip names in shift order (one "block" entry for a block shift).
    pub shift_names: Vec<String>,
    /// Shift index of each image.
    pub shift_of_image: Vec<usize>,
    pub drifts: Vec<ParamId>,
    /// τ of each image for the drift (s).
    pub drift_tau_s: Vec<f64>,
    /// A zero shift held fixed, for images without a shift.
    pub zero_shift: ParamId,
    pub levers: Vec<ParamId>,
    pub boresights: Vec<ParamId>,
    pub dts: Vec<ParamId>,
    pub dt_names: Vec<String>,
    /// Δt index of each image.
    pub dt_index: Vec<usize>,
    /// Interior orientation and distortion blocks per camera, when self-calibration is on
    /// or distortion is given.
    pub self_cal: Vec<(ParamId, ParamId)>,
}

impl Calibration {
    /// The shift block of image `i` (the fixed zero shift when there is none).
    pub fn shift_of(&self, i: usize) -> ParamId {
        self.shifts
            .get(self.shift_of_image[i])
            .copied()
            .unwrap_or(self.zero_shift)
    }

    pub fn lever_of(&self, setup: &Setup, i: usize) -> ParamId {
        self.levers[setup.cam_of[i]]
    }

    pub fn boresight_of(&self, setup: &Setup, i: usize) -> ParamId {
        self.boresights[setup.cam_of[i]]
    }

    pub fn dt_of(&self, i: usize) -> ParamId {
        self.dts[self.dt_index[i]]
    }

    /// Whether linear shift drifts are estimated.
    pub fn has_drift(&self) -> bool {
        !self.drifts.is_empty()
    }

    /// Whether Δt enters the model and is estimated.
    fn dt_estimated(setup: &Setup) -> bool {
        let adj = &setup.project.adjustment;
        adj.estimate_dt && setup.has_control && (setup.temporal || adj.attitude_rate)
    }

    /// The estimated Δt blocks with their names.
    pub fn estimated_dts(&self, setup: &Setup) -> Vec<(String, ParamId)> {
        if Self::dt_estimated(setup) {
            self.dt_names
                .iter()
                .cloned()
                .zip(self.dts.iter().copied())
                .collect()
        } else {
            Vec::new()
        }
    }

    /// Per camera, the blocks that are estimated.
    pub fn camera_blocks(&self, setup: &Setup) -> Vec<CameraBlocks> {
        let adj = &setup.project.adjustment;
        setup
            .project
            .cameras
            .iter()
            .enumerate()
            .map(|(c, cam)| CameraBlocks {
                id: cam.id.clone(),
                boresight: (adj.estimate_boresight
                    && setup.has_control
                    && setup.boresight_observable
                    && !setup.relative)
                    .then_some(self.boresights[c]),
                lever_arm: (adj.estimate_lever_arm && setup.has_control).then_some(self.levers[c]),
                interior: self
                    .self_cal
                    .get(c)
                    .map(|b| b.0)
                    .filter(|_| adj.estimate_interior),
                distortion: self
                    .self_cal
                    .get(c)
                    .map(|b| b.1)
                    .filter(|_| adj.estimate_distortion),
            })
            .collect()
    }
}

/// GPS shifts: none, one for the block, or one per strip in order of first appearance.
fn add_shifts(
    setup: &Setup,
    prob: &mut Problem,
) -> Result<(Vec<ParamId>, Vec<String>, Vec<usize>)> {
    let data = setup.data;
    let mut names = Vec::new();
    let mut of_image = vec![0usize; data.images.len()];
    let mut shifts = Vec::new();
    if !setup.has_control || setup.relative {
        return Ok((shifts, names, of_image));
    }
    match setup.project.adjustment.shift {
        ShiftModel::None => {}
        ShiftModel::Block => {
            names.push("block".to_string());
            shifts.push(prob.add_block("GPS shift (block)", &[0.0; 3])?);
        }
        ShiftModel::Strip => {
            for (i, im) in data.images.iter().enumerate() {
                let k =
                    match names.iter().position(|s| s == &im.strip_id) {
                        Some(k) => k,
                        None => {
                            names.push(im.strip_id.clone());
                            shifts.push(prob.add_block(
                                format!("GPS shift (strip {})", im.strip_id),
                                &[0.0; 3],
                            )?);
                            names.len() - 1
                        }
                    };
                of_image[i] = k;
            }
        }
    }
    Ok((shifts, names, of_image))
}

/// Linear drift blocks of each strip's shift, with τ about the strip's mean epoch.
fn add_drifts(
    setup: &Setup,
    prob: &mut Problem,
    names: &[String],
    of_image: &[usize],
) -> Result<(Vec<ParamId>, Vec<f64>)> {
    let adj = &setup.project.adjustment;
    let data = setup.data;
    let mut drifts = Vec::new();
    let mut tau = vec![0.0; data.images.len()];
    if adj.shift_drift
        && (adj.shift != ShiftModel::Strip
            || setup.relative
            || adj.time_offset == TimeOffsetModel::Exact)
    {
        return Err(Error::Config(
            "shift_drift needs shift = \"strip\" with first-order absolute control".into(),
        ));
    }
    if !adj.shift_drift || names.is_empty() {
        return Ok((drifts, tau));
    }
    for (k, name) in names.iter().enumerate() {
        drifts.push(prob.add_block(format!("GPS shift drift (strip {name})"), &[0.0; 3])?);
        let members: Vec<usize> = (0..data.images.len())
            .filter(|&i| of_image[i] == k)
            .collect();
        let t0 = data.exposures[members[0]].epoch;
        let mean = members
            .iter()
            .map(|&i| data.exposures[i].epoch.seconds_since(t0))
            .sum::<f64>()
            / members.len() as f64;
        for &i in &members {
            tau[i] = data.exposures[i].epoch.seconds_since(t0) - mean;
        }
    }
    Ok((drifts, tau))
}

/// Lever arm and boresight per camera (fixed unless estimated; fixed for a camera without
/// images).
fn add_mounting(setup: &Setup, prob: &mut Problem) -> Result<(Vec<ParamId>, Vec<ParamId>)> {
    let adj = &setup.project.adjustment;
    let cams = &setup.project.cameras;
    let mut levers = Vec::with_capacity(cams.len());
    let mut boresights = Vec::with_capacity(cams.len());
    for (c, cam) in cams.iter().enumerate() {
        let lever = prob.add_block(setup.label("lever arm", c), &cam.lever_arm_m)?;
        if !(adj.estimate_lever_arm && setup.has_control) {
            prob.set_fixed(lever, true)?;
        }
        levers.push(lever);
        let boresight = prob.add_block(setup.label("boresight", c), &setup.boresight0_rad[c])?;
        if !(adj.estimate_boresight
            && setup.has_control
            && setup.boresight_observable
            && !setup.relative)
        {
            prob.set_fixed(boresight, true)?;
        }
        boresights.push(boresight);
    }
    for c in 0..cams.len() {
        if !setup.cam_of.contains(&c) {
            prob.set_fixed(levers[c], true)?;
            prob.set_fixed(boresights[c], true)?;
        }
    }
    Ok((levers, boresights))
}

/// One Δt, or one per strip and/or camera.
fn add_time_offsets(
    setup: &Setup,
    prob: &mut Problem,
) -> Result<(Vec<ParamId>, Vec<String>, Vec<usize>)> {
    let adj = &setup.project.adjustment;
    let data = setup.data;
    let mut names: Vec<String> = Vec::new();
    let mut index = vec![0usize; data.images.len()];
    for (i, im) in data.images.iter().enumerate() {
        let name = match (setup.multi, adj.dt_per_strip) {
            (false, false) => "block".to_string(),
            (false, true) => im.strip_id.clone(),
            (true, false) => im.camera_id.clone(),
            (true, true) => format!("{} strip {}", im.camera_id, im.strip_id),
        };
        index[i] = match names.iter().position(|n| *n == name) {
            Some(k) => k,
            None => {
                names.push(name);
                names.len() - 1
            }
        };
    }
    let estimated = Calibration::dt_estimated(setup);
    let mut dts = Vec::with_capacity(names.len());
    for n in &names {
        let label = if adj.dt_per_strip || setup.multi {
            format!("time offset ({n})")
        } else {
            "time offset".to_string()
        };
        let id = prob.add_block(label, &[0.0])?;
        if !estimated {
            prob.set_fixed(id, true)?;
        }
        dts.push(id);
    }
    if dts.is_empty() {
        return Err(Error::Config("the block has no images".into()));
    }
    Ok((dts, names, index))
}

fn distortion0(c: &CameraSection) -> [f64; 4] {
    [c.k1_per_mm2, c.k2_per_mm4, c.p1_per_mm, c.p2_per_mm]
}

/// Interior orientation and distortion blocks per camera, when self-calibrated or when
/// distortion is given.
fn add_self_calibration(setup: &Setup, prob: &mut Problem) -> Result<Vec<(ParamId, ParamId)>> {
    let adj = &setup.project.adjustment;
    let cams = &setup.project.cameras;
    let wanted = adj.estimate_interior
        || adj.estimate_distortion
        || cams
            .iter()
            .any(|c| distortion0(c).iter().any(|v| *v != 0.0));
    let mut blocks = Vec::new();
    if !wanted {
        return Ok(blocks);
    }
    for (c, cam) in cams.iter().enumerate() {
        let io = prob.add_block(
            setup.label("interior orientation", c),
            &[cam.c_mm, cam.x0_mm, cam.y0_mm],
        )?;
        prob.set_fixed(io, !adj.estimate_interior)?;
        let di = prob.add_block(setup.label("distortion", c), &distortion0(cam))?;
        prob.set_fixed(di, !adj.estimate_distortion)?;
        if !setup.cam_of.contains(&c) {
            prob.set_fixed(io, true)?;
            prob.set_fixed(di, true)?;
        }
        blocks.push((io, di));
    }
    Ok(blocks)
}

/// Adds every calibration block, in a fixed order.
pub(super) fn add_blocks(setup: &Setup, prob: &mut Problem) -> Result<Calibration> {
    let (shifts, shift_names, shift_of_image) = add_shifts(setup, prob)?;
    let (drifts, drift_tau_s) = add_drifts(setup, prob, &shift_names, &shift_of_image)?;
    let zero_shift = prob.add_block("GPS shift (none)", &[0.0; 3])?;
    prob.set_fixed(zero_shift, true)?;
    let (levers, boresights) = add_mounting(setup, prob)?;
    let (dts, dt_names, dt_index) = add_time_offsets(setup, prob)?;
    let self_cal = add_self_calibration(setup, prob)?;
    Ok(Calibration {
        shifts,
        shift_names,
        shift_of_image,
        drifts,
        drift_tau_s,
        zero_shift,
        levers,
        boresights,
        dts,
        dt_names,
        dt_index,
        self_cal,
    })
}
