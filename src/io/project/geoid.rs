//! Geoid undulation grids (docs/FORMATS.md §3.4): NOAA/PROJ `.gtx` (binary, big-endian: a
//! 40-byte header of south-west latitude and longitude, spacings (f64, deg), rows and
//! columns (i32), then rows × columns f32 undulations from the south-west node, −88.8888
//! for no data) and ISG 2.0 text grids (`.isg`, `.gri`: a `begin_of_head` … `end_of_head`
//! header of `key = value` lines, then the values row by row from the north, `nodata`
//! for none). The format is told by the first bytes, not the name.
//!
//! Every size a file declares is checked before anything is allocated or indexed: the
//! header's rows × columns (in checked arithmetic: a wrapped product must not pass a size
//! check) against the bytes or values the file carries. Errors name the file, the byte
//! offset and the header field.

use crate::error::{Error, Location, Result};
use crate::frames::crs::GeoidGrid;
use std::path::Path;

/// Reads a `.gtx` or ISG grid, by its first bytes.
pub fn read(path: &Path) -> Result<GeoidGrid> {
    // Mapped when settled, not read: a global grid (EGM2008 at 1′) is close to a gigabyte.
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let bytes = crate::io::mapped::file_bytes(&file, path)?;
    let head = String::from_utf8_lossy(&bytes[..bytes.len().min(4096)]).to_string();
    let grid = if head.contains("begin_of_head") {
        isg(&String::from_utf8_lossy(&bytes))
    } else {
        gtx(&bytes)
    };
    grid.map_err(|(at, field, m)| Error::input(Location::byte(path, at as u64), field, m))
}

/// A failure: byte offset, header field, message.
type Failure = (usize, &'static str, String);

fn gtx(b: &[u8]) -> std::result::Result<GeoidGrid, Failure> {
    if b.len() < 40 {
        return Err((
            0,
            "header",
            format!("{} bytes: a GTX grid has a 40-byte header", b.len()),
        ));
    }
    let f = |k: usize| f64::from_be_bytes(b[k..k + 8].try_into().unwrap_or([0; 8]));
    let i = |k: usize| i32::from_be_bytes(b[k..k + 4].try_into().unwrap_or([0; 4]));
    let (rows, cols) = (i(32), i(36));
    let dims = |k: usize, name: &'static str, v: i32| {
        usize::try_from(v).ok().filter(|&n| n >= 2).ok_or((
            k,
            name,
            format!("{v}: a grid has at least 2 {name}"),
        ))
    };
    let (rows, cols) = (dims(32, "rows", rows)?, dims(36, "columns", cols)?);
    let need = rows
        .checked_mul(cols)
        .and_then(|n| n.checked_mul(4))
        .and_then(|n| n.checked_add(40))
        .ok_or((
            32,
            "rows",
            format!("{rows} × {cols} nodes: the size overflows"),
        ))?;
    if b.len() != need {
        return Err((
            40,
            "data",
            format!(
                "a GTX grid of {rows} × {cols} nodes needs {need} bytes, the file has {}",
                b.len()
            ),
        ));
    }
    let n_m = b[40..]
        .chunks_exact(4)
        .map(|c| {
            let v = f32::from_be_bytes([c[0], c[1], c[2], c[3]]);
            if (v + 88.8888).abs() < 1e-3 {
                f32::NAN
            } else {
                v
            }
        })
        .collect();
    GeoidGrid::new((f(0), f(8)), (f(16), f(24)), rows, cols, n_m).map_err(|m| (0, "header", m))
}

/// The value of a numeric header key of an ISG grid, and the byte offset of its line.
fn isg_key_at(head: &str, key: &'static str) -> std::result::Result<(f64, usize), Failure> {
    let mut at = 0;
    for l in head.split_inclusive('\n') {
        if let Some((n, v)) = l.split_once('=') {
            if n.trim() == key {
                return v
                    .trim()
                    .parse::<f64>()
                    .map(|v| (v, at))
                    .map_err(|_| (at, key, format!("'{}' is not a number", v.trim())));
            }
        }
        at += l.len();
    }
    Err((0, key, format!("no numeric '{key}' in the ISG header")))
}

/// The value of a numeric header key of an ISG grid.
fn isg_key(head: &str, key: &'static str) -> std::result::Result<f64, Failure> {
    isg_key_at(head, key).map(|(v, _)| v)
}

/// A node count of an ISG header: a whole number from 2 to 2³¹.
fn isg_count(head: &str, key: &'static str) -> std::result::Result<usize, Failure> {
    let (v, at) = isg_key_at(head, key)?;
    if !(v.fract() == 0.0 && (2.0..=2_147_483_648.0).contains(&v)) {
        return Err((
            at,
            key,
            format!(
                "{}: not a node count from 2 to 2^31",
                crate::error::shown(v)
            ),
        ));
    }
    Ok(v as usize)
}

