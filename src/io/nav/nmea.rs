//! NMEA 0183 logs as trajectories (docs/FORMATS.md §1.5).
//!
//! Sentences `$ttSSS,f1,f2,…*hh` (talker `tt` ignored: GP, GN, GL, …; the checksum, the XOR
//! of the bytes between `$` and `*`, is checked when present and a sentence that fails it
//! is dropped, as a receiver does, and counted in a warning note with its first line). Read:
//! - `GGA` time of day, latitude, longitude, fix quality (0 = no fix: skipped), altitude
//!   above the geoid and the geoid separation N: ellipsoidal h = altitude + N;
//! - `RMC` time of day, status (V = void: skipped), latitude, longitude, date (ddmmyy);
//! - `ZDA` time of day and date (dd, mm, yyyy);
//! - `PASHR` time of day, true heading, roll, pitch (deg);
//! - `PTNTHPR` heading, pitch, roll (deg; Honeywell/True North, no time of its own: it
//!   belongs to the epoch of the last timed sentence before it);
//! - `VTG`, `HDT`: recognised but not used (speed and course carry no vertical velocity,
//!   a heading alone is no attitude); said in the notes.
//!
//! Epochs are the distinct times of day, in UTC, on the date of the first `RMC`/`ZDA`
//! (midnight crossings advance the date), converted to GPS time with the leap-second
//! table. An epoch's position comes from its `GGA` (else its `RMC`, which has no height:
//! a log without any height is refused, never given a guessed one). Attitude angles are
//! heading clockwise from true north, pitch nose up, roll right wing down — the INS
//! convention of docs/CONVENTIONS.md.

use crate::error::{Error, Location, Result};
use crate::frames::time::CalendarScale;
use crate::frames::{Geodetic, GpsTime, HeadingPitchRoll};
use crate::io::text::data_lines;
use crate::trajectory::{Columns, SampleLocator, Trajectory};
use std::path::Path;

/// Whether a text looks like NMEA: its first data line is a `$` sentence with a talker
/// and type of five letters.
pub fn is_nmea(text: &str) -> bool {
    data_lines(text, None).next().is_some_and(|(_, l)| {
        let l = l.trim();
        l.len() > 6
            && l.as_bytes()[0] == b'$'
            && l.as_bytes()[1..6].iter().all(u8::is_ascii_alphanumeric)
    })
}

/// One epoch of the log.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NmeaEpoch {
    /// First line that gave this epoch.
    pub line: usize,
    /// Days after the log's first date, and the time of that UTC day (ns).
    pub day: i64,
    pub ns_of_day: i64,
    pub lat_deg: Option<f64>,
    pub lon_deg: Option<f64>,
    pub h_m: Option<f64>,
    /// Heading, pitch, roll (deg).
    pub hpr_deg: Option<[f64; 3]>,
}

/// What a log held.
#[derive(Clone, Debug, Default)]
pub struct NmeaLog {
    /// The first date (year, month, day) of an RMC or ZDA sentence.
    pub date: Option<(i64, u32, u32)>,
    pub epochs: Vec<NmeaEpoch>,
    /// Sentence types seen (e.g. `GGA`, `PTNTHPR`) with their counts.
    pub seen: std::collections::BTreeMap<String, usize>,
    pub notes: Vec<String>,
}

fn err(path: &Path, line: usize, field: &str, m: impl Into<String>) -> Error {
    Error::input(Location::line(path, line), field, m.into())
}

/// The sentence's address and fields; None when its checksum is wrong (a receiver drops
/// such a sentence; the reader counts them in a note).
fn fields(l: &str) -> Option<(&str, Vec<&str>)> {
    let body = &l[1..];
    let (data, sum) = match body.rsplit_once('*') {
        Some((d, s)) => (d, Some(s.trim())),
        None => (body, None),
    };
    if let Some(s) = sum {
        let want = u8::from_str_radix(s, 16).ok()?;
        if data.bytes().fold(0u8, |a, b| a ^ b) != want {
            return None;
        }
    }
    let mut f = data.split(',');
    let addr = f.next().unwrap_or("");
    Some((addr, f.collect()))
}

