//! `syncal adjust PROJECT.toml -o OUTDIR`: integrated sensor orientation of a block.

use clap::Args;
use std::io::IsTerminal;
use std::path::PathBuf;
use syncal::error::Result;

#[derive(Args, Debug)]
pub struct AdjustArgs {
    /// The block project file (TOML).
    pub project: PathBuf,
    /// Output folder (report.json, report.txt, eo.csv, points.csv, residuals.csv, calibration.json).
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// Also write report.html (plots, tables, diagnostics).
    #[arg(long)]
    pub html: bool,
    /// Print report.json to stdout instead of the text tables.
    #[arg(long)]
    pub json: bool,
    /// Print nothing but errors.
    #[arg(long)]
    pub quiet: bool,
    /// Per-phase wall times (read, build, each iteration's assembly / solve / evaluation,
    /// covariance, reliability, σ's and summary, write) on stderr and in report.json.
    #[arg(long)]
    pub timings: bool,
    /// Which per-observation rows residuals.csv and outcome.json keep: every row up to
    /// 200,000 scalar observations and the flagged ones above (auto), every row (all), or
    /// only those with |w| ≥ the critical value and the rejected ones (flagged). Overrides
    /// `[output] residuals` of the project.
    #[arg(long, value_enum)]
    pub residuals: Option<ResidualRowsArg>,
}

/// `--residuals`.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum ResidualRowsArg {
    Auto,
    All,
    Flagged,
}

/// Exit status of an adjustment that did not converge: its outputs are written (they show
/// why), but a pipeline must not take its numbers (main.rs lists every status).
pub const NOT_CONVERGED: u8 = 3;

pub fn run(args: AdjustArgs) -> Result<std::process::ExitCode> {
    let quiet = args.quiet;
    // On a terminal a spinner carries the iterations; otherwise one line per iteration
    // (CI, pipelines); nothing with --quiet.
    let pb = (!quiet && std::io::stderr().is_terminal()).then(|| {
        let pb = indicatif::ProgressBar::new_spinner();
        pb.set_message("adjusting");
        pb.enable_steady_tick(std::time::Duration::from_millis(120));
        pb
    });
    let mut project = syncal::block::project::Project::load(&args.project)?;
    if let Some(r) = args.residuals {
        use syncal::block::project::ResidualRows;
        project.output.residuals = match r {
            ResidualRowsArg::Auto => ResidualRows::Auto,
            ResidualRowsArg::All => ResidualRows::All,
            ResidualRowsArg::Flagged => ResidualRows::Flagged,
        };
    }
    let mut inputs = project.input_files();
    inputs.push(("the project file".into(), args.project.clone()));
    syncal::io::atomic::refuse_output_over_inputs(&args.output, true, &inputs)?;
    let adjustment = syncal::io::project::block::adjust_project(&project, &mut |it| {
        let line = format!(
            "iteration {:>2}: cost {:.6e} step {:.2e} λ {:.1e}{}",
            it.iteration,
            it.cost,
            it.step_norm,
            it.lambda,
            if it.accepted { "" } else { " (rejected)" }
        );
        match &pb {
            Some(pb) => pb.set_message(line),
            None if !quiet => eprintln!("{line}"),
            None => {}
        }
    })?;
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    let syncal::block::Adjustment {
        outcome,
        data,
        timings,
    } = adjustment;
    let mut doc = syncal::report::Document::new(outcome, &data);
    drop(data);
    if args.timings {
        doc.timings = Some(timings.clone());
    }
    let t = std::time::Instant::now();
    syncal::report::write_result_set(&doc, &args.output, args.html)?;
    if args.timings {
        let mut tm = timings;
        tm.write_s = Some(t.elapsed().as_secs_f64());
        eprint!("{}", syncal::report::text::timings(&tm));
    }
    let outcome = &doc.outcome;
    let html = args.html.then(|| args.output.join("report.html"));
    if args.json {
        let j = syncal::report::summary_json(outcome)?;
        sayln!(
            "{}",
            serde_json::to_string_pretty(&j)
                .map_err(|e| syncal::error::Error::Config(e.to_string()))?
        );
    } else if !quiet {
        say!("{}", syncal::report::text(outcome));
        sayln!("wrote {}", args.output.display());
        if let Some(h) = html {
            sayln!("wrote {}", h.display());
        }
    }
    if !outcome.converged {
        eprintln!(
            "error: the adjustment did not converge ({}) after {} iterations: its outputs in {} show where it stopped; do not use its values (exit status {NOT_CONVERGED})",
            outcome.termination,
            outcome.iterations,
            args.output.display()
        );
        return Ok(std::process::ExitCode::from(NOT_CONVERGED));
    }
    Ok(std::process::ExitCode::SUCCESS)
}
