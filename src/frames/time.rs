//! Time scales: GPS time, GPS week + seconds of week, UTC and Unix time.
//!
//! The product's time scale is GPS time (docs/CONVENTIONS.md §1). An epoch is held as
//! an integer count of nanoseconds since the GPS epoch 1980-01-06T00:00:00 (GPS), so
//! that no microsecond is ever lost to the rounding of a large f64; arithmetic inside
//! a block is done in f64 seconds relative to a reference epoch ([`GpsTime::seconds_since`]).
//!
//! UTC and Unix inputs are converted with the leap-second table [`LEAP_SECONDS`]:
//! `t_gps = t_unix − 315 964 800 s + (GPS − UTC)`, where GPS − UTC is 18 s since
//! 2017-01-01. Times before 1980-01-06 are refused; dates after the last table entry
//! use the last offset (no leap second has been announced after 2017-01-01).

use chrono::{DateTime, NaiveDate, NaiveDateTime, Utc};

/// Nanoseconds per second.
const NS_PER_S: i64 = 1_000_000_000;
/// Seconds in a GPS week.
pub const SECONDS_PER_WEEK: i64 = 604_800;
/// Unix time of the GPS epoch 1980-01-06T00:00:00 UTC (GPS − UTC was 0 then).
pub const GPS_EPOCH_UNIX_S: i64 = 315_964_800;

/// UTC dates (Unix seconds at 00:00:00 UTC) from which GPS − UTC takes the given value (s).
/// Source: IERS Bulletin C / the U.S. Naval Observatory leap-second list.
pub const LEAP_SECONDS: [(i64, i64); 18] = [
    (362_793_600, 1),    // 1981-07-01
    (394_329_600, 2),    // 1982-07-01
    (425_865_600, 3),    // 1983-07-01
    (489_024_000, 4),    // 1985-07-01
    (567_993_600, 5),    // 1988-01-01
    (631_152_000, 6),    // 1990-01-01
    (662_688_000, 7),    // 1991-01-01
    (709_948_800, 8),    // 1992-07-01
    (741_484_800, 9),    // 1993-07-01
    (773_020_800, 10),   // 1994-07-01
    (820_454_400, 11),   // 1996-01-01
    (867_715_200, 12),   // 1997-07-01
    (915_148_800, 13),   // 1999-01-01
    (1_136_073_600, 14), // 2006-01-01
    (1_230_768_000, 15), // 2009-01-01
    (1_341_100_800, 16), // 2012-07-01
    (1_435_708_800, 17), // 2015-07-01
    (1_483_228_800, 18), // 2017-01-01
];

/// GPS − UTC in whole seconds at a UTC instant given as Unix seconds.
pub fn gps_minus_utc_s(unix_s: i64) -> i64 {
    LEAP_SECONDS
        .iter()
        .rev()
        .find(|(from, _)| unix_s >= *from)
        .map_or(0, |(_, offset)| *offset)
}

/// An epoch in GPS time: nanoseconds since 1980-01-06T00:00:00 GPS.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct GpsTime {
    ns: i64,
}

/// Errors of time conversion (a value that cannot be an epoch).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TimeError {
    #[error("time value {0} is not finite")]
    NotFinite(f64),
    #[error("time {0} is before the GPS epoch 1980-01-06 or too far in the future")]
    OutOfRange(String),
    #[error("seconds of week {0} outside [0, 604800)")]
    BadSecondsOfWeek(f64),
    #[error("cannot parse '{0}' as an ISO-8601 UTC time (e.g. 2021-03-22T15:03:38.8Z)")]
    BadIso(String),
    #[error("cannot read '{0}' as an epoch: give continuous GPS seconds (1300000000.5), WEEK:SOW (2200:300000.25) or ISO-8601 UTC (2021-03-22T15:03:38.8Z)")]
    BadEpoch(String),
}

impl GpsTime {
    /// The GPS epoch itself.
    pub const EPOCH: GpsTime = GpsTime { ns: 0 };

    /// From integer nanoseconds since the GPS epoch.
    pub const fn from_ns(ns: i64) -> Self {
        GpsTime { ns }
    }

    /// Nanoseconds since the GPS epoch.
    pub const fn ns(self) -> i64 {
        self.ns
    }

