//! A finding on an adjusted block ([`Diagnostic`]): its stable code, severity, the
//! parameters it is about, its numbers and the words that say what to do. Made once after
//! the adjustment ([`super::diagnose`]) and carried identically by every output.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// How much a finding matters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Severity {
    Info,
    Warning,
    Error,
}

impl Severity {
    pub fn as_str(self) -> &'static str {
        match self {
            Severity::Info => "info",
            Severity::Warning => "warning",
            Severity::Error => "error",
        }
    }
}

/// The stable identifier of a finding (docs/REPORT_SCHEMA.md, "Diagnostic codes").
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Code {
    NotConverged,
    DtStripShiftCorrelation,
    DtAlongTrackShiftCorrelation,
    DtShiftCorrelation,
    DtBoresightCorrelation,
    DtLeverArmCorrelation,
    BoresightShiftCorrelation,
    LeverArmVerticalShiftCorrelation,
    LeverArmShiftCorrelation,
    ShiftShiftCorrelation,
    ShiftDriftCorrelation,
    InteriorOrientationCorrelation,
    CalibrationCorrelation,
    Sigma0NotTestable,
    Sigma0Implausible,
    CheckPointBias,
    CheckPointRmsAbovePrediction,
    EstimateBelowSigma,
}

impl Code {
    /// Every code.
    pub const ALL: [Code; 18] = [
        Code::NotConverged,
        Code::DtStripShiftCorrelation,
        Code::DtAlongTrackShiftCorrelation,
        Code::DtShiftCorrelation,
        Code::DtBoresightCorrelation,
        Code::DtLeverArmCorrelation,
        Code::BoresightShiftCorrelation,
        Code::LeverArmVerticalShiftCorrelation,
        Code::LeverArmShiftCorrelation,
        Code::ShiftShiftCorrelation,
        Code::ShiftDriftCorrelation,
        Code::InteriorOrientationCorrelation,
        Code::CalibrationCorrelation,
        Code::Sigma0NotTestable,
        Code::Sigma0Implausible,
        Code::CheckPointBias,
        Code::CheckPointRmsAbovePrediction,
        Code::EstimateBelowSigma,
    ];

    /// The code as report.json writes it.
    pub fn as_str(self) -> &'static str {
        match self {
            Code::NotConverged => "not_converged",
            Code::DtStripShiftCorrelation => "dt_strip_shift_correlation",
            Code::DtAlongTrackShiftCorrelation => "dt_along_track_shift_correlation",
            Code::DtShiftCorrelation => "dt_shift_correlation",
            Code::DtBoresightCorrelation => "dt_boresight_correlation",
            Code::DtLeverArmCorrelation => "dt_lever_arm_correlation",
            Code::BoresightShiftCorrelation => "boresight_shift_correlation",
            Code::LeverArmVerticalShiftCorrelation => "lever_arm_vertical_shift_correlation",
            Code::LeverArmShiftCorrelation => "lever_arm_shift_correlation",
            Code::ShiftShiftCorrelation => "shift_shift_correlation",
            Code::ShiftDriftCorrelation => "shift_drift_correlation",
            Code::InteriorOrientationCorrelation => "interior_orientation_correlation",
            Code::CalibrationCorrelation => "calibration_correlation",
            Code::Sigma0NotTestable => "sigma0_not_testable",
            Code::Sigma0Implausible => "sigma0_implausible",
            Code::CheckPointBias => "check_point_bias",
            Code::CheckPointRmsAbovePrediction => "check_point_rms_above_prediction",
            Code::EstimateBelowSigma => "estimate_below_sigma",
        }
    }
}

/// One finding.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Diagnostic {
    pub code: Code,
    pub severity: Severity,
    /// The finding and its cure, in words (with the numbers).
    pub message: String,
    /// The parameters, groups or points it is about.
    pub subjects: Vec<String>,
    /// Its numbers by name.
    pub values: BTreeMap<String, f64>,
}

impl Diagnostic {
    pub(crate) fn new(code: Code, severity: Severity, message: String) -> Diagnostic {
        Diagnostic {
            code,
            severity,
            message,
            subjects: Vec::new(),
            values: BTreeMap::new(),
        }
    }
    pub(crate) fn value(mut self, k: &str, v: f64) -> Self {
        self.values.insert(k.into(), v);
        self
    }
    pub(crate) fn subjects(mut self, s: Vec<String>) -> Self {
        self.subjects = s;
        self
    }
}

impl std::fmt::Display for Diagnostic {
    /// `warning dt_shift_correlation: words`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} {}: {}",
            self.severity.as_str(),
            self.code.as_str(),
            self.message
        )
    }
}

/// Correlations beyond this are reported.
pub const CORRELATION_LIMIT: f64 = 0.9;
