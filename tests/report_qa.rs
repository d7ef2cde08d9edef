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
    // Each figure is one <svg class="plot"> with a title; the page states no count of them
    // (a stray "11 plots." line once opened it).
    let stated = doc
        .descendants()
        .filter(|n| n.tag_name().name() == "figure")
        .count();
    assert_eq!(svgs.len(), stated);
    assert!(!html.contains(" plots."), "no plot count on the page");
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
    // The check-point table gives the RMS beside the predicted RMS, every difference
    // beside its predicted σ.
    let cp = &report["check_points"];
    let (rms, pred) = (
        cp["rms_mm"][2].as_f64().unwrap(),
        cp["predicted_rms_mm"][2].as_f64().unwrap(),
    );
    assert!(
        html.contains(&format!("<td>{rms:.1} ({pred:.1})</td>")),
        "RMS ΔU {rms:.1} ({pred:.1}) not in the table"
    );
    for p in cp["points"].as_array().unwrap() {
        let (d, sg) = (
            p["diff_mm"][0].as_f64().unwrap(),
            p["predicted_sigma_mm"][0].as_f64().unwrap(),
        );
        assert!(html.contains(&format!("<td>{d:.1} ± {sg:.1}</td>")), "{p}");
    }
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

/// The back-quoted names in the first column of the table of a section of
/// docs/REPORT_SCHEMA.md (the section from the heading starting with `heading`, or the
/// first section for "").
fn documented(heading: &str) -> Vec<String> {
    let doc = std::fs::read_to_string(root().join("docs/REPORT_SCHEMA.md")).unwrap();
    let section: Vec<&str> = doc
        .lines()
        .skip_while(|l| !heading.is_empty() && !l.starts_with(heading))
        .skip(1)
        .take_while(|l| !l.starts_with("## "))
        .collect();
    let mut v = Vec::new();
    for line in section.into_iter().filter(|l| l.starts_with("| `")) {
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
    let doc = documented("");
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
        // 9 checks + one σ̂0 per observation group (5 groups), then the summary line; the
        // velocity group's σ̂0 is not testable (Σr ≈ 0) and snooping was off: n/a, not a pass.
        assert_eq!(text.lines().count(), 15, "{text}");
        let na: Vec<&str> = text.lines().filter(|l| l.starts_with("N/A ")).collect();
        assert_eq!(na.len(), 2, "{text}");
        assert!(na[0].contains("sigma0_ins_gps_velocity"), "{text}");
        assert!(na[1].contains("rejected_observations"), "{text}");
        let (checks, summary) = text.trim_end().rsplit_once('\n').unwrap();
        assert!(
            checks
                .lines()
                .all(|l| l.starts_with("PASS ") || l.starts_with("N/A ")),
            "{text}"
        );
        assert!(summary.starts_with("qa: PASS — 14 checks"), "{summary}");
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
        fail[0].starts_with("FAIL abs_dt_ms") && fail[0].contains("ms <= 50.000 ms"),
        "{text}"
    );
    assert!(text.contains("qa: FAIL — "), "{text}");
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
            .any(|l| l.starts_with("FAIL sigma0_ins_gps_position ")),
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

/// A thresholds file with `body` under [thresholds].
fn thresholds(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, format!("[thresholds]\n{body}")).unwrap();
    p
}

