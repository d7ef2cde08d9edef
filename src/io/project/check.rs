//! Validation of a project when it is loaded: every σ, prior, camera value and limit finite
//! and in range, every file it names present — each error naming the file, the line of the
//! key and the key (`sigmas.image_mm`, `cameras[1].c_mm`, `files.points`).

use crate::block::project::Project;
use crate::error::{Error, Location, Result};
use std::path::Path;

/// Finds the line of `key` in section `section` (the `nth` table of an array of tables
/// like `[[cameras]]`): the text's own line numbers, 1 when not found.
fn line_of(text: &str, section: &str, nth: usize, key: &str) -> usize {
    let mut in_section = false;
    let mut seen = 0;
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.starts_with('[') {
            let name = t.trim_matches(|c| c == '[' || c == ']').trim();
            in_section = name == section && {
                seen += 1;
                seen == nth + 1
            };
            continue;
        }
        if in_section {
            let k = t.split('=').next().unwrap_or("").trim();
            if k == key {
                return i + 1;
            }
        }
    }
    1
}

/// Collects the first problem.
struct Checker<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Checker<'_> {
    fn fail(&self, section: &str, nth: usize, key: &str, message: String) -> Error {
        let line = line_of(self.text, section, nth, key);
        let field = if section.is_empty() {
            key.to_string()
        } else if section == "cameras" {
            format!("cameras[{nth}].{key}")
        } else {
            format!("{section}.{key}")
        };
        Error::input(Location::line(self.path, line), field, message)
    }

    fn finite(&self, section: &str, nth: usize, key: &str, v: &[f64]) -> Result<()> {
        if let Some(x) = v.iter().find(|x| !x.is_finite()) {
            return Err(self.fail(section, nth, key, format!("{x} is not a finite number")));
        }
        Ok(())
    }

    fn positive(&self, section: &str, nth: usize, key: &str, v: &[f64]) -> Result<()> {
        if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
            return Err(self.fail(
                section,
                nth,
                key,
                format!("{x} must be a finite positive number"),
            ));
        }
        Ok(())
    }
}

/// Checks a loaded project (its file paths already made absolute); `text` is the file.
pub fn check(p: &Project, path: &Path, text: &str) -> Result<()> {
    let c = Checker { path, text };
    let b = &p.block;
    let origin =
        crate::frames::Geodetic::from_deg(b.origin_lat_deg, b.origin_lon_deg, b.origin_h_m);
    origin.check().map_err(|e| {
        c.fail(
            "block",
            0,
            "origin_lat_deg",
            format!("the block origin: {e}"),
        )
    })?;
    if let Some(name) = &b.crs {
        crate::frames::crs::Crs::parse(name).map_err(|e| c.fail("block", 0, "crs", e))?;
    }
    if b.undulation_m.is_some() && b.geoid.is_some() {
        return Err(c.fail(
            "block",
            0,
            "undulation_m",
            "give undulation_m or geoid, not both".into(),
        ));
    }
    if let Some(n) = b.undulation_m {
        c.finite("block", 0, "undulation_m", &[n])?;
    }
    check_cameras(&c, p)?;
    let s = &p.sigmas;
    c.positive("sigmas", 0, "image_mm", &s.image_mm)?;
    c.positive("sigmas", 0, "position_m", &s.position_m)?;
    c.positive("sigmas", 0, "attitude_mdeg", &s.attitude_mdeg)?;
    c.positive("sigmas", 0, "velocity_mps", &s.velocity_mps)?;
    if let Some(v) = &s.relative_position_m {
        c.positive("sigmas", 0, "relative_position_m", v)?;
    }
    if let Some(v) = &s.relative_attitude_mdeg {
        c.positive("sigmas", 0, "relative_attitude_mdeg", v)?;
    }
    c.positive("snooping", 0, "critical", &[p.snooping.critical])?;
    let pr = &p.priors;
    if let Some(x) = &pr.dt_ms {
        c.finite("priors", 0, "dt_ms", &[x.value])?;
        c.positive("priors", 0, "dt_ms", &[x.sigma])?;
    }
    for (key, prior) in [
        ("boresight_mdeg", &pr.boresight_mdeg),
        ("lever_arm_m", &pr.lever_arm_m),
        ("shift_m", &pr.shift_m),
    ] {
        if let Some(x) = prior {
            c.finite("priors", 0, key, &x.value)?;
            c.positive("priors", 0, key, &x.sigma)?;
        }
    }
    let f = &p.files;
    for (key, v) in [
        ("trajectory_max_gap_s", f.trajectory_max_gap_s),
        ("trajectory_max_speed_mps", f.trajectory_max_speed_mps),
    ] {
        if let Some(v) = v {
            c.positive("files", 0, key, &[v])?;
        }
    }
    for (key, file) in p.input_files() {
        if !file.is_file() {
            let key = key.trim_start_matches("[files] ");
            return Err(c.fail("files", 0, key, format!("{}: no such file", file.display())));
        }
    }
    Ok(())
}

fn check_cameras(c: &Checker, p: &Project) -> Result<()> {
    let mut ids = std::collections::HashSet::new();
    for (k, cam) in p.cameras.iter().enumerate() {
        if cam.id.trim().is_empty() || !ids.insert(cam.id.as_str()) {
            return Err(c.fail(
                "cameras",
                k,
                "id",
                format!("camera id '{}' is empty or used twice", cam.id),
            ));
        }
        c.positive("cameras", k, "c_mm", &[cam.c_mm])?;
        c.positive("cameras", k, "format_x_mm", &[cam.format_x_mm])?;
        c.positive("cameras", k, "format_y_mm", &[cam.format_y_mm])?;
        c.positive("cameras", k, "pixel_mm", &[cam.pixel_mm])?;
        c.finite("cameras", k, "x0_mm", &[cam.x0_mm])?;
        c.finite("cameras", k, "y0_mm", &[cam.y0_mm])?;
        c.finite("cameras", k, "lever_arm_m", &cam.lever_arm_m)?;
        c.finite("cameras", k, "boresight_deg", &cam.boresight_deg)?;
        c.finite("cameras", k, "nodal_m", &[cam.nodal_m])?;
        c.finite(
            "cameras",
            k,
            "k1_per_mm2",
            &[cam.k1_per_mm2, cam.k2_per_mm4, cam.p1_per_mm, cam.p2_per_mm],
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_found_in_their_section_and_table() {
        let text = "[block]\nname = \"x\"\n[[cameras]]\nc_mm = 1\n[[cameras]]\nid = \"b\"\nc_mm = 0\n[sigmas]\nimage_mm = [0, 1]\n";
        assert_eq!(line_of(text, "cameras", 1, "c_mm"), 7);
        assert_eq!(line_of(text, "cameras", 0, "c_mm"), 4);
        assert_eq!(line_of(text, "sigmas", 0, "image_mm"), 9);
        assert_eq!(line_of(text, "sigmas", 0, "position_m"), 1);
    }
}
