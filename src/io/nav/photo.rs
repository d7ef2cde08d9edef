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
//!
//! A logger writes PHOTO lines before its clock is set (a Unix time of a few seconds: before
//! the GPS epoch 1980-01-06) and before its first fix (latitude and longitude both zero).
//! Those lines are skipped by default and counted in a note; so are lines before a
//! `--min-time`, before any of their fields is validated.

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

/// The PHOTO lines of a log and the lines skipped.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PhotoLog {
    pub lines: Vec<PhotoLine>,
    /// Lines whose time is before the GPS epoch (the logger's clock not yet set).
    pub before_epoch: Vec<usize>,
    /// Lines with latitude and longitude both zero (no fix yet).
    pub no_fix: Vec<usize>,
    /// Lines before the `--min-time` given.
    pub before_min_time: Vec<usize>,
}

impl PhotoLog {
    /// One note per kind of skipped line, with the count and the first line.
    pub fn notes(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (lines, why) in [
            (
                &self.before_epoch,
                "with a time before the GPS epoch 1980-01-06 (the logger's clock not set yet)",
            ),
            (&self.no_fix, "with latitude and longitude 0 (no fix yet)"),
            (&self.before_min_time, "before --min-time"),
        ] {
            if let Some(first) = lines.first() {
                out.push(format!(
                    "PHOTO log: {} line(s) {why} skipped, the first on line {first}; ids stay the line numbers",
                    lines.len()
                ));
            }
        }
        out
    }
}

/// Whether a PHOTO line's Unix time is a number before the GPS epoch (a clock not set).
fn before_gps_epoch(field: &str) -> bool {
    field
        .parse::<f64>()
        .is_ok_and(|v| v.is_finite() && v < crate::frames::time::GPS_EPOCH_UNIX_S as f64)
}

/// Parses the PHOTO lines of a text (named `path` in messages), skipping those of a clock
/// not yet set, without a fix, or before `min_time`.
pub fn parse(path: &Path, text: &str, min_time: Option<GpsTime>) -> Result<PhotoLog> {
    let mut log = PhotoLog::default();
    let out = &mut log.lines;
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
        if before_gps_epoch(field(0)?) {
            log.before_epoch.push(n);
            continue;
        }
        let epoch = GpsTime::parse_unix_seconds(field(0)?)
            .map_err(|e| Error::input(at(), "unix_s", e.to_string()))?;
        if min_time.is_some_and(|m| epoch < m) {
            log.before_min_time.push(n);
            continue;
        }
        let (lon, lat, alt) = (num(1)?, num(2)?, num(3)?);
        if lat == 0.0 && lon == 0.0 {
            log.no_fix.push(n);
            continue;
        }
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
        let skipped = log.notes().join("; ");
        return Err(Error::input_at(
            Location::file(path),
            if skipped.is_empty() {
                "no 'PHOTO unix_s lon lat alt heading pitch roll logger_s' line".to_string()
            } else {
                format!("no PHOTO line left to use: {skipped}")
            },
        ));
    }
    Ok(log)
}

/// A PHOTO log as a trajectory: positions and attitudes at the logged epochs, sorted.
pub fn read_trajectory(path: &Path, min_time: Option<GpsTime>) -> Result<Trajectory> {
    let text = crate::io::text::MappedText::open(path)?;
    let log = parse(path, text.as_str(), min_time)?;
    let skipped = log.notes();
    let mut lines = log.lines;
    lines.sort_by_key(|l| l.epoch);
    let columns = Columns {
        epochs: lines.iter().map(|l| l.epoch).collect(),
        position: lines.iter().map(|l| l.position).collect(),
        velocity_ned_mps: None,
        attitude: Some(lines.iter().map(|l| l.attitude).collect()),
        gyro_radps: None,
    };
    let mut notes = vec![
        "PHOTO log: Unix (UTC) times converted to GPS time with the leap-second table".into(),
        "PHOTO log: the altitude taken as the ellipsoidal height; heading/pitch/roll as the INS's (clockwise from north, nose up, right wing down)".into(),
    ];
    notes.extend(skipped);
    let locator = SampleLocator::Lines(lines.iter().map(|l| l.line).collect());
    Trajectory::new(path, locator, columns, notes)
}
