//! What an adjustment of a block produced ([`Outcome`]), and its summary from the solved
//! problem: calibration with σ's and correlations, exterior orientations and points with
//! σ's, check-point accuracy, σ̂0 per group, rejected observations and every
//! observation's residual, redundancy number and standardized residual.
//!
//! Check-point differences are adjusted − known. Angles are reported in degrees (EO) and
//! millidegrees (boresight, σ's); σ's of positions in mm. A value that does not exist in a
//! configuration (σ̂0 without redundancy, w of an uncontrolled observation) is `None`,
//! never NaN, so that `outcome.json` reads back.

use super::build::{Built, ObsKind};
use super::data::BlockData;
use crate::adjust::{AdjustError, Adjusted, ParamId, Problem, ResidualId, Snooped};
use crate::error::Result;
use crate::io::block_tables::PointKind;
use crate::io::project::{ControlModel, Project, ShiftModel};
use serde::{Deserialize, Serialize};

/// A value with its a-posteriori σ.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate3 {
    pub value: [f64; 3],
    pub sigma: [f64; 3],
}

/// Self-calibrated distortion k1 (1/mm²), k2 (1/mm⁴), p1, p2 (1/mm) with σ's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Distortion {
    pub value: [f64; 4],
    pub sigma: [f64; 4],
}

/// One GPS shift.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShiftEstimate {
    pub name: String,
    pub value_m: [f64; 3],
    pub sigma_m: [f64; 3],
    /// Linear drift (m/s) with σ, when estimated.
    pub drift_mps: Option<Estimate3>,
    /// Correlation of Δt with each component (when Δt is estimated).
    pub corr_dt: Option<[f64; 3]>,
}

/// The calibration of one camera (what is estimated).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraCalibration {
    pub id: String,
    pub boresight_mdeg: Option<Estimate3>,
    pub lever_arm_m: Option<Estimate3>,
    /// c, x0, y0 (mm).
    pub interior_mm: Option<Estimate3>,
    pub distortion: Option<Distortion>,
}

/// A time offset of one strip, camera, or the block.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DtEstimate {
    pub strip: String,
    pub dt_ms: f64,
    pub sigma_dt_ms: f64,
}

/// Check-point accuracy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CheckPoints {
    pub count: usize,
    pub rms_mm: [f64; 3],
    pub max_mm: [f64; 3],
}

/// σ̂0 of an observation group.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Group {
    pub name: String,
    pub observations: usize,
    pub redundancy: f64,
    pub sigma0: Option<f64>,
}

/// A rejected observation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rejected {
    pub group: String,
    pub what: String,
    pub component: usize,
    pub w: f64,
}

/// Per-image results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImageResult {
    pub image_id: String,
    pub x_m: [f64; 3],
    pub omega_phi_kappa_deg: [f64; 3],
    pub sigma_x_mm: [f64; 3],
    pub sigma_opk_mdeg: [f64; 3],
}

/// Per-point results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointResult {
    pub point_id: String,
    pub kind: PointKind,
    pub coords_m: [f64; 3],
    pub sigma_mm: [f64; 3],
    /// Adjusted − known, for check points (mm).
    pub check_diff_mm: Option<[f64; 3]>,
}

/// One scalar observation after the adjustment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResidualRow {
    pub group: String,
    /// What was observed (image and point, point, image, prior).
    pub observation: String,
    pub component: usize,
    /// v = f(x̂) − l in the observation's unit (None for correlated observations).
    pub residual: Option<f64>,
    /// Redundancy number r_i.
    pub redundancy: f64,
    /// Standardized residual w_i (None where r_i ≈ 0).
    pub standardized: Option<f64>,
    pub rejected: bool,
}

/// Correlations among the calibration parameters, component by component.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CorrelationMatrix {
    pub labels: Vec<String>,
    pub matrix: Vec<Vec<f64>>,
}

