//! Exposure events: which image was taken when (its *recorded* time tag).
//!
//! Formats (docs/FORMATS.md §2), detected from the content or given:
//! - **CSV** with a header: an id column (`image_id`, `event_id` or `id`) and a time column
//!   whose name says its scale — `t_gps_s`; `gps_week` + `gps_sow_s`; `gps_sow_s` alone
//!   (week resolved against the trajectory); `t_utc` (ISO-8601); `t_unix_s`; `t_unix_ns` —
//!   or a `time` column plus a `time_scale` column (gps | gps_sow | utc | unix_s | unix_ns,
//!   also spelt as the CLI does: gps-sow, unix-s, unix-ns).
//! - **POSPac** exports: the "POS Output Utility" event export (`…eventN.txt`, header
//!   ending with the `(time in Sec, distance in Meters, …)` line and one more line, then
//!   whitespace records with TIME = GPS seconds of week first; ids are the record
//!   numbers), and the POSPac EO text file (a `(position in Meters, …)` units line, then
//!   `ID #EVENT TIME(s) …` records).
//! - **Trigger logs**: iXblue InsSynchro (`yyyy/mm/dd<TAB>hh:mm:ss.ssss<TAB>counter`, UTC);
//!   logger `PHOTO unix_s lon lat alt heading pitch roll logger_s` lines (ids: line numbers,
//!   [`crate::io::nav::photo`]); or one time per line in a scale the caller gives.
//!
//! Every format can be named ([`EventFormat::NAMES`]: `auto`, `csv`, `pospac`,
//! `pospac-event`, `pospac-eo`, `inssynchro`, `photo`, `times`, `trigger`) or detected.
//!
//! Seconds of week without a week are resolved to the week that puts the event nearest
//! the trajectory ([`crate::frames::time::resolve_seconds_of_week`]).

pub mod dataflash;
pub mod exif;
pub mod framing;
pub mod rinex;
pub mod sbp;
pub mod ubx;

use crate::error::{Error, Location, Result};
use crate::frames::GpsTime;
use crate::ingest::event::{EventTime, ExposureEvent};
use crate::io::text::{data_lines, split_fields, Delimiter};
use std::path::Path;

/// Event file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventFormat {
    /// Detected from the content.
    Auto,
    /// CSV with an id column and a time column named by its scale.
    Csv,
    /// Either POSPac export (event export or EO file), detected.
    Pospac,
    /// POSPac "POS Output Utility" event export.
    PospacEvent,
    /// POSPac EO text file.
    PospacEo,
    /// iXblue InsSynchro export.
    InsSynchro,
    /// Logger PHOTO lines.
    Photo,
    /// One time per line, in the scale given.
    Times,
    /// Any trigger log (InsSynchro, PHOTO or one time per line), line by line.
    Trigger,
    /// RTKLIB / Emlid Studio `_events.pos` ([`crate::io::nav::rtklib`]).
    Rtklib,
    /// NovAtel ASCII mark logs ([`crate::io::nav::novatel`]).
    Novatel,
    /// DJI `*_Timestamp.MRK` ([`crate::io::nav::mrk`]).
    Mrk,
    /// Event epochs (flag 5) of a RINEX observation file ([`rinex`]).
    Rinex,
    /// ArduPilot DataFlash text log, CAM/TRIG messages ([`dataflash`]).
    Dataflash,
    /// A raw u-blox UBX log, TIM-TM2 time marks ([`ubx`]).
    Ubx,
    /// A Swift Navigation SBP log, MSG_EXT_EVENT ([`sbp`]).
    Sbp,
}

impl EventFormat {
    /// Every format with its name as the command line writes it.
    pub const NAMES: [(EventFormat, &'static str); 16] = [
        (EventFormat::Auto, "auto"),
        (EventFormat::Csv, "csv"),
        (EventFormat::Pospac, "pospac"),
        (EventFormat::PospacEvent, "pospac-event"),
        (EventFormat::PospacEo, "pospac-eo"),
        (EventFormat::InsSynchro, "inssynchro"),
        (EventFormat::Photo, "photo"),
        (EventFormat::Times, "times"),
        (EventFormat::Trigger, "trigger"),
        (EventFormat::Rtklib, "rtklib"),
        (EventFormat::Novatel, "novatel"),
        (EventFormat::Mrk, "mrk"),
        (EventFormat::Rinex, "rinex"),
        (EventFormat::Dataflash, "dataflash"),
        (EventFormat::Ubx, "ubx"),
        (EventFormat::Sbp, "sbp"),
    ];

    pub fn name(self) -> &'static str {
        Self::NAMES
            .iter()
            .find(|(f, _)| *f == self)
            .map_or("?", |(_, n)| n)
    }
}

