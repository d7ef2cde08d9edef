//! `syncal import colmap`: COLMAP models written by COLMAP's own writer (pycolmap 4.2.1,
//! fixtures/colmap/README.md) of the example project's block, text and binary, imported with
//! the block's exposures and its ground control as an OpenDroneMap gcp_list in WGS84: the same
//! project from both forms, and the same Δt as the native project.

// Values are copied digit for digit from the third-party files they check.
#![allow(clippy::excessive_precision)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use syncal::block::project::Project;
use syncal::block::tables::ImageCoordinates;
use syncal::frames::{Geodetic, MappingFrame};
use syncal::io::project::tables::{read_image_points, read_images, read_points};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn syncal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_syncal"))
        .args(args)
        .output()
        .unwrap()
}

/// The example project's GCP (or check point) measurements as an ODM gcp_list in EPSG:4326:
/// lon lat h, pixel centres (col − 0.5, row − 0.5) of an image whose principal point (the
/// format centre of the example camera) is `centre_px` from its corner, the model's names.
fn gcp_list(kind: &str, path: &Path, centre_px: f64) {
    let ex = root().join("fixtures/example-project");
    let frame = MappingFrame::new(Geodetic::from_deg(45.19, 9.16, 120.0));
    let points = read_points(&ex.join("points.csv")).unwrap();
    let mut text = String::from("EPSG:4326\n");
    for o in read_image_points(&ex.join("image_points.csv")).unwrap() {
        let Some(p) = points
            .iter()
            .find(|p| p.point_id == o.point_id && p.kind.as_str() == kind)
        else {
            continue;
        };
        let c = p.coords_m.unwrap();
        let g = frame.map_to_geodetic(&nalgebra::Vector3::new(c[0], c[1], c[2]));
        let ImageCoordinates::Mm { x, y } = o.coordinates else {
            panic!("mm expected")
        };
        text += &format!(
            "{:.12} {:.12} {:.6} {:.9} {:.9} {}.tif {}\n",
            g.lon_rad.to_degrees(),
            g.lat_rad.to_degrees(),
            g.h_m,
            centre_px + x / 0.012 - 0.5,
            centre_px - y / 0.012 - 0.5,
            o.image_id,
            p.point_id
        );
    }
    std::fs::write(path, text).unwrap();
}

/// `syncal import FORMAT PATH` of the example block's exposures (0.012 mm pixels) into `dir`.
fn import(format: &str, path: &Path, dir: &Path, extra: &[&str]) -> Output {
    let ex = root().join("fixtures/example-project");
    let mut args = vec![
        "import".to_string(),
        format.into(),
        path.to_str().unwrap().into(),
        "--exposures".into(),
        ex.join("exposures.csv").to_str().unwrap().into(),
        "--pixel-mm".into(),
        "0.012".into(),
        "-o".into(),
        dir.to_str().unwrap().into(),
    ];
    args.extend(extra.iter().map(|s| s.to_string()));
    syncal(&args.iter().map(String::as_str).collect::<Vec<_>>())
}

