//! `syncal report OUTDIR`: the HTML report of an adjustment's output folder.

use clap::Args;
use std::path::PathBuf;
use syncal::error::Result;

#[derive(Args, Debug)]
pub struct ReportArgs {
    /// An output folder of `syncal adjust` (holding outcome.json).
    pub outdir: PathBuf,
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(args: ReportArgs) -> Result<()> {
    let doc = syncal::report::read_document(&args.outdir)?;
    let path = syncal::report::write_html(&doc, &args.outdir)?;
    if !args.quiet {
        sayln!("wrote {}", path.display());
    }
    Ok(())
}