/// Time scale of a plain trigger log (one time per line).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeScale {
    Gps,
    GpsSow,
    Utc,
    UnixS,
    UnixNs,
}

impl TimeScale {
    /// The scale named as the CLI (`gps-sow`), the column maps (`gps_sow`) or in short
    /// (`sow`) spell it: case, `-` and `_` do not matter.
    pub fn parse(text: &str) -> Option<TimeScale> {
        Some(
            match text.trim().to_ascii_lowercase().replace('-', "_").as_str() {
                "gps" | "gps_s" => TimeScale::Gps,
                "gps_sow" | "sow" => TimeScale::GpsSow,
                "utc" | "utc_iso" | "iso" => TimeScale::Utc,
                "unix" | "unix_s" => TimeScale::UnixS,
                "unix_ns" => TimeScale::UnixNs,
                _ => return None,
            },
        )
    }
}

fn parse_time(
    text: &str,
    scale: TimeScale,
    week: Option<i64>,
) -> std::result::Result<EventTime, String> {
    let num = || {
        text.trim()
            .parse::<f64>()
            .map_err(|_| format!("'{text}' is not a number"))
    };
    Ok(match scale {
        TimeScale::Gps => {
            EventTime::Gps(GpsTime::parse_gps_seconds(text).map_err(|e| e.to_string())?)
        }
        TimeScale::GpsSow => match week {
            Some(w) => {
                EventTime::Gps(GpsTime::from_week_sow(w, num()?).map_err(|e| e.to_string())?)
            }
            None => {
                let v = num()?;
                if !(0.0..604_800.0).contains(&v) {
                    return Err(format!("seconds of week {v} outside [0, 604800)"));
                }
                EventTime::SecondsOfWeek(v)
            }
        },
        TimeScale::Utc => EventTime::Gps(GpsTime::parse_utc_iso(text).map_err(|e| e.to_string())?),
        TimeScale::UnixS => {
            EventTime::Gps(GpsTime::parse_unix_seconds(text).map_err(|e| e.to_string())?)
        }
        TimeScale::UnixNs => {
            let v: i64 = text
                .trim()
                .parse()
                .map_err(|_| format!("'{text}' is not an integer"))?;
            EventTime::Gps(GpsTime::from_unix_ns(v).map_err(|e| e.to_string())?)
        }
    })
}

