//! CSV / text trajectory logs, read with polars.
//!
//! Comma, tab, semicolon or whitespace delimited (detected from the header line, or
//! given); a header line or a user-given list of names; comment lines (default `#`)
//! and blank lines anywhere. The file is first reduced to its data lines (whitespace
//! runs become commas) with a table of original line numbers, so that every error can
//! name the line; polars then parses only the mapped columns (f64, i64 for Unix
//! nanoseconds, text for ISO-8601 times). If polars refuses the text, the offending
//! line and field are found by a second, plain scan.
//!
//! Frames at the border (see [`crate::io::nav::columns`]): ECEF and mapping-frame positions are
//! converted to geodetic; ENU and ECEF velocities to NED at the sample; degrees to
//! radians. Times go to GPS time (UTC/Unix through the leap-second table, seconds of
//! week with a week column or the caller's week). Continuous GPS and Unix seconds are
//! parsed from their decimal text exactly to the nanosecond; Unix nanoseconds as integers.

use crate::error::{Error, Location, Result};
use crate::frames::geodesy::{ecef_to_geodetic, ned_from_ecef};
use crate::frames::time::WeekRollover;
use crate::frames::{Geodetic, GpsTime, HeadingPitchRoll, MappingFrame};
use crate::io::nav::columns::{ColumnMap, Field, QuaternionFrame, Unit};
use crate::io::text::{split_fields, Delimiter};
use crate::trajectory::{SampleLocator, Trajectory};
use nalgebra::Vector3;
use polars::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// Options of the CSV reader.
#[derive(Clone, Debug, Default)]
pub struct CsvOptions {
    pub map: ColumnMap,
    /// GPS week for seconds-of-week times without a week column.
    pub gps_week: Option<i64>,
    /// Mapping-frame origin, needed for `e, n, u` positions.
    pub origin: Option<Geodetic>,
    /// Records before this epoch are to be dropped (`--min-time`): a time before the GPS
    /// epoch (a logger whose clock was not yet set) is then no error, the record goes.
    pub min_time: Option<GpsTime>,
}

/// The file reduced to header + data lines.
struct Prepared<'a> {
    header: Vec<String>,
    header_line: usize,
    /// Comma- (or byte-) separated data with a header line, for polars.
    buffer: std::borrow::Cow<'a, [u8]>,
    separator: u8,
    /// Original 1-based line number of each data row.
    lines: Vec<usize>,
    /// How the header was found when it is not the first line.
    format_note: Option<String>,
}

/// TUM's layout `t x y z qx qy qz qw` in canonical names.
const TUM_NAMES: [&str; 8] = ["t_unix_s", "e_m", "n_m", "u_m", "qx", "qy", "qz", "qw"];
const TUM_NOTE: &str = "read as TUM (t x y z qx qy qz qw): Unix seconds, positions in the local ENU frame of --origin (a projected CRS such as UTM is not converted), quaternion of the body FLU in ENU";

/// A commented header naming TUM's columns (`# timestamp tx ty tz qx qy qz qw`).
fn tum_like(names: &[String]) -> bool {
    let n: Vec<String> = names
        .iter()
        .map(|s| s.to_ascii_lowercase().replace('_', ""))
        .collect();
    n.len() == 8
        && ["timestamp", "t", "time"].contains(&n[0].as_str())
        && (n[1..4] == ["x", "y", "z"] || n[1..4] == ["tx", "ty", "tz"])
        && n[4..8] == ["qx", "qy", "qz", "qw"]
}

/// The last `#` line before data line `first_data` whose fields, uncommented, are as many
/// as the data's and are names (not numbers).
fn commented_header(
    text: &str,
    first_data: usize,
    count: usize,
    clean: &dyn Fn(&str) -> Vec<String>,
) -> Option<(usize, Vec<String>)> {
    let before: Vec<&str> = text.lines().take(first_data.saturating_sub(1)).collect();
    let (i, l) = before
        .iter()
        .enumerate()
        .rev()
        .find(|(_, l)| l.trim_start().starts_with('#'))?;
    let names = clean(l.trim_start().trim_start_matches('#'));
    let named = names
        .iter()
        .all(|f| !f.is_empty() && f.parse::<f64>().is_err());
    (names.len() == count && named).then_some((i + 1, names))
}

