//! `syncal export FORMAT OUTDIR -o FILE`: the adjusted exterior orientations and the
//! calibration of an output folder, where the engineer needs them (docs/FORMATS.md §3.10).
//!
//! - `eo-csv`: the EO table of `eo_crs.csv` (the project CRS) or, without `[block] crs`, of
//!   the mapping frame — what `syncal import eo-csv` reads back.
//! - `metashape`: Agisoft's reference layout (`# Cameras (n)`, `#Label,X/Easting,…`, ω φ κ,
//!   accuracies in m and deg), labels the image ids; import it in Metashape with the project
//!   CRS and "Omega, Phi, Kappa" rotation angles.
//! - `colmap`: a COLMAP text model folder in the mapping frame (ENU at the project's origin):
//!   `cameras.txt` (PINHOLE, or OPENCV with distortion: f = c / pixel, cx = (x0 + W/2) /
//!   pixel, cy = (H/2 − y0) / pixel, k1ᶜ = k1 c², k2ᶜ = k2 c⁴, p1ᶜ = −p2 c, p2ᶜ = p1 c —
//!   the inverse of the import's), `images.txt` (R_cam_from_world = (R_c^l F)ᵀ with F =
//!   diag(1, −1, −1), t = −R X; no 2-D points), `points3D.txt` (the adjusted points, empty
//!   tracks) and `pose_priors.txt` (`IMAGE_ID NAME X Y Z SIGMA_X SIGMA_Y SIGMA_Z`, metres:
//!   COLMAP keeps pose priors in its database; this file carries them to a script, e.g.
//!   pycolmap's `PosePrior`).
//!
//! Every format also gets the calibration in its notes (Δt, lever arm, boresight), for the
//! tool's GPS/INS offset settings; `calibration.json` has them all with σ's.

use super::tables::{in_crs, write_eo_table};
use crate::block::project::CameraSection;
use crate::block::Outcome;
use crate::error::{Error, Result};
use crate::io::atomic::{write_atomic, write_dir_atomic};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use std::path::Path;

/// What `syncal export` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExportFormat {
    EoCsv,
    Metashape,
    Colmap,
}

/// Writes the export; returns the notes (what was written, the calibration).
/// The mapping frame's origin as people read it.
fn origin_text(o: &Outcome) -> String {
    o.origin_deg_m.map_or("the project's origin".into(), |g| {
        format!("lat {:.9} deg, lon {:.9} deg, h {:.3} m", g[0], g[1], g[2])
    })
}

pub fn export(format: ExportFormat, o: &Outcome, out: &Path) -> Result<Vec<String>> {
    let mut notes = Vec::new();
    let c = in_crs(o)?;
    let frame = match &c {
        Some(c) => format!("CRS {}", c.name),
        None => "the mapping frame (the project has no [block] crs)".to_string(),
    };
    match format {
        ExportFormat::EoCsv => {
            write_eo_table(out, o, c.as_ref())?;
            notes.push(format!("{} images in {frame}", o.images.len()));
        }
        ExportFormat::Metashape => {
            metashape(out, o, c.as_ref())?;
            notes.push(format!("{} cameras in {frame}; in Metashape: Import Reference with that CRS, rotation angles Omega, Phi, Kappa", o.images.len()));
        }
        ExportFormat::Colmap => {
            colmap(out, o)?;
            let at = origin_text(o);
            notes.push(format!(
                "COLMAP text model of {} images, {} points in the mapping frame (ENU at {at})",
                o.images.len(),
                o.points.len()
            ));
        }
    }
    if let Some(d) = o.dt() {
        notes.push(format!("Δt = {:.3} ± {:.3} ms", d.dt_ms, d.sigma_dt_ms));
    }
    for c in super::schema::applied_calibration(o) {
        notes.push(format!(
            "camera {}: lever arm {}, boresight {} (camera frame, docs/CONVENTIONS.md)",
            c.id,
            applied_text(&c.lever_arm_m, "m"),
            applied_text(&c.boresight_mdeg, "mdeg"),
        ));
    }
    Ok(notes)
}

/// Decimals that show a σ with two significant digits (none beyond the nanometre).
fn decimals_for(sigma: f64) -> usize {
    if !(sigma.is_finite() && sigma > 0.0) {
        return 3;
    }
    (1.0 - sigma.log10().floor()).clamp(0.0, 9.0) as usize
}

/// A value as applied, rounded to what its σ supports: `50.2 ± 1.5, …` (estimated) or
/// `0.100, -0.050, 1.200 (fixed)`.
fn applied_text(a: &super::schema::AppliedValue, unit: &str) -> String {
    match a.sigma {
        Some(s) => format!(
            "{} {unit} (estimated)",
            (0..3)
                .map(|k| {
                    let d = decimals_for(s[k]);
                    format!("{:.d$} ± {:.d$}", a.value[k], s[k])
                })
                .collect::<Vec<_>>()
                .join(", ")
        ),
        None => format!(
            "{} {unit} (fixed)",
            a.value.map(|v| format!("{v:.3}")).join(", ")
        ),
    }
}

