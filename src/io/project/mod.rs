//! The block project file (TOML): what `syncal adjust` reads. Every key and table is
//! documented for users in docs/PROJECT.md; [`TEMPLATE`] is a complete commented project
//! (what `syncal init` writes), [`TABLE_TEMPLATES`] its tables with their headers.

pub mod block;
pub mod check;
pub mod exposures;
pub mod geoid;
pub mod ground_points;
pub mod tables;

use crate::block::project::Project;
use crate::error::{Error, Location, Result};
use std::path::Path;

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
max_iterations = 30              # not converged by then: outputs written, exit status 3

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

    /// The TOML text of the project.
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string_pretty(self)
            .map_err(|e| Error::Config(format!("cannot write the project file: {e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::block::project::{ControlModel, ShiftModel, TimeOffsetModel};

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
