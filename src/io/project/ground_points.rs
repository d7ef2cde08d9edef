//! Ground control and check points as surveyors deliver them, in a CRS, turned into rows of
//! `points.csv` in the mapping frame (docs/FORMATS.md §3.4).
//!
//! - **Plain CSV** (any delimiter, header by name, case-insensitive): an id column (`point_id`,
//!   `id`, `name`, `label`), coordinates (`x`/`easting`/`e`/`lon`, `y`/`northing`/`n`/`lat`,
//!   `z`/`h`/`height`/`elevation`/`alt`) and optional σ's (`sigma_x`/`sx`/`std_x`, … in m).
//!   Geographic CRSs take x = longitude, y = latitude (degrees).
//! - **OpenDroneMap `gcp_list.txt`**: the first line is the CRS (`EPSG:32632`, `WGS84 UTM 32N`
//!   or a proj string), then `geo_x geo_y geo_z im_x im_y image_name [gcp_name]`, one line per
//!   measurement of a point in an image. A point is named by `gcp_name` (else by its
//!   coordinates: lines with the same coordinates are one point); its measurements become
//!   `image_points.csv` rows in pixels. ODM's pixel coordinates are those of OpenSfM, whose
//!   integer values are pixel centres: our corner-origin pixel coordinate is im + 0.5
//!   (docs/CONVENTIONS.md §4).
//!
//! Heights are ellipsoidal or orthometric (a constant undulation or a geoid grid,
//! [`crate::frames::crs::Heights`]). σ's are taken along the mapping frame's axes (grid
//! convergence ignored: exact when σx = σy). A point named twice with other coordinates is
//! an error.

use crate::block::tables::{ImageCoordinates, ImagePointRow, PointKind, PointRow};
use crate::error::{Error, Location, Result};
use crate::frames::crs::{Crs, Heights};
use crate::frames::MappingFrame;
use crate::io::text::{data_lines, split_fields, Delimiter};
use std::path::Path;

/// How to turn a ground-point file into the mapping frame.
pub struct GroundFrame<'a> {
    /// The CRS of the file's coordinates (an ODM file names its own).
    pub crs: Option<&'a Crs>,
    pub heights: &'a Heights,
    pub map: &'a MappingFrame,
    /// σ (m) for points whose file has none.
    pub default_sigma_m: Option<[f64; 3]>,
}

/// What a ground-point file gave.
#[derive(Debug, Default)]
pub struct GroundPoints {
    pub points: Vec<PointRow>,
    pub image_points: Vec<ImagePointRow>,
    /// The CRS the file was read in.
    pub crs: String,
}

/// Header names of x (easting or longitude), y and z of point and EO tables, lower case.
pub const X_COLUMNS: &[&str] = &[
    "x",
    "easting",
    "east",
    "e",
    "lon",
    "longitude",
    "x_m",
    "e_m",
    "easting_m",
    "lon_deg",
];
pub const Y_COLUMNS: &[&str] = &[
    "y",
    "northing",
    "north",
    "n",
    "lat",
    "latitude",
    "y_m",
    "n_m",
    "northing_m",
    "lat_deg",
];
pub const Z_COLUMNS: &[&str] = &[
    "z",
    "h",
    "height",
    "elevation",
    "alt",
    "altitude",
    "z_m",
    "h_m",
    "height_m",
];

fn find(head: &[String], names: &[&str]) -> Option<usize> {
    head.iter().position(|h| names.contains(&h.as_str()))
}

/// Mapping-frame coordinates of (x, y, z) in `crs`.
fn to_map(crs: &Crs, f: &GroundFrame, xyz: [f64; 3], at: &Location) -> Result<[f64; 3]> {
    let place = crate::frames::crs::Place {
        crs,
        heights: f.heights,
        map: f.map,
    };
    let e = place
        .to_map(xyz)
        .map_err(|m| Error::input_at(at.clone(), m))?;
    Ok([e.x, e.y, e.z])
}

