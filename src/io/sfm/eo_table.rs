//! Exterior-orientation tables as AT tools export them (docs/FORMATS.md §3.9): a plain EO
//! CSV (`syncal import eo-csv`) and Agisoft Metashape's reference export (`syncal import
//! metashape FILE.csv`) — one reader, columns found by name.
//!
//! - The header is the first line that is not a comment, or — Metashape writes it as one —
//!   the last `#` comment line before the data that names the columns (`#Label,X/Longitude,…`).
//!   Names are compared case-insensitively, a leading `#` and anything from a `/` or ` (` on
//!   dropped (`X/Longitude` → `x`, `Yaw (deg)` → `yaw`).
//! - Columns: a name (`label`, `name`, `image`, `image_id`, `photo`, `camera`, `filename`),
//!   x, y, z (`x`/`easting`/`e`/`lon`/`longitude`, …; a geographic CRS takes x = longitude),
//!   optionally ω φ κ (`omega`, `phi`, `kappa`) or yaw, pitch, roll (`yaw`/`heading`, `pitch`,
//!   `roll`) in degrees, their σ's (`sigma_x`, `std_x`, `x_accuracy`, `accuracy_x`, … in m,
//!   or with `_m` / `_mm`;
//!   `sigma_omega`, `omega_accuracy`, … in degrees, or `…_mdeg` in mdeg; one `accuracy`
//!   column serves all three positions) and a time (`time`, `t_gps_s`, `gps_time`: GPS
//!   seconds, or seconds of the GPS week below 604800).
//! - Where the file has estimated values beside the reference (Metashape's `X_est`, `Yaw_est`,
//!   …), the estimated ones are read: they are what the adjustment found.
//! - A row with empty angle fields is a centre only.
//!
//! ω φ κ are R_c^w = R1(ω) R2(φ) R3(κ) of syncal's camera (x right, y up, z back;
//! docs/CONVENTIONS.md) about the CRS's axes at the point (grid axes for a projected CRS: the
//! photogrammetric convention Metashape's "Omega, Phi, Kappa" follows). Yaw, pitch, roll are
//! Metashape's: (0, 0, 0) is a camera looking down with the top of the image to north, and
//! R_c^enu = R3(−yaw) R1(pitch) R2(roll) about east, north, up at the point (true north).

use crate::error::{Error, Location, Result};
use crate::io::text::{data_lines, split_fields, Delimiter};
use std::path::Path;

/// How a table gives the camera attitude.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Angles {
    OmegaPhiKappa,
    YawPitchRoll,
}

/// One row.
#[derive(Clone, Debug, PartialEq)]
pub struct EoRecord {
    pub name: String,
    pub xyz: [f64; 3],
    pub angles_deg: Option<[f64; 3]>,
    pub sigma_m: Option<[f64; 3]>,
    pub sigma_mdeg: Option<[f64; 3]>,
    pub time_s: Option<f64>,
    pub line: usize,
}

/// A read table.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EoTable {
    pub rows: Vec<EoRecord>,
    pub angles: Option<Angles>,
    pub notes: Vec<String>,
}

/// A header name as compared: lower case, no leading `#`, cut at `/` or ` (`.
fn normalise(h: &str) -> String {
    let h = h.trim().trim_start_matches('#').trim().to_ascii_lowercase();
    let cut = h
        .find('/')
        .into_iter()
        .chain(h.find(" ("))
        .chain(h.find("_("))
        .min()
        .unwrap_or(h.len());
    h[..cut].trim().replace(' ', "_")
}

struct Columns {
    name: usize,
    xyz: [usize; 3],
    angles: Option<(Angles, [usize; 3])>,
    /// Columns and the factor to metres.
    sigma_m: Option<([usize; 3], f64)>,
    sigma_deg: Option<([usize; 3], f64)>,
    time: Option<usize>,
    estimated: bool,
}

/// The column of the first name present, preferring its `_est` form.
fn col(head: &[String], names: &[&str]) -> Option<(usize, bool)> {
    for n in names {
        if let Some(i) = head.iter().position(|h| *h == format!("{n}_est")) {
            return Some((i, true));
        }
    }
    names
        .iter()
        .find_map(|n| head.iter().position(|h| h == n))
        .map(|i| (i, false))
}

fn three(head: &[String], names: [&[&str]; 3]) -> Option<([usize; 3], bool)> {
    let a = col(head, names[0])?;
    let b = col(head, names[1])?;
    let c = col(head, names[2])?;
    Some(([a.0, b.0, c.0], a.1 || b.1 || c.1))
}

/// σ columns of one quantity: `sigma_q`, `std_q`, `q_accuracy`, `accuracy_q`, `q_sigma`.
fn sigma_names(q: &str) -> Vec<String> {
    [
        "sigma_{}",
        "std_{}",
        "{}_accuracy",
        "accuracy_{}",
        "{}_sigma",
        "s{}",
    ]
    .iter()
    .map(|f| f.replace("{}", q))
    .collect()
}

