//! NovAtel OEM ASCII logs as trajectories and as exposure events (docs/FORMATS.md §1.7).
//!
//! A log line is `#NAMEA,port,sequence,idle,time_status,week,seconds,rx_status,reserved,
//! version;body*crc` (long header) or `%NAMESA,week,seconds;body*crc` (short header), the
//! CRC being NovAtel's 32-bit CRC (reflected polynomial 0xEDB88320, initial value 0, no
//! final XOR) of the bytes between `#`/`%` and `*`, in 8 hex digits. A line whose CRC is
//! wrong is dropped and counted, as a receiver's decoder does; other logs (RANGEA, BESTVELA,
//! INSCONFIGA, …) and other text are skipped. Read:
//! - `INSPVAA` / `INSPVASA`: week, seconds, latitude, longitude, ellipsoidal height, north,
//!   east, up velocity, roll, pitch, azimuth, INS status;
//! - `INSPVAXA`: INS status, position type, latitude, longitude, height above MSL,
//!   undulation (h = height + undulation), velocities, roll, pitch, azimuth, their σ's;
//! - `BESTPOSA` / `BESTGNSSPOSA`: solution status, position type, latitude, longitude, height
//!   above MSL, undulation, datum, σ's — used only when the log has no INS record;
//! - events: `MARKTIMEA` / `MARKnTIMEA` (week, seconds, receiver clock offset: GPS time =
//!   seconds − offset), `MARKnPVAA` (week, seconds of the mark, PVA), `MARKPOSA` /
//!   `MARKnPOSA` (the header time is the mark's). One port and one of these kinds is used
//!   (MARK1 first; PVA, then TIME, then POS); the others are not used. A mark line with a
//!   wrong CRC is an error (dropping it would renumber the later events).
//!
//! Times are GPS week and seconds (GPS time, no leap seconds); a record whose header time
//! status is `UNKNOWN` has no valid time and is skipped. INS records without a solution
//! (`INS_INACTIVE`, `INS_ALIGNING`, `WAITING_…`, `DETERMINING_ORIENTATION`,
//! `INITIALIZING_BIASES`, `MOTION_DETECT`) are skipped and counted; `INS_HIGH_VARIANCE`
//! and `INS_ALIGNMENT_COMPLETE` (aligned, not yet converged) are kept with a warning. Angles:
//! NovAtel's azimuth, pitch and roll are the heading, pitch and roll of R_b'^l' (proved
//! in [`crate::io::nav::mcap::messages`]); velocities north/east/up → NED.

use crate::error::{Error, Location, Result};
use crate::frames::{Geodetic, GpsTime, HeadingPitchRoll};
use crate::io::text::data_lines;
use crate::trajectory::{Columns, SampleLocator, Trajectory};
use nalgebra::Vector3;
use std::collections::BTreeMap;
use std::path::Path;

/// NovAtel's 32-bit CRC of `bytes`: the reflected CRC-32 register run from 0 with no final
/// XOR — the standard CRC-32 (crc32fast, initial and final inversion) started from !0 and
/// inverted at the end.
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new_with_initial(!0);
    h.update(bytes);
    !h.finalize()
}

/// The log line inside a text line (after an optional `[COM1]` port prefix).
fn log_start(l: &str) -> Option<&str> {
    let l = l.trim();
    let l = match l.strip_prefix('[') {
        Some(rest) => rest.split_once(']')?.1,
        None => l,
    };
    let b = l.as_bytes();
    if b.len() < 4 || !(b[0] == b'#' || b[0] == b'%') {
        return None;
    }
    let name_end = l.find(',')?;
    let name = &l[1..name_end];
    (name.len() >= 2
        && name.ends_with('A')
        && name
            .bytes()
            .all(|c| c.is_ascii_uppercase() || c.is_ascii_digit())
        && l.contains(';'))
    .then_some(l)
}

/// Whether a text is NovAtel ASCII: one of its first 50 data lines is a log line.
pub fn is_novatel_ascii(text: &str) -> bool {
    data_lines(text, None)
        .take(50)
        .any(|(_, l)| log_start(l).is_some())
}

/// A log line split: name (without the trailing `A`), header fields, body fields.
struct Line<'a> {
    name: &'a str,
    short: bool,
    header: Vec<&'a str>,
    body: Vec<&'a str>,
}