fn read_csv(text: &str, path: &Path) -> Result<Vec<ExposureEvent>> {
    let mut lines = data_lines(text, Some("#"));
    let (hl, header_line) = lines
        .next()
        .ok_or_else(|| Error::input_at(Location::file(path), "empty events file"))?;
    let d = Delimiter::detect(header_line);
    let header: Vec<String> = split_fields(header_line, d)
        .iter()
        .map(|s| s.to_ascii_lowercase())
        .collect();
    let find = |names: &[&str]| {
        names
            .iter()
            .find_map(|n| header.iter().position(|h| h == n))
    };
    let id_col = find(&["image_id", "event_id", "id"]).ok_or_else(|| {
        Error::input_at(
            Location::line(path, hl),
            format!(
                "no id column (image_id, event_id or id) in header: {}",
                header.join(", ")
            ),
        )
    })?;
    let week_col = find(&["gps_week"]);
    enum TimeCol {
        Fixed(usize, TimeScale),
        WithScale(usize, usize),
    }
    let time_col = if let Some(i) = find(&["t_gps_s", "gps_s"]) {
        TimeCol::Fixed(i, TimeScale::Gps)
    } else if let Some(i) = find(&["gps_sow_s", "t_gps_sow_s", "sow_s"]) {
        TimeCol::Fixed(i, TimeScale::GpsSow)
    } else if let Some(i) = find(&["t_utc", "utc", "time_utc"]) {
        TimeCol::Fixed(i, TimeScale::Utc)
    } else if let Some(i) = find(&["t_unix_s", "unix_s"]) {
        TimeCol::Fixed(i, TimeScale::UnixS)
    } else if let Some(i) = find(&["t_unix_ns", "unix_ns"]) {
        TimeCol::Fixed(i, TimeScale::UnixNs)
    } else if let (Some(t), Some(s)) = (find(&["time", "t"]), find(&["time_scale"])) {
        TimeCol::WithScale(t, s)
    } else {
        return Err(Error::input_at(
            Location::line(path, hl),
            "no time column whose name gives its scale (t_gps_s, gps_sow_s [+ gps_week], t_utc, t_unix_s, t_unix_ns) and no time + time_scale columns",
        ));
    };
    let mut out = Vec::new();
    for (n, line) in lines {
        let f = split_fields(line, d);
        let get = |i: usize, name: &str| {
            f.get(i)
                .copied()
                .filter(|s| !s.is_empty())
                .ok_or_else(|| Error::input(Location::line(path, n), name, "missing value"))
        };
        let id = get(id_col, &header[id_col])?.to_string();
        let week = match week_col {
            Some(w) => Some(get(w, "gps_week")?.parse::<i64>().map_err(|_| {
                Error::input(Location::line(path, n), "gps_week", "not an integer")
            })?),
            None => None,
        };
        let (ti, scale) = match time_col {
            TimeCol::Fixed(i, s) => (i, s),
            TimeCol::WithScale(t, s) => {
                let text = get(s, "time_scale")?;
                let scale = TimeScale::parse(text).ok_or_else(|| {
                    Error::input(
                        Location::line(path, n),
                        "time_scale",
                        format!("unknown time scale '{text}' (gps, gps_sow, utc, unix_s, unix_ns)"),
                    )
                })?;
                (t, scale)
            }
        };
        let time = parse_time(get(ti, &header[ti])?, scale, week)
            .map_err(|m| Error::input(Location::line(path, n), header[ti].as_str(), m))?;
        out.push(ExposureEvent {
            id,
            time,
            line: n,
            camera_offset_ned_m: None,
        });
    }
    Ok(out)
}

const POSPAC_EVENT_HEADER: &str = "(time in Sec, distance in Meters";
const POSPAC_EO_UNITS: &str = "(position in Meters";

/// The file's lines with their numbers, CR stripped.
fn numbered(text: &str) -> Vec<(usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .collect()
}

/// POSPac event export: one more header line after the units line, then records with TIME
/// (seconds of week) first; ids are the record numbers.
fn read_pospac_event(text: &str, path: &Path) -> Result<Vec<ExposureEvent>> {
    let lines = numbered(text);
    let k = lines
        .iter()
        .position(|(_, l)| l.trim_start().starts_with(POSPAC_EVENT_HEADER))
        .ok_or_else(|| {
            Error::input_at(
                Location::file(path),
                "not a POSPac event export: no '(time in Sec, distance in Meters, …' header line",
            )
        })?;
    let mut out = Vec::new();
    for &(n, l) in lines.iter().skip(k + 2) {
        let Some(first) = l.split_whitespace().next() else {
            continue;
        };
        let t = parse_time(first, TimeScale::GpsSow, None)
            .map_err(|m| Error::input(Location::line(path, n), "TIME", m))?;
        out.push(ExposureEvent {
            id: (out.len() + 1).to_string(),
            time: t,
            line: n,
            camera_offset_ned_m: None,
        });
    }
    Ok(out)
}

/// POSPac EO text file: `ID #EVENT TIME(s) E N H OMEGA PHI KAPPA [LAT LON]` after the units
/// line; the ID (image name) is the event id.
fn read_pospac_eo(text: &str, path: &Path) -> Result<Vec<ExposureEvent>> {
    let lines = numbered(text);
    let k = lines
        .iter()
        .position(|(_, l)| l.trim_start().starts_with(POSPAC_EO_UNITS))
        .ok_or_else(|| {
            Error::input_at(
                Location::file(path),
                "not a POSPac EO file: no '(position in Meters, …' units line",
            )
        })?;
    let mut out = Vec::new();
    for &(n, l) in lines.iter().skip(k + 1) {
        let f: Vec<&str> = l.split_whitespace().collect();
        if f.is_empty() || f[0].starts_with('#') {
            continue;
        }
        if f.len() < 9 {
            return Err(Error::input_at(
                Location::line(path, n),
                format!("POSPac EO record has {} fields, expected ID #EVENT TIME E N H OMEGA PHI KAPPA [LAT LON]", f.len()),
            ));
        }
        // Skip a column-title line.
        if f[2].parse::<f64>().is_err() && out.is_empty() {
            continue;
        }
        let t = parse_time(f[2], TimeScale::GpsSow, None)
            .map_err(|m| Error::input(Location::line(path, n), "TIME", m))?;
        out.push(ExposureEvent {
            id: f[0].to_string(),
            time: t,
            line: n,
            camera_offset_ned_m: None,
        });
    }
    Ok(out)
}

