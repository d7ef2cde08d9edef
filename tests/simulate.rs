//! The simulator: written files read back through the product's readers, geometry of
//! the block, and kinematic consistency of the simulated trajectory.

use std::sync::OnceLock;
use syncal::frames::geodesy::geodetic_to_ecef;
use syncal::frames::rotation::{so3_exp, so3_log};
use syncal::frames::GpsTime;
use syncal::io::{nav::csv, nav::sbet, project::exposures};
use syncal::simulate::mission::{camera, PointKind};
use syncal::simulate::{
    apply_overrides, write_project_with, LogFormats, Mission, SimConfig, Written,
};

/// One pavia mission at 20 Hz (the default 200 Hz only makes the files larger), shared.
fn mission() -> &'static (Mission, Written, tempfile::TempDir) {
    static M: OnceLock<(Mission, Written, tempfile::TempDir)> = OnceLock::new();
    M.get_or_init(|| {
        let cfg = apply_overrides(&SimConfig::pavia(), None, &["rate_hz=20".to_string()]).unwrap();
        let m = Mission::simulate(&cfg).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let w = write_project_with(&m, dir.path(), LogFormats::all()).unwrap();
        (m, w, dir)
    })
}

#[test]
fn the_pavia_preset_has_the_papers_configuration() {
    let (m, _, _) = mission();
    assert_eq!(m.images.len(), 131);
    assert_eq!(m.flight.strips.len(), 11);
    let n_obs = m.measurements.len();
    assert!(
        (3800..4500).contains(&n_obs),
        "{n_obs} image points (paper: 4167)"
    );
    let per_image = n_obs as f64 / 131.0;
    assert!((27.0..36.0).contains(&per_image), "{per_image}");
    let count = |k| m.points.iter().filter(|p| p.kind == k).count();
    assert_eq!(count(PointKind::Gcp), 8);
    assert_eq!(count(PointKind::Check), 24);
    assert!((400..800).contains(&count(PointKind::Tie)));
    // Every point is seen at least twice (tie points three times).
    let mut rays = vec![0usize; m.points.len()];
    for o in &m.measurements {
        rays[o.point] += 1;
    }
    for (p, r) in m.points.iter().zip(&rays) {
        assert!(*r >= 2, "{} seen {r} times", p.id);
    }
}

#[test]
fn realised_scale_footprint_and_overlap_match_the_request() {
    let (m, _, _) = mission();
    let cfg = &m.config;
    // Scale = flying height above ground / c ≈ 8000.
    for im in &m.images {
        let scale = (im.eo[2] - 0.0) / (cfg.c_mm * 1e-3);
        assert!((scale - 8000.0).abs() < 40.0, "{scale}");
    }
    // Forward overlap of consecutive images of a strip: 1 − base / footprint ≈ 60 %.
    let footprint = cfg.format_mm * 1e-3 * cfg.scale;
    for w in m.images.windows(2) {
        if w[0].strip_id != w[1].strip_id {
            continue;
        }
        let d = ((w[1].eo[0] - w[0].eo[0]).powi(2) + (w[1].eo[1] - w[0].eo[1]).powi(2)).sqrt();
        let overlap = 1.0 - d / footprint;
        assert!((overlap - 0.6).abs() < 0.02, "{overlap}");
    }
    // Side overlap between the first two strips.
    let y = |s: usize| {
        m.images
            .iter()
            .filter(|i| i.strip_id == s)
            .map(|i| i.eo[1])
            .sum::<f64>()
            / 11.0
    };
    let side = 1.0 - (y(1) - y(2)).abs() / footprint;
    assert!((side - 0.6).abs() < 0.02, "{side}");
}

