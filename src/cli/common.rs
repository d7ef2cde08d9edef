//! The argument groups several subcommands share, and how their flags map onto the
//! library's options: how to read a trajectory log ([`LogArgs`], [`McapArgs`]: `ingest`,
//! `info`), the exposure events ([`EventsArgs`]: `ingest`), ground control in a CRS
//! ([`GroundArgs`]: `points`, `import`). clap stays in `src/cli`; what the flags mean is
//! the library's.

use clap::{Args, ValueEnum};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use syncal::block::tables::PointKind;
use syncal::error::{Error, Result};
use syncal::frames::crs::{Crs, Geoid, Heights};
use syncal::frames::{Geodetic, GpsTime, MappingFrame};
use syncal::ingest::{IngestOptions, Ingested, VelocityFrom};
use syncal::io::events::exif::{ExifOptions, SubSec};
use syncal::io::events::{EventFormat, EventsInput, TimeScale};
use syncal::io::ingest::{IngestJob, Stage};
use syncal::io::nav::columns::{ColumnMap, QuaternionFrame};
use syncal::io::nav::csv::CsvOptions;
use syncal::io::nav::mcap::{McapOptions, Stamp};
use syncal::io::nav::{TrajectoryFormat, TrajectoryInput};
use syncal::io::project::ground_points::GroundFrame;
use syncal::trajectory::validate::{Limits, DEFAULT_MAX_GAP_S, DEFAULT_MAX_SPEED_MPS};

/// Trajectory file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FormatArg {
    /// From the content (MCAP magic, PHOTO lines, NMEA sentences) or the extension (.out/.sbet → sbet);
    /// anything else → csv.
    Auto,
    Csv,
    Sbet,
    /// MCAP log (ROS 2 CDR, Foxglove JSON/protobuf messages).
    Mcap,
    /// Logger PHOTO lines (position and attitude at each exposure).
    Photo,
    /// NMEA 0183 sentences (GGA, RMC, ZDA; PASHR, PTNTHPR attitude).
    Nmea,
    /// RTKLIB / Emlid Studio solution (.pos: lat/lon/height, ECEF or baselines; GPST, UTC, JST).
    Rtklib,
    /// NovAtel OEM ASCII logs (INSPVAA/INSPVASA, INSPVAXA; BESTPOSA without INS).
    Novatel,
    /// DJI *_Timestamp.MRK (camera positions at the photos, GPST).
    Mrk,
    /// A KITTI raw oxts folder (timestamps.txt + data/*.txt; needs --undulation-m).
    Kitti,
}

impl From<FormatArg> for TrajectoryFormat {
    fn from(f: FormatArg) -> Self {
        match f {
            FormatArg::Auto => TrajectoryFormat::Auto,
            FormatArg::Csv => TrajectoryFormat::Csv,
            FormatArg::Sbet => TrajectoryFormat::Sbet,
            FormatArg::Mcap => TrajectoryFormat::Mcap,
            FormatArg::Photo => TrajectoryFormat::Photo,
            FormatArg::Nmea => TrajectoryFormat::Nmea,
            FormatArg::Rtklib => TrajectoryFormat::Rtklib,
            FormatArg::Novatel => TrajectoryFormat::Novatel,
            FormatArg::Mrk => TrajectoryFormat::Mrk,
            FormatArg::Kitti => TrajectoryFormat::Kitti,
        }
    }
}