/// Splits a log line; None when its CRC is missing or wrong.
fn split(l: &str) -> Option<Line<'_>> {
    let (data, crc) = l[1..].rsplit_once('*')?;
    let want = u32::from_str_radix(crc.trim(), 16).ok()?;
    if crc32(data.as_bytes()) != want {
        return None;
    }
    let (header, body) = data.split_once(';')?;
    let header: Vec<&str> = header.split(',').collect();
    let full = header[0];
    let short = l.starts_with('%');
    let name = full.strip_suffix('A')?;
    Some(Line {
        name: if short {
            name.strip_suffix('S').unwrap_or(name)
        } else {
            name
        },
        short,
        header,
        body: body.split(',').collect(),
    })
}

/// One INS or GNSS record.
#[derive(Clone, Debug, PartialEq)]
struct Record {
    line: usize,
    time: GpsTime,
    position: Geodetic,
    velocity_ned_mps: Option<Vector3<f64>>,
    hpr_deg: Option<[f64; 3]>,
    status: String,
}

fn err(path: &Path, line: usize, field: &str, m: impl Into<String>) -> Error {
    Error::input(Location::line(path, line), field, m.into())
}

/// Number parser of one line's fields.
struct Fields<'a> {
    f: &'a [&'a str],
    path: &'a Path,
    line: usize,
    log: &'a str,
}

impl<'a> Fields<'a> {
    fn of(f: &'a [&'a str], path: &'a Path, line: usize, log: &'a str) -> Self {
        Fields { f, path, line, log }
    }

    fn text(&self, k: usize, name: &str) -> Result<&str> {
        self.f.get(k).map(|s| s.trim()).ok_or_else(|| {
            err(
                self.path,
                self.line,
                name,
                format!(
                    "{} has {} fields, {name} is field {}",
                    self.log,
                    self.f.len(),
                    k + 1
                ),
            )
        })
    }

    fn num(&self, k: usize, name: &str) -> Result<f64> {
        let t = self.text(k, name)?;
        t.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| err(self.path, self.line, name, format!("'{t}' is not a number")))
    }

    fn time(&self, kw: usize, ks: usize) -> Result<GpsTime> {
        let (w, s) = (self.num(kw, "week")?, self.num(ks, "seconds")?);
        GpsTime::from_week_sow(w as i64, s)
            .map_err(|e| err(self.path, self.line, "time", e.to_string()))
    }

    fn position(&self, k: usize, undulation: Option<usize>) -> Result<Geodetic> {
        let h = self.num(k + 2, "height")?
            + undulation.map_or(Ok(0.0), |u| self.num(u, "undulation"))?;
        let p = Geodetic::from_deg(self.num(k, "latitude")?, self.num(k + 1, "longitude")?, h);
        p.check()
            .map_err(|m| err(self.path, self.line, "position", m))?;
        Ok(p)
    }

    /// Velocities n, e, u at k.. → NED; roll, pitch, azimuth at k+3.. → heading, pitch, roll.
    fn pva(&self, k: usize) -> Result<(Vector3<f64>, [f64; 3])> {
        let v = Vector3::new(
            self.num(k, "north velocity")?,
            self.num(k + 1, "east velocity")?,
            -self.num(k + 2, "up velocity")?,
        );
        let a = [
            self.num(k + 5, "azimuth")?,
            self.num(k + 4, "pitch")?,
            self.num(k + 3, "roll")?,
        ];
        Ok((v, a))
    }
}

/// INS status values without a solution.
const NO_SOLUTION: [&str; 9] = [
    "INS_INACTIVE",
    "INS_ALIGNING",
    "WAITING_INITIALPOS",
    "WAITING_AZIMUTH",
    "WAITING_ALIGNMENTORIENTATION",
    "DETERMINING_ORIENTATION",
    "INITIALIZING_BIASES",
    "MOTION_DETECT",
    "INS_SOLUTION_NOT_GOOD",
];

/// What a log held.
#[derive(Default)]
struct Parsed {
    /// Usable records per log kind (INSPVA, INSPVAX, BESTPOS, …).
    records: BTreeMap<String, Vec<Record>>,
    /// Skipped records per reason.
    skipped: BTreeMap<String, usize>,
    bad_crc: Vec<usize>,
    /// Logs seen, with their counts.
    seen: BTreeMap<String, usize>,
}

