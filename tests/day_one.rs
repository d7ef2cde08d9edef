//! What a new user trips on on day one (issue 45), each with a test that fails if it
//! returns: loggers' boot records, exposures on a record beside a gap, the real EuRoC
//! header and partial column maps, `info` on events files, one spelling everywhere, output
//! targets, QA semantics and the polish of the outputs.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use syncal::io::project::exposures;

fn syncal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_syncal"))
        .args(args)
        .output()
        .unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `syncal ingest --trajectory LOG --events EVENTS -o OUT EXTRA…`.
fn ingest(log: &Path, events: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut a = vec![
        "ingest",
        "--trajectory",
        s(log),
        "--events",
        s(events),
        "-o",
        s(out),
    ];
    a.extend_from_slice(extra);
    syncal(&a)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// A PHOTO log at 2 Hz whose first line is the logger's boot record (clock not set, no
/// fix), then a line without a fix, then real lines at `times_s` after 2021-03-22 15:03:38 UTC.
fn photo_log(dir: &Path, times_s: &[f64]) -> PathBuf {
    let t0 = 1_616_425_418.0;
    let mut text = String::from("PHOTO 3.210 0.0000000 0.0000000 0.00 0.0 0.0 0.0 3.2\n");
    text += &format!(
        "PHOTO {:.3} 0.0000000 0.0000000 0.00 0.0 0.0 0.0 5.0\n",
        t0 - 1.0
    );
    for t in times_s {
        text += &format!(
            "PHOTO {:.3} {:.7} 54.3709000 120.00 90.0 1.0 0.5 {:.1}\n",
            t0 + t,
            18.6138 + t * 1e-5,
            1000.0 + t
        );
    }
    let p = dir.join("camera.log");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn a_photo_log_with_a_boot_record_is_read_with_the_skipped_lines_counted() {
    let d = tempfile::tempdir().unwrap();
    let times: Vec<f64> = (0..30).map(|k| k as f64 * 0.5).collect();
    let log = photo_log(d.path(), &times);
    let o = syncal(&["info", s(&log)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("records: 30"), "{out}");
    assert!(
        out.contains("1 line(s) with a time before the GPS epoch"),
        "{out}"
    );
    assert!(
        out.contains("1 line(s) with latitude and longitude 0"),
        "{out}"
    );
    // As events too: 30 events whose ids stay the line numbers (the first real line is 3).
    assert!(out.contains("events: 30 (photo)"), "{out}");
    assert!(out.contains("ids: 3 … 32"), "{out}");

    let table = d.path().join("exposures.csv");
    let o = ingest(&log, &log, &table, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = exposures::read(&table).unwrap();
    assert_eq!(t.rows.len(), 30);
    assert_eq!(t.rows[0].image_id, "3");
    assert!(
        t.notes.iter().any(|n| n.contains("before the GPS epoch")),
        "{:?}",
        t.notes
    );

    // --min-time drops lines before it before their fields are checked: a line with a
    // latitude of 95° before the time given is no error.
    let mut text = std::fs::read_to_string(&log).unwrap();
    text = text.replacen(
        "PHOTO 3.210 0.0000000 0.0000000",
        "PHOTO 1616425410.000 18.6 95.0",
        1,
    );
    std::fs::write(&log, &text).unwrap();
    let o = syncal(&["info", s(&log)]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("line 1"), "{}", stderr(&o));
    let o = syncal(&["info", s(&log), "--min-time", "2021-03-22T15:03:37Z"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("before --min-time"), "{}", stdout(&o));
}

/// 20 lines at 2 Hz, a 10.1 s gap from 9.5 s, 20 lines.
fn gap_times() -> Vec<f64> {
    (0..20)
        .map(|k| k as f64 * 0.5)
        .chain((0..20).map(|k| 19.6 + k as f64 * 0.5))
        .collect()
}

#[test]
fn an_exposure_on_a_record_beside_a_gap_is_the_record() {
    let d = tempfile::tempdir().unwrap();
    // 20 lines, a 10.1 s gap, 20 lines; the events are the log's own lines.
    let log = photo_log(d.path(), &gap_times());
    let table = d.path().join("exposures.csv");
    let o = ingest(&log, &log, &table, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = exposures::read(&table).unwrap();
    assert_eq!(t.rows.len(), 40, "every line is an exposure");
    // The two beside the gap are named, and what is derived across it is flagged.
    let note = t
        .notes
        .iter()
        .find(|n| n.contains("beside a gap"))
        .unwrap_or_else(|| panic!("{:?}", t.notes));
    assert!(
        note.contains("2 exposure(s)") && note.contains("'22'"),
        "{note}"
    );
    assert!(note.contains("velocity and rates"), "{note}");
    // Their positions are the records'.
    let r = t.rows.iter().find(|r| r.image_id == "22").unwrap();
    assert!((r.position.lon_rad.to_degrees() - (18.6138 + 9.5e-5)).abs() < 1e-9);
    // Between the records inside the gap an exposure is still refused.
    let events = d.path().join("events.csv");
    std::fs::write(
        &events,
        "image_id,t_unix_s\nA,1616425418.500\nB,1616425433.000\n",
    )
    .unwrap();
    let o = ingest(&log, &events, &table, &[]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("exposure 'B'"), "{}", stderr(&o));
}

const EUROC_HEADER: &str = "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]";

#[test]
fn the_real_euroc_header_and_a_partial_column_map_are_read() {
    let d = tempfile::tempdir().unwrap();
    let mut text = format!("{EUROC_HEADER}\n");
    for k in 0..50 {
        text += &format!(
            "{},{},-1.786938,0.783338,0.534108,-0.153029,-0.827383,-0.082152,2.0,0.0,0.0,-0.002229,0.020700,0.076350,-0.012492,0.547666,0.069073\n",
            1_403_636_580_838_555_648i64 + k * 5_000_000,
            4.688319 + k as f64 * 0.01
        );
    }
    let gt = d.path().join("data.csv");
    std::fs::write(&gt, text).unwrap();
    let o = syncal(&["info", s(&gt), "--origin", "47.0,8.0,400", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["records"], 50);
    assert_eq!(v["median_interval_s"], 0.005);
    // 2014-06-24 (the EuRoC MH_01 day): the time is Unix nanoseconds.
    assert!(v["first"].as_str().unwrap().contains("2014-06-24T"), "{v}");
    let fields: Vec<&str> = v["fields"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["field"].as_str().unwrap())
        .collect();
    assert_eq!(fields, ["position", "velocity", "attitude"]);
    // A partial map overrides only the time: positions, velocities and attitude are still
    // found by their names.
    let o = syncal(&[
        "info",
        s(&gt),
        "--origin",
        "47.0,8.0,400",
        "--json",
        "--columns",
        "time=timestamp:unix_ns",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let w: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(w["fields"], v["fields"]);
    // Mapping the time as seconds puts the log 1e9 times later: the map wins.
    let o = syncal(&[
        "info",
        s(&gt),
        "--origin",
        "47.0,8.0,400",
        "--columns",
        "time=timestamp:unix_s",
    ]);
    assert!(!o.status.success(), "{}", stdout(&o));
}

#[test]
fn info_summarises_events_files() {
    let d = tempfile::tempdir().unwrap();
    let ins = d.path().join("InsSynchro.txt");
    std::fs::write(
        &ins,
        "2021/03/22\t15:03:38.1234\t7\n2021/03/22\t15:03:40.1234\t8\n2021/03/22\t15:03:42.1234\t9\n",
    )
    .unwrap();
    let o = syncal(&["info", s(&ins)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("events: 3 (inssynchro)"), "{out}");
    assert!(out.contains("ids: 7 … 9"), "{out}");
    assert!(
        out.contains("2021-03-22T15:03:38.123Z") && out.contains("(4.000 s)"),
        "{out}"
    );

    let o = syncal(&["info", s(&ins), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["events"]["count"], 3);
    assert_eq!(v["events"]["median_interval_s"], 2.0);

    // A folder of images timed by EXIF.
    let exif = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/exif");
    let o = syncal(&["info", s(&exif), "--camera-utc-offset", "+03:00"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("events: 4 (image folder)"),
        "{}",
        stdout(&o)
    );

    // DJI MRK: both a low-rate trajectory and events.
    let mrk =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/dji/propeller_sample_Timestamp.MRK");
    let o = syncal(&["info", s(&mrk)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("format: mrk") && stdout(&o).contains("events: 1 (mrk)"));

    // A plain trigger log needs its scale: the events error, not a trajectory's.
    let times = d.path().join("times.txt");
    std::fs::write(&times, "100.5\n101.5\n").unwrap();
    let o = syncal(&["info", s(&times)]);
    assert!(stderr(&o).contains("--events-time-scale"), "{}", stderr(&o));
    let o = syncal(&["info", s(&times), "--events-time-scale", "gps_sow"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("events: 2 (times)"), "{}", stdout(&o));
}

#[test]
fn every_option_takes_both_spellings_and_the_column_help_lists_fields_and_units() {
    let d = tempfile::tempdir().unwrap();
    let times = d.path().join("times.txt");
    std::fs::write(&times, "1300000000000000000\n1300000001000000000\n").unwrap();
    for scale in ["unix-ns", "unix_ns"] {
        let o = syncal(&["info", s(&times), "--events-time-scale", scale]);
        assert!(o.status.success(), "{scale}: {}", stderr(&o));
        assert!(stdout(&o).contains("events: 2"), "{}", stdout(&o));
    }
    for format in ["pospac-eo", "pospac_eo"] {
        let o = syncal(&["info", s(&times), "--events-format", format]);
        // Accepted by the parser (then refused by the reader: this is no POSPac file).
        assert!(
            !stderr(&o).contains("invalid value"),
            "{format}: {}",
            stderr(&o)
        );
    }
    let help = stdout(&syncal(&["ingest", "--help"]));
    for f in syncal::io::nav::columns::Field::ALL {
        assert!(
            help.contains(f.key()),
            "--columns help lacks field '{}'",
            f.key()
        );
    }
    for unit in [
        "gps_s", "gps_sow", "utc_iso", "unix_s", "unix_ns", "deg", "rad", "mps", "radps", "degps",
    ] {
        assert!(help.contains(unit), "--columns help lacks unit '{unit}'");
    }
    let gt = d.path().join("t.csv");
    std::fs::write(&gt, "GpsTime,lat_deg,lon_deg,h_m\n1,2,3,4\n").unwrap();
    let o = syncal(&["info", s(&gt), "--columns", "time=GpsTime:seconds"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("unknown unit 'seconds' for field 'time'")
            && stderr(&o).contains("gps_s, gps_sow, utc_iso, unix_s, unix_ns"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn times_read_one_way_for_people_and_exactly_in_json() {
    let d = tempfile::tempdir().unwrap();
    let log = photo_log(d.path(), &gap_times());
    let table = d.path().join("exposures.csv");
    let o = ingest(&log, &log, &table, &[]);
    let out = stdout(&o);
    // The gap from 9.5 s after the first record: GPS week, SOW and ISO UTC.
    assert!(
        out.contains("10.100 s long, from week 2150 SOW 140645.500 (2021-03-22T15:03:47.500Z)"),
        "{out}"
    );
    assert!(!out.contains("after the first record"), "{out}");
    let o = ingest(&log, &log, &table, &["--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let gap = &v["gaps"][0];
    assert_eq!(gap["start_s"].to_string(), "9.5");
    assert_eq!(gap["length_s"].to_string(), "10.1");
    assert_eq!(gap["start_gps_s"], "1300460645.500000000");
    // A refusal inside the gap names the gap's start the same way.
    let events = d.path().join("events.csv");
    std::fs::write(&events, "image_id,t_unix_s\nB,1616425433.000\n").unwrap();
    let o = ingest(&log, &events, &table, &[]);
    assert!(
        stderr(&o).contains("gap from week 2150 SOW 140645.500 (2021-03-22T15:03:47.500Z)"),
        "{}",
        stderr(&o)
    );
}

#[cfg(unix)]
#[test]
fn outputs_go_to_regular_files_through_links_or_to_stdout_and_nowhere_else() {
    let d = tempfile::tempdir().unwrap();
    let times: Vec<f64> = (0..30).map(|k| k as f64 * 0.5).collect();
    let log = photo_log(d.path(), &times);
    // A FIFO (a device is refused the same way) is never replaced.
    let fifo = d.path().join("fifo");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let o = ingest(&log, &log, &fifo, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("is a FIFO, not a regular file"),
        "{}",
        stderr(&o)
    );
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::symlink_metadata(&fifo)
        .unwrap()
        .file_type()
        .is_fifo());
    // A link to a regular file: the file is written, the link stays.
    let real = d.path().join("real.csv");
    std::fs::write(&real, "old").unwrap();
    let link = d.path().join("link.csv");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    let o = ingest(&log, &log, &link, &["--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(exposures::read(&real).unwrap().rows.len(), 30);
    // A link to a folder is refused.
    let dlink = d.path().join("dlink.csv");
    std::os::unix::fs::symlink(d.path(), &dlink).unwrap();
    let o = ingest(&log, &log, &dlink, &[]);
    assert!(
        stderr(&o).contains("a symbolic link to a folder"),
        "{}",
        stderr(&o)
    );
    // `-`: the table on stdout, the summary on stderr, no file named '-'.
    let o = Command::new(env!("CARGO_BIN_EXE_syncal"))
        .current_dir(d.path())
        .args([
            "ingest",
            "--trajectory",
            s(&log),
            "--events",
            s(&log),
            "-o",
            "-",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).starts_with("# syncal exposure table v1"));
    assert_eq!(
        stdout(&o).lines().filter(|l| l.starts_with("3,")).count(),
        1
    );
    assert!(stderr(&o).contains("30 matched"), "{}", stderr(&o));
    assert!(!d.path().join("-").exists());
    // --dry-run: everything checked, nothing written, no -o needed.
    let o = syncal(&[
        "ingest",
        "--trajectory",
        s(&log),
        "--events",
        s(&log),
        "--dry-run",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("dry run: nothing written"),
        "{}",
        stdout(&o)
    );
    let bad = d.path().join("bad.csv");
    std::fs::write(
        &bad,
        "image_id,t_unix_s\nA,1616425418.25\nA,1616425419.25\n",
    )
    .unwrap();
    let o = syncal(&[
        "ingest",
        "--trajectory",
        s(&log),
        "--events",
        s(&bad),
        "--dry-run",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("duplicate event id 'A'"),
        "{}",
        stderr(&o)
    );
}

fn example_project() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/example-project/project.toml")
}

/// The example project adjusted into `dir/out` (with report.html).
fn adjusted_example(dir: &Path) -> PathBuf {
    let out = dir.join("out");
    let o = syncal(&[
        "adjust",
        s(&example_project()),
        "-o",
        s(&out),
        "--html",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    out
}

#[test]
fn qa_without_thresholds_uses_the_documented_defaults_and_says_na_when_snooping_was_off() {
    let d = tempfile::tempdir().unwrap();
    let out = adjusted_example(d.path());
    // The defaults are printed, are the shipped qa.toml, and are what `init` writes.
    let o = syncal(&["qa", "--print-default-thresholds"]);
    assert!(o.status.success());
    let defaults = stdout(&o);
    let shipped =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/qa.toml"))
            .unwrap();
    assert_eq!(defaults, shipped);
    let init = d.path().join("new");
    let o = syncal(&["init", "-o", s(&init)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(init.join("qa.toml")).unwrap(),
        defaults
    );
    assert!(stdout(&o).contains("syncal import"), "{}", stdout(&o));

    let o = syncal(&["qa", s(&out), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["thresholds_file"], "(defaults)");
    assert_eq!(v["thresholds"]["max_rejected"], 20);
    let check = |id: &str| {
        v["checks"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["id"] == id)
            .unwrap_or_else(|| panic!("{id}: {v}"))
            .clone()
    };
    // The example project has [snooping] enabled = false: nothing was looked for.
    let r = check("rejected_observations");
    assert_eq!(r["status"], "na", "{r}");
    assert!(r["note"]
        .as_str()
        .unwrap()
        .contains("data snooping was off"));
    assert_eq!(check("abs_dt_ms")["unit"], "ms");
    assert_eq!(check("converged")["unit"], "bool");

    // With snooping on, the same check has a count.
    let p = d.path().join("snoop");
    std::fs::create_dir(&p).unwrap();
    for f in std::fs::read_dir(example_project().parent().unwrap()).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, p.join(f.file_name().unwrap())).unwrap();
    }
    let toml = std::fs::read_to_string(p.join("project.toml")).unwrap();
    std::fs::write(
        p.join("project.toml"),
        toml.replace("[snooping]\nenabled = false", "[snooping]\nenabled = true"),
    )
    .unwrap();
    let o = syncal(&["qa", s(&p.join("project.toml")), "--json"]);
    let w: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let r = w["checks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["id"] == "rejected_observations")
        .unwrap()
        .clone();
    assert_ne!(r["status"], "na", "{r}");
    assert!(r["value"].as_f64().is_some(), "{r}");

    // The text: units, counts as integers, booleans as words, one summary line.
    let o = syncal(&["qa", s(&out)]);
    let text = stdout(&o);
    let line = |id: &str| {
        text.lines()
            .find(|l| l.split_whitespace().nth(1) == Some(id))
            .unwrap_or_else(|| panic!("{id}: {text}"))
            .to_string()
    };
    assert!(line("abs_dt_ms").contains(" ms <= 50.000 ms"), "{text}");
    assert!(line("converged").contains("yes == yes"), "{text}");
    assert!(
        line("rejected_observations").contains("n/a <= 20 "),
        "{text}"
    );
    assert!(
        !text.contains("1.0000") && !text.contains("0.0000"),
        "{text}"
    );
    let last = text.lines().last().unwrap();
    assert!(
        last.starts_with("qa: PASS — 14 checks: 12 pass, 0 fail, 2 n/a"),
        "{last}"
    );
}

#[test]
fn outputs_carry_applied_calibration_rounded_to_its_sigma_and_no_debug_prints() {
    let d = tempfile::tempdir().unwrap();
    let out = adjusted_example(d.path());
    // calibration.json: the fixed lever arm as applied, the estimated boresight with σ's.
    let c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("calibration.json")).unwrap())
            .unwrap();
    assert_eq!(c["lever_arm_m"]["estimated"], false);
    assert_eq!(
        c["lever_arm_m"]["value"],
        serde_json::json!([0.1, -0.05, 1.2])
    );
    assert!(c["lever_arm_m"]["sigma"].is_null());
    assert_eq!(c["boresight_mdeg"]["estimated"], true);
    assert_eq!(c["cameras"][0]["id"], "cam1");
    assert_eq!(c["cameras"][0]["boresight_mdeg"], c["boresight_mdeg"]);
    // export: the COLMAP text without Rust debug prints; the boresight to its σ.
    let colmap = d.path().join("colmap");
    let o = syncal(&["export", "colmap", s(&out), "-o", s(&colmap)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let images = std::fs::read_to_string(colmap.join("images.txt")).unwrap();
    let header: String = images.lines().filter(|l| l.starts_with('#')).collect();
    assert!(
        !header.contains("Some(") && !header.contains("None"),
        "{header}"
    );
    let notes = stdout(&o) + &stderr(&o);
    let bore = notes
        .lines()
        .find(|l| l.contains("boresight"))
        .unwrap_or_else(|| panic!("{notes}"));
    assert!(
        bore.contains("lever arm 0.100, -0.050, 1.200 m (fixed)"),
        "{bore}"
    );
    // σ ≈ 1.5 mdeg: one decimal, and the σ beside it.
    let b = &c["boresight_mdeg"];
    let want = format!(
        "boresight {:.1} ± {:.1}",
        b["value"][0].as_f64().unwrap(),
        b["sigma"][0].as_f64().unwrap()
    );
    assert!(bore.contains(&want), "{bore} / {want}");
    assert!(!bore.contains("0.0501"), "{bore}");

    // report.html: no "-0" ticks, no plot count, heat-map values at a readable size.
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(!html.contains(">-0<"), "a -0 tick label");
    assert!(!html.contains(" plots."));
    let heat = html
        .split("<svg")
        .find(|s| s.contains("Correlations of the calibration"))
        .unwrap();
    let sizes: Vec<f64> = heat
        .split("text-anchor=\"middle\" font-size=\"")
        .skip(1)
        .map(|s| s.split('"').next().unwrap().parse().unwrap())
        .collect();
    assert!(
        !sizes.is_empty() && sizes.iter().all(|&px| px >= 10.0),
        "{sizes:?}"
    );
    assert!(!heat.contains(">-0.00<"));
}
