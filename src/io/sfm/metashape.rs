//! Agisoft Metashape's cameras XML ("Export Cameras → Agisoft XML", or a chunk's `doc.xml`),
//! read into the shared sparse model ([`crate::io::sfm::model::Model`]; docs/FORMATS.md §3.11).
//!
//! - `<document><chunk>`: `<sensors><sensor id>` with `<resolution width height>`, the property
//!   `pixel_width` (mm) and `<calibration type="frame" class="adjusted">` (or "initial"):
//!   `f`, `cx`, `cy` (px; the principal point is W/2 + cx, H/2 + cy, pixel coordinates with the
//!   origin at the corner of the top-left pixel), `b1`, `b2` (affinity and skew), `k1…k4`,
//!   `p1`, `p2` in normalised coordinates. Metashape's p1 multiplies r² + 2x², which is
//!   OpenCV's p2: p1ᶜᵛ = p2, p2ᶜᵛ = p1. k3, k4 are folded into k1, k2 by a least-squares fit of
//!   the radial curve out to the image corner (a note gives the largest difference in px);
//!   b1 (fx = f + b1) becomes f + b1/2 with a note; b2 (skew) is noted, not modelled.
//! - `<cameras>` (also inside `<group>`): `<camera id sensor_id [component_id] label
//!   [enabled]>` with `<transform>` — 16 numbers, row-major, camera → chunk for Metashape's
//!   camera (x right, y down, z forward). Cameras without a transform (not aligned) or
//!   `enabled="false"` are skipped and counted.
//! - The chunk's (v1.x) or the camera's component's (v2.x) `<transform>` (`rotation` 9
//!   numbers, `translation`, `scale`): chunk → world, the world geocentric (ECEF) when the
//!   chunk is georeferenced. X_world = s R (T_c X_cam) + t; as COLMAP pose R_cam_from_world =
//!   (R R_c)ᵀ, t = −R_cam_from_world C.
//! - `<markers><marker id label>` with `<reference x y z [sx sy sz]>` in the chunk's CRS (x =
//!   longitude for a geographic one) → named points surveyed in `--crs`; their projections
//!   `<frames><frame><markers><marker marker_id><location camera_id x y>` (or `<location>`s
//!   directly under the chunk's `<marker>`), `valid="0"` skipped.

use crate::error::Result;
use crate::io::sfm::model::{Camera, CameraModel, Image, Model, NamedPoint, Surveyed};
use crate::io::xml::{child, child_text, children, Xml};
use nalgebra::{Matrix3, Matrix4, Rotation3, UnitQuaternion, Vector3};
use roxmltree::Node;
use std::collections::BTreeMap;
use std::path::Path;

/// What the file says about its world, for the import's model frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum World {
    /// A chunk (or component) transform to geocentric coordinates.
    Geocentric,
    /// No transform, or a local coordinate system: the chunk's own frame.
    Local,
}

