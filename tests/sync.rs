//! `syncal sync` end to end on simulated missions with known truth (`truth.json`'s `sync`):
//! camera clocks 18 s, 3 h and 47.3 s off, missed triggers and extra events, a model in the
//! mapping frame and one in an arbitrary similarity frame, a camera delay that moves the
//! centres by a third of the photo spacing; then `syncal import … --match name` on the
//! written exposures; and the refusals of bad input.

use nalgebra::{Rotation3, Vector3};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn syncal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_syncal"))
        .args(args)
        .output()
        .unwrap()
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A simulated pavia mission with these settings, in `dir`.
fn simulate(dir: &Path, sets: &[&str]) {
    let mut args = vec!["simulate", "--quiet", "-o", dir.to_str().unwrap()];
    for s in sets {
        args.extend_from_slice(&["--set", s]);
    }
    ok(&syncal(&args));
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn pairs(v: &Value) -> BTreeMap<String, String> {
    v["pairs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            (
                p["image"].as_str().unwrap().to_string(),
                p["event"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

fn names(v: &Value) -> Vec<String> {
    let mut n: Vec<String> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap().to_string())
        .collect();
    n.sort();
    n
}

/// `syncal sync` of the mission in `dir` with `model` and extra flags: (sync.json, the
/// exposure table's path, stdout).
fn sync(dir: &Path, model: &Path, extra: &[&str]) -> (Value, PathBuf, String) {
    let (out, report) = (dir.join("synced.csv"), dir.join("sync.json"));
    let model = format!("eo-csv:{}", model.display());
    let mut args: Vec<String> = vec![
        "sync".into(),
        "--trajectory".into(),
        dir.join("trajectory.csv").to_str().unwrap().into(),
        "--events".into(),
        dir.join("events.csv").to_str().unwrap().into(),
        "--model".into(),
        model,
        "-o".into(),
        out.to_str().unwrap().into(),
        "--pairs".into(),
        report.to_str().unwrap().into(),
    ];
    args.extend(extra.iter().map(|s| s.to_string()));
    let said = ok(&syncal(
        &args.iter().map(String::as_str).collect::<Vec<_>>(),
    ));
    (json(&report), out, said)
}

/// The found pairs, unpaired images and events are the truth's; the offset within 5 σ (and
/// 5 ms) of it; returns the report.
fn check_against_truth(dir: &Path, report: &Value) {
    let truth = json(&dir.join("truth.json"))["sync"].clone();
    assert_eq!(pairs(report), pairs(&truth));
    assert_eq!(
        names(&report["unpaired_images"]),
        names(&truth["missed_images"])
    );
    assert_eq!(
        names(&report["unpaired_events"]),
        names(&truth["extra_events"])
    );
    let (o, t) = (
        report["offset_s"].as_f64().unwrap(),
        truth["offset_s"].as_f64().unwrap(),
    );
    let s = report["sigma_offset_s"].as_f64().unwrap();
    assert!(s > 0.0 && s < 0.01, "σ {s}");
    assert!((o - t).abs() < (5.0 * s).max(0.002), "{o} vs {t} (σ {s})");
    assert!(report["confidence"].as_f64().unwrap() > 0.99, "{report}");
}

/// Each row of the written exposure table: its image name and epoch (GPS s).
fn exposure_rows(path: &Path) -> BTreeMap<String, f64> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let t = head.iter().position(|h| *h == "t_gps_s").unwrap();
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0].to_string(), f[t].parse().unwrap())
        })
        .collect()
}

/// Each logged event's time (GPS s).
fn event_times(dir: &Path) -> BTreeMap<String, f64> {
    std::fs::read_to_string(dir.join("events.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let (id, t) = l.split_once(',').unwrap();
            (id.to_string(), t.parse().unwrap())
        })
        .collect()
}

