//! A block's tables read (images, image points, points, EO observations, the exposure
//! table, the full trajectory log) and cross-checked into a [`BlockData`]: every image has
//! a camera of the project and an exposure row, every measurement an image and a point,
//! every point at least two rays, no id twice. Errors name the file, the line and the
//! field. The full trajectory log, when the project names one, is read once here,
//! validated with the project's limits, and kept for the exact time offset and the report.

use crate::adjust::IterationInfo;
use crate::block::data::{BlockData, EoObserved, FullTrajectory, Measurement};
use crate::block::project::{CameraSection, ControlModel, Project};
use crate::block::tables::{EoObservationRow, ImageCoordinates, ImageRow, PointRow};
use crate::block::{Adjustment, Outcome};
use crate::error::{Error, Location, Result};
use crate::frames::{Geodetic, MappingFrame};
use crate::ingest::table::ExposureRecord;
use crate::io::nav::{read_trajectory, TrajectoryInput};
use crate::io::project::exposures::{self};
use crate::io::project::tables::{self, ResolvedImagePoint};
use crate::trajectory::validate::validate;
use rayon::prelude::*;
use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};
use std::path::{Path, PathBuf};

/// Reads and cross-checks the block's tables.
pub fn load_block(project: &Project) -> Result<BlockData> {
    let f = &project.files;
    let mut notes = Vec::new();
    let (frame, exposures) = load_exposures(project, &mut notes)?;
    let image_rows = tables::read_images(&f.images)?;
    let (images, camera_of, exposures) = match_images(project, image_rows, &exposures)?;
    // Absent tables read as empty ones (an EO-only block has no image measurements).
    let points_path = f
        .points
        .clone()
        .unwrap_or_else(|| PathBuf::from("points.csv (none)"));
    let points = match &f.points {
        Some(p) => tables::read_points(p)?,
        None => Vec::new(),
    };
    let (points, measurements) =
        match_measurements(project, &images, &camera_of, points, &points_path)?;
    let eo_observations = match &f.eo_observations {
        Some(p) => match_eo(p, &images, tables::read_eo_observations(p)?)?,
        None => vec![None; images.len()],
    };
    let trajectory = load_trajectory(project)?;
    let without = exposures.iter().filter(|e| e.attitude.is_none()).count();
    if without > 0 && project.adjustment.control != ControlModel::None {
        notes.push(format!(
            "{without} of {} exposures have no attitude: no INS/GPS attitude observation for them",
            exposures.len()
        ));
    }
    let camera_attitude_seen =
        !measurements.is_empty() || eo_observations.iter().flatten().any(|o| o.attitude);
    if project.adjustment.estimate_boresight && project.adjustment.control != ControlModel::None {
        if without == exposures.len() {
            notes.push("the boresight is not estimated: no exposure observes the attitude".into());
        } else if !camera_attitude_seen {
            notes.push("the boresight is not estimated: nothing but the INS observes the camera's attitude (no image measurements, EO observations without angles)".into());
        }
    }
    Ok(BlockData {
        frame,
        images,
        camera_of,
        exposures,
        points,
        measurements,
        eo_observations,
        trajectory,
        points_path,
        notes,
    })
}

/// The exposure table in the project's mapping frame, with unique ids. A table ingested
/// with another origin is converted (its geodetic positions and ECEF-rotated velocities
/// carry all that is needed), and a note says so.
fn load_exposures(
    project: &Project,
    notes: &mut Vec<String>,
) -> Result<(MappingFrame, Vec<ExposureRecord>)> {
    let f = &project.files;
    let mut table = exposures::read(&f.exposures)?;
    let o = table.frame.origin;
    let po = &project.block;
    let frame = MappingFrame::new(Geodetic::from_deg(
        po.origin_lat_deg,
        po.origin_lon_deg,
        po.origin_h_m,
    ));
    if (o.lat_rad.to_degrees() - po.origin_lat_deg).abs() > 1e-9
        || (o.lon_rad.to_degrees() - po.origin_lon_deg).abs() > 1e-9
        || (o.h_m - po.origin_h_m).abs() > 1e-4
    {
        notes.push(format!(
            "{}: the exposure table's mapping-frame origin ({:.9}°, {:.9}°, {:.3} m) differs from the project's [block] origin; positions and velocities converted to the project's frame",
            f.exposures.display(),
            o.lat_rad.to_degrees(),
            o.lon_rad.to_degrees(),
            o.h_m
        ));
        table.reframe(frame);
    }
    let mut seen: HashMap<&str, usize> = HashMap::default();
    for e in &table.rows {
        if seen.insert(e.image_id.as_str(), e.line).is_some() {
            return Err(Error::input(
                Location::line(&f.exposures, e.line),
                "image_id",
                format!("duplicate image id '{}'", e.image_id),
            ));
        }
    }
    Ok((table.frame, table.rows))
}