/// Reads the first chunk of a Metashape cameras XML.
pub fn read(path: &Path) -> Result<(Model, World)> {
    let text = crate::io::text::read_to_string(path)?;
    let x = Xml::parse(path, &text)?;
    let root = x.root();
    let chunk = if root.tag_name().name() == "chunk" {
        root
    } else {
        x.req(root, "chunk")?
    };
    let mut m = Model {
        form: "Metashape cameras XML",
        has_poses: true,
        ..Default::default()
    };
    let mut sensors: BTreeMap<String, i64> = BTreeMap::new();
    if let Some(ss) = child(chunk, "sensors") {
        for s in children(ss, "sensor") {
            let id = sensors.len() as i64 + 1;
            let cam = sensor(&x, s, id, &mut m.notes)?;
            if let Some(p) = children(s, "property")
                .find(|p| p.attribute("name") == Some("pixel_width"))
                .and_then(|p| p.attribute("value"))
                .and_then(|v| v.trim().parse::<f64>().ok())
                .filter(|v| *v > 0.0 && v.is_finite())
            {
                m.pixel_mm.insert(id, p);
            }
            sensors.insert(s.attribute("id").unwrap_or_default().to_string(), id);
            m.cameras.insert(id, cam);
        }
    }
    let chunk_t = match child(chunk, "transform") {
        Some(t) => Some(similarity(&x, t)?),
        None => None,
    };
    let mut components: BTreeMap<String, (Matrix3<f64>, Vector3<f64>, f64)> = BTreeMap::new();
    if let Some(cs) = child(chunk, "components") {
        for c in children(cs, "component") {
            if let Some(t) = child(c, "transform") {
                let id = c.attribute("id").unwrap_or_default().to_string();
                components.insert(id, similarity(&x, t)?);
            }
        }
    }
    let reference = child_text(chunk, "reference").unwrap_or("");
    let georeferenced =
        (chunk_t.is_some() || !components.is_empty()) && !reference.contains("LOCAL_CS");
    let world = if georeferenced {
        World::Geocentric
    } else {
        World::Local
    };
    let mut by_id: BTreeMap<String, String> = BTreeMap::new();
    let (mut unaligned, mut disabled) = (0, 0);
    let mut cams: Vec<Node> = Vec::new();
    if let Some(cs) = child(chunk, "cameras") {
        for c in cs.children().filter(|c| c.is_element()) {
            match c.tag_name().name() {
                "camera" => cams.push(c),
                "group" => cams.extend(children(c, "camera")),
                _ => {}
            }
        }
    }
    for c in cams {
        let label = c.attribute("label").unwrap_or_default().to_string();
        by_id.insert(
            c.attribute("id").unwrap_or_default().to_string(),
            label.clone(),
        );
        if c.attribute("enabled")
            .is_some_and(|e| e == "false" || e == "0")
        {
            disabled += 1;
            continue;
        }
        let Some(t) = child(c, "transform") else {
            unaligned += 1;
            continue;
        };
        let v: [f64; 16] = x.nums(t)?;
        let tc = Matrix4::from_row_slice(&v);
        let sensor_id = c.attribute("sensor_id").unwrap_or_default();
        let camera_id = *sensors
            .get(sensor_id)
            .ok_or_else(|| x.bad(c, "sensor_id", format!("no sensor '{sensor_id}'")))?;
        let comp = c
            .attribute("component_id")
            .and_then(|k| components.get(k))
            .or(components.values().next())
            .copied()
            .or(chunk_t)
            .unwrap_or((Matrix3::identity(), Vector3::zeros(), 1.0));
        let (r, t0, s) = comp;
        let rc = tc.fixed_view::<3, 3>(0, 0).into_owned();
        let centre = s * r * tc.fixed_view::<3, 1>(0, 3).into_owned() + t0;
        let world_from_cam = r * rc;
        if ((world_from_cam.transpose() * world_from_cam) - Matrix3::identity()).norm() > 1e-6 {
            return Err(x.bad(t, "transform", "not a rigid camera transform"));
        }
        let r_cw = world_from_cam.transpose();
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r_cw));
        let tv = -r_cw * centre;
        m.images.push(Image {
            id: m.images.len() as i64 + 1,
            camera_id,
            name: label,
            q_wxyz: [q.w, q.i, q.j, q.k],
            t: [tv.x, tv.y, tv.z],
            points: Vec::new(),
        });
    }
    if unaligned + disabled > 0 {
        m.notes.push(format!(
            "{}: {unaligned} cameras not aligned (no transform) and {disabled} disabled, skipped",
            path.display()
        ));
    }
    markers(&x, chunk, &by_id, &mut m)?;
    Ok((m, world))
}

