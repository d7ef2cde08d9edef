//! `syncal ingest`: trajectory log + exposure events → exposure-epoch table.
//!
//! The flags map onto the library's options here (clap stays in `src/cli`): the
//! trajectory onto [`TrajectoryInput`], the events onto [`EventsInput`], the limits and
//! choices onto [`IngestOptions`].

use clap::{Args, ValueEnum};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use syncal::error::{Error, Result};
use syncal::frames::{Geodetic, GpsTime};
use syncal::ingest::{ingest, IngestOptions, Ingested, VelocityFrom};
use syncal::io::events::{read_exposure_events, EventFormat, EventsInput, TimeScale};
use syncal::io::nav::columns::{ColumnMap, QuaternionFrame};
use syncal::io::nav::csv::CsvOptions;
use syncal::io::nav::mcap::{McapOptions, Stamp, TopicInfo};
use syncal::io::nav::{read_trajectory, TrajectoryFormat, TrajectoryInput};
use syncal::io::project::exposures;
use syncal::trajectory::validate::{Limits, DEFAULT_MAX_GAP_S, DEFAULT_MAX_SPEED_MPS};

/// Trajectory file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FormatArg {
    /// From the content (MCAP magic, PHOTO lines, NMEA sentences) or the extension (.out/.sbet → sbet);
    /// anything else → csv.
    Auto,
    Csv,
    Sbet,
    /// MCAP log (ROS 2 CDR, Foxglove JSON/protobuf messages).
    Mcap,
    /// Logger PHOTO lines (position and attitude at each exposure).
    Photo,
    /// NMEA 0183 sentences (GGA, RMC, ZDA; PASHR, PTNTHPR attitude).
    Nmea,
    /// RTKLIB / Emlid Studio solution (.pos: lat/lon/height, ECEF or baselines; GPST, UTC, JST).
    Rtklib,
    /// NovAtel OEM ASCII logs (INSPVAA/INSPVASA, INSPVAXA; BESTPOSA without INS).
    Novatel,
    /// A KITTI raw oxts folder (timestamps.txt + data/*.txt; needs --undulation-m).
    Kitti,
}

impl From<FormatArg> for TrajectoryFormat {
    fn from(f: FormatArg) -> Self {
        match f {
            FormatArg::Auto => TrajectoryFormat::Auto,
            FormatArg::Csv => TrajectoryFormat::Csv,
            FormatArg::Sbet => TrajectoryFormat::Sbet,
            FormatArg::Mcap => TrajectoryFormat::Mcap,
            FormatArg::Photo => TrajectoryFormat::Photo,
            FormatArg::Nmea => TrajectoryFormat::Nmea,
            FormatArg::Rtklib => TrajectoryFormat::Rtklib,
            FormatArg::Novatel => TrajectoryFormat::Novatel,
            FormatArg::Kitti => TrajectoryFormat::Kitti,
        }
    }
}

/// Event file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum EventFormatArg {
    /// Detected from the content.
    Auto,
    /// CSV with an id column and a time column named by its scale.
    Csv,
    /// A POSPac export, event or EO file (detected).
    Pospac,
    /// POSPac "POS Output Utility" event export.
    PospacEvent,
    /// POSPac EO text file (ID #EVENT TIME …).
    PospacEo,
    /// iXblue InsSynchro export (UTC date, time, counter).
    Inssynchro,
    /// Logger PHOTO lines (Unix time, position, attitude).
    Photo,
    /// One time per line, in the scale of --events-time-scale.
    Times,
    /// Any trigger log: InsSynchro, PHOTO or one time per line (detected).
    Trigger,
    /// RTKLIB / Emlid Studio `_events.pos` (one line per camera event mark; id = ordinal).
    Rtklib,
    /// NovAtel ASCII mark logs: MARKTIMEA, MARKnPVAA, MARKnPOSA (id = ordinal).
    Novatel,
}

