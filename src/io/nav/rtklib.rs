//! RTKLIB / Emlid Studio solution files (`.pos`) as trajectories, and their `_events.pos`
//! companions as exposure events (docs/FORMATS.md §1.6).
//!
//! A solution file is `%`-commented header lines, then one line per epoch. Two header
//! lines fix its meaning and are required (RTKLIB writes them unless `out-outhead=off`):
//! - the legend `% (lat/lon/height=WGS84/ellipsoidal,Q=1:fix,…)`, or `% (x/y/z-ecef=WGS84,…)`
//!   or `% (e/n/u-baseline=WGS84,…)`: the coordinate kind and, for lat/lon/height, the
//!   height kind — `geodetic` heights are above RTKLIB's own geoid model and are refused
//!   (no geoid is guessed: write the file with `out-height=ellipsoidal`);
//! - the column line `%  GPST  latitude(deg) longitude(deg) height(m) Q ns sdn(m) …`: the
//!   time system (GPST, UTC or JST = UTC + 9 h) and the columns, found by name.
//!
//! Each epoch's time takes two fields: `yyyy/mm/dd hh:mm:ss.sss` (a calendar date and time in
//! the time system — a GPST calendar has no leap seconds) or `wwww ssssss.sss` (GPS week and
//! seconds of week). Coordinates are `latitude(deg)`/`longitude(deg)` or, with
//! `out-degform=dms`, `latitude(d'")` as three fields `ddd mm ss.sssss` (sign on the
//! degrees); `x-ecef(m)` …; or `e-baseline(m)` … relative to the `% ref pos` line's
//! base (latitude, longitude, height). `Q` is the solution quality (1 fix, 2 float, 3 SBAS,
//! 4 DGPS, 5 single, 6 PPP); `sdn sde sdu` (or `sdx …`) are σ's in metres, the cross terms
//! signed square roots. With `out-outvel=on` velocities follow: `vn ve vu` (lat/lon/height),
//! `vx vy vz` (ECEF) or `ve vn vu` (baseline), with their σ's. RTKLIB writes velocities
//! even when it does not estimate them (dynamics off: zero with σ ≥ 10 m/s); such
//! velocities are not used and the notes say so. A field separator other than blanks
//! (`out-fieldsep`) is accepted.
//!
//! `_events.pos` (RTKLIB demo5 / Emlid Studio, one line per camera event mark in the
//! rover's RINEX) has the same layout; as events, the time of each line is the exposure
//! time and its id is its ordinal (1, 2, …) in the file.

use crate::error::{Error, Location, Result};
use crate::frames::geodesy::{ecef_to_geodetic, enu_from_ecef, geodetic_to_ecef, ned_from_ecef};
use crate::frames::time::{
    parse_date, parse_decimal_seconds_ns, parse_time_of_day_ns, CalendarScale,
};
use crate::frames::{Geodetic, GpsTime};
use crate::io::text::data_lines;
use crate::trajectory::{Columns, SampleLocator, Trajectory};
use nalgebra::Vector3;
use std::path::Path;

/// Whether a text is an RTKLIB solution: a `%` comment line with the column header
/// (`%  GPST`, `%  UTC` or `%  JST` followed by coordinate column names) before the first
/// data line.
pub fn is_rtklib_pos(text: &str) -> bool {
    text.lines()
        .take_while(|l| l.trim_start().starts_with('%') || l.trim().is_empty())
        .any(|l| column_line(l).is_some())
        || first_data_line(text).is_some_and(|l| headerless_llh_fields(l).is_some())
}

/// The first line that is neither blank nor a `%` comment.
fn first_data_line(text: &str) -> Option<&str> {
    data_lines(text, Some("%")).next().map(|(_, l)| l)
}

/// The columns of RTKLIB's lat/lon/height solution after the two time fields, as its
/// column line names them; with `out-outvel=on` the velocity columns follow.
const LLH_COLUMNS: [&str; 13] = [
    "latitude(deg)",
    "longitude(deg)",
    "height(m)",
    "Q",
    "ns",
    "sdn(m)",
    "sde(m)",
    "sdu(m)",
    "sdne(m)",
    "sdeu(m)",
    "sdun(m)",
    "age(s)",
    "ratio",
];
const LLH_VELOCITY_COLUMNS: [&str; 9] = [
    "vn(m/s)", "ve(m/s)", "vu(m/s)", "sdvn", "sdve", "sdvu", "sdvne", "sdveu", "sdvun",
];