fn prepare<'a>(text: &'a str, path: &Path, map: &ColumnMap) -> Result<Prepared<'a>> {
    let comment = map.comment.clone().unwrap_or_else(|| "#".to_string());
    let comment = if comment.is_empty() {
        None
    } else {
        Some(comment)
    };
    let mut it = crate::io::text::data_lines(text, comment.as_deref());
    let mut format_note = None;
    let forced = match &map.delimiter {
        Some(d) => Some(Delimiter::parse(d).ok_or_else(|| {
            Error::Config(format!(
                "unknown delimiter '{d}' (use , ; tab or whitespace)"
            ))
        })?),
        None => None,
    };
    let (header, header_line, delimiter, first_data) = match &map.names {
        Some(names) => {
            let first = it.next();
            let d = forced.unwrap_or_else(|| {
                first.map_or(Delimiter::Byte(b','), |(_, l)| Delimiter::detect(l))
            });
            (names.clone(), 0, d, first)
        }
        None => {
            let (n, line) = it.next().ok_or_else(|| {
                Error::input_at(Location::file(path), "empty file: no header and no records")
            })?;
            let d = forced.unwrap_or_else(|| Delimiter::detect(line));
            let clean = |l: &str| -> Vec<String> {
                split_fields(l, d)
                    .iter()
                    .map(|s| {
                        s.trim_start_matches('#')
                            .trim()
                            .trim_matches('"')
                            .to_string()
                    })
                    .collect()
            };
            let names = clean(line);
            let numeric = names.first().is_some_and(|f| f.parse::<f64>().is_ok());
            let commented = numeric
                .then(|| commented_header(text, n, names.len(), &clean))
                .flatten();
            if !numeric {
                (names, n, d, None)
            } else if let Some((hn, _)) = commented.as_ref().filter(|(_, h)| tum_like(h)) {
                format_note = Some(TUM_NOTE.into());
                (
                    TUM_NAMES.map(String::from).to_vec(),
                    *hn,
                    d,
                    Some((n, line)),
                )
            } else if let Some((hn, h)) = commented {
                // A header written as a comment (EuRoC/ASL: `#timestamp [ns],p_RS_R_x [m],…`).
                format_note = Some(
                    "the header is the commented line before the data (EuRoC/ASL style)".into(),
                );
                (h, hn, d, Some((n, line)))
            } else if names.len() == 8 && map.fields.is_empty() {
                format_note = Some(TUM_NOTE.into());
                (TUM_NAMES.map(String::from).to_vec(), 0, d, Some((n, line)))
            } else {
                return Err(Error::input_at(
                    Location::line(path, n),
                    format!(
                        "no header: the first line holds {} numbers; name the columns (--names or names = [...] in a column map)",
                        names.len()
                    ),
                ));
            }
        }
    };
    let separator = match delimiter {
        Delimiter::Byte(b) => b,
        Delimiter::Whitespace => b',',
    };
    // One pass for the line numbers (and the last line); the text itself is only copied
    // on the slow path below.
    let mut lines: Vec<usize> = Vec::with_capacity(text.len() / 64 + 1);
    let mut last: Option<&str> = None;
    for (n, l) in first_data.into_iter().chain(it) {
        lines.push(n);
        last = Some(l);
    }
    let Some(last) = last else {
        return Err(Error::input_at(
            Location::file(path),
            "no data records after the header",
        ));
    };
    let sep = separator as char;
    let header_text = header.join(&sep.to_string());
    // Fast path: a byte-delimited file whose header is exactly as polars will read it and
    // whose data lines follow it without comments or blanks is handed to polars as is.
    let contiguous = map.names.is_none()
        && header_line > 0
        && matches!(delimiter, Delimiter::Byte(_))
        && lines.first() == Some(&(header_line + 1))
        && lines.windows(2).all(|w| w[1] == w[0] + 1);
    if contiguous {
        let header_src = text.lines().nth(header_line - 1).unwrap_or("");
        let header_src = header_src.strip_suffix('\r').unwrap_or(header_src);
        if header_src == header_text {
            let start = header_src.as_ptr() as usize - text.as_ptr() as usize;
            // End at the last data line: trailing blank lines would be rows to polars.
            let end = last.as_ptr() as usize - text.as_ptr() as usize + last.len();
            return Ok(Prepared {
                header,
                header_line,
                buffer: std::borrow::Cow::Borrowed(&text.as_bytes()[start..end]),
                separator,
                lines,
                format_note,
            });
        }
    }
    let mut buffer = Vec::with_capacity(text.len() + 64);
    buffer.extend_from_slice(header_text.as_bytes());
    buffer.push(b'\n');
    let rows =
        crate::io::text::data_lines(text, comment.as_deref()).filter(|(n, _)| *n > header_line);
    for (_, l) in rows {
        match delimiter {
            Delimiter::Byte(_) => buffer.extend_from_slice(l.as_bytes()),
            Delimiter::Whitespace => {
                let mut first = true;
                for f in l.split_whitespace() {
                    if !first {
                        buffer.push(b',');
                    }
                    first = false;
                    buffer.extend_from_slice(f.as_bytes());
                }
            }
        }
        buffer.push(b'\n');
    }
    Ok(Prepared {
        header,
        header_line,
        buffer: std::borrow::Cow::Owned(buffer),
        separator,
        lines,
        format_note,
    })
}