fn read_pospac(text: &str, path: &Path) -> Result<Vec<ExposureEvent>> {
    if text.contains(POSPAC_EVENT_HEADER) {
        read_pospac_event(text, path)
    } else if text.contains(POSPAC_EO_UNITS) {
        read_pospac_eo(text, path)
    } else {
        Err(Error::input_at(
            Location::file(path),
            "not a POSPac event or EO export: no '(time in Sec, …' header line and no '(position in Meters, …' units line",
        ))
    }
}

/// An iXblue InsSynchro line: UTC date, time of day, counter (the id).
fn inssynchro_line(f: &[&str], loc: Location, n: usize) -> Result<Option<ExposureEvent>> {
    if !(f.len() >= 3 && f[0].contains('/') && f[1].contains(':')) {
        return Ok(None);
    }
    let t = GpsTime::parse_utc_iso(&format!("{} {}", f[0], f[1]))
        .map_err(|e| Error::input(loc, "time", e.to_string()))?;
    Ok(Some(ExposureEvent {
        id: f[2].to_string(),
        time: EventTime::Gps(t),
        line: n,
        camera_offset_ned_m: None,
    }))
}

/// An iXblue InsSynchro export.
fn read_inssynchro(text: &str, path: &Path) -> Result<Vec<ExposureEvent>> {
    let mut out = Vec::new();
    for (n, line) in data_lines(text, Some("#")) {
        let f: Vec<&str> = line.split_whitespace().collect();
        let ev = inssynchro_line(&f, Location::line(path, n), n)?.ok_or_else(|| {
            Error::input_at(
                Location::line(path, n),
                "not an InsSynchro line ('yyyy/mm/dd hh:mm:ss.ssss counter')",
            )
        })?;
        out.push(ev);
    }
    Ok(out)
}

/// Logger PHOTO lines; the id of an event is its line number. Returns the notes of the
/// lines skipped (clock not set, no fix).
fn read_photo(
    text: &str,
    path: &Path,
    min_time: Option<GpsTime>,
) -> Result<(Vec<ExposureEvent>, Vec<String>)> {
    let log = crate::io::nav::photo::parse(path, text, min_time)?;
    let notes = log
        .notes()
        .into_iter()
        .map(|n| format!("events: {n}"))
        .collect();
    let events = log
        .lines
        .into_iter()
        .map(|p| ExposureEvent {
            id: p.line.to_string(),
            time: EventTime::Gps(p.epoch),
            line: p.line,
            camera_offset_ned_m: None,
        })
        .collect();
    Ok((events, notes))
}

/// One time per line in the given scale; ids are the 1-based event numbers.
fn read_times(text: &str, path: &Path, scale: Option<TimeScale>) -> Result<Vec<ExposureEvent>> {
    let mut out = Vec::new();
    for (n, line) in data_lines(text, Some("#")) {
        let loc = || Location::line(path, n);
        let scale = scale.ok_or_else(|| {
            Error::input_at(loc(), "a plain trigger log (one time per line) needs its time scale (--events-time-scale)")
        })?;
        let t = parse_time(line.trim(), scale, None).map_err(|m| Error::input(loc(), "time", m))?;
        out.push(ExposureEvent {
            id: (out.len() + 1).to_string(),
            time: t,
            line: n,
            camera_offset_ned_m: None,
        });
    }
    Ok(out)
}