/// Whether a line is an epoch of a lat/lon/height solution written without any header
/// (Emlid Reach `.LLH`, RTKLIB streams): `yyyy/mm/dd hh:mm:ss.sss` or `week tow`, then
/// latitude and longitude in degrees, height, an integer Q of 1–6 and a satellite count,
/// six σ's, age and ratio — 15 fields, 24 with velocities. Returns the field count.
fn headerless_llh_fields(l: &str) -> Option<usize> {
    let f: Vec<&str> = l.split_whitespace().collect();
    if f.len() != 2 + LLH_COLUMNS.len() && f.len() != 2 + LLH_COLUMNS.len() + 9 {
        return None;
    }
    let calendar = parse_date(f[0], '/').is_some() && f[1].contains(':');
    let week_tow = f[0].bytes().all(|b| b.is_ascii_digit())
        && f[1]
            .parse::<f64>()
            .is_ok_and(|t| (0.0..=604_800.0).contains(&t));
    let num = |k: usize| f[k].parse::<f64>().ok().filter(|v| v.is_finite());
    let lat_lon =
        num(2).is_some_and(|v| v.abs() <= 90.0) && num(3).is_some_and(|v| v.abs() <= 360.0);
    let q = f[5].parse::<u8>().is_ok_and(|q| (1..=6).contains(&q));
    let ns = f[6].parse::<u16>().is_ok();
    let rest = (7..f.len()).all(|k| num(k).is_some());
    ((calendar || week_tow) && lat_lon && q && ns && rest && num(4).is_some()).then_some(f.len())
}

/// The time system of the time column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeSystem {
    Gpst,
    Utc,
    /// Japan standard time, UTC + 9 h.
    Jst,
}

impl TimeSystem {
    /// The name RTKLIB writes.
    pub fn name(self) -> &'static str {
        match self {
            TimeSystem::Gpst => "GPST",
            TimeSystem::Utc => "UTC",
            TimeSystem::Jst => "JST",
        }
    }
}

/// The coordinate kind of a solution.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Coordinates {
    Llh,
    Ecef,
    Baseline,
}

/// Solution quality codes (`Q`).
pub const QUALITY_NAMES: [(u8, &str); 6] = [
    (1, "fix"),
    (2, "float"),
    (3, "sbas"),
    (4, "dgps"),
    (5, "single"),
    (6, "ppp"),
];

/// The name of quality code `q`.
pub fn quality_name(q: u8) -> &'static str {
    QUALITY_NAMES
        .iter()
        .find(|(k, _)| *k == q)
        .map_or("other", |(_, n)| n)
}