fn dtype_of(unit: Unit) -> DataType {
    match unit {
        // Times as text, parsed exactly to the nanosecond.
        Unit::UtcIso | Unit::GpsSeconds | Unit::UnixSeconds => DataType::String,
        Unit::UnixNanoseconds | Unit::GpsWeek => DataType::Int64,
        _ => DataType::Float64,
    }
}

/// Finds the first data line whose mapped fields do not parse (the slow path after a
/// polars error), so the error can name the line and field.
fn locate_bad_field(prep: &Prepared, cols: &[(Field, usize, Unit)], path: &Path) -> Option<Error> {
    let text = std::str::from_utf8(&prep.buffer).ok()?;
    for (row, line) in text.lines().skip(1).take(prep.lines.len()).enumerate() {
        let fields = split_fields(line, Delimiter::Byte(prep.separator));
        let line_no = prep.lines[row];
        if fields.len() > prep.header.len() {
            return Some(Error::input_at(
                Location::line(path, line_no),
                format!(
                    "the line has {} fields, the header {}",
                    fields.len(),
                    prep.header.len()
                ),
            ));
        }
        for &(f, idx, unit) in cols {
            let name = &prep.header[idx];
            let Some(v) = fields.get(idx) else {
                return Some(Error::input(
                    Location::line(path, line_no),
                    name.as_str(),
                    format!(
                        "missing: the line has {} fields, the header {}",
                        fields.len(),
                        prep.header.len()
                    ),
                ));
            };
            let ok = match dtype_of(unit) {
                DataType::String if before_gps_epoch(v, unit) => true,
                DataType::String => match unit {
                    Unit::GpsSeconds => GpsTime::parse_gps_seconds(v).is_ok(),
                    Unit::UnixSeconds => GpsTime::parse_unix_seconds(v).is_ok(),
                    _ => GpsTime::parse_utc_iso(v).is_ok(),
                },
                DataType::Int64 => v.parse::<i64>().is_ok(),
                _ => v.parse::<f64>().is_ok(),
            };
            if !ok {
                return Some(Error::input(
                    Location::line(path, line_no),
                    name.as_str(),
                    format!(
                        "'{v}' is not a valid {} value (field '{}')",
                        if v.is_empty() { "empty" } else { "numeric" },
                        f.key()
                    )
                    .replace("not a valid empty value", "empty, a value is required"),
                ));
            }
        }
    }
    None
}

enum ColumnData {
    F64(Vec<f64>),
    I64(Vec<i64>),
    /// Text times, parsed while extracted (no per-row allocation).
    /// Exact epochs; None for a time before the GPS epoch (a logger whose clock was not
    /// set yet), refused or dropped by [`Builder::epochs`].
    Epochs(Vec<Option<GpsTime>>),
}

