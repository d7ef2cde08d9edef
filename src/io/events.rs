//! Exposure events: which image was taken when (its *recorded* time tag).
//!
//! Formats (docs/FORMATS.md §2), detected from the content or given:
//! - **CSV** with a header: an id column (`image_id`, `event_id` or `id`) and a time column
//!   whose name says its scale — `t_gps_s`; `gps_week` + `gps_sow_s`; `gps_sow_s` alone
//!   (week resolved against the trajectory); `t_utc` (ISO-8601); `t_unix_s`; `t_unix_ns` —
//!   or a `time` column plus a `time_scale` column (gps | gps_sow | utc | unix_s | unix_ns).
//! - **POSPac** exports: the "POS Output Utility" event export (`…eventN.txt`, header
//!   ending with the `(time in Sec, distance in Meters, …)` line and one more line, then
//!   whitespace records with TIME = GPS seconds of week first; ids are the record
//!   numbers), and the POSPac EO text file (a `(position in Meters, …)` units line, then
//!   `ID #EVENT TIME(s) …` records).
//! - **Trigger logs**: iXblue InsSynchro (`yyyy/mm/dd<TAB>hh:mm:ss.ssss<TAB>counter`, UTC);
//!   logger `PHOTO unix_s lon lat alt heading pitch roll logger_s` lines; or one time per
//!   line in a scale the caller gives.
//!
//! Seconds of week without a week are resolved to the week that puts the event nearest
//! the trajectory ([`crate::frames::time::resolve_seconds_of_week`]).

use super::text::{data_lines, split_fields, Delimiter};
use crate::error::{Error, Location, Result};
use crate::frames::time::resolve_seconds_of_week;
use crate::frames::GpsTime;
use std::path::Path;

/// An event's time as the file gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EventTime {
    Gps(GpsTime),
    /// GPS seconds of week, week unknown.
    SecondsOfWeek(f64),
}

/// One exposure event.
#[derive(Clone, Debug, PartialEq)]
pub struct ExposureEvent {
    pub id: String,
    pub time: EventTime,
    /// 1-based line in the events file.
    pub line: usize,
}

impl ExposureEvent {
    /// The event's GPS epoch, resolving seconds of week against a reference epoch.
    pub fn epoch(
        &self,
        reference: GpsTime,
    ) -> std::result::Result<GpsTime, crate::frames::time::TimeError> {
        match self.time {
            EventTime::Gps(t) => Ok(t),
            EventTime::SecondsOfWeek(sow) => resolve_seconds_of_week(sow, reference),
        }
    }
}

/// Event file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventFormat {
    Auto,
    Csv,
    Pospac,
    Trigger,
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
    fn parse(text: &str) -> Option<TimeScale> {
        Some(match text.trim().to_ascii_lowercase().as_str() {
            "gps" | "gps_s" => TimeScale::Gps,
            "gps_sow" | "sow" => TimeScale::GpsSow,
            "utc" | "utc_iso" | "iso" => TimeScale::Utc,
            "unix" | "unix_s" => TimeScale::UnixS,
            "unix_ns" => TimeScale::UnixNs,
            _ => return None,
        })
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
        out.push(ExposureEvent { id, time, line: n });
    }
    Ok(out)
}

const POSPAC_EVENT_HEADER: &str = "(time in Sec, distance in Meters";
const POSPAC_EO_UNITS: &str = "(position in Meters";

fn read_pospac(text: &str, path: &Path) -> Result<Vec<ExposureEvent>> {
    let lines: Vec<(usize, &str)> = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .collect();
    if let Some(k) = lines
        .iter()
        .position(|(_, l)| l.trim_start().starts_with(POSPAC_EVENT_HEADER))
    {
        // Event export: one more header line, then records with TIME (SOW) first.
        let mut out = Vec::new();
        for &(n, l) in lines.iter().skip(k + 2) {
            if l.trim().is_empty() {
                continue;
            }
            let f: Vec<&str> = l.split_whitespace().collect();
            let t = parse_time(f[0], TimeScale::GpsSow, None)
                .map_err(|m| Error::input(Location::line(path, n), "TIME", m))?;
            out.push(ExposureEvent {
                id: (out.len() + 1).to_string(),
                time: t,
                line: n,
            });
        }
        return Ok(out);
    }
    if let Some(k) = lines
        .iter()
        .position(|(_, l)| l.trim_start().starts_with(POSPAC_EO_UNITS))
    {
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
            });
        }
        return Ok(out);
    }
    Err(Error::input_at(
        Location::file(path),
        "not a POSPac event or EO export: no '(time in Sec, …' header line and no '(position in Meters, …' units line",
    ))
}

