//! Logger `PHOTO` lines (docs/FORMATS.md §2): one line per exposure,
//! `PHOTO unix_s lon_deg lat_deg alt_m heading_deg pitch_deg roll_deg logger_s`, the state
//! of the vehicle at the exposure as the logger saw it. They serve twice: as exposure
//! events (the Unix time of each line) and, since they carry position and attitude, as a
//! (low-rate) trajectory without velocities or rates.
//!
//! Conventions taken, and said in the trajectory's notes: Unix time is UTC; the altitude is
//! used as the ellipsoidal height; heading clockwise from north, pitch nose up, roll right
//! wing down (the INS convention of docs/CONVENTIONS.md §3). Lines that are not `PHOTO`
//! lines (other logger records, comments) are skipped; the event id of a line is its line
//! number in the file, so dropping a line does not renumber the others.

use crate::error::{Error, Location, Result};
use crate::frames::{Geodetic, GpsTime, HeadingPitchRoll};
use crate::io::text::data_lines;
use crate::trajectory::{Columns, SampleLocator, Trajectory};
use std::path::Path;

/// One `PHOTO` line.
#[derive(Clone, Debug, PartialEq)]
pub struct PhotoLine {
    /// 1-based line in the file.
    pub line: usize,
    pub epoch: GpsTime,
    pub position: Geodetic,
    pub attitude: HeadingPitchRoll,
}

/// Whether a text looks like a PHOTO log: one of its first 50 data lines is a PHOTO line
/// (loggers interleave them with other records).
pub fn is_photo_log(text: &str) -> bool {
    data_lines(text, Some("#"))
        .take(50)
        .any(|(_, l)| l.split_whitespace().next() == Some("PHOTO"))
}

const NAMES: [&str; 7] = [
    "unix_s",
    "lon_deg",
    "lat_deg",
    "alt_m",
    "heading_deg",
    "pitch_deg",
    "roll_deg",
];

/// Parses the PHOTO lines of a text (named `path` in messages).
pub fn parse(path: &Path, text: &str) -> Result<Vec<PhotoLine>> {
    let mut out = Vec::new();
    for (n, line) in data_lines(text, Some("#")) {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.first() != Some(&"PHOTO") {
            continue;
        }
        let at = || Location::line(path, n);
        let field = |k: usize| -> Result<&str> {
            f.get(k + 1)
                .copied()
                .ok_or_else(|| Error::input(at(), NAMES[k], "missing value"))
        };
        let num = |k: usize| -> Result<f64> {
            let s = field(k)?;
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| Error::input(at(), NAMES[k], format!("'{s}' is not a number")))
        };
        let epoch = GpsTime::parse_unix_seconds(field(0)?)
            .map_err(|e| Error::input(at(), "unix_s", e.to_string()))?;
        let (lon, lat, alt) = (num(1)?, num(2)?, num(3)?);
        if lat.abs() > 90.0 || lon.abs() > 360.0 {
            return Err(Error::input(
                at(),
                "lat_deg",
                format!("({lat}, {lon}) is not a latitude and longitude"),
            ));
        }
        out.push(PhotoLine {
            line: n,
            epoch,
            position: Geodetic::from_deg(lat, lon, alt),
            attitude: HeadingPitchRoll::new(
                num(4)?.to_radians(),
                num(5)?.to_radians(),
                num(6)?.to_radians(),
            ),
        });
    }
    if out.is_empty() {
        return Err(Error::input_at(
            Location::file(path),
            "no 'PHOTO unix_s lon lat alt heading pitch roll logger_s' line",
        ));
    }
    Ok(out)
}

/// A PHOTO log as a trajectory: positions and attitudes at the logged epochs, sorted.
pub fn read_trajectory(path: &Path) -> Result<Trajectory> {
    let text = crate::io::text::MappedText::open(path)?;
    let mut lines = parse(path, text.as_str())?;
    lines.sort_by_key(|l| l.epoch);
    let columns = Columns {
        epochs: lines.iter().map(|l| l.epoch).collect(),
        position: lines.iter().map(|l| l.position).collect(),
        velocity_ned_mps: None,
        attitude: Some(lines.iter().map(|l| l.attitude).collect()),
        gyro_radps: None,
    };
    let notes = vec![
        "PHOTO log: Unix (UTC) times converted to GPS time with the leap-second table".into(),
        "PHOTO log: the altitude taken as the ellipsoidal height; heading/pitch/roll as the INS's (clockwise from north, nose up, right wing down)".into(),
    ];
    let locator = SampleLocator::Lines(lines.iter().map(|l| l.line).collect());
    Trajectory::new(path, locator, columns, notes)
}
