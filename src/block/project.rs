//! The definition of a block project (docs/PROJECT.md): the block and its mapping frame,
//! its files, its cameras, the aerial control and shift models, which calibration
//! parameters are estimated, the a-priori σ's, data snooping, priors and outputs. A
//! [`Project`] is what the adjustment needs to know; reading one from its TOML file (paths
//! made relative to it, every key checked with its line) is done at the border,
//! [`crate::io::project`].

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlockSection {
    pub name: String,
    pub origin_lat_deg: f64,
    pub origin_lon_deg: f64,
    pub origin_h_m: f64,
    /// The CRS of the outputs `eo_crs.csv` and `points_crs.csv` (EPSG:NNNN, a proj string,
    /// `WGS84 UTM 32N`); none: mapping-frame outputs only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crs: Option<String>,
    /// Orthometric output heights with this constant geoid undulation N (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub undulation_m: Option<f64>,
    /// Orthometric output heights with this geoid grid (GTX or ISG; relative to the project).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub geoid: Option<PathBuf>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FilesSection {
    pub images: PathBuf,
    /// Image measurements (optional when EO observations are given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image_points: Option<PathBuf>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<PathBuf>,
    pub exposures: PathBuf,
    /// Exterior orientations of an external aerial triangulation, observed with σ's:
    /// image_id, x_m, y_m, z_m, omega_deg, phi_deg, kappa_deg, sigma_x_m, sigma_y_m,
    /// sigma_z_m, sigma_omega_mdeg, sigma_phi_mdeg, sigma_kappa_mdeg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eo_observations: Option<PathBuf>,
    /// The full trajectory log (CSV with the product's column names, or SBET), for the
    /// exact time offset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectory: Option<PathBuf>,
    /// GPS week of an SBET trajectory's seconds of week.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectory_gps_week: Option<i64>,
    /// A sample interval of the trajectory longer than this is a gap (s; default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectory_max_gap_s: Option<f64>,
    /// Largest plausible speed of the trajectory (m/s; default 400).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectory_max_speed_mps: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSection {
    pub id: String,
    pub c_mm: f64,
    #[serde(default)]
    pub x0_mm: f64,
    #[serde(default)]
    pub y0_mm: f64,
    pub format_x_mm: f64,
    pub format_y_mm: f64,
    pub pixel_mm: f64,
    #[serde(default)]
    pub lever_arm_m: [f64; 3],
    #[serde(default)]
    pub boresight_deg: [f64; 3],
    #[serde(default)]
    pub nodal_m: f64,
    /// Radial (k1 1/mm², k2 1/mm⁴) and decentring (p1, p2 1/mm) distortion: known values or
    /// starting values of the self-calibration.
    #[serde(default)]
    pub k1_per_mm2: f64,
    #[serde(default)]
    pub k2_per_mm4: f64,
    #[serde(default)]
    pub p1_per_mm: f64,
    #[serde(default)]
    pub p2_per_mm: f64,
}

/// The aerial control model (paper section 2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControlModel {
    None,
    SpatialAbsolute,
    SpatioTemporalAbsolute,
    SpatialRelative,
    SpatioTemporalRelative,
}

impl ControlModel {
    /// The name a project file uses (`spatio-temporal-absolute`, …).
    pub fn as_str(self) -> &'static str {
        match self {
            ControlModel::None => "none",
            ControlModel::SpatialAbsolute => "spatial-absolute",
            ControlModel::SpatioTemporalAbsolute => "spatio-temporal-absolute",
            ControlModel::SpatialRelative => "spatial-relative",
            ControlModel::SpatioTemporalRelative => "spatio-temporal-relative",
        }
    }
}

impl std::fmt::Display for ControlModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// GPS shift parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ShiftModel {
    None,
    Block,
    Strip,
}

impl ShiftModel {
    /// The name a project file uses (`none`, `block`, `strip`).
    pub fn as_str(self) -> &'static str {
        match self {
            ShiftModel::None => "none",
            ShiftModel::Block => "block",
            ShiftModel::Strip => "strip",
        }
    }
}

