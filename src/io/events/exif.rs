//! A folder of camera images as exposure events, timed by their EXIF tags (docs/FORMATS.md
//! §2.7), read with kamadak-exif (JPEG, TIFF and TIFF-based raw such as DNG, HEIF, PNG,
//! WebP).
//!
//! Each image's time is `DateTimeOriginal` (`YYYY:MM:DD HH:MM:SS`, the camera clock's local
//! time, no zone) + `SubSecTimeOriginal` + the zone of `OffsetTimeOriginal` (`±HH:MM`, or
//! `Z`). The EXIF standard makes SubSec the digits of a decimal fraction: `"050"` is
//! 0.050 s and `"5"` is 0.5 s — leading zeros count, padding spaces do not. That is the
//! reading unless the user says `--subsec-as ms` (a camera known to write milliseconds);
//! it is never guessed from the make, and the notes name it. Where an image carries no
//! offset the caller's `--camera-utc-offset` applies; with neither the folder is refused at
//! the first such image. The clock's scale is UTC (converted through the leap-second table)
//! or GPS. Ids are the file names; images are ordered by natural sort of their names
//! (`IMG_9.JPG` before `IMG_10.JPG`). Images without `DateTimeOriginal` are listed in a
//! note and left out; a folder where none has it is refused.

use crate::error::{Error, Location, Result};
use crate::frames::time::{parse_date, parse_time_of_day_ns, parse_utc_offset_s, CalendarScale};
use crate::frames::GpsTime;
use crate::ingest::event::{EventTime, ExposureEvent};
use exif::{In, Tag};
use std::path::{Path, PathBuf};

/// How `SubSecTimeOriginal` is read.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SubSec {
    /// The EXIF standard: the digits of a decimal fraction of a second.
    #[default]
    Fraction,
    /// Milliseconds as an integer (some cameras; the user must say so).
    Milliseconds,
}

/// The time scale of a camera clock.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ClockScale {
    /// UTC (plus the zone offset): the default for EXIF.
    #[default]
    Utc,
    /// GPS time (plus the zone offset).
    Gps,
}

/// How a folder's EXIF times are read.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ExifOptions {
    /// The camera clock's zone where an image carries no `OffsetTimeOriginal` (s east of
    /// UTC: `+03:00` is 10 800).
    pub utc_offset_s: Option<i64>,
    pub subsec: SubSec,
    pub scale: ClockScale,
}

/// File extensions read as images.
const IMAGE_EXTENSIONS: [&str; 12] = [
    "jpg", "jpeg", "tif", "tiff", "dng", "heic", "heif", "png", "webp", "nef", "arw", "cr2",
];

/// Whether a file name is an image's, by its extension.
pub fn is_image_name(name: &str) -> bool {
    Path::new(name)
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
}

/// The images of a folder (not hidden files), in natural order of their names.
pub fn image_files(dir: &Path) -> Result<Vec<(String, PathBuf)>> {
    let mut v: Vec<(String, PathBuf)> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_file())
        .filter_map(|e| Some((e.file_name().to_str()?.to_string(), e.path())))
        .filter(|(n, _)| !n.starts_with('.') && is_image_name(n))
        .collect();
    v.sort_by(|a, b| crate::io::text::natural_cmp(&a.0, &b.0));
    Ok(v)
}

/// The time tags of one image, as written.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImageTimeTags {
    pub date_time_original: Option<String>,
    pub subsec_time_original: Option<String>,
    pub offset_time_original: Option<String>,
}

/// The first value of an ASCII tag of the primary image, as text (NULs and padding
/// spaces trimmed).
fn ascii(exif: &exif::Exif, tag: Tag) -> Option<String> {
    let f = exif.get_field(tag, In::PRIMARY)?;
    match &f.value {
        exif::Value::Ascii(v) => v
            .first()
            .map(|b| {
                String::from_utf8_lossy(b)
                    .trim_matches(['\0', ' '])
                    .to_string()
            })
            .filter(|s| !s.is_empty()),
        _ => None,
    }
}

