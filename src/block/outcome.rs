//! What an adjustment of a block produced ([`Outcome`]), and its summary from the solved
//! problem: calibration with σ's and correlations, exterior orientations and points with
//! σ's, check-point accuracy, σ̂0 per group, rejected observations and every
//! observation's residual, redundancy number and standardized residual.
//!
//! Check-point differences are adjusted − known. Angles are reported in degrees (EO) and
//! millidegrees (boresight, σ's); σ's of positions in mm. A value that does not exist in a
//! configuration (σ̂0 without redundancy, w of an uncontrolled observation) is `None`,
//! never NaN, so that `outcome.json` reads back.

use super::build::{BlockProblem, ObservationKind};
use super::data::BlockData;
use crate::adjust::{AdjustError, BlockSigmas, Covariance, ParamId, Problem, ResidualId, Snooped};
use crate::block::project::{ControlModel, Project, ResidualRows, ShiftModel};
use crate::block::tables::PointKind;
use crate::error::Result;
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

/// Check-point accuracy, against what the adjustment predicts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CheckPoints {
    pub count: usize,
    pub rms_mm: [f64; 3],
    pub max_mm: [f64; 3],
    /// √(mean σ_pred²) per axis: the RMS the adjustment predicts, σ_pred² = σ_adj² + σ_survey².
    pub predicted_rms_mm: [f64; 3],
    /// Mean difference (adjusted − known) per axis.
    pub mean_mm: [f64; 3],
    /// σ of the mean from the full covariance of the adjusted check points (their
    /// correlations through the common calibration included) and the survey σ's; None
    /// without check points.
    pub mean_sigma_mm: Option<[f64; 3]>,
    /// Whether the check points' survey σ's were known (`sigma_*_m` in points.csv).
    pub survey_sigmas_known: bool,
}

/// A group's σ̂0 is testable from this redundancy on: below it σ̂0 is uncertain by more than
/// half its value (σ(σ̂0)/σ̂0 ≈ 1/√(2 Σr)).
pub const MIN_GROUP_REDUNDANCY: f64 = 2.0;

/// A redundancy Σr in words that show a near-zero one as such: 310.3, 9.6885, 2.1e-4.
pub fn format_redundancy(r: f64) -> String {
    if r >= 10.0 {
        format!("{r:.1}")
    } else if r >= 1e-3 || r == 0.0 {
        format!("{r:.4}")
    } else {
        format!("{r:.1e}")
    }
}

/// σ̂0 of an observation group.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Group {
    pub name: String,
    pub observations: usize,
    pub redundancy: f64,
    /// None when the group is not testable (Σr below [`MIN_GROUP_REDUNDANCY`]).
    pub sigma0: Option<f64>,
    pub testable: bool,
}

/// What a calibration component is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ComponentKind {
    Dt,
    Shift,
    ShiftDrift,
    Boresight,
    LeverArm,
    Interior,
    Distortion,
}

/// One estimated scalar of the calibration, in the order of the correlation matrix.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationComponent {
    pub label: String,
    pub kind: ComponentKind,
    /// Axis or element: 0–2 (E N U, x y z, c x0 y0), 0–3 (k1 k2 p1 p2), 0 (Δt).
    pub axis: usize,
    /// The strip (shifts, drifts, Δt per strip) or camera it belongs to.
    pub owner: String,
    pub value: f64,
    pub sigma: f64,
    pub unit: String,
}

/// A rejected observation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rejected {
    pub group: String,
    pub what: String,
    pub component: usize,
    /// The component's name (x, y; E, N, U; heading, pitch, roll; …).
    pub component_name: String,
    pub w: f64,
}

/// Per-image results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImageResult {
    pub image_id: String,
    #[serde(default)]
    pub camera_id: String,
    pub x_m: [f64; 3],
    pub omega_phi_kappa_deg: [f64; 3],
    pub sigma_x_mm: [f64; 3],
    pub sigma_opk_mdeg: [f64; 3],
    /// The angles are held, not solved (nothing observes them): no attitude output.
    #[serde(default)]
    pub attitude_held: bool,
    /// The largest |w| of the image's image coordinates (None without any w).
    #[serde(default)]
    pub max_abs_w: Option<f64>,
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
    /// For check points: the predicted σ of that difference, √(σ_adj² + σ_survey²) (mm).
    pub check_sigma_mm: Option<[f64; 3]>,
}

