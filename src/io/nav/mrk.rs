//! DJI `*_Timestamp.MRK` files (P4 RTK, M300/M350 + P1, Mavic 3E/3M, Matrice 4): one line
//! per photo, as exposure events and as a low-rate trajectory (docs/FORMATS.md §2.8).
//!
//! A line is `idx  TOW  [week]  n,N  e,E  v,V  lat,Lat  lon,Lon  h,Ellh  σn, σe, σv  flag,Q`,
//! tab-separated and padded with spaces:
//! - `idx` the photo index (`DJI_0001.JPG` is photo 1), `TOW` GPS seconds of week on GPST (the
//!   time scale tools and DJI's own processing use), `[week]` the GPS week in brackets;
//! - `N`, `E`, `V`: the antenna phase centre → camera (CMOS) offset in **mm**, north, east and
//!   **down** positive, already rotated by the gimbal's attitude into the local frame;
//! - `Lat`, `Lon`, `Ellh`: the camera position DJI computed (offset applied), degrees and
//!   ellipsoidal metres; then σ north, east, vertical (m), untagged;
//! - `Q`: 0 no fix, 16 single, 32–49 float, 50 fixed.
//!
//! Values are found by their suffix tags, not their position: the manuals number `Lon`
//! before `Lat`, real files write `Lat` first. Placeholder rows of a clock never set
//! (negative TOW or week, e.g. `-259200.000000 [-522]` = the Unix epoch) are dropped with a
//! count; the other photos keep their indices.

use crate::error::{Error, Location, Result};
use crate::frames::{Geodetic, GpsTime};
use crate::io::text::data_lines;
use crate::trajectory::{Columns, SampleLocator, Trajectory};
use std::path::Path;

/// One photo of a MRK file.
#[derive(Clone, Debug, PartialEq)]
pub struct MrkRow {
    pub line: usize,
    pub index: u64,
    pub time: GpsTime,
    /// Antenna → camera offset, north, east, down (m).
    pub offset_ned_m: [f64; 3],
    /// The camera position DJI computed.
    pub position: Geodetic,
    /// σ north, east, vertical (m), where the line has them.
    pub sigma_neu_m: Option<[f64; 3]>,
    /// The RTK status flag (0, 16, 32–49, 50).
    pub flag: u8,
}

/// What a MRK file held.
#[derive(Clone, Debug, Default)]
pub struct MrkFile {
    pub rows: Vec<MrkRow>,
    /// Placeholder rows of an unset clock, dropped: (line, photo index).
    pub placeholders: Vec<(usize, u64)>,
}

/// The image name of photo `index` as DJI names it.
pub fn image_name(index: u64) -> String {
    format!("DJI_{index:04}.JPG")
}

/// The RTKLIB quality code (1 fix, 2 float, 5 single) of a DJI RTK flag; None for no fix.
pub fn quality_of_flag(flag: u8) -> Option<u8> {
    match flag {
        50 => Some(1),
        32..=49 => Some(2),
        16 => Some(5),
        _ => None,
    }
}

/// Whether a text is a MRK file: its first data line has a bracketed week and the `,Lat`
/// and `,Q` tags.
pub fn is_mrk(text: &str) -> bool {
    data_lines(text, None)
        .next()
        .is_some_and(|(_, l)| l.contains('[') && l.contains(",Lat") && l.contains(",Q"))
}

/// The tagged values and the untagged numbers of a line after its week: each number takes
/// the tag that follows its comma (`-474,N`); numbers whose comma is followed by another
/// number (the σ's) are untagged.
fn tagged(rest: &str) -> (Vec<(String, String)>, Vec<String>) {
    let pieces: Vec<&str> = rest.split(',').collect();
    let (mut tags, mut plain) = (Vec::new(), Vec::new());
    for (k, piece) in pieces.iter().enumerate() {
        let mut words: Vec<&str> = piece.split_whitespace().collect();
        // A piece's first word is the tag of the previous piece's last number.
        if k > 0
            && words
                .first()
                .is_some_and(|w| w.starts_with(|c: char| c.is_ascii_alphabetic()))
        {
            words.remove(0);
        }
        let next_tag = pieces
            .get(k + 1)
            .and_then(|p| p.split_whitespace().next())
            .filter(|w| w.starts_with(|c: char| c.is_ascii_alphabetic()));
        let n = words.len();
        for (i, w) in words.iter().enumerate() {
            match next_tag {
                Some(t) if i + 1 == n => tags.push((t.to_string(), w.to_string())),
                _ => plain.push(w.to_string()),
            }
        }
    }
    (tags, plain)
}

fn err(path: &Path, line: usize, field: &str, m: impl Into<String>) -> Error {
    Error::input(Location::line(path, line), field, m.into())
}

