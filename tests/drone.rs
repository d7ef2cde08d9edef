//! The drone / PPK path (issue 40): photos timed by their EXIF tags (fixtures/exif, tagged by
//! ExifTool), Emlid's headerless LLH as the trajectory, through `syncal ingest` as a user
//! runs it.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use syncal::frames::GpsTime;
use syncal::ingest::event::EventTime;
use syncal::io::events::exif::{ExifOptions, SubSec};
use syncal::io::events::{read_exposure_events, EventFormat, EventsInput, TimeScale};

fn fixture(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(p)
}

fn syncal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_syncal"))
        .args(args)
        .output()
        .unwrap()
}

fn exif_input(offset_s: Option<i64>, subsec: SubSec, scale: Option<TimeScale>) -> EventsInput {
    EventsInput::File {
        format: EventFormat::Auto,
        scale,
        exif: ExifOptions {
            utc_offset_s: offset_s,
            subsec,
            ..Default::default()
        },
    }
}

fn utc(iso: &str) -> GpsTime {
    GpsTime::parse_utc_iso(iso).unwrap()
}

#[test]
fn exif_times_read_subsec_as_a_decimal_fraction_in_natural_name_order() {
    let (events, notes) = read_exposure_events(
        &fixture("exif"),
        &exif_input(Some(3 * 3600), SubSec::Fraction, None),
    )
    .unwrap();
    let got: Vec<(&str, EventTime)> = events.iter().map(|e| (e.id.as_str(), e.time)).collect();
    // fixtures/exif/README.md: local times at +03:00 (IMG_11 and IMG_12 carry no zone: the
    // given one), SubSec "050" = 0.050 s, "5" = 0.5 s, "130" = 0.130 s, "000005" = 5 µs.
    assert_eq!(
        got,
        vec![
            ("IMG_9.JPG", EventTime::Gps(utc("2024-05-01T12:00:00.050Z"))),
            (
                "IMG_10.JPG",
                EventTime::Gps(utc("2024-05-01T12:00:02.500Z"))
            ),
            (
                "IMG_11.JPG",
                EventTime::Gps(utc("2024-05-01T12:00:04.130Z"))
            ),
            (
                "IMG_12.TIF",
                EventTime::Gps(utc("2024-05-01T12:00:06.000005Z"))
            ),
        ]
    );
    let all = notes.join("\n");
    assert!(
        all.contains("SubSec") && all.contains("decimal fraction"),
        "{all}"
    );
    assert!(
        all.contains("no_exif.JPG"),
        "the image without EXIF is listed: {all}"
    );
    assert!(
        all.contains("2 images without OffsetTimeOriginal take --camera-utc-offset +03:00"),
        "{all}"
    );
    // UTC → GPS through the leap-second table: 18 s in 2024.
    let t = |k: usize| match events[k].time {
        EventTime::Gps(t) => t,
        _ => unreachable!(),
    };
    assert_eq!(
        t(0).seconds_since(GpsTime::from_week_sow(2312, 302_418.05).unwrap()),
        0.0
    );
    // Milliseconds only when the user says so: "5" is then 5 ms, "000005" 5 ms.
    let (ms, notes) = read_exposure_events(
        &fixture("exif"),
        &exif_input(Some(3 * 3600), SubSec::Milliseconds, None),
    )
    .unwrap();
    assert_eq!(ms[1].time, EventTime::Gps(utc("2024-05-01T12:00:02.005Z")));
    assert_eq!(ms[3].time, EventTime::Gps(utc("2024-05-01T12:00:06.005Z")));
    assert!(notes.join(" ").contains("milliseconds (--subsec-as ms)"));
    // A camera clock on GPS time: 18 s less GPS time for the same reading.
    let (gps, _) = read_exposure_events(
        &fixture("exif"),
        &exif_input(Some(3 * 3600), SubSec::Fraction, Some(TimeScale::Gps)),
    )
    .unwrap();
    match (gps[0].time, events[0].time) {
        (EventTime::Gps(a), EventTime::Gps(b)) => assert_eq!(b.seconds_since(a), 18.0),
        _ => unreachable!(),
    }
}

