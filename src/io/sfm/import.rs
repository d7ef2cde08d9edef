//! A project from an aerial triangulation / SfM result: `syncal import FORMAT PATH -o DIR`
//! (docs/FORMATS.md §3.5–3.9): COLMAP ([`crate::io::sfm::colmap`]), Bundler ([`crate::io::sfm::bundler`]),
//! OpenSfM ([`crate::io::sfm::opensfm`]), MicMac ([`crate::io::sfm::micmac`]) and EO tables
//! ([`crate::io::sfm::eo_table`], incl. Metashape's reference export), all read into one sparse model.
//!
//! What the importer does, and what it approximates:
//! - **Cameras**: c = f·pixel, format = width·pixel × height·pixel, principal point
//!   x0 = (cx − width/2)·pixel, y0 = (height/2 − cy)·pixel (COLMAP's y runs down, ours up);
//!   the pixel size is the user's (`--pixel-mm`: COLMAP has none). PINHOLE and OPENCV with
//!   fx ≠ fy: c = (fx + fy)/2 and a note with the difference (syncal has one principal
//!   distance). Distortion in COLMAP's normalised coordinates (u = x/z) becomes the Brown
//!   terms of docs/CONVENTIONS.md §4 in mm: k1 = k1ᶜ/c², k2 = k2ᶜ/c⁴ and, because COLMAP's v
//!   runs down where our y runs up, p1 = p2ᶜ/c, p2 = −p1ᶜ/c.
//! - **Images** are matched to the exposure table by name (an exposure's id equals the
//!   image's file name or its stem), by time (the file's image times) or by position (the
//!   centre placed by the model frame, nearest to an exposure position) within a tolerance
//!   ([`Matching`]). An image without an exposure, with two, or two images on one exposure is
//!   an error listing them; exposures without an image are said in a note. Strips are found from the
//!   exposures in time order: a new strip where the track turns by more than 30° from the
//!   strip's first track, or after a pause of more than 3 median intervals.
//! - **Image measurements** of the model's 3D points (pixels, origin at the corner of the
//!   top-left pixel: COLMAP's convention and ours) become tie points `t<id>`; a point seen in
//!   one image only is dropped (counted). The model's poses and point coordinates are not
//!   used: the model's frame is not the mapping frame, and the adjustment starts from the
//!   INS/GPS exposures.
//! - **Poses as EO observations** (`--model-frame map|ecef --eo-sigmas …`, COLMAP only): when
//!   the model's world is the mapping frame or ECEF (COLMAP's `model_aligner`), each pose
//!   (R_cam_from_world, t) gives the projection centre C = −Rᵀ t and R_c^l = R_l_from_world Rᵀ F
//!   with F = diag(1, −1, −1) (COLMAP's camera x right, y down, z forward; ours x right, y up,
//!   z back), written to `eo_observations.csv` with the σ's given.
//! - **Ground control / check points** come from their files ([`crate::io::project::ground_points`]), in
//!   their CRS; their image measurements (an OpenDroneMap gcp_list) name images by file name,
//!   matched like the model's.

use crate::block::project::{CameraSection, Project};
use crate::block::tables::{
    EoObservationRow, ImageCoordinates, ImagePointRow, ImageRow, PointKind, PointRow,
};
use crate::error::{Error, Location, Result};
use crate::ingest::table::{ExposureRecord, ExposureTable};
use crate::io::project::ground_points::{read as read_ground, GroundFrame};
use crate::io::project::tables::{
    write_eo_observations, write_image_points, write_images, write_points,
};
use crate::io::project::TEMPLATE;
use crate::io::sfm::model::{Camera, Model, Surveyed};
use nalgebra::{Matrix3, Vector3};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The project tables of an import.
#[derive(Debug)]
pub struct Imported {
    pub project: Project,
    pub images: Vec<ImageRow>,
    pub image_points: Vec<ImagePointRow>,
    pub points: Vec<PointRow>,
    /// EO observations from the model's poses (when asked for).
    pub eo: Vec<EoObservationRow>,
    /// What was converted or approximated, for the user and the project file's header.
    pub notes: Vec<String>,
}

/// The camera of a COLMAP model in syncal's terms, and the notes of what was approximated.
pub fn camera_section(cam: &Camera, pixel_mm: f64) -> (CameraSection, Vec<String>) {
    let mut notes = Vec::new();
    let (fx, fy) = cam.model.focal_px();
    if ((fx - fy) / fx).abs() > 1e-9 {
        notes.push(format!(
            "camera {}: fx {fx} ≠ fy {fy} px ({:.2e} relative): c from their mean (syncal has one principal distance)",
            cam.id,
            (fx - fy) / fx
        ));
    }
    // The mean of two equal focal lengths is the focal length itself.
    let f = if fx == fy { fx } else { (fx + fy) / 2.0 };
    let (cx, cy) = cam.model.principal_point_px();
    let c_mm = f * pixel_mm;
    let [k1, k2, p1, p2] = cam.model.distortion();
    let section = CameraSection {
        id: format!("cam{}", cam.id),
        c_mm,
        x0_mm: (cx - cam.width as f64 / 2.0) * pixel_mm,
        y0_mm: (cam.height as f64 / 2.0 - cy) * pixel_mm,
        format_x_mm: cam.width as f64 * pixel_mm,
        format_y_mm: cam.height as f64 * pixel_mm,
        pixel_mm,
        lever_arm_m: [0.0; 3],
        boresight_deg: [0.0; 3],
        nodal_m: 0.0,
        k1_per_mm2: k1 / c_mm.powi(2),
        k2_per_mm4: k2 / c_mm.powi(4),
        p1_per_mm: p2 / c_mm,
        p2_per_mm: -p1 / c_mm,
    };
    (section, notes)
}

/// The exposure of each image name: its id equals the name or the name's stem.
struct Matcher<'a> {
    by_id: BTreeMap<&'a str, &'a ExposureRecord>,
}

impl<'a> Matcher<'a> {
    fn new(table: &'a ExposureTable) -> Self {
        Matcher {
            by_id: table
                .rows
                .iter()
                .map(|r| (r.image_id.as_str(), r))
                .collect(),
        }
    }

