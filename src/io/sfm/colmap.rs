//! COLMAP sparse models, text (`cameras.txt`, `images.txt`, `points3D.txt`) and binary
//! (`.bin`), as COLMAP writes them (docs/FORMATS.md §3.5).
//!
//! - cameras: `CAMERA_ID MODEL WIDTH HEIGHT PARAMS…`; binary: i32 id, i32 model id, u64
//!   width, u64 height, f64 params (the model fixes their number).
//! - images: `IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME` then a line of `X Y POINT3D_ID`
//!   triples (−1: not triangulated); binary: i32 id, 7 × f64, i32 camera id, NUL-ended
//!   name, u64 count, (f64 x, f64 y, i64 point id) each. The pose is R_cam_from_world
//!   (unit quaternion w, x, y, z) and t: X_cam = R X_world + t, camera x right, y down,
//!   z forward.
//! - points3D: `POINT3D_ID X Y Z R G B ERROR (IMAGE_ID POINT2D_IDX)…`; binary: u64 id, 3 × f64,
//!   3 × u8, f64 error, u64 track length, (i32, i32) each.
//!
//! Image coordinates are pixels with the origin at the corner of the top-left pixel, x right,
//! y down — the convention of syncal's `col_px`, `row_px` (docs/CONVENTIONS.md §4).

use super::model::{Camera, Image, Model, ModelKind};
use crate::error::{Error, Location, Result};
use std::path::Path;

/// Reads the model in `dir`: the `.bin` files if present, else the `.txt` files.
pub fn read(dir: &Path) -> Result<Model> {
    if dir.join("cameras.bin").is_file() {
        read_binary(dir)
    } else if dir.join("cameras.txt").is_file() {
        read_text(dir)
    } else {
        Err(Error::input_at(
            Location::file(dir),
            "not a COLMAP sparse model folder (cameras.bin or cameras.txt expected)",
        ))
    }
}

/// The lines of a mapped text file with their 1-based numbers, `#` comments skipped.
fn lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim_start().starts_with('#'))
        .map(|(i, l)| (i + 1, l.trim()))
}

fn num<T: std::str::FromStr>(path: &Path, n: usize, field: &str, t: Option<&str>) -> Result<T> {
    let t = t.unwrap_or("");
    t.parse::<T>().map_err(|_| {
        Error::input(
            Location::line(path, n),
            field,
            format!("'{t}' is not a number"),
        )
    })
}

fn read_text(dir: &Path) -> Result<Model> {
    let mut m = Model {
        form: "COLMAP text",
        has_poses: true,
        ..Default::default()
    };
    let p = dir.join("cameras.txt");
    let text = crate::io::text::MappedText::open(&p)?;
    for (n, l) in lines(text.as_str()).filter(|(_, l)| !l.is_empty()) {
        let f: Vec<&str> = l.split_whitespace().collect();
        let kind = f
            .get(1)
            .and_then(|name| ModelKind::of_name(name))
            .ok_or_else(|| {
                Error::input(
                    Location::line(&p, n),
                    "MODEL",
                    ModelKind::unknown(f.get(1).unwrap_or(&"")),
                )
            })?;
        let params = (0..kind.parameter_count())
            .map(|k| num::<f64>(&p, n, "PARAMS", f.get(4 + k).copied()))
            .collect::<Result<Vec<_>>>()?;
        let id = num(&p, n, "CAMERA_ID", f.first().copied())?;
        m.cameras.insert(
            id,
            Camera {
                id,
                model: kind.with_params(&params).ok_or_else(|| {
                    Error::input(Location::line(&p, n), "PARAMS", "too few parameters")
                })?,
                width: num(&p, n, "WIDTH", f.get(2).copied())?,
                height: num(&p, n, "HEIGHT", f.get(3).copied())?,
            },
        );
    }
    let p = dir.join("images.txt");
    let text = crate::io::text::MappedText::open(&p)?;
    let mut it = lines(text.as_str());
    while let Some((n, l)) = it.next() {
        if l.is_empty() {
            continue;
        }
        let f: Vec<&str> = l.split_whitespace().collect();
        let g = |k: usize, name: &str| num::<f64>(&p, n, name, f.get(k).copied());
        let mut img = Image {
            id: num(&p, n, "IMAGE_ID", f.first().copied())?,
            q_wxyz: [g(1, "QW")?, g(2, "QX")?, g(3, "QY")?, g(4, "QZ")?],
            t: [g(5, "TX")?, g(6, "TY")?, g(7, "TZ")?],
            camera_id: num(&p, n, "CAMERA_ID", f.get(8).copied())?,
            name: f
                .get(9..)
                .map(|s| s.join(" "))
                .filter(|s| !s.is_empty())
                .ok_or_else(|| Error::input(Location::line(&p, n), "NAME", "no image name"))?,
            points: Vec::new(),
        };
        let (n2, l2) = it.next().unwrap_or((n + 1, ""));
        let f2: Vec<&str> = l2.split_whitespace().collect();
        if f2.len() % 3 != 0 {
            return Err(Error::input_at(
                Location::line(&p, n2),
                format!("{} values: POINTS2D are X Y POINT3D_ID triples", f2.len()),
            ));
        }
        for c in f2.chunks(3) {
            let id: i64 = num(&p, n2, "POINT3D_ID", Some(c[2]))?;
            if id >= 0 {
                img.points.push((
                    num(&p, n2, "X", Some(c[0]))?,
                    num(&p, n2, "Y", Some(c[1]))?,
                    id,
                ));
            }
        }
        m.images.push(img);
    }
    let p = dir.join("points3D.txt");
    if p.is_file() {
        let text = crate::io::text::MappedText::open(&p)?;
        for (n, l) in lines(text.as_str()).filter(|(_, l)| !l.is_empty()) {
            let f: Vec<&str> = l.split_whitespace().collect();
            let g = |k: usize, name: &str| num::<f64>(&p, n, name, f.get(k).copied());
            m.points.insert(
                num(&p, n, "POINT3D_ID", f.first().copied())?,
                [g(1, "X")?, g(2, "Y")?, g(3, "Z")?],
            );
        }
    }
    Ok(m)
}

