//! OpenSfM `reconstruction.json` + `tracks.csv` (+ `ground_control_points.json`), read into
//! the sparse model of [`crate::io::sfm::colmap`] (docs/FORMATS.md §3.7).
//!
//! - `reconstruction.json`: a list of reconstructions; the first is read. `cameras`: id →
//!   `projection_type` `perspective` (`focal`, `k1`, `k2`) or `brown` (`focal_x`, `focal_y`,
//!   `c_x`, `c_y`, `k1`, `k2`, `p1`, `p2`, `k3`), `width`, `height`. Focal lengths and the
//!   principal-point offsets are normalised by max(width, height); distortion is in
//!   normalised camera coordinates — perspective is COLMAP's RADIAL, brown its OPENCV (k3 is
//!   not modelled: said in a note when it is not 0). `shots`: image name → `camera`, pose.
//!   `points`: track id → coordinates (the reconstructed tracks).
//! - `tracks.csv` (`OPENSFM_TRACKS_VERSION_v2` or v1, tab separated): `image track_id
//!   feature_id x y size r g b …`, x, y normalised: (pixel − size/2) / max(w, h) with y down and
//!   pixel-centre integers, so our corner-origin pixel is col = x·max + w/2, row = y·max + h/2.
//!   Observations of tracks that are not reconstructed points are not used.
//! - `ground_control_points.json` (beside, optional): `points[{id, position{latitude,
//!   longitude, altitude}, observations[{shot_id, projection[x, y]}]}]`, projections normalised
//!   as above; a point without `position` is a named tie point.

use crate::error::{Error, Location, Result};
use crate::io::sfm::model::{Camera, CameraModel, Image, Model, NamedPoint, Surveyed};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

fn bad(path: &Path, what: &str, m: impl Into<String>) -> Error {
    Error::input(Location::file(path), what, m.into())
}

fn num(v: &Value, key: &str, path: &Path, what: &str) -> Result<f64> {
    v.get(key)
        .and_then(Value::as_f64)
        .filter(|x| x.is_finite())
        .ok_or_else(|| bad(path, what, format!("no number '{key}'")))
}

/// (camera, max(w, h)) of one camera entry.
fn camera(id: i64, c: &Value, path: &Path, notes: &mut Vec<String>) -> Result<(Camera, f64)> {
    let what = "cameras";
    let (w, h) = (num(c, "width", path, what)?, num(c, "height", path, what)?);
    let s = w.max(h);
    let opt = |k: &str| c.get(k).and_then(Value::as_f64).unwrap_or(0.0);
    let kind = c
        .get("projection_type")
        .and_then(Value::as_str)
        .unwrap_or("");
    let model = match kind {
        "perspective" => CameraModel::Radial {
            f: num(c, "focal", path, what)? * s,
            cx: w / 2.0,
            cy: h / 2.0,
            k1: opt("k1"),
            k2: opt("k2"),
        },
        "brown" => {
            if opt("k3") != 0.0 {
                notes.push(format!("OpenSfM camera {id}: k3 = {} is not modelled", opt("k3")));
            }
            CameraModel::OpenCv {
                fx: num(c, "focal_x", path, what)? * s,
                fy: num(c, "focal_y", path, what)? * s,
                cx: w / 2.0 + opt("c_x") * s,
                cy: h / 2.0 + opt("c_y") * s,
                k1: opt("k1"),
                k2: opt("k2"),
                p1: opt("p1"),
                p2: opt("p2"),
            }
        }
        other => {
            return Err(bad(path, what, format!("projection_type '{other}' is not read (perspective, brown); undistort the images first")))
        }
    };
    Ok((
        Camera {
            id,
            model,
            width: w as u64,
            height: h as u64,
        },
        s,
    ))
}

/// The `reconstruction.json` a path names: the file itself, or in a folder — an OpenSfM
/// project (`DIR/reconstruction.json`) or an OpenDroneMap project (`DIR/opensfm/
/// reconstruction.json`).
pub fn reconstruction_in(path: &Path) -> Result<std::path::PathBuf> {
    if !path.is_dir() {
        return Ok(path.to_path_buf());
    }
    for p in [
        path.join("opensfm/reconstruction.json"),
        path.join("reconstruction.json"),
    ] {
        if p.is_file() {
            return Ok(p);
        }
    }
    Err(Error::input_at(
        Location::file(path),
        "a folder without reconstruction.json or opensfm/reconstruction.json (an OpenDroneMap project keeps it in opensfm/)",
    ))
}