/// Reads an image's time tags; None when it has no EXIF at all.
pub fn read_tags(path: &Path) -> Result<Option<ImageTimeTags>> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut r = std::io::BufReader::new(file);
    match exif::Reader::new().read_from_container(&mut r) {
        Ok(exif) => Ok(Some(ImageTimeTags {
            date_time_original: ascii(&exif, Tag::DateTimeOriginal),
            subsec_time_original: ascii(&exif, Tag::SubSecTimeOriginal),
            offset_time_original: ascii(&exif, Tag::OffsetTimeOriginal),
        })),
        Err(exif::Error::NotFound(_)) | Err(exif::Error::BlankValue(_)) => Ok(None),
        Err(exif::Error::Io(e)) => Err(Error::io(path, e)),
        Err(e) => Err(Error::input(
            Location::file(path),
            "EXIF",
            format!("unreadable EXIF: {e}"),
        )),
    }
}

/// SubSec digits as nanoseconds, as `how` reads them.
fn subsec_ns(text: &str, how: SubSec) -> std::result::Result<i64, String> {
    let t = text.trim();
    if t.is_empty() || !t.bytes().all(|b| b.is_ascii_digit()) {
        return Err(format!("'{text}' is not a string of digits"));
    }
    match how {
        SubSec::Fraction => {
            // The digits after the decimal point: "050" = 0.050 s; beyond ns they are cut.
            let digits = &t[..t.len().min(9)];
            let v: i64 = digits.parse().map_err(|_| format!("'{text}'"))?;
            Ok(v * 10_i64.pow(9 - digits.len() as u32))
        }
        SubSec::Milliseconds => {
            let v: i64 = t
                .parse()
                .map_err(|_| format!("'{text}' is not an integer"))?;
            if v >= 1000 {
                return Err(format!("{v} ms is a second or more"));
            }
            Ok(v * 1_000_000)
        }
    }
}

/// A zone offset as EXIF writes it: `±HH:MM` or `Z`.
fn zone_offset_s(text: &str) -> Option<i64> {
    match text.trim() {
        "Z" | "z" => Some(0),
        t => parse_utc_offset_s(t),
    }
}

/// The GPS epoch of one image's tags.
fn image_time(
    tags: &ImageTimeTags,
    dt: &str,
    opts: &ExifOptions,
    loc: &Location,
) -> Result<(GpsTime, bool)> {
    let bad = |field: &str, m: String| Error::input(loc.clone(), field, m);
    let (date, time) = dt.split_once(' ').ok_or_else(|| {
        bad(
            "DateTimeOriginal",
            format!("'{dt}' is not YYYY:MM:DD HH:MM:SS"),
        )
    })?;
    let date = parse_date(date, ':').ok_or_else(|| {
        bad(
            "DateTimeOriginal",
            format!("'{dt}' is not YYYY:MM:DD HH:MM:SS"),
        )
    })?;
    let mut ns = parse_time_of_day_ns(time)
        .filter(|_| time.contains(':'))
        .ok_or_else(|| {
            bad(
                "DateTimeOriginal",
                format!("'{dt}' is not YYYY:MM:DD HH:MM:SS"),
            )
        })?;
    let has_subsec = match &tags.subsec_time_original {
        Some(s) => {
            ns += subsec_ns(s, opts.subsec).map_err(|m| bad("SubSecTimeOriginal", m))?;
            true
        }
        None => false,
    };
    let offset_s = match &tags.offset_time_original {
        Some(o) => zone_offset_s(o).ok_or_else(|| {
            bad(
                "OffsetTimeOriginal",
                format!("'{o}' is not ±HH:MM or Z"),
            )
        })?,
        None => opts.utc_offset_s.ok_or_else(|| {
            bad(
                "OffsetTimeOriginal",
                "the image has no OffsetTimeOriginal: give the camera clock's zone with --camera-utc-offset ±HH:MM (+00:00 for a clock on UTC)".to_string(),
            )
        })?,
    };
    let time = match opts.scale {
        ClockScale::Utc => GpsTime::from_calendar(date, ns, CalendarScale::Utc { offset_s }),
        ClockScale::Gps => GpsTime::from_calendar(date, ns, CalendarScale::Gps)
            .and_then(|t| t.plus_ns(-offset_s * 1_000_000_000)),
    }
    .map_err(|e| bad("DateTimeOriginal", e.to_string()))?;
    Ok((time, has_subsec))
}