fn num(path: &Path, line: usize, name: &str, t: &str) -> Result<f64> {
    t.trim()
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| err(path, line, name, format!("'{t}' is not a number")))
}

/// hhmmss.sss → nanoseconds of the day, exactly.
fn time_of_day(path: &Path, line: usize, t: &str) -> Result<i64> {
    let t = t.trim();
    crate::frames::time::parse_time_of_day_ns(t)
        .filter(|_| !t.contains(':'))
        .ok_or_else(|| err(path, line, "time", format!("'{t}' is not hhmmss[.sss]")))
}

/// An NMEA date: RMC's `ddmmyy` (years 80–99 are 1980–1999, 00–79 are 2000–2079: the GPS
/// era) or ZDA's day, month and year fields.
fn nmea_date(d: &str, m: &str, y: &str) -> Option<(i64, u32, u32)> {
    let year: i64 = match y.len() {
        2 => y
            .parse::<i64>()
            .ok()
            .map(|v| if v >= 80 { 1900 + v } else { 2000 + v })?,
        4 => y.parse().ok()?,
        _ => return None,
    };
    crate::frames::time::parse_date(&format!("{year}-{m}-{d}"), '-')
}

/// ddmm.mmmm + hemisphere → signed degrees.
fn angle(
    path: &Path,
    line: usize,
    name: &str,
    t: &str,
    hemi: &str,
    deg_digits: usize,
) -> Result<f64> {
    let t = t.trim();
    let bad = || {
        err(
            path,
            line,
            name,
            format!("'{t}' is not {}mm.mmm", "d".repeat(deg_digits)),
        )
    };
    if t.len() < deg_digits + 2 {
        return Err(bad());
    }
    // Split by bytes only where that is a character boundary (the field may hold any text).
    let (Some(d), Some(m)) = (t.get(..deg_digits), t.get(deg_digits..)) else {
        return Err(bad());
    };
    let d: f64 = d.parse().map_err(|_| bad())?;
    let m: f64 = m.parse().map_err(|_| bad())?;
    if m >= 60.0 {
        return Err(bad());
    }
    let v = d + m / 60.0;
    match hemi.trim() {
        "N" | "E" => Ok(v),
        "S" | "W" => Ok(-v),
        h => Err(err(
            path,
            line,
            name,
            format!("hemisphere '{h}' is not N/S/E/W"),
        )),
    }
}

fn field<'a>(f: &[&'a str], k: usize, path: &Path, line: usize, what: &str) -> Result<&'a str> {
    f.get(k).copied().ok_or_else(|| {
        err(
            path,
            line,
            what,
            format!("missing (the sentence has {} fields)", f.len()),
        )
    })
}

/// Latitude and longitude from fields k … k + 3 (ddmm.mmmm, N/S, dddmm.mmmm, E/W).
fn lat_lon(f: &[&str], k: usize, path: &Path, line: usize) -> Result<(f64, f64)> {
    let g = |i: usize, what: &str| field(f, i, path, line, what);
    Ok((
        angle(
            path,
            line,
            "latitude",
            g(k, "latitude")?,
            g(k + 1, "N/S")?,
            2,
        )?,
        angle(
            path,
            line,
            "longitude",
            g(k + 2, "longitude")?,
            g(k + 3, "E/W")?,
            3,
        )?,
    ))
}

/// What the log's reading left out, for the notes.
fn closing_notes(log: &mut NmeaLog, bad_sum: &[usize], untimed_dropped: usize) {
    if let Some(first) = bad_sum.first() {
        log.notes.push(format!(
            "warning: {} sentence(s) with a wrong checksum dropped (the first at line {first})",
            bad_sum.len()
        ));
    }
    if untimed_dropped > 0 {
        log.notes.push(format!(
            "{untimed_dropped} PTNTHPR attitude(s) before the first timed sentence dropped (no epoch)"
        ));
    }
    for unused in ["VTG", "HDT"] {
        if let Some(n) = log.seen.get(unused) {
            log.notes.push(format!(
                "{n} {unused} sentence(s) not used ({})",
                if unused == "VTG" {
                    "speed and course carry no vertical velocity: velocities come from the positions"
                } else {
                    "a heading alone is no attitude"
                }
            ));
        }
    }
}