    /// From continuous GPS seconds (rounded to the nanosecond).
    pub fn from_gps_seconds(t_gps_s: f64) -> Result<Self, TimeError> {
        if !t_gps_s.is_finite() {
            return Err(TimeError::NotFinite(t_gps_s));
        }
        // 2^63 ns ≈ 292 years; refuse negative and absurd values.
        if !(0.0..=9.0e9).contains(&t_gps_s) {
            return Err(TimeError::OutOfRange(format!("{t_gps_s} GPS s")));
        }
        let whole = t_gps_s.floor();
        let frac_ns = ((t_gps_s - whole) * 1e9).round() as i64;
        Ok(GpsTime {
            ns: whole as i64 * NS_PER_S + frac_ns,
        })
    }

    /// From GPS week and seconds of week.
    pub fn from_week_sow(week: i64, sow_s: f64) -> Result<Self, TimeError> {
        if !sow_s.is_finite() {
            return Err(TimeError::NotFinite(sow_s));
        }
        if !(0.0..SECONDS_PER_WEEK as f64 + 1e-6).contains(&sow_s) {
            return Err(TimeError::BadSecondsOfWeek(sow_s));
        }
        if !(0..=15_000).contains(&week) {
            return Err(TimeError::OutOfRange(format!("GPS week {week}")));
        }
        let whole = sow_s.floor();
        let frac_ns = ((sow_s - whole) * 1e9).round() as i64;
        Ok(GpsTime {
            ns: (week * SECONDS_PER_WEEK + whole as i64) * NS_PER_S + frac_ns,
        })
    }

    /// From a UTC instant given as Unix nanoseconds.
    pub fn from_unix_ns(unix_ns: i64) -> Result<Self, TimeError> {
        let unix_s = unix_ns.div_euclid(NS_PER_S);
        if unix_s < GPS_EPOCH_UNIX_S {
            return Err(TimeError::OutOfRange(format!("Unix {unix_ns} ns")));
        }
        let leap = gps_minus_utc_s(unix_s);
        Ok(GpsTime {
            ns: unix_ns - GPS_EPOCH_UNIX_S * NS_PER_S + leap * NS_PER_S,
        })
    }

    /// From a UTC instant given as Unix seconds (f64, rounded to the nanosecond).
    pub fn from_unix_seconds(unix_s: f64) -> Result<Self, TimeError> {
        if !unix_s.is_finite() {
            return Err(TimeError::NotFinite(unix_s));
        }
        if !(0.0..=9.0e9).contains(&unix_s) {
            return Err(TimeError::OutOfRange(format!("Unix {unix_s} s")));
        }
        let whole = unix_s.floor();
        let frac_ns = ((unix_s - whole) * 1e9).round() as i64;
        Self::from_unix_ns(whole as i64 * NS_PER_S + frac_ns)
    }

    /// From a chrono UTC date-time.
    pub fn from_utc(t: DateTime<Utc>) -> Result<Self, TimeError> {
        let ns = t
            .timestamp_nanos_opt()
            .ok_or_else(|| TimeError::OutOfRange(t.to_rfc3339()))?;
        Self::from_unix_ns(ns)
    }

    /// Parses an ISO-8601 / RFC 3339 UTC time: `2021-03-22T15:03:38.8Z`, with `T` or a
    /// space, with or without `Z`, or with an explicit offset (`+02:00`).
    pub fn parse_utc_iso(text: &str) -> Result<Self, TimeError> {
        let s = text.trim();
        if let Ok(t) = DateTime::parse_from_rfc3339(s) {
            return Self::from_utc(t.with_timezone(&Utc));
        }
        let s_no_z = s.strip_suffix('Z').unwrap_or(s);
        for fmt in [
            "%Y-%m-%dT%H:%M:%S%.f",
            "%Y-%m-%d %H:%M:%S%.f",
            "%Y/%m/%d %H:%M:%S%.f",
        ] {
            if let Ok(t) = NaiveDateTime::parse_from_str(s_no_z, fmt) {
                return Self::from_utc(t.and_utc());
            }
        }
        Err(TimeError::BadIso(text.to_string()))
    }

    /// Start of a GPS week given a UTC calendar date inside it.
    pub fn week_of_date(date: NaiveDate) -> Result<i64, TimeError> {
        let t = date
            .and_hms_opt(12, 0, 0)
            .ok_or_else(|| TimeError::OutOfRange(date.to_string()))?
            .and_utc();
        Ok(Self::from_utc(t)?.week())
    }

