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

use chrono::{DateTime, NaiveDate, Utc};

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
    #[error("{0} is not a date of the Gregorian calendar")]
    BadDate(String),
    #[error("cannot parse '{0}' as an ISO-8601 UTC time (e.g. 2021-03-22T15:03:38.8Z)")]
    BadIso(String),
    #[error("cannot read '{0}' as an epoch: give continuous GPS seconds (1300000000.5), WEEK:SOW (2200:300000.25) or ISO-8601 UTC (2021-03-22T15:03:38.8Z)")]
    BadEpoch(String),
}

impl GpsTime {
    /// The GPS epoch itself.
    pub const EPOCH: GpsTime = GpsTime { ns: 0 };

    /// The latest epoch held: 8·10⁹ s after the GPS epoch (the year 2233), so that every
    /// conversion (Unix time adds 3.2·10¹⁷ ns) stays inside i64 nanoseconds.
    pub const MAX_NS: i64 = 8_000_000_000 * NS_PER_S;

    /// From integer nanoseconds since the GPS epoch: refused before the epoch or after
    /// [`Self::MAX_NS`] (every constructor comes through here).
    pub fn from_ns(ns: i64) -> Result<Self, TimeError> {
        if !(0..=Self::MAX_NS).contains(&ns) {
            return Err(TimeError::OutOfRange(format!(
                "{ns} ns after the GPS epoch"
            )));
        }
        Ok(GpsTime { ns })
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
        Self::from_ns(whole as i64 * NS_PER_S + frac_ns)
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
        Self::from_ns((week * SECONDS_PER_WEEK + whole as i64) * NS_PER_S + frac_ns)
    }

