//! The exposure-epoch table written by `syncal ingest` and read by the adjustment.
//!
//! CSV, one row per exposure, preceded by `#` comment lines that carry the mapping-frame
//! origin (`# origin_lat_deg=…, origin_lon_deg=…, origin_h_m=…`) and the provenance.
//! Columns (exact names):
//!
//! `image_id, t_gps_s, gps_week, gps_sow_s, lat_deg, lon_deg, h_m, e_m, n_m, u_m,
//! ve_mps, vn_mps, vu_mps, heading_deg, pitch_deg, roll_deg, wx_radps, wy_radps, wz_radps,
//! velocity_source, rates_source, wil_n_radps, wil_e_radps, wil_d_radps,
//! rdot_00_per_s … rdot_22_per_s`
//!
//! - `e_m, n_m, u_m` and `ve_mps, vn_mps, vu_mps`: position and velocity in the mapping
//!   frame l (ENU at the origin);
//! - `heading/pitch/roll`: the INS attitude χ of R_b'^l' (NED at the vehicle);
//! - `wx, wy, wz`: gyro rates ω_ib'^b' in b' (forward-right-down);
//! - `wil_*`: ω_il'^l' (Earth + transport rate, NED);
//! - `rdot_RC_per_s`: Ṙ_b'^l' row R, column C.
//!
//! Attitude and rate columns are empty when the log has no attitude.

use crate::error::{Error, Location, Result};
use crate::frames::{Geodetic, GpsTime, HeadingPitchRoll, MappingFrame};
use crate::ingest::table::{ExposureRecord, ExposureTable};
use crate::io::atomic::write_atomic;
use crate::io::text::{data_lines, split_fields, Delimiter};
use crate::trajectory::Source;
use nalgebra::{Matrix3, Vector3};
use std::path::{Path, PathBuf};

/// The column names, in order.
pub const COLUMNS: [&str; 33] = [
    "image_id",
    "t_gps_s",
    "gps_week",
    "gps_sow_s",
    "lat_deg",
    "lon_deg",
    "h_m",
    "e_m",
    "n_m",
    "u_m",
    "ve_mps",
    "vn_mps",
    "vu_mps",
    "heading_deg",
    "pitch_deg",
    "roll_deg",
    "wx_radps",
    "wy_radps",
    "wz_radps",
    "velocity_source",
    "rates_source",
    "wil_n_radps",
    "wil_e_radps",
    "wil_d_radps",
    "rdot_00_per_s",
    "rdot_01_per_s",
    "rdot_02_per_s",
    "rdot_10_per_s",
    "rdot_11_per_s",
    "rdot_12_per_s",
    "rdot_20_per_s",
    "rdot_21_per_s",
    "rdot_22_per_s",
];

/// Writes the exposure table atomically; `command` is named in its first line.
pub fn write(path: &Path, table: &ExposureTable, command: &str) -> Result<()> {
    write_atomic(path, |w| {
        let o = table.frame.origin;
        writeln!(w, "# syncal exposure table v1 ({command})")?;
        writeln!(
            w,
            "# origin_lat_deg={:.12}, origin_lon_deg={:.12}, origin_h_m={:.6}",
            o.lat_rad.to_degrees(),
            o.lon_rad.to_degrees(),
            o.h_m
        )?;
        writeln!(w, "# trajectory: {}", table.trajectory_source.display())?;
        for n in &table.notes {
            writeln!(w, "# note: {n}")?;
        }
        writeln!(
            w,
            "# frames: e/n/u and ve/vn/vu in the mapping frame (ENU at the origin); heading/pitch/roll of R_b'^l' (NED at the vehicle); w* gyro rates in b' (FRD); wil = omega_il'^l' (NED); rdot = dR_b'^l'/dt row-major"
        )?;
        // The antenna → camera offsets of the events (DJI MRK), only where there are any.
        let offsets = table.rows.iter().any(|r| r.camera_offset_ned_m.is_some());
        if offsets {
            writeln!(w, "{},{}", COLUMNS.join(","), OFFSET_COLUMNS.join(","))?;
        } else {
            writeln!(w, "{}", COLUMNS.join(","))?;
        }
        for r in &table.rows {
            write_row(w, r, offsets)?;
        }
        Ok(())
    })
}

/// Optional trailing columns: the antenna → camera offset applied to the position (m, NED).
pub const OFFSET_COLUMNS: [&str; 3] = ["cam_offset_n_m", "cam_offset_e_m", "cam_offset_d_m"];

