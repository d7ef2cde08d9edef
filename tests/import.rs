//! `syncal import colmap`: COLMAP models written by COLMAP's own writer (pycolmap 4.2.1,
//! fixtures/colmap/README.md) of the example project's block, text and binary, imported with
//! the block's exposures and its ground control as an OpenDroneMap gcp_list in WGS84: the same
//! project from both forms, and the same Δt as the native project.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use syncal::frames::{Geodetic, MappingFrame};
use syncal::io::block_tables::{read_image_points, read_images, read_points, ImageCoordinates};
use syncal::io::project::Project;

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
/// lon lat h, pixel centres (col − 0.5, row − 0.5), the image file names of the model.
fn gcp_list(kind: &str, path: &Path) {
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
            (x + 115.0) / 0.012 - 0.5,
            (115.0 - y) / 0.012 - 0.5,
            o.image_id,
            p.point_id
        );
    }
    std::fs::write(path, text).unwrap();
}

fn import(model: &str, dir: &Path, extra: &[&str]) -> Output {
    let ex = root().join("fixtures/example-project");
    let mut args = vec![
        "import".to_string(),
        "colmap".into(),
        root()
            .join("fixtures/colmap")
            .join(model)
            .to_str()
            .unwrap()
            .into(),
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

#[test]
fn colmap_text_and_binary_models_import_to_the_same_project_and_the_native_dt() {
    let d = tempfile::tempdir().unwrap();
    let (gcps, checks) = (d.path().join("gcp_list.txt"), d.path().join("checks.txt"));
    gcp_list("gcp", &gcps);
    gcp_list("check", &checks);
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
        let o = import(model, dir, &ground);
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
    // With the native project's lever arm (a known value there), the same adjustment.
    let mut p = pa.clone();
    let nat = Project::load(&ex.join("project.toml")).unwrap();
    p.cameras[0].lever_arm_m = nat.cameras[0].lever_arm_m;
    p.adjustment = nat.adjustment.clone();
    p.sigmas = nat.sigmas.clone();
    std::fs::write(a.join("project.toml"), p.to_toml().unwrap()).unwrap();
    let (dt_native, s_native) = dt(&ex.join("project.toml"), &d.path().join("out-native"));
    let (dt_import, s_import) = dt(&a.join("project.toml"), &d.path().join("out-import"));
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
    let o = run("p2");
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.code() == Some(2) && e.contains("1 without an exposure (DSC_9999.tif)"),
        "{e}"
    );
    assert!(!d.path().join("p1").exists() && !d.path().join("p2").exists());
}