/// The images, each one's camera (index into `[[cameras]]`) and its exposure row.
type MatchedImages = (Vec<ImageRow>, Vec<usize>, Vec<ExposureRecord>);

/// Each image with its camera found and its exposure row.
fn match_images(
    project: &Project,
    rows: Vec<ImageRow>,
    exposures: &[ExposureRecord],
) -> Result<MatchedImages> {
    let f = &project.files;
    let by_id: HashMap<&str, usize> = exposures
        .iter()
        .enumerate()
        .map(|(i, e)| (e.image_id.as_str(), i))
        .collect();
    let mut seen = HashSet::default();
    let mut out = Vec::with_capacity(rows.len());
    let mut camera_of = Vec::with_capacity(rows.len());
    for im in &rows {
        let at = || Location::line(&f.images, im.line);
        let camera = project
            .cameras
            .iter()
            .position(|c| c.id == im.camera_id)
            .ok_or_else(|| {
                Error::input(
                    at(),
                    "camera_id",
                    format!(
                        "camera '{}' is not in the project's [[cameras]]",
                        im.camera_id
                    ),
                )
            })?;
        camera_of.push(camera);
        if !seen.insert(im.image_id.as_str()) {
            return Err(Error::input(
                at(),
                "image_id",
                format!("duplicate image id '{}'", im.image_id),
            ));
        }
        let e = by_id.get(im.image_id.as_str()).ok_or_else(|| {
            Error::input(
                at(),
                "image_id",
                format!(
                    "image '{}' has no row in the exposure table {} (no INS/GPS control)",
                    im.image_id,
                    f.exposures.display()
                ),
            )
        })?;
        out.push(exposures[*e].clone());
    }
    Ok((rows, camera_of, out))
}

/// Image coordinates in mm: pixels converted with the camera's pixel size and format
/// (origin at the corner of the top-left pixel, rows down → camera frame x right, y up,
/// origin at the format centre).
fn to_mm(c: ImageCoordinates, cam: &CameraSection) -> (f64, f64) {
    match c {
        ImageCoordinates::Mm { x, y } => (x, y),
        ImageCoordinates::Px { col, row } => (
            col * cam.pixel_mm - 0.5 * cam.format_x_mm,
            0.5 * cam.format_y_mm - row * cam.pixel_mm,
        ),
    }
}

/// Points with unique ids, measurements by index (in mm), and the points measured fewer
/// than twice refused (once) or dropped (never).
fn match_measurements(
    project: &Project,
    images: &[ImageRow],
    camera_of: &[usize],
    points: Vec<PointRow>,
    points_path: &Path,
) -> Result<(Vec<PointRow>, Vec<Measurement>)> {
    let img_by_id: HashMap<&str, usize> = images
        .iter()
        .enumerate()
        .map(|(i, im)| (im.image_id.as_str(), i))
        .collect();
    let mut pt_by_id: HashMap<&str, usize> =
        HashMap::with_capacity_and_hasher(points.len(), Default::default());
    for (k, p) in points.iter().enumerate() {
        if pt_by_id.insert(p.point_id.as_str(), k).is_some() {
            return Err(Error::input(
                Location::line(points_path, p.line),
                "point_id",
                format!("duplicate point id '{}'", p.point_id),
            ));
        }
    }
    let Some(ip_path) = &project.files.image_points else {
        return Ok((Vec::new(), Vec::new()));
    };
    let ips =
        tables::read_image_points_resolved(ip_path, &|id| img_by_id.get(id).copied(), &|id| {
            pt_by_id.get(id).copied()
        })?;
    if let Some(k) = first_repeat(ip_path, &ips, images.len(), points.len())? {
        let m = &ips[k];
        return Err(Error::input(
            Location::line(ip_path, m.line),
            "point_id",
            format!(
                "point '{}' measured twice in image '{}'",
                points[m.point].point_id, images[m.image].image_id
            ),
        ));
    }
    let mut measurements: Vec<Measurement> = ips
        .par_iter()
        .map(|m| {
            let (x_mm, y_mm) = to_mm(m.coordinates, &project.cameras[camera_of[m.image]]);
            Measurement {
                image: m.image,
                point: m.point,
                x_mm,
                y_mm,
                line: m.line,
            }
        })
        .collect();
    // Every point measured at least twice (check points too); a single ray adds nothing.
    let mut rays = vec![0usize; points.len()];
    for m in &measurements {
        rays[m.point] += 1;
    }
    if let Some((p, _)) = points.iter().zip(&rays).find(|(_, r)| **r == 1) {
        return Err(Error::input(
            Location::line(points_path, p.line),
            "point_id",
            format!(
                "point '{}' is measured in one image only: it cannot be intersected",
                p.point_id
            ),
        ));
    }
    // Points never measured are dropped; measurements re-indexed.
    let mut new_index = vec![usize::MAX; points.len()];
    let mut kept = Vec::with_capacity(points.len());
    for (k, p) in points.into_iter().enumerate() {
        if rays[k] >= 2 {
            new_index[k] = kept.len();
            kept.push(p);
        }
    }
    for m in measurements.iter_mut() {
        m.point = new_index[m.point];
    }
    // Point by point, the points by the first image that sees them (stable: ties and a
    // point's rays keep the file's order). That is the order in which the adjustment visits
    // them (the Schur complement takes a point's observations together, the points by
    // their first camera), so the observations' data lies in memory in the order it is
    // read, whatever order the file had: read image by image (COLMAP's images.txt, a
    // photogrammetry export) or shuffled, every observation was fetched from a scattered
    // place (evaluations 3.5 × slower at 10,000 images).
    let mut first_image = vec![usize::MAX; kept.len()];
    for m in &measurements {
        first_image[m.point] = first_image[m.point].min(m.image);
    }
    // Two stable counting sorts (linear; a comparison sort of millions of measurements on
    // looked-up keys took longer than reading them): the points by first image, then the
    // measurements by their point's rank.
    let point_order = counting_order(&first_image, images.len());
    let mut rank = vec![0usize; kept.len()];
    for (r, &k) in point_order.iter().enumerate() {
        rank[k] = r;
    }
    let ranks: Vec<usize> = measurements.iter().map(|m| rank[m.point]).collect();
    if ranks.windows(2).any(|w| w[0] > w[1]) {
        let order = counting_order(&ranks, kept.len());
        measurements = order.iter().map(|&i| measurements[i].clone()).collect();
    }
    Ok((kept, measurements))
}