    /// GPS week number.
    pub fn week(self) -> i64 {
        self.ns.div_euclid(SECONDS_PER_WEEK * NS_PER_S)
    }

    /// Seconds of the GPS week.
    pub fn seconds_of_week(self) -> f64 {
        let rem = self.ns.rem_euclid(SECONDS_PER_WEEK * NS_PER_S);
        (rem / NS_PER_S) as f64 + (rem % NS_PER_S) as f64 * 1e-9
    }

    /// Continuous GPS seconds (f64: resolution ≈ 0.2 µs at present dates; for
    /// arithmetic prefer [`GpsTime::seconds_since`]).
    pub fn gps_seconds(self) -> f64 {
        (self.ns / NS_PER_S) as f64 + (self.ns % NS_PER_S) as f64 * 1e-9
    }

    /// UTC as Unix nanoseconds (through the leap-second table).
    pub fn to_unix_ns(self) -> i64 {
        // Find the offset that is self-consistent: unix = gps − leap(unix).
        let approx_unix_s = self.ns.div_euclid(NS_PER_S) + GPS_EPOCH_UNIX_S;
        let mut leap = gps_minus_utc_s(approx_unix_s);
        let leap2 = gps_minus_utc_s(approx_unix_s - leap);
        if leap2 != leap {
            leap = leap2;
        }
        self.ns + GPS_EPOCH_UNIX_S * NS_PER_S - leap * NS_PER_S
    }

    /// UTC as a chrono date-time.
    pub fn to_utc(self) -> DateTime<Utc> {
        DateTime::<Utc>::from_timestamp_nanos(self.to_unix_ns())
    }

    /// `self − earlier` in seconds (exact to the nanosecond before the f64 conversion).
    pub fn seconds_since(self, earlier: GpsTime) -> f64 {
        let d = self.ns - earlier.ns;
        (d / NS_PER_S) as f64 + (d % NS_PER_S) as f64 * 1e-9
    }

    /// `self + dt_s` (rounded to the nanosecond).
    pub fn plus_seconds(self, dt_s: f64) -> GpsTime {
        GpsTime {
            ns: self.ns + (dt_s * 1e9).round() as i64,
        }
    }

    /// The epoch as people read it: GPS week and seconds of week, and ISO UTC, e.g.
    /// `week 2200 SOW 300000.000 (2022-03-10T11:19:42.000Z)`.
    pub fn describe(self) -> String {
        format!(
            "week {} SOW {:.3} ({})",
            self.week(),
            self.seconds_of_week(),
            self.to_utc().format("%Y-%m-%dT%H:%M:%S%.3fZ")
        )
    }

    /// Decimal text of the continuous GPS seconds with nine exact decimals.
    pub fn to_gps_seconds_string(self) -> String {
        format!(
            "{}.{:09}",
            self.ns.div_euclid(NS_PER_S),
            self.ns.rem_euclid(NS_PER_S)
        )
    }
}

/// Parses a decimal number of seconds exactly to integer nanoseconds ("1300000000.123456789"),
/// rounding beyond the ninth decimal; exponent notation falls back to f64 parsing. None for
/// text that is no number or beyond ±9.2e9 s (i64 nanoseconds).
pub fn parse_decimal_seconds_ns(text: &str) -> Option<i64> {
    let t = text.trim();
    if t.contains(['e', 'E']) {
        let v: f64 = t.parse().ok()?;
        return (v.is_finite() && v.abs() < 9.0e9).then(|| (v * 1e9).round() as i64);
    }
    let (neg, body) = match t.strip_prefix('-') {
        Some(b) => (true, b),
        None => (false, t.strip_prefix('+').unwrap_or(t)),
    };
    let (int, frac) = body.split_once('.').unwrap_or((body, ""));
    if (int.is_empty() && frac.is_empty())
        || !int.bytes().all(|b| b.is_ascii_digit())
        || !frac.bytes().all(|b| b.is_ascii_digit())
        || int.len() > 10
    {
        return None;
    }
    let whole: i64 = if int.is_empty() { 0 } else { int.parse().ok()? };
    let mut ns: i64 = 0;
    for (k, b) in frac.bytes().take(9).enumerate() {
        ns += (b - b'0') as i64 * 10i64.pow(8 - k as u32);
    }
    if frac.len() > 9 && frac.as_bytes()[9] >= b'5' {
        ns += 1;
    }
    // Ten integer digits can exceed i64 nanoseconds (9.2e9 s): none, never a wrap.
    let v = whole.checked_mul(NS_PER_S)?.checked_add(ns)?;
    Some(if neg { -v } else { v })
}

