//! MCAP topics → one [`Trajectory`], exposure events, or a topic listing.
//!
//! **Sources.** Each trajectory field (position, attitude, rates, velocity) comes from one
//! topic: the one named by the user, or the best one found by schema — an all-in-one INS
//! solution (NovAtel INSPVA/INSPVAX) first, then the dedicated message (NavSatFix or
//! LocationFix for positions, Imu or PoseInFrame for attitude, Imu or CORRIMU for rates,
//! Twist* or LocationFix velocity), Odometry last. Two equally good topics are an error
//! that lists them and names the flag that chooses.
//!
//! **Epochs.** The trajectory's epochs are those of the position topic (or of the topic
//! named by `epochs_from`); every other field is interpolated at them from its own topic —
//! attitude by slerp, rates and velocity linearly, positions (when the epochs are another
//! topic's) linearly in latitude, longitude and height. An epoch that a source does not
//! bracket within `max_gap_s` is dropped, and the output counts it, so that a gap in any
//! source becomes a gap of the trajectory (and exposures there are refused).
//!
//! **Time.** Each message's epoch is, by default, the one the message itself defines: the
//! GNSS time carried by NovAtel messages, TimeReference `time_ref`, Foxglove `timestamp`,
//! else `header.stamp`; or, on request, `header.stamp` or the MCAP `log_time`. ROS stamps
//! and log times are UTC (Unix) and are converted to GPS time with the leap-second table.

use super::container::{self, Channel, Message, ReadReport, Schema, Visitor};
use super::decode::{family_of, table_name, Decoder};
use super::frames::{frd_sensor_from_body, FrameTree, TfDecoder, Transform, TF_SCHEMA};
use super::messages::{kind_for, Field, MessageKind, Orientation, Sample, KINDS, STAMPED};
use super::ros2msg::normalize_type_name;
use crate::error::{Error, Location, Result};
use crate::frames::geodesy::{ecef_to_geodetic, geodetic_to_ecef, EARTH_RATE_RADPS};
use crate::frames::rotation::QUATERNION_NORM_NOTE;
use crate::frames::time::gps_minus_utc_s;
use crate::frames::{Geodetic, GpsTime, HeadingPitchRoll};
use crate::ingest::event::{EventTime, ExposureEvent};
use crate::trajectory::{Columns, SampleLocator, Trajectory};
use nalgebra::{UnitQuaternion, Vector3};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// Which stamp is a message's epoch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Stamp {
    /// The time the message defines (GNSS time in NovAtel messages, TimeReference
    /// time_ref, Foxglove timestamp, else header.stamp).
    #[default]
    Message,
    /// header.stamp (UTC).
    Header,
    /// The recorder's MCAP log_time (UTC).
    Log,
}

/// Options of MCAP trajectory reading.
#[derive(Clone, Debug)]
pub struct McapOptions {
    pub position_topic: Option<String>,
    pub attitude_topic: Option<String>,
    pub rates_topic: Option<String>,
    pub velocity_topic: Option<String>,
    /// The topic whose epochs are the trajectory's (default: the position topic).
    pub epochs_from: Option<String>,
    pub stamp: Stamp,
    /// A file that ends early is an error instead of a warning.
    pub strict: bool,
    /// A source whose neighbouring samples are further apart than this does not bracket an epoch.
    pub max_gap_s: f64,
    /// The ROS frame whose attitude, rates and velocity the trajectory gives (default: the
    /// attitude topic's frame — the IMU's `header.frame_id`, an Odometry's child frame).
    pub body_frame: Option<String>,
}

impl Default for McapOptions {
    fn default() -> Self {
        McapOptions {
            position_topic: None,
            attitude_topic: None,
            rates_topic: None,
            velocity_topic: None,
            epochs_from: None,
            stamp: Stamp::Message,
            strict: false,
            max_gap_s: crate::trajectory::validate::DEFAULT_MAX_GAP_S,
            body_frame: None,
        }
    }
}

impl McapOptions {
    fn topic_for(&self, f: Field) -> Option<&String> {
        match f {
            Field::Position => self.position_topic.as_ref(),
            Field::Attitude => self.attitude_topic.as_ref(),
            Field::Rates => self.rates_topic.as_ref(),
            Field::Velocity => self.velocity_topic.as_ref(),
        }
    }

    fn named_topics(&self) -> Vec<&String> {
        let mut v: Vec<&String> = Field::ALL
            .iter()
            .filter_map(|f| self.topic_for(*f))
            .collect();
        v.extend(self.epochs_from.iter());
        v
    }
}

/// One row of `--list-topics`.
#[derive(Clone, Debug, PartialEq)]
pub struct TopicInfo {
    pub topic: String,
    pub schema: String,
    pub schema_encoding: String,
    pub message_encoding: String,
    pub count: u64,
    pub first_log_ns: Option<u64>,
    pub last_log_ns: Option<u64>,
    /// Trajectory fields syncal can read from it.
    pub feeds: Vec<Field>,
}

impl TopicInfo {
    pub fn span_s(&self) -> f64 {
        match (self.first_log_ns, self.last_log_ns) {
            (Some(a), Some(b)) => (b.saturating_sub(a)) as f64 * 1e-9,
            _ => 0.0,
        }
    }
    pub fn rate_hz(&self) -> f64 {
        let s = self.span_s();
        if self.count > 1 && s > 0.0 {
            (self.count - 1) as f64 / s
        } else {
            0.0
        }
    }
}

struct Lister {
    topics: BTreeMap<u16, TopicInfo>,
}