/// Everything an adjustment produces.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    pub block: String,
    pub control: ControlModel,
    pub shift_model: ShiftModel,
    pub iterations: usize,
    pub converged: bool,
    /// How the solver ended, in words.
    pub termination: String,
    pub final_cost: f64,
    pub observations: usize,
    pub unknowns: usize,
    pub redundancy: usize,
    /// σ̂0 (None without redundancy).
    pub sigma0: Option<f64>,
    pub groups: Vec<Group>,
    /// Every estimated Δt ("block" for one Δt per block).
    pub dt_estimates: Vec<DtEstimate>,
    pub shifts: Vec<ShiftEstimate>,
    /// Per camera.
    pub cameras: Vec<CameraCalibration>,
    /// Correlation of Δt with the first camera's lever arm.
    pub corr_dt_lever_arm: Option<[f64; 3]>,
    /// Correlations among Δt, the shifts, boresight and lever arm (first camera).
    pub calibration_correlation: Option<CorrelationMatrix>,
    /// Mean INS/GPS speed at the exposures (m/s).
    pub mean_speed_mps: f64,
    /// Δt and σ_Δt as along-track distances at the mean speed (mm).
    pub dt_along_track_mm: Option<[f64; 2]>,
    /// Longest gap of the full trajectory log (s), when the project names it.
    pub trajectory_max_gap_s: Option<f64>,
    pub check_points: CheckPoints,
    pub mean_eo_sigma_mm: [f64; 3],
    pub mean_eo_sigma_mdeg: [f64; 3],
    pub mean_tie_sigma_mm: [f64; 3],
    pub rejected: Vec<Rejected>,
    /// Critical |w| of data snooping, or None when snooping was off.
    pub snooping_critical: Option<f64>,
    pub diagnostics: Vec<String>,
    /// What was converted or assumed while reading the block.
    pub notes: Vec<String>,
    pub images: Vec<ImageResult>,
    pub points: Vec<PointResult>,
    pub residuals: Vec<ResidualRow>,
}

impl Outcome {
    /// The (first) estimated time offset.
    pub fn dt(&self) -> Option<&DtEstimate> {
        self.dt_estimates.first()
    }
    /// Δt (ms) of the first time offset.
    pub fn dt_ms(&self) -> Option<f64> {
        self.dt().map(|d| d.dt_ms)
    }
    /// σ_Δt (ms) of the first time offset.
    pub fn sigma_dt_ms(&self) -> Option<f64> {
        self.dt().map(|d| d.sigma_dt_ms)
    }
    /// The first camera's calibration.
    pub fn first_camera(&self) -> Option<&CameraCalibration> {
        self.cameras.first()
    }
    /// The first camera's boresight (mdeg).
    pub fn boresight_mdeg(&self) -> Option<&Estimate3> {
        self.first_camera()?.boresight_mdeg.as_ref()
    }
    /// The first camera's lever arm (m).
    pub fn lever_arm_m(&self) -> Option<&Estimate3> {
        self.first_camera()?.lever_arm_m.as_ref()
    }
    /// The first camera's interior orientation (mm).
    pub fn interior_mm(&self) -> Option<&Estimate3> {
        self.first_camera()?.interior_mm.as_ref()
    }
}

/// The solved problem and its statistics, as the summary reads them.
struct Solved<'a> {
    prob: &'a Problem,
    adj: &'a mut Adjusted,
}

impl Solved<'_> {
    /// A-posteriori σ's of a block; a missing or non-finite σ is a numerical failure.
    fn sigmas(&mut self, id: ParamId) -> Result<Vec<f64>> {
        match self.adj.sigmas(self.prob, id) {
            Some(s) if s.iter().all(|v| v.is_finite()) => Ok(s),
            _ => Err(AdjustError::Numerical(format!(
                "no finite σ for '{}'",
                self.prob.block(id).name
            ))
            .into()),
        }
    }
    fn values(&self, id: ParamId) -> &[f64] {
        self.prob.values(id)
    }
    fn estimate3(&mut self, id: ParamId, scale: fn(f64) -> f64) -> Result<Estimate3> {
        let s = self.sigmas(id)?;
        let v = self.values(id);
        Ok(Estimate3 {
            value: [scale(v[0]), scale(v[1]), scale(v[2])],
            sigma: [scale(s[0]), scale(s[1]), scale(s[2])],
        })
    }
    /// Correlations among blocks, when all are finite.
    fn correlations(&mut self, ids: &[ParamId]) -> Option<Vec<Vec<f64>>> {
        self.adj
            .correlations(self.prob, ids)
            .filter(|m| m.iter().flatten().all(|v| v.is_finite()))
    }
}

fn identity(v: f64) -> f64 {
    v
}

fn mdeg(v: f64) -> f64 {
    v.to_degrees() * 1e3
}

fn mean3(v: &[[f64; 3]]) -> [f64; 3] {
    let n = v.len().max(1) as f64;
    std::array::from_fn(|i| v.iter().map(|x| x[i]).sum::<f64>() / n)
}

