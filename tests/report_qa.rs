//! `syncal adjust --html`, `syncal report`, `report.json`'s documented schema and
//! `syncal qa`'s checks and exit status, through the binary.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn syncal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_syncal"))
        .args(args)
        .output()
        .unwrap()
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Adjusts the small example project into `dir` with the HTML report.
fn adjust_example(dir: &Path) -> PathBuf {
    let out = dir.join("out");
    let project = root().join("fixtures/example-project/project.toml");
    let o = syncal(&["adjust", s(&project), "-o", s(&out), "--html", "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

#[test]
fn the_html_report_is_well_formed_with_every_section_and_one_svg_per_plot() {
    let d = tempfile::tempdir().unwrap();
    let out = adjust_example(d.path());
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let doc = roxmltree::Document::parse_with_options(
        &html,
        roxmltree::ParsingOptions {
            allow_dtd: true,
            ..Default::default()
        },
    )
    .expect("report.html is well-formed");
    let ids: Vec<&str> = doc
        .descendants()
        .filter(|n| n.has_tag_name("section"))
        .filter_map(|n| n.attribute("id"))
        .collect();
    assert_eq!(
        ids,
        [
            "overview",
            "calibration",
            "quality",
            "trajectory",
            "diagnostics"
        ]
    );
    let svgs: Vec<_> = doc
        .descendants()
        .filter(|n| n.tag_name().name() == "svg")
        .collect();
    // The page says how many plots it has; each is one <svg class="plot"> with a title.
    let stated: usize = html
        .split(" plots.")
        .next()
        .unwrap()
        .rsplit('>')
        .next()
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    assert_eq!(svgs.len(), stated);
    // map, heat map, check-point vectors, ≥ 1 residual histogram, per-image residuals,
    // speed, heading, rate.
    assert!(stated >= 8, "{stated}");
    for svg in &svgs {
        assert_eq!(svg.attribute("class"), Some("plot"));
        assert!(svg.children().any(|c| c.tag_name().name() == "title"));
    }
    let titles: Vec<String> = svgs
        .iter()
        .filter_map(|s| s.children().find(|c| c.tag_name().name() == "title"))
        .filter_map(|t| t.text().map(String::from))
        .collect();
    for want in [
        "Trajectory, exposures by strip",
        "Correlations of the calibration",
        "Check-point differences",
        "Standardized residuals — image coordinates",
        "Speed",
        "Heading",
        "Angular rate",
    ] {
        assert!(
            titles.iter().any(|t| t.starts_with(want)),
            "{want} not in {titles:?}"
        );
    }
    // On the map, the strips' exposures (filled circles) never wear the GCP orange or the
    // check-point black.
    let map = svgs
        .iter()
        .find(|s| {
            s.children().any(|c| {
                c.text()
                    .is_some_and(|t| t.starts_with("Trajectory, exposures"))
            })
        })
        .unwrap();
    let fills: std::collections::BTreeSet<&str> = map
        .descendants()
        .filter(|n| n.tag_name().name() == "circle" && n.attribute("r") == Some("3"))
        .filter_map(|n| n.attribute("fill"))
        .collect();
    assert!(!fills.is_empty());
    assert!(
        !fills.contains("#d55e00") && !fills.contains("#000000"),
        "strip colours {fills:?}"
    );
    // The check-point table lists every check point of points.csv and the RMS of report.json.
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let rms = report["check_points"]["rms_mm"][2].as_f64().unwrap();
    assert!(
        html.contains(&format!("<td>{rms:.1}</td>")),
        "RMS ΔU {rms:.1} not in the table"
    );
    // No network: nothing is fetched.
    assert!(
        !html.contains("http://") || !html.replace("http://www.w3.org", "").contains("http://")
    );
    assert!(!html.contains("https://") && !html.contains("<script"));

    // `syncal report OUTDIR` renders the same page from outcome.json.
    std::fs::remove_file(out.join("report.html")).unwrap();
    let o = syncal(&["report", s(&out), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(out.join("report.html")).unwrap(),
        html
    );
}

/// Field names of docs/REPORT_SCHEMA.md's table (first column, back-quoted, top level).
fn documented_fields() -> Vec<String> {
    let doc = std::fs::read_to_string(root().join("docs/REPORT_SCHEMA.md")).unwrap();
    let mut v = Vec::new();
    for line in doc.lines().filter(|l| l.starts_with("| `")) {
        let first = line.split('|').nth(1).unwrap();
        for part in first.split('`').skip(1).step_by(2) {
            v.push(part.trim_end_matches("[]").to_string());
        }
    }
    v
}

#[test]
fn report_json_has_exactly_the_documented_fields_and_outcome_json_round_trips() {
    let d = tempfile::tempdir().unwrap();
    let out = adjust_example(d.path());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["schema_version"], syncal::report::SCHEMA_VERSION);
    let doc = documented_fields();
    let keys: Vec<&String> = report.as_object().unwrap().keys().collect();
    for k in &keys {
        assert!(
            doc.contains(k),
            "report.json field '{k}' is not documented in docs/REPORT_SCHEMA.md"
        );
    }
    for f in &doc {
        assert!(
            report.get(f).is_some(),
            "documented field '{f}' missing from report.json"
        );
    }
    // Units and types of the fields qa reads.
    assert!(
        report["dt_ms"].is_f64() && report["sigma0"].is_f64() && report["converged"].is_boolean()
    );
    assert_eq!(
        report["check_points"]["rms_mm"].as_array().unwrap().len(),
        3
    );
    let c = &report["calibration_correlation"];
    let n = c["labels"].as_array().unwrap().len();
    assert_eq!(c["matrix"].as_array().unwrap().len(), n);
    for i in 0..n {
        assert!((c["matrix"][i][i].as_f64().unwrap() - 1.0).abs() < 1e-9);
    }
    // outcome.json → Document → JSON is the identity, and its summary is report.json.
    let text = std::fs::read_to_string(out.join("outcome.json")).unwrap();
    let doc = syncal::report::read_document(&out).unwrap();
    let again = serde_json::to_value(&doc).unwrap();
    assert_eq!(
        again,
        serde_json::from_str::<serde_json::Value>(&text).unwrap()
    );
    assert_eq!(syncal::report::summary_json(&doc.outcome).unwrap(), report);
}

fn simulate(dir: &Path, name: &str, preset: &str, extra: &[&str]) -> PathBuf {
    let p = dir.join(name);
    let mut args = vec![
        "simulate",
        "--preset",
        preset,
        "--set",
        "rate_hz=20",
        "-o",
        s(&p),
    ];
    args.extend_from_slice(extra);
    let o = syncal(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    p.join("project.toml")
}

fn with_snooping(project: &Path) {
    let t = std::fs::read_to_string(project).unwrap();
    let t = t.replacen(
        "[snooping]\nenabled = false",
        "[snooping]\nenabled = true",
        1,
    );
    assert!(t.contains("[snooping]\nenabled = true"));
    std::fs::write(project, t).unwrap();
}

#[test]
fn qa_passes_good_blocks_and_fails_a_large_time_offset_or_a_cycle_slip() {
    let d = tempfile::tempdir().unwrap();
    let qa = root().join("fixtures/qa.toml");
    // The example block passes the example thresholds, from the project and from OUTDIR.
    let out = adjust_example(d.path());
    let project = root().join("fixtures/example-project/project.toml");
    for input in [s(&project), s(&out)] {
        let o = syncal(&["qa", input, "--thresholds", s(&qa)]);
        let text = String::from_utf8_lossy(&o.stdout);
        assert_eq!(o.status.code(), Some(0), "{text}");
        // 9 checks + one σ̂0 per observation group (5 groups).
        assert_eq!(text.lines().count(), 14, "{text}");
        assert!(text.lines().all(|l| l.starts_with("PASS ")), "{text}");
    }
    // Δt of 80 ms against a 50 ms limit: exit 1 naming the check.
    let small = [
        "--seed",
        "7",
        "--set",
        "strips=2",
        "--set",
        "images_per_strip=6",
        "--set",
        "cross_images=[]",
        "--set",
        "gcps=6",
        "--set",
        "check_points=4",
    ];
    let mut args = small.to_vec();
    args.extend(["--set", "dt_ms=80"]);
    let late = simulate(d.path(), "late", "pavia", &args);
    let o = syncal(&["qa", s(&late), "--thresholds", s(&qa)]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{text}");
    let fail: Vec<&str> = text.lines().filter(|l| l.starts_with("FAIL")).collect();
    assert_eq!(fail.len(), 1, "{text}");
    assert!(
        fail[0].starts_with("FAIL abs_dt_ms") && fail[0].ends_with("<= 50"),
        "{text}"
    );
    // The JSON form says the same.
    let o = syncal(&["qa", s(&late), "--thresholds", s(&qa), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["pass"], false);
    assert_eq!(o.status.code(), Some(1));

    // A 50 cm cycle slip on half a strip: the INS/GPS position group's σ̂0 rises to
    // ≈ 1.8 (the clean block: ≈ 0.95) and the example thresholds fail it by name.
    let clean = simulate(d.path(), "clean", "pavia", &[]);
    let slip = simulate(d.path(), "slip", "pavia-slip", &[]);
    let o = syncal(&["qa", s(&clean), "--thresholds", s(&qa)]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    let o = syncal(&["qa", s(&slip), "--thresholds", s(&qa)]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{text}");
    let fail: Vec<&str> = text.lines().filter(|l| l.starts_with("FAIL")).collect();
    assert!(
        fail.iter()
            .any(|l| l.starts_with("FAIL sigma0[INS/GPS position]")),
        "{text}"
    );
    // With data snooping on, the slipped control is rejected: more rejections than the
    // clean block's false alarms.
    with_snooping(&clean);
    with_snooping(&slip);
    let rejected = |p: &Path| -> usize {
        let out = p.parent().unwrap().join("out");
        let o = syncal(&["adjust", s(p), "-o", s(&out), "--quiet"]);
        assert!(o.status.success());
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap())
                .unwrap();
        r["rejected"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|x| x["group"] == "INS/GPS position")
            .count()
    };
    let (rc, rs) = (rejected(&clean), rejected(&slip));
    assert!(
        rs > rc,
        "slip {rs} vs clean {rc} rejected INS/GPS positions"
    );
}

#[test]
fn qa_exit_status_2_on_bad_input() {
    let d = tempfile::tempdir().unwrap();
    let qa = root().join("fixtures/qa.toml");
    let o = syncal(&[
        "qa",
        s(&d.path().join("missing.toml")),
        "--thresholds",
        s(&qa),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.toml"));
    // An unknown threshold is refused with its line, not ignored.
    let bad = d.path().join("bad.toml");
    std::fs::write(&bad, "[thresholds]\nmax_sigma0 = 2.0\nmax_dt = 3\n").unwrap();
    let project = root().join("fixtures/example-project/project.toml");
    let o = syncal(&["qa", s(&project), "--thresholds", s(&bad)]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad.toml, line 3") && err.contains("max_dt"),
        "{err}"
    );
    // An empty output folder: no report.json.
    let o = syncal(&["qa", s(d.path()), "--thresholds", s(&qa)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("report.json"));
}

#[test]
fn a_log_without_attitude_or_rates_reports_and_renders_again() {
    // The project's full log with positions only: the trajectory profile has no speed,
    // heading or rates from the log; those are absent (null), not NaN, and `syncal report`
    // reads outcome.json back.
    let d = tempfile::tempdir().unwrap();
    let src = root().join("fixtures/example-project");
    for f in [
        "images.csv",
        "image_points.csv",
        "points.csv",
        "exposures.csv",
    ] {
        std::fs::copy(src.join(f), d.path().join(f)).unwrap();
    }
    let log = std::fs::read_to_string(src.join("trajectory.csv")).unwrap();
    let thin: String = log
        .lines()
        .map(|l| l.split(',').take(4).collect::<Vec<_>>().join(",") + "\n")
        .collect();
    assert!(thin.starts_with("t_gps_s,lat_deg,lon_deg,h_m\n"));
    std::fs::write(d.path().join("trajectory.csv"), thin).unwrap();
    std::fs::copy(src.join("project.toml"), d.path().join("project.toml")).unwrap();
    let out = d.path().join("out");
    let project = d.path().join("project.toml");
    let o = syncal(&["adjust", s(&project), "-o", s(&out), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("outcome.json")).unwrap()).unwrap();
    let t = &doc["trajectory"];
    assert!(t["rate_degps"]
        .as_array()
        .unwrap()
        .iter()
        .all(|v| v.is_null()));
    // Velocities come from the stencil on the log's positions: speeds and courses exist.
    assert!(t["speed_mps"]
        .as_array()
        .unwrap()
        .iter()
        .all(|v| v.is_f64()));
    assert_eq!(t["velocity_source"], "stencil-log");
    let o = syncal(&["report", s(&out), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("report.html").is_file());
}
