//! One ingestion from files to a file, the way `syncal ingest` and the demo run it: the
//! trajectory log read ([`crate::io::nav`]), the exposure events read and named
//! ([`crate::io::events`]), the state interpolated at every event ([`crate::ingest`]), and
//! the exposure table written atomically ([`crate::io::project::exposures`]) — never over
//! one of its own inputs.

use crate::error::Result;
use crate::ingest::{ingest, IngestOptions, Ingested};
use crate::io::events::{
    name_events, names_beside_inssynchro, read_exposure_events_since, EventsInput,
};
use crate::io::nav::{read_trajectory, TrajectoryInput};
use crate::io::project::exposures;
use std::path::PathBuf;

/// One ingestion run: where the log and the events are, how to read them, the options of
/// the interpolation and where the table goes.
#[derive(Clone, Debug)]
pub struct IngestJob {
    pub trajectory: PathBuf,
    pub input: TrajectoryInput,
    pub events_path: PathBuf,
    pub events: EventsInput,
    pub options: IngestOptions,
    pub output: PathBuf,
    /// The column-map file, when one is used (an input the output must not replace).
    pub columns_file: Option<PathBuf>,
    /// The image names of the events (`--image-names`; an iXblue `images.txt` beside an
    /// InsSynchro export is found without it).
    pub image_names: Option<PathBuf>,
    /// Read, validate and interpolate, but write nothing (`ingest --dry-run`).
    pub dry_run: bool,
}

/// The read inputs of an ingestion.
#[derive(Clone, Debug)]
pub struct Inputs {
    pub trajectory: crate::trajectory::Trajectory,
    pub events: Vec<crate::ingest::event::ExposureEvent>,
    /// What the events' readers said.
    pub notes: Vec<String>,
}

/// What an ingestion is doing, for a progress display.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    ReadingTrajectory,
    Interpolating { exposures: usize },
}

impl IngestJob {
    /// Every input file of the job, named by its flag.
    pub fn inputs(&self) -> Vec<(String, PathBuf)> {
        let mut inputs = vec![
            ("--trajectory".to_string(), self.trajectory.clone()),
            ("--events".to_string(), self.events_path.clone()),
        ];
        if let Some(p) = &self.columns_file {
            inputs.push(("--columns-file".to_string(), p.clone()));
        }
        if let Some(p) = &self.image_names {
            inputs.push(("--image-names".to_string(), p.clone()));
        }
        inputs
    }

    /// Reads the trajectory and the events (named by `--image-names` where given).
    pub fn read(&self) -> Result<Inputs> {
        let trajectory = read_trajectory(&self.trajectory, &self.input)?;
        let (mut events, mut notes) =
            read_exposure_events_since(&self.events_path, &self.events, self.input.min_time)?;
        let names = self
            .image_names
            .clone()
            .or_else(|| names_beside_inssynchro(&self.events_path));
        if let Some(p) = &names {
            notes.push(name_events(&mut events, p)?);
        }
        Ok(Inputs {
            trajectory,
            events,
            notes,
        })
    }

    /// Reads the trajectory and the events and interpolates (nothing written).
    pub fn ingest(&self, progress: &mut dyn FnMut(Stage)) -> Result<Ingested> {
        progress(Stage::ReadingTrajectory);
        let inputs = self.read()?;
        progress(Stage::Interpolating {
            exposures: inputs.events.len(),
        });
        self.interpolate(inputs)
    }

    /// Interpolates read inputs (e.g. events re-timed by `syncal sync`).
    pub fn interpolate(&self, inputs: Inputs) -> Result<Ingested> {
        let mut ing = ingest(
            inputs.trajectory,
            &inputs.events,
            &self.events_path,
            &self.options,
        )?;
        ing.table.notes.extend(inputs.notes);
        Ok(ing)
    }

    /// [`Self::ingest`], then the table written to the output (refused over an input).
    pub fn run(&self, progress: &mut dyn FnMut(Stage)) -> Result<Ingested> {
        crate::io::atomic::refuse_output_over_inputs(&self.output, false, &self.inputs())?;
        let ing = self.ingest(progress)?;
        if !self.dry_run {
            exposures::write(&self.output, &ing.table, "syncal ingest")?;
        }
        Ok(ing)
    }
}