/// A trigger log detected from its lines: InsSynchro, PHOTO lines, or one time per line.
fn read_trigger(
    text: &str,
    path: &Path,
    scale: Option<TimeScale>,
    min_time: Option<GpsTime>,
) -> Result<(Vec<ExposureEvent>, Vec<String>)> {
    match trigger_kind(text) {
        EventFormat::Photo => read_photo(text, path, min_time),
        EventFormat::InsSynchro => Ok((read_inssynchro(text, path)?, Vec::new())),
        EventFormat::Times => Ok((read_times(text, path, scale)?, Vec::new())),
        _ => match data_lines(text, Some("#")).next() {
            Some((n, _)) => Err(Error::input_at(
                Location::line(path, n),
                format!(
                    "unrecognised trigger line (expected 'yyyy/mm/dd hh:mm:ss.s counter', 'PHOTO unix_s …' or one time); event formats: {}",
                    EventFormat::NAMES.map(|(_, n)| n).join(", ")
                ),
            )),
            None => Ok((Vec::new(), Vec::new())),
        },
    }
}

/// Which trigger log a text is: PHOTO lines, InsSynchro (`date time counter`), one time
/// per line ([`EventFormat::Times`]), or none of them ([`EventFormat::Trigger`]).
fn trigger_kind(text: &str) -> EventFormat {
    if crate::io::nav::photo::is_photo_log(text) {
        return EventFormat::Photo;
    }
    let first = data_lines(text, Some("#")).next();
    match first.map(|(_, l)| l.split_whitespace().collect::<Vec<_>>()) {
        Some(f) if f.len() >= 3 && f[0].contains('/') && f[1].contains(':') => {
            EventFormat::InsSynchro
        }
        Some(f) if f.len() == 1 => EventFormat::Times,
        _ => EventFormat::Trigger,
    }
}

/// The events format of a file from its content (without reading it all): a folder is
/// [`EventFormat::Auto`] (images), a text that is no specific events format is
/// [`EventFormat::Trigger`].
pub fn detect_file(path: &Path) -> Result<EventFormat> {
    if path.is_dir() {
        return Ok(EventFormat::Auto);
    }
    if let Some(f) = binary_kind(path) {
        return Ok(f);
    }
    let mapped = crate::io::text::MappedText::open(path)?;
    let text = mapped.as_str();
    Ok(match detect(text) {
        EventFormat::Trigger => trigger_kind(text),
        f => f,
    })
}

/// The binary receiver log a file's first 4 KiB show: UBX ([`ubx::is_ubx`]) or SBP
/// ([`sbp::is_sbp`]).
fn binary_kind(path: &Path) -> Option<EventFormat> {
    let mut head = Vec::with_capacity(4096);
    std::fs::File::open(path)
        .and_then(|f| std::io::Read::read_to_end(&mut std::io::Read::take(f, 4096), &mut head))
        .ok()?;
    if ubx::is_ubx(&head) {
        Some(EventFormat::Ubx)
    } else if sbp::is_sbp(&head) {
        Some(EventFormat::Sbp)
    } else {
        None
    }
}

/// The format of an events text, from its content.
fn detect(text: &str) -> EventFormat {
    if text.contains(POSPAC_EVENT_HEADER) {
        return EventFormat::PospacEvent;
    }
    if text.contains(POSPAC_EO_UNITS) {
        return EventFormat::PospacEo;
    }
    if crate::io::nav::rtklib::is_rtklib_pos(text) {
        return EventFormat::Rtklib;
    }
    if crate::io::nav::novatel::is_novatel_ascii(text) {
        return EventFormat::Novatel;
    }
    if crate::io::nav::mrk::is_mrk(text) {
        return EventFormat::Mrk;
    }
    if rinex::is_rinex_obs(text) {
        return EventFormat::Rinex;
    }
    if dataflash::is_dataflash_text(text) {
        return EventFormat::Dataflash;
    }
    let first = data_lines(text, Some("#"))
        .next()
        .map(|(_, l)| l.to_ascii_lowercase());
    match first {
        Some(l)
            if ["image_id", "event_id", "id"]
                .iter()
                .any(|k| split_fields(&l, Delimiter::detect(&l)).contains(k)) =>
        {
            EventFormat::Csv
        }
        _ => EventFormat::Trigger,
    }
}

/// Reads an events file; checks that ids are unique and that there is at least one event.
pub fn read_events(
    path: &Path,
    format: EventFormat,
    scale: Option<TimeScale>,
) -> Result<Vec<ExposureEvent>> {
    read_events_noted(path, format, scale).map(|(e, _)| e)
}

