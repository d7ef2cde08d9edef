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
