//! Column maps: which file column feeds which trajectory field, in which unit.
//!
//! A map comes from CLI text (`time=log_time_ns:unix_ns,lat=latitude_deg,…`), from a
//! TOML file (a `[columns]` table whose values are `"column"`, `"column:unit"` or
//! `{ column = "…", unit = "…" }`, plus optional `delimiter`, `comment`, `header`,
//! `names`), or, when none is given, from the product's canonical column names
//! (`t_gps_s`, `lat_deg`, `vn_mps`, `heading_deg`, `wx_radps`, …).
//!
//! A unit comes from the map or from the column name's suffix (`_deg`, `_rad`, `_m`,
//! `_mps`, `_radps`, `_degps`, `t_gps_s`, `_sow_s`, `_unix_s`, `_unix_ns`, `_utc`);
//! a column whose unit is neither given nor evident from its name is refused.
//!
//! Fields and their frames (docs/CONVENTIONS.md):
//! - `time` (gps_s | gps_sow | utc_iso | unix_s | unix_ns), `gps_week` (week);
//! - position: geodetic `lat`, `lon` (deg | rad), `h` (m, ellipsoidal); or ECEF
//!   `ecef_x`, `ecef_y`, `ecef_z` (m); or mapping-frame `e`, `n`, `u` (m, needs the origin);
//! - velocity (optional): NED `vn`, `ve`, `vd`; or local ENU `ve`, `vn`, `vu`; or ECEF
//!   `vx_ecef`, `vy_ecef`, `vz_ecef` (m/s);
//! - attitude (optional): `heading`, `pitch`, `roll` of R_b'^l' (deg | rad), with an
//!   optional `wander` angle α (deg | rad) when the heading is a wander-azimuth platform
//!   heading (an SBET decoded to text: true heading = platform heading − α); or a unit
//!   quaternion `qw`, `qx`, `qy`, `qz` (any column order; unitless) whose frames are
//!   named by the map's `quaternion_frame`: `flu-enu` (default; the body FLU in an ENU
//!   world, as ROS REP 103, TUM and EuRoC logs) or `frd-ned` (R_b'^l' itself);
//! - gyro rates (optional): `wx`, `wy`, `wz` in b' (rad/s | deg/s).

use crate::error::{Error, Result};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// A unit a column can carry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    GpsSeconds,
    GpsSecondsOfWeek,
    GpsWeek,
    UtcIso,
    UnixSeconds,
    UnixNanoseconds,
    Degrees,
    Radians,
    Metres,
    MetresPerSecond,
    RadiansPerSecond,
    DegreesPerSecond,
    /// A pure number (quaternion components).
    Unitless,
}

/// The frames of a quaternion attitude column set.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum QuaternionFrame {
    /// The body FLU (x forward, y left, z up) in an ENU world (ROS REP 103, TUM, EuRoC).
    #[default]
    FluEnu,
    /// The body FRD in NED: the quaternion of R_b'^l' itself.
    FrdNed,
}

impl QuaternionFrame {
    /// From `flu-enu` / `frd-ned`.
    pub fn parse(text: &str) -> Option<Self> {
        match text.trim().to_ascii_lowercase().replace('_', "-").as_str() {
            "flu-enu" | "ros" => Some(QuaternionFrame::FluEnu),
            "frd-ned" => Some(QuaternionFrame::FrdNed),
            _ => None,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            QuaternionFrame::FluEnu => "flu-enu",
            QuaternionFrame::FrdNed => "frd-ned",
        }
    }
}

impl Unit {
    /// From the unit names used in maps.
    pub fn parse(text: &str) -> Option<Unit> {
        Some(
            match text.trim().to_ascii_lowercase().replace('-', "_").as_str() {
                "gps_s" | "gps" => Unit::GpsSeconds,
                "gps_sow" | "sow" | "sow_s" => Unit::GpsSecondsOfWeek,
                "week" | "gps_week" => Unit::GpsWeek,
                "utc_iso" | "utc" | "iso" | "iso8601" => Unit::UtcIso,
                "unix_s" | "unix" => Unit::UnixSeconds,
                "unix_ns" => Unit::UnixNanoseconds,
                "deg" | "degree" | "degrees" => Unit::Degrees,
                "rad" | "radian" | "radians" => Unit::Radians,
                "m" | "metre" | "meter" | "metres" | "meters" => Unit::Metres,
                "mps" | "m/s" => Unit::MetresPerSecond,
                "radps" | "rad/s" => Unit::RadiansPerSecond,
                "degps" | "deg/s" => Unit::DegreesPerSecond,
                "1" | "unitless" | "none" => Unit::Unitless,
                _ => return None,
            },
        )
    }

