//! Subcommands, one file each.

mod adjust;
mod demo;
mod ingest;
mod simulate;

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
    /// Adjusts a block: exterior orientations, points, Δt, GPS shifts, boresight, lever arm.
    Adjust(adjust::AdjustArgs),
    /// Simulates a mission with known truth and writes it as a ready project.
    Simulate(simulate::SimulateArgs),
    /// Runs the main job on an embedded default and says what it did.
    Demo(demo::DemoArgs),
}

pub fn run(cli: Cli) -> syncal::Result<()> {
    match cli.command {
        Command::Ingest(a) => ingest::run(*a),
        Command::Adjust(a) => adjust::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Demo(a) => demo::run(a),
    }
}
