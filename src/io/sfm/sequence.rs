//! An AT/SfM model's images as the sequence [`crate::sync`] pairs with the events: each
//! image's name, time (s after the trajectory's reference epoch) and centre, in sequence
//! order — by time where every image has one, else by natural-sorted name (`IMG_9.jpg`
//! before `IMG_10.jpg`).

use crate::error::{Error, Location, Result};
use crate::frames::time::resolve_seconds_of_week;
use crate::frames::GpsTime;
use crate::ingest::event::ExposureEvent;
use crate::io::sfm::model::Model;
use crate::sync::SyncImage;
use nalgebra::Vector3;
use std::path::Path;

/// The model's images in their sequence order (by time where every image has one, else by
/// natural-sorted name), with their times (s after `t_ref`) and centres; and each one's
/// index in `model.images`. Two images of one name are refused.
pub fn images_of(
    model: &Model,
    centres: &[Option<Vector3<f64>>],
    path: &Path,
    t_ref: GpsTime,
    middle: GpsTime,
) -> Result<(Vec<SyncImage>, Vec<usize>)> {
    let at = |k: usize| {
        model
            .image_at
            .get(&model.images[k].id)
            .cloned()
            .unwrap_or_else(|| Location::file(path))
    };
    let mut seen: std::collections::BTreeMap<&str, usize> = Default::default();
    let mut images = Vec::with_capacity(model.images.len());
    for (k, im) in model.images.iter().enumerate() {
        if let Some(first) = seen.insert(im.name.as_str(), k) {
            return Err(Error::input_at(
                at(k),
                format!(
                    "image '{}' is in the model twice (also at {}): the names must be unique to pair them",
                    im.name,
                    at(first)
                ),
            ));
        }
        let time_s = match model.times.get(&im.id) {
            Some(&t) => {
                let epoch = if t < 604_800.0 {
                    resolve_seconds_of_week(t, middle)
                } else {
                    GpsTime::from_gps_seconds(t)
                }
                .map_err(|e| Error::input(at(k), "time", e.to_string()))?;
                Some(epoch.seconds_since(t_ref))
            }
            None => None,
        };
        images.push(SyncImage {
            name: im.name.clone(),
            time_s,
            centre: centres.get(k).copied().flatten(),
        });
    }
    if images.is_empty() {
        return Err(Error::input_at(
            Location::file(path),
            "the model has no images",
        ));
    }
    if images
        .iter()
        .all(|i| i.time_s.is_none() && i.centre.is_none())
    {
        return Err(Error::input_at(
            Location::file(path),
            format!(
                "the model's images (first '{}') carry neither a time nor a projection centre: nothing to pair them by",
                images[0].name
            ),
        ));
    }
    let mut order: Vec<usize> = (0..images.len()).collect();
    if images.iter().all(|i| i.time_s.is_some()) {
        order.sort_by(|&a, &b| {
            images[a]
                .time_s
                .unwrap_or(0.0)
                .total_cmp(&images[b].time_s.unwrap_or(0.0))
        });
    } else {
        order.sort_by(|&a, &b| crate::io::text::natural_cmp(&images[a].name, &images[b].name));
    }
    let sorted = order.iter().map(|&k| images[k].clone()).collect();
    Ok((sorted, order))
}

/// The keys an image is known by: its name as given, its file name and its stem
/// (`photos/IMG_0001.JPG`, `IMG_0001.JPG`, `IMG_0001`).
pub fn name_keys(name: &str) -> [&str; 3] {
    let file = Path::new(name)
        .file_name()
        .and_then(|f| f.to_str())
        .unwrap_or(name);
    let stem = Path::new(file)
        .file_stem()
        .and_then(|f| f.to_str())
        .unwrap_or(file);
    [name, file, stem]
}

/// Gives the model's images the times of `timed` (a photo folder's EXIF times, a time list:
/// any events file) whose id is the image's name, file name or stem; GPS seconds in
/// `model.times`. A note of how many were timed; an error naming `path` when none was.
pub fn attach_times(
    model: &mut Model,
    timed: &[ExposureEvent],
    path: &Path,
    middle: GpsTime,
) -> Result<String> {
    let mut by_key: std::collections::HashMap<&str, &ExposureEvent> = Default::default();
    for e in timed {
        for k in name_keys(&e.id) {
            by_key.entry(k).or_insert(e);
        }
    }
    let mut n = 0;
    for im in &model.images {
        let Some(e) = name_keys(&im.name).iter().find_map(|k| by_key.get(k)) else {
            continue;
        };
        let epoch = e
            .epoch(middle)
            .map_err(|x| Error::input(Location::line(path, e.line), "time", x.to_string()))?;
        model.times.insert(im.id, epoch.gps_seconds());
        n += 1;
    }
    if n == 0 {
        return Err(Error::input_at(
            Location::file(path),
            format!(
                "no image of the model is named here (the model's first is '{}', this file's first '{}')",
                model.images.first().map_or("-", |i| i.name.as_str()),
                timed.first().map_or("-", |e| e.id.as_str())
            ),
        ));
    }
    Ok(format!(
        "image times from {}: {n} of the model's {} images",
        path.display(),
        model.images.len()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::sfm::model::Image;

    fn model(names: &[&str]) -> Model {
        Model {
            images: names
                .iter()
                .enumerate()
                .map(|(k, n)| Image {
                    id: k as i64,
                    camera_id: 1,
                    name: n.to_string(),
                    q_wxyz: [1.0, 0.0, 0.0, 0.0],
                    t: [0.0; 3],
                    points: Vec::new(),
                })
                .collect(),
            ..Default::default()
        }
    }

    #[test]
    fn orders_by_natural_name_and_refuses_twins_and_bare_images() {
        let t0 = GpsTime::from_gps_seconds(1e9).unwrap();
        let at = Path::new("m.csv");
        let c = |x: f64| Some(Vector3::new(x, 0.0, 0.0));
        let m = model(&["IMG_10.jpg", "IMG_9.jpg", "IMG_100.jpg"]);
        let (imgs, order) = images_of(&m, &[c(1.0), c(2.0), c(3.0)], at, t0, t0).unwrap();
        let names: Vec<&str> = imgs.iter().map(|i| i.name.as_str()).collect();
        assert_eq!(names, ["IMG_9.jpg", "IMG_10.jpg", "IMG_100.jpg"]);
        assert_eq!(order, [1, 0, 2]);
        assert_eq!(imgs[0].centre, c(2.0));
        // Times (s of week) put them in time order, whatever their names.
        let mut m = model(&["b.jpg", "a.jpg"]);
        m.times.insert(0, 1e9 - 5.0);
        m.times.insert(1, 1e9 + 5.0);
        let (imgs, _) = images_of(&m, &[None, None], at, t0, t0).unwrap();
        assert_eq!(imgs[0].name, "b.jpg");
        assert!((imgs[1].time_s.unwrap() - 5.0).abs() < 1e-6);
        let e = images_of(&model(&["a.jpg", "a.jpg"]), &[c(0.0), c(1.0)], at, t0, t0)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("m.csv") && e.contains("'a.jpg'") && e.contains("twice"),
            "{e}"
        );
        let e = images_of(&model(&["a.jpg", "b.jpg"]), &[None, None], at, t0, t0)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("m.csv") && e.contains("neither a time nor"),
            "{e}"
        );
    }
}
