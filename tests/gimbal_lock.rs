//! An exterior orientation at φ = ±90° (a camera looking east or west along the horizon:
//! terrestrial and oblique blocks reach it) adjusts like any other: the attitude steps on
//! SO(3), so the angles' gimbal lock is no rank defect (with the ω, φ, κ parameterisation
//! the ω and κ columns of the normal equations were parallel there).

use nalgebra::{Matrix3, Vector3};
use std::path::Path;
use syncal::block::tables::{
    EoObservationRow, ImageCoordinates, ImagePointRow, ImageRow, PointKind, PointRow,
};
use syncal::frames::{Geodetic, GpsTime, MappingFrame, OmegaPhiKappa};
use syncal::ingest::table::{ExposureRecord, ExposureTable};
use syncal::io::project::tables::{
    write_eo_observations, write_image_points, write_images, write_points,
};
use syncal::model::collinearity::Collinearity;
use syncal::trajectory::Source;

const PROJECT: &str = r#"
[block]
name = "a wall seen from the west"
origin_lat_deg = 45.0
origin_lon_deg = 9.0
origin_h_m = 100.0
[files]
images = "images.csv"
image_points = "image_points.csv"
points = "points.csv"
exposures = "exposures.csv"
eo_observations = "eo_observations.csv"
[[cameras]]
id = "cam"
c_mm = 35.0
format_x_mm = 36.0
format_y_mm = 24.0
pixel_mm = 0.006
[adjustment]
control = "none"
shift = "none"
estimate_boresight = false
estimate_dt = false
[sigmas]
image_mm = [0.003, 0.003]
position_m = [0.05, 0.05, 0.05]
attitude_mdeg = [10.0, 10.0, 10.0]
velocity_mps = [0.01, 0.01, 0.01]
"#;

/// The block's truth: cameras at x = 0 looking east (camera −z along +x, φ = −90°) at a
/// wall of points at x = 40 m; returns each camera's (centre, ω, φ, κ).
fn write_block(dir: &Path, start_error_rad: f64) -> Vec<[f64; 6]> {
    let frame = MappingFrame::new(Geodetic::from_deg(45.0, 9.0, 100.0));
    let cameras: Vec<[f64; 6]> = (0..5)
        .map(|k| {
            let y = -8.0 + 4.0 * k as f64;
            [
                0.0,
                y,
                10.0 + 0.3 * k as f64,
                0.3,
                -std::f64::consts::FRAC_PI_2,
                -0.1 + 0.05 * k as f64,
            ]
        })
        .collect();
    let mut points = Vec::new();
    for i in 0..8 {
        for j in 0..5 {
            let id = format!("P{i}{j}");
            let p = [
                40.0 + 0.5 * ((i + j) % 3) as f64,
                -14.0 + 4.0 * i as f64,
                2.0 + 4.0 * j as f64,
            ];
            let kind = match (i + 2 * j) % 7 {
                0 => PointKind::Gcp,
                3 => PointKind::Check,
                _ => PointKind::Tie,
            };
            points.push((id, p, kind));
        }
    }
    let mut images = Vec::new();
    let mut measurements = Vec::new();
    let mut eo_rows = Vec::new();
    let mut exposures = Vec::new();
    for (k, eo) in cameras.iter().enumerate() {
        let name = format!("IMG_{k}");
        let cam = Collinearity {
            x_mm: 0.0,
            y_mm: 0.0,
            c_mm: 35.0,
            x0_mm: 0.0,
            y0_mm: 0.0,
        };
        for (id, p, _) in &points {
            if let Some((x, y)) = cam.project(eo, p) {
                if x.abs() < 18.0 && y.abs() < 12.0 {
                    measurements.push(ImagePointRow {
                        image_id: name.clone(),
                        point_id: id.clone(),
                        coordinates: ImageCoordinates::Mm { x, y },
                        line: 0,
                    });
                }
            }
        }
        images.push(ImageRow {
            image_id: name.clone(),
            camera_id: "cam".into(),
            strip_id: "1".into(),
            t_recorded_gps_s: String::new(),
            line: 0,
        });
        // The EO observed at its centre and, turned about the camera axes by
        // `start_error_rad`, its attitude (the start of the solve; σ 60°, so that it
        // starts the solve without pulling it).
        let r = OmegaPhiKappa::new(eo[3], eo[4], eo[5]).matrix()
            * syncal::frames::rotation::so3_exp(&(Vector3::new(1.0, -0.5, 0.7) * start_error_rad));
        let g = OmegaPhiKappa::from_matrix(&r);
        eo_rows.push(EoObservationRow {
            image_id: name.clone(),
            values: [
                eo[0],
                eo[1],
                eo[2],
                g.omega_rad.to_degrees(),
                g.phi_rad.to_degrees(),
                g.kappa_rad.to_degrees(),
            ],
            sigmas: [0.5, 0.5, 0.5, 60_000.0, 60_000.0, 60_000.0],
            attitude: true,
            line: 0,
        });
        let position_map_m = Vector3::new(eo[0], eo[1], eo[2]);
        exposures.push(ExposureRecord {
            image_id: name,
            epoch: GpsTime::from_week_sow(2200, 1000.0 + k as f64).unwrap(),
            position: frame.map_to_geodetic(&position_map_m),
            position_map_m,
            velocity_map_mps: Vector3::zeros(),
            attitude: None,
            gyro_radps: None,
            velocity_source: Source::Log,
            rates_source: None,
            nav_rate_radps: Vector3::zeros(),
            nav_from_body_rate: None,
            line: 0,
            camera_offset_ned_m: None,
        });
    }
    let rows: Vec<PointRow> = points
        .iter()
        .map(|(id, p, kind)| PointRow {
            point_id: id.clone(),
            kind: *kind,
            coords_m: (*kind != PointKind::Tie).then_some(*p),
            sigma_m: (*kind == PointKind::Gcp).then_some([0.005; 3]),
            line: 0,
        })
        .collect();
    write_images(&dir.join("images.csv"), &images).unwrap();
    write_image_points(&dir.join("image_points.csv"), &measurements).unwrap();
    write_points(&dir.join("points.csv"), &rows).unwrap();
    write_eo_observations(&dir.join("eo_observations.csv"), &eo_rows).unwrap();
    let table = ExposureTable {
        frame,
        trajectory_source: "none".into(),
        notes: Vec::new(),
        rows: exposures,
    };
    syncal::io::project::exposures::write(&dir.join("exposures.csv"), &table, "test").unwrap();
    std::fs::write(dir.join("project.toml"), PROJECT).unwrap();
    cameras
}

