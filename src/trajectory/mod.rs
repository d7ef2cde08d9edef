//! The validated, time-sorted trajectory (tPVA + rates) and what is derived from it.
//!
//! A [`Trajectory`] is what every reader returns: epochs as f64 seconds relative to a
//! reference epoch `t_ref` (GPS time), geodetic positions, and optionally NED velocities,
//! INS attitude (heading/pitch/roll of R_b'^l') and gyro rates in b'. Readers convert to
//! these conventions at the border and record what they did in `notes`.
//!
//! - [`validate`]: finite values, strictly increasing time, plausible values, gaps.
//! - [`plausibility`]: velocities against positions, heading against track, roll.
//! - [`stencil`]: three-point derivatives on non-uniform spacing (velocities from
//!   positions, rates from attitudes) where the log has none.
//! - [`interpolate`]: the state at any epoch (exposures): cubic Hermite positions,
//!   SO(3) Hermite attitudes using the body rates, linear gyro rates; Ω_il'^b' and Ṙ.

/// Test oracle (analytic trajectories with exact rates), compiled for the tests only.
#[cfg(any(test, feature = "test-oracles"))]
pub mod analytic;
pub mod interpolate;
pub mod plausibility;
pub mod stencil;
pub mod validate;

use crate::error::Location;
use crate::frames::{Geodetic, GpsTime, HeadingPitchRoll};
use nalgebra::Vector3;
use std::path::PathBuf;

/// Where each sample came from in its file, for error messages.
#[derive(Clone, Debug, PartialEq)]
pub enum SampleLocator {
    /// Text: the 1-based line number of each sample.
    Lines(Vec<usize>),
    /// Binary: fixed-size records from byte 0.
    Records { record_bytes: u64 },
    /// Containers (MCAP): the byte offset of the record holding each sample.
    Offsets(Vec<u64>),
}

/// Where a derived quantity came from; written into the exposure table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Source {
    /// Read from the log.
    Log,
    /// Three-point stencil on the log's own samples.
    StencilLog,
    /// Three-point stencil on the values at the exposure epochs (the paper's approach).
    StencilExposures,
}

impl Source {
    pub fn as_str(self) -> &'static str {
        match self {
            Source::Log => "log",
            Source::StencilLog => "stencil-log",
            Source::StencilExposures => "stencil-exposures",
        }
    }

    /// The source named by [`Source::as_str`].
    pub fn parse(text: &str) -> Option<Source> {
        [Source::Log, Source::StencilLog, Source::StencilExposures]
            .into_iter()
            .find(|s| s.as_str() == text)
    }
}

/// A time-sorted INS/GPS trajectory in the project's conventions.
#[derive(Clone, Debug)]
pub struct Trajectory {
    /// The file it was read from.
    pub source: PathBuf,
    /// Where each sample is in that file.
    pub locator: SampleLocator,
    /// Reference epoch: `t_s` are seconds since it.
    pub t_ref: GpsTime,
    pub t_s: Vec<f64>,
    pub position: Vec<Geodetic>,
    /// NED velocity of the navigation reference point (m/s).
    pub velocity_ned_mps: Option<Vec<Vector3<f64>>>,
    pub velocity_source: Option<Source>,
    /// INS attitude χ of R_b'^l'.
    pub attitude: Option<Vec<HeadingPitchRoll>>,
    /// Calibrated gyro rates ω_ib'^b' (rad/s).
    pub gyro_radps: Option<Vec<Vector3<f64>>>,
    pub rates_source: Option<Source>,
    /// Conversions done at the border, for the user to read.
    pub notes: Vec<String>,
}

/// The columns of a trajectory as a reader has them: one absolute epoch per sample, the
/// positions, and the optional columns the log carries (velocities and gyro rates as
/// logged, [`Source::Log`]).
#[derive(Clone, Debug, Default)]
pub struct Columns {
    pub epochs: Vec<GpsTime>,
    pub position: Vec<Geodetic>,
    pub velocity_ned_mps: Option<Vec<Vector3<f64>>>,
    pub attitude: Option<Vec<HeadingPitchRoll>>,
    pub gyro_radps: Option<Vec<Vector3<f64>>>,
}