/// Parses a MRK file.
pub fn parse(text: &str, path: &Path) -> Result<MrkFile> {
    let mut out = MrkFile::default();
    for (n, l) in data_lines(text, None) {
        let (head, rest) = l
            .split_once(']')
            .ok_or_else(|| err(path, n, "week", "no bracketed GPS week ('[2282]')"))?;
        let (head, week_text) = head
            .rsplit_once('[')
            .ok_or_else(|| err(path, n, "week", "no bracketed GPS week ('[2282]')"))?;
        let f: Vec<&str> = head.split_whitespace().collect();
        if f.len() != 2 {
            return Err(err(
                path,
                n,
                "index",
                format!("'{}' is not 'index TOW'", head.trim()),
            ));
        }
        let index: u64 = f[0]
            .parse()
            .map_err(|_| err(path, n, "index", format!("'{}' is not a photo index", f[0])))?;
        let tow: f64 = f[1]
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| err(path, n, "TOW", format!("'{}' is not a number", f[1])))?;
        let week: i64 = week_text
            .trim()
            .parse()
            .map_err(|_| err(path, n, "week", format!("'{week_text}' is not a GPS week")))?;
        if tow < 0.0 || week < 0 {
            out.placeholders.push((n, index));
            continue;
        }
        if tow >= 604_800.0 {
            return Err(err(
                path,
                n,
                "TOW",
                format!("{tow} s is not a time of week"),
            ));
        }
        let time =
            GpsTime::from_week_sow(week, tow).map_err(|e| err(path, n, "TOW", e.to_string()))?;
        let (tags, plain) = tagged(rest);
        let get = |tag: &str| -> Result<f64> {
            let (_, v) = tags
                .iter()
                .find(|(t, _)| t == tag)
                .ok_or_else(|| err(path, n, tag, format!("no ',{tag}' value on the line")))?;
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| err(path, n, tag, format!("'{v}' is not a number")))
        };
        let offset_ned_m = [get("N")? / 1e3, get("E")? / 1e3, get("V")? / 1e3];
        let position = Geodetic::from_deg(get("Lat")?, get("Lon")?, get("Ellh")?);
        position.check().map_err(|m| err(path, n, "Lat", m))?;
        let q = get("Q")?;
        if !(0.0..=255.0).contains(&q) || q.fract() != 0.0 {
            return Err(err(path, n, "Q", format!("{q} is not an RTK flag")));
        }
        let sigma_neu_m = match plain.as_slice() {
            [a, b, c] => {
                let v: Vec<f64> = [a, b, c]
                    .iter()
                    .map(|s| s.parse::<f64>().ok().filter(|x| x.is_finite()))
                    .collect::<Option<_>>()
                    .ok_or_else(|| err(path, n, "sigma", format!("'{a}, {b}, {c}' are not σ's")))?;
                Some([v[0], v[1], v[2]])
            }
            [] => None,
            other => {
                return Err(err(
                    path,
                    n,
                    "sigma",
                    format!(
                        "{} untagged values; a MRK line has three σ's (N, E, V)",
                        other.len()
                    ),
                ))
            }
        };
        out.rows.push(MrkRow {
            line: n,
            index,
            time,
            offset_ned_m,
            position,
            sigma_neu_m,
            flag: q as u8,
        });
    }
    Ok(out)
}