impl From<EventFormatArg> for EventFormat {
    fn from(f: EventFormatArg) -> Self {
        match f {
            EventFormatArg::Auto => EventFormat::Auto,
            EventFormatArg::Csv => EventFormat::Csv,
            EventFormatArg::Pospac => EventFormat::Pospac,
            EventFormatArg::PospacEvent => EventFormat::PospacEvent,
            EventFormatArg::PospacEo => EventFormat::PospacEo,
            EventFormatArg::Inssynchro => EventFormat::InsSynchro,
            EventFormatArg::Photo => EventFormat::Photo,
            EventFormatArg::Times => EventFormat::Times,
            EventFormatArg::Trigger => EventFormat::Trigger,
            EventFormatArg::Rtklib => EventFormat::Rtklib,
            EventFormatArg::Novatel => EventFormat::Novatel,
        }
    }
}

/// Time scales of a plain trigger log.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum TimeScaleArg {
    Gps,
    GpsSow,
    Utc,
    UnixS,
    UnixNs,
}

impl From<TimeScaleArg> for TimeScale {
    fn from(t: TimeScaleArg) -> Self {
        match t {
            TimeScaleArg::Gps => TimeScale::Gps,
            TimeScaleArg::GpsSow => TimeScale::GpsSow,
            TimeScaleArg::Utc => TimeScale::Utc,
            TimeScaleArg::UnixS => TimeScale::UnixS,
            TimeScaleArg::UnixNs => TimeScale::UnixNs,
        }
    }
}

/// Which stamp is a message's epoch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum StampArg {
    /// The time the message defines (GNSS time in NovAtel messages, TimeReference
    /// time_ref, Foxglove timestamp, else header.stamp).
    Message,
    /// header.stamp (UTC).
    Header,
    /// The recorder's MCAP log_time (UTC).
    Log,
}

impl From<StampArg> for Stamp {
    fn from(s: StampArg) -> Self {
        match s {
            StampArg::Message => Stamp::Message,
            StampArg::Header => Stamp::Header,
            StampArg::Log => Stamp::Log,
        }
    }
}

/// Where exposure velocities come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum VelocityFromArg {
    /// The log's velocities (or the stencil on the log's own samples when it has none).
    Log,
    /// Three-point stencil on the positions at the exposure epochs.
    Exposures,
}

impl From<VelocityFromArg> for VelocityFrom {
    fn from(v: VelocityFromArg) -> Self {
        match v {
            VelocityFromArg::Log => VelocityFrom::Log,
            VelocityFromArg::Exposures => VelocityFrom::Exposures,
        }
    }
}

/// Options of MCAP logs.
#[derive(Args, Debug, Clone)]
pub struct McapArgs {
    /// List the topics of an MCAP file (topic, schema, encoding, count, rate, span) and exit.
    #[arg(long, value_name = "FILE")]
    pub list_topics: Option<PathBuf>,
    /// MCAP topic of positions (default: detected by schema).
    #[arg(long, value_name = "TOPIC")]
    pub position_topic: Option<String>,
    /// MCAP topic of attitudes.
    #[arg(long, value_name = "TOPIC")]
    pub attitude_topic: Option<String>,
    /// MCAP topic of angular rates.
    #[arg(long, value_name = "TOPIC")]
    pub rates_topic: Option<String>,
    /// MCAP topic of velocities.
    #[arg(long, value_name = "TOPIC")]
    pub velocity_topic: Option<String>,
    /// MCAP topic whose epochs are the trajectory's (default: the position topic).
    #[arg(long, value_name = "TOPIC")]
    pub epochs_from: Option<String>,
    /// MCAP topic of exposure events (TimeReference, or any header-stamped message such as
    /// images); read from --events if that is an MCAP file, else from the trajectory.
    #[arg(long, value_name = "TOPIC")]
    pub events_topic: Option<String>,
    /// Which stamp is a message's epoch.
    #[arg(long, value_enum, default_value = "message")]
    pub stamp: StampArg,
    /// ROS frame whose attitude, rates and velocity the trajectory gives; the sensors'
    /// values are carried into it with /tf_static (and constant /tf) transforms (default:
    /// the attitude topic's frame, e.g. the IMU's header.frame_id).
    #[arg(long, value_name = "FRAME")]
    pub body_frame: Option<String>,
    /// Refuse instead of warn: an MCAP file that ends early, an implausible trajectory
    /// (velocities against positions, heading against track, roll).
    #[arg(long)]
    pub strict: bool,
}