/// A little-endian reader over a binary file, errors at their byte offset.
struct Bin<'a> {
    b: &'a [u8],
    at: usize,
    path: &'a Path,
}

impl Bin<'_> {
    fn take<const N: usize>(&mut self, what: &str) -> Result<[u8; N]> {
        let s = self.b.get(self.at..self.at + N).ok_or_else(|| {
            Error::input(
                Location::byte(self.path, self.at as u64),
                what,
                "the file ends here",
            )
        })?;
        self.at += N;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Ok(a)
    }
    fn u64(&mut self, w: &str) -> Result<u64> {
        Ok(u64::from_le_bytes(self.take(w)?))
    }
    fn i64(&mut self, w: &str) -> Result<i64> {
        Ok(i64::from_le_bytes(self.take(w)?))
    }
    fn i32(&mut self, w: &str) -> Result<i32> {
        Ok(i32::from_le_bytes(self.take(w)?))
    }
    fn f64(&mut self, w: &str) -> Result<f64> {
        Ok(f64::from_le_bytes(self.take(w)?))
    }
    /// A count of items of at least `min_bytes` each that the rest of the file can hold.
    fn count(&mut self, w: &str, min_bytes: usize) -> Result<usize> {
        let at = self.at;
        let n = self.u64(w)?;
        let left = (self.b.len() - self.at) as u64;
        if n.saturating_mul(min_bytes as u64) > left {
            return Err(Error::input(
                Location::byte(self.path, at as u64),
                w,
                format!("{n} items cannot fit in the {left} bytes left"),
            ));
        }
        Ok(n as usize)
    }
}

fn read_binary(dir: &Path) -> Result<Model> {
    let mut m = Model {
        form: "COLMAP binary",
        has_poses: true,
        ..Default::default()
    };
    let p = dir.join("cameras.bin");
    let bytes = std::fs::read(&p).map_err(|e| Error::io(&p, e))?;
    let mut r = Bin {
        b: &bytes,
        at: 0,
        path: &p,
    };
    for _ in 0..r.count("cameras", 24)? {
        let id = r.i32("camera_id")? as i64;
        let at = r.at;
        let mid = r.i32("model_id")?;
        let kind = ModelKind::of_id(mid).ok_or_else(|| {
            Error::input(
                Location::byte(&p, at as u64),
                "model_id",
                ModelKind::unknown(&format!("id {mid}")),
            )
        })?;
        let (width, height) = (r.u64("width")?, r.u64("height")?);
        let params = (0..kind.parameter_count())
            .map(|_| r.f64("params"))
            .collect::<Result<Vec<_>>>()?;
        let model = kind.with_params(&params).ok_or_else(|| {
            Error::input(
                Location::byte(&p, at as u64),
                "params",
                "too few parameters",
            )
        })?;
        m.cameras.insert(
            id,
            Camera {
                id,
                model,
                width,
                height,
            },
        );
    }
    let p = dir.join("images.bin");
    let bytes = std::fs::read(&p).map_err(|e| Error::io(&p, e))?;
    let mut r = Bin {
        b: &bytes,
        at: 0,
        path: &p,
    };
    for _ in 0..r.count("images", 69)? {
        let id = r.i32("image_id")? as i64;
        let q = [r.f64("qw")?, r.f64("qx")?, r.f64("qy")?, r.f64("qz")?];
        let t = [r.f64("tx")?, r.f64("ty")?, r.f64("tz")?];
        let camera_id = r.i32("camera_id")? as i64;
        let end = bytes[r.at..].iter().position(|&b| b == 0).ok_or_else(|| {
            Error::input(
                Location::byte(&p, r.at as u64),
                "name",
                "no NUL at the end of the image name",
            )
        })?;
        let name = String::from_utf8_lossy(&bytes[r.at..r.at + end]).into_owned();
        r.at += end + 1;
        let mut points = Vec::new();
        for _ in 0..r.count("points2D", 24)? {
            let (x, y, pid) = (r.f64("x")?, r.f64("y")?, r.i64("point3D_id")?);
            if pid >= 0 {
                points.push((x, y, pid));
            }
        }
        m.images.push(Image {
            id,
            camera_id,
            name,
            q_wxyz: q,
            t,
            points,
        });
    }
    let p = dir.join("points3D.bin");
    if p.is_file() {
        let bytes = std::fs::read(&p).map_err(|e| Error::io(&p, e))?;
        let mut r = Bin {
            b: &bytes,
            at: 0,
            path: &p,
        };
        for _ in 0..r.count("points3D", 43)? {
            let id = r.u64("point3D_id")? as i64;
            let xyz = [r.f64("x")?, r.f64("y")?, r.f64("z")?];
            r.take::<3>("rgb")?;
            r.f64("error")?;
            for _ in 0..r.count("track", 8)? {
                r.take::<8>("track")?;
            }
            m.points.insert(id, xyz);
        }
    }
    Ok(m)
}