/// The indices of `keys` in the order of their keys, stable: equal keys keep their order
/// (keys ≥ `n_keys` come last). A counting sort, linear in `keys.len() + n_keys`.
fn counting_order(keys: &[usize], n_keys: usize) -> Vec<usize> {
    let bucket = |k: usize| k.min(n_keys);
    let mut start = vec![0usize; n_keys + 2];
    for &k in keys {
        start[bucket(k) + 1] += 1;
    }
    for i in 0..=n_keys {
        start[i + 1] += start[i];
    }
    let mut order = vec![0usize; keys.len()];
    for (i, &k) in keys.iter().enumerate() {
        let slot = &mut start[bucket(k)];
        order[*slot] = i;
        *slot += 1;
    }
    order
}

/// The first row (in file order) that repeats a point already measured in its image:
/// the rows bucketed by image, in file order within each, and each point stamped with the
/// last image it was seen in — linear in the rows.
/// More than 2³² − 1 rows, images or points is refused (a block of that size could not be
/// held in memory anyway).
fn first_repeat(
    path: &Path,
    ips: &[ResolvedImagePoint],
    images: usize,
    points: usize,
) -> Result<Option<usize>> {
    let too_many = || {
        Error::input_at(
            Location::file(path),
            "more than 4,294,967,295 rows, images or points: too many for one block",
        )
    };
    let n = u32::try_from(ips.len()).map_err(|_| too_many())?;
    u32::try_from(points.max(images)).map_err(|_| too_many())?;
    let mut start = vec![0u32; images + 1];
    for m in ips {
        start[m.image + 1] += 1;
    }
    for i in 0..images {
        start[i + 1] += start[i];
    }
    // (row, point) of each row, bucketed by image: 8 bytes a row, so that the buckets
    // of a large block stay in cache while they are filled.
    let mut next = start.clone();
    let mut by_image = vec![(0u32, 0u32); n as usize];
    for (k, m) in ips.iter().enumerate() {
        let slot = &mut next[m.image];
        by_image[*slot as usize] = (k as u32, m.point as u32);
        *slot += 1;
    }
    let mut seen_in = vec![u32::MAX; points];
    let mut first = None;
    for i in 0..images {
        for &(k, p) in &by_image[start[i] as usize..start[i + 1] as usize] {
            if seen_in[p as usize] == i as u32 {
                first = Some(first.map_or(k as usize, |f: usize| f.min(k as usize)));
            }
            seen_in[p as usize] = i as u32;
        }
    }
    Ok(first)
}