impl GpsTime {
    /// From continuous GPS seconds written as decimal text, exactly.
    pub fn parse_gps_seconds(text: &str) -> Result<Self, TimeError> {
        let ns = parse_decimal_seconds_ns(text)
            .ok_or_else(|| TimeError::OutOfRange(format!("'{text}' is not a number")))?;
        if ns < 0 {
            return Err(TimeError::OutOfRange(format!("{text} GPS s")));
        }
        Ok(GpsTime { ns })
    }

    /// An epoch as a user writes it: continuous GPS seconds (`1300000000.5`), GPS week and
    /// seconds of week (`2200:300000.25`), or ISO-8601 UTC (`2021-03-22T15:03:38.8Z`).
    pub fn parse_epoch(text: &str) -> Result<Self, TimeError> {
        let t = text.trim();
        if let Some((w, sow)) = t
            .split_once(':')
            .filter(|(w, _)| !w.is_empty() && w.chars().all(|c| c.is_ascii_digit()))
        {
            let week: i64 = w
                .parse()
                .map_err(|_| TimeError::OutOfRange(format!("GPS week '{w}'")))?;
            let sow_s: f64 = sow
                .parse()
                .map_err(|_| TimeError::BadEpoch(text.to_string()))?;
            return GpsTime::from_week_sow(week, sow_s);
        }
        if t.parse::<f64>().is_ok() {
            return GpsTime::parse_gps_seconds(t);
        }
        GpsTime::parse_utc_iso(t).map_err(|_| TimeError::BadEpoch(text.to_string()))
    }

    /// From Unix seconds written as decimal text, exactly.
    pub fn parse_unix_seconds(text: &str) -> Result<Self, TimeError> {
        let ns = parse_decimal_seconds_ns(text)
            .ok_or_else(|| TimeError::OutOfRange(format!("'{text}' is not a number")))?;
        Self::from_unix_ns(ns)
    }
}