/// [`read_events`] with the notes of the reading (EXIF folders, DJI MRK).
pub fn read_events_noted(
    path: &Path,
    format: EventFormat,
    scale: Option<TimeScale>,
) -> Result<(Vec<ExposureEvent>, Vec<String>)> {
    read_events_since(path, format, scale, None)
}

/// [`read_events_noted`] without the events before `min_time` (`--min-time`: a logger's
/// lines before its clock was set or before its first fix). PHOTO lines before it are
/// dropped before their fields are checked; in other formats, events whose GPS time is
/// earlier are dropped after reading, with a note.
pub fn read_events_since(
    path: &Path,
    format: EventFormat,
    scale: Option<TimeScale>,
    min_time: Option<GpsTime>,
) -> Result<(Vec<ExposureEvent>, Vec<String>)> {
    if path.is_dir() {
        return read_folder(path, scale, &exif::ExifOptions::default());
    }
    let binary = match format {
        EventFormat::Ubx | EventFormat::Sbp => Some(format),
        EventFormat::Auto => binary_kind(path),
        _ => None,
    };
    if let Some(kind) = binary {
        let (mut events, mut notes) = if kind == EventFormat::Ubx {
            ubx::read_events(path)?
        } else {
            sbp::read_events(path)?
        };
        drop_before(&mut events, &mut notes, min_time);
        if events.is_empty() {
            return Err(Error::input_at(
                Location::file(path),
                "no exposure events in the file (no event mark with a valid time)",
            ));
        }
        return Ok((events, notes));
    }
    let mapped = crate::io::text::MappedText::open(path)?;
    let text = mapped.as_str();
    let format = match format {
        EventFormat::Auto => detect(text),
        f => f,
    };
    let mut notes = Vec::new();
    let events = match format {
        EventFormat::Mrk => {
            let (e, n) = crate::io::nav::mrk::read_events(text, path)?;
            notes = n;
            e
        }
        EventFormat::Rinex => {
            let (e, n) = rinex::read_events(text, path)?;
            notes = n;
            e
        }
        EventFormat::Dataflash => {
            let (e, n) = dataflash::read_events(text, path)?;
            notes = n;
            e
        }
        // Read as bytes above.
        EventFormat::Ubx | EventFormat::Sbp => {
            return Err(Error::input_at(
                Location::file(path),
                "internal: a binary receiver log reached the text readers",
            ))
        }
        EventFormat::Auto | EventFormat::Csv => read_csv(text, path)?,
        EventFormat::Pospac => read_pospac(text, path)?,
        EventFormat::PospacEvent => read_pospac_event(text, path)?,
        EventFormat::PospacEo => read_pospac_eo(text, path)?,
        EventFormat::InsSynchro => read_inssynchro(text, path)?,
        EventFormat::Photo | EventFormat::Trigger => {
            let (e, n) = if format == EventFormat::Photo {
                read_photo(text, path, min_time)?
            } else {
                read_trigger(text, path, scale, min_time)?
            };
            notes = n;
            e
        }
        EventFormat::Times => read_times(text, path, scale)?,
        EventFormat::Rtklib => crate::io::nav::rtklib::read_events(text, path)?,
        EventFormat::Novatel => crate::io::nav::novatel::read_events(text, path)?,
    };
    let mut events = events;
    drop_before(&mut events, &mut notes, min_time);
    if events.is_empty() {
        return Err(Error::input_at(
            Location::file(path),
            "no exposure events in the file",
        ));
    }
    let mut seen = std::collections::HashMap::new();
    for e in &events {
        if let Some(first) = seen.insert(e.id.as_str(), e.line) {
            return Err(Error::input(
                Location::line(path, e.line),
                "id",
                format!("duplicate event id '{}' (first on line {first})", e.id),
            ));
        }
    }
    Ok((events, notes))
}

/// Drops the events timed before `min_time` (`--min-time`), with a note.
fn drop_before(
    events: &mut Vec<ExposureEvent>,
    notes: &mut Vec<String>,
    min_time: Option<GpsTime>,
) {
    let Some(m) = min_time else { return };
    let before = events.len();
    events.retain(|e| !matches!(e.time, EventTime::Gps(t) if t < m));
    if events.len() < before {
        notes.push(format!(
            "events: {} before --min-time {} dropped",
            before - events.len(),
            m.describe()
        ));
    }
}