#[test]
fn noise_free_measurements_satisfy_collinearity() {
    let cfg = apply_overrides(
        &SimConfig::pavia(),
        None,
        &[
            "rate_hz=5".into(),
            "noise_free=true".into(),
            "strips=2".into(),
            "cross_images=[]".into(),
        ],
    )
    .unwrap();
    let m = Mission::simulate(&cfg).unwrap();
    let cam = camera(&cfg);
    // The projection written out here from docs/CONVENTIONS.md §3–4, not the product's:
    // R = R1(ω) R2(φ) R3(κ) with active elementary rotations, p = Rᵀ (P − X),
    // x = x0 − c p_x / p_z, y = y0 − c p_y / p_z.
    let project = |eo: &[f64; 6], point: &[f64; 3]| {
        let (so, co) = eo[3].sin_cos();
        let (sp, cp) = eo[4].sin_cos();
        let (sk, ck) = eo[5].sin_cos();
        let r1 = [[1.0, 0.0, 0.0], [0.0, co, -so], [0.0, so, co]];
        let r2 = [[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]];
        let r3 = [[ck, -sk, 0.0], [sk, ck, 0.0], [0.0, 0.0, 1.0]];
        let mul = |a: [[f64; 3]; 3], b: [[f64; 3]; 3]| {
            let mut c = [[0.0; 3]; 3];
            for i in 0..3 {
                for j in 0..3 {
                    c[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
                }
            }
            c
        };
        let r = mul(mul(r1, r2), r3);
        let d = [point[0] - eo[0], point[1] - eo[1], point[2] - eo[2]];
        let p: Vec<f64> = (0..3)
            .map(|j| (0..3).map(|i| r[i][j] * d[i]).sum())
            .collect();
        (
            cam.x0_mm - cam.c_mm * p[0] / p[2],
            cam.y0_mm - cam.c_mm * p[1] / p[2],
            p[2],
        )
    };
    for o in &m.measurements {
        let (x, y, pz) = project(&m.images[o.image].eo, &m.points[o.point].true_m);
        // In front of the camera (it looks along −z) and where the simulator put it.
        assert!(pz < 0.0);
        assert!((x - o.x_mm).abs() < 1e-9 && (y - o.y_mm).abs() < 1e-9);
    }
    // And the model's residual is zero at the truth.
    use syncal::adjust::Model;
    let o = &m.measurements[0];
    let model = syncal::model::collinearity::Collinearity {
        x_mm: o.x_mm,
        y_mm: o.y_mm,
        ..cam
    };
    let mut r = [0.0; 2];
    model.evaluate(
        &[&m.images[o.image].eo, &m.points[o.point].true_m],
        &mut r,
        None,
    );
    assert!(r[0].abs() < 1e-9 && r[1].abs() < 1e-9);
}

#[test]
fn written_logs_read_back_to_the_simulated_values() {
    let (m, w, _) = mission();
    let csv =
        csv::read_trajectory(w.trajectory_csv.as_ref().unwrap(), &Default::default()).unwrap();
    let sb = sbet::read_trajectory(w.trajectory_sbet.as_ref().unwrap(), m.config.gps_week).unwrap();
    assert_eq!(csv.len(), m.log.len());
    assert_eq!(sb.len(), m.log.len());
    for i in (0..m.log.len()).step_by(997) {
        let s = &m.log[i];
        for t in [&csv, &sb] {
            assert!((t.epoch(i).seconds_since(s.t)).abs() < 1e-8);
            let d = geodetic_to_ecef(&t.position[i]) - geodetic_to_ecef(&s.position);
            assert!(d.norm() < 1e-4, "position {}", d.norm()); // 1e-12 deg and 1e-5 m printed
            let v = t.velocity_ned_mps.as_ref().unwrap()[i] - s.velocity_ned_mps;
            assert!(v.norm() < 1e-5, "velocity {}", v.norm());
            let a = t.attitude.as_ref().unwrap()[i];
            let e = so3_log(&(a.nav_from_body().transpose() * s.attitude.nav_from_body())).norm();
            assert!(e < 1e-9, "attitude {e}");
            let g = t.gyro_radps.as_ref().unwrap()[i] - s.gyro_radps;
            assert!(g.norm() < 1e-10, "gyro {}", g.norm());
        }
    }
    // The exposure table made by the product's ingestion has one row per image, at the
    // recorded epochs, with log velocities.
    let rows = exposures::read(&w.exposures).unwrap().rows;
    assert_eq!(rows.len(), 131);
    assert_eq!(rows[0].velocity_source, syncal::trajectory::Source::Log);
    let project = syncal::block::project::Project::load(&w.project).unwrap();
    assert!(project.files.exposures.exists());
}

#[test]
fn recorded_tags_lead_the_true_exposures_by_dt() {
    // Noise-free control at the recorded epoch + v Δt ≈ the navigation point at the true
    // epoch (eq. 3's first-order term), and the log's exposure table agrees.
    let (m, w, _) = mission();
    let dt = m.config.dt_ms * 1e-3;
    let rows = exposures::read(&w.exposures).unwrap().rows;
    for (im, row) in m.images.iter().zip(&rows) {
        let t_true = GpsTime::parse_gps_seconds(&im.t_true_gps_s).unwrap();
        let t_rec = GpsTime::parse_gps_seconds(&im.t_recorded_gps_s).unwrap();
        assert!((t_true.seconds_since(t_rec) - dt).abs() < 1e-9);
        assert_eq!(row.epoch, t_rec);
        let nav_true = m.flight.state(t_true.seconds_since(m.t0));
        let c = im.control_map_m;
        let v = im.control_velocity_map_mps;
        for k in 0..3 {
            let pred = c[k] + v[k] * dt;
            assert!(
                (pred - nav_true.map_m[k]).abs() < 1e-3,
                "{k}: {pred} vs {}",
                nav_true.map_m[k]
            );
        }
    }
}

#[test]
fn stencil_velocities_and_integrated_gyro_rates_agree_with_the_simulated_ones() {
    let (m, _, _) = mission();
    let f = &m.flight;
    // Velocity: central differences of the true positions (0.05 s apart) in ECEF.
    let mut worst_v: f64 = 0.0;
    let mut worst_a: f64 = 0.0;
    let h = 0.05;
    for k in 0..200 {
        let t = 17.3 + k as f64 * 15.1;
        let (a, b, c) = (f.state(t - h), f.state(t), f.state(t + h));
        let d = (geodetic_to_ecef(&c.position) - geodetic_to_ecef(&a.position)) / (2.0 * h);
        let ned =
            syncal::frames::geodesy::ned_from_ecef(b.position.lat_rad, b.position.lon_rad) * d;
        worst_v = worst_v.max((ned - b.velocity_ned_mps).norm());
        // Attitude: integrate the body rate relative to the level frame over 1 s (RK-style
        // midpoint steps of 1 ms) and compare with the simulated attitude.
        let mut r = b.attitude.nav_from_body();
        let steps = 1000;
        let dt = 1.0 / steps as f64;
        for i in 0..steps {
            let s = f.state(t + (i as f64 + 0.5) * dt);
            let w_il = syncal::frames::navigation::nav_rate_wrt_inertial_in_nav(
                s.position.lat_rad,
                s.position.h_m,
                &s.velocity_ned_mps,
            );
            let w_rel = syncal::frames::navigation::body_rate_wrt_nav(
                &s.attitude.nav_from_body(),
                &s.gyro_radps,
                &w_il,
            );
            r *= so3_exp(&(w_rel * dt));
        }
        let end = f.state(t + 1.0).attitude.nav_from_body();
        worst_a = worst_a.max(so3_log(&(r.transpose() * end)).norm());
    }
    println!("stencil velocity error {worst_v:.2e} m/s, integrated attitude error over 1 s {worst_a:.2e} rad");
    assert!(worst_v < 2e-3, "{worst_v}");
    assert!(worst_a < 1e-7, "{worst_a}");
}

#[test]
fn presets_and_overrides() {
    let e = SimConfig::preset("pavia-nonconst").unwrap();
    assert_eq!(e.end_speed_change_mps, 15.0);
    let s = SimConfig::preset("pavia-slip").unwrap();
    assert!(s.slip_m.iter().all(|&v| v == 0.5));
    assert!(SimConfig::preset("nowhere").is_none());
    let c = apply_overrides(
        &SimConfig::pavia(),
        Some("dt_ms = 25.0\nstrips = 3\n"),
        &["seed=9".into()],
    )
    .unwrap();
    assert_eq!((c.dt_ms, c.strips, c.seed), (25.0, 3, 9));
    assert!(apply_overrides(&SimConfig::pavia(), None, &["dt=3".into()])
        .unwrap_err()
        .contains("unknown setting 'dt'"));
    assert!(apply_overrides(&SimConfig::pavia(), None, &["strips=many".into()]).is_err());
}

#[test]
fn test_e_speeds_differ_at_strip_ends_and_the_slip_moves_half_a_strip() {
    let cfg = apply_overrides(
        &SimConfig::preset("pavia-nonconst").unwrap(),
        None,
        &[
            "rate_hz=5".into(),
            "cross_images=[]".into(),
            "strips=3".into(),
            // Constant speed between the plateaus, so that the difference is theirs alone.
            "speed_rms_mps=0".into(),
        ],
    )
    .unwrap();
    let m = Mission::simulate(&cfg).unwrap();
    let st = &m.flight.strips[0];
    let v_at = |s: f64| m.flight.state(m.flight.time_at(s)).velocity_map_mps.norm();
    let (first, mid) = (v_at(st.exposure_s[0]), v_at(st.exposure_s[5]));
    assert!(
        (first - mid - 15.0).abs() < 1.5,
        "first {first} middle {mid}"
    );
    let slip = apply_overrides(
        &SimConfig::preset("pavia-slip").unwrap(),
        None,
        &["rate_hz=5".into()],
    )
    .unwrap();
    let ms = Mission::simulate(&slip).unwrap();
    let clean = Mission::simulate(
        &apply_overrides(&SimConfig::pavia(), None, &["rate_hz=5".into()]).unwrap(),
    )
    .unwrap();
    let jumped = ms
        .log
        .iter()
        .zip(&clean.log)
        .filter(|(a, b)| {
            (geodetic_to_ecef(&a.position) - geodetic_to_ecef(&b.position)).norm() > 0.5
        })
        .count();
    // Half a strip of 10 images ≈ 3700 m at 70 m/s ≈ 53 s, plus the run-out: 270–400 samples at 5 Hz.
    assert!((200..600).contains(&jumped), "{jumped}");
}

#[test]
fn the_mcap_log_holds_the_simulated_values_in_ros_conventions() {
    // Read with the mcap crate directly at docs/FORMATS.md's byte offsets (§5.1), independently of
    // syncal's own reader (tested next): NavSatFix
    // latitude/longitude/altitude, Imu orientation (FLU in ENU) and TwistStamped ENU velocity.
    let (m, w, _) = mission();
    let bytes = std::fs::read(w.trajectory_mcap.as_ref().unwrap()).unwrap();
    let f64_at = |d: &[u8], off: usize| f64::from_le_bytes(d[off..off + 8].try_into().unwrap());
    let (mut fixes, mut imus, mut twists) = (0, 0, 0);
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        let unix_ns = msg.log_time as i64;
        let t = GpsTime::from_unix_ns(unix_ns).unwrap();
        let i = (t.seconds_since(m.t0) * m.config.rate_hz).round() as usize;
        let s = &m.log[i];
        let d = &msg.data;
        match msg.channel.topic.as_str() {
            "/gnss/fix" => {
                // frame "gnss\0" at P12..17, status P17, service P18, latitude at P24, altitude P40.
                assert!((f64_at(d, 4 + 24) - s.position.lat_rad.to_degrees()).abs() < 1e-12);
                assert!((f64_at(d, 4 + 40) - s.position.h_m).abs() < 1e-9);
                fixes += 1;
            }
            "/imu/data" => {
                // frame "base_link\0" (10 bytes) at P12..22, orientation (x, y, z, w) at P24.
                let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    f64_at(d, 4 + 48),
                    f64_at(d, 4 + 24),
                    f64_at(d, 4 + 32),
                    f64_at(d, 4 + 40),
                ));
                // REP 103 independently of the writer: yaw counter-clockwise from east
                // = 90° − heading, pitch about the left axis = −pitch (nose up), roll as is;
                // q = Rz(yaw) Ry(pitch) Rx(roll).
                let a = &s.attitude;
                let want = nalgebra::UnitQuaternion::from_euler_angles(
                    a.roll_rad,
                    -a.pitch_rad,
                    std::f64::consts::FRAC_PI_2 - a.heading_rad,
                );
                assert!(q.angle_to(&want) < 1e-12, "{}", q.angle_to(&want));
                imus += 1;
            }
            "/gnss/velocity" => {
                // frame "enu\0" (4 bytes) at P12..16, linear (east, north, up) at P16.
                assert!((f64_at(d, 4 + 16) - s.velocity_ned_mps[1]).abs() < 1e-12);
                assert!((f64_at(d, 4 + 32) + s.velocity_ned_mps[2]).abs() < 1e-12);
                twists += 1;
            }
            other => panic!("unexpected topic {other}"),
        }
    }
    assert_eq!(imus, m.log.len());
    assert_eq!(fixes, m.log.len().div_ceil(2));
    assert_eq!(twists, fixes);
}