/// Event file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum EventFormatArg {
    /// Detected from the content.
    Auto,
    /// CSV with an id column and a time column named by its scale.
    Csv,
    /// A POSPac export, event or EO file (detected).
    Pospac,
    /// POSPac "POS Output Utility" event export.
    #[value(alias = "pospac_event")]
    PospacEvent,
    /// POSPac EO text file (ID #EVENT TIME …).
    #[value(alias = "pospac_eo")]
    PospacEo,
    /// iXblue InsSynchro export (UTC date, time, counter).
    Inssynchro,
    /// Logger PHOTO lines (Unix time, position, attitude).
    Photo,
    /// One time per line, in the scale of --events-time-scale.
    Times,
    /// Any trigger log: InsSynchro, PHOTO or one time per line (detected).
    Trigger,
    /// RTKLIB / Emlid Studio `_events.pos` (one line per camera event mark; id = ordinal).
    Rtklib,
    /// NovAtel ASCII mark logs: MARKTIMEA, MARKnPVAA, MARKnPOSA (id = ordinal).
    Novatel,
    /// DJI *_Timestamp.MRK (id = DJI_NNNN.JPG of the photo index; per-photo antenna offset).
    Mrk,
    /// Event epochs (flag 5) of a RINEX 2/3/4 observation file (id = ordinal).
    Rinex,
    /// ArduPilot DataFlash text log (.log): CAM (else TRIG) messages, id = image number.
    Dataflash,
    /// A raw u-blox UBX log: UBX-TIM-TM2 time marks (EXTINT rising edges; id = edge counter).
    Ubx,
    /// A Swift Navigation SBP log (Piksi, Duro): MSG_EXT_EVENT (rising edges; id = ordinal).
    Sbp,
}

impl From<EventFormatArg> for EventFormat {
    fn from(f: EventFormatArg) -> Self {
        match f {
            EventFormatArg::Auto => EventFormat::Auto,
            EventFormatArg::Csv => EventFormat::Csv,
            EventFormatArg::Pospac => EventFormat::Pospac,
            EventFormatArg::PospacEvent => EventFormat::PospacEvent,
            EventFormatArg::PospacEo => EventFormat::PospacEo,
            EventFormatArg::Inssynchro => EventFormat::InsSynchro,
            EventFormatArg::Photo => EventFormat::Photo,
            EventFormatArg::Times => EventFormat::Times,
            EventFormatArg::Trigger => EventFormat::Trigger,
            EventFormatArg::Rtklib => EventFormat::Rtklib,
            EventFormatArg::Novatel => EventFormat::Novatel,
            EventFormatArg::Mrk => EventFormat::Mrk,
            EventFormatArg::Rinex => EventFormat::Rinex,
            EventFormatArg::Dataflash => EventFormat::Dataflash,
            EventFormatArg::Ubx => EventFormat::Ubx,
            EventFormatArg::Sbp => EventFormat::Sbp,
        }
    }
}

/// Time scales of a plain trigger log.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum TimeScaleArg {
    Gps,
    #[value(alias = "gps_sow")]
    GpsSow,
    Utc,
    #[value(alias = "unix_s")]
    UnixS,
    #[value(alias = "unix_ns")]
    UnixNs,
}

impl From<TimeScaleArg> for TimeScale {
    fn from(t: TimeScaleArg) -> Self {
        match t {
            TimeScaleArg::Gps => TimeScale::Gps,
            TimeScaleArg::GpsSow => TimeScale::GpsSow,
            TimeScaleArg::Utc => TimeScale::Utc,
            TimeScaleArg::UnixS => TimeScale::UnixS,
            TimeScaleArg::UnixNs => TimeScale::UnixNs,
        }
    }
}

/// Which stamp is a message's epoch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum StampArg {
    /// The time the message defines (GNSS time in NovAtel messages, TimeReference
    /// time_ref, Foxglove timestamp, else header.stamp).
    Message,
    /// header.stamp (UTC).
    Header,
    /// The recorder's MCAP log_time (UTC).
    Log,
}

impl From<StampArg> for Stamp {
    fn from(s: StampArg) -> Self {
        match s {
            StampArg::Message => Stamp::Message,
            StampArg::Header => Stamp::Header,
            StampArg::Log => Stamp::Log,
        }
    }
}

/// Where exposure velocities come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum VelocityFromArg {
    /// The log's velocities (or the stencil on the log's own samples when it has none).
    Log,
    /// Three-point stencil on the positions at the exposure epochs.
    Exposures,
}

impl From<VelocityFromArg> for VelocityFrom {
    fn from(v: VelocityFromArg) -> Self {
        match v {
            VelocityFromArg::Log => VelocityFrom::Log,
            VelocityFromArg::Exposures => VelocityFrom::Exposures,
        }
    }
}