impl Visitor for Lister {
    fn channel(&mut self, ch: &Channel, schema: Option<&Schema>) -> Result<bool> {
        let feeds = schema
            .and_then(|s| family_of(s, &ch.message_encoding).map(|f| (s, f)))
            .and_then(|(s, f)| kind_for(&table_name(s, f), f))
            .map(|k| k.feeds.to_vec())
            .unwrap_or_default();
        self.topics.insert(
            ch.id,
            TopicInfo {
                topic: ch.topic.clone(),
                schema: schema.map(|s| s.name.clone()).unwrap_or_default(),
                schema_encoding: schema.map(|s| s.encoding.clone()).unwrap_or_default(),
                message_encoding: ch.message_encoding.clone(),
                count: 0,
                first_log_ns: None,
                last_log_ns: None,
                feeds,
            },
        );
        Ok(true)
    }

    fn message(&mut self, m: &Message) -> Result<()> {
        if let Some(t) = self.topics.get_mut(&m.channel_id) {
            t.count += 1;
            t.first_log_ns = Some(
                t.first_log_ns
                    .map_or(m.log_time_ns, |x| x.min(m.log_time_ns)),
            );
            t.last_log_ns = Some(
                t.last_log_ns
                    .map_or(m.log_time_ns, |x| x.max(m.log_time_ns)),
            );
        }
        Ok(())
    }
}

/// Lists the topics of a file: topic, schema, encodings, count, log-time span and rate.
pub fn list_topics(path: &Path, strict: bool) -> Result<(Vec<TopicInfo>, ReadReport)> {
    let mut l = Lister {
        topics: BTreeMap::new(),
    };
    let report = container::read_file(path, strict, &mut l)?;
    Ok((l.topics.into_values().collect(), report))
}

/// The decoded samples of one topic.
struct Series {
    topic: String,
    schema: String,
    kind: &'static MessageKind,
    decoder: Decoder,
    frames: Vec<String>,
    /// Every message: epoch and byte offset.
    all: Track<u64>,
    fields: Tracks,
    messages: u64,
    /// UTC → GPS conversions seen (leap seconds).
    leap_s: Option<i64>,
    time_from: &'static str,
    /// Orientation quaternions normalised beyond rounding: how many, and the largest
    /// |‖q‖ − 1|.
    normalised: (usize, f64),
}

struct Collector<'a> {
    path: &'a Path,
    stamp: Stamp,
    /// Only these topics (None: every topic of a known kind).
    only: Option<Vec<String>>,
    /// Topics the user named: a problem with one of them is an error.
    named: Vec<String>,
    /// For event topics: any header-stamped message.
    events: bool,
    series: Vec<Series>,
    by_channel: HashMap<u16, usize>,
    /// Topics seen with their schema names, for error messages.
    seen: Vec<(String, String)>,
    refused: Vec<String>,
    buf: Vec<f64>,
    /// `tf2_msgs/TFMessage` channels: (static?, decoder).
    tf_channels: HashMap<u16, (bool, TfDecoder)>,
    tf_static: Vec<Transform>,
    tf_dynamic: Vec<Transform>,
}

