//! `syncal qa PROJECT.toml|OUTDIR --thresholds qa.toml`: pass/fail checks for pipelines.
//!
//! Exit status: 0 every check passed, 1 a check failed, 2 the run itself failed (bad
//! input; decided in `main`).

use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use syncal::error::{Error, Result};
use syncal::report::qa::{check, lines, Thresholds};

#[derive(Args, Debug)]
pub struct QaArgs {
    /// A project file (adjusted now, nothing written) or an output folder of `syncal adjust`.
    pub input: PathBuf,
    /// Thresholds (TOML, a [thresholds] table; see fixtures/qa.toml).
    #[arg(long, value_name = "FILE")]
    pub thresholds: PathBuf,
    /// Print the checks as JSON instead of one line each.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: QaArgs) -> Result<ExitCode> {
    let t = Thresholds::load(&args.thresholds)?;
    let report = if args.input.is_dir() {
        syncal::report::read_json::<serde_json::Value>(&args.input.join("report.json"), "report")?
    } else {
        let o = syncal::block::adjust_file(&args.input, &mut |_| {})?;
        syncal::report::summary_json(&o)?
    };
    let checks = check(&report, &t);
    if args.json {
        let all = checks.iter().all(|c| c.pass);
        let v = serde_json::json!({"pass": all, "checks": checks});
        sayln!(
            "{}",
            serde_json::to_string_pretty(&v).map_err(|e| Error::Config(e.to_string()))?
        );
    } else {
        say!("{}", lines(&checks));
    }
    Ok(if checks.iter().all(|c| c.pass) {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
