//! MicMac (v1, `mm3d`) orientations and ground-point files, read into the shared sparse
//! model ([`crate::io::sfm::model::Model`]; docs/FORMATS.md §3.8).
//!
//! - **`Ori-*/Orientation-<image>.xml`**: `<ExportAPERO><OrientationConique>` with
//!   `TypeProj` eProjStenope, `<Externe><Centre>` (the projection centre C in the world) and
//!   `<ParamRotation><CodageMatr><L1..L3>` — the rows of R, camera → world, for MicMac's
//!   camera axes x right, y down (pixels), z forward: X_world = C + R X_cam. As COLMAP pose:
//!   R_cam_from_world = Rᵀ, t = −Rᵀ C. The image name is the file name between
//!   `Orientation-` and `.xml`. `OrIntImaM2C` must be the identity (resampled images are not
//!   read); `ParamRotation` as angles (`CodageAngulaire`) is refused.
//! - **Calibration** (`FileInterne`, resolved by its file name in the Ori folder — the stored
//!   relative path names the folder as it was when written — or an inline `<Interne>`):
//!   `<CalibrationInternConique>` with `PP` (px), `F` (px), `SzIm`, and `<CalibDistortion>`:
//!   none, `<ModRad>` (centre `CDist`, `CoeffDist` k₁…kₙ: a point at radius r px from the
//!   centre moves to r (1 + k₁ r² + k₂ r⁴ + …), MicMac's "DistM2C": ideal → measured, the
//!   direction of COLMAP's and ours) or `<ModPhgrStd>` (its `RadialePart` plus `P1`, `P2`
//!   decentring and `b1`, `b2` affinity in pixels).
//!   syncal's camera has two radial terms: with more than two, k₁ and k₂ are fitted by least
//!   squares to the whole radial curve from 0 to the farthest image corner and a note gives
//!   the largest difference in pixels; a distortion centre away from the principal point is
//!   taken at the principal point (a note gives the offset); P1, P2 become OpenCV p₂ = P1·F,
//!   p₁ = P2·F; b1, b2 are not modelled (a note gives them when non-zero).
//! - **`Ground-Pts3D.xml`** (`<DicoAppuisFlottant><OneAppuisDAF>` with `Pt`, `NamePt`,
//!   `Incertitude`) and **`GroundMeasure.xml`** (`<SetOfMesureAppuisFlottants>
//!   <MesureAppuiFlottant1Im><NameIm><OneMesureAF1I><NamePt><PtIm>`): named points surveyed in
//!   the model's world, with σ = `Incertitude` (m), and their measurements in pixels.
//! - **Pixels**: MicMac's pixel coordinates (PP, PtIm) are taken as they are, as corner-origin
//!   pixels (docs/CONVENTIONS.md §4). Were MicMac's origin the centre of the top-left pixel,
//!   PP and every measurement would move by the same half pixel: the image rays, and so the
//!   adjustment, do not change; only x0, y0 would read half a pixel off.

use crate::error::{Error, Location, Result};
use crate::io::sfm::model::{Camera, CameraModel, Image, Model, NamedPoint, Surveyed};
use crate::io::xml::{child, child_text, children, Xml};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Reads every `Orientation-*.xml` of an Ori folder with its calibrations.
pub fn read(ori: &Path) -> Result<Model> {
    let entries = std::fs::read_dir(ori).map_err(|e| Error::io(ori, e))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|f| f.to_str())
                .is_some_and(|f| f.starts_with("Orientation-") && f.ends_with(".xml"))
        })
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(Error::input_at(
            Location::file(ori),
            "not a MicMac Ori folder (no Orientation-*.xml)",
        ));
    }
    let mut m = Model {
        form: "MicMac orientation",
        has_poses: true,
        ..Default::default()
    };
    // Calibration file (or inline calibration of an orientation) → camera id.
    let mut calibrations: BTreeMap<String, i64> = BTreeMap::new();
    for f in &files {
        let text = crate::io::text::read_to_string(f)?;
        let x = Xml::parse(f, &text)?;
        let oc = conique(&x)?;
        let (key, camera) = interior(&x, oc, ori, &mut m.notes)?;
        let next = calibrations.len() as i64 + 1;
        let id = *calibrations.entry(key).or_insert(next);
        if id == next {
            m.cameras.insert(id, Camera { id, ..camera });
        }
        let name = f
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_prefix("Orientation-"))
            .and_then(|n| n.strip_suffix(".xml"))
            .unwrap_or_default()
            .to_string();
        let (q, t) = exterior(&x, oc)?;
        m.images.push(Image {
            id: m.images.len() as i64 + 1,
            camera_id: id,
            name,
            q_wxyz: q,
            t,
            points: Vec::new(),
        });
    }
    Ok(m)
}