/// Reads a ground-point file: ODM `gcp_list.txt` (detected by its CRS first line and
/// image columns) or a plain CSV.
pub fn read(path: &Path, kind: PointKind, frame: &GroundFrame) -> Result<GroundPoints> {
    let text = crate::io::text::read_to_string(path)?;
    let first = data_lines(&text, Some("#")).next();
    let Some((n0, l0)) = first else {
        return Err(Error::input_at(
            Location::file(path),
            "no points in the file",
        ));
    };
    // An ODM file's first line is its CRS; a CSV's is a header, which names no CRS.
    let (g, what) = match Crs::parse(l0) {
        Ok(crs) => (
            read_odm(&text, path, kind, frame, &crs, n0)?,
            "its CRS line",
        ),
        Err(_) => (read_csv(&text, path, kind, frame)?, "its header"),
    };
    if g.points.is_empty() {
        return Err(Error::input_at(
            Location::line(path, n0),
            format!("no point records after {what} (line {n0}: '{}')", l0.trim()),
        ));
    }
    Ok(g)
}

/// The id, x/y/z and σ columns of a ground-point CSV header.
#[allow(clippy::type_complexity)]
fn columns(
    head: &[String],
    path: &Path,
    hn: usize,
) -> Result<(usize, [usize; 3], [Option<usize>; 3])> {
    let need = |what: &str, names: &[&str]| {
        find(head, names).ok_or_else(|| {
            Error::input(
                Location::line(path, hn),
                what,
                format!("no {what} column (one of {})", names.join(", ")),
            )
        })
    };
    let ci = need("id", &["point_id", "id", "name", "label", "point"])?;
    let cx = need("x", X_COLUMNS)?;
    let cy = need("y", Y_COLUMNS)?;
    let cz = need("z", Z_COLUMNS)?;
    let sig = [
        find(
            head,
            &[
                "sigma_x",
                "sx",
                "std_x",
                "sigma_e",
                "sigma_x_m",
                "sigma_e_m",
                "sigma_lon",
            ],
        ),
        find(
            head,
            &[
                "sigma_y",
                "sy",
                "std_y",
                "sigma_n",
                "sigma_y_m",
                "sigma_n_m",
                "sigma_lat",
            ],
        ),
        find(
            head,
            &[
                "sigma_z",
                "sz",
                "std_z",
                "sigma_u",
                "sigma_z_m",
                "sigma_u_m",
                "sigma_h",
            ],
        ),
    ];
    Ok((ci, [cx, cy, cz], sig))
}

fn read_csv(text: &str, path: &Path, kind: PointKind, frame: &GroundFrame) -> Result<GroundPoints> {
    let crs = frame.crs.ok_or_else(|| {
        Error::Config(format!(
            "{}: the file does not name its CRS: give --crs",
            path.display()
        ))
    })?;
    let mut lines = data_lines(text, Some("#"));
    let Some((hn, header)) = lines.next() else {
        return Err(Error::input_at(Location::file(path), "no header line"));
    };
    let delim = Delimiter::detect(header);
    let head: Vec<String> = split_fields(header, delim)
        .iter()
        .map(|h| h.to_ascii_lowercase())
        .collect();
    let (ci, [cx, cy, cz], sig) = columns(&head, path, hn)?;
    let mut out = GroundPoints {
        crs: crs.name.clone(),
        ..Default::default()
    };
    for (n, l) in lines {
        let f = split_fields(l, delim);
        let at = Location::line(path, n);
        let get = |k: usize, name: &str| -> Result<f64> {
            let t = f.get(k).copied().unwrap_or("");
            let v = t
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| Error::input(at.clone(), name, format!("'{t}' is not a number")))?;
            crate::io::text::coordinate(&at, name, v)
        };
        let id = f.get(ci).copied().unwrap_or("").to_string();
        if id.is_empty() {
            return Err(Error::input(at, "id", "empty point id"));
        }
        let xyz = [
            get(cx, &head[cx])?,
            get(cy, &head[cy])?,
            get(cz, &head[cz])?,
        ];
        let sigma = match sig {
            [Some(a), Some(b), Some(c)] => {
                Some([get(a, &head[a])?, get(b, &head[b])?, get(c, &head[c])?])
            }
            _ => frame.default_sigma_m,
        };
        if let Some(s) = sigma.filter(|s| s.iter().any(|v| *v <= 0.0)) {
            return Err(Error::input(
                at,
                "sigma",
                format!("σ's must be positive, not {s:?}"),
            ));
        }
        if kind == PointKind::Gcp && sigma.is_none() {
            return Err(Error::input(
                at,
                "sigma",
                "a GCP needs σ's: sigma_x, sigma_y, sigma_z columns or --sigma-m SX,SY,SZ",
            ));
        }
        push_point(
            &mut out,
            PointRow {
                point_id: id,
                kind,
                coords_m: Some(to_map(crs, frame, xyz, &at)?),
                sigma_m: sigma,
                line: n,
            },
            &at,
        )?;
    }
    Ok(out)
}