/// What observation block `k` observed, in words.
fn describe(data: &BlockData, obs: &[ObsKind], k: usize) -> String {
    let Some(kind) = obs.get(k) else {
        return format!("observation {k}");
    };
    let image = |i: usize| data.images[i].image_id.clone();
    match kind {
        ObsKind::Image { image: i, point } => {
            format!("{} {}", image(*i), data.points[*point].point_id)
        }
        ObsKind::Gcp { point } => data.points[*point].point_id.clone(),
        ObsKind::Prior { what } => what.clone(),
        ObsKind::Eo { image: i }
        | ObsKind::Position { image: i }
        | ObsKind::Attitude { image: i }
        | ObsKind::Velocity { image: i } => image(*i),
        ObsKind::RelativePosition { from, image: i }
        | ObsKind::RelativeAttitude { from, image: i } => {
            format!("{}→{}", image(*from), image(*i))
        }
    }
}

/// The calibration part: Δt's, shifts with drift and correlation with Δt, cameras.
struct CalibrationSummary {
    dt_estimates: Vec<DtEstimate>,
    shifts: Vec<ShiftEstimate>,
    cameras: Vec<CameraCalibration>,
    corr_dt_lever_arm: Option<[f64; 3]>,
}

fn calibration(s: &mut Solved, b: &Built) -> Result<CalibrationSummary> {
    let mut dt_estimates = Vec::with_capacity(b.dts.len());
    for (n, id) in &b.dts {
        dt_estimates.push(DtEstimate {
            strip: n.clone(),
            dt_ms: s.values(*id)[0] * 1e3,
            sigma_dt_ms: s.sigmas(*id)?[0] * 1e3,
        });
    }
    let dt = b.dts.first().map(|d| d.1);
    let mut shifts = Vec::with_capacity(b.shifts.len());
    for (k, &id) in b.shifts.iter().enumerate() {
        let corr_dt = dt
            .and_then(|dt| s.correlations(&[dt, id]))
            .map(|c| [c[0][1], c[0][2], c[0][3]]);
        let drift_mps = match b.drifts.get(k) {
            Some(&d) => Some(s.estimate3(d, identity)?),
            None => None,
        };
        let e = s.estimate3(id, identity)?;
        shifts.push(ShiftEstimate {
            name: b.shift_names[k].clone(),
            value_m: e.value,
            sigma_m: e.sigma,
            drift_mps,
            corr_dt,
        });
    }
    let mut cameras = Vec::with_capacity(b.cameras.len());
    for c in &b.cameras {
        let opt = |s: &mut Solved, id: Option<ParamId>, f: fn(f64) -> f64| match id {
            Some(id) => s.estimate3(id, f).map(Some),
            None => Ok(None),
        };
        let distortion = match c.distortion {
            Some(id) => {
                let v = s.values(id).to_vec();
                let sg = s.sigmas(id)?;
                Some(Distortion {
                    value: [v[0], v[1], v[2], v[3]],
                    sigma: [sg[0], sg[1], sg[2], sg[3]],
                })
            }
            None => None,
        };
        cameras.push(CameraCalibration {
            id: c.id.clone(),
            boresight_mdeg: opt(s, c.boresight, mdeg)?,
            lever_arm_m: opt(s, c.lever_arm, identity)?,
            interior_mm: opt(s, c.interior, identity)?,
            distortion,
        });
    }
    let corr_dt_lever_arm = match (dt, b.cameras.first().and_then(|c| c.lever_arm)) {
        (Some(dt), Some(la)) => s
            .correlations(&[dt, la])
            .map(|c| [c[0][1], c[0][2], c[0][3]]),
        _ => None,
    };
    Ok(CalibrationSummary {
        dt_estimates,
        shifts,
        cameras,
        corr_dt_lever_arm,
    })
}

/// Labels of a calibration block's components.
fn component_labels(name: &str, n: usize) -> Vec<String> {
    let axes = ["E", "N", "U", "dE/dt", "dN/dt", "dU/dt"];
    (0..n)
        .map(|k| format!("{name} {}", axes.get(k).copied().unwrap_or("?")))
        .collect()
}