/// Counts of the RTK flags, as text: `fixed (50) 120, float (34) 3`.
fn flag_counts(rows: &[MrkRow]) -> String {
    let mut counts = std::collections::BTreeMap::new();
    for r in rows {
        *counts.entry(r.flag).or_insert(0usize) += 1;
    }
    counts
        .iter()
        .rev()
        .map(|(f, n)| {
            let name = match quality_of_flag(*f) {
                Some(1) => "fixed",
                Some(2) => "float",
                Some(5) => "single",
                _ => "no fix",
            };
            format!("{name} ({f}) {n}")
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The notes of a file's reading.
fn notes(path: &Path, file: &MrkFile) -> Vec<String> {
    let mut v = vec![format!(
        "DJI Timestamp.MRK {}: {} photos, TOW on GPST; RTK flags: {}",
        path.display(),
        file.rows.len(),
        flag_counts(&file.rows)
    )];
    if !file.placeholders.is_empty() {
        v.push(format!(
            "warning: {} placeholder rows of an unset clock (negative TOW or week) dropped: photos {}; the other photos keep their indices",
            file.placeholders.len(),
            file.placeholders
                .iter()
                .take(10)
                .map(|(_, i)| i.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    v
}

/// A MRK file as exposure events: id the photo's DJI name, time the TOW, and the antenna →
/// camera offset of each photo. Returns the events and notes.
pub fn read_events(
    text: &str,
    path: &Path,
) -> Result<(Vec<crate::ingest::event::ExposureEvent>, Vec<String>)> {
    let file = parse(text, path)?;
    let mut notes = notes(path, &file);
    notes.push("each photo's MRK offset (N, E, V mm; V down) moves the interpolated antenna position to the camera before anything else".into());
    let events = file
        .rows
        .iter()
        .map(|r| crate::ingest::event::ExposureEvent {
            id: image_name(r.index),
            time: crate::ingest::event::EventTime::Gps(r.time),
            line: r.line,
            camera_offset_ned_m: Some(r.offset_ned_m),
        })
        .collect();
    Ok((events, notes))
}

/// A MRK file as a low-rate trajectory of camera positions (DJI's, offset applied), keeping
/// the photos whose RTK flag maps to a kept quality (`--keep-q fix,float`: flags 50 and
/// 32–49; all when empty).
pub fn read_trajectory(path: &Path, keep_q: &[u8]) -> Result<Trajectory> {
    let mapped = crate::io::text::MappedText::open(path)?;
    let file = parse(mapped.as_str(), path)?;
    let total = file.rows.len();
    let rows: Vec<&MrkRow> = file
        .rows
        .iter()
        .filter(|r| {
            keep_q.is_empty() || quality_of_flag(r.flag).is_some_and(|q| keep_q.contains(&q))
        })
        .collect();
    if rows.is_empty() {
        return Err(Error::input_at(
            Location::file(path),
            format!(
                "no photo of the kept RTK qualities ({})",
                flag_counts(&file.rows)
            ),
        ));
    }
    let mut notes = notes(path, &file);
    notes.push(
        "positions are the camera's as DJI computed them (the MRK offset applied); no attitude"
            .into(),
    );
    if rows.len() < total {
        notes.push(format!(
            "{} photos of other RTK flags dropped",
            total - rows.len()
        ));
    }
    let columns = Columns {
        epochs: rows.iter().map(|r| r.time).collect(),
        position: rows.iter().map(|r| r.position).collect(),
        velocity_ned_mps: None,
        attitude: None,
        gyro_radps: None,
    };
    let lines = SampleLocator::Lines(rows.iter().map(|r| r.line).collect());
    Trajectory::new(path, lines, columns, notes)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// PropellerAero/propeller-ppk-spec's README sample line (a real P4 RTK file).
    const SAMPLE: &str = "1\t500270.541875\t[2282]\t  -474,N\t   301,E\t   275,V\t39.89927023,Lat\t-82.92870067,Lon\t319.265,Ellh\t1.982041, 1.388574, 3.559854\t16,Q";

    #[test]
    fn the_sample_line_parses_by_its_tags() {
        let f = parse(SAMPLE, Path::new("a.MRK")).unwrap();
        let r = &f.rows[0];
        assert_eq!(r.index, 1);
        assert_eq!(
            r.time,
            GpsTime::from_week_sow(2282, 500_270.541875).unwrap()
        );
        assert_eq!(r.offset_ned_m, [-0.474, 0.301, 0.275]);
        assert!((r.position.lat_rad.to_degrees() - 39.89927023).abs() < 1e-12);
        assert!((r.position.lon_rad.to_degrees() + 82.92870067).abs() < 1e-12);
        assert_eq!(r.position.h_m, 319.265);
        assert_eq!(r.sigma_neu_m, Some([1.982041, 1.388574, 3.559854]));
        assert_eq!(r.flag, 16);
        assert!(is_mrk(SAMPLE));
        // Lon before Lat (as the manuals number them) reads the same.
        let swapped = SAMPLE.replace(
            "39.89927023,Lat\t-82.92870067,Lon",
            "-82.92870067,Lon\t39.89927023,Lat",
        );
        assert_eq!(parse(&swapped, Path::new("a.MRK")).unwrap().rows, f.rows);
    }

    #[test]
    fn placeholders_are_dropped_and_missing_tags_named() {
        let text = format!(
            "1\t-259200.000000\t[-522]\t0,N\t0,E\t0,V\t0.0,Lat\t0.0,Lon\t0.0,Ellh\t0.0, 0.0, 0.0\t0,Q\n{}",
            SAMPLE.replacen("1\t", "2\t", 1)
        );
        let f = parse(&text, Path::new("a.MRK")).unwrap();
        assert_eq!(f.placeholders, vec![(1, 1)]);
        assert_eq!(f.rows[0].index, 2);
        let e = parse(
            &SAMPLE.replace("319.265,Ellh", "319.265"),
            Path::new("b.MRK"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("b.MRK, line 1") && e.contains("Ellh"), "{e}");
        assert_eq!(quality_of_flag(50), Some(1));
        assert_eq!(quality_of_flag(34), Some(2));
        assert_eq!(quality_of_flag(0), None);
    }
}