fn write_row(w: &mut dyn std::io::Write, r: &ExposureRecord, offsets: bool) -> std::io::Result<()> {
    let p = &r.position;
    write!(
        w,
        "{},{},{},{:.9},{:.12},{:.12},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}",
        r.image_id,
        r.epoch.to_gps_seconds_string(),
        r.epoch.week(),
        r.epoch.seconds_of_week(),
        p.lat_rad.to_degrees(),
        p.lon_rad.to_degrees(),
        p.h_m,
        r.position_map_m[0],
        r.position_map_m[1],
        r.position_map_m[2],
        r.velocity_map_mps[0],
        r.velocity_map_mps[1],
        r.velocity_map_mps[2],
    )?;
    match r.attitude {
        Some(a) => write!(
            w,
            ",{:.9},{:.9},{:.9}",
            a.heading_rad.to_degrees(),
            a.pitch_rad.to_degrees(),
            a.roll_rad.to_degrees()
        )?,
        None => write!(w, ",,,")?,
    }
    match &r.gyro_radps {
        Some(g) => write!(w, ",{:.12e},{:.12e},{:.12e}", g[0], g[1], g[2])?,
        None => write!(w, ",,,")?,
    }
    write!(
        w,
        ",{},{}",
        r.velocity_source.as_str(),
        r.rates_source.map_or("", |s| s.as_str())
    )?;
    let wil = r.nav_rate_radps;
    write!(w, ",{:.12e},{:.12e},{:.12e}", wil[0], wil[1], wil[2])?;
    match &r.nav_from_body_rate {
        Some(m) => {
            for i in 0..3 {
                for j in 0..3 {
                    write!(w, ",{:.12e}", m[(i, j)])?;
                }
            }
        }
        None => write!(w, ",,,,,,,,,")?,
    }
    if offsets {
        match r.camera_offset_ned_m {
            Some(o) => write!(w, ",{:.4},{:.4},{:.4}", o[0], o[1], o[2])?,
            None => write!(w, ",,,")?,
        }
    }
    writeln!(w)
}

/// The origin, trajectory and notes of the table's `#` comment lines.
fn read_header(path: &Path, text: &str) -> Result<(MappingFrame, PathBuf, Vec<String>)> {
    let mut origin = None;
    let mut source = PathBuf::new();
    let mut notes = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if let Some(rest) = line.strip_prefix("# origin_lat_deg=") {
            let vals: Vec<f64> = rest
                .split(',')
                .filter_map(|kv| kv.split('=').next_back())
                .map(|v| v.trim().parse::<f64>())
                .collect::<std::result::Result<_, _>>()
                .map_err(|_| {
                    Error::input(Location::line(path, i + 1), "origin", "not three numbers")
                })?;
            let [lat, lon, h] = vals[..] else {
                return Err(Error::input(
                    Location::line(path, i + 1),
                    "origin",
                    "expected lat, lon, h",
                ));
            };
            if !(lat.abs() <= 90.0 && lon.abs() <= 360.0 && h.is_finite()) {
                return Err(Error::input(
                    Location::line(path, i + 1),
                    "origin",
                    format!("({lat}, {lon}, {h}) is not a geodetic position"),
                ));
            }
            origin = Some(Geodetic::from_deg(lat, lon, h));
        } else if let Some(rest) = line.strip_prefix("# trajectory: ") {
            source = PathBuf::from(rest.trim_end_matches('\r'));
        } else if let Some(rest) = line.strip_prefix("# note: ") {
            notes.push(rest.trim_end_matches('\r').to_string());
        }
    }
    let origin = origin.ok_or_else(|| {
        Error::input_at(
            Location::file(path),
            "no '# origin_lat_deg=…, origin_lon_deg=…, origin_h_m=…' line",
        )
    })?;
    Ok((MappingFrame::new(origin), source, notes))
}

/// An exact GPS epoch from the decimal text of `t_gps_s`.
fn parse_epoch(path: &Path, line: usize, t: &str) -> Result<GpsTime> {
    GpsTime::parse_gps_seconds(t).map_err(|_| {
        Error::input(
            Location::line(path, line),
            "t_gps_s",
            format!("'{t}' is not a time"),
        )
    })
}