    /// The unit evident from a column name, if any.
    pub fn from_column_name(name: &str) -> Option<Unit> {
        let n = name.trim().to_ascii_lowercase();
        // Bracketed units as in EuRoC headers: "v_x [m s^-1]".
        let bracket = n
            .rsplit_once('[')
            .and_then(|(_, u)| u.strip_suffix(']'))
            .map(|u| u.trim().to_string());
        if let Some(u) = bracket {
            return match u.as_str() {
                "m" => Some(Unit::Metres),
                "ns" => Some(Unit::UnixNanoseconds),
                "" => Some(Unit::Unitless),
                "m s^-1" | "m/s" => Some(Unit::MetresPerSecond),
                "rad s^-1" | "rad/s" => Some(Unit::RadiansPerSecond),
                "deg" => Some(Unit::Degrees),
                "rad" => Some(Unit::Radians),
                _ => None,
            };
        }
        let ends = |s: &str| n == s.trim_start_matches('_') || n.ends_with(s);
        if ends("_unix_ns") {
            Some(Unit::UnixNanoseconds)
        } else if ends("_unix_s") {
            Some(Unit::UnixSeconds)
        } else if ends("_sow_s") || ends("_sow") {
            Some(Unit::GpsSecondsOfWeek)
        } else if n == "t_gps_s" || ends("_gps_s") {
            Some(Unit::GpsSeconds)
        } else if n == "gps_week" || ends("_gps_week") {
            Some(Unit::GpsWeek)
        } else if ends("_utc") || ends("_iso") {
            Some(Unit::UtcIso)
        } else if ends("_degps") {
            Some(Unit::DegreesPerSecond)
        } else if ends("_radps") {
            Some(Unit::RadiansPerSecond)
        } else if ends("_mps") {
            Some(Unit::MetresPerSecond)
        } else if ends("_deg") {
            Some(Unit::Degrees)
        } else if ends("_rad") {
            Some(Unit::Radians)
        } else if ends("_m") {
            Some(Unit::Metres)
        } else {
            None
        }
    }

    fn name(self) -> &'static str {
        match self {
            Unit::GpsSeconds => "gps_s",
            Unit::GpsSecondsOfWeek => "gps_sow",
            Unit::GpsWeek => "week",
            Unit::UtcIso => "utc_iso",
            Unit::UnixSeconds => "unix_s",
            Unit::UnixNanoseconds => "unix_ns",
            Unit::Degrees => "deg",
            Unit::Radians => "rad",
            Unit::Metres => "m",
            Unit::MetresPerSecond => "mps",
            Unit::RadiansPerSecond => "radps",
            Unit::DegreesPerSecond => "degps",
            Unit::Unitless => "1",
        }
    }
}

/// The fields of a trajectory record.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Field {
    Time,
    GpsWeek,
    Lat,
    Lon,
    H,
    EcefX,
    EcefY,
    EcefZ,
    E,
    N,
    U,
    Vn,
    Ve,
    Vd,
    Vu,
    VxEcef,
    VyEcef,
    VzEcef,
    Heading,
    Pitch,
    Roll,
    Wx,
    Wy,
    Wz,
    Qw,
    Qx,
    Qy,
    Qz,
    Wander,
}

impl Field {
    pub const ALL: [Field; 29] = [
        Field::Time,
        Field::GpsWeek,
        Field::Lat,
        Field::Lon,
        Field::H,
        Field::EcefX,
        Field::EcefY,
        Field::EcefZ,
        Field::E,
        Field::N,
        Field::U,
        Field::Vn,
        Field::Ve,
        Field::Vd,
        Field::Vu,
        Field::VxEcef,
        Field::VyEcef,
        Field::VzEcef,
        Field::Heading,
        Field::Pitch,
        Field::Roll,
        Field::Wx,
        Field::Wy,
        Field::Wz,
        Field::Qw,
        Field::Qx,
        Field::Qy,
        Field::Qz,
        Field::Wander,
    ];