/// Whether a folder's images carry EXIF times: its first image (natural order) has
/// `DateTimeOriginal`.
pub fn folder_has_exif_times(dir: &Path) -> bool {
    image_files(dir)
        .ok()
        .and_then(|v| v.into_iter().next())
        .and_then(|(_, p)| read_tags(&p).ok().flatten())
        .is_some_and(|t| t.date_time_original.is_some())
}

/// Reads a folder of images as events: (events, notes).
pub fn read_folder(dir: &Path, opts: &ExifOptions) -> Result<(Vec<ExposureEvent>, Vec<String>)> {
    let images = image_files(dir)?;
    if images.is_empty() {
        return Err(Error::input_at(
            Location::file(dir),
            format!(
                "no images in the folder (files named .{})",
                IMAGE_EXTENSIONS.join(", .")
            ),
        ));
    }
    let mut events = Vec::with_capacity(images.len());
    let mut untimed = Vec::new();
    let (mut with_subsec, mut with_offset) = (0usize, 0usize);
    for (k, (name, path)) in images.iter().enumerate() {
        let loc = Location::file(path);
        let Some(tags) = read_tags(path)? else {
            untimed.push(name.clone());
            continue;
        };
        let Some(dt) = tags.date_time_original.clone() else {
            untimed.push(name.clone());
            continue;
        };
        let (time, subsec) = image_time(&tags, &dt, opts, &loc)?;
        with_subsec += subsec as usize;
        with_offset += tags.offset_time_original.is_some() as usize;
        events.push(ExposureEvent {
            id: name.clone(),
            time: EventTime::Gps(time),
            line: k + 1,
            camera_offset_ned_m: None,
        });
    }
    // A shot saved twice (DJI_0001.JPG + DJI_0001.DNG) is one exposure, named by its JPEG
    // (the file SfM tools see), else by its first name in natural order.
    let twins = merge_twins(&mut events);
    if events.is_empty() {
        return Err(Error::input(
            Location::file(&images[0].1),
            "DateTimeOriginal",
            format!(
                "none of the folder's {} images carries an EXIF DateTimeOriginal",
                images.len()
            ),
        ));
    }
    let n = events.len();
    let mut notes = vec![format!(
        "{n} images of {} timed by EXIF DateTimeOriginal{}",
        dir.display(),
        match opts.scale {
            ClockScale::Utc => " on UTC (through the leap-second table)",
            ClockScale::Gps => " on GPS time",
        }
    )];
    notes.push(if with_subsec == 0 {
        "no image carries SubSecTimeOriginal: times have a resolution of 1 s".to_string()
    } else {
        format!(
            "SubSecTimeOriginal in {with_subsec} of {n} images, read as {}{}",
            match opts.subsec {
                SubSec::Fraction =>
                    "a decimal fraction of a second (the EXIF standard: SubSec \"050\" = 0.050 s)",
                SubSec::Milliseconds => "milliseconds (--subsec-as ms)",
            },
            if with_subsec < n {
                format!("; the other {} have a resolution of 1 s", n - with_subsec)
            } else {
                String::new()
            }
        )
    });
    if with_offset < n {
        notes.push(format!(
            "{} images without OffsetTimeOriginal take --camera-utc-offset {}",
            n - with_offset,
            opts.utc_offset_s.map_or(String::new(), format_offset)
        ));
    }
    if twins > 0 {
        notes.push(format!(
            "{twins} images are a second file of a shot already read (same name stem and time, e.g. .JPG + .DNG): one exposure per shot, named by its JPEG"
        ));
    }
    if !untimed.is_empty() {
        let shown: Vec<&str> = untimed.iter().take(10).map(String::as_str).collect();
        notes.push(format!(
            "warning: {} images without EXIF DateTimeOriginal left out: {}{}",
            untimed.len(),
            shown.join(", "),
            if untimed.len() > 10 { ", …" } else { "" }
        ));
    }
    Ok((events, notes))
}