fn extract(
    df: &DataFrame,
    name: &str,
    unit: Unit,
    prep: &Prepared,
    path: &Path,
) -> Result<ColumnData> {
    let col = df
        .column(name)
        .map_err(|e| Error::input(Location::file(path), name, e.to_string()))?;
    let missing = |row: usize| {
        Error::input(
            Location::line(path, prep.lines.get(row).copied().unwrap_or(0)),
            name,
            "empty, a value is required",
        )
    };
    let polars_err = |e: PolarsError| Error::input(Location::file(path), name, e.to_string());
    Ok(match dtype_of(unit) {
        DataType::String => {
            let ca = col.str().map_err(polars_err)?;
            let parse = match unit {
                Unit::GpsSeconds => GpsTime::parse_gps_seconds,
                Unit::UnixSeconds => GpsTime::parse_unix_seconds,
                _ => GpsTime::parse_utc_iso,
            };
            // Parsed in parallel: exact decimal parsing is the costliest per-row step.
            use rayon::prelude::*;
            let texts: Vec<Option<&str>> = ca.iter().collect();
            let out: Result<Vec<Option<GpsTime>>> = texts
                .par_iter()
                .enumerate()
                .map(|(row, v)| {
                    let text = v.ok_or_else(|| missing(row))?;
                    if before_gps_epoch(text, unit) {
                        return Ok(None);
                    }
                    parse(text).map(Some).map_err(|e| {
                        Error::input(
                            Location::line(path, prep.lines.get(row).copied().unwrap_or(0)),
                            name,
                            e.to_string(),
                        )
                    })
                })
                .collect();
            ColumnData::Epochs(out?)
        }
        DataType::Int64 => {
            let ca = col.i64().map_err(polars_err)?;
            if ca.null_count() == 0 {
                let mut out = Vec::with_capacity(ca.len());
                for arr in ca.downcast_iter() {
                    out.extend_from_slice(arr.values());
                }
                return Ok(ColumnData::I64(out));
            }
            let mut out = Vec::with_capacity(ca.len());
            for (row, v) in ca.iter().enumerate() {
                out.push(v.ok_or_else(|| missing(row))?);
            }
            ColumnData::I64(out)
        }
        _ => {
            let ca = col.f64().map_err(polars_err)?;
            if ca.null_count() == 0 {
                let mut out = Vec::with_capacity(ca.len());
                for arr in ca.downcast_iter() {
                    out.extend_from_slice(arr.values());
                }
                return Ok(ColumnData::F64(out));
            }
            let mut out = Vec::with_capacity(ca.len());
            for (row, v) in ca.iter().enumerate() {
                out.push(v.ok_or_else(|| missing(row))?);
            }
            ColumnData::F64(out)
        }
    })
}

fn need(data: &Columns, f: Field) -> Option<(&[f64], Unit)> {
    match data.get(&f) {
        Some((ColumnData::F64(v), u)) => Some((v.as_slice(), *u)),
        _ => None,
    }
}

fn angle(v: f64, unit: Unit) -> f64 {
    if unit == Unit::Degrees {
        v.to_radians()
    } else {
        v
    }
}

/// Which of a group of fields are mapped: all, none, or an error naming the missing ones.
fn group(cols: &Columns, fields: &[Field], what: &str) -> std::result::Result<bool, String> {
    let present: Vec<_> = fields.iter().filter(|f| cols.contains_key(f)).collect();
    if present.is_empty() {
        Ok(false)
    } else if present.len() == fields.len() {
        Ok(true)
    } else {
        let missing: Vec<_> = fields
            .iter()
            .filter(|f| !cols.contains_key(f))
            .map(|f| f.key())
            .collect();
        Err(format!(
            "{what} is incomplete: missing field(s) {}",
            missing.join(", ")
        ))
    }
}

/// Unix or GPS seconds before 1980-01-06 (the GPS epoch).
fn before_gps_epoch(text: &str, unit: Unit) -> bool {
    let epoch_in_scale = match unit {
        Unit::UnixSeconds => 315_964_800.0,
        Unit::GpsSeconds => 0.0,
        _ => return false,
    };
    text.trim().parse::<f64>().is_ok_and(|v| v < epoch_in_scale)
}