impl Visitor for Collector<'_> {
    fn channel(&mut self, ch: &Channel, schema: Option<&Schema>) -> Result<bool> {
        let sname = schema.map(|s| s.name.clone()).unwrap_or_default();
        self.seen.push((ch.topic.clone(), sname.clone()));
        if let Some(s) = schema.filter(|s| {
            normalize_type_name(&s.name) == TF_SCHEMA
                && family_of(s, &ch.message_encoding) == Some(super::messages::Family::Ros2)
        }) {
            let text = String::from_utf8_lossy(&s.data);
            match TfDecoder::compile(&s.name, &text) {
                Ok(d) => {
                    let is_static = ch.topic.trim_start_matches('/') == "tf_static";
                    self.tf_channels.insert(ch.id, (is_static, d));
                    return Ok(true);
                }
                Err(e) => {
                    self.refused.push(format!("{}: {e}", ch.topic));
                    return Ok(false);
                }
            }
        }
        if self.only.as_ref().is_some_and(|o| !o.contains(&ch.topic)) {
            return Ok(false);
        }
        let named = self.named.contains(&ch.topic);
        let explain = |why: String| -> Result<bool> {
            if named {
                Err(Error::input(
                    Location::file(self.path),
                    ch.topic.clone(),
                    why,
                ))
            } else {
                Ok(false)
            }
        };
        let Some(schema) = schema else {
            return explain("the channel has no schema, so its messages cannot be decoded".into());
        };
        let Some(family) = family_of(schema, &ch.message_encoding) else {
            return explain(format!(
                "schema encoding '{}' with message encoding '{}' is not one syncal decodes (ros2msg/cdr, jsonschema/json, protobuf/protobuf)",
                schema.encoding, ch.message_encoding
            ));
        };
        let name = table_name(schema, family);
        let kind = match kind_for(&name, family) {
            Some(k) => k,
            None if self.events && family == super::messages::Family::Ros2 => &STAMPED,
            None => {
                let known: Vec<&str> = KINDS.iter().map(|k| k.schema).collect();
                return explain(format!(
                    "schema '{}' is not a message type syncal reads (known: {})",
                    schema.name,
                    known.join(", ")
                ));
            }
        };
        let decoder = match Decoder::compile(schema, family, kind.paths, kind.frames) {
            Ok(d) => d,
            Err(e) => {
                self.refused.push(format!("{}: {e}", ch.topic));
                return explain(format!(
                    "the schema does not have the fields syncal needs: {e}"
                ));
            }
        };
        self.by_channel.insert(ch.id, self.series.len());
        self.series.push(Series {
            topic: ch.topic.clone(),
            schema: schema.name.clone(),
            kind,
            decoder,
            frames: Vec::new(),
            all: Track::default(),
            fields: Tracks::default(),
            messages: 0,
            leap_s: None,
            time_from: "",
            normalised: (0, 0.0),
        });
        Ok(true)
    }

    fn message(&mut self, m: &Message) -> Result<()> {
        if let Some((is_static, d)) = self.tf_channels.get(&m.channel_id) {
            let t = d
                .decode(m.data)
                .map_err(|e| Error::input(Location::byte(self.path, m.offset), "/tf", e))?;
            if *is_static {
                self.tf_static.extend(t);
            } else {
                self.tf_dynamic.extend(t);
            }
            return Ok(());
        }
        let Some(&i) = self.by_channel.get(&m.channel_id) else {
            return Ok(());
        };
        let s = &mut self.series[i];
        self.buf.resize(s.decoder.slots, f64::NAN);
        let mut frames = Vec::new();
        let want_frames = s.messages == 0;
        s.decoder
            .decode(m.data, &mut self.buf, want_frames.then_some(&mut frames))
            .map_err(|e| {
                Error::input(
                    Location::byte(self.path, m.offset),
                    s.topic.clone(),
                    format!(
                        "message {} of the topic ({}): {e}",
                        s.messages + 1,
                        s.schema
                    ),
                )
            })?;
        if want_frames {
            s.frames = frames;
        }
        s.messages += 1;
        let sample = (s.kind.convert)(&self.buf);
        match &sample.orientation {
            Orientation::Refused(why) => {
                return Err(Error::input(
                    Location::byte(self.path, m.offset),
                    s.topic.clone(),
                    format!("message {} of the topic: {why}", s.messages),
                ))
            }
            Orientation::Read { deviation, .. } if *deviation > QUATERNION_NORM_NOTE => {
                s.normalised.0 += 1;
                s.normalised.1 = s.normalised.1.max(*deviation);
            }
            _ => {}
        }
        let (utc_ns, from) = match self.stamp {
            Stamp::Message => {
                if sample.is_void() {
                    // No time and nothing to give (a receiver's message before its first
                    // valid time): nothing to place.
                    return Ok(());
                }
                if let Some(g) = sample.gps {
                    s.time_from = "GNSS time in the message";
                    s.push(g, &sample, m.offset);
                    return Ok(());
                }
                match (sample.own_unix_ns, sample.header_unix_ns) {
                    (Some(t), _) => (Some(t), "the message's own stamp (UTC)"),
                    (None, t) => (t, "header.stamp (UTC)"),
                }
            }
            Stamp::Header => (sample.header_unix_ns, "header.stamp (UTC)"),
            Stamp::Log => (Some(m.log_time_ns as i64), "MCAP log_time (UTC)"),
        };
        s.time_from = from;
        let Some(ns) = utc_ns else {
            return Err(Error::input(
                Location::byte(self.path, m.offset),
                s.topic.clone(),
                format!("the message has no {from}; choose another stamp"),
            ));
        };
        let t = GpsTime::from_unix_ns(ns).map_err(|e| {
            Error::input(
                Location::byte(self.path, m.offset),
                s.topic.clone(),
                format!(
                    "stamp: {e}{}",
                    if (0..1_000_000_000 * 1_000_000_000).contains(&ns) {
                        " — simulation time (seconds since the simulator started)? --stamp log uses the recorder's clock"
                    } else {
                        ""
                    }
                ),
            )
        })?;
        if s.leap_s.is_none() {
            s.leap_s = Some(gps_minus_utc_s(ns.div_euclid(1_000_000_000)));
        }
        s.push(t, &sample, m.offset);
        Ok(())
    }
}

fn collect<'a>(
    path: &'a Path,
    only: Option<Vec<String>>,
    named: Vec<String>,
    events: bool,
    stamp: Stamp,
    strict: bool,
) -> Result<(Collector<'a>, ReadReport)> {
    let mut c = Collector {
        path,
        stamp,
        only,
        named,
        events,
        series: Vec::new(),
        by_channel: HashMap::new(),
        seen: Vec::new(),
        refused: Vec::new(),
        buf: Vec::new(),
        tf_channels: HashMap::new(),
        tf_static: Vec::new(),
        tf_dynamic: Vec::new(),
    };
    let report = container::read_file(path, strict, &mut c)?;
    if let Some(only) = &c.only {
        for t in only {
            if !c.seen.iter().any(|(topic, _)| topic == t) {
                let list: Vec<String> = c.seen.iter().map(|(t, s)| format!("{t} ({s})")).collect();
                return Err(Error::input(
                    Location::file(path),
                    t.clone(),
                    format!("no such topic; the file has: {}", list.join(", ")),
                ));
            }
        }
    }
    for s in &mut c.series {
        s.all.sort();
        s.fields.sort();
    }
    Ok((c, report))
}

impl Series {
    fn push(&mut self, t: GpsTime, x: &Sample, offset: u64) {
        self.all.push(t, offset);
        let f = &mut self.fields;
        if let Some(v) = x.position {
            f.position.push(t, v);
        }
        if let Some(v) = x.attitude {
            f.attitude.push(t, v);
        }
        if let Some(v) = x.rates_radps {
            f.rates.push(t, v);
        }
        if let Some(v) = x.increments_rad {
            f.increments.push(t, v);
        }
        if let Some(v) = x.velocity_ned_mps {
            f.velocity_ned.push(t, v);
        }
        if let Some(v) = x.velocity_body_mps {
            f.velocity_body.push(t, v);
        }
    }

