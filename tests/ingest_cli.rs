//! `syncal ingest` and `syncal demo` end to end, through the binary.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use syncal::frames::rotation::so3_log;
use syncal::frames::GpsTime;
use syncal::io::project::exposures;
use syncal::trajectory::analytic::CoordinatedTurn;

fn syncal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_syncal"))
        .args(args)
        .output()
        .unwrap()
}

fn t_ref() -> GpsTime {
    GpsTime::from_week_sow(2200, 200_000.0).unwrap()
}

/// Writes the analytic turn as a CSV log at `rate_hz` (with or without velocity and gyro columns).
fn write_log(dir: &Path, rate_hz: f64, full: bool) -> PathBuf {
    let turn = CoordinatedTurn::example();
    let mut s = String::from(
        "# analytic coordinated turn\nt_gps_s,lat_deg,lon_deg,h_m,heading_deg,pitch_deg,roll_deg",
    );
    if full {
        s += ",vn_mps,ve_mps,vd_mps,wx_radps,wy_radps,wz_radps";
    }
    s += "\n";
    let n = (30.0 * rate_hz) as usize;
    for i in 0..=n {
        let t = i as f64 / rate_hz;
        let st = turn.state(t);
        let p = st.position;
        let a = st.attitude;
        s += &format!(
            "{},{:.13},{:.13},{:.9},{:.10},{:.10},{:.10}",
            t_ref().plus_seconds(t).unwrap().to_gps_seconds_string(),
            p.lat_rad.to_degrees(),
            p.lon_rad.to_degrees(),
            p.h_m,
            a.heading_rad.to_degrees(),
            a.pitch_rad.to_degrees(),
            a.roll_rad.to_degrees()
        );
        if full {
            let v = st.velocity_ned_mps;
            let w = st.gyro_radps;
            s += &format!(
                ",{:.9},{:.9},{:.9},{:.12e},{:.12e},{:.12e}",
                v[0], v[1], v[2], w[0], w[1], w[2]
            );
        }
        s += "\n";
    }
    let p = dir.join(if full { "full.csv" } else { "tpa.csv" });
    std::fs::write(&p, s).unwrap();
    p
}

const EXPOSURE_TIMES_S: [f64; 8] = [2.0013, 5.5, 9.1234, 12.75, 16.2, 19.9, 23.333, 27.0];

fn write_events(dir: &Path, extra: &str) -> PathBuf {
    let mut s = String::from("image_id,t_gps_s\n");
    for (k, t) in EXPOSURE_TIMES_S.iter().enumerate() {
        s += &format!(
            "IMG_{k:03},{}\n",
            t_ref().plus_seconds(*t).unwrap().to_gps_seconds_string()
        );
    }
    s += extra;
    let p = dir.join("events.csv");
    std::fs::write(&p, s).unwrap();
    p
}

fn origin_arg() -> String {
    let o = CoordinatedTurn::example().frame.origin;
    format!(
        "{},{},{}",
        o.lat_rad.to_degrees(),
        o.lon_rad.to_degrees(),
        o.h_m
    )
}

