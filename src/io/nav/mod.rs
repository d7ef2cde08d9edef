//! The one way in for a trajectory log: [`read_trajectory`] with a [`TrajectoryInput`]
//! that says the format (or lets the file's name say it) and the options of each reader.
//! `syncal ingest`, the demo, the simulator's read-back and a project's `[files]
//! trajectory` all come through here, so a format is dispatched in one place and an MCAP
//! reader's warnings always reach the trajectory's notes.

pub mod columns;
pub mod csv;
pub mod kitti;
pub mod mcap;
pub mod mrk;
pub mod nmea;
pub mod novatel;
pub mod photo;
pub mod rtklib;
pub mod sbet;

use crate::error::{Error, Result};
use crate::frames::GpsTime;
use crate::trajectory::Trajectory;
use csv::CsvOptions;
use mcap::McapOptions;
use std::path::Path;

/// Trajectory file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TrajectoryFormat {
    /// From the first bytes (MCAP magic, `PHOTO` lines), else the extension (`.out`/`.sbet`
    /// → SBET), else CSV/text.
    #[default]
    Auto,
    Csv,
    Sbet,
    Mcap,
    /// Logger PHOTO lines ([`crate::io::nav::photo`]).
    Photo,
    /// NMEA 0183 sentences ([`crate::io::nav::nmea`]).
    Nmea,
    /// RTKLIB / Emlid Studio solution (`.pos`, [`crate::io::nav::rtklib`]).
    Rtklib,
    /// NovAtel OEM ASCII logs (INSPVA(S)A, INSPVAXA, BESTPOSA; [`crate::io::nav::novatel`]).
    Novatel,
    /// DJI `*_Timestamp.MRK` (camera positions at the photos; [`crate::io::nav::mrk`]).
    Mrk,
    /// A KITTI raw `oxts/` folder ([`crate::io::nav::kitti`]).
    Kitti,
}

/// How much of a file format detection reads.
const SNIFF_BYTES: usize = 4096;

impl TrajectoryFormat {
    /// The format of `path`: this one, or (Auto) the one its first bytes or its extension
    /// say. Reads at most 4 KiB.
    pub fn resolve(self, path: &Path) -> Result<TrajectoryFormat> {
        if self != TrajectoryFormat::Auto {
            return Ok(self);
        }
        if path.is_dir() {
            return match crate::io::nav::kitti::oxts_folder(path) {
                Some(_) => Ok(TrajectoryFormat::Kitti),
                None => Err(Error::input_at(
                    crate::error::Location::file(path),
                    format!("a folder, not a log: the only folder read is a KITTI oxts folder (timestamps.txt and data/); supported: {SUPPORTED}"),
                )),
            };
        }
        let mut head = Vec::with_capacity(SNIFF_BYTES);
        let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        std::io::Read::read_to_end(&mut std::io::Read::take(f, SNIFF_BYTES as u64), &mut head)
            .map_err(|e| Error::io(path, e))?;
        if head.starts_with(b"\x89MCAP") {
            return Ok(TrajectoryFormat::Mcap);
        }
        let text = String::from_utf8_lossy(&head);
        // The last line may be cut by the sniff limit: then only whole lines count.
        let whole = if head.len() < SNIFF_BYTES {
            text.as_ref()
        } else {
            text.rsplit_once('\n').map_or(text.as_ref(), |(a, _)| a)
        };
        if crate::io::nav::photo::is_photo_log(whole) {
            return Ok(TrajectoryFormat::Photo);
        }
        if crate::io::nav::nmea::is_nmea(whole) {
            return Ok(TrajectoryFormat::Nmea);
        }
        if crate::io::nav::rtklib::is_rtklib_pos(whole) {
            return Ok(TrajectoryFormat::Rtklib);
        }
        if crate::io::nav::novatel::is_novatel_ascii(whole) {
            return Ok(TrajectoryFormat::Novatel);
        }
        if crate::io::nav::mrk::is_mrk(whole) {
            return Ok(TrajectoryFormat::Mrk);
        }
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        Ok(match ext.as_deref() {
            Some("out") | Some("sbet") => TrajectoryFormat::Sbet,
            Some("mcap") => TrajectoryFormat::Mcap,
            _ if let Some(at) = binary_at(&head) => {
                return Err(Error::input_at(
                    crate::error::Location::byte(path, at as u64),
                    format!("format not recognised: binary data, not a text file, no MCAP (no magic) and not named .out/.sbet; supported: {SUPPORTED} (or name one with --format)"),
                ))
            }
            _ => TrajectoryFormat::Csv,
        })
    }

