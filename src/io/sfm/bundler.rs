//! Bundler `bundle.out` (v0.3) with its `list.txt`, read into the sparse model of
//! [`crate::io::sfm::colmap`] so that the same import builds the project (docs/FORMATS.md §3.6).
//!
//! `# Bundle file v0.3`, then `num_cameras num_points`; per camera `f k1 k2`, three rows of
//! R, one row t; per point `X Y Z`, `R G B`, then `n (camera key x y) × n`. A camera of
//! f = 0 was not reconstructed. Bundler's image coordinates are pixels **from the image
//! centre, x right, y up**; its principal point is the centre and its distortion is radial
//! in normalised coordinates (p' = f (1 + k1‖p‖² + k2‖p‖⁴) p) — COLMAP's RADIAL model with
//! cx = W/2, cy = H/2. Neither the image size nor the names are in bundle.out: the names are
//! the first field of each line of `list.txt` (one line per camera, in order), the size is the
//! user's (`--image-size W,H`). Bundler estimates f, k1, k2 per image, but a mission's
//! images come from one physical camera whose boresight, lever arm and Δt syncal calibrates:
//! the model gets one camera with the median f, k1, k2 of the reconstructed images, and a
//! note gives their spread. Poses are not used (see [`crate::io::sfm::import`]).

use crate::error::{Error, Location, Result};
use crate::io::sfm::model::{Camera, CameraModel, Image, Model};
use std::path::Path;

/// Reads `bundle.out` and the image names of `list.txt` (beside it when `list` is None).
pub fn read(bundle: &Path, list: Option<&Path>, image_size: (u64, u64)) -> Result<Model> {
    let text = crate::io::text::read_to_string(bundle)?;
    let list_path = match list {
        Some(l) => l.to_path_buf(),
        None => bundle.with_file_name("list.txt"),
    };
    let names: Vec<String> = crate::io::text::read_to_string(&list_path)?
        .lines()
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .collect();
    // Tokens with their line numbers, comments skipped.
    let mut tok = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim_start().starts_with('#'))
        .flat_map(|(i, l)| l.split_whitespace().map(move |t| (i + 1, t)));
    let mut next = |what: &str| -> Result<f64> {
        let (n, t) = tok
            .next()
            .ok_or_else(|| Error::input(Location::file(bundle), what, "the file ends early"))?;
        t.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                Error::input(
                    Location::line(bundle, n),
                    what,
                    format!("'{t}' is not a number"),
                )
            })
    };
    let (n_cam, n_pts) = (next("num_cameras")? as usize, next("num_points")? as usize);
    if names.len() < n_cam {
        return Err(Error::input_at(
            Location::file(&list_path),
            format!(
                "{} image names for the {n_cam} cameras of {}",
                names.len(),
                bundle.display()
            ),
        ));
    }
    let (w, h) = image_size;
    let mut m = Model {
        form: "Bundler v0.3",
        ..Default::default()
    };
    let mut intrinsics = Vec::new();
    for (k, name) in names.iter().enumerate().take(n_cam) {
        let (f, k1, k2) = (next("f")?, next("k1")?, next("k2")?);
        for _ in 0..12 {
            next("R/t")?;
        }
        if f > 0.0 {
            intrinsics.push([f, k1, k2]);
            m.images.push(Image {
                id: k as i64 + 1,
                camera_id: 1,
                name: name.clone(),
                q_wxyz: [1.0, 0.0, 0.0, 0.0],
                t: [0.0; 3],
                points: Vec::new(),
            });
        }
    }
    let median = |j: usize| {
        let mut v: Vec<f64> = intrinsics.iter().map(|c| c[j]).collect();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    };
    let (f, k1, k2) = (median(0), median(1), median(2));
    let (f_lo, f_hi) = intrinsics
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), c| {
            (a.min(c[0]), b.max(c[0]))
        });
    m.cameras.insert(
        1,
        Camera {
            id: 1,
            model: CameraModel::Radial {
                f,
                cx: w as f64 / 2.0,
                cy: h as f64 / 2.0,
                k1,
                k2,
            },
            width: w,
            height: h,
        },
    );
    m.notes.push(format!(
        "Bundler: {} of {n_cam} cameras reconstructed; one camera with the median f {f:.3} px (per-image f {f_lo:.3}–{f_hi:.3} px), k1 {k1:.6}, k2 {k2:.6}; image coordinates from the centre, y up, turned into corner-origin pixels of a {w} × {h} image",
        intrinsics.len()
    ));
    for p in 0..n_pts {
        let xyz = [next("X")?, next("Y")?, next("Z")?];
        for _ in 0..3 {
            next("colour")?;
        }
        let views = next("view count")? as usize;
        for _ in 0..views {
            let cam = next("camera")?;
            if cam < 0.0 || cam as usize >= n_cam {
                return Err(Error::input(
                    Location::file(bundle),
                    "camera",
                    format!("point {p} is seen by camera {cam} of {n_cam}"),
                ));
            }
            let cam = cam as i64 + 1;
            next("key")?;
            let (x, y) = (next("x")?, next("y")?);
            if let Some(im) = m.images.iter_mut().find(|i| i.id == cam) {
                // Centre-origin, y up → corner-origin pixels, y down.
                im.points
                    .push((x + w as f64 / 2.0, h as f64 / 2.0 - y, p as i64));
            }
        }
        m.points.insert(p as i64, xyz);
    }
    Ok(m)
}