/// Options of MCAP logs.
#[derive(Args, Debug, Clone)]
pub struct McapArgs {
    /// MCAP topic of positions (default: detected by schema).
    #[arg(long, value_name = "TOPIC")]
    pub position_topic: Option<String>,
    /// MCAP topic of attitudes.
    #[arg(long, value_name = "TOPIC")]
    pub attitude_topic: Option<String>,
    /// MCAP topic of angular rates.
    #[arg(long, value_name = "TOPIC")]
    pub rates_topic: Option<String>,
    /// MCAP topic of velocities.
    #[arg(long, value_name = "TOPIC")]
    pub velocity_topic: Option<String>,
    /// MCAP topic whose epochs are the trajectory's (default: the position topic).
    #[arg(long, value_name = "TOPIC")]
    pub epochs_from: Option<String>,
    /// MCAP topic of exposure events (TimeReference, or any header-stamped message such as
    /// images); read from --events if that is an MCAP file, else from the trajectory.
    #[arg(long, value_name = "TOPIC")]
    pub events_topic: Option<String>,
    /// Which stamp is a message's epoch.
    #[arg(long, value_enum, default_value = "message")]
    pub stamp: StampArg,
    /// ROS frame whose attitude, rates and velocity the trajectory gives; the sensors'
    /// values are carried into it with /tf_static (and constant /tf) transforms (default:
    /// the attitude topic's frame, e.g. the IMU's header.frame_id).
    #[arg(long, value_name = "FRAME")]
    pub body_frame: Option<String>,
    /// Refuse instead of warn: an MCAP file that ends early, an implausible trajectory
    /// (velocities against positions, heading against track, roll).
    #[arg(long)]
    pub strict: bool,
}

/// How to read a trajectory log: the options `ingest` and `info` share.
#[derive(Args, Debug, Clone)]
pub struct LogArgs {
    #[arg(long, value_enum, default_value = "auto")]
    pub format: FormatArg,
    /// Column map: field=column[:unit],… — fields: time, gps_week; position lat, lon, h or
    /// ecef_x, ecef_y, ecef_z or e, n, u; velocity vn, ve, vd or vu, or vx_ecef, vy_ecef,
    /// vz_ecef; attitude heading, pitch, roll (and wander) or qw, qx, qy, qz; gyro wx, wy, wz.
    /// Units: time gps_s, gps_sow, utc_iso, unix_s, unix_ns (gps_week: week); angles deg,
    /// rad; positions m; velocities mps; rates radps, degps; quaternions 1 ('-' or '_' alike:
    /// unix-ns = unix_ns). Fields the map does not name are still found by their canonical
    /// column names.
    #[arg(long, value_name = "MAP")]
    pub columns: Option<String>,
    /// Column map as a TOML file ([columns] table, optional delimiter, comment, names).
    #[arg(long, value_name = "FILE")]
    pub columns_file: Option<PathBuf>,
    /// Column names for a CSV without a header line, comma separated.
    #[arg(long, value_name = "NAMES")]
    pub names: Option<String>,
    /// CSV delimiter: , ; tab whitespace (default: detected).
    #[arg(long)]
    pub delimiter: Option<String>,
    /// Frames of quaternion attitude columns (qw, qx, qy, qz): flu-enu (the body FLU in an
    /// ENU world, as ROS, TUM and EuRoC; default) or frd-ned (R_b'^l' itself).
    #[arg(long, value_name = "FRAMES")]
    pub quaternion_frame: Option<String>,
    /// GPS week of seconds-of-week times (SBET, CSV without a week column).
    #[arg(long)]
    pub gps_week: Option<i64>,
    /// A UTC date (YYYY-MM-DD) in the GPS week of seconds-of-week times.
    #[arg(long)]
    pub gps_date: Option<chrono::NaiveDate>,
    /// Mapping-frame origin lat_deg,lon_deg,h_m (default: the first exposure).
    #[arg(long, value_name = "LAT,LON,H", allow_hyphen_values = true)]
    pub origin: Option<String>,
    /// Drop the log's records before this time: continuous GPS seconds, WEEK:SOW or ISO UTC
    /// (a logger's lines before its first fix or before its clock was set).
    #[arg(long, value_name = "TIME", allow_hyphen_values = true)]
    pub min_time: Option<String>,
    /// A sample interval longer than this is a gap (s); exposures inside gaps are refused.
    #[arg(long, default_value_t = DEFAULT_MAX_GAP_S)]
    pub max_gap_s: f64,
    /// Largest plausible speed (m/s).
    #[arg(long, default_value_t = DEFAULT_MAX_SPEED_MPS)]
    pub max_speed_mps: f64,
    /// GNSS solution qualities to keep, names or RTKLIB Q codes: fix (1), float (2), sbas (3),
    /// dgps (4), single (5), ppp (6); e.g. --keep-q fix,float (default: all, with a warning
    /// when they are mixed).
    #[arg(long, value_name = "LIST")]
    pub keep_q: Option<String>,
    /// Geoid undulation N (m) for heights above mean sea level in a log that does not carry
    /// it (KITTI oxts): h = height + N.
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub undulation_m: Option<f64>,
}