#[test]
fn ros_orientations_of_known_attitudes() {
    use syncal::frames::HeadingPitchRoll;
    use syncal::io::nav::mcap::write::ros_orientation;
    let q = |h: f64, p: f64, r: f64| {
        let q = ros_orientation(&HeadingPitchRoll::new(
            h.to_radians(),
            p.to_radians(),
            r.to_radians(),
        ));
        let c = q.quaternion().coords;
        // (x, y, z, w) with w ≥ 0.
        let s = if c[3] < 0.0 { -1.0 } else { 1.0 };
        [s * c[0], s * c[1], s * c[2], s * c[3]]
    };
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let close = |a: [f64; 4], b: [f64; 4]| a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-15);
    // Level, heading east: FLU = ENU, the identity.
    assert!(
        close(q(90.0, 0.0, 0.0), [0.0, 0.0, 0.0, 1.0]),
        "{:?}",
        q(90.0, 0.0, 0.0)
    );
    // Level, heading north: the body's x is ENU's y, a yaw of +90°.
    assert!(
        close(q(0.0, 0.0, 0.0), [0.0, 0.0, h, h]),
        "{:?}",
        q(0.0, 0.0, 0.0)
    );
    // Heading east, nose up 90°: the body's x is up, a rotation of −90° about the left (y) axis.
    assert!(
        close(q(90.0, 90.0, 0.0), [0.0, -h, 0.0, h]),
        "{:?}",
        q(90.0, 90.0, 0.0)
    );
    // Heading east, right wing down 90°: the body's left axis (y) is up, +90° about x.
    assert!(
        close(q(90.0, 0.0, 90.0), [h, 0.0, 0.0, h]),
        "{:?}",
        q(90.0, 0.0, 90.0)
    );
}