    /// The format's name as `--format` and `syncal info` spell it.
    pub fn name(self) -> &'static str {
        match self {
            TrajectoryFormat::Auto => "auto",
            TrajectoryFormat::Csv => "csv",
            TrajectoryFormat::Sbet => "sbet",
            TrajectoryFormat::Mcap => "mcap",
            TrajectoryFormat::Photo => "photo",
            TrajectoryFormat::Nmea => "nmea",
            TrajectoryFormat::Rtklib => "rtklib",
            TrajectoryFormat::Novatel => "novatel",
            TrajectoryFormat::Mrk => "mrk",
            TrajectoryFormat::Kitti => "kitti",
        }
    }
}

/// The trajectory formats read, for "format not recognised".
pub const SUPPORTED: &str = "CSV/text with a header or a column map (also TUM and EuRoC/ASL), Applanix SBET (.out/.sbet), MCAP (ROS 2 CDR, Foxglove JSON/protobuf, NovAtel), NMEA 0183 (GGA, RMC, ZDA, PASHR, PTNTHPR), RTKLIB/Emlid .pos solutions, NovAtel ASCII (INSPVA(S)A, INSPVAXA, BESTPOSA), KITTI oxts folders, logger PHOTO lines";

/// The offset of the first NUL byte or invalid UTF-8 (a cut last character allowed) in
/// the first bytes, if any.
fn binary_at(head: &[u8]) -> Option<usize> {
    let nul = head.iter().position(|&b| b == 0);
    let bad = match std::str::from_utf8(head) {
        Ok(_) => None,
        Err(e) if e.error_len().is_some() || e.valid_up_to() + 4 < head.len() => {
            Some(e.valid_up_to())
        }
        Err(_) => None,
    };
    match (nul, bad) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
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
    /// Records before this epoch are dropped (a logger's records before its first fix or
    /// before its clock was set).
    pub min_time: Option<GpsTime>,
    /// GNSS solution qualities kept (RTKLIB `Q` codes: 1 fix, 2 float, …); all when empty.
    pub keep_q: Vec<u8>,
    /// Geoid undulation N (m) for logs whose heights are above mean sea level and that do
    /// not carry it (KITTI oxts): h = height + N.
    pub undulation_m: Option<f64>,
}

/// Reads a trajectory log in any supported format.
pub fn read_trajectory(path: &Path, input: &TrajectoryInput) -> Result<Trajectory> {
    let mut traj = read_format(path, input)?;
    if let Some(m) = input.min_time {
        let dropped = traj.drop_before(m);
        if traj.is_empty() {
            return Err(Error::input_at(
                crate::error::Location::file(path),
                format!("--min-time {}: every record is earlier", m.describe()),
            ));
        }
        if dropped > 0 {
            traj.notes.push(format!(
                "{dropped} records before {} dropped (--min-time)",
                m.describe()
            ));
        }
    }
    Ok(traj)
}

fn read_format(path: &Path, input: &TrajectoryInput) -> Result<Trajectory> {
    match input.format.resolve(path)? {
        TrajectoryFormat::Mcap => {
            let (mut traj, report) = mcap::read_trajectory(path, &input.mcap)?;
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
        TrajectoryFormat::Photo => crate::io::nav::photo::read_trajectory(path, input.min_time),
        TrajectoryFormat::Nmea => crate::io::nav::nmea::read_trajectory(path),
        TrajectoryFormat::Rtklib => crate::io::nav::rtklib::read_trajectory(path, &input.keep_q),
        TrajectoryFormat::Novatel => crate::io::nav::novatel::read_trajectory(path),
        TrajectoryFormat::Mrk => crate::io::nav::mrk::read_trajectory(path, &input.keep_q),
        TrajectoryFormat::Kitti => crate::io::nav::kitti::read_trajectory(path, input.undulation_m),
        TrajectoryFormat::Csv | TrajectoryFormat::Auto => {
            let mut opts = input.csv.clone();
            if opts.gps_week.is_none() {
                opts.gps_week = input.gps_week;
            }
            opts.min_time = opts.min_time.or(input.min_time);
            csv::read_trajectory(path, &opts)
        }
    }
}