impl LogArgs {
    /// The validation limits.
    pub fn limits(&self) -> Limits {
        Limits {
            max_gap_s: self.max_gap_s,
            max_speed_mps: self.max_speed_mps,
        }
    }

    /// The mapping-frame origin, when given.
    pub fn origin(&self) -> Result<Option<Geodetic>> {
        self.origin.as_deref().map(parse_origin).transpose()
    }

    fn csv_options(&self) -> Result<CsvOptions> {
        let mut map = match &self.columns_file {
            Some(p) => ColumnMap::from_toml_file(p)?,
            None => ColumnMap::default(),
        };
        if let Some(c) = &self.columns {
            map = map.merged_with(ColumnMap::parse_cli(c)?);
        }
        if let Some(n) = &self.names {
            map.names = Some(n.split(',').map(|s| s.trim().to_string()).collect());
        }
        if let Some(d) = &self.delimiter {
            map.delimiter = Some(d.clone());
        }
        if let Some(q) = &self.quaternion_frame {
            map.quaternion_frame = Some(QuaternionFrame::parse(q).ok_or_else(|| {
                Error::Config(format!(
                    "--quaternion-frame '{q}': expected flu-enu (ROS, TUM, EuRoC) or frd-ned"
                ))
            })?);
        }
        Ok(CsvOptions {
            map,
            gps_week: None,
            origin: self.origin()?,
            min_time: None,
        })
    }

    /// How to read the trajectory.
    /// `--min-time`, parsed.
    pub fn min_time(&self) -> Result<Option<GpsTime>> {
        self.min_time
            .as_deref()
            .map(|t| {
                GpsTime::parse_epoch(t).map_err(|e| Error::Config(format!("--min-time '{t}': {e}")))
            })
            .transpose()
    }

    pub fn trajectory_input(&self, mcap: McapOptions) -> Result<TrajectoryInput> {
        Ok(TrajectoryInput {
            format: self.format.into(),
            gps_week: gps_week(self)?,
            csv: self.csv_options()?,
            mcap,
            min_time: self.min_time()?,
            keep_q: match &self.keep_q {
                Some(k) => syncal::io::nav::rtklib::parse_qualities(k)
                    .map_err(|m| Error::Config(format!("--keep-q: {m}")))?,
                None => Vec::new(),
            },
            undulation_m: self.undulation_m,
        })
    }
}

/// `--origin LAT,LON,H`.
pub fn parse_origin(text: &str) -> Result<Geodetic> {
    Geodetic::parse_lat_lon_h(text).map_err(|e| Error::Config(format!("--origin {e}")))
}

fn gps_week(args: &LogArgs) -> Result<Option<i64>> {
    match (args.gps_week, args.gps_date) {
        (Some(_), Some(_)) => Err(Error::Config(
            "give --gps-week or --gps-date, not both".into(),
        )),
        (Some(w), None) => Ok(Some(w)),
        (None, Some(d)) => GpsTime::week_of_date(d)
            .map(Some)
            .map_err(|e| Error::Config(e.to_string())),
        (None, None) => Ok(None),
    }
}