#[test]
fn an_image_without_a_zone_needs_the_camera_offset_and_is_named() {
    let e = read_exposure_events(&fixture("exif"), &exif_input(None, SubSec::Fraction, None))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("IMG_11.JPG")
            && e.contains("OffsetTimeOriginal")
            && e.contains("--camera-utc-offset"),
        "{e}"
    );
    let d = tempfile::tempdir().unwrap();
    std::fs::copy(fixture("exif/no_exif.JPG"), d.path().join("a.jpg")).unwrap();
    let e = read_exposure_events(d.path(), &exif_input(Some(0), SubSec::Fraction, None))
        .unwrap_err()
        .to_string();
    assert!(e.contains("a.jpg") && e.contains("DateTimeOriginal"), "{e}");
}

/// A headerless Emlid LLH (CRLF, GPST) of a receiver flying east at 10 m/s, one epoch every
/// 0.2 s over `span_s` from `start` (GPST calendar).
fn llh(path: &Path, start_ns_of_day: i64, span_s: f64) {
    let mut text = String::new();
    let n = (span_s / 0.2) as usize;
    for k in 0..=n {
        let ns = start_ns_of_day + k as i64 * 200_000_000;
        let (h, m, s) = (
            ns / 3_600_000_000_000,
            ns / 60_000_000_000 % 60,
            ns % 60_000_000_000,
        );
        // Metres per degree of longitude at 45°: N cos φ π/180, N the prime-vertical radius.
        let (a, e2, phi) = (6_378_137.0, 6.694_379_990_14e-3, 45.0_f64.to_radians());
        let n_m = a / (1.0 - e2 * phi.sin().powi(2)).sqrt();
        let lon = 9.0 + (10.0 * 0.2 * k as f64 / (n_m * phi.cos())).to_degrees();
        text += &format!(
            "2024/05/01 {h:02}:{m:02}:{:06.3}   45.000000000    {lon:.9}   150.0000   1  18   0.0100   0.0100   0.0200   0.0000   0.0000   0.0000   1.00  999.9\r\n",
            s as f64 / 1e9
        );
    }
    std::fs::write(path, text).unwrap();
}

#[test]
fn syncal_ingest_of_an_emlid_llh_and_a_photo_folder_gives_the_exposures_at_their_gps_times() {
    let d = tempfile::tempdir().unwrap();
    let rover = d.path().join("rover.LLH");
    // 11:59:50–12:00:40 GPST covers the photos (12:00:18.05–12:00:24.000005 GPST).
    llh(&rover, (11 * 3600 + 59 * 60 + 50) * 1_000_000_000, 50.0);
    let photos = d.path().join("photos");
    std::fs::create_dir_all(&photos).unwrap();
    for f in std::fs::read_dir(fixture("exif")).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, photos.join(f.file_name().unwrap())).unwrap();
    }
    let out = d.path().join("exposures.csv");
    let o = syncal(&[
        "ingest",
        "--trajectory",
        rover.to_str().unwrap(),
        "--events",
        photos.to_str().unwrap(),
        "--camera-utc-offset",
        "+03:00",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert!(said.contains("SubSec"), "{said}");
    let table = syncal::io::project::exposures::read(&out).unwrap();
    let ids: Vec<&str> = table.rows.iter().map(|r| r.image_id.as_str()).collect();
    assert_eq!(ids, ["IMG_9.JPG", "IMG_10.JPG", "IMG_11.JPG", "IMG_12.TIF"]);
    assert!(
        table.notes.iter().any(|n| n.contains("SubSec")),
        "{:?}",
        table.notes
    );
    assert!(
        table.notes.iter().any(|n| n.contains("taken as GPST")),
        "{:?}",
        table.notes
    );
    // IMG_10 at 12:00:02.5 UTC = 12:00:20.5 GPST, 30.5 s after the first epoch: 305 m east.
    let x = |k: usize| table.rows[k].position_map_m.x - table.rows[0].position_map_m.x;
    assert!((x(1) - 10.0 * 2.45).abs() < 0.01, "{}", x(1));
    assert!((x(3) - 10.0 * 5.949995).abs() < 0.01, "{}", x(3));
    // Without the zone the same command is refused, naming the image and the tag.
    let o = syncal(&[
        "ingest",
        "--trajectory",
        rover.to_str().unwrap(),
        "--events",
        photos.to_str().unwrap(),
        "-o",
        d.path().join("x.csv").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("IMG_11.JPG") && e.contains("OffsetTimeOriginal"),
        "{e}"
    );
    assert!(!d.path().join("x.csv").exists());
}