fn read_trigger(text: &str, path: &Path, scale: Option<TimeScale>) -> Result<Vec<ExposureEvent>> {
    let mut out = Vec::new();
    for (n, line) in data_lines(text, Some("#")) {
        let f: Vec<&str> = line.split_whitespace().collect();
        let loc = || Location::line(path, n);
        let ev = if f.len() >= 3 && f[0].contains('/') && f[1].contains(':') {
            // iXblue InsSynchro: date, time of day (UTC), counter.
            let t = GpsTime::parse_utc_iso(&format!("{} {}", f[0], f[1]))
                .map_err(|e| Error::input(loc(), "time", e.to_string()))?;
            ExposureEvent {
                id: f[2].to_string(),
                time: EventTime::Gps(t),
                line: n,
            }
        } else if f.first() == Some(&"PHOTO") {
            let v = f
                .get(1)
                .ok_or_else(|| Error::input(loc(), "unix_s", "missing value"))?;
            let t = parse_time(v, TimeScale::UnixS, None)
                .map_err(|m| Error::input(loc(), "unix_s", m))?;
            ExposureEvent {
                id: (out.len() + 1).to_string(),
                time: t,
                line: n,
            }
        } else if f.len() == 1 {
            let scale = scale.ok_or_else(|| {
                Error::input_at(loc(), "a plain trigger log (one time per line) needs its time scale (--events-time-scale)")
            })?;
            let t = parse_time(f[0], scale, None).map_err(|m| Error::input(loc(), "time", m))?;
            ExposureEvent {
                id: (out.len() + 1).to_string(),
                time: t,
                line: n,
            }
        } else {
            return Err(Error::input_at(
                loc(),
                "unrecognised trigger line (expected 'yyyy/mm/dd hh:mm:ss.s counter', 'PHOTO unix_s …' or one time)",
            ));
        };
        out.push(ev);
    }
    Ok(out)
}

/// Reads an events file; checks that ids are unique and that there is at least one event.
pub fn read_events(
    path: &Path,
    format: EventFormat,
    scale: Option<TimeScale>,
) -> Result<Vec<ExposureEvent>> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let text = std::str::from_utf8(&bytes).map_err(|e| {
        Error::input_at(
            Location::byte(path, e.valid_up_to() as u64),
            "the file is not valid UTF-8 text",
        )
    })?;
    let format = match format {
        EventFormat::Auto => {
            if text.contains(POSPAC_EVENT_HEADER) || text.contains(POSPAC_EO_UNITS) {
                EventFormat::Pospac
            } else {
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
        }
        f => f,
    };
    let events = match format {
        EventFormat::Csv => read_csv(text, path)?,
        EventFormat::Pospac => read_pospac(text, path)?,
        _ => read_trigger(text, path, scale)?,
    };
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
    Ok(events)
}

/// Where exposure events come from.
#[derive(Clone, Debug, PartialEq)]
pub enum EventsInput {
    /// An events file in one of the formats above.
    File {
        format: EventFormat,
        /// Time scale of a plain trigger log.
        scale: Option<TimeScale>,
    },
    /// A topic of an MCAP log (TimeReference, or the stamps of any header-carrying message).
    McapTopic {
        topic: String,
        stamp: crate::io::mcap_read::Stamp,
        strict: bool,
    },
}

impl Default for EventsInput {
    fn default() -> Self {
        EventsInput::File {
            format: EventFormat::Auto,
            scale: None,
        }
    }
}

/// Reads the exposure events of `path` as `input` says (file formats or an MCAP topic).
pub fn read_exposure_events(path: &Path, input: &EventsInput) -> Result<Vec<ExposureEvent>> {
    match input {
        EventsInput::File { format, scale } => read_events(path, *format, *scale),
        EventsInput::McapTopic {
            topic,
            stamp,
            strict,
        } => crate::io::mcap_read::read_events(path, topic, *stamp, *strict).map(|(e, _)| e),
    }
}