/// `syncal import eo-csv model.csv` (the mapping frame) with these exposures and matching
/// into `project`: its stdout.
fn import_map_model(
    dir: &Path,
    exposures: &Path,
    matching: &str,
    project: &Path,
    extra: &[&str],
) -> String {
    let model = dir.join("model.csv");
    let mut args = vec![
        "import",
        "eo-csv",
        model.to_str().unwrap(),
        "--exposures",
        exposures.to_str().unwrap(),
        "--match",
        matching,
        "--model-frame",
        "map",
        "--eo-sigmas",
        "0.1,0.1,0.1,10,10,10",
        "-o",
        project.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    ok(&syncal(&args))
}

/// The mission's events ingested as they are (ids 1, 2, …: no name matches an image).
fn ingest_events(dir: &Path) -> PathBuf {
    let exposures = dir.join("events-exposures.csv");
    ok(&syncal(&[
        "ingest",
        "--trajectory",
        dir.join("trajectory.csv").to_str().unwrap(),
        "--events",
        dir.join("events.csv").to_str().unwrap(),
        "--origin",
        "45.19,9.16,120",
        "-o",
        exposures.to_str().unwrap(),
    ]));
    exposures
}

/// Each image imported into `project` is its true event's, and carries its own model
/// centre as its EO.
fn assert_eo_is_the_truths(dir: &Path, project: &Path, said: &str) {
    let truth = pairs(&json(&dir.join("truth.json"))["sync"]);
    let centre_of = |text: &str| -> BTreeMap<String, [String; 3]> {
        text.lines()
            .skip(1)
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                let c = [f[1], f[2], f[3]].map(|x| format!("{:.3}", x.parse::<f64>().unwrap()));
                (f[0].to_string(), c)
            })
            .collect()
    };
    let model = centre_of(&std::fs::read_to_string(dir.join("model.csv")).unwrap());
    let eo = centre_of(&std::fs::read_to_string(project.join("eo_observations.csv")).unwrap());
    assert_eq!(eo.len(), truth.len(), "{said}");
    for (image, event) in truth {
        assert_eq!(eo.get(&event), model.get(&image), "{image} ↔ {event}");
    }
}

#[test]
fn a_utc_camera_clock_with_missed_and_extra_events_is_paired_and_imported_by_name() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    simulate(
        dir,
        &["clock_offset_s=18", "missed_triggers=3", "extra_events=2"],
    );
    let (report, out, said) = sync(
        dir,
        &dir.join("model.csv"),
        &["--model-frame", "map", "--origin", "45.19,9.16,120"],
    );
    check_against_truth(dir, &report);
    assert!(said.contains("18 s GPS−UTC"), "{said}");
    // The exposure table: one row per pair, named by its image, at event + offset.
    let rows = exposure_rows(&out);
    let events = event_times(dir);
    let offset = report["offset_s"].as_f64().unwrap();
    assert_eq!(rows.len(), pairs(&report).len());
    for (image, event) in pairs(&report) {
        assert!((rows[&image] - (events[&event] + offset)).abs() < 1e-6);
    }
    // import --match name follows: every paired image, none left out.
    let project = dir.join("project");
    let said = import_map_model(dir, &out, "name", &project, &[]);
    let images = std::fs::read_to_string(project.join("images.csv")).unwrap();
    assert_eq!(images.lines().count(), rows.len() + 1, "{said}");
    // The fine estimation takes over: with the mission's lever arm, the adjustment's Δt on
    // the synced exposures completes the offset to the truth's.
    let truth = json(&dir.join("truth.json"));
    let mut p = syncal::block::project::Project::load(&project.join("project.toml")).unwrap();
    let lever: Vec<f64> = serde_json::from_value(truth["lever_arm_m"].clone()).unwrap();
    for c in &mut p.cameras {
        c.lever_arm_m = [lever[0], lever[1], lever[2]];
    }
    std::fs::write(project.join("project.toml"), p.to_toml().unwrap()).unwrap();
    let o = syncal(&[
        "adjust",
        project.join("project.toml").to_str().unwrap(),
        "-o",
        dir.join("out").to_str().unwrap(),
        "--json",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    let (dt_ms, sigma_ms) = (
        j["dt_ms"].as_f64().unwrap(),
        j["sigma_dt_ms"].as_f64().unwrap(),
    );
    let total_s = offset + dt_ms * 1e-3;
    let truth_s = truth["sync"]["offset_s"].as_f64().unwrap();
    assert!(
        (total_s - truth_s).abs() < 4.0 * sigma_ms * 1e-3,
        "{offset} + {dt_ms} ms = {total_s} vs {truth_s} (σ {sigma_ms} ms)"
    );
}

#[test]
fn a_time_zone_slip_is_found_without_a_search_bound() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    simulate(
        dir,
        &[
            "clock_offset_s=10800.25",
            "missed_triggers=3",
            "extra_events=2",
        ],
    );
    let (report, _, said) = sync(
        dir,
        &dir.join("model.csv"),
        &["--model-frame", "map", "--origin", "45.19,9.16,120"],
    );
    check_against_truth(dir, &report);
    assert!(said.contains("3 h"), "{said}");
    // With a ±120 s bound, no offset pairs the images: one clear error.
    let o = syncal(&[
        "sync",
        "--trajectory",
        dir.join("trajectory.csv").to_str().unwrap(),
        "--events",
        dir.join("events.csv").to_str().unwrap(),
        "--model",
        &format!("eo-csv:{}", dir.join("model.csv").display()),
        "--model-frame",
        "map",
        "--origin",
        "45.19,9.16,120",
        "--max-offset-s",
        "120",
        "-o",
        dir.join("x.csv").to_str().unwrap(),
        "--pairs",
        dir.join("x.json").to_str().unwrap(),
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("model.csv"), "{e}");
    assert!(!dir.join("x.csv").exists() && !dir.join("x.json").exists());
}

/// The model's centres (x, y, z columns) moved into another frame: x' = s R x + t.
/// A mission with a 47.3 s clock offset, 3 missed triggers and 2 extra events, its model
/// moved into a frame `scale` times the map's (`dir/sfm.csv`).
fn mission_in_a_similarity_frame(dir: &Path, scale: f64) -> PathBuf {
    simulate(
        dir,
        &["clock_offset_s=47.3", "missed_triggers=3", "extra_events=2"],
    );
    let model = dir.join("sfm.csv");
    into_similarity_frame(&dir.join("model.csv"), &model, scale);
    model
}

fn into_similarity_frame(model: &Path, to: &Path, scale: f64) {
    let r = Rotation3::from_euler_angles(0.3, -0.2, 0.7);
    let t = Vector3::new(12.5, -40.0, 3.0);
    let text: String = std::fs::read_to_string(model)
        .unwrap()
        .lines()
        .enumerate()
        .map(|(k, l)| {
            if k == 0 {
                return "name,x,y,z\n".to_string();
            }
            let f: Vec<&str> = l.split(',').collect();
            let x = Vector3::new(
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
                f[3].parse().unwrap(),
            );
            let y = r * x * scale + t;
            format!("{},{:.9},{:.9},{:.9}\n", f[0], y.x, y.y, y.z)
        })
        .collect();
    std::fs::write(to, text).unwrap();
}

#[test]
fn an_sfm_model_in_an_unknown_frame_is_placed_by_a_similarity_and_paired() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let model = mission_in_a_similarity_frame(dir, 0.01234);
    // Without --model-frame an EO table without --crs is an unknown frame.
    let (report, _, _) = sync(dir, &model, &[]);
    check_against_truth(dir, &report);
    assert_eq!(report["model_frame"], "similarity");
    let s = report["similarity"]["scale"].as_f64().unwrap();
    assert!((s * 0.01234 - 1.0).abs() < 1e-3, "scale {s}");
}

