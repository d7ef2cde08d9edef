//! `syncal sync --trajectory LOG --events EVENTS --model FORMAT:PATH -o exposures.csv
//! --pairs sync.json`: pairs the model's images with the events, finds the offset of the
//! exposures from the events ([`syncal::sync`]) and writes the exposure table at the paired,
//! offset-corrected epochs, named by the images (so `syncal import … --match name` follows).

use super::common::{attach_image_times, is_table, read_model, CrsArgs, ImportFormat, InputArgs};
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use syncal::error::{Error, Result};
use syncal::frames::MappingFrame;
use syncal::io::project::ground_points::GroundFrame;
use syncal::io::sfm::import::{model_of_eo_rows, placed_centres, ModelFrame};
use syncal::sync::{synchronise, windows, Placement, SyncOptions};

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SyncFrameArg {
    /// The mapping frame (ENU at --origin).
    Map,
    /// WGS84 ECEF.
    Ecef,
    /// The CRS of --crs (heights by --heights).
    Crs,
    /// Unknown: a 7-parameter similarity is fitted (an SfM model without georeference).
    Similarity,
}

#[derive(Args, Debug)]
pub struct SyncArgs {
    #[command(flatten)]
    pub input: InputArgs,
    /// The AT/SfM model: FORMAT:PATH, FORMAT one of colmap, opensfm, eo-csv, metashape,
    /// micmac (bundler has no poses to pair by), e.g. colmap:sparse/0 or eo-csv:cameras.csv.
    #[arg(long, value_name = "FORMAT:PATH")]
    pub model: String,
    /// The frame of the model's world (default: crs for an EO table with --crs, ecef for a
    /// georeferenced Metashape chunk, else similarity).
    #[arg(long, value_enum)]
    pub model_frame: Option<SyncFrameArg>,
    #[command(flatten)]
    pub coords: CrsArgs,
    /// Times for the model's images, joined by file name or stem: a folder of the photos
    /// (EXIF DateTimeOriginal, read as --events reads one) or any events file. Read with
    /// --camera-utc-offset and the other EXIF options of the events.
    #[arg(long, value_name = "PATH")]
    pub image_times: Option<PathBuf>,
    /// The offset search (s): ±S around zero. Without it, ±120 s around zero and around
    /// every whole hour up to ±14 h (time-zone slips).
    #[arg(long, value_name = "S")]
    pub max_offset_s: Option<f64>,
    /// How far a projection centre may lie from the trajectory (m): lever arm, GPS shifts,
    /// the model's error.
    #[arg(long, value_name = "M", default_value_t = 30.0)]
    pub max_distance_m: f64,
    /// Refuse unless every image is paired (default: list the unpaired and go on).
    #[arg(long)]
    pub all_paired: bool,
    /// The exposure table to write.
    #[arg(short, long, value_name = "FILE")]
    pub output: PathBuf,
    /// The pairing report to write (JSON: offset_s, sigma_offset_s, pairs, unpaired_images,
    /// unpaired_events, confidence, the cost curve).
    #[arg(long, value_name = "FILE")]
    pub pairs: PathBuf,
    /// Print nothing but errors and warnings.
    #[arg(long)]
    pub quiet: bool,
}

/// `FORMAT:PATH`.
fn model_arg(text: &str) -> Result<(ImportFormat, PathBuf)> {
    let bad = || {
        Error::Config(format!(
            "--model '{text}': FORMAT:PATH with FORMAT one of colmap, opensfm, eo-csv, metashape, micmac"
        ))
    };
    let (f, p) = text.split_once(':').ok_or_else(bad)?;
    let format = ImportFormat::from_str(f.trim(), true).map_err(|_| bad())?;
    if format == ImportFormat::Bundler {
        return Err(Error::Config(
            "--model bundler: bundle.out's poses are not read; give another format".into(),
        ));
    }
    Ok((format, PathBuf::from(p)))
}