pub fn spinner(enabled: bool, msg: &str) -> Option<indicatif::ProgressBar> {
    if !enabled {
        return None;
    }
    let pb = indicatif::ProgressBar::new_spinner();
    pb.set_message(msg.to_string());
    pb.enable_steady_tick(std::time::Duration::from_millis(120));
    Some(pb)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum HeightArg {
    Ellipsoidal,
    Orthometric,
}

/// The CRS of coordinates and the kind of their heights (shared by `points`, `import` and
/// `sync`).
#[derive(Args, Debug)]
pub struct CrsArgs {
    /// CRS of the coordinates (of point files where they do not say; of a model's world with
    /// --model-frame crs): EPSG:NNNN, 'WGS84 UTM 32N', or a proj string.
    #[arg(long, value_name = "CRS")]
    pub crs: Option<String>,
    /// Kind of the heights in --crs.
    #[arg(long, value_enum, default_value = "ellipsoidal")]
    pub heights: HeightArg,
    /// Orthometric heights: a constant geoid undulation N (m), h = H + N.
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub undulation_m: Option<f64>,
    /// Orthometric heights: a geoid grid (.gtx or ISG) giving N.
    #[arg(long, value_name = "FILE")]
    pub geoid: Option<PathBuf>,
}

impl CrsArgs {
    /// The CRS (None: not given) and the heights.
    pub fn parse(&self) -> Result<(Option<Crs>, Heights)> {
        let crs = self
            .crs
            .as_deref()
            .map(Crs::parse)
            .transpose()
            .map_err(Error::Config)?;
        Ok((
            crs,
            heights_of(self.heights, self.undulation_m, self.geoid.as_deref())?,
        ))
    }
}

/// Ground control and check point files and how to read them (shared with `import`).
#[derive(Args, Debug)]
pub struct GroundArgs {
    /// Ground control points: a CSV (point_id, x, y, z, sigma_x, sigma_y, sigma_z) or an
    /// OpenDroneMap gcp_list.txt.
    #[arg(long, value_name = "FILE")]
    pub gcps: Option<PathBuf>,
    /// Check points, in the same formats (their σ's are optional).
    #[arg(long, value_name = "FILE")]
    pub checkpoints: Option<PathBuf>,
    #[command(flatten)]
    pub coords: CrsArgs,
    /// σ of x, y, z (m) for files without σ columns.
    #[arg(long, value_name = "SX,SY,SZ")]
    pub sigma_m: Option<String>,
}

/// The parts of a [`GroundFrame`] the flags give.
pub struct Ground {
    pub crs: Option<Crs>,
    pub heights: Heights,
    pub default_sigma_m: Option<[f64; 3]>,
    pub files: Vec<(PathBuf, PointKind)>,
}

impl GroundArgs {
    pub fn parse(&self) -> Result<Ground> {
        let mut files = Vec::new();
        for (f, k) in [
            (&self.gcps, PointKind::Gcp),
            (&self.checkpoints, PointKind::Check),
        ] {
            if let Some(f) = f {
                files.push((f.clone(), k));
            }
        }
        let (crs, heights) = self.coords.parse()?;
        Ok(Ground {
            crs,
            heights,
            default_sigma_m: sigmas(self.sigma_m.as_deref())?,
            files,
        })
    }
}

impl Ground {
    /// The frame to read the files in.
    pub fn frame<'a>(&'a self, map: &'a MappingFrame) -> GroundFrame<'a> {
        GroundFrame {
            crs: self.crs.as_ref(),
            heights: &self.heights,
            map,
            default_sigma_m: self.default_sigma_m,
        }
    }
}

/// The kind of heights from the flags.
pub fn heights_of(
    kind: HeightArg,
    undulation_m: Option<f64>,
    geoid: Option<&std::path::Path>,
) -> Result<Heights> {
    match (kind, undulation_m, geoid) {
        (HeightArg::Ellipsoidal, None, None) => Ok(Heights::Ellipsoidal),
        (HeightArg::Ellipsoidal, _, _) => Err(Error::Config(
            "--undulation-m/--geoid are for --heights orthometric".into(),
        )),
        (HeightArg::Orthometric, Some(n), None) => Ok(Heights::Orthometric(Geoid::Constant(n))),
        (HeightArg::Orthometric, None, Some(p)) => Ok(Heights::Orthometric(Geoid::Grid(
            syncal::io::project::geoid::read(p)?,
        ))),
        (HeightArg::Orthometric, _, _) => Err(Error::Config(
            "--heights orthometric needs one of --undulation-m N or --geoid FILE".into(),
        )),
    }
}

/// `--sigma-m SX,SY,SZ`.
pub fn sigmas(text: Option<&str>) -> Result<Option<[f64; 3]>> {
    let Some(t) = text else { return Ok(None) };
    let v: Vec<f64> = t.split(',').filter_map(|x| x.trim().parse().ok()).collect();
    match v.as_slice() {
        [x, y, z] if v.iter().all(|s| *s > 0.0) => Ok(Some([*x, *y, *z])),
        _ => Err(Error::Config(format!(
            "--sigma-m '{t}' is not SX,SY,SZ (m, positive)"
        ))),
    }
}

/// How EXIF SubSecTimeOriginal is read.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum SubSecArg {
    /// The EXIF standard: the digits of a decimal fraction of a second.
    Fraction,
    /// Milliseconds.
    Ms,
}