#[test]
fn image_times_from_another_file_start_the_similarity_and_give_the_camera_clock() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let model = mission_in_a_similarity_frame(dir, 0.5);
    // The photos' own clock: 100 s ahead of GPS time (the exposures' recorded epochs).
    let text = std::fs::read_to_string(dir.join("exposures.csv")).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    lines.next();
    let times: String = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            format!("{},{:.6}\n", f[0], f[1].parse::<f64>().unwrap() + 100.0)
        })
        .collect();
    let image_times = dir.join("photo_times.csv");
    std::fs::write(&image_times, format!("image_id,t_gps_s\n{times}")).unwrap();
    let (report, _, said) = sync(
        dir,
        &model,
        &["--image-times", image_times.to_str().unwrap()],
    );
    check_against_truth(dir, &report);
    assert!(said.contains("131 of the model's 131 images"), "{said}");
    let clock = report["clock_offset_s"].as_f64().unwrap();
    assert!((clock - 52.7).abs() < 0.01, "{clock}");
    // import --match time with the same photo times against the simulator's exposures
    // (every image's, named by its stem: the names are not used): each image finds its own.
    let project = dir.join("project");
    let said = import_map_model(
        dir,
        &dir.join("exposures.csv"),
        "time",
        &project,
        &["--image-times", image_times.to_str().unwrap()],
    );
    assert!(said.contains("camera clock +100.000"), "{said}");
    let eo = std::fs::read_to_string(project.join("eo_observations.csv")).unwrap();
    let model = std::fs::read_to_string(dir.join("model.csv")).unwrap();
    assert_eq!(eo.lines().count(), model.lines().count(), "{said}");
    for (e, m) in eo.lines().skip(1).zip(model.lines().skip(1)) {
        let (e, m): (Vec<&str>, Vec<&str>) = (e.split(',').collect(), m.split(',').collect());
        assert_eq!(format!("{}.jpg", e[0]), m[0]);
        for k in 1..4 {
            let (a, b): (f64, f64) = (e[k].parse().unwrap(), m[k].parse().unwrap());
            assert!((a - b).abs() < 1e-3, "{e:?} vs {m:?}");
        }
    }
}