/// The `<OrientationConique>` of an orientation file, checked for what is read.
fn conique<'d, 'a>(x: &'d Xml<'a>) -> Result<roxmltree::Node<'d, 'a>> {
    let root = x.root();
    let oc = if root.tag_name().name() == "OrientationConique" {
        root
    } else {
        x.req(root, "OrientationConique")?
    };
    if let Some(tp) = child(oc, "TypeProj") {
        if tp.text().map(str::trim) != Some("eProjStenope") {
            return Err(x.bad(tp, "TypeProj", "only eProjStenope (a frame camera) is read"));
        }
    }
    if let Some(a) = child(oc, "OrIntImaM2C") {
        let i00: [f64; 2] = x.child_nums(a, "I00")?;
        let v10: [f64; 2] = x.child_nums(a, "V10")?;
        let v01: [f64; 2] = x.child_nums(a, "V01")?;
        if i00 != [0.0, 0.0] || v10 != [1.0, 0.0] || v01 != [0.0, 1.0] {
            return Err(x.bad(
                a,
                "OrIntImaM2C",
                "an image affinity other than the identity (resampled images) is not read",
            ));
        }
    }
    Ok(oc)
}

/// The pose: R_cam_from_world as (w, x, y, z) and t.
fn exterior(x: &Xml, oc: roxmltree::Node) -> Result<([f64; 4], [f64; 3])> {
    let ext = x.req(oc, "Externe")?;
    let c = Vector3::from(x.child_nums::<3>(ext, "Centre")?);
    let pr = x.req(ext, "ParamRotation")?;
    let Some(cm) = child(pr, "CodageMatr") else {
        return Err(x.bad(
            pr,
            "ParamRotation",
            "only CodageMatr (a rotation matrix) is read; export the orientation with matrices",
        ));
    };
    let rows: [[f64; 3]; 3] = [
        x.child_nums(cm, "L1")?,
        x.child_nums(cm, "L2")?,
        x.child_nums(cm, "L3")?,
    ];
    let r = Matrix3::from_fn(|i, j| rows[i][j]);
    if (r.transpose() * r - Matrix3::identity()).norm() > 1e-6 || r.determinant() < 0.0 {
        return Err(x.bad(cm, "CodageMatr", "not a rotation matrix"));
    }
    let r_cw = r.transpose();
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r_cw));
    let t = -r_cw * c;
    Ok(([q.w, q.i, q.j, q.k], [t.x, t.y, t.z]))
}

/// The calibration of an orientation: its key (file name, or the orientation file for an
/// inline one) and camera (COLMAP's RADIAL or OPENCV, corner-origin pixels).
fn interior(
    x: &Xml,
    oc: roxmltree::Node,
    ori: &Path,
    notes: &mut Vec<String>,
) -> Result<(String, Camera)> {
    if let Some(inline) = child(oc, "Interne") {
        return Ok((x.path.display().to_string(), camera(x, inline, notes)?));
    }
    let fi = x.req(oc, "FileInterne")?;
    let stored = fi.text().unwrap_or("").trim();
    let name = Path::new(stored)
        .file_name()
        .ok_or_else(|| x.bad(fi, "FileInterne", "empty"))?;
    let path = ori.join(name);
    if !path.is_file() {
        return Err(x.bad(
            fi,
            "FileInterne",
            format!(
                "calibration '{stored}' not found as {} (looked up by file name in the Ori folder)",
                path.display()
            ),
        ));
    }
    let text = crate::io::text::read_to_string(&path)?;
    let c = Xml::parse(&path, &text)?;
    let root = c.root();
    let cal = if root.tag_name().name() == "CalibrationInternConique" {
        root
    } else {
        c.req(root, "CalibrationInternConique")?
    };
    Ok((path.display().to_string(), camera(&c, cal, notes)?))
}

