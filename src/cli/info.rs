//! `syncal info FILE`: what a trajectory log holds, before it is used — the format read,
//! records, rate, span (GPS week/SOW and ISO UTC), the fields present and where they come
//! from, gaps against `--max-gap-s`, the reader's notes and the plausibility findings
//! ([`syncal::trajectory::plausibility`]). No events needed.
//!
//! An events file (InsSynchro, POSPac events, DJI MRK, a folder of images, …) is summarised
//! as events: the format, the count, the span, the first and last names and the reader's
//! notes. A file that is both (PHOTO lines, DJI MRK) gets both summaries.

use super::common::{EventReadArgs, LogArgs, StampArg};
use clap::Args;
use std::path::PathBuf;
use syncal::error::Result;
use syncal::frames::GpsTime;
use syncal::ingest::event::EventTime;
use syncal::io::events::{detect_file, read_exposure_events_since, EventFormat};
use syncal::io::nav::mcap::McapOptions;
use syncal::io::nav::{read_trajectory, TrajectoryFormat};
use syncal::trajectory::validate::validate;
use syncal::trajectory::Trajectory;

#[derive(Args, Debug, Clone)]
pub struct InfoArgs {
    /// Trajectory log (any format ingest reads: CSV/text, TUM, EuRoC, SBET, MCAP, NMEA,
    /// RTKLIB .pos, NovAtel ASCII, PHOTO lines, a KITTI oxts folder).
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    #[command(flatten)]
    pub log: LogArgs,
    /// MCAP: the ROS frame whose attitude, rates and velocity are given (see ingest).
    #[arg(long, value_name = "FRAME")]
    pub body_frame: Option<String>,
    /// MCAP: which stamp is a message's epoch (see ingest).
    #[arg(long, value_enum, default_value = "message")]
    pub stamp: StampArg,
    /// Reading FILE as exposure events (--events-format names the format; by default FILE
    /// is a trajectory log, or events when its content is an events file's).
    #[command(flatten)]
    pub events: EventReadArgs,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// What `info` says of a log.
struct Info {
    format: &'static str,
    records: usize,
    median_interval_s: Option<f64>,
    first: String,
    last: String,
    duration_s: f64,
    fields: Vec<(&'static str, String)>,
    gaps: usize,
    longest_gap_s: f64,
    notes: Vec<String>,
}

fn describe(args: &InfoArgs, format: &'static str, traj: &Trajectory) -> Result<Info> {
    let limits = args.log.limits();
    limits.check()?;
    let v = validate(traj, &limits)?;
    let source = |s: Option<syncal::trajectory::Source>| s.map_or("log", |s| s.as_str());
    let mut fields = vec![("position", "log".to_string())];
    if traj.velocity_ned_mps.is_some() {
        fields.push(("velocity", source(traj.velocity_source).to_string()));
    }
    if traj.attitude.is_some() {
        fields.push(("attitude", "log".to_string()));
    }
    if traj.gyro_radps.is_some() {
        fields.push(("gyro rates", source(traj.rates_source).to_string()));
    }
    let (first, last) = traj
        .span()
        .map_or((String::new(), String::new()), |(a, b)| {
            (a.describe(), b.describe())
        });
    Ok(Info {
        format,
        records: traj.len(),
        median_interval_s: traj.median_interval_s(),
        first,
        last,
        duration_s: traj.t_s.last().copied().unwrap_or(0.0),
        fields,
        gaps: v.gaps.len(),
        longest_gap_s: v.gaps.iter().map(|g| g.length_s).fold(0.0, f64::max),
        notes: traj
            .notes
            .iter()
            .cloned()
            .chain(
                syncal::trajectory::plausibility::check(traj, limits.max_gap_s)
                    .into_iter()
                    .map(|f| format!("warning: {f}")),
            )
            .collect(),
    })
}

fn text(i: &Info, args: &InfoArgs) -> String {
    let rate = i.median_interval_s.map_or("–".to_string(), |d| {
        format!("{:.3} Hz (median interval {d:.4} s)", 1.0 / d)
    });
    let mut s = format!(
        "{}\n  format: {}\n  records: {}\n  rate: {rate}\n  span: {} to {} ({:.3} s)\n  fields: {}\n",
        args.file.display(),
        i.format,
        i.records,
        i.first,
        i.last,
        i.duration_s,
        i.fields
            .iter()
            .map(|(f, s)| format!("{f} ({s})"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    s += &if i.gaps == 0 {
        format!("  gaps: none above --max-gap-s {} s\n", args.log.max_gap_s)
    } else {
        format!(
            "  gaps: {} intervals above --max-gap-s {} s, the longest {:.3} s\n",
            i.gaps, args.log.max_gap_s, i.longest_gap_s
        )
    };
    for n in &i.notes {
        s += &format!("  note: {n}\n");
    }
    s
}

fn json(i: &Info, args: &InfoArgs) -> serde_json::Value {
    serde_json::json!({
        "file": args.file.display().to_string(),
        "format": i.format,
        "records": i.records,
        "median_interval_s": i.median_interval_s.map(GpsTime::round_ns),
        "first": i.first,
        "last": i.last,
        "duration_s": GpsTime::round_ns(i.duration_s),
        "fields": i.fields.iter().map(|(f, s)| serde_json::json!({"field": f, "source": s})).collect::<Vec<_>>(),
        "max_gap_s": args.log.max_gap_s,
        "gaps": i.gaps,
        "longest_gap_s": GpsTime::round_ns(i.longest_gap_s),
        "notes": i.notes,
    })
}

/// What `info` says of an events file.
struct EventsInfo {
    format: String,
    count: usize,
    first: String,
    last: String,
    duration_s: Option<f64>,
    median_interval_s: Option<f64>,
    first_id: String,
    last_id: String,
    notes: Vec<String>,
}

fn events_info(args: &InfoArgs) -> Result<EventsInfo> {
    let input = args.events.file_input()?;
    let format = match args.events.events_format.into() {
        EventFormat::Auto if args.file.is_dir() => "image folder".to_string(),
        EventFormat::Auto => detect_file(&args.file)?.name().to_string(),
        f => f.name().to_string(),
    };
    let min_time = args.log.min_time()?;
    let (events, notes) = read_exposure_events_since(&args.file, &input, min_time)?;
    // Nanoseconds, so that spans and intervals are exact decimals.
    let mut times: Vec<(i64, String)> = events
        .iter()
        .map(|e| match e.time {
            EventTime::Gps(t) => (t.ns(), t.describe()),
            EventTime::SecondsOfWeek(sow) => (
                (sow * 1e9).round() as i64,
                format!("SOW {sow:.3} (week not in the file)"),
            ),
        })
        .collect();
    times.sort_by_key(|t| t.0);
    let seconds = |ns: i64| ns as f64 / 1e9;
    let intervals: Vec<f64> = times.windows(2).map(|w| seconds(w[1].0 - w[0].0)).collect();
    let one_week = events.iter().all(|e| matches!(e.time, EventTime::Gps(_)))
        || events
            .iter()
            .all(|e| matches!(e.time, EventTime::SecondsOfWeek(_)));
    let (first, last) = (times.first(), times.last());
    Ok(EventsInfo {
        format,
        count: events.len(),
        first: first.map_or(String::new(), |t| t.1.clone()),
        last: last.map_or(String::new(), |t| t.1.clone()),
        duration_s: first
            .zip(last)
            .filter(|_| one_week)
            .map(|(a, b)| seconds(b.0 - a.0)),
        median_interval_s: syncal::sync::align::median_of(intervals).filter(|_| one_week),
        first_id: events.first().map_or(String::new(), |e| e.id.clone()),
        last_id: events.last().map_or(String::new(), |e| e.id.clone()),
        notes,
    })
}

fn events_text(i: &EventsInfo) -> String {
    let mut s = format!(
        "  events: {} ({})
  ids: {} … {} (file order)
  span: {} to {}{}
",
        i.count,
        i.format,
        i.first_id,
        i.last_id,
        i.first,
        i.last,
        i.duration_s
            .map_or(String::new(), |d| format!(" ({d:.3} s)"))
    );
    if let Some(d) = i.median_interval_s {
        s += &format!("  interval: median {d:.3} s\n");
    }
    for n in &i.notes {
        s += &format!("  note: {n}\n");
    }
    s
}

fn events_json(i: &EventsInfo) -> serde_json::Value {
    serde_json::json!({
        "format": i.format,
        "count": i.count,
        "first": i.first,
        "last": i.last,
        "duration_s": i.duration_s,
        "median_interval_s": i.median_interval_s,
        "first_id": i.first_id,
        "last_id": i.last_id,
        "notes": i.notes,
    })
}

/// Whether an events format is only an events format (not also a trajectory's).
fn events_only(f: EventFormat) -> bool {
    !matches!(
        f,
        EventFormat::Trigger
            | EventFormat::Photo
            | EventFormat::Mrk
            | EventFormat::Rtklib
            | EventFormat::Novatel
    )
}

pub fn run(args: InfoArgs) -> Result<()> {
    // Bad reading options (a column map, --min-time, …) are an error whatever the file is.
    args.log.trajectory_input(McapOptions::default())?;
    let named_events = EventFormat::from(args.events.events_format) != EventFormat::Auto;
    // The events format the content shows (binary logs have none).
    let detected = || {
        if args.file.is_dir() {
            None
        } else {
            detect_file(&args.file).ok()
        }
    };
    let traj = if named_events {
        None
    } else {
        match trajectory_info(&args) {
            Ok(t) => Some(t),
            // An events file read as a log fails: summarise it as events instead.
            Err(e) => match events_info(&args) {
                Ok(ev) => return print(&args, None, Some(ev)),
                Err(ev_err) => {
                    // A log whose format the content showed (NMEA, RTKLIB, …) keeps its
                    // error; a text read as CSV only for want of another format is an
                    // events file when its content is one.
                    let as_csv = TrajectoryFormat::from(args.log.format)
                        .resolve(&args.file)
                        .map_or(true, |f| f == TrajectoryFormat::Csv);
                    let events_file = match detected() {
                        Some(f) => as_csv && events_only(f),
                        None => args.file.is_dir() && !is_kitti(&args),
                    };
                    return Err(if events_file { ev_err } else { e });
                }
            },
        }
    };
    // Files that are both a (low-rate) trajectory and events: both summaries.
    let both = named_events
        || traj
            .as_ref()
            .is_some_and(|t| matches!(t.format, "photo" | "mrk"));
    let events = if both {
        Some(events_info(&args)?)
    } else {
        None
    };
    print(&args, traj, events)
}

fn is_kitti(args: &InfoArgs) -> bool {
    syncal::io::nav::kitti::oxts_folder(&args.file).is_some()
}

fn print(args: &InfoArgs, traj: Option<Info>, events: Option<EventsInfo>) -> Result<()> {
    if args.json {
        let mut v = match &traj {
            Some(t) => json(t, args),
            None => serde_json::json!({ "file": args.file.display().to_string() }),
        };
        if let (Some(e), Some(o)) = (&events, v.as_object_mut()) {
            o.insert("events".into(), events_json(e));
        }
        sayln!("{}", v);
    } else {
        match &traj {
            Some(t) => say!("{}", text(t, args)),
            None => say!("{}\n", args.file.display()),
        }
        if let Some(e) = &events {
            say!("{}", events_text(e));
        }
    }
    Ok(())
}

fn trajectory_info(args: &InfoArgs) -> Result<Info> {
    let mcap = McapOptions {
        max_gap_s: args.log.max_gap_s,
        body_frame: args.body_frame.clone(),
        stamp: args.stamp.into(),
        ..Default::default()
    };
    let mut input = args.log.trajectory_input(mcap)?;
    // Detected once: the reader is then told the format it was found to be.
    input.format = input.format.resolve(&args.file)?;
    let traj = read_trajectory(&args.file, &input)?;
    describe(args, input.format.name(), &traj)
}