/// One scalar observation after the adjustment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResidualRow {
    pub group: String,
    /// What was observed (image and point, point, image, prior).
    pub observation: String,
    pub component: usize,
    /// The component's name (x, y; E, N, U; heading, pitch, roll; …).
    pub component_name: String,
    /// v = f(x̂) − l in `unit` (None for correlated observations).
    pub residual: Option<f64>,
    /// mm (image coordinates), m, m/s, rad or s.
    pub unit: String,
    /// Redundancy number r_i.
    pub redundancy: f64,
    /// Standardized residual w_i (None where r_i ≈ 0).
    pub standardized: Option<f64>,
    pub rejected: bool,
}

/// Up to this many scalar observations, `residuals` holds every row with
/// [`ResidualRows::Auto`]; above it, only the flagged ones (a 10,000-image block has
/// ≈ 5.4 million).
pub const AUTO_ALL_ROWS: usize = 200_000;

/// Bin width and half range of the w histograms (σ).
pub const W_HISTOGRAM_BIN: f64 = 0.5;
pub const W_HISTOGRAM_LIMIT: f64 = 5.0;

/// The standardized residuals of one observation group, binned.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WHistogram {
    pub group: String,
    /// Observations with a w (r_i > 0).
    pub values: usize,
    /// Counts per bin of [`W_HISTOGRAM_BIN`] from −[`W_HISTOGRAM_LIMIT`].
    pub counts: Vec<usize>,
    /// |w| ≥ the limit.
    pub outside: usize,
    /// Observations without a w (r_i ≈ 0).
    pub undefined: usize,
}

impl WHistogram {
    fn new(group: &str) -> Self {
        let bins = (2.0 * W_HISTOGRAM_LIMIT / W_HISTOGRAM_BIN).round() as usize;
        WHistogram {
            group: group.to_string(),
            values: 0,
            counts: vec![0; bins],
            outside: 0,
            undefined: 0,
        }
    }

    fn add(&mut self, w: Option<f64>) {
        let Some(w) = w else {
            self.undefined += 1;
            return;
        };
        self.values += 1;
        // Inside the limits w + limit ≥ 0, so truncation is the floor (`floor` itself is
        // a library call on baseline x86-64, once per observation).
        let bin = (w.abs() < W_HISTOGRAM_LIMIT)
            .then(|| ((w + W_HISTOGRAM_LIMIT) / W_HISTOGRAM_BIN) as usize)
            .and_then(|k| self.counts.get_mut(k));
        match bin {
            Some(c) => *c += 1,
            None => self.outside += 1,
        }
    }
}

/// How complete the per-observation rows of an outcome are, and the summaries computed
/// from all of them.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ResidualDetail {
    /// Scalar observations of the block (the rows of a complete table).
    pub rows_total: usize,
    /// Rows kept in `residuals` (and written to residuals.csv).
    pub rows_written: usize,
    /// Every row is kept; otherwise only the flagged ones (|w| ≥ `flag_w`, or rejected).
    pub complete: bool,
    pub flag_w: f64,
    /// Per observation group, in the order of the observations.
    pub histograms: Vec<WHistogram>,
}

impl ResidualDetail {
    /// "the N flagged rows (|w| ≥ X, or rejected) of M scalar observations" when
    /// residuals.csv holds only those; None when it holds every row.
    pub fn flagged_only(&self) -> Option<String> {
        (!self.complete && self.rows_total > 0).then(|| {
            format!(
                "the {} flagged rows (|w| ≥ {}, or rejected) of {} scalar observations",
                self.rows_written, self.flag_w, self.rows_total
            )
        })
    }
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
    /// Every estimated calibration scalar (Δt's, shifts and drifts, boresight, lever arm,
    /// interior orientation, distortion of every camera).
    pub calibration_components: Vec<CalibrationComponent>,
    /// Their correlations, in the same order (labels = the components' labels).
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
    /// Findings made after the adjustment ([`super::diagnose::diagnose`]).
    pub diagnostics: Vec<super::diagnostic::Diagnostic>,
    /// What was converted or assumed while reading the block.
    pub notes: Vec<String>,
    pub images: Vec<ImageResult>,
    pub points: Vec<PointResult>,
    /// The per-observation rows kept ([`ResidualDetail`] says whether all of them).
    pub residuals: Vec<ResidualRow>,
    #[serde(default)]
    pub residual_detail: ResidualDetail,
    /// The mapping frame's origin: latitude, longitude (deg), ellipsoidal height (m).
    #[serde(default)]
    pub origin_deg_m: Option<[f64; 3]>,
    /// The project's CRS for `eo_crs.csv` / `points_crs.csv` (`[block] crs`).
    #[serde(default)]
    pub output_crs: Option<OutputCrs>,
    /// The cameras as adjusted: the project's sections with the estimated boresight, lever
    /// arm, interior orientation and distortion in place of their starting values (what
    /// `syncal export` writes).
    #[serde(default)]
    pub camera_sections: Vec<crate::block::project::CameraSection>,
}

