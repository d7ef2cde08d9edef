//! Subcommands, one file each. Everything a subcommand prints on stdout goes through
//! [`print`], so that a closed pipe (`syncal qa … --json | head`) is an error `main` ends
//! quietly on, never a panic.

/// Prints formatted text on stdout (no newline added); `?` on a closed pipe.
macro_rules! say {
    ($($t:tt)*) => {
        $crate::cli::print(&format!($($t)*))?
    };
}

/// Prints formatted text and a newline on stdout; `?` on a closed pipe.
macro_rules! sayln {
    () => {
        $crate::cli::print("\n")?
    };
    ($($t:tt)*) => {
        $crate::cli::print(&(format!($($t)*) + "\n"))?
    };
}

mod adjust;
mod common;
mod demo;
mod export;
mod import;
mod info;
mod ingest;
mod init;
mod points;
mod qa;
mod report;
mod simulate;
mod sync;

use clap::{Parser, Subcommand};

/// syncal: spatio-temporal calibration of airborne camera + INS/GPS systems.
#[derive(Parser, Debug)]
#[command(name = "syncal", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Trajectory log + exposure events → exposure-epoch table (positions, velocities, attitude, rates, Ṙ).
    Ingest(Box<ingest::IngestArgs>),
    /// What a trajectory log holds: format, records, rate, span, fields, gaps (no events needed).
    Info(info::InfoArgs),
    /// A project from an aerial triangulation / SfM result or EO table (COLMAP, Bundler, OpenSfM, MicMac, Metashape, EO CSV), matched to the exposures.
    Import(import::ImportArgs),
    /// Writes a commented project template (project.toml and its tables) to fill in.
    Init(init::InitArgs),
    /// Ground control and check points in a CRS (UTM, national grids; ellipsoidal or orthometric heights) → points.csv in the mapping frame.
    Points(points::PointsArgs),
    /// Adjusts a block: exterior orientations, points, Δt, GPS shifts, boresight, lever arm.
    Adjust(adjust::AdjustArgs),
    /// Writes report.html (plots, tables, diagnostics) for an output folder of `adjust`.
    Report(report::ReportArgs),
    /// The adjusted EO and calibration of an output folder as a Metashape reference CSV, a COLMAP text model or an EO CSV in the project CRS.
    Export(export::ExportArgs),
    /// Checks an adjustment against thresholds: exit 0 pass, 1 a check failed, 2 bad input.
    Qa(qa::QaArgs),
    /// Pairs an AT/SfM model's images with exposure events (names, counts and clocks that disagree): the offset, the pairs, and the exposure table at the paired epochs.
    Sync(Box<sync::SyncArgs>),
    /// Simulates a mission with known truth and writes it as a ready project.
    Simulate(simulate::SimulateArgs),
    /// Runs the main job on an embedded default and says what it did.
    Demo(demo::DemoArgs),
}

/// The name of standard output in errors.
pub const STDOUT: &str = "<stdout>";

/// Writes text to stdout; a write error (a closed pipe) is an I/O error on [`STDOUT`].
pub fn print(text: &str) -> syncal::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|_| out.flush())
        .map_err(|e| syncal::error::Error::io(STDOUT, e))
}

/// Runs a subcommand; its exit status (errors become status 2 in `main`).
pub fn run(cli: Cli) -> syncal::Result<std::process::ExitCode> {
    let ok = std::process::ExitCode::SUCCESS;
    match cli.command {
        Command::Ingest(a) => ingest::run(*a).map(|_| ok),
        Command::Info(a) => info::run(a).map(|_| ok),
        Command::Init(a) => init::run(a).map(|_| ok),
        Command::Import(a) => import::run(a).map(|_| ok),
        Command::Points(a) => points::run(a).map(|_| ok),
        Command::Adjust(a) => adjust::run(a),
        Command::Report(a) => report::run(a).map(|_| ok),
        Command::Export(a) => export::run(a).map(|_| ok),
        Command::Qa(a) => qa::run(a),
        Command::Simulate(a) => simulate::run(a).map(|_| ok),
        Command::Sync(a) => sync::run(*a).map(|_| ok),
        Command::Demo(a) => demo::run(a).map(|_| ok),
    }
}
