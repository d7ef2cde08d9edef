//! ArduPilot DataFlash logs in their text form (`.log`, as Mission Planner and pymavlink's
//! `mavlogdump.py` write them): the camera's `CAM` (or `TRIG`) messages as exposure events
//! (docs/FORMATS.md §2.10).
//!
//! Each line is `NAME, v1, v2, …`; `FMT, type, length, NAME, format, Col1,Col2,…` lines name
//! the columns of each message. `CAM`'s columns (ArduPilot `libraries/AP_Camera/
//! LogStructure.h`) are `TimeUS, I, Img, GPSTime, GPSWeek, Lat, Lng, Alt, RelAlt, GPSAlt, R,
//! P, Y`: `GPSTime` is GPS **milliseconds** of the week `GPSWeek`, the exposure's time tag on
//! GPS time. Without a `FMT` line for `CAM` that order is assumed (and said). `TRIG` (the
//! trigger pulse, logged when the camera's feedback pin is not used) has the same columns;
//! `CAM` is read where both are present. Ids are the image numbers `Img`; a message with
//! GPSWeek 0 (no GPS time yet) is dropped with a count. The binary `.bin` form is not read:
//! convert it with `mavlogdump.py --format text`.

use crate::error::{Error, Location, Result};
use crate::frames::GpsTime;
use crate::ingest::event::{EventTime, ExposureEvent};
use crate::io::text::data_lines;
use std::path::Path;

/// ArduPilot's CAM/TRIG column order where the log has no FMT line for them.
const DEFAULT_COLUMNS: [&str; 13] = [
    "TimeUS", "I", "Img", "GPSTime", "GPSWeek", "Lat", "Lng", "Alt", "RelAlt", "GPSAlt", "R", "P",
    "Y",
];

/// Whether a text is a DataFlash text log: its first data line is an `FMT,` line or a
/// message line of a known kind, and it holds `CAM,` or `TRIG,` messages.
pub fn is_dataflash_text(text: &str) -> bool {
    data_lines(text, None).next().is_some_and(|(_, l)| {
        l.starts_with("FMT,")
            || l.starts_with("FMT ,")
            || l.starts_with("CAM,")
            || l.starts_with("TRIG,")
    }) && (text.contains("\nCAM,") || text.contains("\nTRIG,") || text.starts_with("CAM,"))
}

fn fields(l: &str) -> Vec<&str> {
    l.split(',').map(str::trim).collect()
}

/// Reads a text DataFlash log's CAM (else TRIG) messages as events: (events, notes).
pub fn read_events(text: &str, path: &Path) -> Result<(Vec<ExposureEvent>, Vec<String>)> {
    let mut formats: std::collections::HashMap<String, Vec<String>> = Default::default();
    for (_, l) in data_lines(text, None) {
        let f = fields(l);
        if f.first() == Some(&"FMT") && f.len() > 5 {
            formats.insert(
                f[3].to_string(),
                f[5..].iter().map(|s| s.to_string()).collect(),
            );
        }
    }
    let kind = if text.lines().any(|l| l.starts_with("CAM,")) {
        "CAM"
    } else {
        "TRIG"
    };
    let mut notes = Vec::new();
    let columns: Vec<String> = match formats.get(kind) {
        Some(c) => c.clone(),
        None => {
            notes.push(format!(
                "no FMT line for {kind}: ArduPilot's column order assumed ({})",
                DEFAULT_COLUMNS.join(", ")
            ));
            DEFAULT_COLUMNS.iter().map(|s| s.to_string()).collect()
        }
    };
    let col = |name: &str| {
        columns.iter().position(|c| c == name).ok_or_else(|| {
            Error::input_at(
                Location::file(path),
                format!(
                    "the {kind} format names no '{name}' column (columns: {})",
                    columns.join(", ")
                ),
            )
        })
    };
    let (c_img, c_ms, c_week) = (col("Img")?, col("GPSTime")?, col("GPSWeek")?);
    let mut events = Vec::new();
    let mut no_time = 0usize;
    for (n, l) in data_lines(text, None) {
        let f = fields(l);
        if f.first() != Some(&kind) {
            continue;
        }
        // Values follow the message name: column k is field k + 1.
        let get = |k: usize, name: &str| -> Result<&str> {
            f.get(k + 1).copied().ok_or_else(|| {
                Error::input(
                    Location::line(path, n),
                    name,
                    format!(
                        "{} fields; the {kind} format has {}",
                        f.len() - 1,
                        columns.len()
                    ),
                )
            })
        };
        let int = |k: usize, name: &str| -> Result<i64> {
            let t = get(k, name)?;
            t.parse::<i64>().map_err(|_| {
                Error::input(
                    Location::line(path, n),
                    name,
                    format!("'{t}' is not an integer"),
                )
            })
        };
        let week = int(c_week, "GPSWeek")?;
        let ms = int(c_ms, "GPSTime")?;
        if week == 0 {
            no_time += 1;
            continue;
        }
        if !(0..604_800_000).contains(&ms) || !(0..=15_000).contains(&week) {
            return Err(Error::input(
                Location::line(path, n),
                "GPSTime",
                format!("week {week}, {ms} ms is not a GPS time"),
            ));
        }
        let time = GpsTime::from_week_sow(week, 0.0)
            .and_then(|t| t.plus_ns(ms * 1_000_000))
            .map_err(|e| Error::input(Location::line(path, n), "GPSTime", e.to_string()))?;
        events.push(ExposureEvent {
            id: get(c_img, "Img")?.to_string(),
            time: EventTime::Gps(time),
            line: n,
            camera_offset_ned_m: None,
        });
    }
    notes.insert(
        0,
        format!(
            "ArduPilot DataFlash text log: {} {kind} messages, GPSTime (ms of week) on GPS time; ids are the image numbers (Img)",
            events.len()
        ),
    );
    if no_time > 0 {
        notes.push(format!(
            "warning: {no_time} {kind} messages without GPS time (GPSWeek 0) dropped"
        ));
    }
    Ok((events, notes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cam_messages_by_their_fmt_columns_and_without_one() {
        let text = "FMT, 128, 89, FMT, BBnNZ, Type,Length,Name,Format,Columns\nFMT, 187, 55, CAM, QBHIHLLeeeccC, TimeUS,I,Img,GPSTime,GPSWeek,Lat,Lng,Alt,RelAlt,GPSAlt,R,P,Y\nCAM, 254102325, 0, 7, 318905400, 2200, -35.3632621, 149.1652374, 584.09, 0.01, 584.1, 0.0, 0.0, 90.0\nCAM, 255102325, 0, 8, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0\n";
        assert!(is_dataflash_text(text));
        let (e, notes) = read_events(text, Path::new("a.log")).unwrap();
        assert_eq!(e.len(), 1);
        assert_eq!(e[0].id, "7");
        assert_eq!(
            e[0].time,
            EventTime::Gps(GpsTime::from_week_sow(2200, 318_905.4).unwrap())
        );
        assert!(notes
            .iter()
            .any(|n| n.contains("1 CAM messages without GPS time")));
        let bare: String = text.lines().skip(2).map(|l| format!("{l}\n")).collect();
        let (e2, notes) = read_events(&bare, Path::new("a.log")).unwrap();
        assert_eq!(
            (e2[0].id.as_str(), e2[0].time),
            (e[0].id.as_str(), e[0].time)
        );
        assert!(notes.iter().any(|n| n.contains("column order assumed")));
        let e = read_events("CAM, 1, 0, 7, 31890x, 2200\n", Path::new("b.log"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("b.log, line 1") && e.contains("GPSTime"), "{e}");
    }
}
