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

/// A MRK line as DJI writes it (tabs, padded values, suffix tags).
#[allow(clippy::too_many_arguments)]
fn mrk_line(
    idx: u32,
    week: i64,
    tow: f64,
    ned_mm: [i32; 3],
    lat: f64,
    lon: f64,
    h: f64,
    flag: u8,
) -> String {
    format!(
        "{idx}\t{tow:.6}\t[{week}]\t{:>6},N\t{:>6},E\t{:>6},V\t{lat:.8},Lat\t{lon:.8},Lon\t{h:.3},Ellh\t0.010000, 0.010000, 0.020000\t{flag},Q\r\n",
        ned_mm[0], ned_mm[1], ned_mm[2]
    )
}

fn ingest_mrk(
    dir: &Path,
    rover: &Path,
    mrk_text: &str,
    name: &str,
) -> syncal::ingest::table::ExposureTable {
    let mrk = dir.join(format!("{name}_Timestamp.MRK"));
    std::fs::write(&mrk, mrk_text).unwrap();
    let out = dir.join(format!("{name}.csv"));
    let o = syncal(&[
        "ingest",
        "--trajectory",
        rover.to_str().unwrap(),
        "--events",
        mrk.to_str().unwrap(),
        "--origin",
        "45,9,150",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    syncal::io::project::exposures::read(&out).unwrap()
}

#[test]
fn dji_mrk_offsets_move_the_antenna_position_to_the_camera_north_east_and_down() {
    let d = tempfile::tempdir().unwrap();
    let rover = d.path().join("rover.LLH");
    llh(&rover, (11 * 3600 + 59 * 60 + 50) * 1_000_000_000, 50.0);
    // 2024-05-01 12:00:20 GPST is week 2312, 302420 s; the first row is DJI's placeholder of
    // an unset clock (its photo index is not reused).
    let lines = |ned: [i32; 3]| {
        "1\t-259200.000000\t[-522]\t     0,N\t     0,E\t     0,V\t0.00000000,Lat\t0.00000000,Lon\t0.000,Ellh\t0.000000, 0.000000, 0.000000\t0,Q\r\n".to_string()
            + &mrk_line(2, 2312, 302_420.0, ned, 45.0, 9.0003, 149.8, 50)
            + &mrk_line(3, 2312, 302_425.5, ned, 45.0, 9.0010, 149.8, 34)
    };
    let antenna = ingest_mrk(d.path(), &rover, &lines([0, 0, 0]), "zero");
    let camera = ingest_mrk(d.path(), &rover, &lines([100, -50, 200]), "dji");
    let ids: Vec<&str> = camera.rows.iter().map(|r| r.image_id.as_str()).collect();
    assert_eq!(ids, ["DJI_0002.JPG", "DJI_0003.JPG"]);
    for (a, c) in antenna.rows.iter().zip(&camera.rows) {
        let dx = c.position_map_m - a.position_map_m;
        // N +0.1 m, E −0.05 m, V +0.2 m down: in ENU at the origin (−0.05, +0.1, −0.2), to
        // the 5e-5 rad the local level turns over the 300–360 m from the origin (≤ 2e-5 m).
        for (got, want) in [dx.x, dx.y, dx.z].iter().zip([-0.05, 0.1, -0.2]) {
            assert!((got - want).abs() < 2e-5, "{dx:?}");
        }
        assert_eq!(c.camera_offset_ned_m, Some([0.1, -0.05, 0.2]));
        assert_eq!(c.epoch, a.epoch);
    }
    let notes = camera.notes.join("\n");
    assert!(
        notes.contains("placeholder") && notes.contains("photos 1"),
        "{notes}"
    );
    assert!(
        notes.contains("fixed (50) 1") && notes.contains("float (34) 1"),
        "{notes}"
    );
    // The MRK as a low-rate trajectory: DJI's camera positions; --keep-q fix keeps flag 50.
    let mrk = d.path().join("dji_Timestamp.MRK");
    let keep = |q: Vec<u8>| {
        syncal::io::nav::read_trajectory(
            &mrk,
            &syncal::io::nav::TrajectoryInput {
                keep_q: q,
                ..Default::default()
            },
        )
        .unwrap()
    };
    let fixed = keep(vec![1]);
    assert_eq!(fixed.len(), 1);
    assert!(fixed
        .notes
        .iter()
        .any(|n| n.contains("1 photos of other RTK flags dropped")));
    assert_eq!(keep(vec![1, 2]).len(), 2);
    let all = syncal::io::nav::read_trajectory(&mrk, &Default::default()).unwrap();
    assert_eq!(all.len(), 2);
    assert!((all.position[0].lon_rad.to_degrees() - 9.0003).abs() < 1e-12);
}

/// `yyyy/mm/dd hh:mm:ss.sss` of a GPS time on the GPS time scale (RTKLIB's GPST calendar).
fn gpst_calendar(t: GpsTime) -> String {
    let epoch = chrono::NaiveDate::from_ymd_opt(1980, 1, 6)
        .unwrap()
        .and_hms_opt(0, 0, 0)
        .unwrap();
    (epoch + chrono::Duration::nanoseconds(t.ns()))
        .format("%Y/%m/%d %H:%M:%S%.3f")
        .to_string()
}

/// The README's drone walk-through, end to end on a simulated mission written as a DJI PPK
/// user has it: the rover's headerless Emlid LLH at 5 Hz (positions only, no attitude), the
/// drone's Timestamp.MRK (each photo's TOW and its antenna → camera offset, the simulated
/// lever arm rotated by the camera attitude into north/east/down mm, as DJI writes it), and
/// an SfM result (COLMAP text, DJI photo names). `ingest` → `import colmap` → `adjust`
/// recovers the simulated Δt with the project's lever arm left at zero.
#[test]
fn a_dji_ppk_mission_through_ingest_import_and_adjust_recovers_its_camera_delay() {
    let d = tempfile::tempdir().unwrap();
    let p = |n: &str| d.path().join(n).to_str().unwrap().to_string();
    let o = syncal(&[
        "simulate",
        "--set",
        "rate_hz=20",
        "--quiet",
        "-o",
        &p("sim"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p("sim/truth.json")).unwrap()).unwrap();
    let dt_true_ms = truth["dt_ms"].as_f64().unwrap();
    let lever = syncal::block::project::Project::load(Path::new(&p("sim/project.toml")))
        .unwrap()
        .cameras[0]
        .lever_arm_m;
    // The LLH: every 4th record of the 20 Hz log, GPST calendar times.
    let traj = std::fs::read_to_string(p("sim/trajectory.csv")).unwrap();
    let mut llh = String::new();
    for (k, l) in traj.lines().skip(1).enumerate() {
        if k % 4 != 0 {
            continue;
        }
        let f: Vec<&str> = l.split(',').collect();
        let t = GpsTime::parse_gps_seconds(f[0]).unwrap();
        llh += &format!(
            "{}   {}   {}   {}   1  18   0.0100   0.0100   0.0200   0.0000   0.0000   0.0000   1.00  999.9\r\n",
            gpst_calendar(t), f[1], f[2], f[3]
        );
    }
    std::fs::write(p("rover.LLH"), llh).unwrap();
    // The MRK: photo k+1 at its recorded tag; the offset antenna → camera is −R_c^l A^c
    // (eq. 1: antenna = camera + R_c^l A^c) in north, east, down mm.
    let frame =
        syncal::frames::MappingFrame::new(syncal::frames::Geodetic::from_deg(45.19, 9.16, 120.0));
    let mut mrk = String::new();
    for (k, im) in truth["images"].as_array().unwrap().iter().enumerate() {
        let t = GpsTime::parse_gps_seconds(im["t_recorded_gps_s"].as_str().unwrap()).unwrap();
        let opk: Vec<f64> = im["omega_phi_kappa_deg"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap().to_radians())
            .collect();
        let r = syncal::frames::OmegaPhiKappa::new(opk[0], opk[1], opk[2]).matrix();
        let off = -(r * nalgebra::Vector3::new(lever[0], lever[1], lever[2]));
        let ned_mm = [
            (off.y * 1e3).round() as i32,
            (off.x * 1e3).round() as i32,
            (-off.z * 1e3).round() as i32,
        ];
        let x: Vec<f64> = im["x_m"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let g = frame.map_to_geodetic(&nalgebra::Vector3::new(x[0], x[1], x[2]));
        let week = t.week();
        let tow = t.seconds_since(GpsTime::from_week_sow(week, 0.0).unwrap());
        mrk += &mrk_line(
            k as u32 + 1,
            week,
            tow,
            ned_mm,
            g.lat_rad.to_degrees(),
            g.lon_rad.to_degrees(),
            g.h_m,
            50,
        );
    }
    std::fs::write(p("flight_Timestamp.MRK"), mrk).unwrap();
    // The SfM result: the native adjustment's poses as COLMAP text, named as DJI names them.
    let o = syncal(&[
        "adjust",
        &p("sim/project.toml"),
        "-o",
        &p("native"),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = syncal(&["export", "colmap", &p("native"), "-o", &p("model")]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let images = std::fs::read_to_string(p("model/images.txt")).unwrap();
    let renamed: String = images
        .lines()
        .map(|l| match l.rsplit_once(" IMG_") {
            Some((a, n)) if !l.starts_with('#') => format!("{a} DJI_{n}.JPG\n"),
            _ => format!("{l}\n"),
        })
        .collect();
    std::fs::write(p("model/images.txt"), renamed).unwrap();
    // The walk-through's three commands.
    for args in [
        vec![
            "ingest",
            "--trajectory",
            &p("rover.LLH"),
            "--events",
            &p("flight_Timestamp.MRK"),
            "--origin",
            "45.19,9.16,120",
            "-o",
            &p("exposures.csv"),
        ],
        vec![
            "import",
            "colmap",
            &p("model"),
            "--exposures",
            &p("exposures.csv"),
            "--pixel-mm",
            "0.012",
            "--model-frame",
            "map",
            "--eo-sigmas",
            "0.05,0.05,0.05,3,3,3",
            "-o",
            &p("project"),
        ],
        vec![
            "adjust",
            &p("project/project.toml"),
            "-o",
            &p("out"),
            "--quiet",
        ],
    ] {
        let o = syncal(&args);
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p("out/report.json")).unwrap()).unwrap();
    let native: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p("native/report.json")).unwrap()).unwrap();
    let (dt, sigma) = (
        report["dt_ms"].as_f64().unwrap(),
        report["sigma_dt_ms"].as_f64().unwrap(),
    );
    let dt_native = native["dt_ms"].as_f64().unwrap();
    println!("drone walk-through: Δt = {dt:.3} ± {sigma:.3} ms (native {dt_native:.3}, truth {dt_true_ms})");
    assert!(sigma > 0.0 && sigma < 1.0, "{sigma}");
    assert!(
        (dt - dt_true_ms).abs() < 4.0 * sigma,
        "{dt} ± {sigma} vs truth {dt_true_ms}"
    );
    assert!((dt - dt_native).abs() < 0.1, "{dt} vs native {dt_native}");
}

#[test]
fn rinex_event_epochs_are_all_read_where_rtklib_keeps_one_per_interval() {
    let (events, notes) =
        read_exposure_events(&fixture("rinex/rover_events.05o"), &EventsInput::default()).unwrap();
    let gpst = |s: &str| {
        let (d, t) = s.split_once(' ').unwrap();
        GpsTime::from_calendar(
            syncal::frames::time::parse_date(d, '/').unwrap(),
            syncal::frames::time::parse_time_of_day_ns(t).unwrap(),
            syncal::frames::time::CalendarScale::Gps,
        )
        .unwrap()
    };
    let want: Vec<EventTime> = [
        "2005/04/02 00:00:41.25",
        "2005/04/02 00:02:13.75",
        "2005/04/02 00:03:44.00",
        "2005/04/02 00:03:52.50",
    ]
    .iter()
    .map(|s| EventTime::Gps(gpst(s)))
    .collect();
    assert_eq!(events.iter().map(|e| e.time).collect::<Vec<_>>(), want);
    assert_eq!(
        events.iter().map(|e| e.id.as_str()).collect::<Vec<_>>(),
        ["1", "2", "3", "4"]
    );
    assert!(notes[0].contains("4 event epochs (flag 5)"), "{notes:?}");
    // RTKLIB's _events.pos of the same file has three of them, at the same times.
    let (rtk, _) =
        read_exposure_events(&fixture("rinex/rtklib_events.pos"), &EventsInput::default()).unwrap();
    assert_eq!(rtk.len(), 3);
    for e in &rtk {
        assert!(want.contains(&e.time), "{:?}", e.time);
    }
}

#[test]
fn a_shot_saved_as_jpeg_and_raw_is_one_exposure() {
    let d = tempfile::tempdir().unwrap();
    for (from, to) in [
        ("IMG_9.JPG", "IMG_9.JPG"),
        ("IMG_9.JPG", "IMG_9.DNG"),
        ("IMG_10.JPG", "IMG_10.JPG"),
    ] {
        std::fs::copy(fixture(&format!("exif/{from}")), d.path().join(to)).unwrap();
    }
    let (events, notes) =
        read_exposure_events(d.path(), &exif_input(None, SubSec::Fraction, None)).unwrap();
    let ids: Vec<&str> = events.iter().map(|e| e.id.as_str()).collect();
    // The JPEG names the shot (what SfM tools see), though the DNG sorts first.
    assert_eq!(ids, ["IMG_9.JPG", "IMG_10.JPG"]);
    assert!(
        notes.iter().any(|n| n.contains("second file of a shot")),
        "{notes:?}"
    );
}
