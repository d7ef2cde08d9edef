//! Subcommands, one file each.

mod demo;
mod ingest;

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
    /// Runs the main job on an embedded default and says what it did.
    Demo(demo::DemoArgs),
}

pub fn run(cli: Cli) -> syncal::Result<()> {
    match cli.command {
        Command::Ingest(a) => ingest::run(*a),
        Command::Demo(a) => demo::run(a),
    }
}
