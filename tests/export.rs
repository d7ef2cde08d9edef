//! `syncal export`: the adjusted EO of an output folder written as an EO CSV in the project
//! CRS, a Metashape reference CSV and a COLMAP text model, each read back by `syncal import`
//! (and the COLMAP model by our reader of COLMAP's files) to the EO that was adjusted.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use syncal::block::project::Project;
use syncal::io::project::tables::read_eo_observations;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn syncal(args: &[&str]) -> Output {
    let o = Command::new(env!("CARGO_BIN_EXE_syncal"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// The example project with `[block] crs = crs`, adjusted into `dir/out`.
fn adjusted(dir: &Path, crs: &str) -> PathBuf {
    let ex = root().join("fixtures/example-project");
    let mut p = Project::load(&ex.join("project.toml")).unwrap();
    p.block.crs = Some(crs.into());
    let path = dir.join("project.toml");
    std::fs::write(&path, p.to_toml().unwrap()).unwrap();
    let out = dir.join("out");
    syncal(&[
        "adjust",
        path.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    out
}

/// (x, y, z, ω, φ, κ) of the adjusted eo.csv, by image.
fn adjusted_eo(out: &Path) -> Vec<(String, [f64; 6])> {
    std::fs::read_to_string(out.join("eo.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[0].to_string(),
                std::array::from_fn(|k| f[k + 1].parse().unwrap()),
            )
        })
        .collect()
}

/// The imported EO observations equal the adjusted EO (printed precision).
fn assert_same_eo(out: &Path, project: &Path) {
    let want = adjusted_eo(out);
    let got = read_eo_observations(&project.join("eo_observations.csv")).unwrap();
    assert_eq!(got.len(), want.len());
    for (g, (id, w)) in got.iter().zip(&want) {
        assert_eq!(&g.image_id, id);
        // Positions to the printed 0.1 mm, angles to 1e-6° (7 decimals of degrees).
        for (k, (a, b)) in g.values.iter().zip(w).enumerate() {
            let tol = if k < 3 { 2e-4 } else { 1e-6 };
            assert!((a - b).abs() < tol, "{id} {k}: {a} vs {b}");
        }
    }
}

#[test]
fn an_eo_csv_and_a_metashape_export_in_utm_read_back_to_the_adjusted_eo() {
    let d = tempfile::tempdir().unwrap();
    let out = adjusted(d.path(), "EPSG:32632");
    let ex = root().join("fixtures/example-project/exposures.csv");
    for (format, file) in [("eo-csv", "eo.csv"), ("metashape", "cameras.txt")] {
        let f = d.path().join(file);
        let said = syncal(&[
            "export",
            format,
            out.to_str().unwrap(),
            "-o",
            f.to_str().unwrap(),
        ]);
        let said = String::from_utf8_lossy(&said.stdout);
        assert!(
            said.contains("CRS EPSG:32632") && said.contains("Δt ="),
            "{said}"
        );
        let text = std::fs::read_to_string(&f).unwrap();
        if format == "metashape" {
            assert!(
                text.starts_with(
                    "# Cameras (12)\n#Label,X/Easting,Y/Northing,Z/Altitude,Omega,Phi,Kappa"
                ),
                "{text}"
            );
        } else {
            assert_eq!(
                text,
                std::fs::read_to_string(out.join("eo_crs.csv")).unwrap()
            );
        }
        let project = d.path().join(format!("back-{format}"));
        syncal(&[
            "import",
            format,
            f.to_str().unwrap(),
            "--exposures",
            ex.to_str().unwrap(),
            "--crs",
            "EPSG:32632",
            "-o",
            project.to_str().unwrap(),
        ]);
        assert_same_eo(&out, &project);
        // The σ's come back too (mm → m, mdeg; Metashape's accuracies in m and deg).
        let got = read_eo_observations(&project.join("eo_observations.csv")).unwrap();
        let row = std::fs::read_to_string(out.join("eo.csv")).unwrap();
        let first: Vec<f64> = row
            .lines()
            .nth(1)
            .unwrap()
            .split(',')
            .skip(7)
            .map(|v| v.parse().unwrap())
            .collect();
        assert!(
            (got[0].sigmas[0] - first[0] * 1e-3).abs() < 1e-4,
            "{:?} vs {first:?}",
            got[0].sigmas
        );
        assert!(
            (got[0].sigmas[3] - first[3]).abs() < 1e-2,
            "{:?} vs {first:?}",
            got[0].sigmas
        );
    }
}

#[test]
fn a_colmap_export_is_a_model_whose_poses_are_the_adjusted_eo() {
    let d = tempfile::tempdir().unwrap();
    let out = adjusted(d.path(), "EPSG:32632");
    let model = d.path().join("colmap");
    syncal(&[
        "export",
        "colmap",
        out.to_str().unwrap(),
        "-o",
        model.to_str().unwrap(),
    ]);
    let m = syncal::io::sfm::colmap::read(&model).unwrap();
    assert_eq!(m.images.len(), 12);
    let cam = &m.cameras[&1];
    // The example camera: c 150 mm, 0.012 mm pixels, 230 mm format, principal point centred.
    let syncal::io::sfm::model::CameraModel::Pinhole { fx, cx, .. } = cam.model else {
        panic!("a PINHOLE camera: {:?}", cam.model)
    };
    assert!((fx - 12500.0).abs() < 1e-9);
    assert!((cx - 230.0 / 0.012 / 2.0).abs() < 1e-9);
    let points = std::fs::read_to_string(out.join("points.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert_eq!(m.points.len(), points);
    let priors = std::fs::read_to_string(model.join("pose_priors.txt")).unwrap();
    assert_eq!(priors.lines().filter(|l| !l.starts_with('#')).count(), 12);
    // Imported back with the model's world the mapping frame: the adjusted EO.
    let project = d.path().join("back");
    syncal(&[
        "import",
        "colmap",
        model.to_str().unwrap(),
        "--exposures",
        root()
            .join("fixtures/example-project/exposures.csv")
            .to_str()
            .unwrap(),
        "--pixel-mm",
        "0.012",
        "--model-frame",
        "map",
        "--eo-sigmas",
        "0.1,0.1,0.1,10,10,10",
        "-o",
        project.to_str().unwrap(),
    ]);
    assert_same_eo(&out, &project);
}

/// The numbers of a COLMAP images.txt's image lines, by image name (comments skipped).
fn colmap_poses(path: &Path) -> std::collections::BTreeMap<String, Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .filter_map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            (f.len() == 10).then(|| {
                let v = f[1..8].iter().map(|x| x.parse().unwrap()).collect();
                (f[9].to_string(), v)
            })
        })
        .collect()
}

#[test]
fn colmaps_own_reader_finds_the_hand_worked_pose_of_every_exported_image() {
    // fixtures/colmap/export-example: `syncal export colmap` of the example adjustment, as
    // pycolmap 4.2.1 (COLMAP's reader) read it (read_export.py), beside the adjusted eo.csv.
    let fx = root().join("fixtures/colmap/export-example");
    let read: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fx.join("pycolmap_read.json")).unwrap())
            .unwrap();
    // The camera COLMAP sees: PINHOLE, f = 150 mm / 0.012 mm, the principal point at the
    // centre of the 230 mm format.
    let cam = &read["cameras"]["1"];
    assert_eq!(cam["model"], "PINHOLE");
    let p: Vec<f64> = serde_json::from_value(cam["params"].clone()).unwrap();
    let centre_px = 230.0 / 0.012 / 2.0;
    for (got, want) in p.iter().zip([12500.0, 12500.0, centre_px, centre_px]) {
        assert!((got - want).abs() < 1e-9, "{p:?}");
    }
    // Each image's pose worked by hand from eo.csv: R_c^l = R1(ω) R2(φ) R3(κ) (syncal's
    // camera x right, y up, z back) and COLMAP's camera x right, y down, z forward, so
    // R_cam_from_world = diag(1, −1, −1) R_c^lᵀ and the centre is X.
    let eo = adjusted_eo(&fx);
    assert_eq!(eo.len(), 12);
    for (name, v) in &eo {
        let im = &read["images"][name.as_str()];
        assert!(im.is_object(), "{name} is not in the model COLMAP read");
        let (o, f, k) = (v[3].to_radians(), v[4].to_radians(), v[5].to_radians());
        let r1 =
            nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, o.cos(), -o.sin(), 0.0, o.sin(), o.cos());
        let r2 =
            nalgebra::Matrix3::new(f.cos(), 0.0, f.sin(), 0.0, 1.0, 0.0, -f.sin(), 0.0, f.cos());
        let r3 =
            nalgebra::Matrix3::new(k.cos(), -k.sin(), 0.0, k.sin(), k.cos(), 0.0, 0.0, 0.0, 1.0);
        let want = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, -1.0, -1.0))
            * (r1 * r2 * r3).transpose();
        let rows: Vec<Vec<f64>> = serde_json::from_value(im["rotation"].clone()).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                // eo.csv's angles carry 7 decimals of a degree.
                assert!(
                    (rows[i][j] - want[(i, j)]).abs() < 1e-8,
                    "{name} R[{i}][{j}]"
                );
            }
        }
        let c: Vec<f64> = serde_json::from_value(im["centre"].clone()).unwrap();
        for i in 0..3 {
            assert!((c[i] - v[i]).abs() < 1e-4, "{name} centre {c:?} vs {v:?}");
        }
    }
    // And the export today is the one COLMAP read (poses to 1e-9 relative), so the check
    // above still speaks for the writer.
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    let model = d.path().join("colmap");
    let project = root().join("fixtures/example-project/project.toml");
    syncal(&[
        "adjust",
        project.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    syncal(&[
        "export",
        "colmap",
        out.to_str().unwrap(),
        "-o",
        model.to_str().unwrap(),
    ]);
    let (now, then) = (
        colmap_poses(&model.join("images.txt")),
        colmap_poses(&fx.join("images.txt")),
    );
    assert_eq!(now.len(), 12);
    assert_eq!(
        now.keys().collect::<Vec<_>>(),
        then.keys().collect::<Vec<_>>()
    );
    for (name, a) in &now {
        for (x, y) in a.iter().zip(&then[name]) {
            assert!(
                (x - y).abs() <= 1e-9 * y.abs().max(1.0),
                "{name}: {a:?} vs {:?}",
                then[name]
            );
        }
    }
}