    fn has(&self, f: Field) -> bool {
        let t = &self.fields;
        match f {
            Field::Position => !t.position.times.is_empty(),
            Field::Attitude => !t.attitude.times.is_empty(),
            Field::Rates => !t.rates.times.is_empty() || !t.increments.times.is_empty(),
            Field::Velocity => {
                !t.velocity_ned.times.is_empty() || !t.velocity_body.times.is_empty()
            }
        }
    }
}

/// Preference of a schema as a source of a field (lower is better).
fn preference(kind: &MessageKind, f: Field) -> usize {
    let order: &[&str] = match f {
        Field::Position => &[
            "novatel_oem7_msgs/INSPVAX",
            "novatel_oem7_msgs/INSPVA",
            "ublox_msgs/NavPVT",
            "sensor_msgs/NavSatFix",
            "foxglove.LocationFix",
        ],
        Field::Attitude => &[
            "novatel_oem7_msgs/INSPVAX",
            "novatel_oem7_msgs/INSPVA",
            "sensor_msgs/Imu",
            "foxglove.PoseInFrame",
            "nav_msgs/Odometry",
        ],
        Field::Rates => &[
            "sensor_msgs/Imu",
            "novatel_oem7_msgs/CORRIMU",
            "nav_msgs/Odometry",
        ],
        Field::Velocity => &[
            "novatel_oem7_msgs/INSPVAX",
            "novatel_oem7_msgs/INSPVA",
            "ublox_msgs/NavPVT",
            "geometry_msgs/TwistWithCovarianceStamped",
            "geometry_msgs/TwistStamped",
            "foxglove.LocationFix",
            "nav_msgs/Odometry",
        ],
    };
    order
        .iter()
        .position(|s| *s == kind.schema)
        .unwrap_or(order.len())
}

fn flag(f: Field) -> String {
    format!("--{}-topic", f.as_str())
}

/// Picks the series feeding each field.
fn choose(c: &Collector, opts: &McapOptions) -> Result<BTreeMap<Field, usize>> {
    let mut chosen = BTreeMap::new();
    for f in Field::ALL {
        if let Some(t) = opts.topic_for(f) {
            let i = c.series.iter().position(|s| &s.topic == t).ok_or_else(|| {
                Error::input(
                    Location::file(c.path),
                    t.clone(),
                    "the topic has no messages syncal can decode",
                )
            })?;
            let s = &c.series[i];
            if !s.kind.feeds.contains(&f) {
                return Err(Error::input(
                    Location::file(c.path),
                    t.clone(),
                    format!("{} messages give no {}", s.schema, f.as_str()),
                ));
            }
            if s.all.times.is_empty() {
                return Err(Error::input(
                    Location::file(c.path),
                    t.clone(),
                    "zero messages on the chosen topic",
                ));
            }
            if !s.has(f) {
                return Err(Error::input(
                    Location::file(c.path),
                    t.clone(),
                    format!(
                        "no message of the topic provides {} (not provided / no fix)",
                        f.as_str()
                    ),
                ));
            }
            chosen.insert(f, i);
            continue;
        }
        let mut cands: Vec<(usize, usize)> = c
            .series
            .iter()
            .enumerate()
            .filter(|(_, s)| s.kind.feeds.contains(&f) && s.has(f))
            .map(|(i, s)| (preference(s.kind, f), i))
            .collect();
        cands.sort();
        match cands.as_slice() {
            [] => {}
            [(p0, i0), (p1, i1), ..] if p0 == p1 => {
                return Err(Error::input(
                    Location::file(c.path),
                    f.as_str(),
                    format!(
                        "topics '{}' and '{}' both give {}; choose one with {}",
                        c.series[*i0].topic,
                        c.series[*i1].topic,
                        f.as_str(),
                        flag(f)
                    ),
                ))
            }
            [(_, i), ..] => {
                chosen.insert(f, *i);
            }
        }
    }
    Ok(chosen)
}

/// Index k such that t_k ≤ t ≤ t_{k+1} within `max_gap_s`, with the fraction.
///
/// `hint` is where the previous search ended: epochs asked for in increasing order are
/// found in amortized constant time.
fn bracket(
    times: &[GpsTime],
    t: GpsTime,
    max_gap_s: f64,
    hint: &mut usize,
) -> Option<(usize, f64)> {
    if times.is_empty() {
        return None;
    }
    if *hint >= times.len() || times[*hint] > t {
        *hint = times.partition_point(|x| *x <= t).saturating_sub(1);
    }
    while *hint + 1 < times.len() && times[*hint + 1] <= t {
        *hint += 1;
    }
    let k0 = *hint;
    if times[k0] > t {
        return None;
    }
    let k = k0 + 1;
    if times[k0] == t {
        return Some((k0, 0.0));
    }
    let t1 = *times.get(k)?;
    let span = t1.seconds_since(times[k0]);
    if span > max_gap_s || span <= 0.0 {
        return None;
    }
    Some((k0, t.seconds_since(times[k0]) / span))
}

fn lerp3(a: &Vector3<f64>, b: &Vector3<f64>, u: f64) -> Vector3<f64> {
    a + (b - a) * u
}

