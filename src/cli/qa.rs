//! `syncal qa PROJECT.toml|OUTDIR [--thresholds qa.toml]`: pass/fail checks for pipelines
//! (without `--thresholds`, the documented defaults: `--print-default-thresholds`).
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
    #[arg(required_unless_present = "print_default_thresholds")]
    pub input: Option<PathBuf>,
    /// Thresholds (TOML, a [thresholds] table); default: the documented defaults
    /// (--print-default-thresholds; `syncal init` writes them as qa.toml).
    #[arg(long, value_name = "FILE")]
    pub thresholds: Option<PathBuf>,
    /// Print the default thresholds (a qa.toml to edit) and exit.
    #[arg(long)]
    pub print_default_thresholds: bool,
    /// Print the result as one JSON document (docs/REPORT_SCHEMA.md, "qa --json").
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: QaArgs) -> Result<ExitCode> {
    if args.print_default_thresholds {
        say!("{}", syncal::report::qa::DEFAULT_THRESHOLDS_TOML);
        return Ok(ExitCode::SUCCESS);
    }
    let input = args
        .input
        .clone()
        .ok_or_else(|| Error::Config("give the project file or output folder to check".into()))?;
    let (t, thresholds_file) = match &args.thresholds {
        Some(p) => (Thresholds::load(p)?, p.clone()),
        None => (Thresholds::defaults()?, PathBuf::from("(defaults)")),
    };
    let path = |p: &std::path::Path| p.display().to_string();
    let (report, kind, inputs) = if input.is_dir() {
        let file = input.join("report.json");
        let report = syncal::report::read_json::<serde_json::Value>(&file, "report")?;
        let inputs = vec![QaInput {
            role: "report".into(),
            path: path(&file),
        }];
        (report, "output_folder", inputs)
    } else {
        let project = syncal::block::project::Project::load(&input)?;
        let mut inputs = vec![QaInput {
            role: "project".into(),
            path: path(&input),
        }];
        inputs.extend(project.input_files().into_iter().map(|(role, p)| QaInput {
            role,
            path: path(&p),
        }));
        let a = syncal::io::project::block::adjust_project(&project, &mut |_| {})?;
        (syncal::report::summary_json(&a.outcome)?, "project", inputs)
    };
    let q = QaReport::new(&report, kind, inputs, &thresholds_file, &t);
    if args.json {
        sayln!(
            "{}",
            serde_json::to_string_pretty(&q).map_err(|e| Error::Config(e.to_string()))?
        );
    } else {
        say!("{}", lines(&q.checks, &t));
    }
    Ok(if q.pass {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