/// How to read a trajectory log: the options `ingest` and `info` share.
#[derive(Args, Debug, Clone)]
pub struct LogArgs {
    #[arg(long, value_enum, default_value = "auto")]
    pub format: FormatArg,
    /// Column map: field=column[:unit],… (fields: time, gps_week, lat, lon, h, ecef_x…, e, n, u, vn, ve, vd, vu, vx_ecef…, heading, pitch, roll, wx, wy, wz).
    #[arg(long, value_name = "MAP")]
    pub columns: Option<String>,
    /// Column map as a TOML file ([columns] table, optional delimiter, comment, names).
    #[arg(long, value_name = "FILE")]
    pub columns_file: Option<PathBuf>,
    /// Column names for a CSV without a header line, comma separated.
    #[arg(long, value_name = "NAMES")]
    pub names: Option<String>,
    /// CSV delimiter: , ; tab whitespace (default: detected).
    #[arg(long)]
    pub delimiter: Option<String>,
    /// Frames of quaternion attitude columns (qw, qx, qy, qz): flu-enu (the body FLU in an
    /// ENU world, as ROS, TUM and EuRoC; default) or frd-ned (R_b'^l' itself).
    #[arg(long, value_name = "FRAMES")]
    pub quaternion_frame: Option<String>,
    /// GPS week of seconds-of-week times (SBET, CSV without a week column).
    #[arg(long)]
    pub gps_week: Option<i64>,
    /// A UTC date (YYYY-MM-DD) in the GPS week of seconds-of-week times.
    #[arg(long)]
    pub gps_date: Option<chrono::NaiveDate>,
    /// Mapping-frame origin lat_deg,lon_deg,h_m (default: the first exposure).
    #[arg(long, value_name = "LAT,LON,H", allow_hyphen_values = true)]
    pub origin: Option<String>,
    /// Drop the log's records before this time: continuous GPS seconds, WEEK:SOW or ISO UTC
    /// (a logger's lines before its first fix or before its clock was set).
    #[arg(long, value_name = "TIME", allow_hyphen_values = true)]
    pub min_time: Option<String>,
    /// A sample interval longer than this is a gap (s); exposures inside gaps are refused.
    #[arg(long, default_value_t = DEFAULT_MAX_GAP_S)]
    pub max_gap_s: f64,
    /// Largest plausible speed (m/s).
    #[arg(long, default_value_t = DEFAULT_MAX_SPEED_MPS)]
    pub max_speed_mps: f64,
    /// GNSS solution qualities to keep, names or RTKLIB Q codes: fix (1), float (2), sbas (3),
    /// dgps (4), single (5), ppp (6); e.g. --keep-q fix,float (default: all, with a warning
    /// when they are mixed).
    #[arg(long, value_name = "LIST")]
    pub keep_q: Option<String>,
    /// Geoid undulation N (m) for heights above mean sea level in a log that does not carry
    /// it (KITTI oxts): h = height + N.
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub undulation_m: Option<f64>,
}

#[derive(Args, Debug, Clone)]
pub struct IngestArgs {
    /// Trajectory log: CSV/text, SBET, MCAP, NMEA, RTKLIB .pos, NovAtel ASCII, PHOTO lines, or a KITTI oxts folder.
    #[arg(long, value_name = "FILE", required_unless_present = "list_topics")]
    pub trajectory: Option<PathBuf>,
    #[command(flatten)]
    pub log: LogArgs,
    /// Exposure events file (or an MCAP file with --events-topic).
    #[arg(long, value_name = "FILE", required_unless_present_any = ["list_topics", "events_topic"])]
    pub events: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "auto")]
    pub events_format: EventFormatArg,
    /// Time scale of a plain trigger log (one time per line), or of the file names of a
    /// folder of images named by their time (EuRoC cam0/data/: unix-ns).
    #[arg(long, value_enum)]
    pub events_time_scale: Option<TimeScaleArg>,
    /// Image names of the events: `ID NAME` lines (e.g. InsSynchro counter → image), or one
    /// name per line in event order. An iXblue `images.txt` beside an InsSynchro export is
    /// read without it.
    #[arg(long, value_name = "FILE")]
    pub image_names: Option<PathBuf>,
    /// Where exposure velocities come from.
    #[arg(long, value_enum, default_value = "log")]
    pub velocity_from: VelocityFromArg,
    /// List and omit exposures outside the trajectory or inside gaps instead of failing.
    #[arg(long)]
    pub skip_refused: bool,
    /// Output exposure table (CSV).
    #[arg(
        short,
        long,
        value_name = "FILE",
        required_unless_present = "list_topics"
    )]
    pub output: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long)]
    pub quiet: bool,
    /// Print the summary as JSON (and --list-topics as a JSON array).
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub mcap: McapArgs,
}