/// EO observations by image (angles and σ's in radians), one per image at most.
fn match_eo(
    path: &Path,
    images: &[ImageRow],
    rows: Vec<EoObservationRow>,
) -> Result<Vec<Option<EoObserved>>> {
    let img_by_id: HashMap<&str, usize> = images
        .iter()
        .enumerate()
        .map(|(i, im)| (im.image_id.as_str(), i))
        .collect();
    let mut out = vec![None; images.len()];
    for r in rows {
        let at = || Location::line(path, r.line);
        let k = *img_by_id.get(r.image_id.as_str()).ok_or_else(|| {
            Error::input(at(), "image_id", format!("unknown image '{}'", r.image_id))
        })?;
        let mut v = r.values;
        let mut sg = r.sigmas;
        for i in 3..6 {
            v[i] = v[i].to_radians();
            sg[i] = (sg[i] * 1e-3).to_radians();
        }
        let o = EoObserved {
            values: v,
            sigmas: sg,
            attitude: r.attitude,
        };
        if out[k].replace(o).is_some() {
            return Err(Error::input(
                at(),
                "image_id",
                format!("duplicate EO of image '{}'", r.image_id),
            ));
        }
    }
    Ok(out)
}

/// Reads the project's full trajectory log (`[files] trajectory`) through the one
/// trajectory entry point — SBET (with `trajectory_gps_week`), MCAP (topics by schema) or
/// CSV with the product's column names — validated with the project's limits.
fn load_trajectory(project: &Project) -> Result<Option<FullTrajectory>> {
    let f = &project.files;
    let Some(path) = f.trajectory.as_ref() else {
        return Ok(None);
    };
    let limits = project.trajectory_limits();
    let mut input = TrajectoryInput {
        gps_week: f.trajectory_gps_week,
        ..Default::default()
    };
    input.mcap.max_gap_s = limits.max_gap_s;
    let mut trajectory = read_trajectory(path, &input)?;
    let validation = validate(&trajectory, &limits)?;
    trajectory.derive_missing();
    Ok(Some(FullTrajectory {
        trajectory,
        validation,
        limits,
    }))
}

/// Reads a project's block ([`load_block`]) and adjusts it ([`crate::block::adjust`]),
/// the time the reading took in the timings; `progress` sees every iteration.
pub fn adjust_project(
    project: &Project,
    progress: &mut dyn FnMut(&IterationInfo),
) -> Result<Adjustment> {
    let clock = std::time::Instant::now();
    let data = load_block(project)?;
    let read_s = clock.elapsed().as_secs_f64();
    let mut adjustment = crate::block::adjust(project, data, progress)?;
    adjustment.timings.read_s = read_s;
    adjustment.timings.total_s += read_s;
    Ok(adjustment)
}

/// Loads a project file and adjusts it; the outcome only.
pub fn adjust_file(path: &Path, progress: &mut dyn FnMut(&IterationInfo)) -> Result<Outcome> {
    let project = Project::load(path)?;
    adjust_project(&project, progress).map(|a| a.outcome)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_counting_order_is_a_stable_sort_by_key() {
        let keys = [3, 1, 3, 0, 1, 9, 2, 0, 7];
        let mut want: Vec<usize> = (0..keys.len()).collect();
        // Keys beyond the range come last, in their order.
        want.sort_by_key(|&i| keys[i].min(4));
        assert_eq!(counting_order(&keys, 4), want);
        assert_eq!(want[..2], [3, 7]);
        assert_eq!(want[want.len() - 3..], [2, 5, 8]);
        assert!(counting_order(&[], 3).is_empty());
    }

    #[test]
    fn the_first_repeat_is_the_first_row_in_file_order_that_repeats_a_pair() {
        let row = |image, point, line| ResolvedImagePoint {
            image,
            point,
            coordinates: ImageCoordinates::Mm { x: 0.0, y: 0.0 },
            line,
        };
        // Brute force: the smallest k with an earlier row of the same (image, point).
        let brute = |ips: &[ResolvedImagePoint]| {
            (0..ips.len()).find(|&k| {
                ips[..k]
                    .iter()
                    .any(|m| (m.image, m.point) == (ips[k].image, ips[k].point))
            })
        };
        let path = Path::new("image_points.csv");
        let mut state = 12345u64;
        let mut draw = |n: u64| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 33) % n) as usize
        };
        for trial in 0..200 {
            let (images, points) = (1 + draw(6), 1 + draw(9));
            let rows = draw(12);
            let ips: Vec<_> = (0..rows)
                .map(|k| row(draw(images as u64), draw(points as u64), k + 2))
                .collect();
            assert_eq!(
                first_repeat(path, &ips, images, points).unwrap(),
                brute(&ips),
                "trial {trial}: {ips:?}"
            );
        }
        // Point by point, images revisited: (0, 1) again at row 4.
        let ips = [
            row(0, 1, 2),
            row(1, 1, 3),
            row(1, 0, 4),
            row(0, 0, 5),
            row(0, 1, 6),
        ];
        assert_eq!(first_repeat(path, &ips, 2, 2).unwrap(), Some(4));
    }
}