/// Correlations among Δt, the GPS shifts, the boresight and the lever arm (first camera).
fn calibration_correlations(s: &mut Solved, b: &Built) -> Option<CorrelationMatrix> {
    let mut ids = Vec::new();
    let mut labels = Vec::new();
    if let Some((_, dt)) = b.dts.first() {
        ids.push(*dt);
        labels.push("Δt".to_string());
    }
    for (k, &id) in b.shifts.iter().enumerate() {
        ids.push(id);
        let name = b
            .shift_names
            .get(k)
            .cloned()
            .unwrap_or_else(|| (k + 1).to_string());
        let size = s.prob.block(id).tangent_size();
        labels.extend(component_labels(&format!("shift {name}"), size));
    }
    let first = b.cameras.first();
    if let Some(id) = first.and_then(|c| c.boresight) {
        ids.push(id);
        labels.extend(["boresight x", "boresight y", "boresight z"].map(String::from));
    }
    if let Some(id) = first.and_then(|c| c.lever_arm) {
        ids.push(id);
        labels.extend(["lever arm x", "lever arm y", "lever arm z"].map(String::from));
    }
    if ids.is_empty() || labels.len() > 64 {
        return None;
    }
    let matrix = s.correlations(&ids)?;
    (matrix.len() == labels.len()).then_some(CorrelationMatrix { labels, matrix })
}

/// Exterior orientations and points with their σ's; check-point differences.
fn images_and_points(
    s: &mut Solved,
    b: &Built,
    data: &BlockData,
) -> Result<(Vec<ImageResult>, Vec<PointResult>)> {
    let mut images = Vec::with_capacity(b.eo.len());
    for (i, &id) in b.eo.iter().enumerate() {
        let sg = s.sigmas(id)?;
        let v = s.values(id);
        images.push(ImageResult {
            image_id: data.images[i].image_id.clone(),
            x_m: [v[0], v[1], v[2]],
            omega_phi_kappa_deg: [v[3].to_degrees(), v[4].to_degrees(), v[5].to_degrees()],
            sigma_x_mm: [sg[0] * 1e3, sg[1] * 1e3, sg[2] * 1e3],
            sigma_opk_mdeg: [mdeg(sg[3]), mdeg(sg[4]), mdeg(sg[5])],
        });
    }
    let mut points = Vec::with_capacity(b.points.len());
    for (k, &id) in b.points.iter().enumerate() {
        let p = &data.points[k];
        let sg = s.sigmas(id)?;
        let v = s.values(id);
        let v = [v[0], v[1], v[2]];
        let check_diff_mm = match (p.kind, p.coords_m) {
            (PointKind::Check, Some(c)) => Some(std::array::from_fn(|i| (v[i] - c[i]) * 1e3)),
            _ => None,
        };
        points.push(PointResult {
            point_id: p.point_id.clone(),
            kind: p.kind,
            coords_m: v,
            sigma_mm: [sg[0] * 1e3, sg[1] * 1e3, sg[2] * 1e3],
            check_diff_mm,
        });
    }
    Ok((images, points))
}