/// A field's values as a time series, sorted by epoch, one value per epoch.
struct Track<T> {
    times: Vec<GpsTime>,
    values: Vec<T>,
}

impl<T> Default for Track<T> {
    fn default() -> Self {
        Track {
            times: Vec::new(),
            values: Vec::new(),
        }
    }
}

impl<T: Clone> Track<T> {
    fn push(&mut self, t: GpsTime, v: T) {
        self.times.push(t);
        self.values.push(v);
    }

    /// Sorts by epoch (messages need not be in time order) and keeps the first value of
    /// each epoch.
    fn sort(&mut self) {
        if !self.times.windows(2).all(|w| w[0] < w[1]) {
            let mut idx: Vec<usize> = (0..self.times.len()).collect();
            idx.sort_by_key(|&i| self.times[i]);
            idx.dedup_by_key(|i| self.times[*i]);
            self.times = idx.iter().map(|&i| self.times[i]).collect();
            self.values = idx.iter().map(|&i| self.values[i].clone()).collect();
        }
    }

    fn at(
        &self,
        t: GpsTime,
        max_gap_s: f64,
        hint: &mut usize,
        mix: impl Fn(&T, &T, f64) -> T,
    ) -> Option<T> {
        let (k, u) = bracket(&self.times, t, max_gap_s, hint)?;
        if u == 0.0 {
            return Some(self.values[k].clone());
        }
        Some(mix(&self.values[k], &self.values[k + 1], u))
    }
}

/// The per-field tracks of one topic.
#[derive(Default)]
struct Tracks {
    position: Track<Geodetic>,
    attitude: Track<UnitQuaternion<f64>>,
    rates: Track<Vector3<f64>>,
    increments: Track<Vector3<f64>>,
    velocity_ned: Track<Vector3<f64>>,
    velocity_body: Track<Vector3<f64>>,
}

impl Tracks {
    fn sort(&mut self) {
        self.position.sort();
        self.attitude.sort();
        self.rates.sort();
        self.increments.sort();
        self.velocity_ned.sort();
        self.velocity_body.sort();
    }
}

/// Rates of a series: gyro rates as given, or increments over the preceding interval
/// assigned to the interval's middle.
fn rate_track(t: &Tracks) -> Track<Vector3<f64>> {
    if !t.rates.times.is_empty() {
        return Track {
            times: t.rates.times.clone(),
            values: t.rates.values.clone(),
        };
    }
    let inc = &t.increments;
    let mut out = Track::default();
    for k in 1..inc.times.len() {
        let dt = inc.times[k].seconds_since(inc.times[k - 1]);
        let middle = inc.times[k - 1].plus_ns((inc.times[k].ns() - inc.times[k - 1].ns()) / 2);
        if let (true, Ok(middle)) = (dt > 0.0, middle) {
            out.push(middle, inc.values[k] / dt);
        }
    }
    out
}

/// Every topic the user named must be in the file.
fn check_named(path: &Path, c: &Collector, named: &[&String]) -> Result<()> {
    for t in named {
        if !c.seen.iter().any(|(topic, _)| topic == *t) {
            let list: Vec<String> = c.seen.iter().map(|(t, s)| format!("{t} ({s})")).collect();
            return Err(Error::input(
                Location::file(path),
                t.to_string(),
                format!("no such topic; the file has: {}", list.join(", ")),
            ));
        }
    }
    Ok(())
}

/// A source found by schema whose time span misses the trajectory's is not used (e.g. a
/// topic stamped by another clock); a named one is kept and will fail loudly. Returns the
/// notes on the sources dropped.
fn drop_disjoint_sources(
    c: &Collector,
    opts: &McapOptions,
    base: &Series,
    chosen: &mut BTreeMap<Field, usize>,
) -> Vec<String> {
    let span = |s: &Series| (s.all.times[0], s.all.times[s.all.times.len() - 1]);
    let (b0, b1) = span(base);
    let mut unused = Vec::new();
    chosen.retain(|f, i| {
        let s = &c.series[*i];
        let (s0, s1) = span(s);
        let keep = opts.topic_for(*f).is_some() || (s0 <= b1 && s1 >= b0);
        if !keep {
            unused.push(format!(
                "{} from topic '{}' not used: its epochs ({} – {}) do not overlap the trajectory's ({} – {}); name it with {} to force it",
                f.as_str(),
                s.topic,
                s0.describe(),
                s1.describe(),
                b0.describe(),
                b1.describe(),
                flag(*f)
            ));
        }
        keep
    });
    unused
}

/// The chosen tracks of each field.
struct Sources<'a> {
    position: &'a Track<Geodetic>,
    attitude: Option<&'a Track<UnitQuaternion<f64>>>,
    rates: Option<Track<Vector3<f64>>>,
    /// The velocity track and whether it is in the body frame (Odometry twist).
    velocity: Option<(&'a Track<Vector3<f64>>, bool)>,
    /// The rates are NovAtel CORRIMU increments (Earth rate excluded).
    corrimu: bool,
}