impl From<SubSecArg> for SubSec {
    fn from(a: SubSecArg) -> SubSec {
        match a {
            SubSecArg::Fraction => SubSec::Fraction,
            SubSecArg::Ms => SubSec::Milliseconds,
        }
    }
}

/// How an events file is read: the options `ingest` and `info` share.
#[derive(Args, Debug, Clone)]
pub struct EventReadArgs {
    #[arg(long, value_enum, default_value = "auto")]
    pub events_format: EventFormatArg,
    /// Time scale of a plain trigger log (one time per line), of the file names of a folder
    /// of images named by their time (EuRoC cam0/data/: unix-ns), or of the camera clock of
    /// a folder of images timed by EXIF (utc, the default, or gps).
    #[arg(long, value_enum)]
    pub events_time_scale: Option<TimeScaleArg>,
    /// A folder of images as events: the camera clock's zone (±HH:MM, e.g. +03:00; +00:00
    /// for a clock on UTC) for images whose EXIF has no OffsetTimeOriginal.
    #[arg(long, value_name = "±HH:MM", allow_hyphen_values = true)]
    pub camera_utc_offset: Option<String>,
    /// A folder of images as events: how EXIF SubSecTimeOriginal is read — fraction (the
    /// EXIF standard: "050" = 0.050 s) or ms (a camera known to write milliseconds).
    #[arg(long, value_enum, default_value = "fraction")]
    pub subsec_as: SubSecArg,
}

impl EventReadArgs {
    /// An events file read as these flags say.
    pub fn file_input(&self) -> Result<EventsInput> {
        Ok(EventsInput::File {
            format: self.events_format.into(),
            scale: self.events_time_scale.map(Into::into),
            exif: ExifOptions {
                utc_offset_s: camera_utc_offset_s(self.camera_utc_offset.as_deref())?,
                subsec: self.subsec_as.into(),
                ..Default::default()
            },
        })
    }
}

/// `--camera-utc-offset ±HH:MM` (or `Z`) in seconds.
pub fn camera_utc_offset_s(text: Option<&str>) -> Result<Option<i64>> {
    let Some(t) = text else { return Ok(None) };
    syncal::frames::time::parse_utc_offset_s(t)
        .or_else(|| (t.trim() == "Z").then_some(0))
        .map(Some)
        .ok_or_else(|| {
            Error::Config(format!(
                "--camera-utc-offset '{t}': not a UTC offset ±HH:MM (e.g. +03:00, -05:30, +00:00)"
            ))
        })
}