/// A `<CalibrationInternConique>` as a camera.
fn camera(x: &Xml, cal: roxmltree::Node, notes: &mut Vec<String>) -> Result<Camera> {
    let pp: [f64; 2] = x.child_nums(cal, "PP")?;
    let [f]: [f64; 1] = x.child_nums(cal, "F")?;
    let [w, h]: [f64; 2] = x.child_nums(cal, "SzIm")?;
    if !(f > 0.0 && w >= 1.0 && h >= 1.0) {
        return Err(x.bad(
            cal,
            "F",
            "a positive focal length and image size are required",
        ));
    }
    let what = x.path.display();
    let (cx, cy) = (pp[0], pp[1]);
    let (mut k, mut p, mut centre) = (Vec::new(), [0.0; 2], pp);
    let dist = child(cal, "CalibDistortion");
    let radial = dist.and_then(|d| {
        child(d, "ModRad").or_else(|| child(d, "ModPhgrStd").and_then(|s| child(s, "RadialePart")))
    });
    if let Some(r) = radial {
        centre = x.child_nums(r, "CDist")?;
        for c in children(r, "CoeffDist") {
            k.push(x.nums::<1>(c)?[0]);
        }
    }
    if let Some(std) = dist.and_then(|d| child(d, "ModPhgrStd")) {
        let num = |n: &str| -> Result<f64> {
            child(std, n).map_or(Ok(0.0), |c| x.nums::<1>(c).map(|v| v[0]))
        };
        p = [num("P1")?, num("P2")?];
        let (b1, b2) = (num("b1")?, num("b2")?);
        if b1 != 0.0 || b2 != 0.0 {
            notes.push(format!(
                "{what}: affinity b1 = {b1}, b2 = {b2} not modelled (syncal's camera has none)"
            ));
        }
    }
    if let Some(other) = dist.and_then(|d| {
        d.children()
            .find(|c| c.is_element() && !matches!(c.tag_name().name(), "ModRad" | "ModPhgrStd"))
    }) {
        return Err(x.bad(
            other,
            other.tag_name().name(),
            "MicMac distortion model not read (ModRad and ModPhgrStd are)",
        ));
    }
    let offset = ((centre[0] - pp[0]).powi(2) + (centre[1] - pp[1]).powi(2)).sqrt();
    if offset > 1e-9 {
        notes.push(format!("{what}: distortion centre {offset:.3} px from the principal point, taken at the principal point"));
    }
    let r_max = [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)]
        .iter()
        .map(|(u, v)| (u - centre[0]).hypot(v - centre[1]))
        .fold(0.0, f64::max);
    let (k1, k2, worst) = two_radial_terms(&k, r_max);
    if let Some(worst) = worst {
        notes.push(format!(
            "{what}: {} radial terms fitted by k1, k2 (syncal's camera has two): largest difference {worst:.4} px out to r = {r_max:.0} px",
            k.len()
        ));
    }
    // Pixel terms → COLMAP's normalised ones (u = x/F): k1ᶜ = k1 F², k2ᶜ = k2 F⁴.
    let (k1, k2) = (k1 * f * f, k2 * f.powi(4));
    let model = if p == [0.0, 0.0] {
        CameraModel::Radial { f, cx, cy, k1, k2 }
    } else {
        CameraModel::OpenCv {
            fx: f,
            fy: f,
            cx,
            cy,
            k1,
            k2,
            p1: p[1] * f,
            p2: p[0] * f,
        }
    };
    Ok(Camera {
        id: 0,
        model,
        width: w as u64,
        height: h as u64,
    })
}

/// The radial shift Σ kᵢ r^(2i+1) (px) at radius r.
fn radial_shift(k: &[f64], r: f64) -> f64 {
    k.iter()
        .enumerate()
        .map(|(i, ki)| ki * r.powi(2 * i as i32 + 3))
        .sum()
}

