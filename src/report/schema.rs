//! The published JSON documents, as their own types built from an [`Outcome`], so that an
//! internal rename never changes what a pipeline reads: `report.json` ([`ReportJson`],
//! `schema_version` [`SCHEMA_VERSION`], documented field by field in
//! docs/REPORT_SCHEMA.md) and `calibration.json` ([`CalibrationJson`]).
//!
//! Both are written with their keys in alphabetical order (through `serde_json::Value`),
//! pretty-printed.

use crate::block::project::{ControlModel, ShiftModel};
use crate::block::{Estimate3, Outcome};
use crate::error::{Error, Result};
use serde::Serialize;

/// Version of the `report.json` layout (docs/REPORT_SCHEMA.md). 2: added
/// `calibration_correlation`, `mean_speed_mps`, `dt_along_track_mm`, `snooping_critical`,
/// `trajectory_max_gap_s`. 3: `diagnostics` are objects with a code; groups say whether
/// σ̂0 is testable; check points carry their predicted σ's, mean and σ of the mean;
/// `calibration_components`; the correlation covers every calibration component; rejected
/// observations name their component.
pub const SCHEMA_VERSION: u32 = 3;

/// `{value: [3], sigma: [3]}`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ValueSigma {
    pub value: [f64; 3],
    pub sigma: [f64; 3],
}

impl From<&Estimate3> for ValueSigma {
    fn from(e: &Estimate3) -> Self {
        ValueSigma {
            value: e.value,
            sigma: e.sigma,
        }
    }
}