impl std::fmt::Display for ShiftModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdjustmentSection {
    pub control: ControlModel,
    pub shift: ShiftModel,
    #[serde(default = "yes")]
    pub estimate_boresight: bool,
    #[serde(default)]
    pub estimate_lever_arm: bool,
    #[serde(default = "yes")]
    pub estimate_dt: bool,
    #[serde(default)]
    pub attitude_rate: bool,
    #[serde(default)]
    pub map_from_nav: crate::frames::MapFromNavForm,
    /// `first-order` (eqs. 3–4) or `exact` (re-interpolate the trajectory at t + Δt every
    /// iteration; needs [files] trajectory; spatio-temporal absolute control only).
    #[serde(default)]
    pub time_offset: TimeOffsetModel,
    /// One Δt per strip instead of one for the block.
    #[serde(default)]
    pub dt_per_strip: bool,
    /// A linear drift (m/s) of each strip's shift (with shift = "strip").
    #[serde(default)]
    pub shift_drift: bool,
    /// Self-calibration of the interior orientation (c, x0, y0).
    #[serde(default)]
    pub estimate_interior: bool,
    /// Self-calibration of radial and decentring distortion (k1, k2, p1, p2).
    #[serde(default)]
    pub estimate_distortion: bool,
    /// Most Gauss–Newton / Levenberg–Marquardt iterations (default
    /// [`DEFAULT_MAX_ITERATIONS`]); a solve that has not converged by then ends
    /// `not_converged` (exit status 3 of `syncal adjust`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_iterations: Option<usize>,
}

/// The iterations an adjustment may take unless `[adjustment] max_iterations` says.
pub const DEFAULT_MAX_ITERATIONS: usize = 30;

/// How the time offset enters the absolute control.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TimeOffsetModel {
    #[default]
    FirstOrder,
    Exact,
}

fn yes() -> bool {
    true
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SigmasSection {
    pub image_mm: [f64; 2],
    pub position_m: [f64; 3],
    pub attitude_mdeg: [f64; 3],
    pub velocity_mps: [f64; 3],
    /// Relative control (eqs. 5–8); default: the absolute σ's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relative_position_m: Option<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relative_attitude_mdeg: Option<[f64; 3]>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SnoopingSection {
    #[serde(default)]
    pub enabled: bool,
    #[serde(default = "critical")]
    pub critical: f64,
}

fn critical() -> f64 {
    3.29
}

impl Default for SnoopingSection {
    fn default() -> Self {
        SnoopingSection {
            enabled: false,
            critical: 3.29,
        }
    }
}

/// A prior on a calibration parameter: value and σ (in the field's unit).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Prior<T> {
    pub value: T,
    pub sigma: T,
}

/// Optional priors on the calibration parameters.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PriorsSection {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt_ms: Option<Prior<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub boresight_mdeg: Option<Prior<[f64; 3]>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lever_arm_m: Option<Prior<[f64; 3]>>,
    /// Applied to every shift block.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shift_m: Option<Prior<[f64; 3]>>,
}

/// A block project.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Project {
    pub block: BlockSection,
    pub files: FilesSection,
    pub cameras: Vec<CameraSection>,
    pub adjustment: AdjustmentSection,
    pub sigmas: SigmasSection,
    #[serde(default)]
    pub snooping: SnoopingSection,
    #[serde(default)]
    pub priors: PriorsSection,
    #[serde(default, skip_serializing_if = "OutputSection::is_default")]
    pub output: OutputSection,
}

/// Which per-observation rows `residuals.csv` and `outcome.json` keep.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ResidualRows {
    /// Every row up to `block::outcome::AUTO_ALL_ROWS` scalar observations, else the
    /// flagged ones.
    #[default]
    Auto,
    /// Every row, whatever the block's size.
    All,
    /// Only rows with |w| at or above the critical value, and rejected ones.
    Flagged,
}

/// `[output]`: what the result folder holds.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    #[serde(default)]
    pub residuals: ResidualRows,
}

impl OutputSection {
    fn is_default(&self) -> bool {
        *self == OutputSection::default()
    }
}

impl Project {
    /// Every input file of the project, named by its key (`[files] images`, …).
    pub fn input_files(&self) -> Vec<(String, PathBuf)> {
        let f = &self.files;
        let mut v = vec![
            ("[files] images".to_string(), f.images.clone()),
            ("[files] exposures".to_string(), f.exposures.clone()),
        ];
        for (k, p) in [
            ("image_points", &f.image_points),
            ("points", &f.points),
            ("eo_observations", &f.eo_observations),
            ("trajectory", &f.trajectory),
        ] {
            if let Some(p) = p {
                v.push((format!("[files] {k}"), p.clone()));
            }
        }
        v
    }

    /// The validation limits of the project's full trajectory log.
    pub fn trajectory_limits(&self) -> crate::trajectory::validate::Limits {
        let d = crate::trajectory::validate::Limits::default();
        crate::trajectory::validate::Limits {
            max_gap_s: self.files.trajectory_max_gap_s.unwrap_or(d.max_gap_s),
            max_speed_mps: self
                .files
                .trajectory_max_speed_mps
                .unwrap_or(d.max_speed_mps),
        }
    }
}