/// One ingestion run in library terms: what the flags (or the demo) ask for.
pub struct Job {
    pub trajectory: PathBuf,
    pub input: TrajectoryInput,
    pub events_path: PathBuf,
    pub events: EventsInput,
    pub options: IngestOptions,
    pub output: PathBuf,
    /// The column-map file, when one is used (an input the output must not replace).
    pub columns_file: Option<PathBuf>,
    /// Show a spinner while a large log is read (on a terminal).
    pub progress: bool,
    /// The image names of the events (`--image-names`).
    pub image_names: Option<PathBuf>,
}

impl LogArgs {
    /// The validation limits.
    pub fn limits(&self) -> Limits {
        Limits {
            max_gap_s: self.max_gap_s,
            max_speed_mps: self.max_speed_mps,
        }
    }

    /// The mapping-frame origin, when given.
    pub fn origin(&self) -> Result<Option<Geodetic>> {
        self.origin.as_deref().map(parse_origin).transpose()
    }

    fn csv_options(&self) -> Result<CsvOptions> {
        let mut map = match &self.columns_file {
            Some(p) => ColumnMap::from_toml_file(p)?,
            None => ColumnMap::default(),
        };
        if let Some(c) = &self.columns {
            map = map.merged_with(ColumnMap::parse_cli(c)?);
        }
        if let Some(n) = &self.names {
            map.names = Some(n.split(',').map(|s| s.trim().to_string()).collect());
        }
        if let Some(d) = &self.delimiter {
            map.delimiter = Some(d.clone());
        }
        if let Some(q) = &self.quaternion_frame {
            map.quaternion_frame = Some(QuaternionFrame::parse(q).ok_or_else(|| {
                Error::Config(format!(
                    "--quaternion-frame '{q}': expected flu-enu (ROS, TUM, EuRoC) or frd-ned"
                ))
            })?);
        }
        Ok(CsvOptions {
            map,
            gps_week: None,
            origin: self.origin()?,
            min_time: None,
        })
    }

    /// How to read the trajectory.
    pub fn trajectory_input(&self, mcap: McapOptions) -> Result<TrajectoryInput> {
        Ok(TrajectoryInput {
            format: self.format.into(),
            gps_week: gps_week(self)?,
            csv: self.csv_options()?,
            mcap,
            min_time: self.min_time.as_deref().map(parse_min_time).transpose()?,
            keep_q: match &self.keep_q {
                Some(k) => syncal::io::nav::rtklib::parse_qualities(k)
                    .map_err(|m| Error::Config(format!("--keep-q: {m}")))?,
                None => Vec::new(),
            },
            undulation_m: self.undulation_m,
        })
    }
}

impl IngestArgs {
    fn trajectory_path(&self) -> Result<&Path> {
        self.trajectory
            .as_deref()
            .ok_or_else(|| Error::Config("give the trajectory log with --trajectory FILE".into()))
    }

    fn mcap_options(&self) -> McapOptions {
        let m = &self.mcap;
        McapOptions {
            position_topic: m.position_topic.clone(),
            attitude_topic: m.attitude_topic.clone(),
            rates_topic: m.rates_topic.clone(),
            velocity_topic: m.velocity_topic.clone(),
            epochs_from: m.epochs_from.clone(),
            stamp: m.stamp.into(),
            strict: m.strict,
            max_gap_s: self.log.max_gap_s,
            body_frame: m.body_frame.clone(),
        }
    }