/// Reads a CSV / text trajectory log.
pub fn read_trajectory(path: &Path, opts: &CsvOptions) -> Result<Trajectory> {
    let mapped = crate::io::text::MappedText::open(path)?;
    let prep = prepare(mapped.as_str(), path, &opts.map)?;
    let header_loc = if prep.header_line > 0 {
        Location::line(path, prep.header_line)
    } else {
        Location::file(path)
    };
    let cols = opts
        .map
        .resolve(&prep.header)
        .map_err(|m| Error::input_at(header_loc.clone(), m))?;
    if cols.is_empty() {
        return Err(Error::input_at(
            header_loc,
            format!(
                "no column map given and no canonical column names (t_gps_s, lat_deg, …) found; columns: {}",
                prep.header.join(", ")
            ),
        ));
    }
    let mut dup = std::collections::HashSet::new();
    for h in &prep.header {
        if !dup.insert(h) {
            return Err(Error::input_at(
                header_loc,
                format!("column name '{h}' appears twice in the header"),
            ));
        }
    }
    let names: Vec<PlSmallStr> = cols
        .iter()
        .map(|&(_, i, _)| PlSmallStr::from(prep.header[i].as_str()))
        .collect();
    let mut schema = Schema::with_capacity(cols.len());
    for &(_, i, unit) in &cols {
        schema.insert(PlSmallStr::from(prep.header[i].as_str()), dtype_of(unit));
    }
    let parse = CsvParseOptions::default()
        .with_separator(prep.separator)
        .with_quote_char(Some(b'"'));
    let df = CsvReadOptions::default()
        .with_has_header(true)
        .with_infer_schema_length(Some(0))
        .with_schema_overwrite(Some(Arc::new(schema)))
        .with_columns(Some(names.into()))
        .with_parse_options(parse)
        .into_reader_with_file_handle(std::io::Cursor::new(prep.buffer.as_ref()))
        .finish();
    let df = match df {
        Ok(df) => df,
        Err(e) => {
            return Err(locate_bad_field(&prep, &cols, path).unwrap_or_else(|| {
                Error::input_at(Location::file(path), format!("CSV parse error: {e}"))
            }));
        }
    };
    if df.height() != prep.lines.len() {
        return Err(locate_bad_field(&prep, &cols, path).unwrap_or_else(|| {
            Error::input_at(
                Location::file(path),
                format!(
                    "polars read {} rows of {} data lines",
                    df.height(),
                    prep.lines.len()
                ),
            )
        }));
    }
    let mut data = BTreeMap::new();
    for &(f, i, unit) in &cols {
        let col = extract(&df, &prep.header[i], unit, &prep, path)
            .map_err(|e| locate_bad_field(&prep, &cols, path).unwrap_or(e))?;
        data.insert(f, (col, unit));
    }
    drop(df);
    build(path, &prep, data, opts)
}

type Columns = BTreeMap<Field, (ColumnData, Unit)>;

/// The columns of a file turned into a trajectory, field group by field group.
struct Builder<'a> {
    path: &'a Path,
    prep: &'a Prepared<'a>,
    data: &'a Columns,
    opts: &'a CsvOptions,
    notes: Vec<String>,
}

impl<'a> Builder<'a> {
    fn n(&self) -> usize {
        self.prep.lines.len()
    }

    fn cfg(&self, m: String) -> Error {
        Error::input_at(Location::file(self.path), m)
    }

    fn group(&self, fields: &[Field], what: &str) -> Result<bool> {
        group(self.data, fields, what).map_err(|m| self.cfg(m))
    }