fn rotation(opk_deg: [f64; 3]) -> Matrix3<f64> {
    OmegaPhiKappa::new(
        opk_deg[0].to_radians(),
        opk_deg[1].to_radians(),
        opk_deg[2].to_radians(),
    )
    .matrix()
}

#[test]
fn cameras_at_phi_90_degrees_adjust_to_their_truth_with_finite_sigmas() {
    // From the truth's attitude (within rounding) and from 1° off it about every axis.
    for start_error_rad in [0.0, 1f64.to_radians()] {
        let d = tempfile::tempdir().unwrap();
        let truth = write_block(d.path(), start_error_rad);
        let o =
            syncal::io::project::block::adjust_file(&d.path().join("project.toml"), &mut |_| {})
                .unwrap();
        assert!(o.converged, "{}", o.termination);
        assert_eq!(o.images.len(), truth.len());
        for (im, t) in o.images.iter().zip(&truth) {
            let centre_error = (Vector3::from(im.x_m) - Vector3::new(t[0], t[1], t[2])).norm();
            assert!(
                centre_error < 1e-4,
                "{}: centre {centre_error} m",
                im.image_id
            );
            // ω and κ split the turn arbitrarily at the lock: the rotation is what counts.
            let want = OmegaPhiKappa::new(t[3], t[4], t[5]).matrix();
            let got = rotation(im.omega_phi_kappa_deg);
            let angle = syncal::frames::rotation::so3_log(&(want.transpose() * got)).norm();
            assert!(angle < 1e-6, "{}: attitude off by {angle} rad", im.image_id);
            assert!((im.omega_phi_kappa_deg[1] + 90.0).abs() < 1e-3);
            assert!(
                im.sigma_opk_mdeg
                    .iter()
                    .all(|s| s.is_finite() && *s > 0.0 && *s < 10.0),
                "{}: {:?}",
                im.image_id,
                im.sigma_opk_mdeg
            );
        }
        // Noise-free measurements: the check points agree with their survey.
        let rms = o.check_points.rms_mm;
        assert!(rms.iter().all(|v| *v < 1e-3), "{rms:?}");
    }
}