/// One data row (fields in the order of [`COLUMNS`] through `cols`).
fn read_row(path: &Path, n: usize, f: &[&str], cols: &[usize]) -> Result<ExposureRecord> {
    let get = |k: usize| f.get(cols[k]).copied().unwrap_or("");
    let num = |k: usize| -> Result<f64> {
        let v = get(k).parse::<f64>().map_err(|_| {
            Error::input(
                Location::line(path, n),
                COLUMNS[k],
                format!("'{}' is not a number", get(k)),
            )
        })?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(Error::input(
                Location::line(path, n),
                COLUMNS[k],
                "not finite",
            ))
        }
    };
    let opt = |k: usize| -> Result<Option<f64>> {
        if get(k).is_empty() {
            Ok(None)
        } else {
            num(k).map(Some)
        }
    };
    let source = |k: usize| -> Result<Option<Source>> {
        match get(k) {
            "" => Ok(None),
            s => Source::parse(s).map(Some).ok_or_else(|| {
                Error::input(
                    Location::line(path, n),
                    COLUMNS[k],
                    format!("unknown source '{s}' (log, stencil-log, stencil-exposures)"),
                )
            }),
        }
    };
    let epoch = parse_epoch(path, n, get(1))?;
    let attitude = match (opt(13)?, opt(14)?, opt(15)?) {
        (Some(h), Some(p), Some(r)) => Some(HeadingPitchRoll::new(
            h.to_radians(),
            p.to_radians(),
            r.to_radians(),
        )),
        _ => None,
    };
    let gyro_radps = match (opt(16)?, opt(17)?, opt(18)?) {
        (Some(x), Some(y), Some(z)) => Some(Vector3::new(x, y, z)),
        _ => None,
    };
    let mut rdot = Matrix3::zeros();
    let mut has_rdot = true;
    for k in 0..9 {
        match opt(24 + k)? {
            Some(v) => rdot[(k / 3, k % 3)] = v,
            None => has_rdot = false,
        }
    }
    let (lat, lon, h) = (num(4)?, num(5)?, num(6)?);
    if lat.abs() > 90.0 {
        return Err(Error::input(
            Location::line(path, n),
            "lat_deg",
            format!("{lat} is not a latitude"),
        ));
    }
    Ok(ExposureRecord {
        image_id: get(0).to_string(),
        epoch,
        position: Geodetic::from_deg(lat, lon, h),
        position_map_m: Vector3::new(num(7)?, num(8)?, num(9)?),
        velocity_map_mps: Vector3::new(num(10)?, num(11)?, num(12)?),
        attitude,
        gyro_radps,
        velocity_source: source(19)?.ok_or_else(|| {
            Error::input(Location::line(path, n), "velocity_source", "missing value")
        })?,
        rates_source: source(20)?,
        nav_rate_radps: Vector3::new(num(21)?, num(22)?, num(23)?),
        nav_from_body_rate: has_rdot.then_some(rdot),
        line: n,
        camera_offset_ned_m: None,
    })
}

/// The optional antenna → camera offset of a row (all three values or none).
fn read_offset(path: &Path, n: usize, f: &[&str], cols: &[usize]) -> Result<Option<[f64; 3]>> {
    let v: Vec<&str> = cols
        .iter()
        .map(|&c| f.get(c).copied().unwrap_or(""))
        .collect();
    if v.iter().all(|t| t.is_empty()) {
        return Ok(None);
    }
    let mut out = [0.0; 3];
    for k in 0..3 {
        out[k] = v[k]
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| {
                Error::input(
                    Location::line(path, n),
                    OFFSET_COLUMNS[k],
                    format!("'{}' is not a number", v[k]),
                )
            })?;
    }
    Ok(Some(out))
}

/// Reads an exposure table: the origin and provenance from its comment lines, and the rows.
pub fn read(path: &Path) -> Result<ExposureTable> {
    let mapped = crate::io::text::MappedText::open(path)?;
    let text = mapped.as_str();
    let (frame, trajectory_source, notes) = read_header(path, text)?;
    let mut lines = data_lines(text, Some("#"));
    let (hl, header) = lines
        .next()
        .ok_or_else(|| Error::input_at(Location::file(path), "empty exposure table"))?;
    let header: Vec<&str> = split_fields(header, Delimiter::Byte(b','));
    let idx = |name: &str| {
        header.iter().position(|h| *h == name).ok_or_else(|| {
            Error::input(
                Location::line(path, hl),
                name,
                "column missing from the exposure table",
            )
        })
    };
    let cols: Vec<usize> = COLUMNS.iter().map(|c| idx(c)).collect::<Result<_>>()?;
    let offset_cols: Option<Vec<usize>> = OFFSET_COLUMNS
        .iter()
        .map(|c| header.iter().position(|h| h == c))
        .collect();
    let rows = lines
        .map(|(n, line)| {
            let f = split_fields(line, Delimiter::Byte(b','));
            let mut r = read_row(path, n, &f, &cols)?;
            if let Some(oc) = &offset_cols {
                r.camera_offset_ned_m = read_offset(path, n, &f, oc)?;
            }
            Ok(r)
        })
        .collect::<Result<_>>()?;
    Ok(ExposureTable {
        frame,
        trajectory_source,
        notes,
        rows,
    })
}
