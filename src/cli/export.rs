//! `syncal export FORMAT OUTDIR -o FILE`: the adjusted EO and calibration of an output
//! folder as a Metashape reference CSV, a COLMAP text model with pose priors, or a plain EO
//! CSV in the project CRS ([`syncal::report::export`]).

use clap::{Args, ValueEnum};
use std::path::PathBuf;
use syncal::error::Result;
use syncal::report::export::{export, ExportFormat};

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// An EO table in the project CRS (or the mapping frame): what `import eo-csv` reads.
    #[value(alias = "eo_csv")]
    EoCsv,
    /// Agisoft Metashape's reference CSV (label, x, y, z, ω φ κ, accuracies).
    Metashape,
    /// A COLMAP text model folder (cameras, images, points3D) with pose_priors.txt.
    Colmap,
}

#[derive(Args, Debug)]
pub struct ExportArgs {
    #[arg(value_enum)]
    pub format: Format,
    /// An output folder of `syncal adjust` (holding outcome.json).
    pub outdir: PathBuf,
    /// The file (colmap: the folder) to write.
    #[arg(short, long, value_name = "FILE")]
    pub output: PathBuf,
}

pub fn run(a: ExportArgs) -> Result<()> {
    let doc = syncal::report::read_document(&a.outdir)?;
    let format = match a.format {
        Format::EoCsv => ExportFormat::EoCsv,
        Format::Metashape => ExportFormat::Metashape,
        Format::Colmap => ExportFormat::Colmap,
    };
    for n in export(format, &doc.outcome, &a.output)? {
        sayln!("{n}");
    }
    sayln!("wrote {}", a.output.display());
    Ok(())
}