impl<'a> Sources<'a> {
    fn new(
        path: &Path,
        c: &'a Collector,
        chosen: &BTreeMap<Field, usize>,
        pos_i: usize,
    ) -> Result<Sources<'a>> {
        let attitude = chosen
            .get(&Field::Attitude)
            .map(|&i| &c.series[i].fields.attitude);
        let velocity = chosen.get(&Field::Velocity).map(|&i| {
            let f = &c.series[i].fields;
            if f.velocity_ned.times.is_empty() {
                (&f.velocity_body, true)
            } else {
                (&f.velocity_ned, false)
            }
        });
        if velocity.is_some_and(|v| v.1) && attitude.is_none() {
            return Err(Error::input(
                Location::file(path),
                c.series[chosen[&Field::Velocity]].topic.clone(),
                "body-frame velocities (Odometry twist) need an attitude source to be turned into NED",
            ));
        }
        Ok(Sources {
            position: &c.series[pos_i].fields.position,
            attitude,
            rates: chosen
                .get(&Field::Rates)
                .map(|&i| rate_track(&c.series[i].fields)),
            velocity,
            corrimu: chosen
                .get(&Field::Rates)
                .is_some_and(|&i| c.series[i].kind.schema == "novatel_oem7_msgs/CORRIMU"),
        })
    }
}

/// The trajectory's samples at the base epochs, each field interpolated from its source.
#[derive(Default)]
struct Sampled {
    t_abs: Vec<GpsTime>,
    offsets: Vec<u64>,
    position: Vec<Geodetic>,
    attitude: Vec<UnitQuaternion<f64>>,
    rates: Vec<Vector3<f64>>,
    velocity: Vec<Vector3<f64>>,
    /// Epochs not bracketed within the gap limit by every source.
    dropped: usize,
}

/// The positions of a position topic between its own epochs, as the rest of ingestion
/// interpolates them ([`crate::trajectory::interpolate`]): a cubic Hermite in ECEF with the
/// three-point stencil velocities of the fixes (no antimeridian or pole to wrap; on a
/// 3°/s turn at 80 m/s with 1 Hz fixes, millimetres where a chord in latitude, longitude
/// and height is 0.5 m off). With fewer than three fixes: the ECEF chord.
struct PositionCurve {
    curve: Option<(crate::trajectory::interpolate::Interpolator, GpsTime)>,
}

impl PositionCurve {
    fn new(track: &Track<Geodetic>, max_gap_s: f64) -> Result<PositionCurve> {
        if track.times.len() < 3 {
            return Ok(PositionCurve { curve: None });
        }
        let columns = Columns {
            epochs: track.times.clone(),
            position: track.values.clone(),
            ..Default::default()
        };
        let locator = SampleLocator::Offsets(vec![0; track.times.len()]);
        let mut traj = Trajectory::new("the position topic", locator, columns, Vec::new())?;
        traj.derive_missing();
        let interp = crate::trajectory::interpolate::Interpolator::new(
            &traj,
            max_gap_s,
            crate::trajectory::interpolate::AttitudeMethod::default(),
        )?;
        Ok(PositionCurve {
            curve: Some((interp, traj.t_ref)),
        })
    }

    /// The position at `t`, between fixes `a` and `b` (`u` of the way).
    fn at(&self, t: GpsTime, a: &Geodetic, b: &Geodetic, u: f64) -> Option<Geodetic> {
        match &self.curve {
            Some((interp, t_ref)) => interp.at(t.seconds_since(*t_ref)).ok().map(|s| s.position),
            None => {
                let (pa, pb) = (geodetic_to_ecef(a), geodetic_to_ecef(b));
                Some(ecef_to_geodetic(&lerp3(&pa, &pb, u)))
            }
        }
    }
}

/// Samples every source at the base epochs (the fixes themselves, or every message of the
/// epochs topic); an epoch some source does not bracket is dropped.
fn sample(src: &Sources, base_epochs: &[(GpsTime, u64)], gap: f64) -> Result<Sampled> {
    let mut out = Sampled::default();
    let mut last: Option<GpsTime> = None;
    let mut hints = [0usize; 4];
    let curve = PositionCurve::new(src.position, gap)?;
    for (t, off) in base_epochs {
        if last == Some(*t) {
            continue;
        }
        // At a fix its own value; between fixes the curve through them.
        let p = bracket(&src.position.times, *t, gap, &mut hints[0]).and_then(|(k, u)| {
            let v = &src.position.values;
            if u == 0.0 {
                Some(v[k])
            } else {
                curve.at(*t, &v[k], &v[k + 1], u)
            }
        });
        let q = src
            .attitude
            .map(|tr| tr.at(*t, gap, &mut hints[1], |a, b, u| a.slerp(b, u)));
        let w = src
            .rates
            .as_ref()
            .map(|tr| tr.at(*t, gap, &mut hints[2], lerp3));
        let v = src
            .velocity
            .map(|tr| tr.0.at(*t, gap, &mut hints[3], lerp3));
        let (Some(p), Some(q), Some(w), Some(v)) = (
            p,
            q.unwrap_or(Some(UnitQuaternion::identity())),
            w.unwrap_or(Some(Vector3::zeros())),
            v.unwrap_or(Some(Vector3::zeros())),
        ) else {
            out.dropped += 1;
            continue;
        };
        last = Some(*t);
        out.t_abs.push(*t);
        out.offsets.push(*off);
        out.position.push(p);
        out.attitude.push(q);
        out.rates.push(w);
        out.velocity.push(if src.velocity.is_some_and(|v| v.1) {
            q * v
        } else {
            v
        });
    }
    Ok(out)
}