/// k1, k2 (per px², px⁴) of the radial curve Σ kᵢ r^(2i+1) of pixel terms: exact for up to
/// two terms, else the least-squares fit over 200 radii out to `r_max` with the largest
/// difference (px).
pub fn two_radial_terms(k: &[f64], r_max: f64) -> (f64, f64, Option<f64>) {
    let nonzero = k.iter().rposition(|v| *v != 0.0).map_or(0, |i| i + 1);
    if nonzero <= 2 {
        return (
            k.first().copied().unwrap_or(0.0),
            k.get(1).copied().unwrap_or(0.0),
            None,
        );
    }
    let radii = (1..=200).map(|i| r_max * i as f64 / 200.0);
    let (mut a, mut b) = (nalgebra::Matrix2::zeros(), nalgebra::Vector2::zeros());
    for r in radii.clone() {
        let row = nalgebra::Vector2::new(r.powi(3), r.powi(5));
        a += row * row.transpose();
        b += row * radial_shift(k, r);
    }
    let (k1, k2) = a.lu().solve(&b).map_or((k[0], k[1]), |s| (s[0], s[1]));
    let worst = radii
        .map(|r| (k1 * r.powi(3) + k2 * r.powi(5) - radial_shift(k, r)).abs())
        .fold(0.0, f64::max);
    (k1, k2, Some(worst))
}

/// Adds the points of a `Ground-Pts3D.xml` (surveyed in the model's world, σ = Incertitude)
/// and the measurements of a `GroundMeasure.xml` to the model's named points.
pub fn add_ground(model: &mut Model, points: Option<&Path>, measures: Option<&Path>) -> Result<()> {
    let mut by_name: BTreeMap<String, usize> = BTreeMap::new();
    if let Some(path) = points {
        let text = crate::io::text::read_to_string(path)?;
        let x = Xml::parse(path, &text)?;
        for p in children(x.root(), "OneAppuisDAF") {
            let id = child_text(p, "NamePt")
                .filter(|s| !s.is_empty())
                .ok_or_else(|| x.bad(p, "NamePt", "missing"))?
                .to_string();
            let xyz: [f64; 3] = x.child_nums(p, "Pt")?;
            let sigma: Option<[f64; 3]> = match child(p, "Incertitude") {
                Some(n) => Some(x.nums(n)?),
                None => None,
            };
            if sigma.is_some_and(|s| s.iter().any(|v| *v <= 0.0)) {
                return Err(x.bad(p, "Incertitude", "σ's must be positive"));
            }
            if by_name
                .insert(id.clone(), model.named_points.len())
                .is_some()
            {
                return Err(x.bad(p, "NamePt", format!("point '{id}' twice")));
            }
            model.named_points.push(NamedPoint {
                id,
                surveyed: Some(Surveyed::World(xyz)),
                sigma_m: sigma,
                observations: Vec::new(),
            });
        }
    }
    if let Some(path) = measures {
        let text = crate::io::text::read_to_string(path)?;
        let x = Xml::parse(path, &text)?;
        for im in children(x.root(), "MesureAppuiFlottant1Im") {
            let image = child_text(im, "NameIm")
                .filter(|s| !s.is_empty())
                .ok_or_else(|| x.bad(im, "NameIm", "missing"))?;
            for o in children(im, "OneMesureAF1I") {
                let id = child_text(o, "NamePt").unwrap_or_default();
                let [col, row]: [f64; 2] = x.child_nums(o, "PtIm")?;
                let k = match by_name.get(id) {
                    Some(&k) => k,
                    None => {
                        by_name.insert(id.to_string(), model.named_points.len());
                        model.named_points.push(NamedPoint {
                            id: id.to_string(),
                            surveyed: None,
                            sigma_m: None,
                            observations: Vec::new(),
                        });
                        model.named_points.len() - 1
                    }
                };
                model.named_points[k]
                    .observations
                    .push((image.to_string(), col, row));
            }
        }
    }
    Ok(())
}