/// Keeps one event per shot among events whose file names share a stem and whose times are
/// equal, preferring a JPEG; returns how many were dropped.
fn merge_twins(events: &mut Vec<ExposureEvent>) -> usize {
    let stem = |id: &str| {
        Path::new(id)
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or(id)
            .to_string()
    };
    let jpeg = |id: &str| {
        let l = id.to_ascii_lowercase();
        l.ends_with(".jpg") || l.ends_with(".jpeg")
    };
    let time_key = |t: &EventTime| match t {
        EventTime::Gps(t) => t.ns(),
        EventTime::SecondsOfWeek(v) => v.to_bits() as i64,
    };
    let mut keep: std::collections::HashMap<(String, i64), usize> = Default::default();
    for (k, e) in events.iter().enumerate() {
        let key = (stem(&e.id), time_key(&e.time));
        match keep.get(&key) {
            Some(&old) if !jpeg(&events[old].id) && jpeg(&e.id) => {
                keep.insert(key, k);
            }
            Some(_) => {}
            None => {
                keep.insert(key, k);
            }
        }
    }
    let kept: std::collections::HashSet<usize> = keep.into_values().collect();
    let before = events.len();
    let mut k = 0;
    events.retain(|_| {
        k += 1;
        kept.contains(&(k - 1))
    });
    before - events.len()
}

/// `±HH:MM` of an offset in seconds.
fn format_offset(s: i64) -> String {
    let a = s.abs();
    format!(
        "{}{:02}:{:02}",
        if s < 0 { '-' } else { '+' },
        a / 3600,
        a % 3600 / 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subsec_is_a_decimal_fraction_with_its_leading_zeros() {
        assert_eq!(subsec_ns("050", SubSec::Fraction), Ok(50_000_000));
        assert_eq!(subsec_ns("5", SubSec::Fraction), Ok(500_000_000));
        assert_eq!(subsec_ns(" 13 ", SubSec::Fraction), Ok(130_000_000));
        assert_eq!(subsec_ns("000005", SubSec::Fraction), Ok(5_000));
        assert_eq!(subsec_ns("1234567891", SubSec::Fraction), Ok(123_456_789));
        assert_eq!(subsec_ns("50", SubSec::Milliseconds), Ok(50_000_000));
        assert!(subsec_ns("1000", SubSec::Milliseconds).is_err());
        assert!(subsec_ns("-12", SubSec::Fraction).is_err());
        assert!(subsec_ns("", SubSec::Fraction).is_err());
    }

    #[test]
    fn zones_and_their_formatting() {
        assert_eq!(zone_offset_s("+03:00"), Some(10_800));
        assert_eq!(zone_offset_s("-05:30"), Some(-19_800));
        assert_eq!(zone_offset_s("Z"), Some(0));
        assert_eq!(zone_offset_s("3"), None);
        assert_eq!(format_offset(-19_800), "-05:30");
        assert_eq!(format_offset(10_800), "+03:00");
    }

    #[test]
    fn a_local_time_with_its_offset_is_utc_then_gps() {
        let tags = ImageTimeTags {
            date_time_original: Some("2024:05:01 15:00:00".into()),
            subsec_time_original: Some("050".into()),
            offset_time_original: Some("+03:00".into()),
        };
        let loc = Location::file("a.jpg");
        let (t, sub) =
            image_time(&tags, "2024:05:01 15:00:00", &ExifOptions::default(), &loc).unwrap();
        assert!(sub);
        // 12:00:00.050 UTC on 2024-05-01; GPS = UTC + 18 s.
        let want = GpsTime::parse_utc_iso("2024-05-01T12:00:00.050Z").unwrap();
        assert_eq!(t, want);
        // The same clock on GPS time is 18 s earlier in GPS time.
        let gps = ExifOptions {
            scale: ClockScale::Gps,
            ..Default::default()
        };
        let (tg, _) = image_time(&tags, "2024:05:01 15:00:00", &gps, &loc).unwrap();
        assert_eq!(t.seconds_since(tg), 18.0);
        // No offset and none given: refused by the tag's name.
        let none = ImageTimeTags {
            offset_time_original: None,
            ..tags.clone()
        };
        let e = image_time(&none, "2024:05:01 15:00:00", &ExifOptions::default(), &loc)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("a.jpg")
                && e.contains("OffsetTimeOriginal")
                && e.contains("--camera-utc-offset"),
            "{e}"
        );
    }
}