/// Adds a point, or checks it against the same id seen before.
fn push_point(out: &mut GroundPoints, p: PointRow, at: &Location) -> Result<()> {
    if let Some(q) = out.points.iter().find(|q| q.point_id == p.point_id) {
        let (a, b) = (
            q.coords_m.unwrap_or_default(),
            p.coords_m.unwrap_or_default(),
        );
        let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
        if d > 1e-6 {
            return Err(Error::input(
                at.clone(),
                "id",
                format!(
                    "point '{}' again with coordinates {d:.3} m from its line {}",
                    p.point_id, q.line
                ),
            ));
        }
        return Ok(());
    }
    out.points.push(p);
    Ok(())
}

fn read_odm(
    text: &str,
    path: &Path,
    kind: PointKind,
    frame: &GroundFrame,
    crs: &Crs,
    crs_line: usize,
) -> Result<GroundPoints> {
    let sigma = frame.default_sigma_m;
    if kind == PointKind::Gcp && sigma.is_none() {
        return Err(Error::Config(format!(
            "{}: an ODM gcp_list carries no σ's: give --sigma-m SX,SY,SZ",
            path.display()
        )));
    }
    let mut out = GroundPoints {
        crs: crs.name.clone(),
        ..Default::default()
    };
    for (n, l) in data_lines(text, Some("#")).filter(|(n, _)| *n > crs_line) {
        let f: Vec<&str> = l.split_whitespace().collect();
        let at = Location::line(path, n);
        if f.len() < 6 {
            return Err(Error::input_at(at, format!("{} fields: an ODM GCP line is geo_x geo_y geo_z im_x im_y image_name [gcp_name]", f.len())));
        }
        let num = |k: usize, name: &str| -> Result<f64> {
            f[k].parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    Error::input(at.clone(), name, format!("'{}' is not a number", f[k]))
                })
        };
        let geo = |k: usize, name: &str| crate::io::text::coordinate(&at, name, num(k, name)?);
        let xyz = [geo(0, "geo_x")?, geo(1, "geo_y")?, geo(2, "geo_z")?];
        let coords = to_map(crs, frame, xyz, &at)?;
        let id = match f.get(6) {
            Some(name) => name.to_string(),
            None => format!("gcp_{:.3}_{:.3}_{:.3}", xyz[0], xyz[1], xyz[2]),
        };
        push_point(
            &mut out,
            PointRow {
                point_id: id.clone(),
                kind,
                coords_m: Some(coords),
                sigma_m: sigma,
                line: n,
            },
            &at,
        )?;
        out.image_points.push(ImagePointRow {
            image_id: f[5].to_string(),
            point_id: id,
            coordinates: ImageCoordinates::Px {
                col: num(3, "im_x")? + 0.5,
                row: num(4, "im_y")? + 0.5,
            },
            line: n,
        });
    }
    if out.points.is_empty() {
        return Err(Error::input_at(
            Location::file(path),
            "no points in the file",
        ));
    }
    Ok(out)
}