#[test]
fn a_delay_of_a_third_of_the_photo_spacing_is_paired_exactly() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    // Pavia: photos every ≈ 10.3 s; a 3.45 s delay moves each centre a third of the way
    // to the next event's position.
    simulate(dir, &["dt_ms=3450", "missed_triggers=3", "extra_events=2"]);
    let (report, _, _) = sync(
        dir,
        &dir.join("model.csv"),
        &["--model-frame", "map", "--origin", "45.19,9.16,120"],
    );
    check_against_truth(dir, &report);
    // import --match position on the events' own exposures (ids 1, 2, … against image
    // names: no name matches) pairs the same images with the same events.
    let exposures = ingest_events(dir);
    let project = dir.join("project");
    let said = import_map_model(dir, &exposures, "position", &project, &[]);
    assert_eo_is_the_truths(dir, &project, &said);
}

#[test]
fn bad_input_is_refused_naming_the_file_and_the_item() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    simulate(dir, &["strips=2", "images_per_strip=8"]);
    let run = |model: &Path, events: &Path| {
        let o = syncal(&[
            "sync",
            "--trajectory",
            dir.join("trajectory.csv").to_str().unwrap(),
            "--events",
            events.to_str().unwrap(),
            "--model",
            &format!("eo-csv:{}", model.display()),
            "--model-frame",
            "map",
            "--origin",
            "45.19,9.16,120",
            "-o",
            dir.join("x.csv").to_str().unwrap(),
            "--pairs",
            dir.join("x.json").to_str().unwrap(),
        ]);
        assert!(!o.status.success());
        assert!(!dir.join("x.csv").exists() && !dir.join("x.json").exists());
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let model = std::fs::read_to_string(dir.join("model.csv")).unwrap();
    let lines: Vec<&str> = model.lines().collect();
    // Two images of one name.
    let twice = dir.join("twice.csv");
    let second = lines[2].replacen("IMG_0002", "IMG_0001", 1);
    let text = [lines[0], lines[1], &second]
        .iter()
        .chain(&lines[3..])
        .map(|l| format!("{l}\n"))
        .collect::<String>();
    std::fs::write(&twice, text).unwrap();
    let e = run(&twice, &dir.join("events.csv"));
    assert!(
        e.contains("twice.csv") && e.contains("IMG_0001.jpg") && e.contains("twice"),
        "{e}"
    );
    // Events out of time order: the line of the first that goes back.
    let ev = std::fs::read_to_string(dir.join("events.csv")).unwrap();
    let mut ev: Vec<&str> = ev.lines().collect();
    ev.swap(4, 5);
    let shuffled = dir.join("shuffled.csv");
    std::fs::write(&shuffled, ev.join("\n") + "\n").unwrap();
    let e = run(&dir.join("model.csv"), &shuffled);
    assert!(
        e.contains("shuffled.csv") && e.contains("line 6") && e.contains("time order"),
        "{e}"
    );
    // A model whose images carry neither a time nor a centre (the library's own refusal
    // of such a model is tested in io::sfm::sequence).
    let names_only = dir.join("names.csv");
    std::fs::write(&names_only, "name,x,y,z\na.jpg,,,\nb.jpg,,,\n").unwrap();
    let e = run(&names_only, &dir.join("events.csv"));
    assert!(e.contains("names.csv") && e.contains("line 2"), "{e}");
}

#[test]
fn a_model_written_by_colmap_is_paired_in_the_map_frame_and_up_to_a_similarity() {
    // fixtures/colmap/example-text: pycolmap 4.2.1's writer, the example block's true poses
    // (12 images in 2 strips, Δt 10 ms) with the mapping frame as COLMAP's world.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let ex = root.join("fixtures/example-project");
    let d = tempfile::tempdir().unwrap();
    let (trajectory, events) = (ex.join("trajectory.csv"), ex.join("events.csv"));
    let model = format!(
        "colmap:{}",
        root.join("fixtures/colmap/example-text").display()
    );
    for frame in [
        &["--model-frame", "map", "--origin", "45.19,9.16,120"][..],
        &[],
    ] {
        let (out, report) = (d.path().join("x.csv"), d.path().join("x.json"));
        let mut args = vec![
            "sync",
            "--trajectory",
            trajectory.to_str().unwrap(),
            "--events",
            events.to_str().unwrap(),
            "--model",
            &model,
            "-o",
            out.to_str().unwrap(),
            "--pairs",
            report.to_str().unwrap(),
        ];
        args.extend_from_slice(frame);
        ok(&syncal(&args));
        let r = json(&report);
        let p = pairs(&r);
        assert_eq!(p.len(), 12, "{r}");
        assert!(p.iter().all(|(i, e)| i == &format!("{e}.tif")), "{p:?}");
        // The camera delay (10 ms) less the forward lever arm's 0.1 m / 72 m/s.
        let o = r["offset_s"].as_f64().unwrap();
        assert!((o - 0.0086).abs() < 0.002, "{o}");
    }
}