/// Which topic fed which field, in which frames and time scale.
fn source_notes(c: &Collector, chosen: &BTreeMap<Field, usize>, base_i: usize) -> Vec<String> {
    let mut notes = Vec::new();
    for (f, &i) in chosen {
        let s = &c.series[i];
        let frames = if s.frames.iter().any(|x| !x.is_empty()) {
            format!(", frame ids: {}", s.frames.join(" → "))
        } else {
            String::new()
        };
        let leap = s
            .leap_s
            .map(|l| format!(", UTC → GPS +{l} s"))
            .unwrap_or_default();
        notes.push(format!(
            "{} ← topic '{}' ({}, {} messages, epoch: {}{leap}{frames}){}",
            f.as_str(),
            s.topic,
            s.schema,
            s.messages,
            s.time_from,
            if i == base_i {
                ""
            } else {
                ", interpolated at the trajectory epochs"
            }
        ));
        notes.push(format!("  {}", s.kind.note));
        if *f == Field::Attitude && s.normalised.0 > 0 {
            notes.push(format!(
                "warning: {} orientation quaternions of topic '{}' normalised (|q| - 1 up to {:.2e})",
                s.normalised.0, s.topic, s.normalised.1
            ));
        }
    }
    notes
}

/// Gyro rates; CORRIMU's with Earth rotation added back, ω_ib' = ω_eb' + R_l'^b' ω_ie^l'.
fn gyro_rates(src: &Sources, s: &Sampled) -> Option<Vec<Vector3<f64>>> {
    src.rates.as_ref()?;
    if !(src.corrimu && src.attitude.is_some()) {
        return Some(s.rates.clone());
    }
    Some(
        s.rates
            .iter()
            .zip(&s.attitude)
            .zip(&s.position)
            .map(|((w, q), p)| {
                let wie = Vector3::new(p.lat_rad.cos(), 0.0, -p.lat_rad.sin()) * EARTH_RATE_RADPS;
                w + q.inverse() * wie
            })
            .collect(),
    )
}

/// The epochs of the trajectory with the byte offset of the message of each.
fn base_epochs(
    base: &Series,
    pos_track: &Track<Geodetic>,
    base_is_position: bool,
) -> Vec<(GpsTime, u64)> {
    if base_is_position {
        // Offsets of the fixes: the messages at those epochs.
        pos_track
            .times
            .iter()
            .map(|t| {
                let k = base.all.times.partition_point(|x| x < t);
                (*t, base.all.values.get(k).copied().unwrap_or(0))
            })
            .collect()
    } else {
        base.all
            .times
            .iter()
            .copied()
            .zip(base.all.values.iter().copied())
            .collect()
    }
}

/// Reads a trajectory from an MCAP file.
pub fn read_trajectory(path: &Path, opts: &McapOptions) -> Result<(Trajectory, ReadReport)> {
    let named = opts.named_topics();
    // Named topics restrict decoding only when every field is named.
    let only = (Field::ALL.iter().all(|f| opts.topic_for(*f).is_some()))
        .then(|| named.iter().map(|s| s.to_string()).collect());
    let (mut c, mut report) = collect(
        path,
        only,
        named.iter().map(|s| s.to_string()).collect(),
        false,
        opts.stamp,
        opts.strict,
    )?;
    check_named(path, &c, &named)?;
    let mut chosen = choose(&c, opts)?;
    let frame_notes = apply_body_frame(&mut c, &chosen, opts);
    let Some(&pos_i) = chosen.get(&Field::Position) else {
        let mut why = format!(
            "no topic gives positions (NavSatFix, INSPVA/INSPVAX, u-blox NavPVT, foxglove.LocationFix; odometry in a local frame is not a geodetic position); topics: {}",
            c.seen.iter().map(|(t, s)| format!("{t} ({s})")).collect::<Vec<_>>().join(", ")
        );
        if !c.refused.is_empty() {
            why += &format!("; not usable: {}", c.refused.join("; "));
        }
        return Err(Error::input_at(Location::file(path), why));
    };
    let base_i = match &opts.epochs_from {
        Some(t) => c.series.iter().position(|s| &s.topic == t).ok_or_else(|| {
            Error::input(
                Location::file(path),
                t.clone(),
                "--epochs-from: the topic has no decodable messages",
            )
        })?,
        None => pos_i,
    };
    let base = &c.series[base_i];
    if base.all.times.is_empty() {
        return Err(Error::input(
            Location::file(path),
            base.topic.clone(),
            "zero messages on the chosen topic",
        ));
    }
    let mut notes = drop_disjoint_sources(&c, opts, base, &mut chosen);
    let gap = opts.max_gap_s;
    let src = Sources::new(path, &c, &chosen, pos_i)?;
    let s = sample(&src, &base_epochs(base, src.position, base_i == pos_i), gap)?;
    if s.t_abs.is_empty() {
        return Err(Error::input(
            Location::file(path),
            base.topic.clone(),
            "no epoch of the topic is covered by every chosen source",
        ));
    }
    notes.extend(source_notes(&c, &chosen, base_i));
    notes.extend(frame_notes);
    if base_i != pos_i {
        notes.push(format!(
            "epochs of topic '{}'; positions interpolated between the fixes by a cubic Hermite in ECEF (three-point stencil velocities)",
            base.topic
        ));
    }
    if s.dropped > 0 {
        notes.push(format!(
            "{} epochs dropped: not bracketed within {gap} s by every source",
            s.dropped
        ));
    }
    let attitude_hpr = src.attitude.map(|_| {
        s.attitude
            .iter()
            .map(|q| HeadingPitchRoll::from_nav_from_body(&q.to_rotation_matrix().into_inner()))
            .collect::<Vec<_>>()
    });
    let gyro = gyro_rates(&src, &s);
    if src.corrimu && src.attitude.is_none() {
        notes
            .push("CORRIMU rates without an attitude source: Earth rotation not added back".into());
    }
    report
        .warnings
        .extend(c.refused.iter().map(|r| format!("topic not used: {r}")));
    let has_velocity = src.velocity.is_some();
    let columns = Columns {
        epochs: s.t_abs,
        position: s.position,
        velocity_ned_mps: has_velocity.then_some(s.velocity),
        attitude: attitude_hpr,
        gyro_radps: gyro,
    };
    let traj = Trajectory::new(path, SampleLocator::Offsets(s.offsets), columns, notes)?;
    Ok((traj, report))
}

