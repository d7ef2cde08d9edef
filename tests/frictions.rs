//! The small frictions a new user met (issue 18), each with a test that fails if it returns:
//! an exposure table in another mapping frame, PHOTO logs as trajectories, every events
//! format by name, one OS error per message, JSON output ending in a newline.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use syncal::frames::{Geodetic, GpsTime, MappingFrame};
use syncal::io::project::exposures;
use syncal::trajectory::analytic::CoordinatedTurn;

fn syncal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_syncal"))
        .args(args)
        .output()
        .unwrap()
}

fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/example-project")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The example project copied into `dir`.
fn copy_example(dir: &Path) {
    for f in std::fs::read_dir(example()).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, dir.join(f.file_name().unwrap())).unwrap();
    }
}

#[test]
fn an_exposure_table_in_another_mapping_frame_is_converted_with_a_note() {
    let d = tempfile::tempdir().unwrap();
    copy_example(d.path());
    // The same exposures expressed in a frame 3 km away and 40 m lower.
    let path = d.path().join("exposures.csv");
    let mut table = exposures::read(&path).unwrap();
    let o = table.frame.origin;
    let other = MappingFrame::new(Geodetic {
        lat_rad: o.lat_rad + 0.0005,
        lon_rad: o.lon_rad - 0.0004,
        h_m: o.h_m - 40.0,
    });
    let rot = other.map_from_ecef() * table.frame.map_from_ecef().transpose();
    for r in table.rows.iter_mut() {
        r.position_map_m = other.geodetic_to_map(&r.position);
        r.velocity_map_mps = rot * r.velocity_map_mps;
    }
    table.frame = other;
    exposures::write(&path, &table, "test").unwrap();
    let project = d.path().join("project.toml");
    let moved = syncal::io::project::block::adjust_file(&project, &mut |_| {}).unwrap();
    let original =
        syncal::io::project::block::adjust_file(&example().join("project.toml"), &mut |_| {})
            .unwrap();
    let (a, b) = (moved.dt_ms().unwrap(), original.dt_ms().unwrap());
    // Converted through the table's printed lat/lon/h (1e-12°, 1 µm): the same Δt.
    assert!(
        (a - b).abs() < 1e-4 * original.sigma_dt_ms().unwrap(),
        "{a} vs {b}"
    );
    assert!(
        moved
            .notes
            .iter()
            .any(|n| n.contains("converted to the project's frame")),
        "{:?}",
        moved.notes
    );
    let out = d.path().join("out");
    let o = syncal(&["adjust", s(&project), "-o", s(&out), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let txt = std::fs::read_to_string(out.join("report.txt")).unwrap();
    assert!(txt.contains("converted to the project's frame"), "{txt}");
}

/// A PHOTO log of the analytic turn at 2 Hz: positions and attitudes, no velocities.
fn photo_log(dir: &Path) -> PathBuf {
    let turn = CoordinatedTurn::example();
    let t0 = GpsTime::from_week_sow(2200, 200_000.0).unwrap();
    let mut text = String::from("# logger 1.2\nGPS,fix,3D\n");
    for k in 0..40 {
        let t = k as f64 * 0.5;
        let st = turn.state(t);
        let unix_ns = t0.plus_seconds(t).unwrap().to_unix_ns();
        let p = st.position;
        let a = st.attitude;
        text += &format!(
            "PHOTO {}.{:09} {:.9} {:.9} {:.4} {:.6} {:.6} {:.6} {:.1}\n",
            unix_ns / 1_000_000_000,
            unix_ns % 1_000_000_000,
            p.lon_rad.to_degrees(),
            p.lat_rad.to_degrees(),
            p.h_m,
            a.heading_rad.to_degrees(),
            a.pitch_rad.to_degrees(),
            a.roll_rad.to_degrees(),
            1000.0 + t
        );
    }
    let p = dir.join("camera.log");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn a_photo_log_is_a_trajectory_by_itself() {
    let d = tempfile::tempdir().unwrap();
    let log = photo_log(d.path());
    let out = d.path().join("exposures.csv");
    // Detected from the content, no column map: the exposures are the PHOTO lines
    // themselves (the first and last cannot be interpolated beyond the log's span).
    let o = syncal(&[
        "ingest",
        "--trajectory",
        s(&log),
        "--events",
        s(&log),
        "--skip-refused",
        "-o",
        s(&out),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table = exposures::read(&out).unwrap();
    assert!(table.rows.len() >= 38, "{}", table.rows.len());
    assert!(
        table.notes.iter().any(|n| n.contains("PHOTO log")),
        "{:?}",
        table.notes
    );
    let turn = CoordinatedTurn::example();
    let t0 = GpsTime::from_week_sow(2200, 200_000.0).unwrap();
    for r in &table.rows {
        let st = turn.state(r.epoch.seconds_since(t0));
        let a = r.attitude.unwrap();
        // At its own samples the interpolated state is the logged one (printed to 1e-6°).
        assert!((a.heading_rad - st.attitude.heading_rad).abs() < 1e-7);
        assert!((a.roll_rad - st.attitude.roll_rad).abs() < 1e-7);
        assert!((r.position.h_m - st.position.h_m).abs() < 1e-4);
        assert_eq!(r.velocity_source, syncal::trajectory::Source::StencilLog);
        // Event ids are the log's line numbers (the first PHOTO line is line 3).
        assert!(r.image_id.parse::<usize>().unwrap() >= 3);
    }
    // Named explicitly, too.
    let o = syncal(&[
        "ingest",
        "--trajectory",
        s(&log),
        "--format",
        "photo",
        "--events",
        s(&log),
        "--events-format",
        "photo",
        "--skip-refused",
        "-o",
        s(&out),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn every_events_format_is_listed_and_accepted_by_name() {
    let help = String::from_utf8_lossy(&syncal(&["ingest", "--help"]).stdout).to_string();
    for name in syncal::io::events::EventFormat::NAMES.map(|(_, n)| n) {
        assert!(
            help.contains(name),
            "--events-format {name} not in the help:\n{help}"
        );
    }
    let d = tempfile::tempdir().unwrap();
    let sync = d.path().join("sync.txt");
    std::fs::write(
        &sync,
        "# InsSynchro version 3 export\r\n2021/03/22\t15:03:38.8000\t17\r\n",
    )
    .unwrap();
    use syncal::io::events::{read_events, EventFormat};
    for (f, ok) in [
        (EventFormat::InsSynchro, true),
        (EventFormat::Trigger, true),
        (EventFormat::Auto, true),
        (EventFormat::Photo, false),
        (EventFormat::PospacEo, false),
    ] {
        let r = read_events(&sync, f, None);
        assert_eq!(r.is_ok(), ok, "{} on an InsSynchro file: {r:?}", f.name());
    }
    let log = photo_log(d.path());
    let ev = read_events(&log, EventFormat::Photo, None).unwrap();
    assert_eq!(ev.len(), 40);
    assert_eq!(ev[0].id, "3");
}

#[test]
fn an_os_error_is_said_once() {
    let o = syncal(&["report", "/no/such/folder"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.matches("No such file or directory").count(), 1, "{err}");
}

#[test]
fn json_outputs_end_with_a_newline() {
    let d = tempfile::tempdir().unwrap();
    let log = photo_log(d.path());
    let out = d.path().join("exposures.csv");
    let o = syncal(&[
        "ingest",
        "--trajectory",
        s(&log),
        "--events",
        s(&log),
        "--skip-refused",
        "-o",
        s(&out),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        o.stdout.ends_with(b"}\n"),
        "{:?}",
        String::from_utf8_lossy(&o.stdout)
    );
    let mcap = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/mcap/rosbag2/talker.mcap");
    let o = syncal(&["ingest", "--list-topics", s(&mcap), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        o.stdout.ends_with(b"]\n"),
        "{:?}",
        String::from_utf8_lossy(&o.stdout)
    );
    let project = example().join("project.toml");
    let o = syncal(&[
        "adjust",
        s(&project),
        "-o",
        s(&d.path().join("adj")),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(o.stdout.ends_with(b"}\n"));
}