    pub fn key(self) -> &'static str {
        match self {
            Field::Time => "time",
            Field::GpsWeek => "gps_week",
            Field::Lat => "lat",
            Field::Lon => "lon",
            Field::H => "h",
            Field::EcefX => "ecef_x",
            Field::EcefY => "ecef_y",
            Field::EcefZ => "ecef_z",
            Field::E => "e",
            Field::N => "n",
            Field::U => "u",
            Field::Vn => "vn",
            Field::Ve => "ve",
            Field::Vd => "vd",
            Field::Vu => "vu",
            Field::VxEcef => "vx_ecef",
            Field::VyEcef => "vy_ecef",
            Field::VzEcef => "vz_ecef",
            Field::Heading => "heading",
            Field::Pitch => "pitch",
            Field::Roll => "roll",
            Field::Wx => "wx",
            Field::Wy => "wy",
            Field::Wz => "wz",
            Field::Qw => "qw",
            Field::Qx => "qx",
            Field::Qy => "qy",
            Field::Qz => "qz",
            Field::Wander => "wander",
        }
    }

    pub fn parse(key: &str) -> Option<Field> {
        Field::ALL.iter().copied().find(|f| f.key() == key.trim())
    }

    /// The sets of fields that make a whole quantity (a position, a velocity, an attitude).
    const SETS: [&'static [Field]; 12] = [
        &[Field::Time],
        &[Field::GpsWeek],
        &[Field::Lat, Field::Lon, Field::H],
        &[Field::EcefX, Field::EcefY, Field::EcefZ],
        &[Field::E, Field::N, Field::U],
        &[Field::Vn, Field::Ve, Field::Vd],
        &[Field::Ve, Field::Vn, Field::Vu],
        &[Field::VxEcef, Field::VyEcef, Field::VzEcef],
        &[Field::Heading, Field::Pitch, Field::Roll],
        &[Field::Qw, Field::Qx, Field::Qy, Field::Qz],
        &[Field::Wx, Field::Wy, Field::Wz],
        &[Field::Wander],
    ];

    /// What the field is part of: a map naming one field of a kind (a position, a
    /// velocity, an attitude) decides that kind; the others are still detected by name.
    fn kind(self) -> u8 {
        match self {
            Field::Time => 0,
            Field::GpsWeek => 1,
            Field::Lat | Field::Lon | Field::H => 2,
            Field::EcefX | Field::EcefY | Field::EcefZ | Field::E | Field::N | Field::U => 2,
            Field::Vn | Field::Ve | Field::Vd | Field::Vu => 3,
            Field::VxEcef | Field::VyEcef | Field::VzEcef => 3,
            Field::Heading | Field::Pitch | Field::Roll => 4,
            Field::Qw | Field::Qx | Field::Qy | Field::Qz => 4,
            Field::Wx | Field::Wy | Field::Wz => 5,
            Field::Wander => 6,
        }
    }

    /// The units this field accepts.
    pub fn accepts(self) -> &'static [Unit] {
        use Unit::*;
        match self {
            Field::Time => &[
                GpsSeconds,
                GpsSecondsOfWeek,
                UtcIso,
                UnixSeconds,
                UnixNanoseconds,
            ],
            Field::GpsWeek => &[GpsWeek],
            Field::Lat
            | Field::Lon
            | Field::Heading
            | Field::Pitch
            | Field::Roll
            | Field::Wander => &[Degrees, Radians],
            Field::Qw | Field::Qx | Field::Qy | Field::Qz => &[Unitless],
            Field::H
            | Field::EcefX
            | Field::EcefY
            | Field::EcefZ
            | Field::E
            | Field::N
            | Field::U => &[Metres],
            Field::Vn
            | Field::Ve
            | Field::Vd
            | Field::Vu
            | Field::VxEcef
            | Field::VyEcef
            | Field::VzEcef => &[MetresPerSecond],
            Field::Wx | Field::Wy | Field::Wz => &[RadiansPerSecond, DegreesPerSecond],
        }
    }

    /// Canonical column names recognised without a map.
    fn canonical_names(self) -> &'static [&'static str] {
        match self {
            Field::Time => &[
                "t_gps_s",
                "gps_sow_s",
                "t_utc",
                "t_unix_s",
                "t_unix_ns",
                "timestamp [ns]",
            ],
            Field::GpsWeek => &["gps_week"],
            Field::Lat => &["lat_deg", "lat_rad", "latitude_deg", "latitude_rad"],
            Field::Lon => &["lon_deg", "lon_rad", "longitude_deg", "longitude_rad"],
            Field::H => &["h_m", "height_m", "altitude_m"],
            Field::EcefX => &["ecef_x_m", "x_ecef_m"],
            Field::EcefY => &["ecef_y_m", "y_ecef_m"],
            Field::EcefZ => &["ecef_z_m", "z_ecef_m"],
            Field::E => &["e_m", "p_RS_R_x [m]"],
            Field::N => &["n_m", "p_RS_R_y [m]"],
            Field::U => &["u_m", "p_RS_R_z [m]"],
            Field::Vn => &["vn_mps", "v_RS_R_y [m s^-1]"],
            Field::Ve => &["ve_mps", "v_RS_R_x [m s^-1]"],
            Field::Vd => &["vd_mps"],
            Field::Vu => &["vu_mps", "v_RS_R_z [m s^-1]"],
            Field::VxEcef => &["vx_ecef_mps"],
            Field::VyEcef => &["vy_ecef_mps"],
            Field::VzEcef => &["vz_ecef_mps"],
            Field::Heading => &["heading_deg", "heading_rad"],
            Field::Pitch => &["pitch_deg", "pitch_rad"],
            Field::Roll => &["roll_deg", "roll_rad"],
            Field::Wx => &["wx_radps", "wx_degps"],
            Field::Wy => &["wy_radps", "wy_degps"],
            Field::Wz => &["wz_radps", "wz_degps"],
            Field::Qw => &["qw", "q_w", "q_RS_w []"],
            Field::Qx => &["qx", "q_x", "q_RS_x []"],
            Field::Qy => &["qy", "q_y", "q_RS_y []"],
            Field::Qz => &["qz", "q_z", "q_RS_z []"],
            Field::Wander => &["wander_deg", "wander_rad"],
        }
    }
}

