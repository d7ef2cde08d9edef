//! Camera event marks in a RINEX observation file: epochs with event flag 5 ("external
//! event"), as receivers write them when the camera's trigger reaches their event input
//! (docs/FORMATS.md §2.9). RTKLIB processes at most one event per observation interval and
//! drops the others; reading the RINEX directly loses none.
//!
//! - RINEX 2.xx epoch line: ` yy mm dd hh mm ss.sssssss  f nnn` (I2 fields at fixed columns,
//!   seconds F11.7 in columns 16–26, the flag in column 29); years 80–99 are 19xx.
//! - RINEX 3.xx / 4.xx: `> yyyy mm dd hh mm ss.sssssss  f nnn`.
//!
//! Epoch times are on the file's time system (`TIME OF FIRST OBS`, columns 49–51): GPS (or
//! blank in a GPS file) and Galileo's GST (aligned to GPS time) are read; another system is
//! refused by name rather than converted by guess. Ids are the events' ordinals (1, 2, …).

use crate::error::{Error, Location, Result};
use crate::frames::time::{parse_decimal_seconds_ns, CalendarScale};
use crate::frames::GpsTime;
use crate::ingest::event::{EventTime, ExposureEvent};
use std::path::Path;

/// Whether a text is a RINEX observation file: its first line is the `RINEX VERSION / TYPE`
/// record of observation data.
pub fn is_rinex_obs(text: &str) -> bool {
    text.lines().next().is_some_and(|l| {
        l.get(60..)
            .is_some_and(|t| t.starts_with("RINEX VERSION / TYPE"))
            && l.get(20..21) == Some("O")
    })
}

fn err(path: &Path, line: usize, field: &str, m: impl Into<String>) -> Error {
    Error::input(Location::line(path, line), field, m.into())
}

/// An epoch record: (year, month, day, hour, minute), the seconds as written, the flag.
type EpochRecord<'a> = ((i64, u32, u32, u32, u32), &'a str, u8);

/// The calendar epoch of a RINEX 2 epoch line and its flag, if the line is one.
fn epoch2(l: &str) -> Option<EpochRecord<'_>> {
    let b = l.as_bytes();
    if b.len() < 29 || !l.is_ascii() {
        return None;
    }
    let blanks = [0, 3, 6, 9, 12, 26, 27];
    if blanks.iter().any(|&k| b[k] != b' ') || b[18] != b'.' || !b[28].is_ascii_digit() {
        return None;
    }
    let two = |a: usize| l[a..a + 2].trim().parse::<u32>().ok();
    let yy = two(1)? as i64;
    let year = if yy >= 80 { 1900 + yy } else { 2000 + yy };
    Some((
        (year, two(4)?, two(7)?, two(10)?, two(13)?),
        l[15..26].trim(),
        b[28] - b'0',
    ))
}

/// The calendar epoch of a RINEX 3/4 epoch record and its flag.
fn epoch3(l: &str) -> Option<EpochRecord<'_>> {
    let f: Vec<&str> = l.strip_prefix('>')?.split_whitespace().collect();
    if f.len() < 7 {
        return None;
    }
    let n = |k: usize| f[k].parse::<u32>().ok();
    Some((
        (f[0].parse().ok()?, n(1)?, n(2)?, n(3)?, n(4)?),
        f[5],
        f[6].parse().ok()?,
    ))
}

/// Reads the flag-5 epochs of a RINEX observation file as events: (events, notes).
pub fn read_events(text: &str, path: &Path) -> Result<(Vec<ExposureEvent>, Vec<String>)> {
    let first = text.lines().next().unwrap_or("");
    let version: f64 = first
        .get(..9)
        .and_then(|v| v.trim().parse().ok())
        .ok_or_else(|| {
            err(
                path,
                1,
                "RINEX VERSION",
                format!(
                    "'{}' is not a version",
                    first.get(..9).unwrap_or(first).trim()
                ),
            )
        })?;
    let mut system = String::new();
    let mut body_from = None;
    for (k, l) in text.lines().enumerate() {
        let label = l.get(60..).unwrap_or("").trim_end();
        if label == "TIME OF FIRST OBS" {
            system = l.get(48..51).unwrap_or("").trim().to_string();
        }
        if label == "END OF HEADER" {
            body_from = Some(k + 1);
            break;
        }
    }
    let body_from = body_from.ok_or_else(|| {
        Error::input_at(
            Location::file(path),
            "no END OF HEADER record: not a complete RINEX header",
        )
    })?;
    if !matches!(system.as_str(), "" | "GPS" | "GAL") {
        return Err(Error::input(
            Location::file(path),
            "TIME OF FIRST OBS",
            format!("epochs on the {system} time system: only GPS (and Galileo's GPS-aligned GST) times are read; convert the file to GPS time"),
        ));
    }
    let mut events = Vec::new();
    let (mut epochs, mut flags) = (0usize, std::collections::BTreeMap::new());
    for (k, l) in text.lines().enumerate().skip(body_from) {
        let n = k + 1;
        let parsed = if version >= 3.0 { epoch3(l) } else { epoch2(l) };
        let Some(((y, mo, d, h, mi), sec, flag)) = parsed else {
            continue;
        };
        epochs += 1;
        *flags.entry(flag).or_insert(0usize) += 1;
        if flag != 5 {
            continue;
        }
        let sec_ns = parse_decimal_seconds_ns(sec)
            .filter(|s| (0..61_000_000_000).contains(s))
            .ok_or_else(|| err(path, n, "epoch", format!("'{sec}' is not seconds")))?;
        if h > 23 || mi > 59 {
            return Err(err(
                path,
                n,
                "epoch",
                format!("{h}:{mi} is not a time of day"),
            ));
        }
        let ns = (h as i64 * 3600 + mi as i64 * 60) * 1_000_000_000 + sec_ns;
        let time = GpsTime::from_calendar((y, mo, d), ns, CalendarScale::Gps)
            .map_err(|e| err(path, n, "epoch", e.to_string()))?;
        events.push(ExposureEvent {
            id: (events.len() + 1).to_string(),
            time: EventTime::Gps(time),
            line: n,
            camera_offset_ned_m: None,
        });
    }
    let notes = vec![format!(
        "RINEX {version:.2} observation file: {} event epochs (flag 5) of {epochs} epochs, on {} time; every event is kept (RTKLIB keeps at most one per observation interval)",
        events.len(),
        if system.is_empty() { "GPS" } else { system.as_str() }
    )];
    Ok((events, notes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epoch_lines_of_both_versions() {
        let ((y, mo, d, h, mi), s, f) = epoch2(" 05  4  2  0  3 44.0000000  5  0").unwrap();
        assert_eq!((y, mo, d, h, mi, s, f), (2005, 4, 2, 0, 3, "44.0000000", 5));
        assert!(
            epoch2("  55923622.160    24767686.375    43647388.2424   24767684.8224").is_none()
        );
        let ((y, _, _, h, _), s, f) = epoch3("> 2021  3 18 12 19  4.6232250  5  0").unwrap();
        assert_eq!((y, h, s, f), (2021, 12, "4.6232250", 5));
    }
}