/// A folder of images: named by their time (EuRoC, every stem a number), else timed by
/// their EXIF tags ([`exif`]). Returns the events and notes.
pub fn read_folder(
    dir: &Path,
    scale: Option<TimeScale>,
    exif_options: &exif::ExifOptions,
) -> Result<(Vec<ExposureEvent>, Vec<String>)> {
    let named_by_time = {
        let files = exif::image_files(dir)?;
        !files.is_empty()
            && files.iter().all(|(n, _)| {
                Path::new(n)
                    .file_stem()
                    .and_then(|s| s.to_str())
                    .is_some_and(|s| {
                        !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit() || b == b'.')
                    })
            })
    };
    if named_by_time && !exif::folder_has_exif_times(dir) {
        return read_named_folder(dir, scale).map(|e| (e, Vec::new()));
    }
    let mut opts = *exif_options;
    match scale {
        None | Some(TimeScale::Utc) => opts.scale = exif::ClockScale::Utc,
        Some(TimeScale::Gps) => opts.scale = exif::ClockScale::Gps,
        Some(other) => {
            return Err(Error::Config(format!(
                "--events-time-scale {other:?} does not apply to EXIF image times: the camera clock is utc (the default) or gps"
            )))
        }
    }
    exif::read_folder(dir, &opts)
}

/// A folder of images named by their time (EuRoC `cam0/data/<ns>.png`): one event per file,
/// its id the file name, its time the stem in `scale` (EuRoC: unix-ns).
fn read_named_folder(dir: &Path, scale: Option<TimeScale>) -> Result<Vec<ExposureEvent>> {
    let scale = scale.ok_or_else(|| {
        Error::input_at(
            Location::file(dir),
            "a folder of images named by their time needs --events-time-scale (EuRoC: unix-ns)",
        )
    })?;
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_file())
        .filter_map(|e| e.file_name().to_str().map(str::to_string))
        .filter(|n| !n.starts_with('.'))
        .collect();
    names.sort();
    let mut out = Vec::with_capacity(names.len());
    for (k, name) in names.iter().enumerate() {
        let stem = Path::new(name)
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or(name);
        let loc = Location::file(dir.join(name));
        if stem.is_empty() || !stem.bytes().all(|b| b.is_ascii_digit() || b == b'.') {
            return Err(Error::input(
                loc,
                "file name",
                format!("'{name}' is not named by its time (EuRoC: <ns>.png)"),
            ));
        }
        let time = parse_time(stem, scale, None).map_err(|m| Error::input(loc, "file name", m))?;
        out.push(ExposureEvent {
            id: name.clone(),
            time,
            line: k + 1,
            camera_offset_ned_m: None,
        });
    }
    Ok(out)
}

