//! The block project file (TOML): what `syncal adjust` reads. Every key and table is
//! documented for users in docs/PROJECT.md; [`TEMPLATE`] is a complete commented project
//! (what `syncal init` writes), [`TABLE_TEMPLATES`] its tables with their headers.

pub mod check;
pub mod exposures;
pub mod ground_points;
pub mod tables;

use crate::error::{Error, Location, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A commented project file: every section and key, with the values a new project starts
/// from (`syncal init` writes it).
pub const TEMPLATE: &str = r#"# syncal project (docs/PROJECT.md). Units are in the key names.

[block]
name = "my-block"
origin_lat_deg = 45.19        # mapping-frame origin (ENU tangent here), WGS84
origin_lon_deg = 9.16
origin_h_m = 120.0            # ellipsoidal
# crs = "EPSG:32632"          # also write eo_crs.csv / points_crs.csv in this CRS
# undulation_m = 47.6         # … with orthometric heights h − N (or geoid = "grid.gtx")

[files]                       # paths relative to this file
images = "images.csv"         # image_id, camera_id, strip_id, t_recorded_gps_s
image_points = "image_points.csv"  # image_id, point_id, x_mm, y_mm (or col_px, row_px)
points = "points.csv"         # point_id, kind (gcp|check|tie), e_m, n_m, u_m, sigma_e_m, sigma_n_m, sigma_u_m
exposures = "exposures.csv"   # written by `syncal ingest --origin 45.19,9.16,120.0`
# eo_observations = "eo_observations.csv"  # EO of an external AT with σ's
# trajectory = "trajectory.out"    # the full log (exact time offset, report profile)
# trajectory_gps_week = 2150       # the week of an SBET log's seconds of week
# trajectory_max_gap_s = 1.0       # longer sample intervals are gaps

[[cameras]]
id = "cam1"
c_mm = 150.0                  # principal distance
x0_mm = 0.0                   # principal point (x right, y up, from the format centre)
y0_mm = 0.0
format_x_mm = 230.0
format_y_mm = 230.0
pixel_mm = 0.012
lever_arm_m = [0.0, 0.0, 0.0]     # A^c, camera frame: known value or starting value
boresight_deg = [0.0, 0.0, 0.0]   # starting value of the boresight Υ
nodal_m = 0.0

[adjustment]
control = "spatio-temporal-absolute"  # none | spatial-absolute | spatio-temporal-absolute | spatial-relative | spatio-temporal-relative
shift = "block"                  # none | block | strip
estimate_boresight = true
estimate_lever_arm = false
estimate_dt = true
attitude_rate = false            # eq. 4 (Ṙ Δt) in the attitude control
map_from_nav = "rigorous"        # rigorous | paper-constant
time_offset = "first-order"      # first-order (eqs. 3–4) | exact (needs [files] trajectory)
dt_per_strip = false             # one Δt per strip
shift_drift = false              # a linear drift of each strip's shift (shift = "strip")
estimate_interior = false        # self-calibrate c, x0, y0
estimate_distortion = false      # self-calibrate k1, k2, p1, p2 (camera keys k1_per_mm2 …)

[sigmas]                         # 1 σ of each observation group
image_mm = [0.005, 0.005]
position_m = [0.05, 0.05, 0.07]  # e, n, u
attitude_mdeg = [8.0, 5.0, 5.0]  # heading, pitch, roll
velocity_mps = [0.005, 0.005, 0.005]
# relative_position_m = [0.04, 0.04, 0.08]   # relative control (eqs. 5–8)
# relative_attitude_mdeg = [2.7, 2.7, 2.7]

[snooping]                       # Baarda's data snooping
enabled = false
critical = 3.29

[priors]                         # optional, on estimated calibration parameters
# dt_ms = { value = 0.0, sigma = 50.0 }
# boresight_mdeg = { value = [0.0, 0.0, 0.0], sigma = [100.0, 100.0, 100.0] }
# lever_arm_m = { value = [0.0, 0.0, 0.0], sigma = [0.01, 0.01, 0.01] }
# shift_m = { value = [0.0, 0.0, 0.0], sigma = [0.5, 0.5, 0.5] }
"#;

/// The tables of [`TEMPLATE`]: file name and content (comment lines and the header).
pub const TABLE_TEMPLATES: [(&str, &str); 5] = [
    (
        "images.csv",
        "# one row per image: its camera, its strip, its recorded time tag (GPS s)\nimage_id,camera_id,strip_id,t_recorded_gps_s\n",
    ),
    (
        "image_points.csv",
        "# image measurements, camera frame mm (x right, y up); or columns col_px,row_px\nimage_id,point_id,x_mm,y_mm\n",
    ),
    (
        "points.csv",
        "# mapping-frame ENU (m); kind gcp (σ's required), check, or tie (coordinates empty)\npoint_id,kind,e_m,n_m,u_m,sigma_e_m,sigma_n_m,sigma_u_m\n",
    ),
    (
        "eo_observations.csv",
        "# optional: EO of an external AT, mapping frame; omega/phi/kappa of R_c^l = R1 R2 R3\nimage_id,x_m,y_m,z_m,omega_deg,phi_deg,kappa_deg,sigma_x_m,sigma_y_m,sigma_z_m,sigma_omega_mdeg,sigma_phi_mdeg,sigma_kappa_mdeg\n",
    ),
    (
        "exposures.csv",
        "# replace with the table of `syncal ingest --trajectory LOG --events EVENTS --origin LAT,LON,H -o exposures.csv`\n",
    ),
];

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
}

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
    /// Reads a project file; file paths are made relative to its folder.
    pub fn load(path: &Path) -> Result<Project> {
        let text = crate::io::text::read_small_text(
            path,
            crate::io::text::MAX_SETTINGS_BYTES,
            "a project file",
        )?;
        let mut p: Project = toml::from_str(&text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].lines().count().max(1))
                .unwrap_or(1);
            Error::input_at(Location::line(path, line), e.message().to_string())
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        for f in [&mut p.files.images, &mut p.files.exposures]
            .into_iter()
            .chain(p.files.image_points.as_mut())
            .chain(p.files.points.as_mut())
            .chain(p.files.eo_observations.as_mut())
            .chain(p.files.trajectory.as_mut())
            .chain(p.block.geoid.as_mut())
        {
            if f.is_relative() {
                *f = dir.join(&*f);
            }
        }
        if p.cameras.is_empty() {
            return Err(Error::input(
                Location::file(path),
                "cameras",
                "at least one [[cameras]] entry is needed",
            ));
        }
        crate::io::project::check::check(&p, path, &text)?;
        Ok(p)
    }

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

    /// The TOML text of the project.
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string_pretty(self)
            .map_err(|e| Error::Config(format!("cannot write the project file: {e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
[block]
name = "b"
origin_lat_deg = 45.0
origin_lon_deg = 9.0
origin_h_m = 100.0
[files]
images = "images.csv"
exposures = "exposures.csv"
[[cameras]]
id = "cam1"
c_mm = 150.0
format_x_mm = 230.0
format_y_mm = 230.0
pixel_mm = 0.012
[adjustment]
control = "spatio-temporal-absolute"
shift = "block"
map_from_nav = "MAP"
time_offset = "first-order"
[sigmas]
image_mm = [0.005, 0.005]
position_m = [0.05, 0.05, 0.07]
attitude_mdeg = [8.0, 5.0, 5.0]
velocity_mps = [0.005, 0.005, 0.005]
"#;

    fn parse(map_from_nav: &str) -> std::result::Result<Project, toml::de::Error> {
        toml::from_str(&MINIMAL.replace("MAP", map_from_nav))
    }

    #[test]
    fn setting_values_are_kebab_case_as_documented() {
        use crate::frames::MapFromNavForm;
        let p = parse("paper-constant").unwrap();
        assert_eq!(p.adjustment.map_from_nav, MapFromNavForm::PaperConstant);
        assert_eq!(p.adjustment.control, ControlModel::SpatioTemporalAbsolute);
        assert_eq!(p.adjustment.time_offset, TimeOffsetModel::FirstOrder);
        // Projects written by earlier releases still read.
        assert_eq!(
            parse("paper_constant").unwrap().adjustment.map_from_nav,
            MapFromNavForm::PaperConstant
        );
        assert!(parse("paperconstant").is_err());
        // Written back kebab-case.
        let text = p.to_toml().unwrap();
        assert!(text.contains("map_from_nav = \"paper-constant\""), "{text}");
        assert!(
            text.contains("control = \"spatio-temporal-absolute\""),
            "{text}"
        );
    }

    #[test]
    fn display_names_are_the_project_file_names() {
        use ControlModel::*;
        for c in [
            None,
            SpatialAbsolute,
            SpatioTemporalAbsolute,
            SpatialRelative,
            SpatioTemporalRelative,
        ] {
            let written = toml::Value::try_from(c).unwrap();
            assert_eq!(written.as_str(), Some(c.as_str()));
        }
        for m in [ShiftModel::None, ShiftModel::Block, ShiftModel::Strip] {
            let written = toml::Value::try_from(m).unwrap();
            assert_eq!(written.as_str(), Some(m.as_str()));
        }
    }
}