    fn col3(&self, a: Field, b: Field, c: Field) -> Result<[(&'a [f64], Unit); 3]> {
        let data: &'a Columns = self.data;
        let get =
            |f| need(data, f).ok_or_else(|| self.cfg("internal: numeric column expected".into()));
        Ok([get(a)?, get(b)?, get(c)?])
    }

    /// The epochs, in GPS time.
    fn epochs(&mut self) -> Result<Vec<GpsTime>> {
        let (time_col, time_unit) = self
            .data
            .get(&Field::Time)
            .ok_or_else(|| self.cfg("no time column: map the field 'time'".into()))?;
        let week_i64 = match self.data.get(&Field::GpsWeek) {
            Some((ColumnData::I64(v), _)) => Some(v.as_slice()),
            _ => None,
        };
        let n = self.n();
        let mut epochs = Vec::with_capacity(n);
        // Seconds of week in one given week: the week advances where the time drops by
        // more than half a week (the rule of every seconds-of-week log).
        let mut clock = self.opts.gps_week.map(WeekRollover::new);
        let mut rollovers = Vec::new();
        for row in 0..n {
            let r = match (time_col, time_unit) {
                (ColumnData::Epochs(v), _) if v[row].is_none() => {
                    match self.opts.min_time {
                        // Dropped later with the other records before --min-time.
                        Some(m) => m.plus_seconds(-1.0),
                        None => {
                            return Err(Error::input(
                                Location::line(self.path, self.prep.lines[row]),
                                "time",
                                "the time is before the GPS epoch 1980-01-06 (a logger whose clock was not set yet); --min-time drops the records before a given time",
                            ))
                        }
                    }
                }
                (ColumnData::Epochs(v), _) => {
                    v[row].ok_or(crate::frames::time::TimeError::BadEpoch(String::new()))
                }
                (ColumnData::I64(v), Unit::UnixNanoseconds) => GpsTime::from_unix_ns(v[row]),
                (ColumnData::F64(v), Unit::GpsSecondsOfWeek) => match (week_i64, &mut clock) {
                    (Some(w), _) => GpsTime::from_week_sow(w[row], v[row]),
                    (None, Some(clock)) => clock.epoch(v[row]).map(|(t, rolled)| {
                        if rolled {
                            rollovers.push((self.prep.lines[row], clock.week()));
                        }
                        t
                    }),
                    (None, None) => {
                        return Err(self.cfg(
                            "times are GPS seconds of week but there is no gps_week column: give the week (--gps-week or --gps-date)".into(),
                        ))
                    }
                },
                _ => {
                    return Err(
                        self.cfg("internal: time column type does not match its unit".into())
                    )
                }
            };
            let loc = Location::line(self.path, self.prep.lines[row]);
            epochs.push(r.map_err(|e| Error::input(loc, "time", e.to_string()))?);
        }
        match time_unit {
            Unit::UnixSeconds | Unit::UnixNanoseconds | Unit::UtcIso => self.notes.push(
                "UTC/Unix times converted to GPS time with the leap-second table".to_string(),
            ),
            Unit::GpsSecondsOfWeek if week_i64.is_none() => self.notes.push(format!(
                "seconds of week placed in GPS week {}",
                self.opts.gps_week.unwrap_or_default()
            )),
            _ => {}
        }
        for (line, week) in rollovers {
            self.notes
                .push(format!("GPS week rollover to week {week} at line {line}"));
        }
        Ok(epochs)
    }

    /// Geodetic positions from geodetic, ECEF or mapping-frame columns.
    fn positions(&mut self) -> Result<Vec<Geodetic>> {
        let geo = self.group(&[Field::Lat, Field::Lon, Field::H], "geodetic position")?;
        let ecef = self.group(&[Field::EcefX, Field::EcefY, Field::EcefZ], "ECEF position")?;
        let enu = self.group(&[Field::E, Field::N, Field::U], "mapping-frame position")?;
        if [geo, ecef, enu].iter().filter(|&&b| b).count() != 1 {
            return Err(self.cfg(
                "map exactly one position: lat, lon, h (geodetic) or ecef_x, ecef_y, ecef_z or e, n, u (mapping frame)".into(),
            ));
        }
        let n = self.n();
        if geo {
            let [(lat, ul), (lon, uo), (h, _)] = self.col3(Field::Lat, Field::Lon, Field::H)?;
            return Ok((0..n)
                .map(|i| Geodetic {
                    lat_rad: angle(lat[i], ul),
                    lon_rad: angle(lon[i], uo),
                    h_m: h[i],
                })
                .collect());
        }
        if ecef {
            let [(x, _), (y, _), (z, _)] = self.col3(Field::EcefX, Field::EcefY, Field::EcefZ)?;
            self.notes
                .push("ECEF positions converted to WGS84 geodetic".into());
            return Ok((0..n)
                .map(|i| ecef_to_geodetic(&Vector3::new(x[i], y[i], z[i])))
                .collect());
        }
        let origin = self.opts.origin.ok_or_else(|| {
            self.cfg("positions are mapping-frame e, n, u: give the frame origin (--origin lat_deg,lon_deg,h_m)".into())
        })?;
        let frame = MappingFrame::new(origin);
        let [(e, _), (nn, _), (u, _)] = self.col3(Field::E, Field::N, Field::U)?;
        self.notes
            .push("mapping-frame ENU positions converted to WGS84 geodetic".into());
        Ok((0..n)
            .map(|i| frame.map_to_geodetic(&Vector3::new(e[i], nn[i], u[i])))
            .collect())
    }

    /// NED velocities from NED, ENU or ECEF columns, when mapped.
    fn velocities(&mut self, position: &[Geodetic]) -> Result<Option<Vec<Vector3<f64>>>> {
        let has = |f| self.data.contains_key(&f);
        if has(Field::Vd) && has(Field::Vu) {
            return Err(
                self.cfg("map either vd (NED velocity) or vu (ENU velocity), not both".into())
            );
        }
        let (ned, enu) = if has(Field::Vu) {
            (
                false,
                self.group(&[Field::Ve, Field::Vn, Field::Vu], "ENU velocity")?,
            )
        } else {
            (
                self.group(&[Field::Vn, Field::Ve, Field::Vd], "NED velocity")?,
                false,
            )
        };
        let ecef = self.group(
            &[Field::VxEcef, Field::VyEcef, Field::VzEcef],
            "ECEF velocity",
        )?;
        if (ned || enu) && ecef {
            return Err(self.cfg("map one velocity only (NED, ENU or ECEF)".into()));
        }
        let n = self.n();
        if ned {
            let [(vn, _), (ve, _), (vd, _)] = self.col3(Field::Vn, Field::Ve, Field::Vd)?;
            return Ok(Some(
                (0..n).map(|i| Vector3::new(vn[i], ve[i], vd[i])).collect(),
            ));
        }
        if enu {
            let [(ve, _), (vn, _), (vu, _)] = self.col3(Field::Ve, Field::Vn, Field::Vu)?;
            self.notes.push("ENU velocities converted to NED".into());
            return Ok(Some(
                (0..n).map(|i| Vector3::new(vn[i], ve[i], -vu[i])).collect(),
            ));
        }
        if ecef {
            let [(x, _), (y, _), (z, _)] =
                self.col3(Field::VxEcef, Field::VyEcef, Field::VzEcef)?;
            self.notes
                .push("ECEF velocities rotated to NED at each sample".into());
            return Ok(Some(
                (0..n)
                    .map(|i| {
                        ned_from_ecef(position[i].lat_rad, position[i].lon_rad)
                            * Vector3::new(x[i], y[i], z[i])
                    })
                    .collect(),
            ));
        }
        if has(Field::Vn) || has(Field::Ve) {
            return Err(
                self.cfg("velocity is incomplete: map vn, ve and vd (NED) or vu (ENU)".into())
            );
        }
        Ok(None)
    }

    /// Heading, pitch and roll (less a wander angle), or a quaternion, when mapped.
    fn attitude(&mut self) -> Result<Option<Vec<HeadingPitchRoll>>> {
        let hpr = self.group(&[Field::Heading, Field::Pitch, Field::Roll], "attitude")?;
        let quat = self.group(
            &[Field::Qw, Field::Qx, Field::Qy, Field::Qz],
            "quaternion attitude",
        )?;
        let wander = self.data.contains_key(&Field::Wander);
        match (hpr, quat) {
            (true, true) => {
                return Err(self.cfg(
                    "map one attitude: heading, pitch, roll or qw, qx, qy, qz, not both".into(),
                ))
            }
            (false, true) => return self.quaternions().map(Some),
            (false, false) if wander => {
                return Err(self.cfg("a wander angle needs the heading it applies to".into()))
            }
            (false, false) => return Ok(None),
            (true, false) => {}
        }
        let [(h, uh), (p, up), (r, ur)] = self.col3(Field::Heading, Field::Pitch, Field::Roll)?;
        let alpha = match need(self.data, Field::Wander) {
            Some((a, ua)) => {
                self.notes.push("true heading = platform heading − wander angle (wander-azimuth heading, as SBET)".into());
                Some((a, ua))
            }
            None => None,
        };
        Ok(Some(
            (0..self.n())
                .map(|i| {
                    let a = alpha.map_or(0.0, |(a, ua)| angle(a[i], ua));
                    HeadingPitchRoll::new(
                        crate::frames::rotation::wrap_pi(angle(h[i], uh) - a),
                        angle(p[i], up),
                        angle(r[i], ur),
                    )
                })
                .collect(),
        ))
    }

    /// Attitudes from unit quaternions in the map's frames; a norm off 1 by more than 1 %
    /// is an error naming the line.
    fn quaternions(&mut self) -> Result<Vec<HeadingPitchRoll>> {
        let frame = self.opts.map.quaternion_frame.unwrap_or_default();
        let get = |f| need(self.data, f).map(|c| c.0);
        let (Some(w), Some(x), Some(y), Some(z)) = (
            get(Field::Qw),
            get(Field::Qx),
            get(Field::Qy),
            get(Field::Qz),
        ) else {
            return Err(self.cfg("internal: numeric quaternion columns expected".into()));
        };
        let mut out = Vec::with_capacity(self.n());
        let (mut normalised, mut worst) = (0usize, 0.0f64);
        for i in 0..self.n() {
            let (q, deviation) = crate::frames::rotation::unit_quaternion(w[i], x[i], y[i], z[i])
                .map_err(|m| {
                Error::input(
                    Location::line(self.path, self.prep.lines[i]),
                    "quaternion",
                    m,
                )
            })?;
            if deviation > crate::frames::rotation::QUATERNION_NORM_NOTE {
                normalised += 1;
                worst = worst.max(deviation);
            }
            let nav_from_body = match frame {
                QuaternionFrame::FluEnu => crate::io::nav::mcap::messages::nav_from_flu_in_enu(&q),
                QuaternionFrame::FrdNed => q,
            };
            out.push(HeadingPitchRoll::from_nav_from_body(
                &nav_from_body.to_rotation_matrix().into_inner(),
            ));
        }
        if normalised > 0 {
            self.notes.push(format!(
                "warning: {normalised} quaternions normalised (|q| - 1 up to {worst:.2e})"
            ));
        }
        self.notes.push(format!(
            "attitude from quaternions ({}{})",
            frame.as_str(),
            if frame == QuaternionFrame::FluEnu {
                ": body FLU in an ENU world, as ROS; R_b'^l' = S R(q) D"
            } else {
                ": R_b'^l' itself"
            }
        ));
        Ok(out)
    }

    /// Gyro rates in rad/s, when mapped.
    fn gyro(&self) -> Result<Option<Vec<Vector3<f64>>>> {
        if !self.group(&[Field::Wx, Field::Wy, Field::Wz], "gyro rates")? {
            return Ok(None);
        }
        let [(x, ux), (y, uy), (z, uz)] = self.col3(Field::Wx, Field::Wy, Field::Wz)?;
        let k = |u: Unit| {
            if u == Unit::DegreesPerSecond {
                std::f64::consts::PI / 180.0
            } else {
                1.0
            }
        };
        Ok(Some(
            (0..self.n())
                .map(|i| Vector3::new(x[i] * k(ux), y[i] * k(uy), z[i] * k(uz)))
                .collect(),
        ))
    }
}

fn build(path: &Path, prep: &Prepared, data: Columns, opts: &CsvOptions) -> Result<Trajectory> {
    let mut b = Builder {
        path,
        prep,
        data: &data,
        opts,
        notes: prep.format_note.iter().cloned().collect(),
    };
    let epochs = b.epochs()?;
    let position = b.positions()?;
    let velocity_ned_mps = b.velocities(&position)?;
    let columns = crate::trajectory::Columns {
        epochs,
        position,
        velocity_ned_mps,
        attitude: b.attitude()?,
        gyro_radps: b.gyro()?,
    };
    let lines = SampleLocator::Lines(prep.lines.clone());
    Trajectory::new(path, lines, columns, b.notes)
}

/// The header of a trajectory CSV in the product's canonical column names (read back
/// without a column map).
pub const CANONICAL_HEADER: &str =
    "t_gps_s,lat_deg,lon_deg,h_m,vn_mps,ve_mps,vd_mps,heading_deg,pitch_deg,roll_deg,wx_radps,wy_radps,wz_radps";

/// One row of a canonical trajectory CSV (1e-12 deg, 1 µm, 1 µm/s, 1e-9 deg, 11 digits of rate).
pub fn canonical_row(
    t: crate::frames::GpsTime,
    p: &Geodetic,
    v_ned_mps: &Vector3<f64>,
    a: &HeadingPitchRoll,
    w_radps: &Vector3<f64>,
) -> String {
    format!(
        "{},{:.12},{:.12},{:.6},{:.6},{:.6},{:.6},{:.9},{:.9},{:.9},{:.10e},{:.10e},{:.10e}",
        t.to_gps_seconds_string(),
        p.lat_rad.to_degrees(),
        p.lon_rad.to_degrees(),
        p.h_m,
        v_ned_mps[0],
        v_ned_mps[1],
        v_ned_mps[2],
        a.heading_rad.to_degrees(),
        a.pitch_rad.to_degrees(),
        a.roll_rad.to_degrees(),
        w_radps[0],
        w_radps[1],
        w_radps[2]
    )
}