/// The inputs of an ingestion and how to read them, as `ingest` takes them: the log
/// ([`LogArgs`], [`McapArgs`]), the events, the velocity source and what to do with
/// exposures the log cannot serve.
#[derive(Args, Debug, Clone)]
pub struct InputArgs {
    /// Trajectory log: CSV/text, SBET, MCAP, NMEA, RTKLIB .pos, NovAtel ASCII, PHOTO lines, or a KITTI oxts folder.
    #[arg(long, value_name = "FILE")]
    pub trajectory: Option<PathBuf>,
    #[command(flatten)]
    pub log: LogArgs,
    /// Exposure events file (or an MCAP file with --events-topic).
    #[arg(long, value_name = "FILE")]
    pub events: Option<PathBuf>,
    #[command(flatten)]
    pub read: EventReadArgs,
    /// Image names of the events: `ID NAME` lines (e.g. InsSynchro counter → image), or one
    /// name per line in event order. An iXblue `images.txt` beside an InsSynchro export is
    /// read without it.
    #[arg(long, value_name = "FILE")]
    pub image_names: Option<PathBuf>,
    /// Where exposure velocities come from.
    #[arg(long, value_enum, default_value = "log")]
    pub velocity_from: VelocityFromArg,
    /// List and omit exposures outside the trajectory or inside gaps instead of failing.
    #[arg(long)]
    pub skip_refused: bool,
    #[command(flatten)]
    pub mcap: McapArgs,
}

impl InputArgs {
    fn trajectory_path(&self) -> Result<&Path> {
        self.trajectory
            .as_deref()
            .ok_or_else(|| Error::Config("give the trajectory log with --trajectory FILE".into()))
    }

    fn mcap_options(&self) -> McapOptions {
        let m = &self.mcap;
        McapOptions {
            position_topic: m.position_topic.clone(),
            attitude_topic: m.attitude_topic.clone(),
            rates_topic: m.rates_topic.clone(),
            velocity_topic: m.velocity_topic.clone(),
            epochs_from: m.epochs_from.clone(),
            stamp: m.stamp.into(),
            strict: m.strict,
            max_gap_s: self.log.max_gap_s,
            body_frame: m.body_frame.clone(),
        }
    }

    /// Where the events are and how to read them: an events file, or an MCAP topic (of
    /// --events if given, else of the trajectory log).
    pub fn events_input(&self) -> Result<(PathBuf, EventsInput)> {
        if let Some(topic) = &self.mcap.events_topic {
            let path = match &self.events {
                Some(p) => p.clone(),
                None => self.trajectory_path()?.to_path_buf(),
            };
            let input = EventsInput::McapTopic {
                topic: topic.clone(),
                stamp: self.mcap.stamp.into(),
                strict: self.mcap.strict,
            };
            return Ok((path, input));
        }
        let path = self.events.clone().ok_or_else(|| {
            Error::Config(
                "give the exposure events with --events FILE (or --events-topic TOPIC)".into(),
            )
        })?;
        Ok((path, self.read.file_input()?))
    }

    /// The ingestion these flags ask for, writing to `output`.
    pub fn job(&self, output: PathBuf) -> Result<IngestJob> {
        let (events_path, events) = self.events_input()?;
        let limits = self.log.limits();
        limits.check()?;
        Ok(IngestJob {
            trajectory: self.trajectory_path()?.to_path_buf(),
            input: self.log.trajectory_input(self.mcap_options())?,
            events_path,
            events,
            options: IngestOptions {
                limits,
                origin: self.log.origin()?,
                velocity_from: self.velocity_from.into(),
                skip_refused: self.skip_refused,
                strict: self.mcap.strict,
                ..Default::default()
            },
            output,
            columns_file: self.log.columns_file.clone(),
            image_names: self.image_names.clone(),
            dry_run: false,
        })
    }
}