fn run_ingest(log: &Path, events: &Path, out: &Path, extra: &[&str]) -> Output {
    let origin = origin_arg();
    let mut args = vec![
        "ingest",
        "--trajectory",
        log.to_str().unwrap(),
        "--events",
        events.to_str().unwrap(),
        "--origin",
        &origin,
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    syncal(&args)
}

/// Checks an exposure table against the analytic truth; returns the max errors
/// (position m, velocity m/s, attitude rad, gyro rad/s, Ṙ 1/s).
fn check(out: &Path) -> (f64, f64, f64, f64, f64, String) {
    let turn = CoordinatedTurn::example();
    let table = exposures::read(out).unwrap();
    let (frame, rows) = (table.frame, table.rows);
    assert_eq!(rows.len(), EXPOSURE_TIMES_S.len());
    assert!((frame.origin.lat_rad - turn.frame.origin.lat_rad).abs() < 1e-12);
    let mut e = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (r, t) in rows.iter().zip(EXPOSURE_TIMES_S) {
        assert!(
            (r.epoch.seconds_since(t_ref()) - t).abs() < 1e-9,
            "{} {t}",
            r.epoch.seconds_since(t_ref())
        );
        let s = turn.state(t);
        e.0 = e.0.max((r.position_map_m - s.map_m).norm());
        e.1 = e.1.max((r.velocity_map_mps - s.velocity_map_mps).norm());
        let a = r.attitude.unwrap().nav_from_body();
        e.2 =
            e.2.max(so3_log(&(a.transpose() * s.attitude.nav_from_body())).norm());
        e.3 = e.3.max((r.gyro_radps.unwrap() - s.gyro_radps).norm());
        let h = 1e-4;
        let fd = (turn.state(t + h).attitude.nav_from_body()
            - turn.state(t - h).attitude.nav_from_body())
            / (2.0 * h);
        e.4 = e.4.max((r.nav_from_body_rate.unwrap() - fd).norm());
    }
    (
        e.0,
        e.1,
        e.2,
        e.3,
        e.4,
        rows[0].velocity_source.as_str().to_string(),
    )
}

#[test]
fn full_tpva_log_gives_exposures_matching_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let log = write_log(dir.path(), 100.0, true);
    let ev = write_events(dir.path(), "");
    let out = dir.path().join("exposures.csv");
    let o = run_ingest(&log, &ev, &out, &[]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("3001 records at 100.0 Hz"), "{stdout}");
    assert!(stdout.contains("8 matched, 0 refused"), "{stdout}");
    let (ep, ev_, ea, ew, er, src) = check(&out);
    println!("100 Hz tPVA: position {ep:.2e} m, velocity {ev_:.2e} m/s, attitude {ea:.2e} rad, gyro {ew:.2e} rad/s, Rdot {er:.2e} 1/s");
    // Limited by the printed digits of log and table (1e-13 deg ≈ 1e-8 m, 1e-9 m in h:
    // over a 10 ms step ≈ 1e-6 m/s; the table prints 1e-6 m and 1e-6 m/s).
    assert!(ep < 2e-6, "{ep}");
    assert!(ev_ < 5e-6, "{ev_}");
    assert!(ea < 1e-9, "{ea}");
    // Linear interpolation of the rates: h²/8 · max ω̈ ≈ 1e-8.
    assert!(ew < 2e-8, "{ew}");
    assert!(er < 1e-7, "{er}");
    assert_eq!(src, "log");
}