/// The project's camera sections with the estimates of `cal` in place.
fn adjusted_sections(
    project: &Project,
    cal: &[CameraCalibration],
) -> Vec<crate::block::project::CameraSection> {
    project
        .cameras
        .iter()
        .map(|c| {
            let mut c = c.clone();
            if let Some(k) = cal.iter().find(|k| k.id == c.id) {
                if let Some(b) = &k.boresight_mdeg {
                    c.boresight_deg = b.value.map(|v| v * 1e-3);
                }
                if let Some(l) = &k.lever_arm_m {
                    c.lever_arm_m = l.value;
                }
                if let Some(i) = &k.interior_mm {
                    [c.c_mm, c.x0_mm, c.y0_mm] = i.value;
                }
                if let Some(d) = &k.distortion {
                    [c.k1_per_mm2, c.k2_per_mm4, c.p1_per_mm, c.p2_per_mm] = d.value;
                }
            }
            c
        })
        .collect()
}

/// Wall times of one iteration (s): assembly with elimination, factorisation + solve +
/// back-substitution, evaluation (trial and Jacobians).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IterationTiming {
    pub iteration: usize,
    pub assemble_s: f64,
    pub solve_s: f64,
    pub evaluate_s: f64,
}

/// Wall times of an adjustment's phases (s): reading the tables, building the problem, the
/// iterations (each), the covariance factorisation, reliability, the σ's of every parameter
/// with the summary, and the whole; the writing of the outputs is added by the caller.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    pub read_s: f64,
    pub build_s: f64,
    pub iterations: Vec<IterationTiming>,
    /// Solver set-up: layout and symbolic analysis of S, the evaluation at the start, the
    /// first iteration's conditioning check (within `solve_s`).
    #[serde(default)]
    pub symbolic_s: f64,
    #[serde(default)]
    pub first_evaluation_s: f64,
    #[serde(default)]
    pub rank_check_s: f64,
    pub solve_s: f64,
    pub covariance_s: f64,
    pub reliability_s: f64,
    /// Of `reliability_s`: the selected inversion of S.
    #[serde(default)]
    pub selected_inverse_s: f64,
    pub snooping_rounds: usize,
    pub sigmas_and_summary_s: f64,
    pub total_s: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub write_s: Option<f64>,
}

/// The CRS and height kind of the CRS outputs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OutputCrs {
    pub name: String,
    /// Orthometric heights with a constant undulation (m) …
    pub undulation_m: Option<f64>,
    /// … or a geoid grid; ellipsoidal heights without either.
    pub geoid: Option<std::path::PathBuf>,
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
struct Solution<'a> {
    prob: &'a Problem,
    adj: &'a mut Covariance,
}

/// σ's of a block that are there and finite; else a numerical failure naming the block.
fn finite_sigmas<'a>(prob: &Problem, id: ParamId, s: Option<&'a [f64]>) -> Result<&'a [f64]> {
    match s {
        Some(s) if s.iter().all(|v| v.is_finite()) => Ok(s),
        _ => {
            Err(AdjustError::Numerical(format!("no finite σ for '{}'", prob.block(id).name)).into())
        }
    }
}