#[test]
fn qa_json_is_a_versioned_contract_with_n_a_apart_from_fail() {
    let d = tempfile::tempdir().unwrap();
    let out = adjust_example(d.path());
    let t = thresholds(
        d.path(),
        "t.toml",
        "max_abs_dt_ms = 50.0\nmax_group_sigma0 = 1.5\nmax_cp_rms_u_mm = 250.0\n",
    );
    let o = syncal(&["qa", s(&out), "--thresholds", s(&t), "--json"]);
    assert_eq!(o.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // Every top-level field documented, and no other.
    let doc = documented("## `syncal qa --json`");
    for k in v.as_object().unwrap().keys() {
        assert!(doc.contains(k), "qa field '{k}' is not documented");
    }
    for f in doc.iter().filter(|f| *f != "error") {
        assert!(v.get(f).is_some(), "documented qa field '{f}' missing");
    }
    assert_eq!(v["schema_version"], syncal::report::qa::QA_SCHEMA_VERSION);
    assert_eq!(v["tool_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(v["status"], "pass");
    assert_eq!(v["input_kind"], "output_folder");
    assert_eq!(v["inputs"][0]["role"], "report");
    assert!(v["inputs"][0]["path"]
        .as_str()
        .unwrap()
        .ends_with("report.json"));
    assert_eq!(v["thresholds_file"], s(&t));
    assert_eq!(v["report_schema_version"], syncal::report::SCHEMA_VERSION);
    let checks = v["checks"].as_array().unwrap();
    for c in checks {
        let id = c["id"].as_str().unwrap();
        assert!(
            !id.is_empty()
                && id
                    .chars()
                    .all(|ch| ch.is_ascii_lowercase() || ch.is_ascii_digit() || ch == '_'),
            "{id}"
        );
    }
    // Convergence is checked unless require_converged = false (the default since #39).
    let converged = checks.iter().find(|c| c["id"] == "converged").unwrap();
    assert_eq!(converged["status"], "pass");
    let velocity = checks
        .iter()
        .find(|c| c["id"] == "sigma0_ins_gps_velocity")
        .unwrap();
    assert_eq!(velocity["status"], "na");
    assert!(velocity["value"].is_null());
    assert!(velocity["note"].as_str().unwrap().contains("not testable"));
    assert_eq!(v["counts"]["na"], 1);
    assert_eq!(v["counts"]["fail"], 0);
    assert_eq!(
        v["counts"]["pass"].as_u64().unwrap() as usize,
        checks.len() - 1
    );

    // A pipeline that wants every check answered: n/a fails the run.
    let strict = thresholds(
        d.path(),
        "strict.toml",
        "max_group_sigma0 = 1.5\nna_is_failure = true\nrequire_converged = true\n",
    );
    let o = syncal(&["qa", s(&out), "--thresholds", s(&strict), "--json"]);
    assert_eq!(o.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["status"], "fail");
    assert_eq!(v["counts"]["fail"], 0);
    assert!(v["checks"]
        .as_array()
        .unwrap()
        .iter()
        .any(|c| c["id"] == "converged" && c["status"] == "pass"));

    // From a project: adjusted now, its input files listed by key.
    let project = root().join("fixtures/example-project/project.toml");
    let o = syncal(&["qa", s(&project), "--thresholds", s(&t), "--json"]);
    assert_eq!(o.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["input_kind"], "project");
    let roles: Vec<&str> = v["inputs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["role"].as_str().unwrap())
        .collect();
    assert!(
        roles.contains(&"project") && roles.contains(&"[files] exposures"),
        "{roles:?}"
    );
}

#[test]
fn qa_json_answers_a_failed_run_with_one_error_object() {
    let d = tempfile::tempdir().unwrap();
    let qa = root().join("fixtures/qa.toml");
    let missing = d.path().join("missing.toml");
    let o = syncal(&["qa", s(&missing), "--thresholds", s(&qa), "--json"]);
    assert_eq!(o.status.code(), Some(2));
    let text = String::from_utf8_lossy(&o.stdout);
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["status"], "error");
    assert_eq!(v["pass"], false);
    assert!(
        v["error"].as_str().unwrap().contains("missing.toml"),
        "{text}"
    );
    assert_eq!(
        text.trim().lines().count(),
        1,
        "one object on one line: {text}"
    );
    // A bad thresholds file too.
    let bad = thresholds(d.path(), "bad.toml", "max_dt = 3\n");
    let out = adjust_example(d.path());
    let o = syncal(&["qa", s(&out), "--thresholds", s(&bad), "--json"]);
    assert_eq!(o.status.code(), Some(2));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["error"].as_str().unwrap().contains("max_dt"));
}

/// The example project's small block (2 strips of 6 images) simulated again with `extra`
/// and its project edited by `edit`.
fn small_block(dir: &Path, name: &str, extra: &[&str], edit: &[(&str, &str)]) -> PathBuf {
    let mut args = vec![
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
    args.extend_from_slice(extra);
    let p = simulate(dir, name, "pavia", &args);
    let mut text = std::fs::read_to_string(&p).unwrap();
    for (from, to) in edit {
        assert!(text.contains(from), "{from}");
        text = text.replacen(from, to, 1);
    }
    std::fs::write(&p, text).unwrap();
    p
}

/// Adjusts `project` into `out` with the HTML page; stdout, report.json, report.txt, page.
fn adjust_all(project: &Path) -> (String, serde_json::Value, String, String) {
    let out = project.parent().unwrap().join("out");
    let o = syncal(&["adjust", s(project), "-o", s(&out), "--html"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let read = |f: &str| std::fs::read_to_string(out.join(f)).unwrap();
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        serde_json::from_str(&read("report.json")).unwrap(),
        read("report.txt"),
        read("report.html"),
    )
}

fn codes(report: &serde_json::Value) -> Vec<String> {
    report["diagnostics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["code"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn diagnostics_reach_every_output_with_the_cure_that_fits_the_pair() {
    let d = tempfile::tempdir().unwrap();
    // A free lever arm with a free block shift: the vertical components are not separable.
    let lever = small_block(
        d.path(),
        "lever",
        &[],
        &[("estimate_lever_arm = false", "estimate_lever_arm = true")],
    );
    let (stdout, report, txt, html) = adjust_all(&lever);
    let found = codes(&report);
    assert!(
        found.contains(&"lever_arm_vertical_shift_correlation".into()),
        "{found:?}"
    );
    for d in report["diagnostics"].as_array().unwrap() {
        let line = format!(
            "{} {}: {}",
            d["severity"].as_str().unwrap(),
            d["code"].as_str().unwrap(),
            d["message"].as_str().unwrap()
        );
        assert!(txt.contains(&line), "report.txt lacks {line}");
        assert!(stdout.contains(&line), "stdout lacks {line}");
        assert!(html.contains(&format!("<code>{}</code>", d["code"].as_str().unwrap())));
    }
    let vertical = report["diagnostics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["code"] == "lever_arm_vertical_shift_correlation")
        .unwrap();
    let m = vertical["message"].as_str().unwrap();
    // The cure that fits: measure the lever arm; not "fly cross strips".
    assert!(
        m.contains("measure the lever arm") && !m.contains("cross strips"),
        "{m}"
    );
    assert!(vertical["values"]["max_abs_correlation"].as_f64().unwrap() > 0.99);
    assert!(vertical["subjects"][0]
        .as_str()
        .unwrap()
        .contains("lever arm z"));

    // One shift per strip on two short strips: Δt and the strip shifts (test C).
    let strip = small_block(
        d.path(),
        "strip",
        &[],
        &[("shift = \"block\"", "shift = \"strip\"")],
    );
    let (_, report, _, _) = adjust_all(&strip);
    assert!(
        codes(&report).contains(&"dt_strip_shift_correlation".into()),
        "{:?}",
        codes(&report)
    );

    // One strip: every exposure flown the same way, Δt and the along-track block shift.
    let one = simulate(
        d.path(),
        "one",
        "pavia",
        &[
            "--seed",
            "7",
            "--set",
            "strips=1",
            "--set",
            "images_per_strip=12",
            "--set",
            "cross_images=[]",
            "--set",
            "gcps=6",
            "--set",
            "check_points=4",
        ],
    );
    let (_, report, _, _) = adjust_all(&one);
    assert!(
        codes(&report).contains(&"dt_along_track_shift_correlation".into()),
        "{:?}",
        codes(&report)
    );

    // The clean example block: no warning at all, only the untestable velocity group.
    let out = adjust_example(d.path());
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let warnings: Vec<&serde_json::Value> = r["diagnostics"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|d| d["severity"] != "info")
        .collect();
    assert!(warnings.is_empty(), "{warnings:?}");
    assert!(codes(&r).contains(&"sigma0_not_testable".into()));
    let g = r["groups"]
        .as_array()
        .unwrap()
        .iter()
        .find(|g| g["name"] == "INS/GPS velocity")
        .unwrap();
    assert_eq!(g["testable"], false);
    assert!(g["sigma0"].is_null());
}

#[test]
fn check_points_carry_predicted_sigmas_and_a_datum_bias_is_found() {
    let d = tempfile::tempdir().unwrap();
    let project = small_block(d.path(), "clean", &[], &[]);
    let (_, clean, txt, html) = adjust_all(&project);
    let cp = &clean["check_points"];
    assert_eq!(cp["count"], 4);
    let points = cp["points"].as_array().unwrap();
    assert_eq!(points.len(), 4);
    for p in points {
        for k in 0..3 {
            let sigma = p["predicted_sigma_mm"][k].as_f64().unwrap();
            // Above the survey σ alone (simulated 20/20/30 mm or so), below a metre.
            assert!(sigma > 1.0 && sigma < 1000.0, "{p}");
        }
    }
    for k in 0..3 {
        let pred = cp["predicted_rms_mm"][k].as_f64().unwrap();
        let mean_sigma = cp["mean_sigma_mm"][k].as_f64().unwrap();
        // σ of the mean of 4 correlated points: between σ/√4 (independent) and σ (fully correlated).
        assert!(mean_sigma > 0.45 * pred && mean_sigma < 1.05 * pred, "{cp}");
    }
    assert!(txt.contains("predicted"), "{txt}");
    assert!(html.contains("σ_pred"));
    assert!(!codes(&clean).contains(&"check_point_bias".into()));

    // The known heights of the check points in another datum: +0.5 m. A common bias,
    // not a scatter: the bias test finds it, the scatter test does not.
    let pts = project.parent().unwrap().join("points.csv");
    let original = std::fs::read_to_string(&pts).unwrap();
    std::fs::write(&pts, lower_check_heights(&original, &[0.5; 4])).unwrap();
    let (_, biased, _, _) = adjust_all(&project);
    let bias: Vec<&serde_json::Value> = biased["diagnostics"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|d| d["code"] == "check_point_bias")
        .collect();
    assert_eq!(bias.len(), 1, "{}", biased["diagnostics"]);
    assert_eq!(bias[0]["values"]["axis"], 2.0);
    assert!((bias[0]["values"]["mean_mm"].as_f64().unwrap() - 500.0).abs() < 150.0);
    assert!(!codes(&biased).contains(&"check_point_rms_above_prediction".into()));
    // One check point's height wrong by 0.5 m: a scatter the adjustment does not predict.
    std::fs::write(&pts, lower_check_heights(&original, &[0.5, 0.0, 0.0, 0.0])).unwrap();
    let (_, outlier, _, _) = adjust_all(&project);
    let scatter: Vec<&serde_json::Value> = outlier["diagnostics"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|d| d["code"] == "check_point_rms_above_prediction")
        .collect();
    assert_eq!(scatter.len(), 1, "{}", outlier["diagnostics"]);
    assert_eq!(scatter[0]["values"]["axis"], 2.0);
}

/// points.csv with the i-th check point's known height lowered by `by_m[i]`.
fn lower_check_heights(text: &str, by_m: &[f64]) -> String {
    let mut lines = text.lines();
    let head = lines.next().unwrap().to_string();
    let cols: Vec<&str> = head.split(',').collect();
    let (kind, u) = (
        cols.iter().position(|c| *c == "kind").unwrap(),
        cols.iter().position(|c| *c == "u_m").unwrap(),
    );
    let mut out = head.clone() + "\n";
    let mut i = 0;
    for l in lines {
        let mut f: Vec<String> = l.split(',').map(String::from).collect();
        if f[kind] == "check" {
            f[u] = format!("{}", f[u].parse::<f64>().unwrap() - by_m[i]);
            i += 1;
        }
        out += &(f.join(",") + "\n");
    }
    assert_eq!(i, by_m.len());
    out
}

#[test]
fn report_txt_speaks_the_project_files_language() {
    let d = tempfile::tempdir().unwrap();
    let out = adjust_example(d.path());
    let txt = std::fs::read_to_string(out.join("report.txt")).unwrap();
    assert!(
        txt.contains("model: spatio-temporal-absolute control, shift block"),
        "{txt}"
    );
    assert!(!txt.contains("SpatioTemporal"));
    // residuals.csv names components and units.
    let res = std::fs::read_to_string(out.join("residuals.csv")).unwrap();
    let mut lines = res.lines();
    assert_eq!(
        lines.next().unwrap(),
        "group,observation,component,residual,unit,redundancy_number,standardized_residual,rejected"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let pair = |g: &str| -> std::collections::BTreeSet<(String, String)> {
        rows.iter()
            .filter(|r| r[0] == g)
            .map(|r| (r[2].to_string(), r[4].to_string()))
            .collect()
    };
    let set = |v: &[(&str, &str)]| {
        v.iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect()
    };
    assert_eq!(pair("image coordinates"), set(&[("x", "mm"), ("y", "mm")]));
    assert_eq!(
        pair("INS/GPS position"),
        set(&[("E", "m"), ("N", "m"), ("U", "m")])
    );
    assert_eq!(
        pair("INS/GPS attitude"),
        set(&[("heading", "rad"), ("pitch", "rad"), ("roll", "rad")])
    );
    assert_eq!(
        pair("INS/GPS velocity"),
        set(&[("E", "m/s"), ("N", "m/s"), ("U", "m/s")])
    );
    // A block without check points says so, not as zeros.
    let none = small_block(d.path(), "nocp", &["--set", "check_points=0"], &[]);
    let (_, report, txt, _) = adjust_all(&none);
    assert_eq!(report["check_points"]["count"], 0);
    assert!(report["check_points"]["mean_sigma_mm"].is_null());
    assert!(txt.contains("check points: none"), "{txt}");
}

#[test]
fn every_diagnostic_code_is_documented_and_every_documented_code_exists() {
    let documented = documented("## Diagnostic codes");
    let codes: Vec<String> = syncal::block::diagnostic::Code::ALL
        .iter()
        .map(|c| c.as_str().to_string())
        .collect();
    assert_eq!(
        documented.iter().collect::<std::collections::BTreeSet<_>>(),
        codes.iter().collect::<std::collections::BTreeSet<_>>()
    );
}

#[test]
fn adjust_timings_go_to_stderr_and_report_json_only_when_asked() {
    // The large preset, scaled down: a ready project (figures of the phases are printed,
    // never asserted).
    let d = tempfile::tempdir().unwrap();
    let sim = d.path().join("sim");
    let o = syncal(&[
        "simulate",
        "--preset",
        "large",
        "--set",
        "strips=4",
        "--set",
        "images_per_strip=5",
        "-o",
        s(&sim),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("4 strips, 20 images"));
    let out = d.path().join("out");
    let o = syncal(&[
        "adjust",
        s(&sim.join("project.toml")),
        "-o",
        s(&out),
        "--timings",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    println!("{err}");
    assert!(
        err.contains("timings (s): read")
            && err.contains("iteration  1: assembly + Schur")
            && err.contains("write"),
        "{err}"
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let t = &j["timings"];
    for k in [
        "read_s",
        "build_s",
        "solve_s",
        "covariance_s",
        "reliability_s",
        "sigmas_and_summary_s",
        "total_s",
    ] {
        assert!(t[k].as_f64().is_some_and(|v| v >= 0.0), "{k}: {t}");
    }
    // One entry per solver iteration (rejected LM steps and snooping rounds included).
    let n = t["iterations"].as_array().unwrap().len();
    assert!(
        n >= j["iterations"].as_u64().unwrap() as usize && n > 0,
        "{n}"
    );
    // Without --timings the outputs do not depend on the machine: no timings.
    let plain = d.path().join("plain");
    let o = syncal(&[
        "adjust",
        s(&sim.join("project.toml")),
        "-o",
        s(&plain),
        "--quiet",
    ]);
    assert!(o.status.success());
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(plain.join("report.json")).unwrap()).unwrap();
    assert!(j.get("timings").is_none());
}

/// Rows of a residuals.csv: (group, observation, component, w or None, rejected).
fn residual_rows(path: &Path) -> Vec<(String, String, String, Option<f64>, bool)> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[0].to_string(),
                f[1].to_string(),
                f[2].to_string(),
                f[6].parse().ok(),
                f[7] == "true",
            )
        })
        .collect()
}

#[test]
fn flagged_residual_rows_keep_what_fails_and_the_report_still_sees_every_observation() {
    // The example block with a low critical value (so that there is something to flag);
    // snooping stays off.
    let d = tempfile::tempdir().unwrap();
    let src = root().join("fixtures/example-project");
    let text = std::fs::read_to_string(src.join("project.toml"))
        .unwrap()
        .replace("critical = 3.29", "critical = 1.5");
    for f in std::fs::read_dir(&src).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, d.path().join(f.file_name().unwrap())).unwrap();
    }
    std::fs::write(d.path().join("project.toml"), text).unwrap();
    let project = d.path().join("project.toml");
    let (all, flagged) = (d.path().join("all"), d.path().join("flagged"));
    for (out, how) in [(&all, "all"), (&flagged, "flagged")] {
        let o = syncal(&[
            "adjust",
            s(&project),
            "-o",
            s(out),
            "--residuals",
            how,
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let every = residual_rows(&all.join("residuals.csv"));
    let kept = residual_rows(&flagged.join("residuals.csv"));
    let expected: Vec<_> = every
        .iter()
        .filter(|r| r.4 || r.3.is_some_and(|w| w.abs() >= 1.5))
        .cloned()
        .collect();
    println!("{} of {} rows flagged", kept.len(), every.len());
    assert!(!expected.is_empty() && expected.len() < every.len() / 2);
    assert_eq!(kept, expected);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(flagged.join("report.json")).unwrap())
            .unwrap();
    let rr = &report["residual_rows"];
    assert_eq!(rr["total"], every.len());
    assert_eq!(rr["written"], kept.len());
    assert_eq!(rr["complete"], false);
    assert_eq!(rr["flag_w"], 1.5);
    let text = std::fs::read_to_string(flagged.join("report.txt")).unwrap();
    assert!(
        text.contains(&format!(
            "residuals.csv: the {} flagged rows (|w| ≥ 1.5, or rejected) of {} scalar observations",
            kept.len(),
            every.len()
        )),
        "{text}"
    );
    assert!(!std::fs::read_to_string(all.join("report.txt"))
        .unwrap()
        .contains("flagged rows"));
    let report_all: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(all.join("report.json")).unwrap()).unwrap();
    assert_eq!(report_all["residual_rows"]["complete"], true);
    // The outcome's histograms and per-image |w| are those of every row.
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(flagged.join("outcome.json")).unwrap())
            .unwrap();
    let hists = doc["outcome"]["residual_detail"]["histograms"]
        .as_array()
        .unwrap();
    for h in hists {
        let group = h["group"].as_str().unwrap();
        let ws: Vec<Option<f64>> = every.iter().filter(|r| r.0 == group).map(|r| r.3).collect();
        let mut counts = vec![0u64; 20];
        let (mut outside, mut undefined) = (0u64, 0u64);
        for w in &ws {
            match w {
                None => undefined += 1,
                Some(w) if w.abs() < 5.0 => counts[((w + 5.0) / 0.5).floor() as usize] += 1,
                Some(_) => outside += 1,
            }
        }
        // residuals.csv rounds w to 3 decimals: a value on a bin edge may move by one bin.
        let got: Vec<u64> = h["counts"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_u64().unwrap())
            .collect();
        let moved: u64 = got.iter().zip(&counts).map(|(a, b)| a.abs_diff(*b)).sum();
        assert!(moved <= 2, "{group}: {got:?} vs {counts:?}");
        assert_eq!(h["outside"], outside, "{group}");
        assert_eq!(h["undefined"], undefined, "{group}");
    }
    assert!(hists.iter().any(|h| h["group"] == "image coordinates"));
    for im in doc["outcome"]["images"].as_array().unwrap() {
        let id = im["image_id"].as_str().unwrap();
        let max = every
            .iter()
            .filter(|r| r.0 == "image coordinates" && r.1.split(' ').next() == Some(id))
            .filter_map(|r| r.3)
            .fold(None, |m: Option<f64>, w| {
                Some(m.map_or(w.abs(), |m| m.max(w.abs())))
            });
        match (im["max_abs_w"].as_f64(), max) {
            (Some(a), Some(b)) => assert!((a - b).abs() <= 5e-4, "{id}: {a} vs {b}"),
            (a, b) => assert_eq!(a, b, "{id}"),
        }
    }
    // `syncal report` renders the page from the flagged folder, with the histograms.
    let o = syncal(&["report", s(&flagged)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(flagged.join("report.html")).unwrap();
    assert!(html.contains("Standardized residuals — image coordinates"));
    assert!(html.contains(&format!(
        "residuals.csv holds the {} flagged rows",
        kept.len()
    )));
}

/// The example project copied into `dir` with `[adjustment] max_iterations = n`.
fn example_with_max_iterations(dir: &Path, n: usize) -> PathBuf {
    let ex = root().join("fixtures/example-project");
    let text = std::fs::read_to_string(ex.join("project.toml")).unwrap();
    // Paths of the copy point at the example's tables.
    let mut p = syncal::block::project::Project::load(&ex.join("project.toml")).unwrap();
    assert!(text.contains("[adjustment]"));
    p.adjustment.max_iterations = Some(n);
    let path = dir.join(format!("max{n}.toml"));
    std::fs::write(&path, p.to_toml().unwrap()).unwrap();
    path
}

#[test]
fn a_non_converged_adjustment_writes_its_outputs_exits_3_and_fails_qa_by_default() {
    let d = tempfile::tempdir().unwrap();
    let project = example_with_max_iterations(d.path(), 1);
    let out = d.path().join("out");
    let o = syncal(&["adjust", s(&project), "-o", s(&out), "--quiet"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(
        err.contains("did not converge") && err.contains("after 1 iterations"),
        "{err}"
    );
    // The outputs are there, and say so.
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["converged"], false);
    assert!(
        report["diagnostics"]
            .as_array()
            .unwrap()
            .iter()
            .any(|d| d["code"] == "not_converged"),
        "{report}"
    );
    // qa fails it without being asked to check convergence; require_converged = false
    // drops the check.
    let empty = d.path().join("empty.toml");
    std::fs::write(&empty, "[thresholds]\n").unwrap();
    let q = syncal(&["qa", s(&out), "--thresholds", s(&empty), "--json"]);
    assert_eq!(
        q.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&q.stdout)
    );
    let j: serde_json::Value = serde_json::from_slice(&q.stdout).unwrap();
    let conv: Vec<_> = j["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["id"] == "converged")
        .collect();
    assert_eq!(conv.len(), 1, "{j}");
    assert_eq!(conv[0]["status"], "fail");
    let off = d.path().join("off.toml");
    std::fs::write(&off, "[thresholds]\nrequire_converged = false\n").unwrap();
    let q = syncal(&["qa", s(&out), "--thresholds", s(&off), "--json"]);
    let j: serde_json::Value = serde_json::from_slice(&q.stdout).unwrap();
    assert!(
        j["checks"]
            .as_array()
            .unwrap()
            .iter()
            .all(|c| c["id"] != "converged"),
        "{j}"
    );
    // The same project with room to converge: exit 0 and the check passes.
    let project = example_with_max_iterations(d.path(), 30);
    let out = d.path().join("out30");
    let o = syncal(&["adjust", s(&project), "-o", s(&out), "--quiet"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let q = syncal(&["qa", s(&out), "--thresholds", s(&empty), "--json"]);
    let j: serde_json::Value = serde_json::from_slice(&q.stdout).unwrap();
    let conv = j["checks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["id"] == "converged")
        .cloned()
        .unwrap();
    assert_eq!(conv["status"], "pass", "{j}");
}