#[test]
fn the_mcap_log_ingests_back_to_the_simulated_trajectory() {
    // Through the product's own MCAP reader: epochs of the GNSS fixes (every 2nd sample),
    // or of the IMU (every sample, positions linearly interpolated between fixes).
    use syncal::io::nav::mcap::{read_trajectory, McapOptions};
    let (m, w, _) = mission();
    let index = |t: GpsTime| (t.seconds_since(m.t0) * m.config.rate_hz).round() as usize;
    let (traj, _) =
        read_trajectory(w.trajectory_mcap.as_ref().unwrap(), &McapOptions::default()).unwrap();
    assert_eq!(traj.len(), m.log.len().div_ceil(2));
    for k in 0..traj.len() {
        let s = &m.log[index(traj.epoch(k))];
        assert_eq!(traj.epoch(k), s.t);
        assert!((traj.position[k].lat_rad - s.position.lat_rad).abs() < 1e-14);
        assert!((traj.position[k].h_m - s.position.h_m).abs() < 1e-9);
        let a = traj.attitude.as_ref().unwrap()[k];
        assert!((a.heading_rad - s.attitude.heading_rad).abs() < 1e-9);
        assert!((a.roll_rad - s.attitude.roll_rad).abs() < 1e-9);
        assert!((traj.velocity_ned_mps.as_ref().unwrap()[k] - s.velocity_ned_mps).norm() < 1e-9);
        assert!((traj.gyro_radps.as_ref().unwrap()[k] - s.gyro_radps).norm() < 1e-12);
    }
    let (all, _) = read_trajectory(
        w.trajectory_mcap.as_ref().unwrap(),
        &McapOptions {
            epochs_from: Some("/imu/data".into()),
            ..Default::default()
        },
    )
    .unwrap();
    // Every IMU epoch that two fixes bracket (the last one may not be).
    assert!(
        all.len() + 1 >= m.log.len(),
        "{} of {}",
        all.len(),
        m.log.len()
    );
    let mut worst_m = 0.0f64;
    for k in 0..all.len() {
        let s = &m.log[index(all.epoch(k))];
        let d = syncal::frames::geodesy::geodetic_to_ecef(&all.position[k])
            - syncal::frames::geodesy::geodetic_to_ecef(&s.position);
        worst_m = worst_m.max(d.norm());
    }
    // Linear interpolation over 0.4 s of a turn at ≈ 70 m/s: centimetres at most.
    assert!(worst_m < 0.05, "{worst_m}");
}