fn parse(text: &str, path: &Path) -> Result<Parsed> {
    let mut out = Parsed::default();
    for (n, l) in data_lines(text, None) {
        let Some(l) = log_start(l) else { continue };
        let Some(line) = split(l) else {
            out.bad_crc.push(n);
            continue;
        };
        *out.seen.entry(line.header[0].to_string()).or_insert(0) += 1;
        if !matches!(line.name, "INSPVA" | "INSPVAX" | "BESTPOS" | "BESTGNSSPOS") {
            continue;
        }
        let h = Fields::of(&line.header, path, n, line.header[0]);
        if !line.short && h.text(4, "time status")? == "UNKNOWN" {
            *out.skipped.entry("time status UNKNOWN".into()).or_insert(0) += 1;
            continue;
        }
        let f = Fields::of(&line.body, path, n, line.header[0]);
        let record = match line.name {
            "INSPVA" => {
                let (v, a) = f.pva(5)?;
                Record {
                    line: n,
                    time: f.time(0, 1)?,
                    position: f.position(2, None)?,
                    velocity_ned_mps: Some(v),
                    hpr_deg: Some(a),
                    status: f.text(11, "status")?.to_string(),
                }
            }
            "INSPVAX" => {
                let (v, a) = f.pva(6)?;
                Record {
                    line: n,
                    time: h.time(5, 6)?,
                    position: f.position(2, Some(5))?,
                    velocity_ned_mps: Some(v),
                    hpr_deg: Some(a),
                    status: f.text(0, "INS status")?.to_string(),
                }
            }
            _ => {
                let datum = f.text(6, "datum")?;
                if datum != "WGS84" {
                    return Err(err(
                        path,
                        n,
                        "datum",
                        format!("'{datum}': only WGS84 positions are read"),
                    ));
                }
                Record {
                    line: n,
                    time: h.time(5, 6)?,
                    position: f.position(2, Some(5))?,
                    velocity_ned_mps: None,
                    hpr_deg: None,
                    status: f.text(0, "solution status")?.to_string(),
                }
            }
        };
        let no_solution = if line.name.starts_with("INS") {
            NO_SOLUTION.contains(&record.status.as_str())
        } else {
            record.status != "SOL_COMPUTED"
        };
        if no_solution {
            *out.skipped
                .entry(format!("{} {}", line.name, record.status))
                .or_insert(0) += 1;
            continue;
        }
        out.records
            .entry(line.name.to_string())
            .or_default()
            .push(record);
    }
    Ok(out)
}

fn crc_note(bad: &[usize]) -> Option<String> {
    bad.first().map(|first| {
        format!(
            "warning: {} NovAtel log lines with a wrong or missing CRC dropped (first: line {first})",
            bad.len()
        )
    })
}