fn isg(text: &str) -> std::result::Result<GeoidGrid, Failure> {
    let (head, data) = text.split_once("end_of_head").ok_or((
        0,
        "end_of_head",
        "no end_of_head line in the ISG header".to_string(),
    ))?;
    let (lat_min, lon_min) = (isg_key(head, "lat_min")?, isg_key(head, "lon_min")?);
    let (dlat, dlon) = (isg_key(head, "delta_lat")?, isg_key(head, "delta_lon")?);
    let (rows, cols) = (isg_count(head, "nrows")?, isg_count(head, "ncols")?);
    let nodes = rows.checked_mul(cols).ok_or((
        0,
        "nrows",
        format!("{rows} × {cols} nodes: the size overflows"),
    ))?;
    let nodata = isg_key(head, "nodata").unwrap_or(-9999.0);
    // The values start on the line after `end_of_head ====…`.
    let data = data.split_once('\n').map_or("", |(_, d)| d);
    // Counted before they are stored: a header may declare far more nodes than the file
    // holds.
    let count = data.split_whitespace().count();
    if count != nodes {
        return Err((
            head.len(),
            "data",
            format!("{count} values for {rows} × {cols} nodes"),
        ));
    }
    let vals: Vec<f64> = data
        .split_whitespace()
        .map(|w| w.parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| (head.len(), "data", "a value is not a number".to_string()))?;
    // ISG rows run north to south: store from the south.
    let mut n_m = Vec::with_capacity(nodes);
    for r in (0..rows).rev() {
        for c in 0..cols {
            let v = vals[r * cols + c];
            n_m.push(if (v - nodata).abs() < 1e-6 {
                f32::NAN
            } else {
                v as f32
            });
        }
    }
    GeoidGrid::new((lat_min, lon_min), (dlat, dlon), rows, cols, n_m).map_err(|m| (0, "header", m))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn isg_text(rows: &str, cols: &str, values: &str) -> String {
        format!(
            "begin_of_head ====\nlat_min = 45.0\nlon_min = 9.0\ndelta_lat = 0.5\ndelta_lon = 0.5\nnrows = {rows}\nncols = {cols}\nnodata = -9999\nend_of_head ====\n{values}\n"
        )
    }

    #[test]
    fn an_isg_grid_reads_from_the_south_and_interpolates() {
        let g = isg(&isg_text("2", "2", "47.0 48.0\n45.0 46.0")).unwrap();
        // South row 45, 46; north row 47, 48: the centre is their mean.
        assert_eq!(g.undulation_m(45.0, 9.0).unwrap(), 45.0);
        assert_eq!(g.undulation_m(45.5, 9.5).unwrap(), 48.0);
        assert!((g.undulation_m(45.25, 9.25).unwrap() - 46.5).abs() < 1e-12);
    }

    #[test]
    fn isg_sizes_that_overflow_or_exceed_the_data_are_refused_by_field() {
        // 2^32 × 2^32 wraps to 0 in unchecked arithmetic.
        let text = isg_text("4294967296", "4294967296", "");
        let e = isg(&text).unwrap_err();
        assert_eq!(e.1, "nrows", "{e:?}");
        assert_eq!(
            Some(e.0),
            text.find("nrows"),
            "the offset of the field's line"
        );
        // A size the data does not have.
        let e = isg(&isg_text("1000", "1000", "1 2 3 4")).unwrap_err();
        assert_eq!(e.1, "data", "{e:?}");
        assert!(e.2.contains("4 values for 1000 × 1000"), "{e:?}");
        let e = isg(&isg_text("2.5", "2", "1 2 3 4")).unwrap_err();
        assert_eq!(e.1, "nrows", "{e:?}");
    }

    #[test]
    fn gtx_sizes_are_checked_before_anything_is_read() {
        let mut b = vec![0u8; 40];
        b[16..24].copy_from_slice(&1.0f64.to_be_bytes());
        b[24..32].copy_from_slice(&1.0f64.to_be_bytes());
        b[32..36].copy_from_slice(&i32::MAX.to_be_bytes());
        b[36..40].copy_from_slice(&i32::MAX.to_be_bytes());
        let e = gtx(&b).unwrap_err();
        assert_eq!(e.1, "data", "{e:?}");
        b[32..36].copy_from_slice(&(-3i32).to_be_bytes());
        assert_eq!(gtx(&b).unwrap_err().1, "rows");
    }
}