/// Runs an ingestion, with a spinner on a terminal while a large log (over 16 MiB) is read.
pub fn run_ingest_job(job: &IngestJob, progress: bool) -> Result<Ingested> {
    let big = std::fs::metadata(&job.trajectory)
        .map(|m| m.len() > 16 << 20)
        .unwrap_or(false);
    let pb = spinner(
        progress && big && std::io::stderr().is_terminal(),
        "reading trajectory",
    );
    let ing = job.run(&mut |stage| {
        if let (Some(pb), Stage::Interpolating { exposures }) = (&pb, stage) {
            pb.set_message(format!("interpolating {exposures} exposures"));
        }
    })?;
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    Ok(ing)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ImportFormat {
    /// A COLMAP sparse model folder (cameras, images, points3D; .bin or .txt).
    Colmap,
    /// A Bundler bundle.out (v0.3) with its list.txt (needs --image-size).
    Bundler,
    /// An OpenSfM reconstruction.json with tracks.csv (and ground_control_points.json) beside it.
    Opensfm,
    /// A plain EO table (name, x, y, z, optional ω φ κ or yaw pitch roll, σ's, time) in
    /// --crs (docs/FORMATS.md §3.9).
    #[value(alias = "eo_csv")]
    EoCsv,
    /// Agisoft Metashape: its cameras XML (FILE.xml: sensors, cameras, chunk transform,
    /// markers) or its reference export (CSV/TXT: label, x, y, z, angles, accuracies,
    /// estimated values) in --crs.
    Metashape,
    /// A MicMac Ori-* folder (Orientation-*.xml with their AutoCal calibrations); GCPs from
    /// --micmac-points / --micmac-measures.
    Micmac,
}

/// A file named `.xml` (Metashape's cameras XML rather than its reference CSV).
fn is_xml(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("xml"))
}

/// Whether the model is an EO table (read by [`syncal::io::sfm::eo_table`] once its frame
/// is known) rather than a model read here.
pub fn is_table(format: ImportFormat, path: &Path) -> bool {
    format == ImportFormat::EoCsv || (format == ImportFormat::Metashape && !is_xml(path))
}

/// Reads an AT/SfM model (an EO table: an empty model, see [`is_table`]), with the world of
/// a Metashape cameras XML. Bundler needs the images' size (`W,H`) and takes its list.
pub fn read_model(
    format: ImportFormat,
    path: &Path,
    image_size: Option<&str>,
    list: Option<&Path>,
) -> Result<(
    syncal::io::sfm::model::Model,
    Option<syncal::io::sfm::metashape::World>,
)> {
    if is_table(format, path) {
        return Ok((Default::default(), None));
    }
    let model = match format {
        ImportFormat::Colmap => syncal::io::sfm::colmap::read(path)?,
        ImportFormat::Bundler => {
            let size = image_size
                .and_then(|t| t.split_once(','))
                .and_then(|(w, h)| Some((w.trim().parse().ok()?, h.trim().parse().ok()?)))
                .filter(|&(w, h): &(u64, u64)| w > 0 && h > 0)
                .ok_or_else(|| {
                    Error::Config(
                        "bundler: give the images' size with --image-size W,H (pixels)".into(),
                    )
                })?;
            syncal::io::sfm::bundler::read(path, list, size)?
        }
        ImportFormat::Opensfm => {
            syncal::io::sfm::opensfm::read(&syncal::io::sfm::opensfm::reconstruction_in(path)?)?
        }
        ImportFormat::Metashape => {
            let (m, w) = syncal::io::sfm::metashape::read(path)?;
            return Ok((m, Some(w)));
        }
        ImportFormat::Micmac => syncal::io::sfm::micmac::read(path)?,
        ImportFormat::EoCsv => Default::default(),
    };
    Ok((model, None))
}

/// Reads `path` (a photo folder's EXIF times, or any events file) with `input`'s time scale
/// and EXIF options and gives the model's images their times by name
/// ([`syncal::io::sfm::sequence::attach_times`]): the notes of the reading.
pub fn attach_image_times(
    model: &mut syncal::io::sfm::model::Model,
    path: &std::path::Path,
    input: &syncal::io::events::EventsInput,
    middle: syncal::frames::GpsTime,
) -> Result<Vec<String>> {
    use syncal::io::events::{read_exposure_events, EventFormat, EventsInput};
    let input = match input {
        EventsInput::File { scale, exif, .. } => EventsInput::File {
            format: EventFormat::Auto,
            scale: *scale,
            exif: *exif,
        },
        EventsInput::McapTopic { .. } => EventsInput::default(),
    };
    let (timed, mut notes) = read_exposure_events(path, &input)?;
    notes.push(syncal::io::sfm::sequence::attach_times(
        model, &timed, path, middle,
    )?);
    Ok(notes)
}
