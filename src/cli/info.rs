//! `syncal info FILE`: what a trajectory log holds, before it is used — the format read,
//! records, rate, span (GPS week/SOW and ISO UTC), the fields present and where they come
//! from, gaps against `--max-gap-s`, the reader's notes and the plausibility findings
//! ([`syncal::trajectory::plausibility`]). No events needed.

use super::common::{LogArgs, StampArg};
use clap::Args;
use std::path::PathBuf;
use syncal::error::Result;
use syncal::io::nav::mcap::McapOptions;
use syncal::io::nav::read_trajectory;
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
        "median_interval_s": i.median_interval_s,
        "first": i.first,
        "last": i.last,
        "duration_s": i.duration_s,
        "fields": i.fields.iter().map(|(f, s)| serde_json::json!({"field": f, "source": s})).collect::<Vec<_>>(),
        "max_gap_s": args.log.max_gap_s,
        "gaps": i.gaps,
        "longest_gap_s": i.longest_gap_s,
        "notes": i.notes,
    })
}

pub fn run(args: InfoArgs) -> Result<()> {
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
    let info = describe(&args, input.format.name(), &traj)?;
    if args.json {
        sayln!("{}", json(&info, &args));
    } else {
        say!("{}", text(&info, &args));
    }
    Ok(())
}