    /// Ok(Some) matched, Ok(None) no exposure, Err(ids) ambiguous.
    fn find(&self, name: &str) -> std::result::Result<Option<&'a ExposureRecord>, Vec<String>> {
        let mut hits: Vec<&ExposureRecord> = crate::io::sfm::sequence::name_keys(name)
            .iter()
            .filter_map(|k| self.by_id.get(k).copied())
            .collect();
        hits.dedup_by_key(|r| r.image_id.clone());
        match hits.len() {
            0 => Ok(None),
            1 => Ok(Some(hits[0])),
            _ => Err(hits.iter().map(|r| r.image_id.clone()).collect()),
        }
    }
}

/// Strip ids of the exposures, in time order (see the module docs).
fn strips(rows: &[&ExposureRecord]) -> BTreeMap<String, String> {
    let mut sorted: Vec<&ExposureRecord> = rows.to_vec();
    sorted.sort_by_key(|r| r.epoch);
    let mut dts: Vec<f64> = sorted
        .windows(2)
        .map(|w| w[1].epoch.seconds_since(w[0].epoch))
        .collect();
    dts.sort_by(f64::total_cmp);
    let median = dts.get(dts.len() / 2).copied().unwrap_or(f64::INFINITY);
    let track = |r: &ExposureRecord| r.velocity_map_mps.x.atan2(r.velocity_map_mps.y);
    let mut out = BTreeMap::new();
    let (mut strip, mut first_track) = (1, None::<f64>);
    for (k, r) in sorted.iter().enumerate() {
        let turned = first_track.is_some_and(|t0| {
            let d = (track(r) - t0 + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            d.abs() > 30f64.to_radians()
        });
        let paused = k > 0 && r.epoch.seconds_since(sorted[k - 1].epoch) > 3.0 * median;
        if turned || paused {
            strip += 1;
            first_track = None;
        }
        first_track.get_or_insert(track(r));
        out.insert(r.image_id.clone(), strip.to_string());
    }
    out
}

/// The frame of a model's world, for its poses and the points surveyed in it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelFrame {
    /// The project's mapping frame (ENU at the exposures' origin).
    Map,
    /// WGS84 ECEF.
    Ecef,
    /// The CRS of the ground points (`--crs`, with their height kind): x, y, z in it, and
    /// orientations about its axes at the point (grid north for a projected CRS).
    Crs,
}

/// Options of an import.
pub struct ImportOptions<'a> {
    /// The frame of the model's world, when it is known (else its poses and surveyed points
    /// are not used).
    pub world: Option<ModelFrame>,
    /// Use the poses as EO observations with these σ's (x, y, z m; ω, φ, κ mdeg); needs
    /// `world`.
    pub eo_sigmas: Option<[f64; 6]>,
    pub exposures: &'a Path,
    /// Physical pixel size (mm) of cameras in pixels (formats with cameras).
    pub pixel_mm: Option<f64>,
    /// Ground control / check point files, their kind, and the frame to read them in.
    pub ground: Vec<(PathBuf, PointKind)>,
    pub frame: Option<GroundFrame<'a>>,
    pub matching: Matching,
    /// The offset search of an alignment (s): ±this, or (None) ±120 s and whole hours.
    pub max_offset_s: Option<f64>,
    /// Refuse unless every image is matched (else the unmatched are left out, in a note).
    pub all_paired: bool,
    /// Image measurements of the ground points (`image_points.csv` layout; images by file
    /// name or stem), for point files without them.
    pub measurements: Vec<PathBuf>,
}

/// The model's world placed in the mapping frame.
struct World<'a> {
    frame: ModelFrame,
    map: &'a crate::frames::MappingFrame,
    place: Option<crate::frames::crs::Place<'a>>,
}

impl<'a> World<'a> {
    fn new(
        frame: ModelFrame,
        map: &'a crate::frames::MappingFrame,
        ground: Option<&'a GroundFrame<'a>>,
    ) -> Result<World<'a>> {
        let place = match (frame, ground.and_then(|g| g.crs.map(|c| (c, g)))) {
            (ModelFrame::Crs, Some((crs, g))) => Some(crate::frames::crs::Place {
                crs,
                heights: g.heights,
                map,
            }),
            (ModelFrame::Crs, None) => {
                return Err(Error::Config(
                    "--model-frame crs: give the model's CRS with --crs".into(),
                ))
            }
            _ => None,
        };
        Ok(World { frame, map, place })
    }

    /// The mapping-frame position of a world point and the rotation of the world's axes
    /// there into the mapping frame.
    fn at(&self, x: &Vector3<f64>) -> std::result::Result<(Vector3<f64>, Matrix3<f64>), String> {
        match (self.frame, &self.place) {
            (ModelFrame::Map, _) => Ok((*x, Matrix3::identity())),
            (ModelFrame::Ecef, _) => Ok((self.map.ecef_to_map(x), *self.map.map_from_ecef())),
            (ModelFrame::Crs, Some(p)) => {
                let xyz = [x.x, x.y, x.z];
                Ok((p.to_map(xyz)?, p.map_from_axes(xyz)?))
            }
            (ModelFrame::Crs, None) => Err("no CRS for the model's world".into()),
        }
    }
}

/// Up to ten names, and how many more.
pub fn list(v: &[String]) -> String {
    let mut s = v.iter().take(10).cloned().collect::<Vec<_>>().join(", ");
    if v.len() > 10 {
        s += &format!(" and {} more", v.len() - 10);
    }
    s
}

type Matched<'m, 'e> = Vec<(&'m crate::io::sfm::model::Image, &'e ExposureRecord)>;

/// How images are matched to exposures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Matching {
    /// The exposure's id is the image's file name or its stem.
    Name,
    /// The images' times (from the file: GPS seconds, or seconds of the GPS week when below
    /// 604800) aligned with the exposure epochs up to a constant offset ([`crate::sync`]);
    /// a pair whose residual exceeds the tolerance is left out.
    Time { tolerance_s: f64 },
    /// The images' projection centres (placed by the model frame) aligned with the
    /// exposures' track up to a constant offset; a pair farther than the tolerance from the
    /// track is left out.
    Position { tolerance_m: f64 },
    /// By name, then the images no name matches by time (where they all have one) or by
    /// position (where the model frame is known).
    Auto { tolerance_s: f64, tolerance_m: f64 },
}