fn metashape<'o>(out: &Path, o: &'o Outcome, c: Option<&super::tables::InCrs<'o>>) -> Result<()> {
    let rows = super::tables::image_rows(o, c);
    let geographic = c.is_some_and(|c| c.geographic);
    let (xy, prec) = if geographic {
        ("X/Longitude,Y/Latitude", 10)
    } else {
        ("X/Easting,Y/Northing", 4)
    };
    write_atomic(out, |w| {
        writeln!(w, "# Cameras ({})", rows.len())?;
        writeln!(w, "#Label,{xy},Z/Altitude,Omega,Phi,Kappa,X_accuracy,Y_accuracy,Z_accuracy,Omega_accuracy,Phi_accuracy,Kappa_accuracy")?;
        for (i, x, a) in &rows {
            let s = i.sigma_x_mm.map(|v| v * 1e-3);
            let (angles, sa) = if i.attitude_held {
                (",,".to_string(), ",,".to_string())
            } else {
                let t = i.sigma_opk_mdeg.map(|v| v * 1e-3);
                (
                    format!("{:.7},{:.7},{:.7}", a[0], a[1], a[2]),
                    format!("{:.6},{:.6},{:.6}", t[0], t[1], t[2]),
                )
            };
            writeln!(
                w,
                "{},{:.prec$},{:.prec$},{:.4},{angles},{:.4},{:.4},{:.4},{sa}",
                i.image_id, x[0], x[1], x[2], s[0], s[1], s[2]
            )?;
        }
        Ok(())
    })
}

/// COLMAP's camera line of a section.
fn colmap_camera(k: usize, c: &CameraSection) -> String {
    let p = c.pixel_mm;
    let (w, h) = (c.format_x_mm / p, c.format_y_mm / p);
    let f = c.c_mm / p;
    let (cx, cy) = (c.x0_mm / p + w / 2.0, h / 2.0 - c.y0_mm / p);
    let (wi, hi) = (w.round() as u64, h.round() as u64);
    let d = [
        c.k1_per_mm2 * c.c_mm.powi(2),
        c.k2_per_mm4 * c.c_mm.powi(4),
        -c.p2_per_mm * c.c_mm,
        c.p1_per_mm * c.c_mm,
    ];
    if d.iter().all(|v| *v == 0.0) {
        format!("{} PINHOLE {wi} {hi} {f} {f} {cx} {cy}", k + 1)
    } else {
        format!(
            "{} OPENCV {wi} {hi} {f} {f} {cx} {cy} {} {} {} {}",
            k + 1,
            d[0],
            d[1],
            d[2],
            d[3]
        )
    }
}

fn colmap(out: &Path, o: &Outcome) -> Result<()> {
    let cams = &o.camera_sections;
    if cams.is_empty() {
        return Err(Error::Config(
            "the outcome has no cameras (written by an older syncal): adjust again".into(),
        ));
    }
    let flip = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
    // Images of an outcome without camera ids (older syncal) take the first camera.
    let cam_of = |id: &str| cams.iter().position(|c| c.id == id).unwrap_or(0);
    write_dir_atomic(
        out,
        &[
            "cameras.txt",
            "images.txt",
            "points3D.txt",
            "pose_priors.txt",
        ],
        |tmp| {
            let lines: Vec<String> = cams
                .iter()
                .enumerate()
                .map(|(k, c)| colmap_camera(k, c))
                .collect();
            write_atomic(&tmp.join("cameras.txt"), |w| {
                writeln!(w, "# Camera list with one line of data per camera:\n#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n# written by syncal export")?;
                for l in &lines {
                    writeln!(w, "{l}")?;
                }
                Ok(())
            })?;
            write_atomic(&tmp.join("images.txt"), |w| {
                let at = origin_text(o);
                writeln!(w, "# Image list with two lines of data per image:\n#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n#   POINTS2D[] as (X, Y, POINT3D_ID)\n# world: syncal's mapping frame, ENU at {at}")?;
                for (k, i) in o.images.iter().enumerate() {
                    let a = i.omega_phi_kappa_deg.map(f64::to_radians);
                    let r_cl = crate::frames::OmegaPhiKappa::new(a[0], a[1], a[2]).matrix();
                    let r_cw = (r_cl * flip).transpose();
                    let q = UnitQuaternion::from_matrix(&r_cw);
                    let t = -r_cw * Vector3::from(i.x_m);
                    writeln!(
                        w,
                        "{} {} {} {} {} {} {} {} {} {}\n",
                        k + 1,
                        q.w,
                        q.i,
                        q.j,
                        q.k,
                        t.x,
                        t.y,
                        t.z,
                        cam_of(&i.camera_id) + 1,
                        i.image_id
                    )?;
                }
                Ok(())
            })?;
            write_atomic(&tmp.join("points3D.txt"), |w| {
                writeln!(w, "# 3D point list with one line of data per point:\n#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)")?;
                for (k, p) in o.points.iter().enumerate() {
                    let c = p.coords_m;
                    writeln!(w, "{} {} {} {} 128 128 128 0", k + 1, c[0], c[1], c[2])?;
                }
                Ok(())
            })?;
            write_atomic(&tmp.join("pose_priors.txt"), |w| {
                writeln!(w, "# syncal pose priors: IMAGE_ID NAME X Y Z SIGMA_X SIGMA_Y SIGMA_Z (m, mapping frame)")?;
                for (k, i) in o.images.iter().enumerate() {
                    let (x, s) = (i.x_m, i.sigma_x_mm.map(|v| v * 1e-3));
                    writeln!(
                        w,
                        "{} {} {} {} {} {} {} {}",
                        k + 1,
                        i.image_id,
                        x[0],
                        x[1],
                        x[2],
                        s[0],
                        s[1],
                        s[2]
                    )?;
                }
                Ok(())
            })?;
            Ok(())
        },
    )
}