#[test]
fn tpa_only_log_gets_stencil_velocities_and_rates() {
    let dir = tempfile::tempdir().unwrap();
    let log = write_log(dir.path(), 10.0, false);
    let ev = write_events(dir.path(), "");
    let out = dir.path().join("exposures.csv");
    let o = run_ingest(&log, &ev, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (ep, ev_, ea, ew, er, src) = check(&out);
    println!("10 Hz tPA: position {ep:.2e} m, velocity {ev_:.2e} m/s, attitude {ea:.2e} rad, gyro {ew:.2e} rad/s, Rdot {er:.2e} 1/s");
    assert_eq!(src, "stencil-log");
    assert!(ep < 1e-3, "{ep}");
    assert!(ev_ < 5e-3, "{ev_}");
    assert!(ea < 1e-5, "{ea}");
    assert!(ew < 1e-4, "{ew}");
    assert!(er < 1e-4, "{er}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.contains("# note: velocities derived from the log's positions by three-point stencil")
    );

    // The paper's approach: stencil on the positions at the exposure epochs.
    let out2 = dir.path().join("exposures2.csv");
    let o = run_ingest(&log, &ev, &out2, &["--velocity-from", "exposures"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (_, ev2, _, _, _, src2) = check(&out2);
    assert_eq!(src2, "stencil-exposures");
    // 3.5 s between exposures on a 3°/s turn: the stencil's error is large but bounded.
    println!("stencil on exposures: velocity error {ev2:.3} m/s");
    assert!(ev2 > ev_ && ev2 < 2.0, "{ev2}");
}

#[test]
fn exposure_outside_the_trajectory_is_refused_with_file_line_id_and_time() {
    let dir = tempfile::tempdir().unwrap();
    let log = write_log(dir.path(), 10.0, true);
    let late = t_ref().plus_seconds(31.5).unwrap().to_gps_seconds_string();
    let ev = write_events(dir.path(), &format!("IMG_LATE,{late}\n"));
    let out = dir.path().join("exposures.csv");
    let o = run_ingest(&log, &ev, &out, &[]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("events.csv, line 10: field 'time': exposure 'IMG_LATE'"),
        "{err}"
    );
    assert!(err.contains("after the trajectory ends"), "{err}");
    assert!(!out.exists(), "no output file on failure");
    // --skip-refused lists and omits it.
    let o = run_ingest(&log, &ev, &out, &["--skip-refused"]);
    assert!(o.status.success());
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("8 matched, 1 refused") && stdout.contains("refused 'IMG_LATE' (line 10)"),
        "{stdout}"
    );
    assert_eq!(exposures::read(&out).unwrap().rows.len(), 8);
    // The refusal gives the epoch as GPS week/SOW and ISO UTC, and the trajectory's span.
    assert!(err.contains("week 2200 SOW 200031.500 (20"), "{err}");
    assert!(
        err.contains("the trajectory spans week 2200 SOW 200000.000"),
        "{err}"
    );
}

#[test]
fn a_low_rate_log_is_named_as_such_and_max_gap_s_is_the_cure() {
    let dir = tempfile::tempdir().unwrap();
    // 0.3 Hz: every interval (3.3 s) is above the default gap limit of 1 s.
    let log = write_log(dir.path(), 0.3, true);
    let ev = write_events(dir.path(), "");
    let out = dir.path().join("exposures.csv");
    let o = run_ingest(&log, &ev, &out, &[]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("low-rate log"), "{err}");
    assert!(err.contains("--max-gap-s"), "{err}");
    assert!(!err.contains("--skip-refused"), "{err}");
    assert!(err.contains("median 3.333 s"), "{err}");
    assert!(!out.exists());
    let o = run_ingest(&log, &ev, &out, &["--max-gap-s", "5"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(exposures::read(&out).unwrap().rows.len(), 8);
}

#[test]
fn bad_inputs_exit_2_with_one_message_and_no_panic() {
    let dir = tempfile::tempdir().unwrap();
    let ev = write_events(dir.path(), "");
    let out = dir.path().join("x.csv");
    // Missing trajectory file.
    let o = run_ingest(&dir.path().join("nope.csv"), &ev, &out, &[]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("nope.csv") && !err.contains("panicked"),
        "{err}"
    );
    // SBET without its week.
    let sbet = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/sbet/leeward_sbet.out");
    let o = run_ingest(&sbet, &ev, &out, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--gps-week"));
    // Truncated SBET.
    let cut = dir.path().join("cut.out");
    std::fs::write(&cut, &std::fs::read(&sbet).unwrap()[..1000]).unwrap();
    let o = run_ingest(&cut, &ev, &out, &["--gps-week", "2100"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("cut.out, byte 952: truncated SBET record"),
        "{err}"
    );
    assert!(!out.exists());
}

#[test]
fn demo_runs_on_its_embedded_default() {
    let dir = tempfile::tempdir().unwrap();
    let o = syncal(&["demo", "--dir", dir.path().to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("200 records at 200.0 Hz"), "{stdout}");
    assert!(stdout.contains("5 matched, 0 refused"), "{stdout}");
    let rows = exposures::read(&dir.path().join("exposures.csv"))
        .unwrap()
        .rows;
    assert_eq!(rows.len(), 5);
    // 110 m/s airborne log, exposures 0.2 s apart: ≈ 22 m between them.
    let d = (rows[1].position_map_m - rows[0].position_map_m).norm();
    assert!((d - 22.1).abs() < 0.5, "{d}");
    // The Pavia part: five tests, each with its report; test D recovers Δt = 10 ms.
    assert!(stdout.contains("The paper's Pavia experiment"), "{stdout}");
    // Test E's σΔt beside the paper's 0.2 ms comes with the pointer that explains it.
    assert!(
        stdout.contains("docs/VALIDATION.md, \"Test E\""),
        "{stdout}"
    );
    let d: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("pavia/test_D/report.json")).unwrap(),
    )
    .unwrap();
    let (dt, sd) = (
        d["dt_ms"].as_f64().unwrap(),
        d["sigma_dt_ms"].as_f64().unwrap(),
    );
    assert!((dt - 10.0).abs() < 3.0 * sd && sd < 0.2, "{dt} ± {sd}");
    assert!(dir.path().join("pavia-nonconst/test_E/report.txt").exists());
    // The results table: every row's columns start where the header's do.
    let lines: Vec<&str> = stdout.lines().collect();
    let head = lines
        .iter()
        .position(|l| l.trim_start().starts_with("test") && l.contains("CP RMS (mm)"))
        .expect("table header");
    let cp = |l: &str| {
        let chars: Vec<char> = l.chars().collect();
        chars.iter().position(|&c| c == '(')
    };
    let header_cp = lines[head].chars().collect::<Vec<_>>();
    let want = header_cp
        .windows(2)
        .position(|w| w[0] == 'C' && w[1] == 'P')
        .unwrap();
    // Five tests, each with the paper's row beneath.
    let table: Vec<&str> = lines[head + 1..head + 11].to_vec();
    assert!(table[8].trim_start().starts_with('E'), "{table:?}");
    for l in &table {
        assert_eq!(cp(l), Some(want), "misaligned row: {l:?}\n{}", lines[head]);
    }
}

/// The log of `write_log` with `bad` lines before its first record (after the header) and
/// its time column given as Unix seconds when `unix` is set.
fn with_leading_lines(log: &Path, bad: &[&str], unix: bool) -> PathBuf {
    let text = std::fs::read_to_string(log).unwrap();
    let mut out = String::new();
    for (k, l) in text.lines().enumerate() {
        let l = if unix && k == 1 {
            l.replacen("t_gps_s", "t_unix_s", 1)
        } else if unix && k > 1 {
            let (t, rest) = l.split_once(',').unwrap();
            let t = GpsTime::parse_gps_seconds(t).unwrap();
            format!("{:.6},{rest}", t.to_unix_ns() as f64 * 1e-9)
        } else {
            l.to_string()
        };
        out += &l;
        out += "\n";
        if k == 1 {
            for b in bad {
                out += b;
                out += "\n";
            }
        }
    }
    let p = log.with_file_name(if unix {
        "leading_unix.csv"
    } else {
        "leading.csv"
    });
    std::fs::write(&p, out).unwrap();
    p
}

#[test]
fn records_without_a_fix_or_before_the_gps_epoch_are_refused_and_min_time_drops_them() {
    let dir = tempfile::tempdir().unwrap();
    let log = write_log(dir.path(), 10.0, true);
    let ev = write_events(dir.path(), "");
    let out = dir.path().join("exposures.csv");
    // A logger's lines before its first fix: lat = lon = 0, 5 and 4 s before the log.
    let early = |dt: f64| t_ref().plus_seconds(-dt).unwrap().to_gps_seconds_string();
    let nofix: Vec<String> = [5.0, 4.0]
        .iter()
        .map(|&dt| format!("{},0,0,0,0,0,0,0,0,0,0,0,0", early(dt)))
        .collect();
    let refs: Vec<&str> = nofix.iter().map(|s| s.as_str()).collect();
    let bad = with_leading_lines(&log, &refs, false);
    let o = run_ingest(&bad, &ev, &out, &[]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("leading.csv, line 3: field 'position'"),
        "{err}"
    );
    assert!(
        err.contains("no fix") && err.contains("--min-time"),
        "{err}"
    );
    let min = t_ref().to_gps_seconds_string();
    let o = run_ingest(&bad, &ev, &out, &["--min-time", &min]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (ep, ev_err, ..) = check(&out);
    assert!(ep < 1e-3 && ev_err < 1e-3, "{ep} {ev_err}");
    // WEEK:SOW names the same time.
    let o = run_ingest(&bad, &ev, &out, &["--min-time", "2200:200000"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    // A logger whose clock was not set yet: Unix time 32.8 s, before the GPS epoch.
    let bad = with_leading_lines(&log, &["32.8,0,0,0,0,0,0,0,0,0,0,0,0"], true);
    let o = run_ingest(&bad, &ev, &out, &[]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("line 3: field 'time'"), "{err}");
    assert!(
        err.contains("before the GPS epoch") && err.contains("--min-time"),
        "{err}"
    );
    let iso = t_ref().to_utc().format("%Y-%m-%dT%H:%M:%SZ").to_string();
    let o = run_ingest(&bad, &ev, &out, &["--min-time", &iso]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(exposures::read(&out).unwrap().rows.len(), 8);
    let o = run_ingest(&bad, &ev, &out, &["--min-time", "tomorrow"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--min-time 'tomorrow'"));
}

fn fixture(rel: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(rel)
        .display()
        .to_string()
}

#[test]
fn info_describes_a_log_without_events() {
    // The real SBET: format, records, rate, span in week/SOW and UTC, fields.
    let o = syncal(&[
        "info",
        &fixture("sbet/leeward_sbet.out"),
        "--gps-week",
        "2100",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("format: sbet") && out.contains("records: 200"),
        "{out}"
    );
    assert!(out.contains("rate: 200.000 Hz"), "{out}");
    assert!(
        out.contains("week 2100 SOW 400825.001 (2020-04-09T15:20:07.001Z)"),
        "{out}"
    );
    assert!(
        out.contains("fields: position (log), velocity (log), attitude (log), gyro rates (log)"),
        "{out}"
    );
    // JSON, and gaps against --max-gap-s: a 10 Hz log with 2 s cut out.
    let dir = tempfile::tempdir().unwrap();
    let log = write_log(dir.path(), 10.0, false);
    let text = std::fs::read_to_string(&log).unwrap();
    let cut: String = text
        .lines()
        .enumerate()
        .filter(|(k, _)| !(100..120).contains(k))
        .map(|(_, l)| format!("{l}\n"))
        .collect();
    std::fs::write(&log, cut).unwrap();
    let o = syncal(&["info", log.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["format"], "csv");
    assert_eq!(v["records"], 281);
    assert_eq!(v["gaps"], 1);
    assert!(
        (v["longest_gap_s"].as_f64().unwrap() - 2.1).abs() < 1e-6,
        "{v}"
    );
    assert_eq!(v["fields"][1]["field"], "attitude");
    // A file that is no format we read.
    let junk = dir.path().join("junk.dat");
    std::fs::write(&junk, [0u8, 159, 146, 150, 7, 0, 1, 2, 3]).unwrap();
    let o = syncal(&["info", junk.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("format not recognised") && err.contains("SBET"),
        "{err}"
    );
}

#[test]
fn init_writes_a_project_that_loads_and_tables_the_readers_accept_and_never_overwrites() {
    use syncal::io::project::tables::{
        read_eo_observations, read_image_points, read_images, read_points,
    };
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("project");
    let out = syncal(&["init", "-o", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let p = syncal::block::project::Project::load(&dir.join("project.toml")).unwrap();
    assert_eq!(p.cameras[0].id, "cam1");
    assert_eq!(p.adjustment.control.as_str(), "spatio-temporal-absolute");
    // Every table template has the header its reader wants (and no rows yet).
    assert!(read_images(&dir.join("images.csv")).unwrap().is_empty());
    assert!(read_image_points(&dir.join("image_points.csv"))
        .unwrap()
        .is_empty());
    assert!(read_points(&dir.join("points.csv")).unwrap().is_empty());
    assert!(read_eo_observations(&dir.join("eo_observations.csv"))
        .unwrap()
        .is_empty());
    // A second init into the filled folder is refused and changes nothing.
    std::fs::write(
        dir.join("images.csv"),
        "image_id,camera_id,strip_id,t_recorded_gps_s\nA,cam1,1,100.0\n",
    )
    .unwrap();
    let again = syncal(&["init", "-o", dir.to_str().unwrap()]);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("holds other files"));
    assert_eq!(read_images(&dir.join("images.csv")).unwrap().len(), 1);
}

/// The image ids and GPS times (s since the GPS epoch) of an exposure table.
fn ids_and_times(table: &Path) -> Vec<(String, f64)> {
    let t = syncal::io::project::exposures::read(table).unwrap();
    let e0 = GpsTime::EPOCH;
    t.rows
        .iter()
        .map(|r| (r.image_id.clone(), r.epoch.seconds_since(e0)))
        .collect()
}

#[test]
fn events_carry_the_image_names_their_logs_give() {
    let d = tempfile::tempdir().unwrap();
    let log = write_log(d.path(), 50.0, true);
    let reference = d.path().join("reference.csv");
    let o = run_ingest(&log, &write_events(d.path(), ""), &reference, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let want = ids_and_times(&reference);
    // iXblue: an InsSynchro export (UTC, counters) with images.txt beside it.
    let ix = d.path().join("ixblue");
    std::fs::create_dir_all(&ix).unwrap();
    let mut ins = String::from("# InsSynchro version 3 export\r\n");
    let mut names = String::from("# counter image\n");
    for (k, t) in EXPOSURE_TIMES_S.iter().enumerate() {
        let utc = t_ref().plus_seconds(*t).unwrap().to_utc();
        use chrono::Timelike;
        let sec = utc.second() as f64 + utc.nanosecond() as f64 * 1e-9;
        ins += &format!(
            "{}\t{}{sec:07.4}\t{}\r\n",
            utc.format("%Y/%m/%d"),
            utc.format("%H:%M:"),
            100 + k
        );
        names += &format!("{} IMG_{k:03}.jpg\n", 100 + k);
    }
    std::fs::write(ix.join("events.txt"), ins).unwrap();
    std::fs::write(ix.join("images.txt"), &names).unwrap();
    let out = d.path().join("ixblue.csv");
    let o = run_ingest(&log, &ix.join("events.txt"), &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("8 of 8 events named by their id"));
    let got = ids_and_times(&out);
    for ((gi, gt), (wi, wt)) in got.iter().zip(&want) {
        assert_eq!(gi, &format!("{wi}.jpg"));
        assert!((gt - wt).abs() < 1e-4, "{gi}: {gt} vs {wt}");
    }
    // EuRoC: a folder of images named by their Unix ns.
    let cam = d.path().join("cam0/data");
    std::fs::create_dir_all(&cam).unwrap();
    for t in EXPOSURE_TIMES_S {
        let ns = t_ref().plus_seconds(t).unwrap().to_unix_ns();
        std::fs::write(cam.join(format!("{ns}.png")), b"").unwrap();
    }
    let out = d.path().join("euroc.csv");
    let o = run_ingest(&log, &cam, &out, &["--events-time-scale", "unix-ns"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for (((gi, gt), (_, wt)), t) in ids_and_times(&out).iter().zip(&want).zip(EXPOSURE_TIMES_S) {
        let ns = t_ref().plus_seconds(t).unwrap().to_unix_ns();
        assert_eq!(gi, &format!("{ns}.png"));
        assert!((gt - wt).abs() < 1e-8, "{gi}: {gt} vs {wt}");
    }
    // Without the scale the folder is refused with the cure; a list of names in event order
    // must name every event.
    let o = run_ingest(&log, &cam, &d.path().join("x.csv"), &[]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("--events-time-scale"));
    let list = d.path().join("names.txt");
    std::fs::write(&list, "a.jpg\nb.jpg\n").unwrap();
    let o = run_ingest(
        &log,
        &write_events(d.path(), ""),
        &d.path().join("y.csv"),
        &["--image-names", list.to_str().unwrap()],
    );
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("2 names for 8 events") && e.contains("names.txt"),
        "{e}"
    );
}
