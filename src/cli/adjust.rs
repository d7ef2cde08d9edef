//! `syncal adjust PROJECT.toml -o OUTDIR`: integrated sensor orientation of a block.

use clap::Args;
use std::path::PathBuf;
use syncal::error::Result;

#[derive(Args, Debug)]
pub struct AdjustArgs {
    /// The block project file (TOML).
    pub project: PathBuf,
    /// Output folder (report.json, report.txt, eo.csv, points.csv, residuals.csv, calibration.json).
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(args: AdjustArgs) -> Result<()> {
    let quiet = args.quiet;
    let outcome = syncal::block::adjust_file(&args.project, &mut |it| {
        if !quiet {
            eprintln!(
                "iteration {:>2}: cost {:.6e} step {:.2e} λ {:.1e}{}",
                it.iteration,
                it.cost,
                it.step_norm,
                it.lambda,
                if it.accepted { "" } else { " (rejected)" }
            );
        }
    })?;
    syncal::report::write_outputs(&outcome, &args.output)?;
    if !quiet {
        print!("{}", syncal::report::text(&outcome));
        println!("wrote {}", args.output.display());
    }
    Ok(())
}