/// A `<transform>` of rotation, translation and scale.
fn similarity(x: &Xml, t: Node) -> Result<(Matrix3<f64>, Vector3<f64>, f64)> {
    let r: [f64; 9] = match child(t, "rotation") {
        Some(n) => x.nums(n)?,
        None => [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
    };
    let tr: [f64; 3] = match child(t, "translation") {
        Some(n) => x.nums(n)?,
        None => [0.0; 3],
    };
    let s = match child(t, "scale") {
        Some(n) => x.nums::<1>(n)?[0],
        None => 1.0,
    };
    let r = Matrix3::from_row_slice(&r);
    if (r.transpose() * r - Matrix3::identity()).norm() > 1e-6 || s.is_nan() || s <= 0.0 {
        return Err(x.bad(t, "rotation", "not a rotation with a positive scale"));
    }
    Ok((r, Vector3::from(tr), s))
}

/// A `<sensor>` as a camera (COLMAP's OPENCV, corner-origin pixels).
fn sensor(x: &Xml, s: Node, id: i64, notes: &mut Vec<String>) -> Result<Camera> {
    let cal = s
        .children()
        .filter(|c| c.is_element() && c.tag_name().name() == "calibration")
        .max_by_key(|c| c.attribute("class") == Some("adjusted"))
        .ok_or_else(|| x.bad(s, "calibration", "the sensor has no <calibration>"))?;
    let res = child(cal, "resolution")
        .or_else(|| child(s, "resolution"))
        .ok_or_else(|| x.bad(s, "resolution", "missing"))?;
    let (w, h) = (x.attr_num(res, "width")?, x.attr_num(res, "height")?);
    let num = |name: &str| -> Result<f64> {
        child(cal, name).map_or(Ok(0.0), |n| x.nums::<1>(n).map(|v| v[0]))
    };
    let f = num("f")?;
    if !(f > 0.0 && w >= 1.0 && h >= 1.0) {
        return Err(x.bad(
            cal,
            "f",
            "a positive focal length and resolution are required",
        ));
    }
    let label = s.attribute("label").unwrap_or_default();
    let (b1, b2) = (num("b1")?, num("b2")?);
    if b1 != 0.0 {
        notes.push(format!(
            "sensor '{label}': b1 = {b1} px (fx = f + b1): one principal distance f + b1/2"
        ));
    }
    if b2 != 0.0 {
        notes.push(format!("sensor '{label}': skew b2 = {b2} px not modelled"));
    }
    let fm = f + b1 / 2.0;
    // Normalised radial terms → pixels (k_i / f^(2i)), fitted to two, → normalised.
    let k: Vec<f64> = ["k1", "k2", "k3", "k4"]
        .iter()
        .map(|n| num(n))
        .collect::<Result<_>>()?;
    let k_px: Vec<f64> = k
        .iter()
        .enumerate()
        .map(|(i, v)| v / fm.powi(2 * (i as i32 + 1)))
        .collect();
    let r_max = (w / 2.0).hypot(h / 2.0);
    let (k1, k2, worst) = crate::io::sfm::micmac::two_radial_terms(&k_px, r_max);
    if let Some(worst) = worst.filter(|_| k[2] != 0.0 || k[3] != 0.0) {
        notes.push(format!("sensor '{label}': k3, k4 fitted into k1, k2 (syncal's camera has two): largest difference {worst:.4} px out to r = {r_max:.0} px"));
    }
    let (p1, p2) = (num("p1")?, num("p2")?);
    Ok(Camera {
        id,
        model: CameraModel::OpenCv {
            fx: fm,
            fy: fm,
            cx: w / 2.0 + num("cx")?,
            cy: h / 2.0 + num("cy")?,
            k1: k1 * fm * fm,
            k2: k2 * fm.powi(4),
            // Metashape's P1/P2 are OpenCV's p2/p1.
            p1: p2,
            p2: p1,
        },
        width: w as u64,
        height: h as u64,
    })
}

/// The chunk's markers: their reference (in the chunk's CRS) and projections.
fn markers(x: &Xml, chunk: Node, cameras: &BTreeMap<String, String>, m: &mut Model) -> Result<()> {
    let mut index: BTreeMap<String, usize> = BTreeMap::new();
    let Some(ms) = child(chunk, "markers") else {
        return Ok(());
    };
    let add_locations = |m: &mut Model, k: usize, marker: Node| -> Result<()> {
        for l in children(marker, "location") {
            if l.attribute("valid") == Some("0") || l.attribute("x").is_none() {
                continue;
            }
            let cam = l.attribute("camera_id").unwrap_or_default();
            let name = cameras
                .get(cam)
                .ok_or_else(|| x.bad(l, "camera_id", format!("no camera '{cam}'")))?;
            m.named_points[k].observations.push((
                name.clone(),
                x.attr_num(l, "x")?,
                x.attr_num(l, "y")?,
            ));
        }
        Ok(())
    };
    for mk in children(ms, "marker") {
        let id = mk.attribute("id").unwrap_or_default().to_string();
        let label = mk.attribute("label").unwrap_or(&id).to_string();
        let (surveyed, sigma_m) = match child(mk, "reference") {
            Some(r) if r.attribute("x").is_some() && r.attribute("enabled") != Some("false") => {
                let xyz = [
                    x.attr_num(r, "x")?,
                    x.attr_num(r, "y")?,
                    x.attr_num(r, "z")?,
                ];
                let sigma = match (r.attribute("sx"), r.attribute("sxyz")) {
                    (Some(_), _) => Some([
                        x.attr_num(r, "sx")?,
                        x.attr_num(r, "sy")?,
                        x.attr_num(r, "sz")?,
                    ]),
                    (None, Some(_)) => Some([x.attr_num(r, "sxyz")?; 3]),
                    _ => None,
                };
                (Some(Surveyed::Crs(xyz)), sigma)
            }
            _ => (None, None),
        };
        index.insert(id, m.named_points.len());
        m.named_points.push(NamedPoint {
            id: label,
            surveyed,
            sigma_m,
            observations: Vec::new(),
        });
        let k = m.named_points.len() - 1;
        add_locations(m, k, mk)?;
    }
    if let Some(frames) = child(chunk, "frames") {
        for fr in children(frames, "frame") {
            let Some(fm) = child(fr, "markers") else {
                continue;
            };
            for mk in children(fm, "marker") {
                let id = mk.attribute("marker_id").unwrap_or_default();
                let k = *index
                    .get(id)
                    .ok_or_else(|| x.bad(mk, "marker_id", format!("no marker '{id}'")))?;
                add_locations(m, k, mk)?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tangential_terms_swap_to_opencv_and_k3_is_fitted() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("c.xml");
        std::fs::write(
            &p,
            r#"<document><chunk><sensors><sensor id="0" label="s"><resolution width="4000" height="3000"/>
            <calibration type="frame" class="initial"><resolution width="4000" height="3000"/><f>1</f></calibration>
            <calibration type="frame" class="adjusted"><resolution width="4000" height="3000"/>
            <f>3000</f><cx>10</cx><cy>-5</cy><b1>2</b1><k1>-0.05</k1><k2>0.01</k2><k3>0.002</k3><p1>0.001</p1><p2>0.002</p2></calibration>
            </sensor></sensors><cameras><camera id="0" sensor_id="0" label="a.jpg"><transform>1 0 0 5 0 1 0 6 0 0 1 7 0 0 0 1</transform></camera></cameras></chunk></document>"#,
        )
        .unwrap();
        let (m, w) = read(&p).unwrap();
        assert_eq!(w, World::Local);
        let c = &m.cameras[&1];
        // The adjusted calibration, not the initial one; f + b1/2; the principal point from
        // the centre; OpenCV's p1 = Metashape's p2.
        assert_eq!(&c.model.params()[..4], &[3001.0, 3001.0, 2010.0, 1495.0]);
        assert_eq!((c.model.params()[6], c.model.params()[7]), (0.002, 0.001));
        // k3 folded into k1, k2: close to the original over the image, said in a note.
        assert!(
            (c.model.params()[4] + 0.05).abs() < 0.01
                && m.notes.iter().any(|n| n.contains("k3, k4 fitted"))
        );
        assert!(m.notes.iter().any(|n| n.contains("b1 = 2")));
        // Camera → chunk transform: the centre is its translation.
        let im = &m.images[0];
        assert_eq!(im.t, [-5.0, -6.0, -7.0]);
    }
}