/// Reads `reconstruction.json` with `tracks.csv` (and `ground_control_points.json`) beside it.
pub fn read(reconstruction: &Path) -> Result<Model> {
    let text = crate::io::text::read_to_string(reconstruction)?;
    let json: Value = serde_json::from_str(&text).map_err(|e| {
        Error::input_at(
            Location::line(reconstruction, e.line()),
            format!("not JSON: {e}"),
        )
    })?;
    let r = json
        .as_array()
        .and_then(|a| a.first())
        .ok_or_else(|| bad(reconstruction, "reconstructions", "an empty list"))?;
    let mut m = Model {
        form: "OpenSfM",
        ..Default::default()
    };
    let mut ids: BTreeMap<String, (i64, f64, f64, f64)> = BTreeMap::new();
    if let Some(cams) = r.get("cameras").and_then(Value::as_object) {
        for (k, (name, c)) in cams.iter().enumerate() {
            let (cam, s) = camera(k as i64 + 1, c, reconstruction, &mut m.notes)?;
            ids.insert(
                name.clone(),
                (cam.id, s, cam.width as f64, cam.height as f64),
            );
            m.cameras.insert(cam.id, cam);
        }
    }
    // Image name → (image index, max side, width, height).
    let mut shots: BTreeMap<String, (usize, f64, f64, f64)> = BTreeMap::new();
    for (k, (name, s)) in r
        .get("shots")
        .and_then(Value::as_object)
        .into_iter()
        .flatten()
        .enumerate()
    {
        let cam = s.get("camera").and_then(Value::as_str).unwrap_or("");
        let &(cid, side, w, h) = ids.get(cam).ok_or_else(|| {
            bad(
                reconstruction,
                "shots",
                format!("shot {name}: camera '{cam}' is not in cameras"),
            )
        })?;
        shots.insert(name.clone(), (m.images.len(), side, w, h));
        m.images.push(Image {
            id: k as i64 + 1,
            camera_id: cid,
            name: name.clone(),
            q_wxyz: [1.0, 0.0, 0.0, 0.0],
            t: [0.0; 3],
            points: Vec::new(),
        });
    }
    let mut track_ids: BTreeMap<String, i64> = BTreeMap::new();
    for (k, (id, p)) in r
        .get("points")
        .and_then(Value::as_object)
        .into_iter()
        .flatten()
        .enumerate()
    {
        let c = p.get("coordinates").and_then(Value::as_array);
        let xyz = |j: usize| {
            c.and_then(|c| c.get(j))
                .and_then(Value::as_f64)
                .unwrap_or(0.0)
        };
        m.points.insert(k as i64, [xyz(0), xyz(1), xyz(2)]);
        track_ids.insert(id.clone(), k as i64);
    }
    read_tracks(
        &reconstruction.with_file_name("tracks.csv"),
        &shots,
        &track_ids,
        &mut m,
    )?;
    let gcp = reconstruction.with_file_name("ground_control_points.json");
    if gcp.is_file() {
        read_gcps(&gcp, &shots, &mut m)?;
    }
    Ok(m)
}

fn read_tracks(
    path: &Path,
    shots: &BTreeMap<String, (usize, f64, f64, f64)>,
    track_ids: &BTreeMap<String, i64>,
    m: &mut Model,
) -> Result<()> {
    let text = crate::io::text::read_to_string(path)?;
    for (n, l) in text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.starts_with("OPENSFM_TRACKS_VERSION") && !l.trim().is_empty())
    {
        let f: Vec<&str> = l.split('\t').collect();
        let at = Location::line(path, n + 1);
        if f.len() < 5 {
            return Err(Error::input_at(
                at,
                format!(
                    "{} fields: image track_id feature_id x y … expected",
                    f.len()
                ),
            ));
        }
        let (Some(&(i, side, w, h)), Some(&pid)) = (shots.get(f[0]), track_ids.get(f[1])) else {
            continue;
        };
        let xy = |k: usize, what: &str| {
            f[k].trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    Error::input(at.clone(), what, format!("'{}' is not a number", f[k]))
                })
        };
        let (x, y) = (xy(3, "x")?, xy(4, "y")?);
        m.images[i]
            .points
            .push((x * side + w / 2.0, y * side + h / 2.0, pid));
    }
    Ok(())
}

fn read_gcps(
    path: &Path,
    shots: &BTreeMap<String, (usize, f64, f64, f64)>,
    m: &mut Model,
) -> Result<()> {
    let text = crate::io::text::read_to_string(path)?;
    let json: Value = serde_json::from_str(&text)
        .map_err(|e| Error::input_at(Location::line(path, e.line()), format!("not JSON: {e}")))?;
    for p in json
        .get("points")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
    {
        let id = match p.get("id") {
            Some(Value::String(s)) => s.clone(),
            Some(v) => v.to_string(),
            None => return Err(bad(path, "id", "a point without an id")),
        };
        let position = match p.get("position") {
            Some(pos) => Some([
                num(pos, "latitude", path, "position")?,
                num(pos, "longitude", path, "position")?,
                num(pos, "altitude", path, "position")?,
            ]),
            None => None,
        };
        let mut observations = Vec::new();
        for o in p
            .get("observations")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            let shot = o.get("shot_id").and_then(Value::as_str).unwrap_or("");
            let pr = o.get("projection").and_then(Value::as_array);
            let c = |j: usize| pr.and_then(|a| a.get(j)).and_then(Value::as_f64);
            let (Some(x), Some(y)) = (c(0), c(1)) else {
                return Err(bad(
                    path,
                    "projection",
                    format!("point {id}: an observation without [x, y]"),
                ));
            };
            let &(_, side, w, h) = shots.get(shot).ok_or_else(|| {
                bad(
                    path,
                    "shot_id",
                    format!("point {id}: shot '{shot}' is not in the reconstruction"),
                )
            })?;
            observations.push((shot.to_string(), x * side + w / 2.0, y * side + h / 2.0));
        }
        m.named_points.push(NamedPoint {
            id,
            surveyed: position.map(Surveyed::Wgs84),
            sigma_m: None,
            observations,
        });
    }
    Ok(())
}