pub fn run(a: SyncArgs) -> Result<()> {
    let (format, model_path) = model_arg(&a.model)?;
    if let Some(s) = a
        .max_offset_s
        .filter(|s| !(*s > 0.0 && s.is_finite() && *s <= 1e6))
    {
        return Err(Error::Config(format!(
            "--max-offset-s {s}: a positive number of seconds up to 1e6"
        )));
    }
    if !(a.max_distance_m > 0.0 && a.max_distance_m.is_finite()) {
        return Err(Error::Config(format!(
            "--max-distance-m {}: a positive distance",
            a.max_distance_m
        )));
    }
    let job = a.input.job(a.output.clone())?;
    let mut inputs_named = job.inputs();
    inputs_named.push(("--model".into(), model_path.clone()));
    if let Some(p) = &a.image_times {
        inputs_named.push(("--image-times".into(), p.clone()));
    }
    syncal::io::atomic::refuse_output_over_inputs(&a.output, false, &inputs_named)?;
    syncal::io::atomic::refuse_output_over_inputs(&a.pairs, false, &inputs_named)?;
    if a.pairs == a.output {
        return Err(Error::Config("--pairs and -o name the same file".into()));
    }
    let (crs, heights) = a.coords.parse()?;
    let (model, metashape_world) = read_model(format, &model_path, None, None)?;
    let table = is_table(format, &model_path);
    let frame = match a.model_frame {
        Some(SyncFrameArg::Map) => Some(ModelFrame::Map),
        Some(SyncFrameArg::Ecef) => Some(ModelFrame::Ecef),
        Some(SyncFrameArg::Crs) => Some(ModelFrame::Crs),
        Some(SyncFrameArg::Similarity) => None,
        None if table && crs.is_some() => Some(ModelFrame::Crs),
        None if metashape_world == Some(syncal::io::sfm::metashape::World::Geocentric) => {
            Some(ModelFrame::Ecef)
        }
        None => None,
    };
    if frame == Some(ModelFrame::Map) && a.input.log.origin.is_none() {
        return Err(Error::Config(
            "--model-frame map: give the mapping frame's origin with --origin LAT,LON,H".into(),
        ));
    }
    let mut read = job.read()?;
    let traj = &mut read.trajectory;
    let first_fix = traj
        .position
        .first()
        .copied()
        .ok_or_else(|| Error::Config("the trajectory has no records".into()))?;
    let origin = job.options.origin.unwrap_or(first_fix);
    let map = MappingFrame::new(origin);
    let ground = GroundFrame {
        crs: crs.as_ref(),
        heights: &heights,
        map: &map,
        default_sigma_m: None,
    };
    let model = if table {
        let t = syncal::io::sfm::eo_table::read(&model_path)?;
        // A similarity takes the coordinates as they are.
        model_of_eo_rows(
            &model_path,
            &t,
            &map,
            Some(frame.unwrap_or(ModelFrame::Map)),
            Some(&ground),
            None,
        )?
    } else {
        model
    };
    let mut model = model;
    let centres = placed_centres(&model, frame, &map, Some(&ground))?;
    let (first, last) = traj
        .span()
        .ok_or_else(|| Error::Config("the trajectory has no records".into()))?;
    let middle = first.plus_ns((last.ns() - first.ns()) / 2).unwrap_or(first);
    if let Some(p) = &a.image_times {
        let notes = attach_image_times(&mut model, p, &job.events, middle)?;
        if !a.quiet {
            for n in notes {
                sayln!("note: {n}");
            }
        }
    }
    let events = syncal::io::sync::events_of(&read.events, &job.events_path, traj.t_ref, middle)?;
    let (images, _) =
        syncal::io::sfm::sequence::images_of(&model, &centres, &model_path, traj.t_ref, middle)?;
    let track = syncal::io::sync::track_of(traj, &map, a.max_distance_m);
    let w = windows(a.max_offset_s.unwrap_or(120.0), a.max_offset_s.is_none());
    let opts = SyncOptions {
        placement: if frame.is_some() {
            Placement::Known
        } else {
            Placement::Similarity
        },
        windows: w.clone(),
        radius_m: a.max_distance_m,
        sparse_track: false,
    };
    let synced = synchronise(&images, &events, &track, &opts)
        .map_err(|e| Error::input_at(syncal::error::Location::file(&model_path), e))?;
    let frame_name = match frame {
        Some(ModelFrame::Map) => "map",
        Some(ModelFrame::Ecef) => "ecef",
        Some(ModelFrame::Crs) => "crs",
        None => "similarity",
    };
    let report = syncal::io::sync::report_json(&synced, &images, &events, frame_name, &w);
    if a.all_paired && !synced.unpaired_images.is_empty() {
        return Err(Error::input_at(
            syncal::error::Location::file(&model_path),
            format!(
                "{} of {} images are not paired with an event ({}) (--all-paired)",
                synced.unpaired_images.len(),
                images.len(),
                list(&synced.unpaired_images, &|i| images[i].name.clone())
            ),
        ));
    }
    if synced.confidence < 0.99 {
        eprintln!(
            "warning: the pairing is not sure (confidence {:.3}): the runner-up offset {} fits nearly as well",
            synced.confidence,
            synced.runner_up.map_or("-".into(), |(o, c)| format!("{o:+.3} s (cost {c:.1} against {:.1})", synced.cost))
        );
    }
    read.events = syncal::io::sync::retimed(&read.events, &images, &synced);
    let ing = job.interpolate(read)?;
    syncal::io::project::exposures::write(&a.output, &ing.table, "syncal sync")?;
    let text = serde_json::to_string_pretty(&report).map_err(|e| Error::Config(e.to_string()))?;
    syncal::io::atomic::write_atomic(&a.pairs, |f| f.write_all(text.as_bytes()))?;
    if !a.quiet {
        summary(&synced, &images, &events, &report, &a, ing.table.rows.len())?;
    }
    Ok(())
}

/// Up to ten of the names of `v`, and how many more.
fn list(v: &[usize], name: &dyn Fn(usize) -> String) -> String {
    syncal::io::sfm::import::list(&v.iter().map(|&k| name(k)).collect::<Vec<_>>())
}

/// What `sync` found, on stdout.
fn summary(
    synced: &syncal::sync::Synced,
    images: &[syncal::sync::SyncImage],
    events: &[syncal::sync::SyncEvent],
    report: &serde_json::Value,
    a: &SyncArgs,
    exposures: usize,
) -> Result<()> {
    for n in &synced.notes {
        sayln!("note: {n}");
    }
    sayln!(
        "paired {} of {} images with {} events: exposure = event + {:.6} s{} (confidence {:.3}, signal: {})",
        synced.pairs.len(),
        images.len(),
        events.len(),
        synced.offset_s,
        synced.sigma_offset_s.map_or(String::new(), |s| format!(" ± {:.6} s", s)),
        synced.confidence,
        report["signal"].as_str().unwrap_or("-")
    );
    if !synced.unpaired_images.is_empty() {
        sayln!(
            "unpaired images ({}): {}",
            synced.unpaired_images.len(),
            list(&synced.unpaired_images, &|i| images[i].name.clone())
        );
    }
    if !synced.unpaired_events.is_empty() {
        sayln!(
            "unpaired events ({}): {}",
            synced.unpaired_events.len(),
            list(&synced.unpaired_events, &|j| events[j].id.clone())
        );
    }
    sayln!(
        "wrote {} ({} exposures) and {}",
        a.output.display(),
        exposures,
        a.pairs.display()
    );
    Ok(())
}
