//! `syncal import FORMAT PATH --exposures exposures.csv --pixel-mm P -o DIR`: a project from an
//! aerial triangulation / SfM result (COLMAP, Bundler, OpenSfM, MicMac, EO tables), with
//! ground control and check points from their files in a CRS ([`syncal::io::sfm::import`]).

use super::common::{attach_image_times, is_table, read_model, ImportFormat};
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use syncal::error::{Error, Result};
use syncal::frames::MappingFrame;
use syncal::io::sfm::import::{
    from_colmap, model_of_eo_table, write, ImportOptions, Matching, ModelFrame,
};

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MatchArg {
    /// By name, then the rest by time or position (the images no name matches).
    Auto,
    Name,
    Time,
    Position,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ModelFrameArg {
    Map,
    Ecef,
    Crs,
}

#[derive(Args, Debug)]
pub struct ImportArgs {
    #[arg(value_enum)]
    pub format: ImportFormat,
    /// The model (folder).
    #[arg(value_name = "PATH")]
    pub path: PathBuf,
    /// The exposure table of `syncal ingest` (its ids name the images; its origin is the
    /// project's mapping frame).
    #[arg(long, value_name = "FILE")]
    pub exposures: PathBuf,
    /// Physical pixel size (mm) of formats whose cameras are in pixels (COLMAP, Bundler,
    /// OpenSfM, MicMac: none of them carries it).
    #[arg(long, value_name = "MM")]
    pub pixel_mm: Option<f64>,
    /// How images find their exposure: name (the exposure id is the image's file name or
    /// stem), time (the file's image times, GPS seconds or seconds of week, aligned with the
    /// exposure epochs up to a constant offset), position (the image centres, placed by
    /// --model-frame, aligned with the exposures' track up to a constant offset) or auto
    /// (by name, then the rest by time or position). Unmatched images are listed and left
    /// out (--all-paired refuses instead).
    #[arg(long = "match", value_enum, default_value = "auto")]
    pub matching: MatchArg,
    /// The gate on a pair's residual: --match time (s; default 0.5) or position (m;
    /// default 10).
    #[arg(long, value_name = "X")]
    pub match_tolerance: Option<f64>,
    /// The offset search of --match time/position (s): ±S. Default ±120 s and around every
    /// whole hour up to ±14 h.
    #[arg(long, value_name = "S")]
    pub max_offset_s: Option<f64>,
    /// Refuse unless every image finds its exposure.
    #[arg(long)]
    pub all_paired: bool,
    /// Times for the model's images (for --match auto/time), joined by file name or stem: a
    /// folder of the photos (EXIF; a clock without OffsetTimeOriginal taken as UTC — the
    /// alignment finds its offset, whole hours included) or any events file.
    #[arg(long, value_name = "PATH")]
    pub image_times: Option<PathBuf>,
    /// Bundler: the images' size in pixels (bundle.out does not carry it).
    #[arg(long, value_name = "W,H")]
    pub image_size: Option<String>,
    /// Bundler: the image list (default: list.txt beside bundle.out).
    #[arg(long, value_name = "FILE")]
    pub list: Option<PathBuf>,
    /// MicMac: the ground points surveyed in the model's world (Ground-Pts3D.xml,
    /// DicoAppuisFlottant); GCPs when --model-frame places that world, else tie points.
    #[arg(long, value_name = "FILE")]
    pub micmac_points: Option<PathBuf>,
    /// MicMac: the image measurements of the ground points (GroundMeasure.xml,
    /// SetOfMesureAppuisFlottants).
    #[arg(long, value_name = "FILE")]
    pub micmac_measures: Option<PathBuf>,
    #[command(flatten)]
    pub ground: super::common::GroundArgs,
    /// Image measurements of the ground points, for point files without them (CSV:
    /// image_id = the image's file name or stem, point_id, col_px, row_px or x_mm, y_mm).
    #[arg(long, value_name = "FILE")]
    pub measurements: Vec<PathBuf>,
    /// The project's mapping-frame origin (default: the exposure table's).
    #[arg(long, value_name = "LAT,LON,H", allow_hyphen_values = true)]
    pub origin: Option<String>,
    /// The frame of the model's world, to use its poses (with --eo-sigmas) and the points
    /// surveyed in it: map (the project's mapping frame), ecef (e.g. after COLMAP's
    /// model_aligner to ECEF) or crs (the CRS of --crs, with the height kind of --geoid /
    /// --undulation-m).
    #[arg(long, value_enum)]
    pub model_frame: Option<ModelFrameArg>,
    /// σ of the EO observations: x, y, z (m), ω, φ, κ (mdeg).
    #[arg(long, value_name = "SX,SY,SZ,SO,SP,SK")]
    pub eo_sigmas: Option<String>,
    /// The project folder to write (refused if it holds other files).
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
}

pub fn run(a: ImportArgs) -> Result<()> {
    if let Some(p) = a.pixel_mm.filter(|p| !(*p > 0.0 && p.is_finite())) {
        return Err(Error::Config(format!(
            "--pixel-mm {p}: a positive size in mm"
        )));
    }
    let tol = a.match_tolerance;
    if let Some(t) = tol.filter(|t| !(*t > 0.0 && t.is_finite())) {
        return Err(Error::Config(format!(
            "--match-tolerance {t}: a positive number"
        )));
    }
    let matching = match a.matching {
        MatchArg::Name => Matching::Name,
        MatchArg::Time => Matching::Time {
            tolerance_s: tol.unwrap_or(0.5),
        },
        MatchArg::Position => Matching::Position {
            tolerance_m: tol.unwrap_or(10.0),
        },
        MatchArg::Auto => Matching::Auto {
            tolerance_s: tol.unwrap_or(0.5),
            tolerance_m: tol.unwrap_or(10.0),
        },
    };
    if let Some(s) = a
        .max_offset_s
        .filter(|s| !(*s > 0.0 && s.is_finite() && *s <= 1e6))
    {
        return Err(Error::Config(format!(
            "--max-offset-s {s}: a positive number of seconds up to 1e6"
        )));
    }
    let mut table = syncal::io::project::exposures::read(&a.exposures)?;
    if let Some(o) = &a.origin {
        let v: Vec<f64> = o.split(',').filter_map(|x| x.trim().parse().ok()).collect();
        let g = match v[..] {
            [lat, lon, h] => syncal::frames::Geodetic::from_deg(lat, lon, h),
            _ => {
                return Err(Error::Config(format!(
                    "--origin '{o}': LAT,LON,H (degrees, m)"
                )))
            }
        };
        g.check()
            .map_err(|e| Error::Config(format!("--origin '{o}': {e}")))?;
        table.reframe(MappingFrame::new(g));
    }
    let (mut model, metashape_world) = read_model(
        a.format,
        &a.path,
        a.image_size.as_deref(),
        a.list.as_deref(),
    )?;
    if a.format == ImportFormat::Micmac {
        syncal::io::sfm::micmac::add_ground(
            &mut model,
            a.micmac_points.as_deref(),
            a.micmac_measures.as_deref(),
        )?;
    }
    if a.format != ImportFormat::Micmac
        && (a.micmac_points.is_some() || a.micmac_measures.is_some())
    {
        return Err(Error::Config(
            "--micmac-points / --micmac-measures are for `import micmac`".into(),
        ));
    }
    let ground = a.ground.parse()?;
    let map = MappingFrame::new(table.frame.origin);
    let table_format = is_table(a.format, &a.path);
    let world = match a.model_frame {
        Some(ModelFrameArg::Map) => Some(ModelFrame::Map),
        Some(ModelFrameArg::Ecef) => Some(ModelFrame::Ecef),
        Some(ModelFrameArg::Crs) => Some(ModelFrame::Crs),
        // An EO table's coordinates are in --crs.
        None if table_format && a.ground.coords.crs.is_some() => Some(ModelFrame::Crs),
        // A georeferenced Metashape chunk's world is geocentric.
        None if metashape_world == Some(syncal::io::sfm::metashape::World::Geocentric) => {
            Some(ModelFrame::Ecef)
        }
        None => None,
    };
    let eo_sigmas = match a.eo_sigmas.as_deref() {
        Some(t) => {
            let v: Vec<f64> = t.split(',').filter_map(|x| x.trim().parse().ok()).collect();
            let s: [f64; 6] = v
                .try_into()
                .ok()
                .filter(|s: &[f64; 6]| s.iter().all(|x| *x > 0.0))
                .ok_or_else(|| {
                    Error::Config(format!(
                        "--eo-sigmas '{t}': six positive σ's (m, m, m, mdeg, mdeg, mdeg)"
                    ))
                })?;
            Some(s)
        }
        None => None,
    };
    let opts = ImportOptions {
        world,
        eo_sigmas,
        exposures: &a.exposures,
        pixel_mm: a.pixel_mm,
        ground: ground.files.clone(),
        frame: Some(ground.frame(&map)),
        matching,
        max_offset_s: a.max_offset_s,
        all_paired: a.all_paired,
        measurements: a.measurements.clone(),
    };
    let model = if table_format {
        let t = syncal::io::sfm::eo_table::read(&a.path)?;
        model_of_eo_table(&a.path, &t, &map, &opts)?
    } else {
        model
    };
    let mut model = model;
    if let Some(p) = &a.image_times {
        // A clock without OffsetTimeOriginal is taken as UTC: the alignment finds its offset.
        let input = syncal::io::events::EventsInput::File {
            format: syncal::io::events::EventFormat::Auto,
            scale: None,
            exif: syncal::io::events::exif::ExifOptions {
                utc_offset_s: Some(0),
                ..Default::default()
            },
        };
        let middle = table.rows.get(table.rows.len() / 2).map(|r| r.epoch);
        let middle =
            middle.ok_or_else(|| Error::Config("the exposure table has no rows".into()))?;
        for n in attach_image_times(&mut model, p, &input, middle)? {
            sayln!("{n}");
        }
    }
    let imported = from_colmap(&a.path, &model, &table, &opts)?;
    write(&a.output, &imported, &a.exposures)?;
    for n in &imported.notes {
        sayln!("{n}");
    }
    sayln!(
        "wrote {}: {} images, {} image measurements, {} points; then `syncal adjust {}`",
        a.output.display(),
        imported.images.len(),
        imported.image_points.len(),
        imported.points.len(),
        a.output.join("project.toml").display()
    );
    Ok(())
}
