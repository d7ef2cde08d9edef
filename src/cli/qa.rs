//! `syncal qa PROJECT.toml|OUTDIR --thresholds qa.toml`: pass/fail checks for pipelines.
//!
//! Exit status: 0 every check passed (n/a allowed unless `na_is_failure`), 1 a check
//! failed, 2 the run itself failed (bad input; decided in `main`, which with `--json` also
//! prints one JSON object with `error` on stdout).

use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use syncal::error::{Error, Result};
use syncal::report::qa::{lines, QaInput, QaReport, Thresholds};

#[derive(Args, Debug)]
pub struct QaArgs {
    /// A project file (adjusted now, nothing written) or an output folder of `syncal adjust`.
    pub input: PathBuf,
    /// Thresholds (TOML, a [thresholds] table; see fixtures/qa.toml).
    #[arg(long, value_name = "FILE")]
    pub thresholds: PathBuf,
    /// Print the result as one JSON document (docs/REPORT_SCHEMA.md, "qa --json").
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: QaArgs) -> Result<ExitCode> {
    let t = Thresholds::load(&args.thresholds)?;
    let path = |p: &std::path::Path| p.display().to_string();
    let (report, kind, inputs) = if args.input.is_dir() {
        let file = args.input.join("report.json");
        let report = syncal::report::read_json::<serde_json::Value>(&file, "report")?;
        let inputs = vec![QaInput {
            role: "report".into(),
            path: path(&file),
        }];
        (report, "output_folder", inputs)
    } else {
        let project = syncal::block::project::Project::load(&args.input)?;
        let mut inputs = vec![QaInput {
            role: "project".into(),
            path: path(&args.input),
        }];
        inputs.extend(project.input_files().into_iter().map(|(role, p)| QaInput {
            role,
            path: path(&p),
        }));
        let a = syncal::io::project::block::adjust_project(&project, &mut |_| {})?;
        (syncal::report::summary_json(&a.outcome)?, "project", inputs)
    };
    let q = QaReport::new(&report, kind, inputs, &args.thresholds, &t);
    if args.json {
        sayln!(
            "{}",
            serde_json::to_string_pretty(&q).map_err(|e| Error::Config(e.to_string()))?
        );
    } else {
        say!("{}", lines(&q.checks));
    }
    Ok(if q.pass {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