/// Gives events the image names of a names file (`--image-names`, or the `images.txt` an
/// iXblue logger writes beside its InsSynchro export): lines `ID NAME` (the event id, e.g.
/// InsSynchro's counter, and the image's name; CSV or whitespace, a header naming `id` /
/// `counter` / `event` and `name` / `image` / `file` columns allowed), or one `NAME` per line in
/// event order (then the counts must agree). Returns a note; events the file does not name
/// keep their ids (counted in the note).
pub fn name_events(events: &mut [ExposureEvent], path: &Path) -> Result<String> {
    let text = crate::io::text::read_to_string(path)?;
    let lines: Vec<(usize, &str)> = data_lines(&text, Some("#")).collect();
    let Some(&(_, first)) = lines.first() else {
        return Err(Error::input_at(
            Location::file(path),
            "no image names in the file",
        ));
    };
    let delim = Delimiter::detect(first);
    let head: Vec<String> = split_fields(first, delim)
        .iter()
        .map(|h| h.to_ascii_lowercase())
        .collect();
    let id_col = head.iter().position(|h| {
        ["id", "event_id", "counter", "event", "count", "number"].contains(&h.as_str())
    });
    let name_col = head.iter().position(|h| {
        [
            "name",
            "image",
            "image_name",
            "file",
            "filename",
            "image_id",
        ]
        .contains(&h.as_str())
    });
    let (body, cols) = match (id_col, name_col) {
        (Some(i), Some(n)) => (&lines[1..], Some((i, n))),
        _ if head.len() >= 2 => (&lines[..], Some((0, 1))),
        _ => (&lines[..], None),
    };
    let mut names: Vec<(Option<String>, String, usize)> = Vec::with_capacity(body.len());
    for &(n, l) in body {
        let f = split_fields(l, delim);
        let at = Location::line(path, n);
        match cols {
            Some((i, k)) => {
                let (Some(id), Some(name)) = (f.get(i), f.get(k)) else {
                    return Err(Error::input(at, "name", "expected 'ID NAME'"));
                };
                names.push((Some(id.to_string()), name.to_string(), n));
            }
            None => names.push((None, l.trim().to_string(), n)),
        }
    }
    let mut seen = std::collections::HashMap::new();
    for (_, name, n) in &names {
        if let Some(first) = seen.insert(name.clone(), *n) {
            return Err(Error::input(
                Location::line(path, *n),
                "name",
                format!("image '{name}' named twice (first on line {first})"),
            ));
        }
    }
    if cols.is_none() {
        if names.len() != events.len() {
            return Err(Error::input_at(
                Location::file(path),
                format!(
                    "{} names for {} events: a list of names must name every event in order (or give 'ID NAME' lines)",
                    names.len(),
                    events.len()
                ),
            ));
        }
        for (e, (_, name, _)) in events.iter_mut().zip(names) {
            e.id = name;
        }
        return Ok(format!(
            "{}: {} events named in order",
            path.display(),
            events.len()
        ));
    }
    let by_id: std::collections::HashMap<&str, &str> = names
        .iter()
        .filter_map(|(id, name, _)| id.as_deref().map(|i| (i, name.as_str())))
        .collect();
    let mut named = 0;
    for e in events.iter_mut() {
        if let Some(name) = by_id.get(e.id.as_str()) {
            e.id = name.to_string();
            named += 1;
        }
    }
    Ok(format!(
        "{}: {named} of {} events named by their id ({} keep their ids)",
        path.display(),
        events.len(),
        events.len() - named
    ))
}

/// The names file beside an iXblue InsSynchro export (`images.txt` in its folder), if the
/// events file is one and the names file exists.
pub fn names_beside_inssynchro(events: &Path) -> Option<std::path::PathBuf> {
    let names = events.with_file_name("images.txt");
    if !events.is_file() || !names.is_file() || names == events {
        return None;
    }
    let text = crate::io::text::read_to_string(events).ok()?;
    let (_, first) = data_lines(&text, Some("#")).next()?;
    let f: Vec<&str> = first.split_whitespace().collect();
    (f.len() >= 3 && f[0].contains('/') && f[1].contains(':')).then_some(names)
}

/// Where exposure events come from.
#[derive(Clone, Debug, PartialEq)]
pub enum EventsInput {
    /// An events file in one of the formats above.
    File {
        format: EventFormat,
        /// Time scale of a plain trigger log, of time-named images or of a camera clock.
        scale: Option<TimeScale>,
        /// How a folder of images' EXIF times are read.
        exif: exif::ExifOptions,
    },
    /// A topic of an MCAP log (TimeReference, or the stamps of any header-carrying message).
    McapTopic {
        topic: String,
        stamp: crate::io::nav::mcap::Stamp,
        strict: bool,
    },
}

impl Default for EventsInput {
    fn default() -> Self {
        EventsInput::File {
            format: EventFormat::Auto,
            scale: None,
            exif: exif::ExifOptions::default(),
        }
    }
}

/// Reads the exposure events of `path` as `input` says (file formats, a folder of images or
/// an MCAP topic), with the notes of the reading.
pub fn read_exposure_events(
    path: &Path,
    input: &EventsInput,
) -> Result<(Vec<ExposureEvent>, Vec<String>)> {
    read_exposure_events_since(path, input, None)
}

/// [`read_exposure_events`] without an events file's events before `min_time`
/// ([`read_events_since`]).
pub fn read_exposure_events_since(
    path: &Path,
    input: &EventsInput,
    min_time: Option<GpsTime>,
) -> Result<(Vec<ExposureEvent>, Vec<String>)> {
    match input {
        EventsInput::File {
            scale, exif: opts, ..
        } if path.is_dir() => read_folder(path, *scale, opts),
        EventsInput::File { format, scale, .. } => {
            read_events_since(path, *format, *scale, min_time)
        }
        EventsInput::McapTopic {
            topic,
            stamp,
            strict,
        } => crate::io::nav::mcap::read_events(path, topic, *stamp, *strict)
            .map(|(e, _)| (e, Vec::new())),
    }
}