/// Parses the sentences of a log (named `path` in messages).
pub fn parse(text: &str, path: &Path) -> Result<NmeaLog> {
    let mut log = NmeaLog::default();
    let mut current: Option<usize> = None;
    let mut untimed_dropped = 0usize;
    let mut bad_sum: Vec<usize> = Vec::new();
    let (mut day, mut last_ns) = (0i64, None::<i64>);
    for (line, l) in data_lines(text, None) {
        let l = l.trim();
        if !l.starts_with('$') {
            continue;
        }
        let Some((addr, f)) = fields(l) else {
            bad_sum.push(line);
            continue;
        };
        let kind = if addr.starts_with('P') {
            addr
        } else {
            addr.get(2..).unwrap_or("")
        };
        *log.seen.entry(kind.to_string()).or_default() += 1;
        let g = |k: usize, what: &str| field(&f, k, path, line, what);
        let mut at = |ns: i64, log: &mut NmeaLog| -> usize {
            // A time of day half a day before the last one: the log ran past midnight.
            if let Some(p) = last_ns {
                if ns + 43_200_000_000_000 < p {
                    day += 1;
                }
            }
            last_ns = Some(ns);
            match log
                .epochs
                .iter()
                .rposition(|e| e.day == day && e.ns_of_day == ns)
            {
                Some(i) => i,
                None => {
                    log.epochs.push(NmeaEpoch {
                        line,
                        day,
                        ns_of_day: ns,
                        ..Default::default()
                    });
                    log.epochs.len() - 1
                }
            }
        };
        match kind {
            "GGA" => {
                if g(5, "fix quality")?.trim() == "0" || g(1, "latitude")?.trim().is_empty() {
                    continue;
                }
                let i = at(time_of_day(path, line, g(0, "time")?)?, &mut log);
                let (lat, lon) = lat_lon(&f, 1, path, line)?;
                let e = &mut log.epochs[i];
                (e.lat_deg, e.lon_deg) = (Some(lat), Some(lon));
                let alt = num(path, line, "altitude", g(8, "altitude")?)?;
                let sep = match g(10, "geoid separation")?.trim() {
                    "" => 0.0,
                    s => num(path, line, "geoid separation", s)?,
                };
                e.h_m = Some(alt + sep);
                current = Some(i);
            }
            "RMC" => {
                if g(1, "status")?.trim() != "A" {
                    continue;
                }
                let date = g(8, "date")?.trim();
                if log.date.is_none() {
                    let parts = (date.get(0..2), date.get(2..4), date.get(4..));
                    let parsed = match parts {
                        (Some(d), Some(m), Some(y)) if date.len() == 6 => nmea_date(d, m, y),
                        _ => None,
                    };
                    log.date = Some(parsed.ok_or_else(|| {
                        err(path, line, "date", format!("'{date}' is not ddmmyy"))
                    })?);
                }
                let i = at(time_of_day(path, line, g(0, "time")?)?, &mut log);
                let (lat, lon) = lat_lon(&f, 2, path, line)?;
                let e = &mut log.epochs[i];
                if e.lat_deg.is_none() {
                    (e.lat_deg, e.lon_deg) = (Some(lat), Some(lon));
                }
                current = Some(i);
            }
            "ZDA" => {
                let (d, m, y) = (
                    g(1, "day")?.trim(),
                    g(2, "month")?.trim(),
                    g(3, "year")?.trim(),
                );
                if log.date.is_none() {
                    log.date =
                        Some(nmea_date(d, m, y).filter(|_| y.len() == 4).ok_or_else(|| {
                            err(
                                path,
                                line,
                                "date",
                                format!("'{d},{m},{y}' is not dd,mm,yyyy"),
                            )
                        })?);
                }
                current = Some(at(time_of_day(path, line, g(0, "time")?)?, &mut log));
            }
            "PASHR" => {
                let i = at(time_of_day(path, line, g(0, "time")?)?, &mut log);
                log.epochs[i].hpr_deg = Some([
                    num(path, line, "heading", g(1, "heading")?)?,
                    num(path, line, "pitch", g(4, "pitch")?)?,
                    num(path, line, "roll", g(3, "roll")?)?,
                ]);
                current = Some(i);
            }
            "PTNTHPR" => {
                let hpr = [
                    num(path, line, "heading", g(0, "heading")?)?,
                    num(path, line, "pitch", g(2, "pitch")?)?,
                    num(path, line, "roll", g(4, "roll")?)?,
                ];
                match current {
                    Some(i) => log.epochs[i].hpr_deg = Some(hpr),
                    None => untimed_dropped += 1,
                }
            }
            _ => {}
        }
    }
    closing_notes(&mut log, &bad_sum, untimed_dropped);
    Ok(log)
}

