//! The one way in for a trajectory log: [`read_trajectory`] with a [`TrajectoryInput`]
//! that says the format (or lets the file's name say it) and the options of each reader.
//! `syncal ingest`, the demo, the simulator's read-back and a project's `[files]
//! trajectory` all come through here, so a format is dispatched in one place and an MCAP
//! reader's warnings always reach the trajectory's notes.

use super::csv_trajectory::{self, CsvOptions};
use super::mcap_read::{self, McapOptions};
use super::sbet;
use crate::error::{Error, Result};
use crate::trajectory::Trajectory;
use std::path::Path;

/// Trajectory file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TrajectoryFormat {
    /// By extension: `.out`/`.sbet` → SBET, `.mcap` → MCAP, anything else → CSV/text.
    #[default]
    Auto,
    Csv,
    Sbet,
    Mcap,
}

impl TrajectoryFormat {
    /// The format of `path`: this one, or (Auto) the one its extension names.
    pub fn resolve(self, path: &Path) -> TrajectoryFormat {
        match self {
            TrajectoryFormat::Auto => {
                match path
                    .extension()
                    .and_then(|e| e.to_str())
                    .map(|e| e.to_ascii_lowercase())
                    .as_deref()
                {
                    Some("out") | Some("sbet") => TrajectoryFormat::Sbet,
                    Some("mcap") => TrajectoryFormat::Mcap,
                    _ => TrajectoryFormat::Csv,
                }
            }
            f => f,
        }
    }
}

/// How to read a trajectory log.
#[derive(Clone, Debug, Default)]
pub struct TrajectoryInput {
    pub format: TrajectoryFormat,
    /// GPS week of seconds-of-week times (SBET; CSV without a week column).
    pub gps_week: Option<i64>,
    /// CSV/text options (column map, delimiter, origin of ENU positions); its `gps_week`
    /// is taken from [`TrajectoryInput::gps_week`] when unset.
    pub csv: CsvOptions,
    pub mcap: McapOptions,
}

/// Reads a trajectory log in any supported format.
pub fn read_trajectory(path: &Path, input: &TrajectoryInput) -> Result<Trajectory> {
    match input.format.resolve(path) {
        TrajectoryFormat::Mcap => {
            let (mut traj, report) = mcap_read::read_trajectory(path, &input.mcap)?;
            traj.notes
                .extend(report.warnings.into_iter().map(|w| format!("warning: {w}")));
            Ok(traj)
        }
        TrajectoryFormat::Sbet => {
            let week = input.gps_week.ok_or_else(|| {
                Error::Config(format!(
                    "{}: SBET times are GPS seconds of week; give the week (--gps-week N or --gps-date YYYY-MM-DD; in a project [files] trajectory_gps_week)",
                    path.display()
                ))
            })?;
            sbet::read_trajectory(path, week)
        }
        TrajectoryFormat::Csv | TrajectoryFormat::Auto => {
            let mut opts = input.csv.clone();
            if opts.gps_week.is_none() {
                opts.gps_week = input.gps_week;
            }
            csv_trajectory::read_trajectory(path, &opts)
        }
    }
}