    /// From a UTC instant given as Unix nanoseconds.
    pub fn from_unix_ns(unix_ns: i64) -> Result<Self, TimeError> {
        let unix_s = unix_ns.div_euclid(NS_PER_S);
        if unix_s < GPS_EPOCH_UNIX_S {
            return Err(TimeError::OutOfRange(format!("Unix {unix_ns} ns")));
        }
        let leap = gps_minus_utc_s(unix_s);
        Self::from_ns(unix_ns - GPS_EPOCH_UNIX_S * NS_PER_S + leap * NS_PER_S)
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
    /// space, with or without `Z`, with an explicit offset (`+02:00`, `+0200`), or with
    /// `/` between the date's fields; exact to the nanosecond ([`Self::from_calendar`]).
    pub fn parse_utc_iso(text: &str) -> Result<Self, TimeError> {
        let bad = || TimeError::BadIso(text.to_string());
        let s = text.trim();
        let split = s.find(['T', 't', ' ']).ok_or_else(bad)?;
        let (date, rest) = (&s[..split], s[split + 1..].trim_start());
        let sep = if date.contains('/') { '/' } else { '-' };
        let date = parse_date(date, sep).ok_or_else(bad)?;
        // The offset: Z, or ±hh:mm / ±hhmm / ±hh after the time.
        let (time, offset_s) = if let Some(t) = rest.strip_suffix(['Z', 'z']) {
            (t, 0)
        } else if let Some(k) = rest.rfind(['+', '-']) {
            (&rest[..k], parse_utc_offset_s(&rest[k..]).ok_or_else(bad)?)
        } else {
            (rest, 0)
        };
        let ns_of_day = parse_time_of_day_ns(time)
            .filter(|_| time.contains(':'))
            .ok_or_else(bad)?;
        Self::from_calendar(date, ns_of_day, CalendarScale::Utc { offset_s })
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

    /// `self + dt_s` (rounded to the nanosecond); refused for a non-finite offset or an
    /// epoch outside what [`Self::from_ns`] holds.
    pub fn plus_seconds(self, dt_s: f64) -> Result<GpsTime, TimeError> {
        if !dt_s.is_finite() {
            return Err(TimeError::NotFinite(dt_s));
        }
        if dt_s.abs() > 9.0e9 {
            return Err(TimeError::OutOfRange(format!("{dt_s} s from an epoch")));
        }
        self.plus_ns((dt_s * 1e9).round() as i64)
    }

    /// `self + dt_s` for an offset known to stay in range (a trajectory's own sample
    /// times, a simulated mission's), clamped to what [`Self::from_ns`] holds; input
    /// offsets go through [`Self::plus_seconds`].
    pub fn saturating_plus_seconds(self, dt_s: f64) -> GpsTime {
        // `as` saturates (and takes NaN to 0): exact for any offset in range.
        let dt_ns = (dt_s * 1e9).round() as i64;
        GpsTime {
            ns: self.ns.saturating_add(dt_ns).clamp(0, Self::MAX_NS),
        }
    }

    /// `self + dt_ns`, checked as [`Self::plus_seconds`].
    pub fn plus_ns(self, dt_ns: i64) -> Result<GpsTime, TimeError> {
        let ns = self
            .ns
            .checked_add(dt_ns)
            .ok_or_else(|| TimeError::OutOfRange(format!("{dt_ns} ns from an epoch")))?;
        Self::from_ns(ns)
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

    /// The time of day of a relative time for JSON: `s` rounded to the nanosecond, so that
    /// its shortest decimal form is the exact decimal (2.6, not 2.6000000000000085).
    pub fn round_ns(s: f64) -> f64 {
        if s.is_finite() && s.abs() < 9e6 {
            (s * 1e9).round() / 1e9
        } else {
            s
        }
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
        Self::from_ns(ns).map_err(|_| TimeError::OutOfRange(format!("{text} GPS s")))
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

/// The time scale of a calendar date and time of day.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CalendarScale {
    /// GPS time (no leap seconds: RTKLIB's GPST, DJI's and Emlid's logs).
    Gps,
    /// Local time `offset_s` seconds ahead of UTC (0 for UTC itself; JST is +9 h; an EXIF
    /// `OffsetTimeOriginal` of −03:00 is −10 800 s), converted through the leap-second table.
    Utc { offset_s: i64 },
}

/// Days from 1970-01-01 to a date of the proleptic Gregorian calendar (H. Hinnant's
/// `days_from_civil`); None for a month outside 1–12 or a day outside the month.
pub fn days_from_civil(year: i64, month: u32, day: u32) -> Option<i64> {
    let leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
    let days_in_month = match month {
        1 | 3 | 5 | 7 | 8 | 10 | 12 => 31,
        4 | 6 | 9 | 11 => 30,
        2 if leap => 29,
        2 => 28,
        _ => return None,
    };
    if !(1..=days_in_month).contains(&day) || !(-100_000..=100_000).contains(&year) {
        return None;
    }
    let (m, d) = (month as i64, day as i64);
    let y = if m <= 2 { year - 1 } else { year };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let doy = (153 * (m + if m > 2 { -3 } else { 9 }) + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    Some(era * 146_097 + doe - 719_468)
}

/// A date `YYYY<sep>MM<sep>DD` (RTKLIB `2021/03/22`, ISO `2021-03-22`, EXIF
/// `2021:03:22`) as (year, month, day), checked against the calendar; None otherwise.
pub fn parse_date(text: &str, sep: char) -> Option<(i64, u32, u32)> {
    let mut it = text.trim().split(sep);
    let (y, m, d) = (it.next()?, it.next()?, it.next()?);
    let digits = |x: &str, n: std::ops::RangeInclusive<usize>| {
        n.contains(&x.len()) && x.bytes().all(|c| c.is_ascii_digit())
    };
    if it.next().is_some() || !digits(y, 4..=4) || !digits(m, 1..=2) || !digits(d, 1..=2) {
        return None;
    }
    let date = (y.parse().ok()?, m.parse().ok()?, d.parse().ok()?);
    days_from_civil(date.0, date.1, date.2).map(|_| date)
}

/// A UTC offset `±hh:mm`, `±hhmm` or `±hh` (up to ±18 h) in seconds; None otherwise.
pub fn parse_utc_offset_s(text: &str) -> Option<i64> {
    let t = text.trim();
    let (sign, body) = match t.as_bytes().first()? {
        b'+' => (1, &t[1..]),
        b'-' => (-1, &t[1..]),
        _ => return None,
    };
    let (h, m) = match (body.len(), body.split_once(':')) {
        (_, Some((h, m))) => (h, m),
        (4, None) => (body.get(0..2)?, body.get(2..4)?),
        (2, None) => (body, "00"),
        _ => return None,
    };
    let two = |x: &str| x.len() == 2 && x.bytes().all(|c| c.is_ascii_digit());
    if !two(h) || !two(m) {
        return None;
    }
    let (h, m): (i64, i64) = (h.parse().ok()?, m.parse().ok()?);
    (h <= 18 && m < 60).then_some(sign * (h * 3600 + m * 60))
}

/// A time of day `hh:mm:ss[.f…]` (separators `:`) or `hhmmss[.f…]` (NMEA) as integer
/// nanoseconds since midnight, exactly; seconds up to 60.999… (a leap second). None for
/// anything else.
pub fn parse_time_of_day_ns(text: &str) -> Option<i64> {
    let t = text.trim();
    let (h, m, s) = if t.contains(':') {
        let mut it = t.split(':');
        let hms = (it.next()?, it.next()?, it.next()?);
        if it.next().is_some() {
            return None;
        }
        hms
    } else {
        let b = t.as_bytes();
        if b.len() < 6 || !b[..6].iter().all(u8::is_ascii_digit) {
            return None;
        }
        // The first six bytes are ASCII digits: slicing there is on character boundaries.
        (t.get(0..2)?, t.get(2..4)?, t.get(4..)?)
    };
    let digits = |x: &str| !x.is_empty() && x.len() <= 2 && x.bytes().all(|c| c.is_ascii_digit());
    if !digits(h) || !digits(m) || s.starts_with(['-', '+']) {
        return None;
    }
    let (h, m): (i64, i64) = (h.parse().ok()?, m.parse().ok()?);
    let s_ns = parse_decimal_seconds_ns(s)?;
    if !(0..24).contains(&h) || !(0..60).contains(&m) || !(0..61 * NS_PER_S).contains(&s_ns) {
        return None;
    }
    Some((h * 3600 + m * 60) * NS_PER_S + s_ns)
}

impl GpsTime {
    /// From a calendar date (proleptic Gregorian) and the nanoseconds since its midnight
    /// (a time of day, or more for a log that runs past midnight), on the given scale: the
    /// one conversion of calendar times in syncal, exact to the nanosecond (no floating
    /// point).
    pub fn from_calendar(
        (year, month, day): (i64, u32, u32),
        ns_since_midnight: i64,
        scale: CalendarScale,
    ) -> Result<Self, TimeError> {
        let date = || format!("{year:04}-{month:02}-{day:02}");
        let days = days_from_civil(year, month, day).ok_or_else(|| TimeError::BadDate(date()))?;
        if ns_since_midnight < 0 {
            return Err(TimeError::OutOfRange(format!("a time before {}", date())));
        }
        let calendar_ns = days
            .checked_mul(86_400 * NS_PER_S)
            .and_then(|n| n.checked_add(ns_since_midnight))
            .ok_or_else(|| TimeError::OutOfRange(date()))?;
        match scale {
            CalendarScale::Gps => GpsTime::from_ns(calendar_ns - GPS_EPOCH_UNIX_S * NS_PER_S),
            CalendarScale::Utc { offset_s } => {
                let unix_ns = offset_s
                    .checked_mul(NS_PER_S)
                    .and_then(|o| calendar_ns.checked_sub(o))
                    .ok_or_else(|| TimeError::OutOfRange(date()))?;
                GpsTime::from_unix_ns(unix_ns)
            }
        }
    }
}

/// The one rule for a log of seconds of week with a starting week (an SBET, a CSV in
/// seconds of week with `--gps-week`): a time that drops by more than half a week from the
/// previous record is in the next week (docs/CONVENTIONS.md §1). Records in time order
/// are assumed, as the logs are written; anything else is the validation's to refuse.
#[derive(Clone, Copy, Debug)]
pub struct WeekRollover {
    week: i64,
    previous_sow_s: Option<f64>,
}

impl WeekRollover {
    pub fn new(first_week: i64) -> WeekRollover {
        WeekRollover {
            week: first_week,
            previous_sow_s: None,
        }
    }

    /// The epoch of the next record's seconds of week, and whether the week advanced at it.
    pub fn epoch(&mut self, sow_s: f64) -> Result<(GpsTime, bool), TimeError> {
        let rolled = self
            .previous_sow_s
            .is_some_and(|p| sow_s < p - (SECONDS_PER_WEEK / 2) as f64);
        if rolled {
            self.week += 1;
        }
        let t = GpsTime::from_week_sow(self.week, sow_s)?;
        self.previous_sow_s = Some(sow_s);
        Ok((t, rolled))
    }

    /// The week of the last record.
    pub fn week(&self) -> i64 {
        self.week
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
        let t = GpsTime::from_ns(1_300_000_000_123_456_789).unwrap();
        assert_eq!(t.to_gps_seconds_string(), "1300000000.123456789");
        let big = GpsTime::from_gps_seconds(1_300_000_000.25).unwrap();
        assert_eq!(big.ns(), 1_300_000_000_250_000_000);
    }

    #[test]
    fn epochs_and_offsets_outside_the_range_are_errors_not_wraps() {
        assert!(GpsTime::from_ns(-1).is_err());
        assert!(GpsTime::from_ns(GpsTime::MAX_NS + 1).is_err());
        let t = GpsTime::from_week_sow(2200, 10.0).unwrap();
        assert!(t.plus_seconds(f64::NAN).is_err());
        assert!(t.plus_seconds(f64::INFINITY).is_err());
        assert!(t.plus_seconds(1e300).is_err());
        // Before the GPS epoch.
        assert!(t.plus_seconds(-(t.gps_seconds() + 1.0)).is_err());
        assert!(t.plus_ns(i64::MAX).is_err());
        assert_eq!(
            t.plus_seconds(-10.0).unwrap(),
            GpsTime::from_week_sow(2200, 0.0).unwrap()
        );
        // Continuous GPS seconds that would overflow the Unix conversion are refused.
        assert!(GpsTime::parse_gps_seconds("9200000000").is_err());
        let last = GpsTime::from_ns(GpsTime::MAX_NS).unwrap();
        assert!(last.to_unix_ns() > 0);
        assert_eq!(t.saturating_plus_seconds(1e300).ns(), GpsTime::MAX_NS);
        assert_eq!(t.saturating_plus_seconds(-1e300), GpsTime::EPOCH);
    }

    #[test]
    fn calendar_times_convert_exactly_on_every_scale() {
        // Days from civil against chrono's count of days.
        for (y, m, d) in [
            (1970, 1, 1),
            (1980, 1, 6),
            (2000, 2, 29),
            (2024, 12, 31),
            (1900, 3, 1),
        ] {
            let chrono_days = NaiveDate::from_ymd_opt(y as i32, m, d)
                .unwrap()
                .signed_duration_since(NaiveDate::from_ymd_opt(1970, 1, 1).unwrap())
                .num_days();
            assert_eq!(days_from_civil(y, m, d), Some(chrono_days), "{y}-{m}-{d}");
        }
        assert_eq!(days_from_civil(2023, 2, 29), None);
        assert_eq!(parse_date("2021/03/22", '/'), Some((2021, 3, 22)));
        assert_eq!(parse_date("2021:3:2", ':'), Some((2021, 3, 2)));
        assert_eq!(parse_date("2021/02/29", '/'), None);
        assert_eq!(parse_date("21/02/28", '/'), None);
        assert_eq!(days_from_civil(2024, 13, 1), None);
        assert_eq!(days_from_civil(2024, 4, 31), None);
        // 2021-03-22T15:03:38.123456789 UTC: 18 leap seconds ahead on GPS.
        let tod = parse_time_of_day_ns("15:03:38.123456789").unwrap();
        assert_eq!(parse_time_of_day_ns("150338.123456789"), Some(tod));
        let utc =
            GpsTime::from_calendar((2021, 3, 22), tod, CalendarScale::Utc { offset_s: 0 }).unwrap();
        assert_eq!(
            utc,
            GpsTime::parse_utc_iso("2021-03-22T15:03:38.123456789Z").unwrap()
        );
        let gps = GpsTime::from_calendar((2021, 3, 22), tod, CalendarScale::Gps).unwrap();
        assert_eq!(utc.ns() - gps.ns(), 18_000_000_000);
        // Local time 3 h ahead of UTC is 3 h earlier in UTC.
        let local =
            GpsTime::from_calendar((2021, 3, 22), tod, CalendarScale::Utc { offset_s: 10_800 })
                .unwrap();
        assert_eq!(utc.ns() - local.ns(), 10_800_000_000_000);
        // Bad times of day and dates.
        for bad in [
            "24:00:00", "12:60:00", "12:00:61", "1200", "12:00", "ab:cd:ef", "12é456",
        ] {
            assert_eq!(parse_time_of_day_ns(bad), None, "{bad}");
        }
        assert!(GpsTime::from_calendar((2021, 2, 30), 0, CalendarScale::Gps).is_err());
        assert_eq!(parse_utc_offset_s("+03:00"), Some(10_800));
        assert_eq!(parse_utc_offset_s("-0930"), Some(-34_200));
        assert_eq!(parse_utc_offset_s("+05"), Some(18_000));
        for bad in ["03:00", "+3:00", "+19:00", "+03:60", "+", "+03:0é"] {
            assert_eq!(parse_utc_offset_s(bad), None, "{bad}");
        }
        assert!(GpsTime::from_calendar((1979, 12, 31), 0, CalendarScale::Gps).is_err());
    }
}