/// Reads an NMEA log as a trajectory: positions (and attitude where every epoch has one).
pub fn read_trajectory(path: &Path) -> Result<Trajectory> {
    let mapped = crate::io::text::MappedText::open(path)?;
    let log = parse(mapped.as_str(), path)?;
    let seen = || {
        log.seen
            .iter()
            .map(|(k, n)| format!("{k} ×{n}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let date = log.date.ok_or_else(|| {
        Error::input_at(
            Location::file(path),
            format!("NMEA times of day without a date: the log needs an RMC or ZDA sentence (sentences: {})", seen()),
        )
    })?;
    let epochs: Vec<&NmeaEpoch> = log.epochs.iter().filter(|e| e.lat_deg.is_some()).collect();
    if epochs.is_empty() {
        return Err(Error::input_at(
            Location::file(path),
            format!(
                "no position in the NMEA log (GGA or RMC with a fix; sentences: {})",
                seen()
            ),
        ));
    }
    if let Some(e) = epochs.iter().find(|e| e.h_m.is_none()) {
        return Err(err(
            path,
            e.line,
            "height",
            format!("no height for this epoch: RMC carries none and there is no GGA at its time (sentences: {}); a height is never guessed", seen()),
        ));
    }
    let to_gps = |e: &NmeaEpoch| -> Result<GpsTime> {
        let ns = e.day * 86_400_000_000_000 + e.ns_of_day;
        GpsTime::from_calendar(date, ns, CalendarScale::Utc { offset_s: 0 })
            .map_err(|x| err(path, e.line, "time", x.to_string()))
    };
    let mut times = Vec::with_capacity(epochs.len());
    for e in &epochs {
        times.push(to_gps(e)?);
    }
    let all_attitude = epochs.iter().all(|e| e.hpr_deg.is_some());
    let mut notes = vec!["NMEA: UTC times of day on the log's date, converted to GPS time with the leap-second table; h = GGA altitude + geoid separation".to_string()];
    notes.extend(log.notes.iter().cloned());
    if !all_attitude && epochs.iter().any(|e| e.hpr_deg.is_some()) {
        notes.push("attitude sentences do not cover every epoch: attitude not used".into());
    }
    let columns = Columns {
        epochs: times,
        position: epochs
            .iter()
            .map(|e| {
                Geodetic::from_deg(
                    e.lat_deg.unwrap_or(0.0),
                    e.lon_deg.unwrap_or(0.0),
                    e.h_m.unwrap_or(0.0),
                )
            })
            .collect(),
        velocity_ned_mps: None,
        attitude: all_attitude.then(|| {
            epochs
                .iter()
                .map(|e| HeadingPitchRoll::from_deg(e.hpr_deg.unwrap_or_default()))
                .collect()
        }),
        gyro_radps: None,
    };
    let lines = SampleLocator::Lines(epochs.iter().map(|e| e.line).collect());
    Trajectory::new(path, lines, columns, notes)
}