/// Parses a list of qualities, names or codes: `fix,float` or `1,2`.
pub fn parse_qualities(text: &str) -> std::result::Result<Vec<u8>, String> {
    text.split(',')
        .map(|t| {
            let t = t.trim().to_ascii_lowercase();
            QUALITY_NAMES
                .iter()
                .find(|(k, n)| *n == t || k.to_string() == t)
                .map(|(k, _)| *k)
                .ok_or_else(|| {
                    format!(
                        "unknown solution quality '{t}' (one of {})",
                        QUALITY_NAMES
                            .iter()
                            .map(|(k, n)| format!("{n} = {k}"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                })
        })
        .collect()
}

/// One epoch of a solution file.
#[derive(Clone, Debug, PartialEq)]
pub struct PosEpoch {
    /// 1-based line in the file.
    pub line: usize,
    pub time: GpsTime,
    pub position: Geodetic,
    /// Solution quality (1 fix … 6 PPP).
    pub q: u8,
    /// σ north, east, up (m) where the file gives them as such.
    pub sd_neu_m: Option<[f64; 3]>,
    /// Velocity (NED, m/s) and its largest σ (m/s), where the file gives one.
    pub velocity: Option<(Vector3<f64>, f64)>,
}

/// What a solution file held.
#[derive(Clone, Debug)]
pub struct PosFile {
    pub time_system: TimeSystem,
    /// `% program` of the header, if any.
    pub program: Option<String>,
    pub epochs: Vec<PosEpoch>,
    /// What was taken as RTKLIB's defaults because the file does not say it.
    pub notes: Vec<String>,
}

/// The column line: the time system and the column names after it.
fn column_line(l: &str) -> Option<(TimeSystem, Vec<String>)> {
    let body = l.trim_start().strip_prefix('%')?;
    let body = body.replace([',', ';', '\t'], " ");
    let mut words = body.split_whitespace();
    let system = match words.next()? {
        "GPST" => TimeSystem::Gpst,
        "UTC" => TimeSystem::Utc,
        "JST" => TimeSystem::Jst,
        _ => return None,
    };
    let names: Vec<String> = words.map(str::to_string).collect();
    let coordinate = |n: &String| {
        n.starts_with("latitude(") || n.starts_with("x-ecef(") || n.starts_with("e-baseline(")
    };
    names.first().filter(|n| coordinate(n))?;
    Some((system, names))
}

fn err(path: &Path, line: usize, field: &str, m: impl Into<String>) -> Error {
    Error::input(Location::line(path, line), field, m.into())
}

/// The header: coordinate kind, height kind, time system, columns, base position.
struct Header {
    coordinates: Coordinates,
    system: TimeSystem,
    names: Vec<String>,
    base: Option<Geodetic>,
    program: Option<String>,
    /// What the file does not say and was taken as RTKLIB's defaults, for the notes.
    assumed: Vec<String>,
}

fn header(text: &str, path: &Path) -> Result<Header> {
    let mut legend: Option<(usize, String)> = None;
    let mut columns = None;
    let mut base_line = None;
    let mut program = None;
    for (i, l) in text.lines().enumerate() {
        let t = l.trim();
        if !t.starts_with('%') {
            if t.is_empty() {
                continue;
            }
            break;
        }
        let body = t[1..].trim();
        if body.starts_with('(') {
            legend = Some((i + 1, body.to_string()));
        } else if let Some(c) = column_line(t) {
            columns = Some(c);
        } else if let Some(rest) = body.strip_prefix("ref pos") {
            base_line = Some((i + 1, rest.trim_start_matches([' ', ':']).to_string()));
        } else if let Some(rest) = body.strip_prefix("program") {
            program = Some(rest.trim_start_matches([' ', ':']).trim().to_string());
        }
    }
    let Some((system, names)) = columns else {
        return headerless(text, path);
    };
    let mut assumed = Vec::new();
    // RTKLIB writes the legend only with out-outhead=on; without it the column line still
    // names the coordinates, and heights are RTKLIB's default, ellipsoidal.
    let (legend_line, legend) = match legend {
        Some(l) => l,
        None if names.first().is_some_and(|n| n.starts_with("latitude(")) => {
            assumed.push("no legend line (out-outhead=off): heights taken as ellipsoidal, RTKLIB's default (out-height=ellipsoidal)".to_string());
            (0, "(lat/lon/height=WGS84/ellipsoidal".to_string())
        }
        None if names.first().is_some_and(|n| n.starts_with("x-ecef(")) => {
            (0, "(x/y/z-ecef=WGS84".to_string())
        }
        None => (0, "(e/n/u-baseline=WGS84".to_string()),
    };
    let coordinates = if let Some(rest) = legend.strip_prefix("(lat/lon/height=") {
        let kind = rest.split(',').next().unwrap_or("");
        match kind {
            "WGS84/ellipsoidal" => Coordinates::Llh,
            "WGS84/geodetic" => {
                return Err(err(path, legend_line, "height", "heights are geodetic (above RTKLIB's geoid model, out-height=geodetic); syncal needs ellipsoidal heights and guesses no geoid: write the solution with out-height=ellipsoidal"))
            }
            other => {
                return Err(err(path, legend_line, "datum", format!("'{other}': only WGS84 with ellipsoidal heights is read (out-datum=wgs84, out-height=ellipsoidal)")))
            }
        }
    } else if legend.starts_with("(x/y/z-ecef=WGS84") {
        Coordinates::Ecef
    } else if legend.starts_with("(e/n/u-baseline=WGS84") {
        Coordinates::Baseline
    } else {
        return Err(err(
            path,
            legend_line,
            "legend",
            format!("unknown solution kind {legend}"),
        ));
    };
    let base = match (coordinates, base_line) {
        (Coordinates::Baseline, None) => {
            return Err(Error::input_at(
                Location::file(path),
                "e/n/u baselines without a '% ref pos' line: the base position is unknown",
            ))
        }
        (Coordinates::Baseline, Some((n, t))) => {
            let v: Vec<f64> = t
                .split_whitespace()
                .map(|w| w.parse::<f64>())
                .collect::<std::result::Result<_, _>>()
                .map_err(|_| err(path, n, "ref pos", format!("'{t}' is not lat lon height")))?;
            match v.as_slice() {
                [lat, lon, h] if lat.abs() <= 90.0 && lon.abs() <= 360.0 => {
                    Some(Geodetic::from_deg(*lat, *lon, *h))
                }
                [x, y, z] => Some(ecef_to_geodetic(&Vector3::new(*x, *y, *z))),
                _ => {
                    return Err(err(
                        path,
                        n,
                        "ref pos",
                        format!("'{t}' is not lat lon height"),
                    ))
                }
            }
        }
        _ => None,
    };
    Ok(Header {
        coordinates,
        system,
        names,
        base,
        program,
        assumed,
    })
}

/// The header of a solution written without one (Emlid Reach `.LLH`): lat/lon/height in
/// RTKLIB's column order, on GPST — the time system Emlid and RTKLIB write by default, and
/// the only one a file without a header can be read in; said in the notes.
fn headerless(text: &str, path: &Path) -> Result<Header> {
    let (n, l) = data_lines(text, Some("%")).next().ok_or_else(|| {
        Error::input_at(
            Location::file(path),
            "no solution epochs in the RTKLIB file",
        )
    })?;
    let fields = headerless_llh_fields(l).ok_or_else(|| {
        Error::input_at(
            Location::line(path, n),
            format!(
                "no RTKLIB column header ('%  GPST  latitude(deg) …'), and the line is not a headerless lat/lon/height solution ({} fields; an Emlid/RTKLIB LLH line has 15: yyyy/mm/dd hh:mm:ss.sss (or week tow) lat lon h Q ns sdn sde sdu sdne sdeu sdun age ratio)",
                l.split_whitespace().count()
            ),
        )
    })?;
    let mut names: Vec<String> = LLH_COLUMNS.iter().map(|s| s.to_string()).collect();
    if fields > 2 + LLH_COLUMNS.len() {
        names.extend(LLH_VELOCITY_COLUMNS.iter().map(|s| s.to_string()));
    }
    Ok(Header {
        coordinates: Coordinates::Llh,
        system: TimeSystem::Gpst,
        names,
        base: None,
        program: None,
        assumed: vec!["no header (an Emlid Reach .LLH or RTKLIB solution written with out-outhead=off): times taken as GPST, as Emlid and RTKLIB write them; columns lat lon h Q ns sdn sde sdu sdne sdeu sdun age ratio, heights ellipsoidal".to_string()],
    })
}

/// The epoch of the two time fields.
fn epoch(a: &str, b: &str, system: TimeSystem) -> Option<GpsTime> {
    const NS: i64 = 1_000_000_000;
    if a.contains('/') {
        let date = parse_date(a, '/')?;
        let ns_of_day = parse_time_of_day_ns(b).filter(|_| b.contains(':'))?;
        let scale = match system {
            TimeSystem::Gpst => CalendarScale::Gps,
            TimeSystem::Utc => CalendarScale::Utc { offset_s: 0 },
            TimeSystem::Jst => CalendarScale::Utc { offset_s: 9 * 3600 },
        };
        GpsTime::from_calendar(date, ns_of_day, scale).ok()
    } else {
        let week: i64 = a.parse().ok()?;
        let sow_ns = parse_decimal_seconds_ns(b)?;
        if !(0..=15_000).contains(&week) || !(0..=604_800 * NS).contains(&sow_ns) {
            return None;
        }
        let ns = week * 604_800 * NS + sow_ns;
        match system {
            TimeSystem::Gpst => GpsTime::from_ns(ns).ok(),
            // RTKLIB writes week/seconds only for GPST; in another system they would be a
            // UTC-based count, which nobody uses.
            _ => None,
        }
    }
}

/// Degrees from `ddd mm ss.sss` (sign on the degrees, "-0" included).
fn dms(d: &str, m: &str, s: &str) -> Option<f64> {
    let (deg, min, sec): (f64, f64, f64) = (d.parse().ok()?, m.parse().ok()?, s.parse().ok()?);
    let v = deg.abs() + min / 60.0 + sec / 3600.0;
    Some(if d.trim_start().starts_with('-') {
        -v
    } else {
        v
    })
}

/// Where each value is among a data line's whitespace fields (the time takes two).
struct Layout {
    total: usize,
    coords: [usize; 3],
    dms: bool,
    q: usize,
    sd: Option<[usize; 3]>,
    vel: Option<[usize; 3]>,
    vel_sd: Vec<usize>,
}

fn layout(h: &Header, path: &Path) -> Result<Layout> {
    let width = |n: &str| if n.contains("(d'") { 3 } else { 1 };
    let col = |name: &str| -> Option<usize> {
        let mut at = 2;
        for n in &h.names {
            if n == name {
                return Some(at);
            }
            at += width(n);
        }
        None
    };
    let need = |name: &str| {
        col(name).ok_or_else(|| {
            Error::input_at(
                Location::file(path),
                format!("RTKLIB column '{name}' missing from the column header"),
            )
        })
    };
    let all3 = |a: &str, b: &str, c: &str| match (col(a), col(b), col(c)) {
        (Some(a), Some(b), Some(c)) => Some([a, b, c]),
        _ => None,
    };
    let dms = h.names.first().is_some_and(|n| n.contains("(d'"));
    let (coords, vel) = match h.coordinates {
        Coordinates::Llh => {
            let (la, lo) = if dms {
                ("latitude(d'\")", "longitude(d'\")")
            } else {
                ("latitude(deg)", "longitude(deg)")
            };
            (
                [need(la)?, need(lo)?, need("height(m)")?],
                all3("vn(m/s)", "ve(m/s)", "vu(m/s)"),
            )
        }
        Coordinates::Ecef => (
            [need("x-ecef(m)")?, need("y-ecef(m)")?, need("z-ecef(m)")?],
            all3("vx(m/s)", "vy(m/s)", "vz(m/s)"),
        ),
        Coordinates::Baseline => (
            [
                need("e-baseline(m)")?,
                need("n-baseline(m)")?,
                need("u-baseline(m)")?,
            ],
            all3("ve(m/s)", "vn(m/s)", "vu(m/s)"),
        ),
    };
    Ok(Layout {
        total: 2 + h.names.iter().map(|n| width(n)).sum::<usize>(),
        coords,
        dms,
        q: need("Q")?,
        sd: match h.coordinates {
            Coordinates::Ecef => None,
            _ => all3("sdn(m)", "sde(m)", "sdu(m)"),
        },
        vel,
        vel_sd: ["sdvn", "sdve", "sdvu", "sdvx", "sdvy", "sdvz"]
            .iter()
            .filter_map(|n| col(n))
            .collect(),
    })
}

/// The base's ENU-from-ECEF rotation and ECEF position.
type BaseFrame = (nalgebra::Matrix3<f64>, Vector3<f64>);

/// One data line's epoch.
fn parse_line(
    h: &Header,
    lay: &Layout,
    base: Option<&BaseFrame>,
    f: &[&str],
    n: usize,
    path: &Path,
) -> Result<PosEpoch> {
    let time = epoch(f[0], f[1], h.system).ok_or_else(|| {
        err(
            path,
            n,
            "time",
            format!(
                "'{} {}' is not a {} time (yyyy/mm/dd hh:mm:ss.sss or week seconds)",
                f[0],
                f[1],
                h.system.name()
            ),
        )
    })?;
    let num = |k: usize, name: &str| -> Result<f64> {
        f[k].parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| err(path, n, name, format!("'{}' is not a number", f[k])))
    };
    let [c0, c1, c2] = lay.coords;
    let position = match h.coordinates {
        Coordinates::Llh => {
            let (lat, lon) = if lay.dms {
                let g = |k: usize, name: &str| {
                    dms(f[k], f[k + 1], f[k + 2]).ok_or_else(|| {
                        let t = format!("'{} {} {}' is not ddd mm ss.s", f[k], f[k + 1], f[k + 2]);
                        err(path, n, name, t)
                    })
                };
                (g(c0, "latitude")?, g(c1, "longitude")?)
            } else {
                (num(c0, "latitude")?, num(c1, "longitude")?)
            };
            Geodetic::from_deg(lat, lon, num(c2, "height")?)
        }
        Coordinates::Ecef => ecef_to_geodetic(&Vector3::new(
            num(c0, "x-ecef")?,
            num(c1, "y-ecef")?,
            num(c2, "z-ecef")?,
        )),
        Coordinates::Baseline => {
            let enu = Vector3::new(
                num(c0, "e-baseline")?,
                num(c1, "n-baseline")?,
                num(c2, "u-baseline")?,
            );
            let (enu_from_ecef, base_ecef) =
                base.ok_or_else(|| err(path, n, "ref pos", "no base position"))?;
            ecef_to_geodetic(&(base_ecef + enu_from_ecef.transpose() * enu))
        }
    };
    position.check().map_err(|m| err(path, n, "position", m))?;
    let q = f[lay.q].parse::<u8>().map_err(|_| {
        err(
            path,
            n,
            "Q",
            format!("'{}' is not a quality code", f[lay.q]),
        )
    })?;
    let sd_neu_m = match lay.sd {
        Some([a, b, c]) => Some([num(a, "sdn")?, num(b, "sde")?, num(c, "sdu")?]),
        None => None,
    };
    let velocity = match lay.vel {
        Some([a, b, c]) => {
            let v = Vector3::new(
                num(a, "velocity")?,
                num(b, "velocity")?,
                num(c, "velocity")?,
            );
            let ned = match h.coordinates {
                Coordinates::Llh => Vector3::new(v.x, v.y, -v.z),
                Coordinates::Baseline => Vector3::new(v.y, v.x, -v.z),
                Coordinates::Ecef => ned_from_ecef(position.lat_rad, position.lon_rad) * v,
            };
            let mut sd_max = 0.0_f64;
            for &k in &lay.vel_sd {
                sd_max = sd_max.max(num(k, "velocity sd")?);
            }
            Some((ned, sd_max))
        }
        None => None,
    };
    Ok(PosEpoch {
        line: n,
        time,
        position,
        q,
        sd_neu_m,
        velocity,
    })
}

/// Parses a solution file.
pub fn parse(text: &str, path: &Path) -> Result<PosFile> {
    let h = header(text, path)?;
    let lay = layout(&h, path)?;
    let base: Option<BaseFrame> = h
        .base
        .as_ref()
        .map(|b| (enu_from_ecef(b.lat_rad, b.lon_rad), geodetic_to_ecef(b)));
    let mut epochs = Vec::new();
    for (n, l) in data_lines(text, Some("%")) {
        let l = l.replace([',', ';'], " ");
        let f: Vec<&str> = l.split_whitespace().collect();
        if f.len() < lay.total {
            return Err(Error::input_at(
                Location::line(path, n),
                format!(
                    "{} fields, the {} {} (time = 2 fields)",
                    f.len(),
                    if h.assumed.iter().any(|a| a.starts_with("no header")) {
                        "headerless LLH layout has"
                    } else {
                        "column header names"
                    },
                    lay.total
                ),
            ));
        }
        epochs.push(parse_line(&h, &lay, base.as_ref(), &f, n, path)?);
    }
    Ok(PosFile {
        time_system: h.system,
        program: h.program,
        epochs,
        notes: h.assumed,
    })
}

/// Velocities whose σ reaches this are not estimates (RTKLIB with dynamics off writes
/// zero velocities with σ 10 m/s or more).
const MAX_VELOCITY_SD_MPS: f64 = 1.0;

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    Some(*m)
}

/// Reads a solution file as a trajectory, keeping the epochs whose quality is in `keep_q`
/// (all when empty).
pub fn read_trajectory(path: &Path, keep_q: &[u8]) -> Result<Trajectory> {
    let mapped = crate::io::text::MappedText::open(path)?;
    let file = parse(mapped.as_str(), path)?;
    let mut counts = std::collections::BTreeMap::new();
    for e in &file.epochs {
        *counts.entry(e.q).or_insert(0usize) += 1;
    }
    let count_text = counts
        .iter()
        .map(|(q, n)| format!("{} (Q={q}) {n}", quality_name(*q)))
        .collect::<Vec<_>>()
        .join(", ");
    let total = file.epochs.len();
    let epochs: Vec<PosEpoch> = file
        .epochs
        .into_iter()
        .filter(|e| keep_q.is_empty() || keep_q.contains(&e.q))
        .collect();
    if epochs.is_empty() {
        return Err(Error::input_at(
            Location::file(path),
            if total == 0 {
                "no solution epochs in the RTKLIB file".to_string()
            } else {
                format!("no epoch of the kept qualities ({count_text})")
            },
        ));
    }
    let mut notes = vec![format!(
        "RTKLIB solution{}: {} times{}; qualities: {count_text}",
        file.program
            .as_deref()
            .map_or(String::new(), |p| format!(" ({p})")),
        file.time_system.name(),
        match file.time_system {
            TimeSystem::Gpst => "",
            _ => ", converted to GPS time with the leap-second table",
        }
    )];
    notes.extend(file.notes.iter().cloned());
    if epochs.len() < total {
        notes.push(format!(
            "{} epochs of other qualities dropped (kept: {})",
            total - epochs.len(),
            keep_q
                .iter()
                .map(|q| quality_name(*q))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    } else if counts.len() > 1 {
        notes.push("warning: the solution mixes qualities; keep the precise ones with --keep-q (e.g. --keep-q fix)".into());
    }
    let sds: Vec<[f64; 3]> = epochs.iter().filter_map(|e| e.sd_neu_m).collect();
    if !sds.is_empty() {
        let m = |k: usize| median(sds.iter().map(|s| s[k]).collect()).unwrap_or(f64::NAN);
        notes.push(format!(
            "median σ north/east/up {:.3}/{:.3}/{:.3} m",
            m(0),
            m(1),
            m(2)
        ));
    }
    let velocity_ok = epochs
        .iter()
        .all(|e| e.velocity.is_some_and(|(_, s)| s < MAX_VELOCITY_SD_MPS));
    if !velocity_ok && epochs.iter().any(|e| e.velocity.is_some()) {
        let worst = epochs
            .iter()
            .filter_map(|e| e.velocity.map(|(_, s)| s))
            .fold(0.0_f64, f64::max);
        notes.push(format!("the file's velocities are not used: their σ reach {worst:.2} m/s (RTKLIB writes zeros when dynamics are off); velocities come from the positions"));
    }
    let columns = Columns {
        epochs: epochs.iter().map(|e| e.time).collect(),
        position: epochs.iter().map(|e| e.position).collect(),
        velocity_ned_mps: velocity_ok.then(|| {
            epochs
                .iter()
                .map(|e| e.velocity.map_or(Vector3::zeros(), |(v, _)| v))
                .collect()
        }),
        attitude: None,
        gyro_radps: None,
    };
    let lines = SampleLocator::Lines(epochs.iter().map(|e| e.line).collect());
    Trajectory::new(path, lines, columns, notes)
}

/// Reads an `_events.pos` file as exposure events: one per line, id = ordinal.
pub fn read_events(text: &str, path: &Path) -> Result<Vec<crate::ingest::event::ExposureEvent>> {
    let file = parse(text, path)?;
    Ok(file
        .epochs
        .iter()
        .enumerate()
        .map(|(k, e)| crate::ingest::event::ExposureEvent {
            id: (k + 1).to_string(),
            time: crate::ingest::event::EventTime::Gps(e.time),
            line: e.line,
            camera_offset_ned_m: None,
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gpst_calendar_has_no_leap_seconds_and_utc_has() {
        let g = epoch("2005/04/02", "00:00:00.000", TimeSystem::Gpst).unwrap();
        let w = epoch("1316", "518400.000", TimeSystem::Gpst).unwrap();
        assert_eq!(g, w);
        let u = epoch("2005/04/01", "23:59:47.000", TimeSystem::Utc).unwrap();
        assert_eq!(u, g, "2005: GPS − UTC = 13 s");
        let j = epoch("2005/04/02", "08:59:47.000", TimeSystem::Jst).unwrap();
        assert_eq!(j, g);
        assert!(epoch("2005/13/02", "00:00:00", TimeSystem::Gpst).is_none());
        assert!(epoch("1316", "518400", TimeSystem::Utc).is_none());
    }

    #[test]
    fn dms_sign_is_on_the_degrees() {
        assert!((dms("35", "09", "39.14009").unwrap() - 35.160872247).abs() < 1e-9);
        assert!((dms("-0", "30", "00").unwrap() + 0.5).abs() < 1e-12);
    }
}