    /// Where the events are and how to read them: an events file, or an MCAP topic (of
    /// --events if given, else of the trajectory log).
    pub fn events_input(&self) -> Result<(PathBuf, EventsInput)> {
        if let Some(topic) = &self.mcap.events_topic {
            let path = match &self.events {
                Some(p) => p.clone(),
                None => self.trajectory_path()?.to_path_buf(),
            };
            let input = EventsInput::McapTopic {
                topic: topic.clone(),
                stamp: self.mcap.stamp.into(),
                strict: self.mcap.strict,
            };
            return Ok((path, input));
        }
        let path = self.events.clone().ok_or_else(|| {
            Error::Config(
                "give the exposure events with --events FILE (or --events-topic TOPIC)".into(),
            )
        })?;
        let input = EventsInput::File {
            format: self.events_format.into(),
            scale: self.events_time_scale.map(Into::into),
        };
        Ok((path, input))
    }

    /// The run these flags ask for.
    pub fn job(&self) -> Result<Job> {
        let output = self
            .output
            .clone()
            .ok_or_else(|| Error::Config("give the output table with -o FILE".into()))?;
        let (events_path, events) = self.events_input()?;
        let limits = self.log.limits();
        limits.check()?;
        Ok(Job {
            trajectory: self.trajectory_path()?.to_path_buf(),
            input: self.log.trajectory_input(self.mcap_options())?,
            events_path,
            events,
            options: IngestOptions {
                limits,
                origin: self.log.origin()?,
                velocity_from: self.velocity_from.into(),
                skip_refused: self.skip_refused,
                strict: self.mcap.strict,
                ..Default::default()
            },
            output,
            columns_file: self.log.columns_file.clone(),
            image_names: self.image_names.clone(),
            progress: !self.quiet,
        })
    }
}

pub fn parse_origin(text: &str) -> Result<Geodetic> {
    let v: Vec<f64> = text
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| Error::Config(format!("--origin '{text}' is not lat_deg,lon_deg,h_m")))?;
    match v.as_slice() {
        [lat, lon, h] => {
            let g = Geodetic::from_deg(*lat, *lon, *h);
            g.check()
                .map_err(|e| Error::Config(format!("--origin '{text}': {e}")))?;
            Ok(g)
        }
        _ => Err(Error::Config(format!(
            "--origin '{text}' is not lat_deg,lon_deg,h_m"
        ))),
    }
}

fn gps_week(args: &LogArgs) -> Result<Option<i64>> {
    match (args.gps_week, args.gps_date) {
        (Some(_), Some(_)) => Err(Error::Config(
            "give --gps-week or --gps-date, not both".into(),
        )),
        (Some(w), None) => Ok(Some(w)),
        (None, Some(d)) => GpsTime::week_of_date(d)
            .map(Some)
            .map_err(|e| Error::Config(e.to_string())),
        (None, None) => Ok(None),
    }
}

fn spinner(enabled: bool, msg: &str) -> Option<indicatif::ProgressBar> {
    if !enabled {
        return None;
    }
    let pb = indicatif::ProgressBar::new_spinner();
    pb.set_message(msg.to_string());
    pb.enable_steady_tick(std::time::Duration::from_millis(120));
    Some(pb)
}

