//! KITTI raw `oxts/` folders as trajectories (docs/FORMATS.md §1.8).
//!
//! A drive's `oxts/` folder holds `timestamps.txt` (one `yyyy-mm-dd hh:mm:ss.fffffffff` per
//! frame) and `data/0000000000.txt`, … (one line of 30 blank-separated values per frame, in
//! the order of the devkit's `dataformat.txt`): lat, lon (deg), alt (m), roll, pitch, yaw
//! (rad), vn, ve, vf, vl, vu (m/s), ax, ay, az, af, al, au (m/s²), wx, wy, wz, wf, wl, wu
//! (rad/s), pos_accuracy, vel_accuracy, navstat, numsats, posmode, velmode, orimode.
//!
//! Conventions (the devkit's words, then ours):
//! - roll "positive = left side up", pitch "positive = front down", yaw "0 = east, positive
//!   = counter clockwise": the vehicle frame is x forward, y left, z up, so heading =
//!   90° − yaw, pitch = −pitch, roll = roll (docs/CONVENTIONS.md: heading clockwise from
//!   north, nose up, right wing down);
//! - velocities north, east, up → NED (vn, ve, −vu); the angular rates wx, wy, wz about the
//!   vehicle's x, y, z → FRD (wx, −wy, −wz), taken as the gyro rates (the OXTS output does
//!   not say whether Earth rotation, 7.3e-5 rad/s, is in them);
//! - alt is the OXTS unit's altitude above mean sea level (116 m at Karlsruhe, where the
//!   ellipsoid is ≈ 48 m below the geoid): the file has no geoid undulation, so the reader
//!   needs one (`--undulation-m`, h = alt + N); `--undulation-m 0` takes alt as ellipsoidal;
//! - the timestamps carry no time zone: they are read as UTC (said in the notes).
//!
//! Frame i's location is line i + 1 of `timestamps.txt`; its values' errors name its file.

use crate::error::{Error, Location, Result};
use crate::frames::{Geodetic, GpsTime, HeadingPitchRoll};
use crate::trajectory::{Columns, SampleLocator, Trajectory};
use nalgebra::Vector3;
use std::path::{Path, PathBuf};

/// The `oxts` folder of a path: the folder itself, or a drive folder holding `oxts/`, when
/// it has `timestamps.txt` and `data/`.
pub fn oxts_folder(path: &Path) -> Option<PathBuf> {
    [path.to_path_buf(), path.join("oxts")]
        .into_iter()
        .find(|d| d.join("timestamps.txt").is_file() && d.join("data").is_dir())
}

/// Parses `yyyy-mm-dd hh:mm:ss[.f…]` (read as UTC) to a GPS epoch.
fn stamp(text: &str) -> Option<GpsTime> {
    use crate::frames::time::{parse_date, parse_time_of_day_ns, CalendarScale};
    let (date, time) = text.trim().split_once(' ')?;
    let ns_of_day = parse_time_of_day_ns(time).filter(|_| time.contains(':'))?;
    GpsTime::from_calendar(
        parse_date(date, '-')?,
        ns_of_day,
        CalendarScale::Utc { offset_s: 0 },
    )
    .ok()
}

/// One frame's values.
fn frame(path: &Path) -> Result<[f64; 30]> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let line = text.lines().next().unwrap_or("");
    let f: Vec<&str> = line.split_whitespace().collect();
    if f.len() != 30 {
        return Err(Error::input_at(
            Location::line(path, 1),
            format!("{} values, a KITTI oxts record has 30", f.len()),
        ));
    }
    const NAMES: [&str; 30] = [
        "lat",
        "lon",
        "alt",
        "roll",
        "pitch",
        "yaw",
        "vn",
        "ve",
        "vf",
        "vl",
        "vu",
        "ax",
        "ay",
        "az",
        "af",
        "al",
        "au",
        "wx",
        "wy",
        "wz",
        "wf",
        "wl",
        "wu",
        "pos_accuracy",
        "vel_accuracy",
        "navstat",
        "numsats",
        "posmode",
        "velmode",
        "orimode",
    ];
    let mut v = [0.0; 30];
    for (k, t) in f.iter().enumerate() {
        v[k] = t
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| {
                Error::input(
                    Location::line(path, 1),
                    NAMES[k],
                    format!("'{t}' is not a number"),
                )
            })?;
    }
    Ok(v)
}

/// Reads a KITTI `oxts` folder (or a drive folder holding one).
pub fn read_trajectory(path: &Path, undulation_m: Option<f64>) -> Result<Trajectory> {
    let dir = oxts_folder(path).ok_or_else(|| {
        Error::input_at(
            Location::file(path),
            "not a KITTI oxts folder (timestamps.txt and data/ expected)",
        )
    })?;
    let stamps_path = dir.join("timestamps.txt");
    let n_m = undulation_m.ok_or_else(|| {
        Error::input_at(
            Location::file(&dir),
            "KITTI oxts altitudes are above mean sea level and the files carry no geoid undulation: give it with --undulation-m N (h = alt + N; ≈ 47.6 m at Karlsruhe, EGM96), or --undulation-m 0 to take the altitudes as ellipsoidal heights",
        )
    })?;
    let text = std::fs::read_to_string(&stamps_path).map_err(|e| Error::io(&stamps_path, e))?;
    let (mut epochs, mut position, mut vel, mut att, mut gyro, mut lines) = (
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
    );
    for (i, l) in text.lines().enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        let t = stamp(l).ok_or_else(|| {
            Error::input(
                Location::line(&stamps_path, i + 1),
                "time",
                format!("'{}' is not yyyy-mm-dd hh:mm:ss.fffffffff", l.trim()),
            )
        })?;
        let frame_path = dir.join("data").join(format!("{:010}.txt", lines.len()));
        let v = frame(&frame_path)?;
        let p = Geodetic::from_deg(v[0], v[1], v[2] + n_m);
        p.check()
            .map_err(|m| Error::input(Location::line(&frame_path, 1), "position", m))?;
        epochs.push(t);
        position.push(p);
        vel.push(Vector3::new(v[6], v[7], -v[10]));
        att.push(HeadingPitchRoll::new(
            crate::frames::rotation::wrap_pi(std::f64::consts::FRAC_PI_2 - v[5]),
            -v[4],
            v[3],
        ));
        gyro.push(Vector3::new(v[17], -v[18], -v[19]));
        lines.push(i + 1);
    }
    if epochs.is_empty() {
        return Err(Error::input_at(
            Location::file(&stamps_path),
            "no timestamps in timestamps.txt",
        ));
    }
    let extra = std::fs::read_dir(dir.join("data"))
        .map(|d| d.filter(|e| e.is_ok()).count())
        .unwrap_or(0);
    let mut notes = vec![format!(
        "KITTI oxts: {} frames; timestamps read as UTC (the dataset states no time zone); h = alt + {n_m} m (--undulation-m); heading = 90° − yaw, pitch = −pitch (front down), roll = roll; rates wx, wy, wz FLU → FRD",
        lines.len()
    )];
    if extra > lines.len() {
        notes.push(format!(
            "warning: data/ holds {extra} files, timestamps.txt {} lines: the frames after the last timestamp are not read",
            lines.len()
        ));
    }
    let columns = Columns {
        epochs,
        position,
        velocity_ned_mps: Some(vel),
        attitude: Some(att),
        gyro_radps: Some(gyro),
    };
    Trajectory::new(stamps_path, SampleLocator::Lines(lines), columns, notes)
}