#[test]
fn simulate_writes_the_log_formats_asked_for() {
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_syncal"))
            .args(args)
            .output()
            .unwrap()
    };
    let d = tempfile::tempdir().unwrap();
    let base = [
        "simulate",
        "--preset",
        "pavia",
        "--set",
        "rate_hz=5",
        "--quiet",
    ];
    // Default: one log, the CSV the project reads.
    let a = d.path().join("a");
    let o = run(&[&base[..], &["-o", a.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(a.join("trajectory.csv").is_file());
    assert!(!a.join("trajectory.out").exists() && !a.join("trajectory.mcap").exists());
    // SBET only: the project reads it with its week, and adjusts.
    let b = d.path().join("b");
    let o = run(&[&base[..], &["--logs", "sbet", "-o", b.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(b.join("trajectory.out").is_file() && !b.join("trajectory.csv").exists());
    let p = syncal::block::project::Project::load(&b.join("project.toml")).unwrap();
    assert_eq!(
        p.files.trajectory.as_deref(),
        Some(b.join("trajectory.out").as_path())
    );
    assert!(p.files.trajectory_gps_week.is_some());
    // Both projects adjust to the same Δt: the SBET path reads what the CSV path reads
    // (to the CSV's printed precision, not to a tolerance of "it ran").
    let dt = |dir: &std::path::Path| {
        let out = dir.join("out");
        let o = run(&[
            "adjust",
            dir.join("project.toml").to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap())
                .unwrap();
        (
            r["dt_ms"].as_f64().unwrap(),
            r["sigma_dt_ms"].as_f64().unwrap(),
        )
    };
    let (dt_csv, s_csv) = dt(&a);
    let (dt_sbet, s_sbet) = dt(&b);
    assert!((dt_csv - dt_sbet).abs() < 1e-6, "{dt_csv} vs {dt_sbet} ms");
    assert!((s_csv - s_sbet).abs() < 1e-9, "{s_csv} vs {s_sbet} ms");
    // And near the truth of the preset (10 ms).
    assert!(
        (dt_sbet - 10.0).abs() < 4.0 * s_sbet,
        "{dt_sbet} ± {s_sbet}"
    );
    // An unknown format is refused.
    let o = run(&[
        &base[..],
        &[
            "--logs",
            "csv,kml",
            "-o",
            d.path().join("c").to_str().unwrap(),
        ],
    ]
    .concat());
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown log format 'kml'"));
}

#[test]
fn the_default_flight_varies_its_speed_as_aircraft_do_and_zero_flies_constant() {
    let along_track_rms = |extra: &[&str]| {
        let mut set = vec!["rate_hz=5".to_string(), "cross_images=[]".to_string()];
        set.extend(extra.iter().map(|s| s.to_string()));
        let cfg = apply_overrides(&SimConfig::pavia(), None, &set).unwrap();
        let m = Mission::simulate(&cfg).unwrap();
        let mut speeds = Vec::new();
        for st in &m.flight.strips {
            let (a, b) = (st.exposure_s[0], st.exposure_s[st.exposure_s.len() - 1]);
            for k in 0..=200 {
                let s = a + (b - a) * k as f64 / 200.0;
                speeds.push(m.flight.state(m.flight.time_at(s)).velocity_map_mps.norm());
            }
        }
        let mean = speeds.iter().sum::<f64>() / speeds.len() as f64;
        let rms =
            (speeds.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / speeds.len() as f64).sqrt();
        (mean, rms)
    };
    let (mean, rms) = along_track_rms(&[]);
    println!("default: mean {mean:.2} m/s, rms {rms:.3} m/s");
    // 1.5 m/s rms by default; strips of 7 km see only part of the longest waves.
    assert!((0.9..2.1).contains(&rms), "{rms}");
    assert!((mean - SimConfig::pavia().speed_mps).abs() < 1.5, "{mean}");
    let (_, rms0) = along_track_rms(&["speed_rms_mps=0"]);
    assert!(rms0 < 0.05, "{rms0}");
    let (_, rms3) = along_track_rms(&["speed_rms_mps=3"]);
    assert!((rms3 / rms - 2.0).abs() < 0.05, "{rms3} vs {rms}");
}