impl Solution<'_> {
    /// A-posteriori σ's of a block; a missing or non-finite σ is a numerical failure.
    fn sigmas(&mut self, id: ParamId) -> Result<Vec<f64>> {
        let s = self.adj.sigmas(self.prob, id);
        finite_sigmas(self.prob, id, s.as_deref()).map(<[f64]>::to_vec)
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
pub(crate) fn describe(data: &BlockData, obs: &[ObservationKind], k: usize) -> String {
    let Some(kind) = obs.get(k) else {
        return format!("observation {k}");
    };
    let image = |i: usize| data.images[i].image_id.clone();
    match kind {
        ObservationKind::Image {
            image: i, point, ..
        } => {
            format!("{} {}", image(*i), data.points[*point].point_id)
        }
        ObservationKind::Gcp { point } => data.points[*point].point_id.clone(),
        ObservationKind::Prior(p) => p.what.clone(),
        ObservationKind::Eo { image: i }
        | ObservationKind::Position { image: i }
        | ObservationKind::Attitude { image: i }
        | ObservationKind::Velocity { image: i } => image(*i),
        ObservationKind::RelativePosition { from, image: i }
        | ObservationKind::RelativeAttitude { from, image: i } => {
            format!("{}→{}", image(*from), image(*i))
        }
    }
}

/// Name and unit of component `c` of observation block `k`.
fn component(obs: &[ObservationKind], k: usize, c: usize) -> (&'static str, &'static str) {
    obs.get(k).map_or(("?", ""), |o| o.component(c))
}

/// The calibration part: Δt's, shifts with drift and correlation with Δt, cameras.
struct CalibrationSummary {
    dt_estimates: Vec<DtEstimate>,
    shifts: Vec<ShiftEstimate>,
    cameras: Vec<CameraCalibration>,
    corr_dt_lever_arm: Option<[f64; 3]>,
}

fn calibration(s: &mut Solution, b: &BlockProblem) -> Result<CalibrationSummary> {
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
        let opt = |s: &mut Solution, id: Option<ParamId>, f: fn(f64) -> f64| match id {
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

/// One calibration block as the report lists it: label stem, kind, owner, unit, scale
/// from the block's internal unit, and labels of its axes.
struct CalBlock {
    id: ParamId,
    stem: String,
    kind: ComponentKind,
    owner: String,
    unit: &'static str,
    scale: fn(f64) -> f64,
    axes: &'static [&'static str],
}

fn ms(v: f64) -> f64 {
    v * 1e3
}

/// Every estimated calibration block, in the order of the correlation matrix.
fn calibration_blocks(b: &BlockProblem) -> Vec<CalBlock> {
    let mut v = Vec::new();
    let one_dt = b.dts.len() == 1;
    for (name, id) in &b.dts {
        v.push(CalBlock {
            id: *id,
            stem: if one_dt && name == "block" {
                "Δt".into()
            } else {
                format!("Δt ({name})")
            },
            kind: ComponentKind::Dt,
            owner: name.clone(),
            unit: "ms",
            scale: ms,
            axes: &[""],
        });
    }
    for (k, &id) in b.shifts.iter().enumerate() {
        let name = b.shift_names.get(k).cloned().unwrap_or_default();
        v.push(CalBlock {
            id,
            stem: format!("shift {name}"),
            kind: ComponentKind::Shift,
            owner: name.clone(),
            unit: "m",
            scale: identity,
            axes: &["E", "N", "U"],
        });
        if let Some(&d) = b.drifts.get(k) {
            v.push(CalBlock {
                id: d,
                stem: format!("shift {name}"),
                kind: ComponentKind::ShiftDrift,
                owner: name,
                unit: "m/s",
                scale: identity,
                axes: &["dE/dt", "dN/dt", "dU/dt"],
            });
        }
    }
    let multi = b.cameras.len() > 1;
    for c in &b.cameras {
        let named = |what: &str| {
            if multi {
                format!("{what} ({})", c.id)
            } else {
                what.to_string()
            }
        };
        let mut push =
            |id: Option<ParamId>, what: &str, kind, unit, scale: fn(f64) -> f64, axes| {
                if let Some(id) = id {
                    v.push(CalBlock {
                        id,
                        stem: named(what),
                        kind,
                        owner: c.id.clone(),
                        unit,
                        scale,
                        axes,
                    });
                }
            };
        push(
            c.boresight,
            "boresight",
            ComponentKind::Boresight,
            "mdeg",
            mdeg,
            &["x", "y", "z"],
        );
        push(
            c.lever_arm,
            "lever arm",
            ComponentKind::LeverArm,
            "m",
            identity,
            &["x", "y", "z"],
        );
        push(
            c.interior,
            "interior",
            ComponentKind::Interior,
            "mm",
            identity,
            &["c", "x0", "y0"],
        );
        push(
            c.distortion,
            "distortion",
            ComponentKind::Distortion,
            "",
            identity,
            &["k1", "k2", "p1", "p2"],
        );
    }
    v
}

/// The label of one component: the stem and the axis.
fn component_label(stem: &str, axis: &str) -> String {
    match (axis.is_empty(), stem.rsplit_once(" (")) {
        (true, _) => stem.to_string(),
        // "boresight (cam2)" + "x" → "boresight x (cam2)".
        (false, Some((head, tail))) if stem.ends_with(')') && !stem.starts_with("Δt") => {
            format!("{head} {axis} ({tail}")
        }
        _ => format!("{stem} {axis}"),
    }
}

/// Every estimated calibration component with value and σ, and their correlations.
fn calibration_components(
    s: &mut Solution,
    b: &BlockProblem,
) -> Result<(Vec<CalibrationComponent>, Option<CorrelationMatrix>)> {
    let blocks = calibration_blocks(b);
    let mut comps = Vec::new();
    for blk in &blocks {
        let sig = s.sigmas(blk.id)?;
        let val = s.values(blk.id).to_vec();
        for (k, axis) in blk.axes.iter().enumerate() {
            comps.push(CalibrationComponent {
                label: component_label(&blk.stem, axis),
                kind: blk.kind,
                axis: k,
                owner: blk.owner.clone(),
                value: (blk.scale)(val[k]),
                sigma: (blk.scale)(sig[k]),
                unit: blk.unit.to_string(),
            });
        }
    }
    if blocks.is_empty() {
        return Ok((comps, None));
    }
    let ids: Vec<ParamId> = blocks.iter().map(|b| b.id).collect();
    let matrix = s.correlations(&ids);
    let corr = matrix
        .filter(|m| m.len() == comps.len())
        .map(|matrix| CorrelationMatrix {
            labels: comps.iter().map(|c| c.label.clone()).collect(),
            matrix,
        });
    Ok((comps, corr))
}

/// The EOs' and points' σ's at once (the points' in one pass through their cofactors): the
/// σ's of their tangent components, and for each EO whose attitude is solved the σ's of
/// ω, φ, κ from the covariance of its rotation increment, Σ_Γ = M⁻¹ Σ_δθ M⁻ᵀ
/// ([`crate::model::attitude::attitude_sigmas`]; about the camera axes at gimbal lock).
fn eo_and_point_sigmas(s: &mut Solution, b: &BlockProblem) -> (BlockSigmas, Vec<Option<[f64; 3]>>) {
    let ids: Vec<ParamId> = b.eo.iter().chain(&b.points).copied().collect();
    let all = s.adj.sigmas_of(s.prob, &ids);
    let angles =
        b.eo.iter()
            .map(|&id| {
                let q = s.adj.covariance(s.prob, id, id).filter(|q| q.len() == 36)?;
                let v = s.prob.values(id);
                let m_inv = crate::model::attitude::attitude_sigmas(v[4], v[5]).try_inverse()?;
                let theta = nalgebra::Matrix3::from_fn(|i, j| q[(3 + i) * 6 + 3 + j]);
                let angles = m_inv * theta * m_inv.transpose();
                Some([0, 1, 2].map(|k| angles[(k, k)].max(0.0).sqrt()))
            })
            .collect();
    (all, angles)
}

/// Exterior orientations and points with their σ's (`all`); check-point differences.
fn images_and_points(
    prob: &Problem,
    (all, angle_sigmas): &(BlockSigmas, Vec<Option<[f64; 3]>>),
    b: &BlockProblem,
    data: &BlockData,
) -> Result<(Vec<ImageResult>, Vec<PointResult>)> {
    let mut images = Vec::with_capacity(b.eo.len());
    for (i, &id) in b.eo.iter().enumerate() {
        let sg = finite_sigmas(prob, id, all.get(id))?;
        let v = prob.values(id);
        // Angles nothing observes are held (tangent of the centre only): σ 0, as fixed.
        let sa = match (sg.get(3..6), angle_sigmas[i]) {
            (Some(_), Some(a)) if a.iter().all(|v| v.is_finite()) => a.map(mdeg),
            (Some(_), _) => {
                return Err(AdjustError::Numerical(format!(
                    "no finite σ of ω, φ, κ for '{}'",
                    prob.block(id).name
                ))
                .into())
            }
            (None, _) => [0.0; 3],
        };
        images.push(ImageResult {
            image_id: data.images[i].image_id.clone(),
            camera_id: data.images[i].camera_id.clone(),
            x_m: [v[0], v[1], v[2]],
            omega_phi_kappa_deg: [v[3].to_degrees(), v[4].to_degrees(), v[5].to_degrees()],
            sigma_x_mm: [sg[0] * 1e3, sg[1] * 1e3, sg[2] * 1e3],
            sigma_opk_mdeg: sa,
            attitude_held: sg.len() < 6,
            max_abs_w: None,
        });
    }
    let mut points = Vec::with_capacity(b.points.len());
    for (k, &id) in b.points.iter().enumerate() {
        let p = &data.points[k];
        let sg = finite_sigmas(prob, id, all.get(id))?;
        let v = prob.values(id);
        let v = [v[0], v[1], v[2]];
        let check_diff_mm = match (p.kind, p.coords_m) {
            (PointKind::Check, Some(c)) => Some(std::array::from_fn(|i| (v[i] - c[i]) * 1e3)),
            _ => None,
        };
        let survey = p.sigma_m.unwrap_or([0.0; 3]);
        let check_sigma_mm =
            check_diff_mm.map(|_| std::array::from_fn(|i| sg[i].hypot(survey[i]) * 1e3));
        points.push(PointResult {
            point_id: p.point_id.clone(),
            kind: p.kind,
            coords_m: v,
            sigma_mm: [sg[0] * 1e3, sg[1] * 1e3, sg[2] * 1e3],
            check_diff_mm,
            check_sigma_mm,
        });
    }
    Ok((images, points))
}

/// The check points (surveyed coordinates known, as [`images_and_points`] takes them for a
/// difference): their indices in the block's points.
fn check_point_indices(data: &BlockData) -> Vec<usize> {
    (0..data.points.len())
        .filter(|&k| data.points[k].kind == PointKind::Check && data.points[k].coords_m.is_some())
        .collect()
}

/// The cofactor of the mean of the check points' (`cps`) adjusted coordinates, per axis:
/// one combination per axis, one solve for the three ([`Covariance::linear_cofactors`]).
fn check_point_mean_cofactors(
    adj: &Covariance,
    prob: &Problem,
    b: &BlockProblem,
    cps: &[usize],
) -> Vec<Option<f64>> {
    let nf = cps.len().max(1) as f64;
    let per_axis: Vec<Vec<(ParamId, Vec<f64>)>> = (0..3)
        .map(|axis| {
            cps.iter()
                .map(|&k| {
                    let mut g = vec![0.0; 3];
                    g[axis] = 1.0 / nf;
                    (b.points[k], g)
                })
                .collect()
        })
        .collect();
    let combinations: Vec<&[(ParamId, Vec<f64>)]> = per_axis.iter().map(Vec::as_slice).collect();
    adj.linear_cofactors(prob, &combinations)
}

/// RMS and largest |difference| of the check points; the RMS the adjustment predicts; the
/// mean difference and its σ from the full covariance of the adjusted check points (`qs`,
/// [`check_point_mean_cofactors`]) and the survey σ's.
fn check_points(
    s0: f64,
    (cps, qs): (&[usize], Vec<Option<f64>>),
    data: &BlockData,
    points: &[PointResult],
) -> CheckPoints {
    let diffs: Vec<[f64; 3]> = points.iter().filter_map(|p| p.check_diff_mm).collect();
    let n = diffs.len();
    let nf = n.max(1) as f64;
    let preds: Vec<[f64; 3]> = points.iter().filter_map(|p| p.check_sigma_mm).collect();
    let survey_sigmas_known = cps.iter().all(|&k| data.points[k].sigma_m.is_some());
    let mut mean_sigma_mm = Some([0.0; 3]);
    for (axis, q) in qs.into_iter().enumerate() {
        let survey: f64 = cps
            .iter()
            .map(|&k| data.points[k].sigma_m.map_or(0.0, |v| v[axis] * v[axis]))
            .sum::<f64>()
            / (nf * nf);
        match (q, mean_sigma_mm.as_mut()) {
            (Some(q), Some(m)) if n > 0 => m[axis] = (s0 * s0 * q + survey).max(0.0).sqrt() * 1e3,
            _ => mean_sigma_mm = None,
        }
    }
    CheckPoints {
        count: n,
        rms_mm: std::array::from_fn(|i| {
            (diffs.iter().map(|d| d[i] * d[i]).sum::<f64>() / nf).sqrt()
        }),
        max_mm: std::array::from_fn(|i| diffs.iter().map(|d| d[i].abs()).fold(0.0, f64::max)),
        predicted_rms_mm: std::array::from_fn(|i| {
            (preds.iter().map(|p| p[i] * p[i]).sum::<f64>() / nf).sqrt()
        }),
        mean_mm: std::array::from_fn(|i| diffs.iter().map(|d| d[i]).sum::<f64>() / nf),
        mean_sigma_mm,
        survey_sigmas_known,
    }
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// What [`statistics`] reads of the engine's outcome.
#[derive(Clone, Copy)]
struct EngineStats<'a> {
    groups: &'a [crate::adjust::GroupStats],
    rejected: &'a [crate::adjust::Rejection],
    observations: &'a crate::adjust::Reliabilities,
}

/// What [`statistics`] makes of the engine's per-observation reliability.
struct Statistics {
    groups: Vec<Group>,
    rejected: Vec<Rejected>,
    residuals: Vec<ResidualRow>,
    detail: ResidualDetail,
    /// Per image: the largest |w| of its image coordinates.
    max_abs_w: Vec<Option<f64>>,
}

/// Per-group σ̂0, rejected observations, the residual rows that are kept (all of them, or
/// the flagged ones: see [`ResidualRows`]), and what a report needs of all of them: a
/// histogram of w per group and the largest |w| per image.
fn statistics(
    sn: EngineStats,
    b: &BlockProblem,
    data: &BlockData,
    rows: ResidualRows,
    flag_w: f64,
) -> Statistics {
    let prob = &b.problem;
    let groups: Vec<Group> = sn
        .groups
        .iter()
        .filter(|g| g.observations > 0)
        .map(|g| {
            let testable = g.redundancy >= MIN_GROUP_REDUNDANCY;
            Group {
                name: g.name.clone(),
                observations: g.observations,
                redundancy: g.redundancy,
                sigma0: finite(g.sigma0).filter(|_| testable),
                testable,
            }
        })
        .collect();
    let rejected = sn
        .rejected
        .iter()
        .map(|r| Rejected {
            group: r.group.clone(),
            what: describe(data, &b.obs, r.residual_block),
            component: r.component,
            component_name: component(&b.obs, r.residual_block, r.component).0.into(),
            w: r.standardized,
        })
        .collect();
    let rejected_blocks: std::collections::HashSet<usize> =
        sn.rejected.iter().map(|r| r.residual_block).collect();
    let complete = match rows {
        ResidualRows::All => true,
        ResidualRows::Flagged => false,
        ResidualRows::Auto => sn.observations.len() <= AUTO_ALL_ROWS,
    };
    // Histograms in the order their groups first appear; `slot` maps a group to its own.
    let mut histograms: Vec<WHistogram> = Vec::new();
    let mut slot: Vec<Option<usize>> = vec![None; prob.group_names().len()];
    let mut max_abs_w: Vec<Option<f64>> = vec![None; data.images.len()];
    // Each row with its place: the image-coordinate rows (one run of observation blocks)
    // in the measurement file's order, every other row in the problem's.
    let mut residuals: Vec<((usize, usize, usize), ResidualRow)> = Vec::new();
    let mut image_run = None;
    for o in sn.observations.iter() {
        let g = prob.residual(ResidualId(o.residual_block)).group;
        let name = prob.group_name(g);
        let h = *slot[g.0].get_or_insert_with(|| {
            histograms.push(WHistogram::new(name));
            histograms.len() - 1
        });
        let w = finite(o.standardized);
        histograms[h].add(w);
        if let (Some(w), Some(ObservationKind::Image { image, .. })) =
            (w, b.obs.get(o.residual_block))
        {
            let m = &mut max_abs_w[*image];
            *m = Some(m.map_or(w.abs(), |m: f64| m.max(w.abs())));
        }
        let rejected = rejected_blocks.contains(&o.residual_block);
        let flagged = rejected || w.is_some_and(|w| w.abs() >= flag_w);
        if !(complete || flagged) {
            continue;
        }
        let (component_name, unit) = component(&b.obs, o.residual_block, o.component);
        let place = match b.obs.get(o.residual_block) {
            Some(ObservationKind::Image { line, .. }) => (
                *image_run.get_or_insert(o.residual_block),
                *line,
                o.component,
            ),
            _ => (o.residual_block, 0, o.component),
        };
        let row = ResidualRow {
            group: name.to_string(),
            observation: describe(data, &b.obs, o.residual_block),
            component: o.component,
            component_name: component_name.into(),
            residual: finite(o.residual),
            unit: unit.into(),
            redundancy: o.redundancy,
            standardized: w,
            rejected,
        };
        residuals.push((place, row));
    }
    if residuals.windows(2).any(|w| w[0].0 > w[1].0) {
        residuals.sort_by_key(|(place, _)| *place);
    }
    let residuals: Vec<ResidualRow> = residuals.into_iter().map(|(_, row)| row).collect();
    Statistics {
        groups,
        rejected,
        detail: ResidualDetail {
            rows_total: sn.observations.len(),
            rows_written: residuals.len(),
            complete,
            flag_w,
            histograms,
        },
        residuals,
        max_abs_w,
    }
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

/// The outcome of an adjusted block.
pub(super) fn summarise(
    project: &Project,
    data: &BlockData,
    b: &BlockProblem,
    sn: &mut Snooped,
) -> Result<Outcome> {
    // The per-observation statistics (one pass over every scalar observation, on one
    // thread) beside the σ's and the check points' solves.
    let engine = EngineStats {
        groups: &sn.groups,
        rejected: &sn.rejected,
        observations: &sn.observations,
    };
    let adjusted = &mut sn.adjusted;
    let (stats, solved) = rayon::join(
        || {
            statistics(
                engine,
                b,
                data,
                project.output.residuals,
                project.snooping.critical,
            )
        },
        || -> Result<_> {
            let mut s = Solution {
                prob: &b.problem,
                adj: adjusted,
            };
            let cal = calibration(&mut s, b)?;
            let components = calibration_components(&mut s, b)?;
            let all = eo_and_point_sigmas(&mut s, b);
            // The images' and points' results beside the check points' solve.
            let adj = &*s.adj;
            let check = check_point_indices(data);
            let (results, qs) = rayon::join(
                || images_and_points(s.prob, &all, b, data),
                || check_point_mean_cofactors(adj, s.prob, b, &check),
            );
            let (images, points) = results?;
            let cps = check_points(adj.sigma0, (&check, qs), data, &points);
            Ok((cal, components, images, points, cps))
        },
    );
    let (cal, (calibration_components, calibration_correlation), mut images, points, cps) = solved?;
    for (im, w) in images.iter_mut().zip(&stats.max_abs_w) {
        im.max_abs_w = *w;
    }
    let adj = &sn.adjusted;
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
        iterations: sn.summary.iterations,
        converged: sn.summary.converged(),
        termination: sn.summary.termination.to_string(),
        final_cost: sn.summary.final_cost,
        observations,
        unknowns,
        redundancy,
        sigma0,
        groups: stats.groups,
        dt_estimates: cal.dt_estimates,
        shifts: cal.shifts,
        camera_sections: adjusted_sections(project, &cal.cameras),
        cameras: cal.cameras,
        corr_dt_lever_arm: cal.corr_dt_lever_arm,
        calibration_components,
        calibration_correlation,
        mean_speed_mps,
        dt_along_track_mm,
        trajectory_max_gap_s,
        check_points: cps,
        mean_eo_sigma_mm: sigma_mm(|i| i.sigma_x_mm),
        mean_eo_sigma_mdeg: sigma_mm(|i| i.sigma_opk_mdeg),
        mean_tie_sigma_mm: mean3(&ties),
        rejected: stats.rejected,
        snooping_critical: project
            .snooping
            .enabled
            .then_some(project.snooping.critical),
        diagnostics: Vec::new(),
        notes: data.notes.clone(),
        images,
        points,
        residuals: stats.residuals,
        residual_detail: stats.detail,
        origin_deg_m: Some([
            project.block.origin_lat_deg,
            project.block.origin_lon_deg,
            project.block.origin_h_m,
        ]),
        output_crs: project.block.crs.clone().map(|name| OutputCrs {
            name,
            undulation_m: project.block.undulation_m,
            geoid: project.block.geoid.clone(),
        }),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_bins_are_those_of_the_floor_inside_the_limits() {
        let mut h = WHistogram::new("image");
        let ws = [
            -5.0, -4.999, -4.5, -0.25, -1e-300, 0.0, 0.25, 0.5, 4.499, 4.999, 5.0, 7.0, -9.0,
        ];
        for w in ws {
            h.add(Some(w));
        }
        h.add(None);
        let mut want = vec![0usize; h.counts.len()];
        let mut outside = 0;
        for w in ws {
            let k = ((w + W_HISTOGRAM_LIMIT) / W_HISTOGRAM_BIN).floor();
            if w.abs() < W_HISTOGRAM_LIMIT && k >= 0.0 && (k as usize) < want.len() {
                want[k as usize] += 1;
            } else {
                outside += 1;
            }
        }
        assert_eq!(h.counts, want);
        assert_eq!((h.outside, h.undefined, h.values), (outside, 1, ws.len()));
        // −4.999 in the first bin, −0.25 below the middle; −1e-300 (5 − 1e-300 rounds
        // to 5), 0 and 0.25 in the bin from 0; ±5 and beyond outside.
        assert_eq!((want[0], want[9], want[10], outside), (1, 1, 3, 4));
    }
}