/// (Δt ms, σΔt ms) of `syncal adjust`.
fn dt(project: &Path, out: &Path) -> (f64, f64) {
    let o = syncal(&[
        "adjust",
        project.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--json",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    (
        j["dt_ms"].as_f64().unwrap(),
        j["sigma_dt_ms"].as_f64().unwrap(),
    )
}

/// With the native project's lever arm (a known value there), adjustment settings and σ's,
/// the imported project `p` (written into `dir`) adjusts to the native Δt and σΔt (1e-6).
fn assert_native_dt(mut p: Project, dir: &Path, work: &Path) {
    let ex = root().join("fixtures/example-project");
    let nat = Project::load(&ex.join("project.toml")).unwrap();
    for c in &mut p.cameras {
        c.lever_arm_m = nat.cameras[0].lever_arm_m;
    }
    p.adjustment = nat.adjustment.clone();
    p.sigmas = nat.sigmas.clone();
    std::fs::write(dir.join("project.toml"), p.to_toml().unwrap()).unwrap();
    let (dt_native, s_native) = dt(&ex.join("project.toml"), &work.join("out-native"));
    let (dt_import, s_import) = dt(&dir.join("project.toml"), &work.join("out-import"));
    assert!(
        ((dt_import - dt_native) / dt_native).abs() < 1e-6,
        "Δt {dt_import} vs {dt_native}"
    );
    assert!(
        ((s_import - s_native) / s_native).abs() < 1e-6,
        "σΔt {s_import} vs {s_native}"
    );
}

#[test]
fn colmap_text_and_binary_models_import_to_the_same_project_and_the_native_dt() {
    let d = tempfile::tempdir().unwrap();
    let (gcps, checks) = (d.path().join("gcp_list.txt"), d.path().join("checks.txt"));
    // The model's principal point: 9583.33 px (as make_fixture.py wrote it).
    gcp_list("gcp", &gcps, 115.0 / 0.012);
    gcp_list("check", &checks, 115.0 / 0.012);
    let ground = [
        "--gcps",
        gcps.to_str().unwrap(),
        "--checkpoints",
        checks.to_str().unwrap(),
        "--sigma-m",
        "0.05,0.05,0.07",
    ];
    let (a, b) = (d.path().join("text"), d.path().join("binary"));
    for (model, dir) in [("example-text", &a), ("example-binary", &b)] {
        let o = import(
            "colmap",
            &root().join("fixtures/colmap").join(model),
            dir,
            &ground,
        );
        assert!(
            o.status.success(),
            "{model}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    for t in [
        "images.csv",
        "image_points.csv",
        "points.csv",
        "exposures.csv",
    ] {
        assert_eq!(
            std::fs::read(a.join(t)).unwrap(),
            std::fs::read(b.join(t)).unwrap(),
            "{t}"
        );
    }
    let (pa, pb) = (
        Project::load(&a.join("project.toml")).unwrap(),
        Project::load(&b.join("project.toml")).unwrap(),
    );
    assert_eq!(pa.cameras, pb.cameras);
    // The camera: 12500 px × 0.012 mm = 150 mm; the 19167 px format and its centre at
    // 9583.33 px put the principal point −0.002 mm from the format centre.
    let c = &pa.cameras[0];
    assert!((c.c_mm - 150.0).abs() < 1e-9 && (c.format_x_mm - 230.004).abs() < 1e-9);
    assert!(
        (c.x0_mm + 0.002).abs() < 1e-9 && (c.y0_mm - 0.002).abs() < 1e-9,
        "{c:?}"
    );
    // Images by name (IMG_0001.tif → exposure IMG_0001), strips from the exposures' tracks.
    let ex = root().join("fixtures/example-project");
    let (native, imported) = (
        read_images(&ex.join("images.csv")).unwrap(),
        read_images(&a.join("images.csv")).unwrap(),
    );
    assert_eq!(imported.len(), 12);
    for (n, i) in native.iter().zip(&imported) {
        assert_eq!((&n.image_id, &n.strip_id), (&i.image_id, &i.strip_id));
    }
    // 58 tie points (t1…), 6 GCPs and 4 check points; all 279 measurements.
    let pts = read_points(&a.join("points.csv")).unwrap();
    let count = |k: &str| pts.iter().filter(|p| p.kind.as_str() == k).count();
    assert_eq!((count("tie"), count("gcp"), count("check")), (58, 6, 4));
    assert_eq!(
        read_image_points(&a.join("image_points.csv"))
            .unwrap()
            .len(),
        279
    );
    assert_native_dt(pa.clone(), &a, d.path());
}

#[test]
fn colmap_imports_refuse_unknown_models_and_unmatched_images_by_name() {
    let d = tempfile::tempdir().unwrap();
    let model = d.path().join("model");
    std::fs::create_dir(&model).unwrap();
    let src = root().join("fixtures/colmap/example-text");
    for f in ["cameras.txt", "images.txt", "points3D.txt"] {
        std::fs::copy(src.join(f), model.join(f)).unwrap();
    }
    let cams = std::fs::read_to_string(model.join("cameras.txt")).unwrap();
    std::fs::write(
        model.join("cameras.txt"),
        cams.replace("PINHOLE", "FULL_OPENCV"),
    )
    .unwrap();
    let run = |out: &str| {
        let ex = root().join("fixtures/example-project");
        syncal(&[
            "import",
            "colmap",
            model.to_str().unwrap(),
            "--exposures",
            ex.join("exposures.csv").to_str().unwrap(),
            "--pixel-mm",
            "0.012",
            "-o",
            d.path().join(out).to_str().unwrap(),
        ])
    };
    let o = run("p1");
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.code() == Some(2)
            && e.contains("cameras.txt, line 4")
            && e.contains("FULL_OPENCV"),
        "{e}"
    );
    std::fs::write(model.join("cameras.txt"), cams).unwrap();
    let imgs = std::fs::read_to_string(model.join("images.txt")).unwrap();
    std::fs::write(
        model.join("images.txt"),
        imgs.replace("IMG_0003.tif", "DSC_9999.tif"),
    )
    .unwrap();
    // One image no exposure names is listed and left out; the import goes on.
    let o = run("q2");
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success()
            && said.contains("1 without an exposure (DSC_9999.tif)")
            && said.contains("left out"),
        "{said} {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let images = std::fs::read_to_string(d.path().join("q2/images.csv")).unwrap();
    assert!(
        !images.contains("DSC_9999") && images.contains("IMG_0004"),
        "{images}"
    );
    // --all-paired refuses instead, naming it.
    let o = import("colmap", &model, &d.path().join("q3"), &["--all-paired"]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.code() == Some(2)
            && e.contains("1 without an exposure (DSC_9999.tif)")
            && e.contains("--all-paired"),
        "{e}"
    );
    std::fs::write(model.join("images.txt"), imgs).unwrap();
    // A GCP measured on an image no exposure has: its file and line, the image named.
    let gcps = d.path().join("gcp_list.txt");
    gcp_list("gcp", &gcps, 19166.67 / 2.0);
    let text = std::fs::read_to_string(&gcps).unwrap();
    let bad = text.replacen("IMG_0001.tif", "IMG_9999.tif", 1);
    let line = bad.lines().position(|l| l.contains("IMG_9999")).unwrap() + 1;
    std::fs::write(&gcps, bad).unwrap();
    let with = |out: &str, extra: &[&str]| {
        let ex = root().join("fixtures/example-project");
        let mut args = vec![
            "import",
            "colmap",
            model.to_str().unwrap(),
            "--exposures",
            ex.join("exposures.csv")
                .to_str()
                .unwrap()
                .to_string()
                .leak(),
            "--pixel-mm",
            "0.012",
            "--sigma-m",
            "0.05,0.05,0.07",
            "-o",
            d.path().join(out).to_str().unwrap().to_string().leak(),
        ];
        args.extend(extra);
        syncal(&args)
    };
    let o = with("p3", &["--gcps", gcps.to_str().unwrap()]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.code() == Some(2)
            && e.contains(&format!("gcp_list.txt, line {line}"))
            && e.contains("IMG_9999.tif"),
        "{e}"
    );
    // A CRS syncal does not know: one error naming it and what is accepted.
    let o = with("p4", &["--crs", "EPSG:99999", "--model-frame", "crs"]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.code() == Some(2) && e.contains("EPSG:99999") && e.contains("give EPSG:NNNN"),
        "{e}"
    );
    for p in ["p1", "p2", "p3", "p4"] {
        assert!(!d.path().join(p).exists(), "{p}: no half-written project");
    }
}

#[test]
fn the_real_balbianello_bundle_file_reads_with_bundlers_conventions() {
    let d = tempfile::tempdir().unwrap();
    let bundle = d.path().join("bundle.out");
    std::fs::copy(root().join("fixtures/bundler/Balbianello.out"), &bundle).unwrap();
    std::fs::write(
        d.path().join("list.txt"),
        (0..5)
            .map(|k| format!("img{k}.jpg 0 500.0\n"))
            .collect::<String>(),
    )
    .unwrap();
    let m = syncal::io::sfm::bundler::read(&bundle, None, (1000, 750)).unwrap();
    assert_eq!(
        (m.cameras.len(), m.images.len(), m.points.len()),
        (1, 5, 544)
    );
    // One camera: the median of the five cameras' f, k1, k2 (each camera's first line: file
    // lines 3, 8, 13, 18, 23).
    let text = std::fs::read_to_string(&bundle).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let median = |j: usize| {
        let mut v: Vec<f64> = (0..5)
            .map(|k| {
                lines[2 + 5 * k]
                    .split_whitespace()
                    .nth(j)
                    .unwrap()
                    .parse()
                    .unwrap()
            })
            .collect();
        v.sort_by(f64::total_cmp);
        v[2]
    };
    assert_eq!(
        m.cameras[&1].model.params(),
        vec![median(0), 500.0, 375.0, median(1), median(2)]
    );
    // Point 0 in camera 0: (45.27, −38.37) from the centre, y up → (545.27, 413.37).
    let im = &m.images[0];
    assert_eq!(im.name, "img0.jpg");
    let (x, y, p) = im.points[0];
    assert!(
        (x - 545.27).abs() < 1e-9 && (y - 413.37).abs() < 1e-9 && p == 0,
        "{x} {y} {p}"
    );
    let total: usize = m.images.iter().map(|i| i.points.len()).sum();
    assert!(total > 544 * 2, "{total} observations");
}

/// The example block as a Bundler file written here (centre-origin pixels, y up; one camera
/// per image, f = 12500 px, no distortion) and its list.txt.
fn bundler_example(dir: &Path) -> PathBuf {
    let ex = root().join("fixtures/example-project");
    let images = read_images(&ex.join("images.csv")).unwrap();
    let points = read_points(&ex.join("points.csv")).unwrap();
    let ties: Vec<&str> = points
        .iter()
        .filter(|p| p.kind.as_str() == "tie")
        .map(|p| p.point_id.as_str())
        .collect();
    let obs = read_image_points(&ex.join("image_points.csv")).unwrap();
    let mut out = format!("# Bundle file v0.3\n{} {}\n", images.len(), ties.len());
    for _ in &images {
        out += "1.25e4 0 0\n1 0 0\n0 1 0\n0 0 1\n0 0 0\n";
    }
    for t in &ties {
        let views: Vec<String> = obs
            .iter()
            .filter(|o| o.point_id == *t)
            .map(|o| {
                let ImageCoordinates::Mm { x, y } = o.coordinates else {
                    panic!("mm")
                };
                let cam = images
                    .iter()
                    .position(|i| i.image_id == o.image_id)
                    .unwrap();
                format!("{cam} 0 {:.9} {:.9}", x / 0.012, y / 0.012)
            })
            .collect();
        out += &format!("0 0 0\n0 0 0\n{} {}\n", views.len(), views.join(" "));
    }
    let b = dir.join("bundle.out");
    std::fs::write(&b, out).unwrap();
    std::fs::write(
        dir.join("list.txt"),
        images
            .iter()
            .map(|i| format!("photos/{}.jpg\n", i.image_id))
            .collect::<String>(),
    )
    .unwrap();
    b
}

#[test]
fn a_bundler_export_of_the_example_block_imports_to_the_native_dt() {
    let d = tempfile::tempdir().unwrap();
    let bundle = bundler_example(d.path());
    let (gcps, checks) = (d.path().join("gcp_list.txt"), d.path().join("checks.txt"));
    // Bundler's principal point is the image centre: 19167 / 2 px.
    gcp_list("gcp", &gcps, 19167.0 / 2.0);
    gcp_list("check", &checks, 19167.0 / 2.0);
    let dir = d.path().join("project");
    let o = import(
        "bundler",
        &bundle,
        &dir,
        &[
            "--image-size",
            "19167,19167",
            "--gcps",
            gcps.to_str().unwrap(),
            "--checkpoints",
            checks.to_str().unwrap(),
            "--sigma-m",
            "0.05,0.05,0.07",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let p = Project::load(&dir.join("project.toml")).unwrap();
    assert_eq!(
        p.cameras.len(),
        1,
        "one physical camera, the median of the per-image estimates"
    );
    for c in &p.cameras {
        assert!((c.c_mm - 150.0).abs() < 1e-9 && c.x0_mm.abs() < 1e-12 && c.y0_mm.abs() < 1e-12);
    }
    assert_native_dt(p, &dir, d.path());
}

#[test]
fn the_real_opensfm_berlin_reconstruction_reads_with_its_conventions() {
    let dir = root().join("fixtures/opensfm");
    let m = syncal::io::sfm::opensfm::read(&dir.join("reconstruction.json")).unwrap();
    assert_eq!((m.cameras.len(), m.images.len()), (1, 3));
    // perspective, focal 0.8696658484855359 of max(3264, 2448): RADIAL at the image centre.
    let c = &m.cameras[&1];
    assert_eq!(
        (c.model.kind().name(), c.width, c.height),
        ("RADIAL", 3264, 2448)
    );
    assert_eq!(
        c.model.params(),
        vec![
            0.8696658484855359 * 3264.0,
            1632.0,
            1224.0,
            0.08851464962037196,
            -0.2324428377906099
        ]
    );
    // Tie observations: the tracks.csv rows of reconstructed tracks.
    let rec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("reconstruction.json")).unwrap())
            .unwrap();
    let points = rec[0]["points"].as_object().unwrap();
    let tracks = std::fs::read_to_string(dir.join("tracks.csv")).unwrap();
    let want = tracks
        .lines()
        .skip(1)
        .filter(|l| points.contains_key(l.split('\t').nth(1).unwrap()))
        .count();
    assert_eq!(m.images.iter().map(|i| i.points.len()).sum::<usize>(), want);
    // Ground control: "0" and "3" surveyed, "1" not; "0" in 02.jpg at (−0.015689, −0.0625362)
    // of 3264 from the centre → corner-origin pixels.
    assert_eq!(m.named_points.len(), 3);
    let g0 = &m.named_points[0];
    assert_eq!(
        g0.surveyed,
        Some(syncal::io::sfm::model::Surveyed::Wgs84([
            52.51926834404209,
            13.400703631118825,
            14.946108041331172
        ]))
    );
    assert_eq!(g0.observations[0].0, "02.jpg");
    assert!((g0.observations[0].1 - (1632.0 - 0.015689 * 3264.0)).abs() < 1e-9);
    assert!((g0.observations[0].2 - (1224.0 - 0.0625362 * 3264.0)).abs() < 1e-9);
    assert!(m.named_points[1].surveyed.is_none());
}

/// The example block as an OpenSfM reconstruction written here: one perspective camera
/// (focal 12500/19167, no distortion), shots `<id>.tif`, the tie points as tracks in
/// normalised coordinates, the GCPs in ground_control_points.json (WGS84).
fn opensfm_example(dir: &Path) -> PathBuf {
    use serde_json::json;
    let ex = root().join("fixtures/example-project");
    let images = read_images(&ex.join("images.csv")).unwrap();
    let points = read_points(&ex.join("points.csv")).unwrap();
    let obs = read_image_points(&ex.join("image_points.csv")).unwrap();
    let frame = MappingFrame::new(Geodetic::from_deg(45.19, 9.16, 120.0));
    let size = 19167.0;
    let norm = |o: &syncal::block::tables::ImagePointRow| {
        let ImageCoordinates::Mm { x, y } = o.coordinates else {
            panic!("mm")
        };
        (x / 0.012 / size, -y / 0.012 / size)
    };
    let kind = |id: &str| {
        points
            .iter()
            .find(|p| p.point_id == id)
            .unwrap()
            .kind
            .as_str()
    };
    let mut tracks = String::from("OPENSFM_TRACKS_VERSION_v2\n");
    let mut pts = serde_json::Map::new();
    for (k, o) in obs
        .iter()
        .enumerate()
        .filter(|(_, o)| kind(&o.point_id) == "tie")
    {
        let (x, y) = norm(o);
        tracks += &format!(
            "{}.tif\t{}\t{k}\t{x:.12}\t{y:.12}\t0.001\t0\t0\t0\t-1\t-1\n",
            o.image_id, o.point_id
        );
        pts.insert(
            o.point_id.clone(),
            json!({"coordinates": [0.0, 0.0, 0.0], "color": [0, 0, 0]}),
        );
    }
    let shots: serde_json::Map<String, serde_json::Value> = images
        .iter()
        .map(|i| {
            (
                format!("{}.tif", i.image_id),
                json!({"camera": "cam", "rotation": [0, 0, 0], "translation": [0, 0, 0]}),
            )
        })
        .collect();
    let rec = json!([{
        "cameras": {"cam": {"projection_type": "perspective", "width": 19167, "height": 19167, "focal": 12500.0 / size, "k1": 0.0, "k2": 0.0}},
        "shots": shots, "points": pts
    }]);
    let gcps: Vec<serde_json::Value> = points
        .iter()
        .filter(|p| p.kind.as_str() == "gcp")
        .map(|p| {
            let c = p.coords_m.unwrap();
            let g = frame.map_to_geodetic(&nalgebra::Vector3::new(c[0], c[1], c[2]));
            let o: Vec<serde_json::Value> = obs
                .iter()
                .filter(|o| o.point_id == p.point_id)
                .map(|o| {
                    let (x, y) = norm(o);
                    json!({"shot_id": format!("{}.tif", o.image_id), "projection": [x, y]})
                })
                .collect();
            json!({"id": p.point_id, "position": {"latitude": g.lat_rad.to_degrees(), "longitude": g.lon_rad.to_degrees(), "altitude": g.h_m}, "observations": o})
        })
        .collect();
    std::fs::write(dir.join("reconstruction.json"), rec.to_string()).unwrap();
    std::fs::write(dir.join("tracks.csv"), tracks).unwrap();
    std::fs::write(
        dir.join("ground_control_points.json"),
        json!({"points": gcps}).to_string(),
    )
    .unwrap();
    dir.join("reconstruction.json")
}

#[test]
fn an_opensfm_export_of_the_example_block_imports_to_the_native_dt() {
    let d = tempfile::tempdir().unwrap();
    let rec = opensfm_example(d.path());
    let checks = d.path().join("checks.txt");
    gcp_list("check", &checks, 19167.0 / 2.0);
    let dir = d.path().join("project");
    let o = import(
        "opensfm",
        &rec,
        &dir,
        &[
            "--checkpoints",
            checks.to_str().unwrap(),
            "--sigma-m",
            "0.05,0.05,0.07",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let pts = read_points(&dir.join("points.csv")).unwrap();
    let count = |k: &str| pts.iter().filter(|p| p.kind.as_str() == k).count();
    assert_eq!((count("tie"), count("gcp"), count("check")), (58, 6, 4));
    let p = Project::load(&dir.join("project.toml")).unwrap();
    assert_native_dt(p, &dir, d.path());
}

#[test]
fn colmap_poses_in_the_mapping_frame_are_the_true_exterior_orientations() {
    // make_fixture.py posed each image at its true EO (truth.json); COLMAP's own projection
    // of the true tie points with those poses matches the measurements (0.49 px median, the
    // measurement noise). Read back as EO observations they must be the truth again.
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("p");
    let o = import(
        "colmap",
        &root().join("fixtures/colmap/example-binary"),
        &dir,
        &[
            "--model-frame",
            "map",
            "--eo-sigmas",
            "0.05,0.05,0.05,5,5,5",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let eo = syncal::io::project::tables::read_eo_observations(&dir.join("eo_observations.csv"))
        .unwrap();
    let truth: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("fixtures/example-project/truth.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(eo.len(), 12);
    for t in truth["images"].as_array().unwrap() {
        let row = eo
            .iter()
            .find(|r| r.image_id == t["image_id"].as_str().unwrap())
            .unwrap();
        for k in 0..3 {
            assert!(
                (row.values[k] - t["x_m"][k].as_f64().unwrap()).abs() < 1e-6,
                "{} x",
                row.image_id
            );
            assert!(
                (row.values[3 + k] - t["omega_phi_kappa_deg"][k].as_f64().unwrap()).abs() < 1e-9,
                "{} angle {k}",
                row.image_id
            );
        }
        assert_eq!(row.sigmas, [0.05, 0.05, 0.05, 5.0, 5.0, 5.0]);
    }
    let p = Project::load(&dir.join("project.toml")).unwrap();
    assert!(p.files.eo_observations.is_some());
}

/// The numbers of the text of every `<tag>` in an XML text, in order.
fn xml_numbers(text: &str, tag: &str) -> Vec<Vec<f64>> {
    let (open, close) = (format!("<{tag}>"), format!("</{tag}>"));
    text.split(&open)
        .skip(1)
        .map(|s| {
            s.split(&close)
                .next()
                .unwrap()
                .split_whitespace()
                .map(|v| v.parse().unwrap())
                .collect()
        })
        .collect()
}

#[test]
fn the_real_micmac_orientations_reproject_their_own_check_points() {
    // fixtures/micmac: MicMac's own test block (4 Pentax K5 images, ModRad with 4 terms).
    let ori = root().join("fixtures/micmac/Ori-Ground_mm3d");
    let mut m = syncal::io::sfm::micmac::read(&ori).unwrap();
    assert_eq!(m.images.len(), 4);
    assert_eq!(m.cameras.len(), 1, "one AutoCal shared by the four");
    let cam = &m.cameras[&1];
    assert_eq!(
        (cam.model.kind().name(), cam.width, cam.height),
        ("RADIAL", 1728, 1152)
    );
    assert_eq!(
        &cam.model.params()[..3],
        &[
            2112.04115765381403,
            856.865441648138244,
            577.614006671525772
        ]
    );
    assert!(
        m.notes.iter().any(|n| n.contains("4 radial terms fitted")),
        "{:?}",
        m.notes
    );
    // Every <Verif> <Appuis> of the orientation files (terrain point → its pixel, as MicMac
    // computed them with its own 4-term model) reprojects through the imported camera and
    // pose within 0.05 px (the largest difference of the two-term fit is 0.024 px).
    let syncal::io::sfm::model::CameraModel::Radial { f, cx, cy, k1, k2 } = cam.model else {
        panic!("a RADIAL camera: {:?}", cam.model)
    };
    let mut worst: f64 = 0.0;
    let mut n = 0;
    for im in &m.images {
        let text =
            std::fs::read_to_string(ori.join(format!("Orientation-{}.xml", im.name))).unwrap();
        let [w, x, y, z] = im.q_wxyz;
        let r = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        for (px, ter) in xml_numbers(&text, "Im")
            .iter()
            .zip(xml_numbers(&text, "Ter"))
        {
            let p =
                r * nalgebra::Vector3::new(ter[0], ter[1], ter[2]) + nalgebra::Vector3::from(im.t);
            let (u, v) = (p.x / p.z, p.y / p.z);
            let r2 = u * u + v * v;
            let d = 1.0 + k1 * r2 + k2 * r2 * r2;
            let (col, row) = (f * u * d + cx, f * v * d + cy);
            worst = worst.max((col - px[0]).hypot(row - px[1]));
            n += 1;
        }
    }
    println!("MicMac Verif points: {n}, largest reprojection difference {worst:.4} px");
    assert_eq!(n, 40);
    assert!(worst < 0.05, "{worst}");
    // One pose by hand from Orientation-IMGP4167.JPG.xml: C = −Rᵀ t.
    let im = &m.images[0];
    assert_eq!(im.name, "IMGP4167.JPG");
    let [w, x, y, z] = im.q_wxyz;
    let r = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
    let c = -(r.inverse() * nalgebra::Vector3::from(im.t));
    assert!(
        (c - nalgebra::Vector3::new(
            5.20448828567060851,
            1.49496779535545343,
            2.11770763380631921
        ))
        .norm()
            < 1e-12
    );
    // Row 1 of CodageMatr is camera → world: R_cam_from_world column 1.
    let r_wc = r.inverse().to_rotation_matrix().into_inner();
    assert!(
        (r_wc[(0, 0)] + 0.162381354909888115).abs() < 1e-12
            && (r_wc[(0, 2)] + 0.981945406723336411).abs() < 1e-12
    );
    // The ground points and measurements.
    let mm = root().join("fixtures/micmac");
    syncal::io::sfm::micmac::add_ground(
        &mut m,
        Some(&mm.join("Ground-Pts3D.xml")),
        Some(&mm.join("GroundMeasure.xml")),
    )
    .unwrap();
    assert_eq!(
        m.named_points.len(),
        10,
        "9 surveyed + u-of-You, measured only"
    );
    assert_eq!(
        m.named_points
            .iter()
            .filter(|p| p.surveyed.is_some())
            .count(),
        9
    );
    let obs: usize = m.named_points.iter().map(|p| p.observations.len()).sum();
    assert_eq!(obs, 19);
    let p = m.named_points.iter().find(|p| p.id == "I-of-I").unwrap();
    assert_eq!(
        p.surveyed,
        Some(syncal::io::sfm::model::Surveyed::World([
            0.754045221758523621,
            0.496427193197002514,
            0.431416432371162006
        ]))
    );
    assert_eq!(p.sigma_m, Some([1.0, 1.0, 1.0]));
    assert_eq!(
        p.observations[0],
        (
            "IMGP4170.JPG".into(),
            452.278142467572422,
            808.192805895297056
        )
    );
}

#[test]
fn micmac_poses_and_ground_points_placed_by_a_crs_become_eo_and_gcps() {
    // The real block's local metric frame taken as a transverse Mercator plane at the example
    // project's origin (its scale is 1 there): a georeferenced MicMac block in a CRS.
    let d = tempfile::tempdir().unwrap();
    let ex = root().join("fixtures/example-project");
    let exposures = d.path().join("exposures.csv");
    let mut text = std::fs::read_to_string(ex.join("exposures.csv")).unwrap();
    for (k, name) in [
        "IMGP4167.JPG",
        "IMGP4168.JPG",
        "IMGP4169.JPG",
        "IMGP4170.JPG",
    ]
    .iter()
    .enumerate()
    {
        text = text.replace(&format!("\nIMG_000{},", k + 1), &format!("\n{name},"));
    }
    std::fs::write(&exposures, text).unwrap();
    let mm = root().join("fixtures/micmac");
    let dir = d.path().join("project");
    let crs = "+proj=tmerc +lat_0=45.19 +lon_0=9.16 +k=1 +x_0=0 +y_0=0 +ellps=WGS84 +units=m";
    let o = syncal(&[
        "import",
        "micmac",
        mm.join("Ori-Ground_mm3d").to_str().unwrap(),
        "--exposures",
        exposures.to_str().unwrap(),
        "--pixel-mm",
        "0.0048",
        "--micmac-points",
        mm.join("Ground-Pts3D.xml").to_str().unwrap(),
        "--micmac-measures",
        mm.join("GroundMeasure.xml").to_str().unwrap(),
        "--model-frame",
        "crs",
        "--crs",
        crs,
        "--eo-sigmas",
        "0.01,0.01,0.01,10,10,10",
        "-o",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let eo = syncal::io::project::tables::read_eo_observations(&dir.join("eo_observations.csv"))
        .unwrap();
    assert_eq!(eo.len(), 4);
    let e = eo.iter().find(|e| e.image_id == "IMGP4167.JPG").unwrap();
    // A few metres from the projection's origin the plane is the ENU frame there to a few µm
    // (heights are ellipsoidal: U = z − 120 m), and grid north is true north.
    let want = [
        5.20448828567060851,
        1.49496779535545343,
        2.11770763380631921 - 120.0,
    ];
    for (k, w) in want.iter().enumerate() {
        assert!(
            (e.values[k] - w).abs() < 1e-4,
            "{k}: {} vs {w}",
            e.values[k]
        );
    }
    // ω φ κ of R = CodageMatr · diag(1, −1, −1) (MicMac's camera y down, z forward → ours).
    let l = [
        [
            -0.162381354909888115,
            0.0970335704412158828,
            -0.981945406723336411,
        ],
        [
            0.0383177901210033506,
            0.99502246827372054,
            0.091989317807644036,
        ],
        [
            0.985983794257223933,
            -0.022688627942266542,
            -0.165291208550925994,
        ],
    ];
    let r = nalgebra::Matrix3::from_fn(|i, j| l[i][j] * if j == 0 { 1.0 } else { -1.0 });
    // The camera looks nearly horizontal (φ ≈ 80°): compare matrices, not angles. They differ
    // by the tilt of the local vertical over the 5.6 m from the origin (5.6 m / 6378 km ≈ 0.9
    // µrad): the CRS axes at the centre are the ENU axes there.
    let [o, f, k] = [e.values[3], e.values[4], e.values[5]].map(f64::to_radians);
    let got = syncal::frames::OmegaPhiKappa::new(o, f, k).matrix();
    let angle = nalgebra::Rotation3::from_matrix_unchecked(got.transpose() * r).angle();
    assert!(angle < 1.5e-6, "{angle}");
    let points = read_points(&dir.join("points.csv")).unwrap();
    assert_eq!(
        points.iter().filter(|p| p.kind.as_str() == "gcp").count(),
        9
    );
    assert_eq!(
        points.len(),
        10,
        "u-of-You is measured, not surveyed: a tie point"
    );
    let ips = read_image_points(&dir.join("image_points.csv")).unwrap();
    assert_eq!(ips.len(), 19);
    let p = Project::load(&dir.join("project.toml")).unwrap();
    assert!((p.cameras[0].c_mm - 2112.04115765381403 * 0.0048).abs() < 1e-9);
    // Without a frame for the model's world the surveyed points are only tie points, and EO
    // observations are refused.
    let o = syncal(&[
        "import",
        "micmac",
        mm.join("Ori-Ground_mm3d").to_str().unwrap(),
        "--exposures",
        exposures.to_str().unwrap(),
        "--pixel-mm",
        "0.0048",
        "--eo-sigmas",
        "0.01,0.01,0.01,10,10,10",
        "-o",
        d.path().join("p2").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--model-frame"));
}

/// The example block as a MicMac Ori folder written here: one AutoCal (F = 12500 px, PP at
/// the centre of a 19167-px image, no distortion), one Orientation per image (poses unused),
/// the GCPs in Ground-Pts3D.xml (mapping-frame coordinates) and every measurement in
/// GroundMeasure.xml (check and tie points unsurveyed).
fn micmac_example(dir: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let ex = root().join("fixtures/example-project");
    let images = read_images(&ex.join("images.csv")).unwrap();
    let points = read_points(&ex.join("points.csv")).unwrap();
    let obs = read_image_points(&ex.join("image_points.csv")).unwrap();
    let ori = dir.join("Ori-Example");
    std::fs::create_dir_all(&ori).unwrap();
    std::fs::write(ori.join("AutoCal_Foc-150000_Cam-Sim.xml"), "<?xml version=\"1.0\" ?>\n<ExportAPERO><CalibrationInternConique><KnownConv>eConvApero_DistM2C</KnownConv><PP>9583.5 9583.5</PP><F>12500</F><SzIm>19167 19167</SzIm><CalibDistortion><ModRad><CDist>9583.5 9583.5</CDist></ModRad></CalibDistortion></CalibrationInternConique></ExportAPERO>\n").unwrap();
    for im in &images {
        // FileInterne names another folder (MicMac's stored path): resolved by file name.
        std::fs::write(ori.join(format!("Orientation-{}.tif.xml", im.image_id)), "<?xml version=\"1.0\" ?>\n<ExportAPERO><OrientationConique><OrIntImaM2C><I00>0 0</I00><V10>1 0</V10><V01>0 1</V01></OrIntImaM2C><TypeProj>eProjStenope</TypeProj><FileInterne>Ori-Old/AutoCal_Foc-150000_Cam-Sim.xml</FileInterne><Externe><Centre>0 0 1000</Centre><ParamRotation><CodageMatr><L1>1 0 0</L1><L2>0 -1 0</L2><L3>0 0 -1</L3></CodageMatr></ParamRotation></Externe></OrientationConique></ExportAPERO>\n").unwrap();
    }
    let mut gp = String::from("<?xml version=\"1.0\" ?>\n<DicoAppuisFlottant>\n");
    for p in points.iter().filter(|p| p.kind.as_str() == "gcp") {
        let (c, s) = (p.coords_m.unwrap(), p.sigma_m.unwrap());
        gp += &format!("<OneAppuisDAF><Pt>{} {} {}</Pt><NamePt>{}</NamePt><Incertitude>{} {} {}</Incertitude></OneAppuisDAF>\n", c[0], c[1], c[2], p.point_id, s[0], s[1], s[2]);
    }
    gp += "</DicoAppuisFlottant>\n";
    let mut gm = String::from("<?xml version=\"1.0\" ?>\n<SetOfMesureAppuisFlottants>\n");
    for im in &images {
        gm += &format!(
            "<MesureAppuiFlottant1Im><NameIm>{}.tif</NameIm>\n",
            im.image_id
        );
        for o in obs.iter().filter(|o| o.image_id == im.image_id) {
            let ImageCoordinates::Mm { x, y } = o.coordinates else {
                panic!("mm")
            };
            gm += &format!(
                "<OneMesureAF1I><NamePt>{}</NamePt><PtIm>{:.9} {:.9}</PtIm></OneMesureAF1I>\n",
                o.point_id,
                9583.5 + x / 0.012,
                9583.5 - y / 0.012
            );
        }
        gm += "</MesureAppuiFlottant1Im>\n";
    }
    gm += "</SetOfMesureAppuisFlottants>\n";
    let (pts, ms) = (dir.join("Ground-Pts3D.xml"), dir.join("GroundMeasure.xml"));
    std::fs::write(&pts, gp).unwrap();
    std::fs::write(&ms, gm).unwrap();
    (ori, pts, ms)
}

#[test]
fn a_micmac_export_of_the_example_block_imports_to_the_native_dt() {
    let d = tempfile::tempdir().unwrap();
    let (ori, pts, ms) = micmac_example(d.path());
    let dir = d.path().join("project");
    let o = import(
        "micmac",
        &ori,
        &dir,
        &[
            "--micmac-points",
            pts.to_str().unwrap(),
            "--micmac-measures",
            ms.to_str().unwrap(),
            "--model-frame",
            "map",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let p = Project::load(&dir.join("project.toml")).unwrap();
    let c = &p.cameras[0];
    assert!((c.c_mm - 150.0).abs() < 1e-9 && c.x0_mm.abs() < 1e-12 && c.y0_mm.abs() < 1e-12);
    assert_native_dt(p, &dir, d.path());
}

/// A simulated block (pavia, 10 Hz log) written by `syncal simulate` into `dir`, and its
/// EO-only project (the simulator's EO observations with σ's, no image measurements), with
/// `centres_only` the angle columns emptied.
fn eo_only_block(dir: &Path, centres_only: bool) -> PathBuf {
    let o = syncal(&[
        "simulate",
        "--preset",
        "pavia",
        "--set",
        "rate_hz=10",
        "--set",
        "seed=5",
        "-o",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut p = Project::load(&dir.join("project.toml")).unwrap();
    p.files.image_points = None;
    p.files.points = None;
    p.files.eo_observations = Some(dir.join("eo_observations.csv"));
    if centres_only {
        let eo =
            syncal::io::project::tables::read_eo_observations(&dir.join("eo_observations.csv"))
                .unwrap();
        let rows: Vec<_> = eo
            .into_iter()
            .map(|r| syncal::block::tables::EoObservationRow {
                attitude: false,
                ..r
            })
            .collect();
        syncal::io::project::tables::write_eo_observations(&dir.join("eo_observations.csv"), &rows)
            .unwrap();
    }
    let path = dir.join("eo_only.toml");
    std::fs::write(&path, p.to_toml().unwrap()).unwrap();
    path
}

/// The block's EO observations as an EO table in UTM 32N (ellipsoidal heights): E, N, h and
/// ω φ κ about the grid axes at each centre, named `<id>.jpg`, with a GPS-time column, the
/// header `header` (its columns in this order: name, x, y, z, ω, φ, κ, σ x y z, σ ω φ κ mdeg,
/// time).
fn eo_table_utm(block: &Path, out: &Path, header: &str, rename: impl Fn(&str) -> String) {
    use syncal::frames::crs::{Crs, Heights, Place};
    let eo = syncal::io::project::tables::read_eo_observations(&block.join("eo_observations.csv"))
        .unwrap();
    let ex = syncal::io::project::exposures::read(&block.join("exposures.csv")).unwrap();
    let crs = Crs::parse("EPSG:32632").unwrap();
    let place = Place {
        crs: &crs,
        heights: &Heights::Ellipsoidal,
        map: &ex.frame,
    };
    let mut text = format!("{header}\n");
    let epoch0 = syncal::frames::GpsTime::EPOCH;
    for r in &eo {
        let v = r.values;
        let enh = place
            .from_map(&nalgebra::Vector3::new(v[0], v[1], v[2]))
            .unwrap();
        let angles = if r.attitude {
            let r_map = syncal::frames::OmegaPhiKappa::new(
                v[3].to_radians(),
                v[4].to_radians(),
                v[5].to_radians(),
            )
            .matrix();
            let g = syncal::frames::OmegaPhiKappa::from_matrix(
                &(place.map_from_axes(enh).unwrap().transpose() * r_map),
            );
            let s = r.sigmas;
            format!(
                "{:.10},{:.10},{:.10},{},{},{}",
                g.omega_rad.to_degrees(),
                g.phi_rad.to_degrees(),
                g.kappa_rad.to_degrees(),
                s[3],
                s[4],
                s[5]
            )
        } else {
            ",,,,,".into()
        };
        let t = ex
            .rows
            .iter()
            .find(|e| e.image_id == r.image_id)
            .unwrap()
            .epoch
            .seconds_since(epoch0);
        text += &format!(
            "{},{:.6},{:.6},{:.6},{angles},{},{},{},{:.6}\n",
            rename(&r.image_id),
            enh[0],
            enh[1],
            enh[2],
            r.sigmas[0],
            r.sigmas[1],
            r.sigmas[2],
            t + 0.01
        );
    }
    std::fs::write(out, text).unwrap();
}

const EO_HEADER: &str = "name,easting,northing,height,omega,phi,kappa,sigma_omega_mdeg,sigma_phi_mdeg,sigma_kappa_mdeg,sigma_x,sigma_y,sigma_z,t_gps_s";

/// Imports an EO table into `dir` with the block's exposures; with the native project's
/// cameras, settings and σ's, the Δt and σΔt of both (1e-6 relative).
fn eo_table_dt(
    block: &Path,
    native: &Path,
    table: &Path,
    format: &str,
    dir: &Path,
    extra: &[&str],
) -> (f64, f64, f64, f64, String) {
    let mut args = vec![
        "import",
        format,
        table.to_str().unwrap(),
        "--exposures",
        block
            .join("exposures.csv")
            .to_str()
            .unwrap()
            .to_string()
            .leak(),
        "--crs",
        "EPSG:32632",
        "-o",
        dir.to_str().unwrap(),
    ];
    args.extend(extra);
    let o = syncal(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let nat = Project::load(native).unwrap();
    let mut p = Project::load(&dir.join("project.toml")).unwrap();
    p.cameras = nat.cameras.clone();
    p.adjustment = nat.adjustment.clone();
    p.sigmas = nat.sigmas.clone();
    std::fs::write(dir.join("project.toml"), p.to_toml().unwrap()).unwrap();
    let (a, sa) = dt(native, &dir.join("out-native"));
    let (b, sb) = dt(&dir.join("project.toml"), &dir.join("out-import"));
    (
        a,
        sa,
        b,
        sb,
        String::from_utf8_lossy(&o.stdout).into_owned(),
    )
}

#[test]
fn an_eo_table_in_utm_imports_to_the_native_dt_with_and_without_attitudes() {
    for centres_only in [false, true] {
        let d = tempfile::tempdir().unwrap();
        let block = d.path().join("block");
        let native = eo_only_block(&block, centres_only);
        let table = d.path().join("eo.csv");
        eo_table_utm(
            &block,
            &table,
            EO_HEADER
                .replace(
                    "sigma_omega_mdeg,sigma_phi_mdeg,sigma_kappa_mdeg,sigma_x,sigma_y,sigma_z",
                    "sigma_x,sigma_y,sigma_z,sigma_omega_mdeg,sigma_phi_mdeg,sigma_kappa_mdeg",
                )
                .as_str(),
            |id| format!("{id}.jpg"),
        );
        // (the writer puts the angle σ's before the position σ's: name them so)
        let text = std::fs::read_to_string(&table).unwrap().replacen(
            "sigma_x,sigma_y,sigma_z,sigma_omega_mdeg,sigma_phi_mdeg,sigma_kappa_mdeg",
            "sigma_omega_mdeg,sigma_phi_mdeg,sigma_kappa_mdeg,sigma_x,sigma_y,sigma_z",
            1,
        );
        std::fs::write(&table, text).unwrap();
        let dir = d.path().join("project");
        let (a, sa, b, sb, _) = eo_table_dt(&block, &native, &table, "eo-csv", &dir, &[]);
        println!("EO table in UTM 32N (centres only: {centres_only}): Δt {b} ± {sb} ms, native {a} ± {sa} ms");
        assert!(((b - a) / a).abs() < 1e-6, "{b} vs {a}");
        assert!(((sb - sa) / sa).abs() < 1e-6, "{sb} vs {sa}");
        let eo =
            syncal::io::project::tables::read_eo_observations(&dir.join("eo_observations.csv"))
                .unwrap();
        assert!(eo.iter().all(|r| r.attitude != centres_only));
        // [block] crs = the import's: the adjusted EO is also written in UTM 32N, next to
        // the observed table (adjusted − observed: the EO residuals, centimetres; the angles
        // of the centres-only case come from the INS attitude through the boresight).
        let p = Project::load(&dir.join("project.toml")).unwrap();
        assert_eq!(p.block.crs.as_deref(), Some("EPSG:32632"));
        let out = std::fs::read_to_string(dir.join("out-import/eo_crs.csv")).unwrap();
        let given = std::fs::read_to_string(&table).unwrap();
        assert!(
            out.starts_with("image_id,easting_m,northing_m,height_m,omega_deg"),
            "{out}"
        );
        assert_eq!(out.lines().count(), given.lines().count());
        for (o, g) in out.lines().skip(1).zip(given.lines().skip(1)) {
            let (o, g): (Vec<&str>, Vec<&str>) = (o.split(',').collect(), g.split(',').collect());
            assert_eq!(format!("{}.jpg", o[0]), g[0]);
            for k in 1..4 {
                let (a, b): (f64, f64) = (o[k].parse().unwrap(), g[k].parse().unwrap());
                assert!((a - b).abs() < 0.2, "{k}: {a} vs {b}");
            }
            for k in 4..7 {
                let a: f64 = o[k].parse().unwrap();
                if let Ok(b) = g[k].parse::<f64>() {
                    assert!((a - b).abs() < 0.01, "{k}: {a} vs {b}");
                }
            }
        }
        if centres_only {
            continue;
        }
        // The same images found by position (names that match nothing) and by time.
        let by_name = std::fs::read_to_string(dir.join("images.csv")).unwrap();
        let renamed = d.path().join("renamed.csv");
        std::fs::copy(&table, &renamed).unwrap();
        let text = std::fs::read_to_string(&renamed)
            .unwrap()
            .replace("IMG_", "photo-");
        std::fs::write(&renamed, text).unwrap();
        for (how, tol) in [("position", "5"), ("time", "0.1")] {
            let out = d.path().join(format!("by-{how}"));
            let o = syncal(&[
                "import",
                "eo-csv",
                renamed.to_str().unwrap(),
                "--exposures",
                block.join("exposures.csv").to_str().unwrap(),
                "--crs",
                "EPSG:32632",
                "--match",
                how,
                "--match-tolerance",
                tol,
                "-o",
                out.to_str().unwrap(),
            ]);
            assert!(
                o.status.success(),
                "{how}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            assert_eq!(
                std::fs::read_to_string(out.join("images.csv")).unwrap(),
                by_name,
                "{how}"
            );
        }
        // A camera clock 47.3 s off, and one image's time 0.3 s off its exposure: the clock
        // offset is found, and the odd image (beyond the 0.1 s gate) is listed and left out.
        let clocked = d.path().join("clocked.csv");
        let text: String = std::fs::read_to_string(&renamed)
            .unwrap()
            .lines()
            .enumerate()
            .map(|(k, l)| {
                if k == 0 {
                    return format!("{l}\n");
                }
                let (head, t) = l.rsplit_once(',').unwrap();
                let t: f64 = t.parse().unwrap();
                let odd = if head.starts_with("photo-0001.jpg") {
                    0.3
                } else {
                    0.0
                };
                format!("{head},{:.6}\n", t + 47.3 + odd)
            })
            .collect();
        std::fs::write(&clocked, text).unwrap();
        let exposures = block.join("exposures.csv");
        let by_time = |extra: &[&str], out: &str| {
            let mut args = vec![
                "import",
                "eo-csv",
                clocked.to_str().unwrap(),
                "--exposures",
                exposures.to_str().unwrap(),
                "--crs",
                "EPSG:32632",
                "--match",
                "time",
                "--match-tolerance",
                "0.1",
            ];
            args.extend_from_slice(extra);
            let out = d.path().join(out);
            args.extend_from_slice(&["-o", out.to_str().unwrap()]);
            let o = syncal(&args);
            (o, out)
        };
        let (o, out) = by_time(&[], "clocked");
        let said = String::from_utf8_lossy(&o.stdout);
        assert!(
            o.status.success()
                && said.contains("camera clock +47.3")
                && said.contains("1 without an exposure (photo-0001.jpg)")
                && said.contains("left out"),
            "{said} {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let imported = std::fs::read_to_string(out.join("images.csv")).unwrap();
        assert_eq!(imported.lines().count() + 1, by_name.lines().count());
        let (o, _) = by_time(&["--all-paired"], "x");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success()
                && e.contains("without an exposure")
                && e.contains("photo-0001.jpg")
                && e.contains("by time within 0.1 s")
                && e.contains("--all-paired"),
            "{e}"
        );
        // By name, the renamed images match nothing: listed.
        let o = syncal(&[
            "import",
            "eo-csv",
            renamed.to_str().unwrap(),
            "--exposures",
            block.join("exposures.csv").to_str().unwrap(),
            "--crs",
            "EPSG:32632",
            "--match",
            "name",
            "-o",
            d.path().join("y").to_str().unwrap(),
        ]);
        assert!(String::from_utf8_lossy(&o.stderr).contains("photo-0001.jpg"));
        // --match auto (the default) finds them by their times.
        let o = syncal(&[
            "import",
            "eo-csv",
            renamed.to_str().unwrap(),
            "--exposures",
            block.join("exposures.csv").to_str().unwrap(),
            "--crs",
            "EPSG:32632",
            "-o",
            d.path().join("auto").to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(
            std::fs::read_to_string(d.path().join("auto/images.csv")).unwrap(),
            by_name
        );
    }
}

#[test]
fn a_metashape_reference_export_reads_its_commented_header_and_estimated_columns() {
    let d = tempfile::tempdir().unwrap();
    let block = d.path().join("block");
    let native = eo_only_block(&block, false);
    let table = d.path().join("cameras.txt");
    // Metashape's layout: a "# Cameras" line, the header as a comment, reference columns
    // (here rubbish: the estimated ones are read) then X_est …
    eo_table_utm(&block, &table, "x", |id| format!("{id}.JPG"));
    let body: String = std::fs::read_to_string(&table)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            format!(
                "{},0,0,0,{},{},{},{},{},{},{},{},{},{},{},{}\n",
                f[0], f[10], f[11], f[12], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8], f[9]
            )
        })
        .collect();
    let header = "# Cameras (131)\n#Label,X/Easting,Y/Northing,Z/Altitude,X_accuracy,Y_accuracy,Z_accuracy,X_est,Y_est,Z_est,Omega_est,Phi_est,Kappa_est,Omega_accuracy_mdeg,Phi_accuracy_mdeg,Kappa_accuracy_mdeg\n";
    std::fs::write(&table, format!("{header}{body}")).unwrap();
    let dir = d.path().join("project");
    let (a, _, b, _, said) = eo_table_dt(&block, &native, &table, "metashape", &dir, &[]);
    assert!(((b - a) / a).abs() < 1e-6, "{b} vs {a}");
    assert!(
        said.contains("estimated values"),
        "the note says which columns were read: {said}"
    );
}

#[test]
fn yaw_pitch_roll_follow_metashapes_camera_convention() {
    // (0, 0, 0): looking down, image top to north; yaw 30: top 30° east of north; pitch 90:
    // looking horizontally north.
    let d = tempfile::tempdir().unwrap();
    let t = d.path().join("ypr.csv");
    std::fs::write(
        &t,
        "label,x,y,z,yaw,pitch,roll\nA.jpg,0,0,0,0,0,0\nB.jpg,0,0,0,30,0,0\nC.jpg,0,0,0,0,90,0\n",
    )
    .unwrap();
    let table = syncal::io::project::exposures::read(
        &root().join("fixtures/example-project/exposures.csv"),
    )
    .unwrap();
    let opts = syncal::io::sfm::import::ImportOptions {
        world: Some(syncal::io::sfm::import::ModelFrame::Map),
        eo_sigmas: Some([1.0; 6]),
        exposures: Path::new("x"),
        pixel_mm: None,
        ground: Vec::new(),
        frame: None,
        matching: syncal::io::sfm::import::Matching::Name,
        max_offset_s: None,
        all_paired: false,
        measurements: Vec::new(),
    };
    let eo = syncal::io::sfm::eo_table::read(&t).unwrap();
    let m = syncal::io::sfm::import::model_of_eo_table(
        &t,
        &eo,
        &syncal::frames::MappingFrame::new(table.frame.origin),
        &opts,
    )
    .unwrap();
    let ours = |k: usize| {
        // Back from COLMAP's pose to syncal's camera: R_c^l = R_cwᵀ diag(1, −1, −1).
        let [w, x, y, z] = m.images[k].q_wxyz;
        let r = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        r.inverse().to_rotation_matrix().into_inner()
            * nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, -1.0, -1.0))
    };
    let (up, top) = (nalgebra::Vector3::z(), nalgebra::Vector3::y());
    assert!((ours(0) * up - up).norm() < 1e-12 && (ours(0) * top - top).norm() < 1e-12);
    let t30 = ours(1) * top;
    assert!(
        (t30.x.atan2(t30.y).to_degrees() - 30.0).abs() < 1e-9,
        "{t30}"
    );
    // Pitch 90: the camera's back (z) points south, so it looks north.
    assert!((ours(2) * up - nalgebra::Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-12);
}

/// The example block as a Metashape cameras XML written here: one sensor (f = 12500 px,
/// 0.012 mm pixels, the principal point at the centre of a 19167-px image), the cameras at the
/// EO of `eo` (the native adjustment's eo.csv) in a chunk whose transform (rotation ECEF ← map,
/// translation the origin's ECEF, scale 2) makes the world geocentric, and every measurement
/// as a marker projection; the GCPs' references in EPSG:4326 with their σ's.
fn metashape_example(dir: &Path, eo: &Path) -> PathBuf {
    let ex = root().join("fixtures/example-project");
    let frame = MappingFrame::new(Geodetic::from_deg(45.19, 9.16, 120.0));
    let points = read_points(&ex.join("points.csv")).unwrap();
    let obs = read_image_points(&ex.join("image_points.csv")).unwrap();
    let r = frame.map_from_ecef().transpose();
    let t = frame.map_to_ecef(&nalgebra::Vector3::zeros());
    let flip = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, -1.0, -1.0));
    let mut x = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<document version=\"1.5.0\">\n  <chunk label=\"Chunk 1\" enabled=\"true\">\n");
    x += "    <sensors next_id=\"1\"><sensor id=\"0\" label=\"sim\" type=\"frame\"><resolution width=\"19167\" height=\"19167\"/><property name=\"pixel_width\" value=\"0.012\"/><property name=\"pixel_height\" value=\"0.012\"/><calibration type=\"frame\" class=\"adjusted\"><resolution width=\"19167\" height=\"19167\"/><f>12500</f><cx>0</cx><cy>0</cy></calibration></sensor></sensors>\n    <cameras next_id=\"99\">\n";
    let eo_text = std::fs::read_to_string(eo).unwrap();
    let mut ids = Vec::new();
    for (k, l) in eo_text.lines().skip(1).enumerate() {
        let f: Vec<&str> = l.split(',').collect();
        let v: Vec<f64> = f[1..7].iter().map(|s| s.parse().unwrap()).collect();
        let r_cl = syncal::frames::OmegaPhiKappa::new(
            v[3].to_radians(),
            v[4].to_radians(),
            v[5].to_radians(),
        )
        .matrix();
        let rc = r_cl * flip;
        let c = nalgebra::Vector3::new(v[0], v[1], v[2]) / 2.0;
        let m: Vec<String> = (0..4)
            .flat_map(|i| (0..4).map(move |j| (i, j)))
            .map(|(i, j)| match (i, j) {
                (3, 3) => "1".into(),
                (3, _) => "0".into(),
                (_, 3) => format!("{:.12}", c[i]),
                _ => format!("{:.15}", rc[(i, j)]),
            })
            .collect();
        x += &format!("      <camera id=\"{k}\" sensor_id=\"0\" label=\"{}.JPG\"><transform>{}</transform></camera>\n", f[0], m.join(" "));
        ids.push(f[0].to_string());
    }
    x += "      <camera id=\"98\" sensor_id=\"0\" label=\"unaligned.JPG\"/>\n    </cameras>\n    <markers>\n";
    let names: Vec<String> = {
        let mut v: Vec<String> = obs.iter().map(|o| o.point_id.clone()).collect();
        v.sort();
        v.dedup();
        v
    };
    for (k, n) in names.iter().enumerate() {
        let p = points.iter().find(|p| &p.point_id == n).unwrap();
        let reference = match (p.kind.as_str(), p.coords_m, p.sigma_m) {
            ("gcp", Some(c), Some(s)) => {
                let g = frame.map_to_geodetic(&nalgebra::Vector3::new(c[0], c[1], c[2]));
                format!("<reference x=\"{:.12}\" y=\"{:.12}\" z=\"{:.6}\" sx=\"{}\" sy=\"{}\" sz=\"{}\" enabled=\"true\"/>", g.lon_rad.to_degrees(), g.lat_rad.to_degrees(), g.h_m, s[0], s[1], s[2])
            }
            _ => String::new(),
        };
        x += &format!("      <marker id=\"{k}\" label=\"{n}\">{reference}</marker>\n");
    }
    x += "    </markers>\n    <frames next_id=\"1\"><frame id=\"0\"><markers>\n";
    for (k, n) in names.iter().enumerate() {
        x += &format!("      <marker marker_id=\"{k}\">");
        for o in obs.iter().filter(|o| &o.point_id == n) {
            let ImageCoordinates::Mm { x: xm, y: ym } = o.coordinates else {
                panic!("mm")
            };
            let cam = ids.iter().position(|i| *i == o.image_id).unwrap();
            x += &format!(
                "<location camera_id=\"{cam}\" pinned=\"true\" x=\"{:.9}\" y=\"{:.9}\"/>",
                9583.5 + xm / 0.012,
                9583.5 - ym / 0.012
            );
        }
        x += "<location camera_id=\"0\" pinned=\"false\" valid=\"0\"/></marker>\n";
    }
    x += "    </markers></frame></frames>\n    <reference>GEOGCS[\"WGS 84\",DATUM[\"World Geodetic System 1984\"]]</reference>\n";
    x += &format!(
        "    <transform><rotation locked=\"false\">{}</rotation><translation locked=\"false\">{:.6} {:.6} {:.6}</translation><scale locked=\"true\">2</scale></transform>\n  </chunk>\n</document>\n",
        (0..9).map(|k| format!("{:.15}", r[(k / 3, k % 3)])).collect::<Vec<_>>().join(" "),
        t.x, t.y, t.z
    );
    let p = dir.join("cameras.xml");
    std::fs::write(&p, x).unwrap();
    p
}

#[test]
fn a_metashape_cameras_xml_of_the_example_block_imports_to_its_eo_and_the_native_dt() {
    let d = tempfile::tempdir().unwrap();
    let ex = root().join("fixtures/example-project");
    let native = d.path().join("native");
    dt(&ex.join("project.toml"), &native);
    let xml = metashape_example(d.path(), &native.join("eo.csv"));
    // Poses through the chunk transform (geocentric world): the EO they were made from.
    let dir = d.path().join("with-eo");
    let o = syncal(&[
        "import",
        "metashape",
        xml.to_str().unwrap(),
        "--exposures",
        ex.join("exposures.csv").to_str().unwrap(),
        "--crs",
        "EPSG:4326",
        "--eo-sigmas",
        "0.1,0.1,0.1,10,10,10",
        "-o",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(said.contains("1 cameras not aligned"), "{said}");
    let eo = syncal::io::project::tables::read_eo_observations(&dir.join("eo_observations.csv"))
        .unwrap();
    let want: Vec<Vec<f64>> = std::fs::read_to_string(native.join("eo.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .skip(1)
                .take(6)
                .map(|v| v.parse().unwrap())
                .collect()
        })
        .collect();
    assert_eq!(eo.len(), 12);
    for (e, w) in eo.iter().zip(&want) {
        for (k, (a, b)) in e.values.iter().zip(w).enumerate() {
            let tol = if k < 3 { 1e-5 } else { 1e-8 };
            assert!((a - b).abs() < tol, "{} {k}: {a} vs {b}", e.image_id);
        }
    }
    // Without EO: the markers (GCPs surveyed in EPSG:4326, the rest ties) adjust to the
    // native Δt; the pixel size comes from the sensor.
    let dir = d.path().join("project");
    let o = syncal(&[
        "import",
        "metashape",
        xml.to_str().unwrap(),
        "--exposures",
        ex.join("exposures.csv").to_str().unwrap(),
        "--crs",
        "EPSG:4326",
        "-o",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let p = Project::load(&dir.join("project.toml")).unwrap();
    assert!((p.cameras[0].c_mm - 150.0).abs() < 1e-9 && p.cameras[0].x0_mm.abs() < 1e-12);
    assert_native_dt(p, &dir, d.path());
}

#[test]
fn gcps_as_a_plain_csv_in_utm_with_a_measurements_file_and_another_origin_adjust_to_the_native_dt()
{
    // What a surveyor delivers: a CSV of points in UTM 32N with σ's, and the image
    // measurements in a separate file (pixels, images by file name); the project's origin
    // chosen by the user (1 km from the exposure table's).
    use syncal::frames::crs::{Crs, Heights, Place};
    let d = tempfile::tempdir().unwrap();
    let ex = root().join("fixtures/example-project");
    let frame = MappingFrame::new(Geodetic::from_deg(45.19, 9.16, 120.0));
    let crs = Crs::parse("EPSG:32632").unwrap();
    let place = Place {
        crs: &crs,
        heights: &Heights::Ellipsoidal,
        map: &frame,
    };
    let points = read_points(&ex.join("points.csv")).unwrap();
    let (mut gcps, mut checks) = (
        String::from("point_id,easting,northing,height,sigma_x,sigma_y,sigma_z\n"),
        String::from("id,e,n,h\n"),
    );
    for p in &points {
        let Some(c) = p.coords_m else { continue };
        let enh = place.from_map(&nalgebra::Vector3::from(c)).unwrap();
        match (p.kind.as_str(), p.sigma_m) {
            ("gcp", Some(s)) => {
                gcps += &format!(
                    "{},{:.7},{:.7},{:.7},{},{},{}\n",
                    p.point_id, enh[0], enh[1], enh[2], s[0], s[1], s[2]
                )
            }
            ("check", _) => {
                checks += &format!("{},{:.7},{:.7},{:.7}\n", p.point_id, enh[0], enh[1], enh[2])
            }
            _ => {}
        }
    }
    let mut ms = String::from("image_id,point_id,col_px,row_px\n");
    for o in read_image_points(&ex.join("image_points.csv")).unwrap() {
        let ImageCoordinates::Mm { x, y } = o.coordinates else {
            panic!("mm")
        };
        if points
            .iter()
            .any(|p| p.point_id == o.point_id && p.kind.as_str() != "tie")
        {
            ms += &format!(
                "{}.tif,{},{:.9},{:.9}\n",
                o.image_id,
                o.point_id,
                115.0 / 0.012 + x / 0.012,
                115.0 / 0.012 - y / 0.012
            );
        }
    }
    let (g, c, m) = (
        d.path().join("gcps.csv"),
        d.path().join("checks.csv"),
        d.path().join("measurements.csv"),
    );
    std::fs::write(&g, gcps).unwrap();
    std::fs::write(&c, checks).unwrap();
    std::fs::write(&m, ms).unwrap();
    // COLMAP's model has the tie points; its GCP tracks are dropped here by taking the
    // measurements from the file (the fixture's points are ties only).
    let dir = d.path().join("project");
    let o = import(
        "colmap",
        &root().join("fixtures/colmap/example-text"),
        &dir,
        &[
            "--gcps",
            g.to_str().unwrap(),
            "--checkpoints",
            c.to_str().unwrap(),
            "--crs",
            "EPSG:32632",
            "--measurements",
            m.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let p = Project::load(&dir.join("project.toml")).unwrap();
    assert_eq!(p.block.crs.as_deref(), Some("EPSG:32632"));
    let n_ground = read_image_points(&dir.join("image_points.csv"))
        .unwrap()
        .iter()
        .filter(|o| !o.point_id.starts_with('t'))
        .count();
    assert_eq!(
        n_ground,
        std::fs::read_to_string(&m).unwrap().lines().count() - 1
    );
    assert_native_dt(p, &dir, d.path());
    // The same with the mapping frame at another origin (1.2 km away, 20 m lower): the
    // geometry is the same, the σ's lie along axes turned by 1e-4 rad, so Δt moves by a
    // ten-thousandth of its σ.
    let moved = d.path().join("moved");
    let o = import(
        "colmap",
        &root().join("fixtures/colmap/example-text"),
        &moved,
        &[
            "--gcps",
            g.to_str().unwrap(),
            "--checkpoints",
            c.to_str().unwrap(),
            "--crs",
            "EPSG:32632",
            "--measurements",
            m.to_str().unwrap(),
            "--origin",
            "45.199,9.171,100",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut p = Project::load(&moved.join("project.toml")).unwrap();
    assert_eq!(
        (
            p.block.origin_lat_deg,
            p.block.origin_lon_deg,
            p.block.origin_h_m
        ),
        (45.199, 9.171, 100.0)
    );
    let nat = Project::load(&ex.join("project.toml")).unwrap();
    p.cameras[0].lever_arm_m = nat.cameras[0].lever_arm_m;
    p.adjustment = nat.adjustment.clone();
    p.sigmas = nat.sigmas.clone();
    std::fs::write(moved.join("project.toml"), p.to_toml().unwrap()).unwrap();
    let (a, sa) = dt(&ex.join("project.toml"), &d.path().join("out-n"));
    let (b, _) = dt(&moved.join("project.toml"), &d.path().join("out-m"));
    println!("origin moved: Δt {b} vs {a} ± {sa} ms");
    assert!((b - a).abs() < 1e-3 * sa, "{b} vs {a} ± {sa}");
    // A measurement of a point no file has: its line and the point named.
    std::fs::write(
        &m,
        "image_id,point_id,col_px,row_px\nIMG_0001.tif,NOPE,1,2\n",
    )
    .unwrap();
    let o = import(
        "colmap",
        &root().join("fixtures/colmap/example-text"),
        &d.path().join("p2"),
        &[
            "--gcps",
            g.to_str().unwrap(),
            "--crs",
            "EPSG:32632",
            "--measurements",
            m.to_str().unwrap(),
        ],
    );
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("measurements.csv, line 2") && e.contains("NOPE"),
        "{e}"
    );
}

#[test]
fn an_opendronemap_project_folder_imports_as_its_opensfm_reconstruction() {
    let d = tempfile::tempdir().unwrap();
    let rec = opensfm_example(d.path());
    // ODM keeps OpenSfM's files in <project>/opensfm/.
    let odm = d.path().join("odm");
    std::fs::create_dir_all(odm.join("opensfm")).unwrap();
    for f in [
        "reconstruction.json",
        "tracks.csv",
        "ground_control_points.json",
    ] {
        let from = rec.parent().unwrap().join(f);
        if from.exists() {
            std::fs::copy(&from, odm.join("opensfm").join(f)).unwrap();
        }
    }
    let args = ["--sigma-m", "0.05,0.05,0.07"];
    let direct = d.path().join("direct");
    let o = import("opensfm", &rec, &direct, &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let folder = d.path().join("folder");
    let o = import("opensfm", &odm, &folder, &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["images.csv", "image_points.csv", "points.csv"] {
        assert_eq!(
            std::fs::read(direct.join(f)).unwrap(),
            std::fs::read(folder.join(f)).unwrap(),
            "{f}"
        );
    }
    let empty = d.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = import("opensfm", &empty, &d.path().join("x"), &args);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("opensfm/reconstruction.json"));
}

#[test]
fn a_pix4d_external_camera_parameters_file_imports_as_the_same_eo() {
    // Pix4D's `*_calibrated_external_camera_parameters.txt` (documented layout: a header
    // `imageName X Y Z Omega Phi Kappa`, blank-separated rows; no public sample found),
    // written from the example block's adjusted EO, against the same EO as an EO CSV.
    let d = tempfile::tempdir().unwrap();
    let ex = root().join("fixtures/example-project");
    let out = d.path().join("adjusted");
    let o = syncal(&[
        "adjust",
        ex.join("project.toml").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let eo = d.path().join("eo.csv");
    let o = syncal(&[
        "export",
        "eo-csv",
        out.to_str().unwrap(),
        "-o",
        eo.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let text = std::fs::read_to_string(&eo).unwrap();
    let mut p4d = String::from("imageName X Y Z Omega Phi Kappa\n");
    for l in text.lines().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        p4d += &format!("{}.JPG {}\n", f[0], f[1..7].join(" "));
    }
    let p4d_path = d
        .path()
        .join("block_calibrated_external_camera_parameters.txt");
    std::fs::write(&p4d_path, p4d).unwrap();
    let values = |table: &Path, dir: &str| {
        let dir = d.path().join(dir);
        let o = syncal(&[
            "import",
            "eo-csv",
            table.to_str().unwrap(),
            "--exposures",
            ex.join("exposures.csv").to_str().unwrap(),
            "--crs",
            "EPSG:32632",
            "--eo-sigmas",
            "0.05,0.05,0.05,5,5,5",
            "-o",
            dir.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        (
            syncal::io::project::tables::read_eo_observations(&dir.join("eo_observations.csv"))
                .unwrap()
                .iter()
                .map(|e| (e.image_id.clone(), e.values))
                .collect::<Vec<_>>(),
            String::from_utf8_lossy(&o.stdout).into_owned(),
        )
    };
    let (a, said) = values(&p4d_path, "p4d");
    let (b, _) = values(&eo, "csv");
    assert_eq!(a.len(), 12);
    assert_eq!(a, b);
    assert!(said.contains("Pix4D"), "{said}");
}
