//! `syncal ingest`: trajectory log + exposure events → exposure-epoch table.
//!
//! The flags are the shared input group ([`InputArgs`]: the log, the events, how to
//! interpolate) plus the output; the run is the library's [`syncal::io::ingest::IngestJob`].

use super::common::{run_ingest_job, InputArgs};
use clap::Args;
use std::path::PathBuf;
use syncal::error::{Error, Result};
use syncal::io::nav::mcap::TopicInfo;
use syncal::report::ingest::{summary, summary_json};

#[derive(Args, Debug, Clone)]
pub struct IngestArgs {
    #[command(flatten)]
    pub input: InputArgs,
    /// List the topics of an MCAP file (topic, schema, encoding, count, rate, span) and exit.
    #[arg(long, value_name = "FILE")]
    pub list_topics: Option<PathBuf>,
    /// Output exposure table (CSV); `-` writes it to standard output (the summary then goes
    /// to standard error).
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Read, validate and interpolate everything, print the summary, write nothing (no -o
    /// needed).
    #[arg(long)]
    pub dry_run: bool,
    /// Print nothing but errors.
    #[arg(long)]
    pub quiet: bool,
    /// Print the summary as JSON (and --list-topics as a JSON array).
    #[arg(long)]
    pub json: bool,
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

pub fn run(args: IngestArgs) -> Result<()> {
    if let Some(file) = &args.list_topics {
        let (topics, report) = syncal::io::nav::mcap::list_topics(file, args.input.mcap.strict)?;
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
    let output = match (&args.output, args.dry_run) {
        (Some(o), _) => o.clone(),
        (None, true) => PathBuf::from("(dry run: nothing written)"),
        (None, false) => {
            return Err(Error::Config(
                "give the output table with -o FILE (-o - for standard output; --dry-run to only check)".into(),
            ))
        }
    };
    let mut job = args.input.job(output)?;
    job.dry_run = args.dry_run;
    let ing = run_ingest_job(&job, !args.quiet)?;
    let text = if args.json {
        let mut v = summary_json(&ing, &job.output);
        if let Some(o) = v.as_object_mut() {
            o.insert("dry_run".into(), args.dry_run.into());
        }
        format!("{v}\n")
    } else if !args.quiet {
        let s = summary(&ing, &job.output);
        if args.dry_run {
            s.replace(
                &format!("wrote {}\n", job.output.display()),
                "dry run: nothing written\n",
            )
        } else {
            s
        }
    } else {
        String::new()
    };
    // With the table on standard output, the summary goes to standard error.
    if syncal::io::atomic::is_stdout(&job.output) {
        eprint!("{text}");
    } else {
        say!("{text}");
    }
    Ok(())
}