/// Runs one ingestion: reads the trajectory and the events, interpolates, writes the table.
pub fn ingest_to_file(job: &Job) -> Result<Ingested> {
    let mut inputs = vec![
        ("--trajectory".to_string(), job.trajectory.clone()),
        ("--events".to_string(), job.events_path.clone()),
    ];
    if let Some(p) = &job.columns_file {
        inputs.push(("--columns-file".to_string(), p.clone()));
    }
    if let Some(p) = &job.image_names {
        inputs.push(("--image-names".to_string(), p.clone()));
    }
    syncal::io::atomic::refuse_output_over_inputs(&job.output, false, &inputs)?;
    let big = std::fs::metadata(&job.trajectory)
        .map(|m| m.len() > 16 << 20)
        .unwrap_or(false);
    let pb = spinner(
        job.progress && big && std::io::stderr().is_terminal(),
        "reading trajectory",
    );
    let traj = read_trajectory(&job.trajectory, &job.input)?;
    let mut events = read_exposure_events(&job.events_path, &job.events)?;
    let names = job
        .image_names
        .clone()
        .or_else(|| syncal::io::events::names_beside_inssynchro(&job.events_path));
    let named = match &names {
        Some(p) => Some(syncal::io::events::name_events(&mut events, p)?),
        None => None,
    };
    if let Some(pb) = &pb {
        pb.set_message(format!("interpolating {} exposures", events.len()));
    }
    let mut ing = ingest(traj, &events, &job.events_path, &job.options)?;
    ing.table.notes.extend(named);
    exposures::write(&job.output, &ing.table, "syncal ingest")?;
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    Ok(ing)
}

/// A short human summary of an ingestion.
pub fn summary(ing: &Ingested, output: &Path) -> String {
    let (t0, t1) = ing.trajectory_span;
    let mut s = String::new();
    s += &format!(
        "trajectory  {}: {} records at {:.1} Hz, {:.3} s from {} (GPS week {}, SOW {:.3})\n",
        ing.table.trajectory_source.display(),
        ing.trajectory_records,
        ing.trajectory_rate_hz,
        t1.seconds_since(t0),
        t0.to_utc().format("%Y-%m-%dT%H:%M:%S%.3fZ"),
        t0.week(),
        t0.seconds_of_week()
    );
    for n in &ing.table.notes {
        s += &format!("  note: {n}\n");
    }
    if ing.validation.gaps.is_empty() {
        s += "  gaps: none\n";
    } else {
        s += &format!("  gaps: {}\n", ing.validation.gaps.len());
        for g in ing.validation.gaps.iter().take(10) {
            s += &format!(
                "    {:.3} s long, starting {:.3} s after the first record\n",
                g.length_s, g.start_s
            );
        }
    }
    s += &format!(
        "exposures   {} matched, {} refused\n",
        ing.table.rows.len(),
        ing.refused.len()
    );
    for r in &ing.refused {
        s += &format!(
            "  refused '{}' (line {}) at {} GPS s: {}\n",
            r.event.id,
            r.event.line,
            r.epoch
                .map(|e| e.to_gps_seconds_string())
                .unwrap_or_default(),
            r.reason
        );
    }
    if let Some(r) = ing.table.rows.first() {
        s += &format!("  velocity source: {}\n", r.velocity_source.as_str());
    }
    let o = ing.table.frame.origin;
    s += &format!(
        "mapping frame origin {:.9} deg, {:.9} deg, {:.3} m\nwrote {}\n",
        o.lat_rad.to_degrees(),
        o.lon_rad.to_degrees(),
        o.h_m,
        output.display()
    );
    s
}

/// A recorder log time (Unix ns, UTC) as ISO UTC, "-" when absent.
fn log_time_utc(ns: Option<u64>) -> String {
    ns.and_then(|n| i64::try_from(n).ok())
        .map(|n| {
            chrono::DateTime::<chrono::Utc>::from_timestamp_nanos(n)
                .format("%Y-%m-%dT%H:%M:%S%.3fZ")
                .to_string()
        })
        .unwrap_or_else(|| "-".into())
}

/// The `--list-topics` table.
pub fn topic_table(topics: &[TopicInfo]) -> String {
    let mut s = format!(
        "{:<40} {:<44} {:<10} {:<9} {:>8} {:>8} {:>9}  {:<24} {:<24}  {}\n",
        "topic",
        "schema",
        "schema enc",
        "msg enc",
        "count",
        "rate Hz",
        "span s",
        "first (log time, UTC)",
        "last (log time, UTC)",
        "syncal reads"
    );
    for t in topics {
        let feeds: Vec<&str> = t.feeds.iter().map(|f| f.as_str()).collect();
        s += &format!(
            "{:<40} {:<44} {:<10} {:<9} {:>8} {:>8.2} {:>9.3}  {:<24} {:<24}  {}\n",
            t.topic,
            t.schema,
            t.schema_encoding,
            t.message_encoding,
            t.count,
            t.rate_hz(),
            t.span_s(),
            log_time_utc(t.first_log_ns),
            log_time_utc(t.last_log_ns),
            if feeds.is_empty() {
                "-".to_string()
            } else {
                feeds.join(", ")
            }
        );
    }
    s
}