impl Matching {
    fn how(&self) -> String {
        match self {
            Matching::Name => {
                "by name; an exposure's id must be the image's file name or its stem".into()
            }
            Matching::Time { tolerance_s } => format!("by time within {tolerance_s} s"),
            Matching::Position { tolerance_m } => format!("by position within {tolerance_m} m"),
            Matching::Auto { .. } => "by name, then by time or position".into(),
        }
    }
}

/// Each image's projection centre in the mapping frame (None: the model has no poses; the
/// world None: the centres in the model's own world).
pub fn placed_centres(
    model: &Model,
    frame: Option<ModelFrame>,
    map: &crate::frames::MappingFrame,
    ground: Option<&GroundFrame>,
) -> Result<Vec<Option<Vector3<f64>>>> {
    if !model.has_poses {
        return Ok(vec![None; model.images.len()]);
    }
    let world = frame.map(|f| World::new(f, map, ground)).transpose()?;
    centres_in(model, world.as_ref())
}

/// Each image's projection centre placed by `world` (None: in the model's own world).
fn centres_in(model: &Model, world: Option<&World>) -> Result<Vec<Option<Vector3<f64>>>> {
    model
        .images
        .iter()
        .map(|im| {
            let c = centre(im);
            match world {
                None => Ok(Some(c)),
                Some(w) => {
                    let at = model
                        .image_at
                        .get(&im.id)
                        .cloned()
                        .unwrap_or_else(|| Location::file(Path::new(&im.name)));
                    w.at(&c)
                        .map(|(x, _)| Some(x))
                        .map_err(|e| Error::input_at(at, format!("image {}: {e}", im.name)))
                }
            }
        })
        .collect()
}

/// The projection centre C = −Rᵀ t of a pose.
fn centre(im: &crate::io::sfm::model::Image) -> Vector3<f64> {
    let [w, x, y, z] = im.q_wxyz;
    let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
    -(q.inverse() * Vector3::from(im.t))
}

/// The signal to align the images no name matched: times or centres (None: neither).
fn signal_of(
    model: &Model,
    rest: &[usize],
    matching: Matching,
    world: Option<&World>,
) -> Result<Option<crate::sync::Signal>> {
    use crate::sync::Signal;
    let timed = |k: &usize| model.times.contains_key(&model.images[k.to_owned()].id);
    Ok(match matching {
        Matching::Name => None,
        Matching::Time { .. } => {
            if let Some(k) = rest.iter().find(|k| !timed(k)) {
                return Err(Error::Config(format!(
                    "--match time: image {} has no time in the file",
                    model.images[*k].name
                )));
            }
            Some(Signal::Times)
        }
        Matching::Position { .. } => {
            if world.is_none() || !model.has_poses {
                return Err(Error::Config(
                    "--match position needs the model's poses and frame (--model-frame)".into(),
                ));
            }
            Some(Signal::Centres)
        }
        Matching::Auto { .. } if rest.iter().all(timed) => Some(Signal::Times),
        Matching::Auto { .. } if world.is_some() && model.has_poses => Some(Signal::Centres),
        Matching::Auto { .. } => None,
    })
}