/// Reads a NovAtel ASCII log as a trajectory: the INS log kind with the most records
/// (INSPVA/INSPVAS or INSPVAX), else BESTPOS positions.
pub fn read_trajectory(path: &Path) -> Result<Trajectory> {
    let mapped = crate::io::text::MappedText::open(path)?;
    let parsed = parse(mapped.as_str(), path)?;
    let seen = || {
        parsed
            .seen
            .iter()
            .map(|(k, n)| format!("{k} ×{n}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    // Ties go to INSPVA(S), whose heights are ellipsoidal as given.
    let pick = ["INSPVAX", "INSPVA"]
        .into_iter()
        .filter_map(|k| parsed.records.get(k).map(|r| (k, r)))
        .max_by_key(|(_, r)| r.len())
        .or_else(|| {
            ["BESTPOS", "BESTGNSSPOS"]
                .into_iter()
                .find_map(|k| parsed.records.get(k).map(|r| (k, r)))
        });
    let Some((kind, records)) = pick else {
        return Err(Error::input_at(
            Location::file(path),
            format!(
                "no usable INSPVA(S)A, INSPVAXA or BESTPOSA record in the NovAtel log (logs: {}; skipped: {:?})",
                seen(),
                parsed.skipped
            ),
        ));
    };
    let mut records = records.clone();
    records.sort_by_key(|r| r.time);
    let before = records.len();
    records.dedup_by_key(|r| r.time);
    let mut notes = vec![format!(
        "NovAtel ASCII: {kind} records ({} used; logs: {}); GPS week/seconds; {}",
        records.len(),
        seen(),
        if kind.starts_with("INS") {
            "azimuth/pitch/roll = heading/pitch/roll"
        } else {
            "h = height above MSL + undulation"
        }
    )];
    if before > records.len() {
        notes.push(format!(
            "{} records repeating an epoch dropped",
            before - records.len()
        ));
    }
    for (why, n) in &parsed.skipped {
        notes.push(format!("{n} records skipped: {why}"));
    }
    notes.extend(crc_note(&parsed.bad_crc));
    let weak: usize = records
        .iter()
        .filter(|r| r.status == "INS_HIGH_VARIANCE" || r.status == "INS_ALIGNMENT_COMPLETE")
        .count();
    if weak > 0 {
        notes.push(format!("warning: {weak} records with INS status INS_HIGH_VARIANCE or INS_ALIGNMENT_COMPLETE (aligned, not converged)"));
    }
    let ins = kind.starts_with("INS");
    let columns = Columns {
        epochs: records.iter().map(|r| r.time).collect(),
        position: records.iter().map(|r| r.position).collect(),
        velocity_ned_mps: ins.then(|| {
            records
                .iter()
                .map(|r| r.velocity_ned_mps.unwrap_or_default())
                .collect()
        }),
        attitude: ins.then(|| {
            records
                .iter()
                .map(|r| HeadingPitchRoll::from_deg(r.hpr_deg.unwrap_or_default()))
                .collect()
        }),
        gyro_radps: None,
    };
    let lines = SampleLocator::Lines(records.iter().map(|r| r.line).collect());
    Trajectory::new(path, lines, columns, notes)
}

/// The mark port (1–4) and kind (`PVA`, `TIME`, `POS`) of a MARK log name.
fn mark_kind(name: &str) -> Option<(u8, &'static str)> {
    let rest = name.strip_prefix("MARK")?;
    let (port, kind) = match rest.as_bytes().first() {
        Some(d @ b'1'..=b'4') => (d - b'0', &rest[1..]),
        _ => (1, rest),
    };
    let kind = match kind {
        "PVA" => "PVA",
        "TIME" => "TIME",
        "POS" => "POS",
        _ => return None,
    };
    Some((port, kind))
}

/// Reads the mark events of a NovAtel ASCII log: one per line of the chosen port and kind
/// (MARK1 first; PVA, then TIME, then POS), id = ordinal. A mark line with a wrong CRC is an
/// error, not a dropped line: dropping it would renumber every later event.
pub fn read_events(text: &str, path: &Path) -> Result<Vec<crate::ingest::event::ExposureEvent>> {
    let mut found: BTreeMap<(u8, u8), Vec<(usize, GpsTime)>> = BTreeMap::new();
    for (n, l) in data_lines(text, None) {
        let Some(l) = log_start(l) else { continue };
        let name = l[1..].split(',').next().unwrap_or("");
        let Some(line) = split(l) else {
            if mark_kind(name.strip_suffix('A').unwrap_or(name)).is_some() {
                return Err(Error::input(
                    Location::line(path, n),
                    "crc",
                    format!("{name}: wrong or missing CRC; a dropped mark would renumber the events after it"),
                ));
            }
            continue;
        };
        let Some((port, kind)) = mark_kind(line.name) else {
            continue;
        };
        let h = Fields::of(&line.header, path, n, line.header[0]);
        let f = Fields::of(&line.body, path, n, line.header[0]);
        let (rank, time) = match kind {
            "PVA" => (0, f.time(0, 1)?),
            "TIME" => {
                let t = f.time(0, 1)?;
                let offset_s = f.num(2, "offset")?;
                let mark = t
                    .plus_seconds(-offset_s)
                    .map_err(|e| Error::input(Location::line(path, n), "offset", e.to_string()))?;
                (1, mark)
            }
            _ => (2, h.time(5, 6)?),
        };
        found.entry((port, rank)).or_default().push((n, time));
    }
    let Some(marks) = found.values().next() else {
        return Err(Error::input_at(
            Location::file(path),
            "no MARKTIMEA, MARKnPVAA or MARKnPOSA log in the NovAtel file",
        ));
    };
    Ok(marks
        .iter()
        .enumerate()
        .map(|(k, (n, t))| crate::ingest::event::ExposureEvent {
            id: (k + 1).to_string(),
            time: crate::ingest::event::EventTime::Gps(*t),
            line: *n,
            camera_offset_ned_m: None,
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_of_novatels_published_inspvaxa_example() {
        // OEM7 manual's INSPVAX example, as quoted by several drivers.
        let l = "#INSPVAXA,COM1,0,73.5,FINESTEERING,1695,309428.000,00000040,4e77,43562;INS_SOLUTION_GOOD,INS_PSRSP,51.11637873403,-114.03825114994,1063.6093,-16.9000,-0.0845,-0.0464,-0.0127,0.138023492,0.069459386,90.000923268,0.9428,0.6688,1.4746,0.0430,0.0518,0.0521,0.944295466,0.944567084,1.000131845,3,0*e877c178";
        assert!(split(l).is_some());
        assert!(split(&l.replace("1063.6093", "1063.6094")).is_none());
    }

    #[test]
    fn mark_names() {
        assert_eq!(mark_kind("MARKTIME"), Some((1, "TIME")));
        assert_eq!(mark_kind("MARK2PVA"), Some((2, "PVA")));
        assert_eq!(mark_kind("MARKPOS"), Some((1, "POS")));
        assert_eq!(mark_kind("MARK1PVA"), Some((1, "PVA")));
        assert_eq!(mark_kind("MARKER"), None);
    }
}