/// Resolves seconds of week without a week number to the epoch nearest a reference
/// epoch (e.g. the middle of the trajectory): of the candidates in the reference's
/// week and its two neighbours, the one closest to `reference` is chosen. This is
/// exact whenever the true epoch lies within half a week of the reference.
pub fn resolve_seconds_of_week(sow_s: f64, reference: GpsTime) -> Result<GpsTime, TimeError> {
    let week = reference.week();
    let mut best: Option<(f64, GpsTime)> = None;
    for w in [week - 1, week, week + 1] {
        if w < 0 {
            continue;
        }
        let t = GpsTime::from_week_sow(w, sow_s)?;
        let d = t.seconds_since(reference).abs();
        if best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, t));
        }
    }
    best.map(|(_, t)| t)
        .ok_or_else(|| TimeError::OutOfRange(format!("SOW {sow_s}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ublox_nav_pvt_itow_matches_utc_plus_18_s() {
        // A real u-blox log (fixtures/mcap/ublox): NAV-PVT iTOW 140636.800 s ↔ UTC 2021-03-22T15:03:38.800.
        let utc = GpsTime::parse_utc_iso("2021-03-22T15:03:38.800Z").unwrap();
        assert_eq!(utc.week(), 2150);
        assert!((utc.seconds_of_week() - 140_636.800).abs() < 1e-9);
        // Monday 15:03:38.8 UTC = 1 day + 15 h 3 min 56.8 s GPS into the week.
        assert!(
            (utc.seconds_of_week() - (86_400.0 + 15.0 * 3600.0 + 3.0 * 60.0 + 56.8)).abs() < 1e-9
        );
    }

    #[test]
    fn leap_seconds_are_applied_at_their_dates() {
        // 2016-12-31T23:59:59 UTC: GPS − UTC = 17; 2017-01-01T00:00:00 UTC: 18.
        assert_eq!(gps_minus_utc_s(1_483_228_799), 17);
        assert_eq!(gps_minus_utc_s(1_483_228_800), 18);
        assert_eq!(gps_minus_utc_s(GPS_EPOCH_UNIX_S), 0);
        let before = GpsTime::from_unix_ns(1_483_228_799 * NS_PER_S).unwrap();
        let after = GpsTime::from_unix_ns(1_483_228_800 * NS_PER_S).unwrap();
        // One UTC second later but two GPS seconds (the leap second 23:59:60).
        assert_eq!(after.ns() - before.ns(), 2 * NS_PER_S);
    }

    #[test]
    fn unix_round_trip_is_exact_to_the_nanosecond() {
        for unix_ns in [
            1_432_235_498_039_331_631_i64,
            1_616_425_418_473_036_858,
            1_483_228_800_000_000_001,
        ] {
            let t = GpsTime::from_unix_ns(unix_ns).unwrap();
            assert_eq!(t.to_unix_ns(), unix_ns);
        }
    }

    #[test]
    fn week_sow_round_trip_and_week_rollover_resolution() {
        let t = GpsTime::from_week_sow(2150, 604_799.5).unwrap();
        assert_eq!(t.week(), 2150);
        assert!((t.seconds_of_week() - 604_799.5).abs() < 1e-12);
        // An event 1 s into the next week, seen as SOW only, next to a reference late in week 2150.
        let e = resolve_seconds_of_week(0.5, t).unwrap();
        assert_eq!(e.week(), 2151);
        assert!((e.seconds_since(t) - 1.0).abs() < 1e-12);
        // And back across the rollover.
        let r = GpsTime::from_week_sow(2151, 1.0).unwrap();
        let e = resolve_seconds_of_week(604_799.0, r).unwrap();
        assert_eq!(e.week(), 2150);
    }

    #[test]
    fn bad_values_are_refused() {
        assert!(GpsTime::from_gps_seconds(f64::NAN).is_err());
        assert!(GpsTime::from_week_sow(2000, 604_801.0).is_err());
        assert!(GpsTime::from_unix_seconds(100.0).is_err());
        assert!(GpsTime::parse_utc_iso("yesterday").is_err());
    }

    #[test]
    fn decimal_text_parses_exactly() {
        assert_eq!(
            parse_decimal_seconds_ns("1300000000.123456789"),
            Some(1_300_000_000_123_456_789)
        );
        assert_eq!(parse_decimal_seconds_ns("0.5"), Some(500_000_000));
        assert_eq!(parse_decimal_seconds_ns(".25"), Some(250_000_000));
        assert_eq!(parse_decimal_seconds_ns("12"), Some(12_000_000_000));
        assert_eq!(
            parse_decimal_seconds_ns("1.0000000005"),
            Some(1_000_000_001)
        );
        assert_eq!(parse_decimal_seconds_ns("-2.5"), Some(-2_500_000_000));
        assert_eq!(
            parse_decimal_seconds_ns("1.3e9"),
            Some(1_300_000_000_000_000_000)
        );
        // Ten digits beyond i64 nanoseconds (found by the events and exposures fuzz
        // targets: an overflow, a silent wrap in release builds).
        assert_eq!(
            parse_decimal_seconds_ns("9223372036.854775807"),
            Some(i64::MAX)
        );
        for bad in [
            "",
            ".",
            "abc",
            "1.2.3",
            "1,5",
            "NaN",
            "inf",
            "9616425418.81",
            "9999999999",
            "-9999999999.5",
        ] {
            assert_eq!(parse_decimal_seconds_ns(bad), None, "{bad}");
        }
        let t = GpsTime::parse_gps_seconds("1300000000.000000001").unwrap();
        assert_eq!(t.ns(), 1_300_000_000_000_000_001);
    }

    #[test]
    fn leap_second_table_dates_are_utc_midnights_of_january_or_july() {
        for (unix_s, _) in LEAP_SECONDS {
            let d = DateTime::<Utc>::from_timestamp(unix_s, 0).unwrap();
            assert_eq!(d.format("%d %H:%M:%S").to_string(), "01 00:00:00");
            assert!(["01", "07"].contains(&d.format("%m").to_string().as_str()));
        }
        assert_eq!(
            GpsTime::week_of_date(NaiveDate::from_ymd_opt(2021, 3, 22).unwrap()).unwrap(),
            2150
        );
    }

    #[test]
    fn gps_seconds_text_keeps_nanoseconds() {
        let t = GpsTime::from_ns(1_300_000_000_123_456_789);
        assert_eq!(t.to_gps_seconds_string(), "1300000000.123456789");
        let big = GpsTime::from_gps_seconds(1_300_000_000.25).unwrap();
        assert_eq!(big.ns(), 1_300_000_000_250_000_000);
    }
}