fn vs(e: Option<&Estimate3>) -> Option<ValueSigma> {
    e.map(ValueSigma::from)
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GroupJson {
    pub name: String,
    pub observations: usize,
    pub redundancy: f64,
    /// null when not testable.
    pub sigma0: Option<f64>,
    pub testable: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DtJson {
    pub strip: String,
    pub dt_ms: f64,
    pub sigma_dt_ms: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ShiftJson {
    pub name: String,
    pub value_m: [f64; 3],
    pub sigma_m: [f64; 3],
    pub drift_mps: Option<ValueSigma>,
    pub corr_dt: Option<[f64; 3]>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CameraJson {
    pub id: String,
    pub boresight_mdeg: Option<ValueSigma>,
    pub lever_arm_m: Option<ValueSigma>,
    pub interior_mm: Option<ValueSigma>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CorrelationJson {
    pub labels: Vec<String>,
    pub matrix: Vec<Vec<f64>>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CheckPointJson {
    pub point_id: String,
    /// Adjusted − known (E, N, U).
    pub diff_mm: [f64; 3],
    /// Predicted σ of the difference: √(σ_adjusted² + σ_survey²).
    pub predicted_sigma_mm: [f64; 3],
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CheckPointsJson {
    pub count: usize,
    pub rms_mm: [f64; 3],
    pub max_mm: [f64; 3],
    pub predicted_rms_mm: [f64; 3],
    pub mean_mm: [f64; 3],
    pub mean_sigma_mm: Option<[f64; 3]>,
    pub survey_sigmas_known: bool,
    pub points: Vec<CheckPointJson>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RejectedJson {
    pub group: String,
    pub what: String,
    pub component: usize,
    pub component_name: String,
    pub w: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ComponentJson {
    pub label: String,
    /// dt, shift, shift_drift, boresight, lever_arm, interior, distortion.
    pub kind: crate::block::outcome::ComponentKind,
    pub axis: usize,
    pub owner: String,
    pub value: f64,
    pub sigma: f64,
    pub unit: String,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DiagnosticJson {
    /// docs/REPORT_SCHEMA.md, "Diagnostic codes".
    pub code: String,
    /// info, warning, error.
    pub severity: crate::block::Severity,
    pub message: String,
    pub subjects: Vec<String>,
    pub values: std::collections::BTreeMap<String, f64>,
}

/// `report.json`, schema version 3.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReportJson {
    pub schema_version: u32,
    pub block: String,
    pub control: ControlModel,
    pub shift_model: ShiftModel,
    pub iterations: usize,
    pub converged: bool,
    pub final_cost: f64,
    pub observations: usize,
    pub unknowns: usize,
    pub redundancy: usize,
    pub sigma0: Option<f64>,
    pub groups: Vec<GroupJson>,
    pub dt_ms: Option<f64>,
    pub sigma_dt_ms: Option<f64>,
    pub dt_estimates: Vec<DtJson>,
    pub dt_along_track_mm: Option<[f64; 2]>,
    pub mean_speed_mps: f64,
    pub shifts: Vec<ShiftJson>,
    pub boresight_mdeg: Option<ValueSigma>,
    pub lever_arm_m: Option<ValueSigma>,
    pub interior_mm: Option<ValueSigma>,
    pub cameras: Vec<CameraJson>,
    /// [[k1, k2, p1, p2], [σ…]].
    pub distortion: Option<[[f64; 4]; 2]>,
    pub corr_dt_lever_arm: Option<[f64; 3]>,
    pub calibration_components: Vec<ComponentJson>,
    pub calibration_correlation: Option<CorrelationJson>,
    pub check_points: CheckPointsJson,
    pub mean_eo_sigma_mm: [f64; 3],
    pub mean_eo_sigma_mdeg: [f64; 3],
    pub mean_tie_sigma_mm: [f64; 3],
    pub rejected: Vec<RejectedJson>,
    pub snooping_critical: Option<f64>,
    pub residual_rows: ResidualRowsJson,
    pub trajectory_max_gap_s: Option<f64>,
    pub diagnostics: Vec<DiagnosticJson>,
    pub notes: Vec<String>,
    /// Wall times of the phases (s), with `syncal adjust --timings` only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub timings: Option<crate::block::outcome::Timings>,
}

/// What residuals.csv holds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ResidualRowsJson {
    pub total: usize,
    pub written: usize,
    pub complete: bool,
    pub flag_w: f64,
}

fn shifts(o: &Outcome) -> Vec<ShiftJson> {
    o.shifts
        .iter()
        .map(|s| ShiftJson {
            name: s.name.clone(),
            value_m: s.value_m,
            sigma_m: s.sigma_m,
            drift_mps: vs(s.drift_mps.as_ref()),
            corr_dt: s.corr_dt,
        })
        .collect()
}

fn check_points(o: &Outcome) -> CheckPointsJson {
    let cp = &o.check_points;
    CheckPointsJson {
        count: cp.count,
        rms_mm: cp.rms_mm,
        max_mm: cp.max_mm,
        predicted_rms_mm: cp.predicted_rms_mm,
        mean_mm: cp.mean_mm,
        mean_sigma_mm: cp.mean_sigma_mm,
        survey_sigmas_known: cp.survey_sigmas_known,
        points: o
            .points
            .iter()
            .filter_map(|p| {
                Some(CheckPointJson {
                    point_id: p.point_id.clone(),
                    diff_mm: p.check_diff_mm?,
                    predicted_sigma_mm: p.check_sigma_mm?,
                })
            })
            .collect(),
    }
}

impl ReportJson {
    /// The report of an outcome.
    pub fn new(o: &Outcome) -> ReportJson {
        let first = o.first_camera();
        ReportJson {
            schema_version: SCHEMA_VERSION,
            block: o.block.clone(),
            control: o.control,
            shift_model: o.shift_model,
            iterations: o.iterations,
            converged: o.converged,
            final_cost: o.final_cost,
            observations: o.observations,
            unknowns: o.unknowns,
            redundancy: o.redundancy,
            sigma0: o.sigma0,
            groups: o
                .groups
                .iter()
                .map(|g| GroupJson {
                    name: g.name.clone(),
                    observations: g.observations,
                    redundancy: g.redundancy,
                    sigma0: g.sigma0,
                    testable: g.testable,
                })
                .collect(),
            dt_ms: o.dt_ms(),
            sigma_dt_ms: o.sigma_dt_ms(),
            dt_estimates: o
                .dt_estimates
                .iter()
                .map(|d| DtJson {
                    strip: d.strip.clone(),
                    dt_ms: d.dt_ms,
                    sigma_dt_ms: d.sigma_dt_ms,
                })
                .collect(),
            dt_along_track_mm: o.dt_along_track_mm,
            mean_speed_mps: o.mean_speed_mps,
            shifts: shifts(o),
            boresight_mdeg: vs(o.boresight_mdeg()),
            lever_arm_m: vs(o.lever_arm_m()),
            interior_mm: vs(o.interior_mm()),
            cameras: o
                .cameras
                .iter()
                .map(|c| CameraJson {
                    id: c.id.clone(),
                    boresight_mdeg: vs(c.boresight_mdeg.as_ref()),
                    lever_arm_m: vs(c.lever_arm_m.as_ref()),
                    interior_mm: vs(c.interior_mm.as_ref()),
                })
                .collect(),
            distortion: first
                .and_then(|c| c.distortion.as_ref())
                .map(|d| [d.value, d.sigma]),
            corr_dt_lever_arm: o.corr_dt_lever_arm,
            calibration_correlation: o.calibration_correlation.as_ref().map(|c| CorrelationJson {
                labels: c.labels.clone(),
                matrix: c.matrix.clone(),
            }),
            calibration_components: o
                .calibration_components
                .iter()
                .map(|c| ComponentJson {
                    label: c.label.clone(),
                    kind: c.kind,
                    axis: c.axis,
                    owner: c.owner.clone(),
                    value: c.value,
                    sigma: c.sigma,
                    unit: c.unit.clone(),
                })
                .collect(),
            check_points: check_points(o),
            mean_eo_sigma_mm: o.mean_eo_sigma_mm,
            mean_eo_sigma_mdeg: o.mean_eo_sigma_mdeg,
            mean_tie_sigma_mm: o.mean_tie_sigma_mm,
            rejected: o
                .rejected
                .iter()
                .map(|r| RejectedJson {
                    group: r.group.clone(),
                    what: r.what.clone(),
                    component: r.component,
                    component_name: r.component_name.clone(),
                    w: r.w,
                })
                .collect(),
            snooping_critical: o.snooping_critical,
            residual_rows: ResidualRowsJson {
                total: o.residual_detail.rows_total,
                written: o.residual_detail.rows_written,
                complete: o.residual_detail.complete,
                flag_w: o.residual_detail.flag_w,
            },
            trajectory_max_gap_s: o.trajectory_max_gap_s,
            diagnostics: o
                .diagnostics
                .iter()
                .map(|d| DiagnosticJson {
                    code: d.code.as_str().into(),
                    severity: d.severity,
                    message: d.message.clone(),
                    subjects: d.subjects.clone(),
                    values: d.values.clone(),
                })
                .collect(),
            notes: o.notes.clone(),
            timings: None,
        }
    }
}

/// `calibration.json`: the calibration alone, for the systems that apply it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CalibrationJson {
    pub schema_version: u32,
    pub dt_ms: Option<f64>,
    pub sigma_dt_ms: Option<f64>,
    pub shifts: Vec<ShiftJson>,
    /// The first camera's (as `cameras[0]`).
    pub boresight_mdeg: Option<AppliedValue>,
    pub lever_arm_m: Option<AppliedValue>,
    pub cameras: Vec<CameraCalibrationJson>,
}

/// A calibration quantity as applied: the estimate with its σ's, or the project's fixed
/// value (`estimated: false`, σ null) — what a user feeds back into the INS software.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AppliedValue {
    pub value: [f64; 3],
    pub sigma: Option<[f64; 3]>,
    pub estimated: bool,
}

impl AppliedValue {
    fn of(estimate: Option<&Estimate3>, fixed: [f64; 3]) -> AppliedValue {
        match estimate {
            Some(e) => AppliedValue {
                value: e.value,
                sigma: Some(e.sigma),
                estimated: true,
            },
            None => AppliedValue {
                value: fixed,
                sigma: None,
                estimated: false,
            },
        }
    }
}

/// One camera's boresight and lever arm as applied.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CameraCalibrationJson {
    pub id: String,
    pub boresight_mdeg: AppliedValue,
    pub lever_arm_m: AppliedValue,
}

/// Every camera's boresight (mdeg) and lever arm (m) as applied.
pub fn applied_calibration(o: &Outcome) -> Vec<CameraCalibrationJson> {
    o.camera_sections
        .iter()
        .map(|s| {
            let k = o.cameras.iter().find(|k| k.id == s.id);
            CameraCalibrationJson {
                id: s.id.clone(),
                boresight_mdeg: AppliedValue::of(
                    k.and_then(|k| k.boresight_mdeg.as_ref()),
                    s.boresight_deg.map(|v| v * 1e3),
                ),
                lever_arm_m: AppliedValue::of(
                    k.and_then(|k| k.lever_arm_m.as_ref()),
                    s.lever_arm_m,
                ),
            }
        })
        .collect()
}

impl CalibrationJson {
    pub fn new(o: &Outcome) -> CalibrationJson {
        let cameras = applied_calibration(o);
        CalibrationJson {
            schema_version: SCHEMA_VERSION,
            dt_ms: o.dt_ms(),
            sigma_dt_ms: o.sigma_dt_ms(),
            shifts: shifts(o),
            boresight_mdeg: cameras.first().map(|c| c.boresight_mdeg.clone()),
            lever_arm_m: cameras.first().map(|c| c.lever_arm_m.clone()),
            cameras,
        }
    }
}

/// A document as a JSON value with its keys in alphabetical order.
pub fn to_value(doc: &impl Serialize) -> Result<serde_json::Value> {
    serde_json::to_value(doc).map_err(|e| Error::Config(format!("internal: JSON: {e}")))
}

/// A document as pretty-printed JSON text (keys in alphabetical order).
pub fn to_pretty(doc: &impl Serialize) -> Result<String> {
    serde_json::to_string_pretty(&to_value(doc)?)
        .map_err(|e| Error::Config(format!("internal: JSON: {e}")))
}