/// RMS and largest |difference| of the check points.
fn check_points(points: &[PointResult]) -> CheckPoints {
    let diffs: Vec<[f64; 3]> = points.iter().filter_map(|p| p.check_diff_mm).collect();
    CheckPoints {
        count: diffs.len(),
        rms_mm: std::array::from_fn(|i| {
            (diffs.iter().map(|d| d[i] * d[i]).sum::<f64>() / diffs.len().max(1) as f64).sqrt()
        }),
        max_mm: std::array::from_fn(|i| diffs.iter().map(|d| d[i].abs()).fold(0.0, f64::max)),
    }
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// Per-group σ̂0, rejected observations and every observation's residual.
fn statistics(
    sn: &Snooped,
    b: &Built,
    data: &BlockData,
) -> (Vec<Group>, Vec<Rejected>, Vec<ResidualRow>) {
    let prob = &b.problem;
    let groups = sn
        .groups
        .iter()
        .filter(|g| g.observations > 0)
        .map(|g| Group {
            name: g.name.clone(),
            observations: g.observations,
            redundancy: g.redundancy,
            sigma0: finite(g.sigma0),
        })
        .collect();
    let rejected = sn
        .rejected
        .iter()
        .map(|r| Rejected {
            group: r.group.clone(),
            what: describe(data, &b.obs, r.residual_block),
            component: r.component,
            w: r.standardized,
        })
        .collect();
    let rejected_blocks: std::collections::HashSet<usize> =
        sn.rejected.iter().map(|r| r.residual_block).collect();
    let residuals = sn
        .observations
        .iter()
        .map(|o| ResidualRow {
            group: prob
                .group_name(prob.residual(ResidualId(o.residual_block)).group)
                .to_string(),
            observation: describe(data, &b.obs, o.residual_block),
            component: o.component,
            residual: finite(o.residual),
            redundancy: o.redundancy,
            standardized: finite(o.standardized),
            rejected: rejected_blocks.contains(&o.residual_block),
        })
        .collect();
    (groups, rejected, residuals)
}

/// Mean INS/GPS speed at the exposures (m/s).
pub(super) fn mean_speed_mps(data: &BlockData) -> f64 {
    data.images
        .iter()
        .zip(&data.exposures)
        .map(|(_, e)| e.velocity_map_mps.norm())
        .sum::<f64>()
        / data.images.len().max(1) as f64
}

/// Findings in words: Δt barely determinable next to the shifts; no convergence.
fn diagnostics(sn: &Snooped, cal: &CalibrationSummary, data: &BlockData) -> Vec<String> {
    let mut out = Vec::new();
    if let Some(d) = cal.dt_estimates.first() {
        let sdt = d.sigma_dt_ms;
        let worst = cal
            .shifts
            .iter()
            .filter_map(|s| s.corr_dt)
            .flat_map(|c| c.into_iter())
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let speed = data
            .exposures
            .iter()
            .map(|e| e.velocity_map_mps.norm())
            .sum::<f64>()
            / data.exposures.len().max(1) as f64;
        if worst > 0.99 {
            out.push(format!(
                "the time offset is barely determinable: σ_Δt = {sdt:.2} ms ({:.0} mm along track at {speed:.0} m/s), correlation with the GPS shifts up to {worst:.3}. At near-constant speed a shift per strip absorbs v·Δt. Cure: one shift per block (if the GPS reference allows), speed changes at the strip ends, or cross strips.",
                sdt * 1e-3 * speed * 1e3
            ));
        }
    }
    if !sn.summary.converged() {
        out.push(format!(
            "the adjustment did not converge: {}",
            sn.summary.termination
        ));
    }
    out
}

/// The outcome of an adjusted block.
pub(super) fn summarise(
    project: &Project,
    data: &BlockData,
    b: &Built,
    sn: &mut Snooped,
) -> Result<Outcome> {
    let (groups, rejected, residuals) = statistics(sn, b, data);
    let diag_input_summary = sn.summary.clone();
    let mut s = Solved {
        prob: &b.problem,
        adj: &mut sn.adjusted,
    };
    let cal = calibration(&mut s, b)?;
    let calibration_correlation = calibration_correlations(&mut s, b);
    let (images, points) = images_and_points(&mut s, b, data)?;
    let adj = &*s.adj;
    let (observations, unknowns, redundancy, sigma0) = (
        adj.observations,
        adj.unknowns,
        adj.redundancy,
        finite(adj.sigma0),
    );
    let mean_speed_mps = mean_speed_mps(data);
    let dt_along_track_mm = cal
        .dt_estimates
        .first()
        .map(|d| [d.dt_ms * mean_speed_mps, d.sigma_dt_ms * mean_speed_mps]);
    let diagnostics = diagnostics(sn, &cal, data);
    let trajectory_max_gap_s = data.trajectory.as_ref().map(|t| {
        t.validation
            .gaps
            .iter()
            .map(|g| g.length_s)
            .fold(0.0, f64::max)
    });
    let sigma_mm =
        |f: fn(&ImageResult) -> [f64; 3]| mean3(&images.iter().map(f).collect::<Vec<_>>());
    let ties: Vec<[f64; 3]> = points
        .iter()
        .filter(|p| p.kind == PointKind::Tie)
        .map(|p| p.sigma_mm)
        .collect();
    Ok(Outcome {
        block: project.block.name.clone(),
        control: project.adjustment.control,
        shift_model: project.adjustment.shift,
        iterations: diag_input_summary.iterations,
        converged: diag_input_summary.converged(),
        termination: diag_input_summary.termination.to_string(),
        final_cost: diag_input_summary.final_cost,
        observations,
        unknowns,
        redundancy,
        sigma0,
        groups,
        dt_estimates: cal.dt_estimates,
        shifts: cal.shifts,
        cameras: cal.cameras,
        corr_dt_lever_arm: cal.corr_dt_lever_arm,
        calibration_correlation,
        mean_speed_mps,
        dt_along_track_mm,
        trajectory_max_gap_s,
        check_points: check_points(&points),
        mean_eo_sigma_mm: sigma_mm(|i| i.sigma_x_mm),
        mean_eo_sigma_mdeg: sigma_mm(|i| i.sigma_opk_mdeg),
        mean_tie_sigma_mm: mean3(&ties),
        rejected,
        snooping_critical: project
            .snooping
            .enabled
            .then_some(project.snooping.critical),
        diagnostics,
        notes: data.notes.clone(),
        images,
        points,
        residuals,
    })
}