fn sigma_cols(head: &[String], qs: [&str; 3], suffix: &str) -> Option<[usize; 3]> {
    let find = |q: &str| {
        sigma_names(q)
            .iter()
            .find_map(|n| head.iter().position(|h| *h == format!("{n}{suffix}")))
    };
    Some([find(qs[0])?, find(qs[1])?, find(qs[2])?])
}

fn columns(head: &[String], path: &Path, hn: usize) -> Result<Columns> {
    let need = |what: &str, names: &[&str]| {
        col(head, names).ok_or_else(|| {
            Error::input(
                Location::line(path, hn),
                what,
                format!("no {what} column (one of {})", names.join(", ")),
            )
        })
    };
    let name = need(
        "name",
        &[
            "label",
            "name",
            "image",
            "image_id",
            "image_name",
            "imagename",
            "photo",
            "camera",
            "filename",
        ],
    )?
    .0;
    use crate::io::project::ground_points::{X_COLUMNS, Y_COLUMNS, Z_COLUMNS};
    let (x, y, z) = (
        need("x", X_COLUMNS)?,
        need("y", Y_COLUMNS)?,
        need("z", Z_COLUMNS)?,
    );
    let opk = three(
        head,
        [
            &["omega", "omega_deg"],
            &["phi", "phi_deg"],
            &["kappa", "kappa_deg"],
        ],
    );
    let ypr = three(
        head,
        [
            &["yaw", "heading", "yaw_deg", "heading_deg"],
            &["pitch", "pitch_deg"],
            &["roll", "roll_deg"],
        ],
    );
    let angles = match (opk, ypr) {
        (Some(c), _) => Some((Angles::OmegaPhiKappa, c)),
        (None, Some(c)) => Some((Angles::YawPitchRoll, c)),
        _ => None,
    };
    let sigma_m = sigma_cols(head, ["x", "y", "z"], "")
        .or_else(|| sigma_cols(head, ["x", "y", "z"], "_m"))
        .or_else(|| sigma_cols(head, ["e", "n", "u"], ""))
        .or_else(|| {
            let one = head.iter().position(|h| h == "accuracy" || h == "sigma")?;
            Some([one; 3])
        })
        .map(|c| (c, 1.0))
        .or_else(|| sigma_cols(head, ["x", "y", "z"], "_mm").map(|c| (c, 1e-3)));
    let sigma_deg = match angles {
        Some((Angles::OmegaPhiKappa, _)) => {
            let qs = ["omega", "phi", "kappa"];
            sigma_cols(head, qs, "_mdeg")
                .map(|c| (c, 1.0))
                .or_else(|| sigma_cols(head, qs, "").map(|c| (c, 1e3)))
        }
        Some((Angles::YawPitchRoll, _)) => {
            let qs = ["yaw", "pitch", "roll"];
            sigma_cols(head, qs, "_mdeg")
                .map(|c| (c, 1.0))
                .or_else(|| sigma_cols(head, qs, "").map(|c| (c, 1e3)))
        }
        None => None,
    };
    let time = col(head, &["time", "t_gps_s", "gps_time", "time_s"]).map(|c| c.0);
    Ok(Columns {
        name,
        xyz: [x.0, y.0, z.0],
        angles: angles.map(|(a, c)| (a, c.0)),
        sigma_m,
        sigma_deg,
        time,
        estimated: x.1 || y.1 || z.1 || angles.is_some_and(|a| a.1 .1),
    })
}

/// Numbered lines of a text.
type Lines<'a> = Vec<(usize, &'a str)>;

/// The header line (number, text) and the data lines after it.
fn header<'a>(text: &'a str, path: &Path) -> Result<(usize, &'a str, Lines<'a>)> {
    let mut last_comment: Option<(usize, &str)> = None;
    for (i, l) in text.lines().enumerate() {
        let t = l.trim();
        if t.is_empty() {
            continue;
        }
        if t.starts_with('#') {
            if Delimiter::detect(t) != Delimiter::Whitespace || t.split_whitespace().count() > 3 {
                last_comment = Some((i + 1, t));
            }
            continue;
        }
        let f = split_fields(t, Delimiter::detect(t));
        let numeric = f.iter().skip(1).take(3).all(|v| v.parse::<f64>().is_ok());
        let (hn, h) = if numeric {
            last_comment.ok_or_else(|| {
                Error::input_at(
                    Location::line(path, i + 1),
                    "no header line naming the columns (label, x, y, z, …)",
                )
            })?
        } else {
            (i + 1, t)
        };
        let data = data_lines(text, Some("#"))
            .filter(|(n, _)| *n > hn)
            .collect();
        return Ok((hn, h, data));
    }
    Err(Error::input_at(Location::file(path), "no rows"))
}