/// One mapped column: the file's column name and, when given, its unit.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ColumnSpec {
    pub column: String,
    pub unit: Option<Unit>,
}

/// A column map plus the table-format options a map file may carry.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ColumnMap {
    pub fields: BTreeMap<Field, ColumnSpec>,
    pub delimiter: Option<String>,
    pub comment: Option<String>,
    /// Column names for a file without a header line.
    pub names: Option<Vec<String>>,
    /// The frames of `qw, qx, qy, qz` (default FLU in ENU).
    pub quaternion_frame: Option<QuaternionFrame>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum SpecToml {
    Text(String),
    Table {
        column: String,
        unit: Option<String>,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MapToml {
    delimiter: Option<String>,
    comment: Option<String>,
    header: Option<bool>,
    names: Option<Vec<String>>,
    quaternion_frame: Option<String>,
    #[serde(default)]
    columns: BTreeMap<String, SpecToml>,
}

fn parse_spec(key: &str, text: &str, unit: Option<&str>) -> Result<(Field, ColumnSpec)> {
    let field = Field::parse(key).ok_or_else(|| {
        Error::Config(format!(
            "unknown field '{key}' in the column map (fields: {})",
            Field::ALL.map(Field::key).join(", ")
        ))
    })?;
    let (column, unit_text) = match unit {
        Some(u) => (text.trim(), Some(u)),
        None => match text.rsplit_once(':') {
            Some((c, u)) => (c.trim(), Some(u)),
            None => (text.trim(), None),
        },
    };
    let unit = match unit_text {
        Some(u) => Some(Unit::parse(u).ok_or_else(|| {
            Error::Config(format!(
                "unknown unit '{u}' for field '{key}' in the column map (units of '{key}': {})",
                field
                    .accepts()
                    .iter()
                    .map(|u| u.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?),
        None => None,
    };
    Ok((
        field,
        ColumnSpec {
            column: column.to_string(),
            unit,
        },
    ))
}

impl ColumnMap {
    /// Parses CLI text: `field=column[:unit],…`.
    pub fn parse_cli(text: &str) -> Result<Self> {
        let mut map = ColumnMap::default();
        for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (key, value) = item.split_once('=').ok_or_else(|| {
                Error::Config(format!(
                    "column map entry '{item}' is not field=column[:unit]"
                ))
            })?;
            let (f, spec) = parse_spec(key, value, None)?;
            map.fields.insert(f, spec);
        }
        Ok(map)
    }

    /// Parses a TOML map file.
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        let text = crate::io::text::read_small_text(
            path,
            crate::io::text::MAX_SETTINGS_BYTES,
            "a column map",
        )?;
        let parsed: MapToml = toml::from_str(&text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].lines().count().max(1))
                .unwrap_or(1);
            Error::input_at(
                crate::error::Location::line(path, line),
                e.message().to_string(),
            )
        })?;
        let quaternion_frame = match parsed.quaternion_frame.as_deref() {
            None => None,
            Some(t) => Some(QuaternionFrame::parse(t).ok_or_else(|| {
                Error::input_at(
                    crate::error::Location::file(path),
                    format!("quaternion_frame = '{t}': expected 'flu-enu' or 'frd-ned'"),
                )
            })?),
        };
        let mut map = ColumnMap {
            delimiter: parsed.delimiter,
            comment: parsed.comment,
            names: parsed.names,
            quaternion_frame,
            ..Default::default()
        };
        if parsed.header == Some(false) && map.names.is_none() {
            return Err(Error::input_at(
                crate::error::Location::file(path),
                "header = false needs names = [...] to name the columns",
            ));
        }
        for (key, spec) in parsed.columns {
            let (f, s) = match spec {
                SpecToml::Text(t) => parse_spec(&key, &t, None),
                SpecToml::Table { column, unit } => parse_spec(&key, &column, unit.as_deref()),
            }
            .map_err(|e| Error::input_at(crate::error::Location::file(path), e.to_string()))?;
            map.fields.insert(f, s);
        }
        Ok(map)
    }

    /// Adds `other`'s entries over this map's (CLI flags over a map file).
    pub fn merged_with(mut self, other: ColumnMap) -> Self {
        self.fields.extend(other.fields);
        self.delimiter = other.delimiter.or(self.delimiter);
        self.comment = other.comment.or(self.comment);
        self.names = other.names.or(self.names);
        self.quaternion_frame = other.quaternion_frame.or(self.quaternion_frame);
        self
    }

    /// Completes the map from a header: every kind of field the map does not name is taken
    /// from the canonical column names present in the header; then every mapped column must exist and carry a known unit
    /// accepted by its field. Returns (field, column index, unit).
    pub fn resolve(
        &self,
        header: &[String],
    ) -> std::result::Result<Vec<(Field, usize, Unit)>, String> {
        let mut fields = self.fields.clone();
        // A partial map overrides only what it names: every other kind of field is still
        // taken from the canonical column names, from columns the map does not use.
        let mapped_kinds: Vec<u8> = self.fields.keys().map(|f| f.kind()).collect();
        let mut found = BTreeMap::new();
        for f in Field::ALL {
            if mapped_kinds.contains(&f.kind()) {
                continue;
            }
            let used = |n: &str| self.fields.values().any(|s| s.column == n);
            if let Some(name) = f
                .canonical_names()
                .iter()
                .find(|n| !used(n) && header.iter().any(|h| h == *n))
            {
                found.insert(
                    f,
                    ColumnSpec {
                        column: name.to_string(),
                        unit: None,
                    },
                );
            }
        }
        if !self.fields.is_empty() {
            // Beside a map, only whole sets are added (roll and pitch columns without a
            // heading are not an attitude the map forgot), and a wander angle only to an
            // attitude.
            let have: Vec<Field> = found.keys().copied().collect();
            let whole = |f: Field| {
                Field::SETS
                    .iter()
                    .any(|set| set.contains(&f) && set.iter().all(|g| have.contains(g)))
            };
            found.retain(|f, _| whole(*f));
            let attitude = |k: &Field| k.kind() == Field::Heading.kind();
            if !self.fields.keys().chain(found.keys()).any(attitude) {
                found.remove(&Field::Wander);
            }
        }
        fields.extend(found);
        // The EuRoC ground truth's `#timestamp, p_RS_R_x [m], …`: nanoseconds since the
        // Unix epoch, though its header does not say so.
        let euroc = header.iter().any(|h| h == "p_RS_R_x [m]");
        if euroc && !fields.contains_key(&Field::Time) && header.iter().any(|h| h == "timestamp") {
            fields.insert(
                Field::Time,
                ColumnSpec {
                    column: "timestamp".into(),
                    unit: Some(Unit::UnixNanoseconds),
                },
            );
        }
        let mut out = Vec::with_capacity(fields.len());
        for (f, spec) in &fields {
            let idx = header
                .iter()
                .position(|h| h == &spec.column)
                .ok_or_else(|| {
                    format!(
                        "column '{}' (for field '{}') is not in the file; its columns are: {}",
                        spec.column,
                        f.key(),
                        header.join(", ")
                    )
                })?;
            let unitless = (f.accepts() == [Unit::Unitless]).then_some(Unit::Unitless);
            let unit = spec.unit.or_else(|| Unit::from_column_name(&spec.column)).or(unitless).ok_or_else(|| {
                format!(
                    "the unit of column '{}' (field '{}') is unknown: name it with a unit suffix or give it in the map, e.g. {}={}:{}",
                    spec.column,
                    f.key(),
                    f.key(),
                    spec.column,
                    f.accepts()[0].name()
                )
            })?;
            if !f.accepts().contains(&unit) {
                return Err(format!(
                    "column '{}' has unit '{}', which field '{}' does not accept (accepted: {})",
                    spec.column,
                    unit.name(),
                    f.key(),
                    f.accepts()
                        .iter()
                        .map(|u| u.name())
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
            out.push((*f, idx, unit));
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_from_names_and_refusal_of_unknown() {
        assert_eq!(Unit::from_column_name("lat_deg"), Some(Unit::Degrees));
        assert_eq!(Unit::from_column_name("latitude_rad"), Some(Unit::Radians));
        assert_eq!(Unit::from_column_name("t_gps_s"), Some(Unit::GpsSeconds));
        assert_eq!(
            Unit::from_column_name("time_s_gps_sow"),
            Some(Unit::GpsSecondsOfWeek)
        );
        assert_eq!(
            Unit::from_column_name("wx_radps"),
            Some(Unit::RadiansPerSecond)
        );
        assert_eq!(Unit::from_column_name("p_RS_R_x [m]"), Some(Unit::Metres));
        assert_eq!(Unit::from_column_name("latitude"), None);
        assert_eq!(
            Unit::from_column_name("log_time_ns"),
            None,
            "ns since what? refused"
        );
    }

    #[test]
    fn cli_map_and_resolution() {
        let m = ColumnMap::parse_cli(
            "time=log_time_ns:unix_ns, lat=latitude_deg,lon=longitude_deg,h=altitude_m",
        )
        .unwrap();
        let header: Vec<String> = ["log_time_ns", "latitude_deg", "longitude_deg", "altitude_m"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let r = m.resolve(&header).unwrap();
        assert!(r.contains(&(Field::Time, 0, Unit::UnixNanoseconds)));
        assert!(r.contains(&(Field::H, 3, Unit::Metres)));
        let bad = ColumnMap::parse_cli("time=log_time_ns").unwrap();
        let e = bad.resolve(&header).unwrap_err();
        assert!(e.contains("unit of column 'log_time_ns'"), "{e}");
        let missing = ColumnMap::parse_cli("time=t:gps_s").unwrap();
        assert!(missing.resolve(&header).unwrap_err().contains("'t'"));
        assert!(ColumnMap::parse_cli("speed=x").is_err());
        assert!(ColumnMap::parse_cli("lat=x:furlongs").is_err());
    }

    #[test]
    fn canonical_names_need_no_map() {
        let header: Vec<String> = [
            "t_gps_s",
            "lat_deg",
            "lon_deg",
            "h_m",
            "heading_deg",
            "extra",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let r = ColumnMap::default().resolve(&header).unwrap();
        assert_eq!(r.len(), 5);
    }
}