/// The summary as JSON.
pub fn summary_json(ing: &Ingested, output: &Path) -> serde_json::Value {
    let (t0, t1) = ing.trajectory_span;
    serde_json::json!({
        "trajectory": ing.table.trajectory_source.display().to_string(),
        "records": ing.trajectory_records,
        "rate_hz": ing.trajectory_rate_hz,
        "span_s": t1.seconds_since(t0),
        "start_gps_s": t0.to_gps_seconds_string(),
        "notes": ing.table.notes,
        "gaps": ing.validation.gaps.iter().map(|g| serde_json::json!({"start_s": g.start_s, "length_s": g.length_s})).collect::<Vec<_>>(),
        "matched": ing.table.rows.len(),
        "refused": ing.refused.iter().map(|r| serde_json::json!({"id": r.event.id, "line": r.event.line, "reason": r.reason})).collect::<Vec<_>>(),
        "velocity_source": ing.table.rows.first().map(|r| r.velocity_source.as_str()),
        "origin_deg_m": [ing.table.frame.origin.lat_rad.to_degrees(), ing.table.frame.origin.lon_rad.to_degrees(), ing.table.frame.origin.h_m],
        "output": output.display().to_string(),
    })
}

pub fn run(args: IngestArgs) -> Result<()> {
    if let Some(file) = &args.mcap.list_topics {
        let (topics, report) = syncal::io::nav::mcap::list_topics(file, args.mcap.strict)?;
        if args.json {
            let v: Vec<serde_json::Value> = topics
                .iter()
                .map(|t| {
                    serde_json::json!({
                        "topic": t.topic, "schema": t.schema, "schema_encoding": t.schema_encoding,
                        "message_encoding": t.message_encoding, "count": t.count,
                        "rate_hz": t.rate_hz(), "span_s": t.span_s(),
                        "first_log_time_utc": log_time_utc(t.first_log_ns),
                        "last_log_time_utc": log_time_utc(t.last_log_ns),
                        "feeds": t.feeds.iter().map(|f| f.as_str()).collect::<Vec<_>>(),
                    })
                })
                .collect();
            sayln!("{}", serde_json::Value::Array(v));
        } else {
            say!("{}", topic_table(&topics));
        }
        for w in &report.warnings {
            eprintln!("warning: {w}");
        }
        return Ok(());
    }
    let job = args.job()?;
    let ing = ingest_to_file(&job)?;
    if args.json {
        sayln!("{}", summary_json(&ing, &job.output));
    } else if !args.quiet {
        say!("{}", summary(&ing, &job.output));
    }
    Ok(())
}

/// `--min-time`: continuous GPS seconds, WEEK:SOW, or an ISO-8601 UTC time.
fn parse_min_time(text: &str) -> Result<GpsTime> {
    let bad = |why: String| Error::Config(format!("--min-time '{text}': {why}"));
    let t = text.trim();
    if let Some((w, sow)) = t
        .split_once(':')
        .filter(|(w, _)| w.chars().all(|c| c.is_ascii_digit()))
    {
        let week: i64 = w
            .parse()
            .map_err(|_| bad("the week is not an integer".into()))?;
        let sow: f64 = sow
            .parse()
            .map_err(|_| bad("the seconds of week are not a number".into()))?;
        return GpsTime::from_week_sow(week, sow).map_err(|e| bad(e.to_string()));
    }
    if t.parse::<f64>().is_ok() {
        return GpsTime::parse_gps_seconds(t).map_err(|e| bad(e.to_string()));
    }
    GpsTime::parse_utc_iso(t)
        .map_err(|e| bad(format!("{e}; or give continuous GPS seconds or WEEK:SOW")))
}