/// The images `rest` aligned with the exposures `rows` ([`crate::sync::synchronise`] on the
/// exposures' track): the pairs within the tolerance, the images left out, a note.
#[allow(clippy::type_complexity)]
fn align_rest<'m, 'e>(
    model: &'m Model,
    rest: &[usize],
    rows: &[&'e ExposureRecord],
    opts: &ImportOptions,
    world: Option<&World>,
    signal: crate::sync::Signal,
) -> Result<(Matched<'m, 'e>, Vec<String>, String)> {
    use crate::sync::{synchronise, Placement, Signal, SyncEvent, SyncImage, SyncOptions};
    if rows.len() < 2 {
        return Ok((
            Vec::new(),
            rest.iter().map(|&k| model.images[k].name.clone()).collect(),
            "fewer than 2 exposures left to align with".into(),
        ));
    }
    let t_ref = rows[0].epoch;
    let mut sorted = rows.to_vec();
    sorted.sort_by_key(|r| r.epoch);
    let events: Vec<SyncEvent> = sorted
        .iter()
        .map(|r| SyncEvent {
            id: r.image_id.clone(),
            t_s: r.epoch.seconds_since(t_ref),
        })
        .collect();
    let middle = sorted[sorted.len() / 2].epoch;
    let sub = Model {
        images: rest.iter().map(|&k| model.images[k].clone()).collect(),
        times: if signal == Signal::Times {
            model.times.clone()
        } else {
            Default::default()
        },
        image_at: model.image_at.clone(),
        has_poses: model.has_poses,
        ..Default::default()
    };
    let centres = match (signal, world) {
        (Signal::Centres, Some(w)) => centres_in(&sub, Some(w))?,
        _ => vec![None; sub.images.len()],
    };
    let at = Path::new(opts.exposures);
    let (images, order): (Vec<SyncImage>, Vec<usize>) =
        crate::io::sfm::sequence::images_of(&sub, &centres, at, t_ref, middle)?;
    let median = crate::sync::align::median_of;
    let spacing = median(
        sorted
            .windows(2)
            .map(|w| (w[1].position_map_m - w[0].position_map_m).norm())
            .collect(),
    )
    .unwrap_or(1.0);
    let (tol_s, tol_m) = match opts.matching {
        Matching::Time { tolerance_s } => (tolerance_s, f64::INFINITY),
        Matching::Position { tolerance_m } => (f64::INFINITY, tolerance_m),
        Matching::Auto {
            tolerance_s,
            tolerance_m,
        } => (tolerance_s, tolerance_m),
        Matching::Name => (f64::INFINITY, f64::INFINITY),
    };
    let radius_m = (0.75 * spacing).max(3.0 * tol_m.min(1e4)).max(1.0);
    // The exposures are a sparse track: a turn between strips (an interval over three
    // photo intervals) is a break, the tangent reaching one photo interval beside it.
    let interval_s = median(events.windows(2).map(|w| w[1].t_s - w[0].t_s).collect())
        .unwrap_or(1.0)
        .max(1e-3);
    let track = crate::sync::track::Track::with_breaks(
        events.iter().map(|e| e.t_s).collect(),
        sorted.iter().map(|r| r.position_map_m).collect(),
        sorted.iter().map(|r| r.velocity_map_mps).collect(),
        radius_m,
        3.0 * interval_s,
        interval_s,
    );
    let max = opts.max_offset_s.unwrap_or(120.0);
    let synced = synchronise(
        &images,
        &events,
        &track,
        &SyncOptions {
            placement: Placement::Known,
            windows: crate::sync::windows(max, opts.max_offset_s.is_none()),
            radius_m,
            sparse_track: true,
        },
    )
    .map_err(|e| Error::input_at(Location::file(at), e))?;
    let mut matched = Vec::new();
    let mut left: Vec<String> = synced
        .unpaired_images
        .iter()
        .map(|&i| images[i].name.clone())
        .collect();
    for &(i, j, r) in &synced.pairs {
        let residual_s = images[i]
            .time_s
            .map(|t| t - events[j].t_s - synced.alignment_offset_s);
        let ok = residual_s.is_none_or(|x| x.abs() <= tol_s) && r.is_none_or(|x| x <= tol_m);
        if ok {
            matched.push((&model.images[rest[order[i]]], sorted[j]));
        } else {
            left.push(images[i].name.clone());
        }
    }
    let what = match signal {
        Signal::Times => format!(
            "times (camera clock {:+.3} s from the exposures)",
            synced.alignment_offset_s
        ),
        Signal::Centres => format!(
            "centres on the exposures' track (offset {:+.3} s)",
            synced.offset_s
        ),
    };
    let mut note = format!(
        "{} images aligned by their {what}: {} paired, confidence {:.3}",
        rest.len(),
        matched.len(),
        synced.confidence
    );
    if synced.confidence < 0.99 {
        note += &format!(
            " — not sure: the runner-up offset {} fits nearly as well",
            synced
                .runner_up
                .map_or("-".into(), |(o, _)| format!("{o:+.3} s"))
        );
    }
    Ok((matched, left, note))
}

/// Each model image's exposure: by name, then by alignment ([`Matching`]). Images left
/// without one (or ambiguous) are listed in a note and left out — an error with
/// `all_paired`, or when no image is matched.
fn match_images<'m, 'e>(
    model_dir: &Path,
    model: &'m Model,
    table: &'e ExposureTable,
    opts: &ImportOptions,
    world: Option<&World>,
    notes: &mut Vec<String>,
) -> Result<Matched<'m, 'e>> {
    let m = Matcher::new(table);
    let (mut unmatched, mut ambiguous) = (Vec::new(), Vec::new());
    let mut matched = Vec::new();
    let mut rest = Vec::new();
    let mut used: BTreeMap<&str, &str> = BTreeMap::new();
    let by_name = matches!(opts.matching, Matching::Name | Matching::Auto { .. });
    for (k, im) in model.images.iter().enumerate() {
        if !by_name {
            rest.push(k);
            continue;
        }
        match m.find(&im.name) {
            Ok(Some(r)) => {
                if let Some(other) = used.insert(r.image_id.as_str(), im.name.as_str()) {
                    ambiguous.push(format!("{} and {other} (both {})", im.name, r.image_id));
                } else {
                    matched.push((im, r));
                }
            }
            Ok(None) => rest.push(k),
            Err(ids) => ambiguous.push(format!("{} ({})", im.name, ids.join(" / "))),
        }
    }
    if !rest.is_empty() {
        match signal_of(model, &rest, opts.matching, world)? {
            Some(signal) => {
                let free: Vec<&ExposureRecord> = table
                    .rows
                    .iter()
                    .filter(|r| !used.contains_key(r.image_id.as_str()))
                    .collect();
                let (pairs, left, note) = align_rest(model, &rest, &free, opts, world, signal)?;
                matched.extend(pairs);
                unmatched.extend(left);
                notes.push(note);
            }
            None => unmatched.extend(rest.iter().map(|&k| model.images[k].name.clone())),
        }
    }
    if !unmatched.is_empty() || !ambiguous.is_empty() {
        let text = format!(
            "images not matched to one exposure of {}: {} without an exposure ({}), {} ambiguous ({}); matched {}",
            opts.exposures.display(), unmatched.len(), list(&unmatched), ambiguous.len(), list(&ambiguous), opts.matching.how()
        );
        if opts.all_paired || matched.is_empty() {
            return Err(Error::input_at(
                Location::file(model_dir),
                if opts.all_paired {
                    format!("{text} (--all-paired)")
                } else {
                    text
                },
            ));
        }
        notes.push(format!("{text}: left out (--all-paired refuses instead)"));
    }
    matched.sort_by_key(|(im, _)| im.id);
    Ok(matched)
}

/// images.csv rows, the tie points' measurements and rows (points in one image dropped).
fn tables(
    model_dir: &Path,
    model: &Model,
    matched: &Matched,
    notes: &mut Vec<String>,
) -> Result<(Vec<ImageRow>, Vec<ImagePointRow>, Vec<PointRow>)> {
    let strip_of = strips(&matched.iter().map(|(_, r)| *r).collect::<Vec<_>>());
    let mut images = Vec::new();
    let mut image_points = Vec::new();
    let mut seen: BTreeMap<i64, usize> = BTreeMap::new();
    for (im, r) in matched {
        if !model.cameras.is_empty() && !model.cameras.contains_key(&im.camera_id) {
            return Err(Error::input_at(
                Location::file(model_dir),
                format!(
                    "image {} uses camera {}, not in cameras",
                    im.name, im.camera_id
                ),
            ));
        }
        images.push(ImageRow {
            image_id: r.image_id.clone(),
            camera_id: format!("cam{}", im.camera_id),
            strip_id: strip_of
                .get(&r.image_id)
                .cloned()
                .unwrap_or_else(|| "1".into()),
            t_recorded_gps_s: r.epoch.to_gps_seconds_string(),
            line: 0,
        });
        for &(x, y, pid) in &im.points {
            *seen.entry(pid).or_insert(0) += 1;
            image_points.push(ImagePointRow {
                image_id: r.image_id.clone(),
                point_id: format!("t{pid}"),
                coordinates: ImageCoordinates::Px { col: x, row: y },
                line: 0,
            });
        }
    }
    let single: BTreeSet<String> = seen
        .iter()
        .filter(|(_, n)| **n < 2)
        .map(|(p, _)| format!("t{p}"))
        .collect();
    if !single.is_empty() {
        image_points.retain(|o| !single.contains(&o.point_id));
        notes.push(format!(
            "{} points seen in one image only dropped",
            single.len()
        ));
    }
    let points = seen
        .iter()
        .filter(|(_, n)| **n >= 2)
        .map(|(p, _)| PointRow {
            point_id: format!("t{p}"),
            kind: PointKind::Tie,
            coords_m: None,
            sigma_m: None,
            line: 0,
        })
        .collect();
    Ok((images, image_points, points))
}

/// Adds the ground control / check points of the option's files, their measurements named
/// by exposure id.
fn add_ground(
    opts: &ImportOptions,
    m: &Matcher,
    image_points: &mut Vec<ImagePointRow>,
    points: &mut Vec<PointRow>,
    notes: &mut Vec<String>,
) -> Result<()> {
    for (file, kind) in &opts.ground {
        let frame = opts
            .frame
            .as_ref()
            .ok_or_else(|| Error::Config("ground points need a mapping frame".into()))?;
        let g = read_ground(file, *kind, frame)?;
        notes.push(format!(
            "{} {} points from {} ({})",
            g.points.len(),
            kind.as_str(),
            file.display(),
            g.crs
        ));
        for ip in g.image_points {
            let r = match m.find(&ip.image_id) {
                Ok(Some(r)) => r,
                _ => {
                    return Err(Error::input(
                        Location::line(file, ip.line),
                        "image",
                        format!("image '{}' matches no exposure (or several)", ip.image_id),
                    ))
                }
            };
            image_points.push(ImagePointRow {
                image_id: r.image_id.clone(),
                ..ip
            });
        }
        for p in g.points {
            if points.iter().any(|q| q.point_id == p.point_id) {
                return Err(Error::input(
                    Location::line(file, p.line),
                    "id",
                    format!("point '{}' is already in the project", p.point_id),
                ));
            }
            points.push(p);
        }
    }
    Ok(())
}

/// Adds the image measurements of the option's files: each names a known point and an image
/// matched to an exposure by name.
fn add_measurements(
    opts: &ImportOptions,
    m: &Matcher,
    image_points: &mut Vec<ImagePointRow>,
    points: &[PointRow],
    notes: &mut Vec<String>,
) -> Result<()> {
    let known: BTreeSet<&str> = points.iter().map(|p| p.point_id.as_str()).collect();
    for file in &opts.measurements {
        let rows = crate::io::project::tables::read_image_points(file)?;
        let n = rows.len();
        for ip in rows {
            let at = Location::line(file, ip.line);
            if !known.contains(ip.point_id.as_str()) {
                return Err(Error::input(
                    at,
                    "point_id",
                    format!("point '{}' is in no point file", ip.point_id),
                ));
            }
            let Ok(Some(r)) = m.find(&ip.image_id) else {
                return Err(Error::input(
                    at,
                    "image_id",
                    format!("image '{}' matches no exposure (or several)", ip.image_id),
                ));
            };
            image_points.push(ImagePointRow {
                image_id: r.image_id.clone(),
                ..ip
            });
        }
        notes.push(format!("{n} image measurements from {}", file.display()));
    }
    Ok(())
}

/// Adds the model's named points: surveyed ones as GCPs (σ's from the file, else the
/// default), the others — and those surveyed in a world whose frame is unknown — as tie
/// points, their measurements named by exposure id.
fn add_named(
    model: &Model,
    opts: &ImportOptions,
    world: Option<&World>,
    m: &Matcher,
    image_points: &mut Vec<ImagePointRow>,
    points: &mut Vec<PointRow>,
    at: &Location,
) -> Result<()> {
    for np in &model.named_points {
        let bad = |e: String| {
            Error::input(
                at.clone(),
                "ground control",
                format!("point '{}': {e}", np.id),
            )
        };
        let coords = match (np.surveyed, world) {
            (Some(Surveyed::Wgs84([lat, lon, h])), _) => {
                let frame = opts
                    .frame
                    .as_ref()
                    .ok_or_else(|| Error::Config("ground points need a mapping frame".into()))?;
                let g = frame
                    .heights
                    .to_ellipsoidal(crate::frames::Geodetic::from_deg(lat, lon, h))
                    .map_err(bad)?;
                Some(frame.map.geodetic_to_map(&g))
            }
            (Some(Surveyed::World(x)), Some(w)) => Some(w.at(&Vector3::from(x)).map_err(bad)?.0),
            (Some(Surveyed::Crs(xyz)), _) => {
                let f = opts.frame.as_ref().and_then(|f| f.crs.map(|c| (c, f)));
                let (crs, f) = f.ok_or_else(|| {
                    bad("it is surveyed in the file's CRS: give it with --crs".into())
                })?;
                let place = crate::frames::crs::Place {
                    crs,
                    heights: f.heights,
                    map: f.map,
                };
                Some(place.to_map(xyz).map_err(bad)?)
            }
            _ => None,
        };
        let coords = match coords {
            Some(c) => {
                let sigma = np
                    .sigma_m
                    .or(opts.frame.as_ref().and_then(|f| f.default_sigma_m))
                    .ok_or_else(|| {
                        bad(
                            "it is surveyed but the model has no σ's: give --sigma-m SX,SY,SZ"
                                .into(),
                        )
                    })?;
                Some(([c.x, c.y, c.z], sigma))
            }
            None => None,
        };
        points.push(PointRow {
            point_id: np.id.clone(),
            kind: if coords.is_some() {
                PointKind::Gcp
            } else {
                PointKind::Tie
            },
            coords_m: coords.map(|c| c.0),
            sigma_m: coords.map(|c| c.1),
            line: 0,
        });
        for (shot, col, row) in &np.observations {
            let Ok(Some(r)) = m.find(shot) else {
                return Err(bad(format!(
                    "image '{shot}' matches no exposure (or several)"
                )));
            };
            image_points.push(ImagePointRow {
                image_id: r.image_id.clone(),
                point_id: np.id.clone(),
                coordinates: ImageCoordinates::Px {
                    col: *col,
                    row: *row,
                },
                line: 0,
            });
        }
    }
    Ok(())
}

/// EO observations from the poses of the matched images (R_cam_from_world, t in COLMAP's
/// camera axes), placed by the world frame.
fn eo_rows(
    matched: &[(&crate::io::sfm::model::Image, &ExposureRecord)],
    world: &World,
    sigmas: [f64; 6],
) -> Result<Vec<EoObservationRow>> {
    use nalgebra::{Quaternion, UnitQuaternion};
    let flip = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
    matched
        .iter()
        .map(|(im, r)| {
            let [w, x, y, z] = im.q_wxyz;
            let r_cw = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
                .to_rotation_matrix()
                .into_inner();
            let centre = -r_cw.transpose() * Vector3::from(im.t);
            let (x_m, map_from_world) = world.at(&centre).map_err(|e| {
                Error::Config(format!("image {}: its centre {centre:?}: {e}", im.name))
            })?;
            let r_cl = map_from_world * r_cw.transpose() * flip;
            let a = crate::frames::OmegaPhiKappa::from_matrix(&r_cl);
            Ok(EoObservationRow {
                image_id: r.image_id.clone(),
                values: [
                    x_m.x,
                    x_m.y,
                    x_m.z,
                    a.omega_rad.to_degrees(),
                    a.phi_rad.to_degrees(),
                    a.kappa_rad.to_degrees(),
                ],
                sigmas,
                attitude: true,
                line: 0,
            })
        })
        .collect()
}

/// The EO observations of the matched images: the σ's of the file, else the options'.
fn eo_of(
    model: &Model,
    matched: &Matched,
    opts: &ImportOptions,
    world: Option<&World>,
    notes: &mut Vec<String>,
) -> Result<Vec<EoObservationRow>> {
    let wanted = opts.eo_sigmas.is_some() || !model.eo_sigmas.is_empty() || model.form == EO_TABLE;
    if !wanted {
        return Ok(Vec::new());
    }
    if !model.has_poses {
        return Err(Error::Config(format!(
            "{}: the model has no poses to use as EO observations",
            model.form
        )));
    }
    let w = world.ok_or_else(|| {
        Error::Config(
            "EO observations from the poses need the model's frame (--model-frame)".into(),
        )
    })?;
    let mut rows = Vec::with_capacity(matched.len());
    for pair in matched {
        let im = pair.0;
        let sigmas = model
            .eo_sigmas
            .get(&im.id)
            .copied()
            .or(opts.eo_sigmas)
            .ok_or_else(|| match model.image_at.get(&im.id) {
                Some(at) => Error::input_at(
                    at.clone(),
                    format!(
                        "image {}: the row gives no σ's for its EO and no --eo-sigmas was given",
                        im.name
                    ),
                ),
                None => Error::Config(format!(
                    "the {} gives no σ's for the EO of its images (image {} the first): give --eo-sigmas",
                    model.form, im.name
                )),
            })?;
        let mut r = eo_rows(std::slice::from_ref(pair), w, sigmas)?;
        if model.centres_only.contains(&im.id) {
            r[0].attitude = false;
        }
        rows.extend(r);
    }
    let centres = rows.iter().filter(|r| !r.attitude).count();
    notes.push(format!(
        "the model's poses ({:?} frame) are EO observations{}{}",
        w.frame,
        opts.eo_sigmas.map_or(String::new(), |s| format!(
            ", σ {s:?} (m, mdeg) where the file has none"
        )),
        if centres > 0 {
            format!("; {centres} are centres only (no attitude in the file)")
        } else {
            String::new()
        }
    ));
    Ok(rows)
}

/// A note on the exposures no image matched.
fn unused_exposures(table: &ExposureTable, matched: &Matched) -> Option<String> {
    let used: BTreeSet<&str> = matched.iter().map(|(_, r)| r.image_id.as_str()).collect();
    let missing: Vec<String> = table
        .rows
        .iter()
        .filter(|r| !used.contains(r.image_id.as_str()))
        .map(|r| r.image_id.clone())
        .collect();
    (!missing.is_empty()).then(|| {
        format!(
            "{} exposures have no image in the model: {}",
            missing.len(),
            list(&missing)
        )
    })
}

/// The project file of an import: the template with the block's origin and the cameras.
fn project_of(
    model_dir: &Path,
    opts_frame: &Option<GroundFrame>,
    table: &ExposureTable,
    cameras: Vec<CameraSection>,
    has_eo: bool,
    points: &[PointRow],
    notes: &mut Vec<String>,
) -> Result<Project> {
    let mut project: Project = toml::from_str(TEMPLATE)
        .map_err(|e| Error::Config(format!("the project template: {e}")))?;
    let o = table.frame.origin;
    project.block.name = model_dir
        .file_name()
        .map_or("imported".into(), |n| n.to_string_lossy().into_owned());
    project.block.origin_lat_deg = o.lat_rad.to_degrees();
    project.block.origin_lon_deg = o.lon_rad.to_degrees();
    project.block.origin_h_m = o.h_m;
    if let Some(f) = &opts_frame {
        if let Some(crs) = f.crs {
            project.block.crs = Some(crs.name.clone());
            match f.heights {
                crate::frames::crs::Heights::Ellipsoidal => {}
                crate::frames::crs::Heights::Orthometric(crate::frames::crs::Geoid::Constant(n)) => {
                    project.block.undulation_m = Some(*n)
                }
                crate::frames::crs::Heights::Orthometric(_) => notes.push(
                    "[block] crs is the import's; set [block] geoid to the grid for orthometric output heights".into(),
                ),
            }
        }
    }
    if cameras.is_empty() {
        notes.push("the file has no camera: [[cameras]] is the template's (cam1); set it for the mission (image measurements need it, EO observations do not)".into());
    } else {
        project.cameras = cameras;
    }
    project.files.eo_observations = has_eo.then(|| PathBuf::from("eo_observations.csv"));
    if points.is_empty() {
        project.files.points = None;
        project.files.image_points = None;
    }
    if !has_eo && !points.iter().any(|p| p.kind == PointKind::Gcp) {
        project.adjustment.shift = crate::block::project::ShiftModel::None;
        notes.push("no ground control points: [adjustment] shift = \"none\" (a GPS shift is only separable from the block with GCPs)".into());
    }
    Ok(project)
}

/// Builds the project tables from a sparse model (COLMAP, Bundler, OpenSfM, MicMac, an EO
/// table).
pub fn from_colmap(
    model_dir: &Path,
    model: &Model,
    table: &ExposureTable,
    opts: &ImportOptions,
) -> Result<Imported> {
    let map = crate::frames::MappingFrame::new(table.frame.origin);
    let world = match opts.world {
        Some(f) => Some(World::new(f, &map, opts.frame.as_ref())?),
        None => None,
    };
    let mut match_notes = Vec::new();
    let matched = match_images(
        model_dir,
        model,
        table,
        opts,
        world.as_ref(),
        &mut match_notes,
    )?;
    let how = match opts.matching {
        Matching::Name => "by name",
        Matching::Time { .. } => "by time",
        Matching::Position { .. } => "by position",
        Matching::Auto { .. } => "by name, then by alignment",
    };
    let used = if world.is_some() {
        "placed by the model frame"
    } else {
        "not used (the model's frame is not given: --model-frame)"
    };
    let mut notes = vec![format!(
        "{} {}: {} cameras, {} images, {} 3D points; images matched to {} {how}; the model's poses and surveyed points are {used}",
        model.form, model_dir.display(), model.cameras.len(), model.images.len(), model.points.len(), opts.exposures.display()
    )];
    notes.extend(model.notes.iter().cloned());
    notes.extend(match_notes);
    notes.extend(unused_exposures(table, &matched));
    let mut cameras = Vec::new();
    for cam in model.cameras.values() {
        let pixel_mm = opts
            .pixel_mm
            .or(model.pixel_mm.get(&cam.id).copied())
            .ok_or_else(|| {
                Error::Config(format!(
                    "{}: its cameras are in pixels: give the physical pixel size with --pixel-mm",
                    model.form
                ))
            })?;
        let (c, n) = camera_section(cam, pixel_mm);
        cameras.push(c);
        notes.extend(n);
    }
    let (images, mut image_points, mut points) = tables(model_dir, model, &matched, &mut notes)?;
    let eo = eo_of(model, &matched, opts, world.as_ref(), &mut notes)?;
    let m = Matcher::new(table);
    add_named(
        model,
        opts,
        world.as_ref(),
        &m,
        &mut image_points,
        &mut points,
        &Location::file(model_dir),
    )?;
    add_ground(opts, &m, &mut image_points, &mut points, &mut notes)?;
    add_measurements(opts, &m, &mut image_points, &points, &mut notes)?;
    let project = project_of(
        model_dir,
        &opts.frame,
        table,
        cameras,
        !eo.is_empty(),
        &points,
        &mut notes,
    )?;
    Ok(Imported {
        project,
        images,
        image_points,
        points,
        eo,
        notes,
    })
}

/// The form of a model read from an EO table: its poses are the data.
pub const EO_TABLE: &str = "EO table";

/// An EO table ([`crate::io::sfm::eo_table`]) as a sparse model of poses (no cameras, no points): ω φ
/// κ about the world's axes at the point; yaw, pitch, roll about east, north, up there.
pub fn model_of_eo_table(
    path: &Path,
    t: &crate::io::sfm::eo_table::EoTable,
    map: &crate::frames::MappingFrame,
    opts: &ImportOptions,
) -> Result<Model> {
    model_of_eo_rows(
        path,
        t,
        map,
        opts.world,
        opts.frame.as_ref(),
        opts.eo_sigmas,
    )
}

/// [`model_of_eo_table`] from its parts: the frame of the table's coordinates (None: taken
/// as they are, for a similarity fit), the ground frame placing a CRS, the σ's to give.
pub fn model_of_eo_rows(
    path: &Path,
    t: &crate::io::sfm::eo_table::EoTable,
    map: &crate::frames::MappingFrame,
    frame: Option<ModelFrame>,
    ground: Option<&GroundFrame>,
    eo_sigmas: Option<[f64; 6]>,
) -> Result<Model> {
    use crate::io::sfm::eo_table::Angles;
    let map = *map;
    let frame = frame.ok_or_else(|| {
        Error::Config("an EO table needs the frame of its coordinates: --model-frame crs with --crs (or map, ecef)".into())
    })?;
    let world = World::new(frame, &map, ground)?;
    let flip = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
    let mut m = Model {
        form: EO_TABLE,
        has_poses: true,
        notes: t.notes.clone(),
        ..Default::default()
    };
    for (k, r) in t.rows.iter().enumerate() {
        let id = k as i64 + 1;
        let at = Location::line(path, r.line);
        let c = Vector3::from(r.xyz);
        let (x_map, map_from_world) = world.at(&c).map_err(|e| Error::input_at(at.clone(), e))?;
        let r_cw_ours = match (r.angles_deg, t.angles) {
            (Some([a, b, g]), Some(Angles::OmegaPhiKappa)) => {
                crate::frames::OmegaPhiKappa::new(a.to_radians(), b.to_radians(), g.to_radians())
                    .matrix()
            }
            (Some([yaw, pitch, roll]), Some(Angles::YawPitchRoll)) => {
                let g = map.map_to_geodetic(&x_map);
                let map_from_enu = map.map_from_ecef()
                    * crate::frames::geodesy::enu_from_ecef(g.lat_rad, g.lon_rad).transpose();
                let rot = |axis: Vector3<f64>, deg: f64| {
                    *nalgebra::Rotation3::from_axis_angle(
                        &nalgebra::Unit::new_normalize(axis),
                        deg.to_radians(),
                    )
                    .matrix()
                };
                let enu_from_cam =
                    rot(Vector3::z(), -yaw) * rot(Vector3::x(), pitch) * rot(Vector3::y(), roll);
                map_from_world.transpose() * map_from_enu * enu_from_cam
            }
            _ => {
                m.centres_only.insert(id);
                Matrix3::identity()
            }
        };
        // COLMAP's pose: R_cam_from_world of its camera (y down, z forward), t = −R C.
        let r_cw = (r_cw_ours * flip).transpose();
        let q = nalgebra::UnitQuaternion::from_matrix(&r_cw);
        let tv = -r_cw * c;
        // σ's of the file, else of --eo-sigmas (the angles' are unused for a centre only).
        let o = eo_sigmas;
        let pos = r.sigma_m.or(o.map(|o| [o[0], o[1], o[2]]));
        let ang = r
            .sigma_mdeg
            .or(o.map(|o| [o[3], o[4], o[5]]))
            .or(r.angles_deg.is_none().then_some([1.0; 3]));
        if let (Some(p), Some(a)) = (pos, ang) {
            m.eo_sigmas.insert(id, [p[0], p[1], p[2], a[0], a[1], a[2]]);
        }
        if let Some(ts) = r.time_s {
            m.times.insert(id, ts);
        }
        m.image_at.insert(id, at);
        m.images.push(crate::io::sfm::model::Image {
            id,
            camera_id: 1,
            name: r.name.clone(),
            q_wxyz: [q.w, q.i, q.j, q.k],
            t: [tv.x, tv.y, tv.z],
            points: Vec::new(),
        });
    }
    Ok(m)
}

/// The files of an imported project folder: a folder holding only these (an earlier import)
/// may be replaced.
pub const IMPORT_FILES: [&str; 6] = [
    "project.toml",
    "images.csv",
    "image_points.csv",
    "points.csv",
    "eo_observations.csv",
    "exposures.csv",
];

/// Writes the project folder all at once: project.toml (its header the notes), the
/// tables, and a copy of the exposure table. An earlier import's folder is replaced; one
/// that holds anything else (an adjustment's output folder, a user's files) is refused.
pub fn write(dir: &Path, imported: &Imported, exposures: &Path) -> Result<()> {
    crate::io::atomic::write_dir_atomic(dir, &IMPORT_FILES, |tmp| {
        let mut text: String = imported.notes.iter().map(|n| format!("# {n}\n")).collect();
        text += "# docs/PROJECT.md documents every key; the [adjustment] and [sigmas] are the template's: set them for the mission.\n";
        text += &imported.project.to_toml()?;
        let p = tmp.join("project.toml");
        std::fs::write(&p, text).map_err(|e| Error::io(&p, e))?;
        write_images(&tmp.join("images.csv"), &imported.images)?;
        write_image_points(&tmp.join("image_points.csv"), &imported.image_points)?;
        write_points(&tmp.join("points.csv"), &imported.points)?;
        if !imported.eo.is_empty() {
            write_eo_observations(&tmp.join("eo_observations.csv"), &imported.eo)?;
        }
        let e = tmp.join("exposures.csv");
        std::fs::copy(exposures, &e).map_err(|x| Error::io(exposures, x))?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::{Geodetic, GpsTime, MappingFrame, OmegaPhiKappa};
    use nalgebra::{Matrix3, UnitQuaternion, Vector3};

    /// A COLMAP image posed at `x_map`, `r_cl` (our camera) with its world in `frame`.
    fn posed(
        x_map: Vector3<f64>,
        r_cl: Matrix3<f64>,
        map: &MappingFrame,
        frame: ModelFrame,
    ) -> crate::io::sfm::model::Image {
        let flip = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
        let (c, world_from_cam) = match frame {
            ModelFrame::Map => (x_map, r_cl),
            ModelFrame::Ecef => (
                map.map_to_ecef(&x_map),
                map.map_from_ecef().transpose() * r_cl,
            ),
            ModelFrame::Crs => unreachable!("tested in tests/import.rs"),
        };
        let r_cw = (world_from_cam * flip).transpose();
        let q = UnitQuaternion::from_matrix(&r_cw);
        let t = -r_cw * c;
        crate::io::sfm::model::Image {
            id: 1,
            camera_id: 1,
            name: "a.tif".into(),
            q_wxyz: [q.w, q.i, q.j, q.k],
            t: [t.x, t.y, t.z],
            points: Vec::new(),
        }
    }

    #[test]
    fn poses_in_the_mapping_frame_and_in_ecef_give_the_same_eo() {
        let map = MappingFrame::new(Geodetic::from_deg(45.19, 9.16, 120.0));
        let x = Vector3::new(-1840.05, 368.06, 1200.11);
        let a = OmegaPhiKappa::new(0.0082, -0.04, 0.0475);
        let r = ExposureRecord {
            image_id: "a".into(),
            epoch: GpsTime::EPOCH,
            position: Geodetic::from_deg(45.19, 9.16, 120.0),
            position_map_m: Vector3::zeros(),
            velocity_map_mps: Vector3::zeros(),
            attitude: None,
            gyro_radps: None,
            velocity_source: crate::trajectory::Source::Log,
            rates_source: None,
            nav_rate_radps: Vector3::zeros(),
            nav_from_body_rate: None,
            line: 0,
            camera_offset_ned_m: None,
        };
        for frame in [ModelFrame::Map, ModelFrame::Ecef] {
            let im = posed(x, a.matrix(), &map, frame);
            let world = World::new(frame, &map, None).unwrap();
            let rows = eo_rows(&[(&im, &r)], &world, [1.0; 6]).unwrap();
            let v = rows[0].values;
            assert!(
                (Vector3::new(v[0], v[1], v[2]) - x).norm() < 1e-6,
                "{frame:?}"
            );
            let want = [a.omega_rad, a.phi_rad, a.kappa_rad].map(f64::to_degrees);
            for k in 0..3 {
                assert!(
                    (v[3 + k] - want[k]).abs() < 1e-9,
                    "{frame:?} {k}: {} vs {}",
                    v[3 + k],
                    want[k]
                );
            }
        }
    }
}