impl Trajectory {
    /// The one way to make a trajectory: the columns a reader of `source` read, each sample
    /// found at `locator`, and the reader's notes. The reference epoch is the first
    /// sample's. Refused (naming the file and the column): no sample; a column or the
    /// locator with another count of values than the epochs. Time order, gaps and
    /// plausibility are [`validate`]'s, against the user's limits.
    pub fn new(
        source: impl Into<PathBuf>,
        locator: SampleLocator,
        columns: Columns,
        notes: Vec<String>,
    ) -> crate::error::Result<Trajectory> {
        let source = source.into();
        let n = columns.epochs.len();
        let refuse = |field: &str, message: String| {
            crate::error::Error::input(Location::file(&source), field, message)
        };
        let Some(&t_ref) = columns.epochs.first() else {
            return Err(refuse("time", "the log holds no sample".into()));
        };
        let lengths = [
            ("position", Some(columns.position.len())),
            ("velocity", columns.velocity_ned_mps.as_ref().map(Vec::len)),
            ("attitude", columns.attitude.as_ref().map(Vec::len)),
            ("gyro rates", columns.gyro_radps.as_ref().map(Vec::len)),
            (
                "sample locations",
                match &locator {
                    SampleLocator::Lines(v) => Some(v.len()),
                    SampleLocator::Offsets(v) => Some(v.len()),
                    SampleLocator::Records { .. } => None,
                },
            ),
        ];
        if let Some((field, m)) = lengths
            .iter()
            .find_map(|(f, m)| m.filter(|&m| m != n).map(|m| (*f, m)))
        {
            return Err(refuse(field, format!("{m} values for {n} epochs")));
        }
        let has_velocity = columns.velocity_ned_mps.is_some();
        let has_rates = columns.gyro_radps.is_some();
        Ok(Trajectory {
            source,
            locator,
            t_ref,
            t_s: columns
                .epochs
                .iter()
                .map(|t| t.seconds_since(t_ref))
                .collect(),
            position: columns.position,
            velocity_ned_mps: columns.velocity_ned_mps,
            velocity_source: has_velocity.then_some(Source::Log),
            attitude: columns.attitude,
            gyro_radps: columns.gyro_radps,
            rates_source: has_rates.then_some(Source::Log),
            notes,
        })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The location of sample `i` in its file.
    pub fn location(&self, i: usize) -> Location {
        match &self.locator {
            SampleLocator::Lines(lines) => match lines.get(i) {
                Some(&l) => Location::line(&self.source, l),
                None => Location::file(&self.source),
            },
            SampleLocator::Records { record_bytes } => {
                Location::byte(&self.source, i as u64 * record_bytes)
            }
            SampleLocator::Offsets(offsets) => match offsets.get(i) {
                Some(&b) => Location::byte(&self.source, b),
                None => Location::file(&self.source),
            },
        }
    }

    /// Epoch of sample `i` (its offset from `t_ref` came from an epoch the constructor
    /// was given, so it stays in range).
    pub fn epoch(&self, i: usize) -> GpsTime {
        self.t_ref.saturating_plus_seconds(self.t_s[i])
    }

    /// First and last epoch.
    pub fn span(&self) -> Option<(GpsTime, GpsTime)> {
        Some((self.epoch(0), self.epoch(self.len().checked_sub(1)?)))
    }

    /// Median sample interval (s).
    pub fn median_interval_s(&self) -> Option<f64> {
        let mut d: Vec<f64> = self.t_s.windows(2).map(|w| w[1] - w[0]).collect();
        if d.is_empty() {
            return None;
        }
        let mid = d.len() / 2;
        let (_, m, _) = d.select_nth_unstable_by(mid, f64::total_cmp);
        Some(*m)
    }

    /// Drops the samples before `t` (t_ref moves to the first kept one); returns how many.
    pub fn drop_before(&mut self, t: GpsTime) -> usize {
        let first = (0..self.len())
            .find(|&i| self.epoch(i) >= t)
            .unwrap_or(self.len());
        if first == 0 {
            return 0;
        }
        let new_ref = (first < self.len()).then(|| self.epoch(first));
        fn cut<T>(v: &mut Vec<T>, k: usize) {
            v.drain(..k.min(v.len()));
        }
        cut(&mut self.t_s, first);
        cut(&mut self.position, first);
        if let Some(v) = &mut self.velocity_ned_mps {
            cut(v, first);
        }
        if let Some(v) = &mut self.attitude {
            cut(v, first);
        }
        if let Some(v) = &mut self.gyro_radps {
            cut(v, first);
        }
        let n = self.len() + first;
        match &mut self.locator {
            SampleLocator::Lines(v) => cut(v, first),
            SampleLocator::Offsets(v) => cut(v, first),
            SampleLocator::Records { record_bytes } => {
                let rb = *record_bytes;
                self.locator = SampleLocator::Offsets((first..n).map(|i| i as u64 * rb).collect());
            }
        }
        if let Some(r) = new_ref {
            let shift = r.seconds_since(self.t_ref);
            self.t_s.iter_mut().for_each(|t| *t -= shift);
            self.t_ref = r;
        }
        first
    }

    /// Fills velocities and gyro rates that the log does not carry by three-point
    /// stencils on its own samples, and flags them ([`Source::StencilLog`]).
    pub fn derive_missing(&mut self) {
        if self.len() < 3 {
            return;
        }
        if self.velocity_ned_mps.is_none() {
            self.velocity_ned_mps = Some(stencil::velocities_ned_from_positions(
                &self.t_s,
                &self.position,
            ));
            self.velocity_source = Some(Source::StencilLog);
            self.notes
                .push("velocities derived from the log's positions by three-point stencil".into());
        }
        if self.gyro_radps.is_none() {
            if let (Some(att), Some(vel)) = (&self.attitude, &self.velocity_ned_mps) {
                self.gyro_radps = Some(stencil::gyro_rates_from_attitudes(
                    &self.t_s,
                    &self.position,
                    vel,
                    att,
                ));
                self.rates_source = Some(Source::StencilLog);
                self.notes
                    .push("gyro rates derived from the log's attitudes by three-point stencil (incl. Earth and transport rate)".into());
            }
        }
    }
}