/// Reads an EO table.
pub fn read(path: &Path) -> Result<EoTable> {
    let text = crate::io::text::read_to_string(path)?;
    let (hn, h, data) = header(&text, path)?;
    let delim = Delimiter::detect(h);
    let head: Vec<String> = split_fields(h, delim)
        .iter()
        .map(|s| normalise(s))
        .collect();
    let c = columns(&head, path, hn)?;
    let mut t = EoTable {
        angles: c.angles.map(|a| a.0),
        ..Default::default()
    };
    if c.estimated {
        t.notes.push(format!(
            "{}: the estimated values (…_est columns) are read",
            path.display()
        ));
    }
    if head.first().is_some_and(|h| h == "imagename") {
        t.notes.push(format!(
            "{}: Pix4D calibrated external camera parameters — ω φ κ in Pix4D's definition (R = Rx(ω) Ry(φ) Rz(κ) from the camera frame x right, y up, z back to the output CRS), which is syncal's",
            path.display()
        ));
    }
    for (n, l) in data {
        let f = split_fields(l, delim);
        let at = Location::line(path, n);
        let get = |k: usize| -> Result<Option<f64>> {
            let s = f.get(k).copied().unwrap_or("");
            if s.is_empty() {
                return Ok(None);
            }
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .map(Some)
                .ok_or_else(|| {
                    Error::input(
                        at.clone(),
                        head[k].as_str(),
                        format!("'{s}' is not a number"),
                    )
                })
        };
        let req = |k: usize| -> Result<f64> {
            get(k)?.ok_or_else(|| Error::input(at.clone(), head[k].as_str(), "missing value"))
        };
        let name = f.get(c.name).copied().unwrap_or("").to_string();
        if name.is_empty() {
            return Err(Error::input(
                at,
                head[c.name].as_str(),
                "missing image name",
            ));
        }
        let xyz_at = |k: usize| -> Result<f64> {
            crate::io::text::coordinate(&at, head[k].as_str(), req(k)?)
        };
        let xyz = [xyz_at(c.xyz[0])?, xyz_at(c.xyz[1])?, xyz_at(c.xyz[2])?];
        let opt3 = |cols: [usize; 3]| -> Result<Option<[f64; 3]>> {
            let v = [get(cols[0])?, get(cols[1])?, get(cols[2])?];
            match v {
                [Some(a), Some(b), Some(c)] => Ok(Some([a, b, c])),
                [None, None, None] => Ok(None),
                _ => Err(Error::input(
                    at.clone(),
                    head[cols[v.iter().position(Option::is_none).unwrap_or(0)]].as_str(),
                    "missing value (give all three or none)",
                )),
            }
        };
        let angles_deg = match c.angles {
            Some((_, cols)) => opt3(cols)?,
            None => None,
        };
        let positive = |v: Option<[f64; 3]>, k: usize| -> Result<Option<[f64; 3]>> {
            match v {
                Some(s) if s.iter().any(|x| *x <= 0.0) => Err(Error::input(
                    at.clone(),
                    head[k].as_str(),
                    "σ's must be positive",
                )),
                _ => Ok(v),
            }
        };
        let sigma_m = match c.sigma_m {
            Some((cols, scale)) => positive(opt3(cols)?.map(|s| s.map(|v| v * scale)), cols[0])?,
            None => None,
        };
        let sigma_mdeg = match c.sigma_deg {
            Some((cols, scale)) => positive(opt3(cols)?.map(|s| s.map(|v| v * scale)), cols[0])?,
            None => None,
        };
        let time_s = match c.time {
            Some(k) => get(k)?,
            None => None,
        };
        t.rows.push(EoRecord {
            name,
            xyz,
            angles_deg,
            sigma_m,
            sigma_mdeg,
            time_s,
            line: n,
        });
    }
    if t.rows.is_empty() {
        return Err(Error::input_at(Location::file(path), "no rows"));
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_names_are_normalised_the_way_tools_write_them() {
        assert_eq!(normalise("#Label"), "label");
        assert_eq!(normalise("X/Longitude"), "x");
        assert_eq!(normalise("Yaw (deg)"), "yaw");
        assert_eq!(normalise("Accuracy_X/Y/Z_(m)"), "accuracy_x");
        assert_eq!(normalise("X_est"), "x_est");
    }

    #[test]
    fn a_metashape_export_with_its_commented_header_reads_the_estimated_values() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("cams.txt");
        std::fs::write(
            &p,
            "# Cameras (2)\n#Label,X/Easting,Y/Northing,Z/Altitude,Yaw,Pitch,Roll,X_est,Y_est,Z_est,Yaw_est,Pitch_est,Roll_est\n\
             a.jpg,1,2,3,10,0,0,1.5,2.5,3.5,11,1,2\n\
             b.jpg,4,5,6,,,,4.5,5.5,6.5,,,\n",
        )
        .unwrap();
        let t = read(&p).unwrap();
        assert_eq!(t.angles, Some(Angles::YawPitchRoll));
        assert_eq!(t.rows[0].xyz, [1.5, 2.5, 3.5]);
        assert_eq!(t.rows[0].angles_deg, Some([11.0, 1.0, 2.0]));
        assert_eq!(t.rows[1].angles_deg, None);
        assert!(t.notes[0].contains("estimated"));
        // A half-given attitude is an error at its line and column.
        std::fs::write(&p, "name,x,y,z,omega,phi,kappa\na,1,2,3,0.1,,0.3\n").unwrap();
        let e = read(&p).unwrap_err().to_string();
        assert!(
            e.contains("cams.txt") && e.contains("line 2") && e.contains("phi"),
            "{e}"
        );
    }
}