/// The static frame tree of a log: `/tf_static` and the constant parts of `/tf`.
pub fn read_frames(path: &Path, strict: bool) -> Result<FrameTree> {
    let (mut c, _) = collect(
        path,
        Some(Vec::new()),
        Vec::new(),
        false,
        Stamp::Log,
        strict,
    )?;
    Ok(FrameTree::new(
        std::mem::take(&mut c.tf_static),
        std::mem::take(&mut c.tf_dynamic),
    ))
}

/// The frame of a series' values of field `f`: the IMU's header frame, an Odometry's
/// child frame; None for sources in a world frame or with frames of their own (NovAtel).
fn value_frame(s: &Series) -> Option<&str> {
    let k = match s.kind.schema {
        "sensor_msgs/Imu" => 0,
        "nav_msgs/Odometry" => 1,
        _ => return None,
    };
    s.frames
        .get(k)
        .map(|f| f.trim().trim_start_matches('/'))
        .filter(|f| !f.is_empty())
}

/// Turns the attitude, rates and body velocities of the chosen sources into the body frame
/// (docs/CONVENTIONS.md §7, [`super::frames`]); returns the notes, a warning for each needed
/// transform that the log does not have.
fn apply_body_frame(
    c: &mut Collector,
    chosen: &BTreeMap<Field, usize>,
    opts: &McapOptions,
) -> Vec<String> {
    let tree = FrameTree::new(
        std::mem::take(&mut c.tf_static),
        std::mem::take(&mut c.tf_dynamic),
    );
    let mut notes = tree.notes.clone();
    let attitude_frame = chosen
        .get(&Field::Attitude)
        .and_then(|&i| value_frame(&c.series[i]).map(str::to_string));
    let Some(body) = opts
        .body_frame
        .clone()
        .map(|b| b.trim_start_matches('/').to_string())
        .or(attitude_frame.clone())
    else {
        return notes;
    };
    notes.push(format!(
        "body frame b' = '{body}' ({})",
        if opts.body_frame.is_some() {
            "--body-frame"
        } else {
            "the attitude topic's frame; --body-frame to choose another"
        }
    ));
    if opts.body_frame.is_some() && !tree.is_empty() && !tree.knows(&body) {
        notes.push(format!(
            "warning: --body-frame '{body}' is not in the log's transforms (frames: {})",
            tree.frames().join(", ")
        ));
    }
    for f in [Field::Attitude, Field::Rates, Field::Velocity] {
        let Some(&i) = chosen.get(&f) else { continue };
        let s = &mut c.series[i];
        let Some(frame) = value_frame(s).map(str::to_string) else {
            continue;
        };
        if frame == body {
            continue;
        }
        let Some(r) = tree.rotation(&frame, &body) else {
            notes.push(format!(
                "warning: no transform between '{frame}' ({} of topic '{}') and the body frame '{body}' in the log (/tf_static or constant /tf{}): its values are used as if they were '{body}''s",
                f.as_str(),
                s.topic,
                if tree.is_empty() { ": the log has none" } else { "" }
            ));
            continue;
        };
        let m = frd_sensor_from_body(&r);
        let mt = m.transpose();
        let t = &mut s.fields;
        match f {
            Field::Attitude => {
                let mq = UnitQuaternion::from_rotation_matrix(
                    &nalgebra::Rotation3::from_matrix_unchecked(m),
                );
                for q in &mut t.attitude.values {
                    *q *= mq;
                }
            }
            Field::Rates => t.rates.values.iter_mut().for_each(|w| *w = mt * *w),
            _ => t.velocity_body.values.iter_mut().for_each(|v| *v = mt * *v),
        }
        notes.push(format!(
            "{} of topic '{}' turned from frame '{frame}' into '{body}' ({:.3}° apart)",
            f.as_str(),
            s.topic,
            r.angle().to_degrees()
        ));
    }
    notes
}

/// Exposure events from an MCAP topic: TimeReference trigger messages (epoch `time_ref`
/// by default) or the header stamps of any header-carrying message (images, camera
/// info). Event ids are the 1-based message numbers in time order.
pub fn read_events(
    path: &Path,
    topic: &str,
    stamp: Stamp,
    strict: bool,
) -> Result<(Vec<ExposureEvent>, ReadReport)> {
    let (c, report) = collect(
        path,
        Some(vec![topic.to_string()]),
        vec![topic.to_string()],
        true,
        stamp,
        strict,
    )?;
    let s = c.series.first().ok_or_else(|| {
        Error::input(
            Location::file(path),
            topic,
            "the topic has no decodable messages",
        )
    })?;
    if s.all.times.is_empty() {
        return Err(Error::input(
            Location::file(path),
            topic,
            "zero messages on the chosen topic",
        ));
    }
    Ok((
        s.all
            .times
            .iter()
            .enumerate()
            .map(|(k, t)| ExposureEvent {
                id: format!("{}", k + 1),
                time: EventTime::Gps(*t),
                line: k + 1,
                camera_offset_ned_m: None,
            })
            .collect(),
        report,
    ))
}
