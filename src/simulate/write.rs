//! Writes a simulated mission as a ready project, in exactly the formats a user feeds
//! the product: the high-rate trajectory log as CSV, SBET and ROS 2 MCAP, the exposure events, the
//! exposure table (made by the product's own ingestion of the CSV log), the block CSVs,
//! `project.toml`, and `truth.json`. Every file is written atomically.

use super::mission::{Mission, PointKind};
use crate::error::{Error, Result};
use crate::frames::rotation::wrap_pi;
use crate::io::atomic::write_atomic;
use crate::io::project::{
    AdjustmentSection, BlockSection, CameraSection, ControlModel, FilesSection, Project,
    ShiftModel, SigmasSection, SnoopingSection,
};
use crate::io::sbet::{self, SbetRecord};
use std::path::{Path, PathBuf};

/// The files written.
#[derive(Clone, Debug)]
pub struct Written {
    pub dir: PathBuf,
    pub project: PathBuf,
    pub trajectory_csv: PathBuf,
    pub trajectory_sbet: PathBuf,
    pub trajectory_mcap: PathBuf,
    pub events: PathBuf,
    pub exposures: PathBuf,
    pub truth: PathBuf,
}

fn csv(path: &Path, header: &str, rows: impl Iterator<Item = String>) -> Result<()> {
    write_atomic(path, |w| {
        writeln!(w, "{header}")?;
        for r in rows {
            writeln!(w, "{r}")?;
        }
        Ok(())
    })
}

/// Writes everything into `dir` (created if needed).
pub fn write_project(m: &Mission, dir: &Path) -> Result<Written> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let cfg = &m.config;
    let p = |name: &str| dir.join(name);

    // Trajectory log, CSV.
    let traj_csv = p("trajectory.csv");
    csv(
        &traj_csv,
        crate::io::csv_trajectory::CANONICAL_HEADER,
        m.log.iter().map(|s| {
            crate::io::csv_trajectory::canonical_row(
                s.t,
                &s.position,
                &s.velocity_ned_mps,
                &s.attitude,
                &s.gyro_radps,
            )
        }),
    )?;
    // The same log as an SBET (with a slowly varying wander angle).
    let traj_sbet = p("trajectory.out");
    let recs: Vec<SbetRecord> = m
        .log
        .iter()
        .map(|s| {
            let wander = wrap_pi(0.2 + 1e-4 * s.t.seconds_since(m.t0));
            SbetRecord::from_nav(
                s.t.seconds_of_week(),
                &s.position,
                &s.velocity_ned_mps,
                &s.attitude,
                wander,
                [0.0; 3],
                [s.gyro_radps[0], s.gyro_radps[1], s.gyro_radps[2]],
            )
        })
        .collect();
    let bytes = sbet::encode(&recs);
    write_atomic(&traj_sbet, |w| w.write_all(&bytes))?;

    // The same log as a ROS 2 MCAP: NavSatFix + Imu + TwistStamped (GNSS topics at ≤ 10 Hz).
    let traj_mcap = p("trajectory.mcap");
    let samples: Vec<crate::io::mcap_write::NavSample> = m
        .log
        .iter()
        .map(|s| crate::io::mcap_write::NavSample {
            t: s.t,
            position: s.position,
            velocity_ned_mps: s.velocity_ned_mps,
            attitude: s.attitude,
            gyro_radps: s.gyro_radps,
        })
        .collect();
    let gnss_every = (cfg.rate_hz / 10.0).round().max(1.0) as usize;
    crate::io::mcap_write::write_ros2(&traj_mcap, &samples, gnss_every, cfg.sigma_position_m)?;

    // Events and the block tables.
    let events = p("events.csv");
    csv(
        &events,
        "image_id,t_gps_s",
        m.images
            .iter()
            .map(|im| format!("{},{}", im.image_id, im.t_recorded_gps_s)),
    )?;
    csv(
        &p("images.csv"),
        "image_id,camera_id,strip_id,t_recorded_gps_s",
        m.images.iter().map(|im| {
            format!(
                "{},{},{},{}",
                im.image_id, im.camera_id, im.strip_id, im.t_recorded_gps_s
            )
        }),
    )?;
    csv(
        &p("image_points.csv"),
        "image_id,point_id,x_mm,y_mm",
        m.measurements.iter().map(|o| {
            format!(
                "{},{},{:.9},{:.9}",
                m.images[o.image].image_id, m.points[o.point].id, o.x_mm, o.y_mm
            )
        }),
    )?;
    let sg = cfg.sigma_gcp_m;
    csv(
        &p("points.csv"),
        "point_id,kind,e_m,n_m,u_m,sigma_e_m,sigma_n_m,sigma_u_m",
        m.points.iter().map(|pt| match (pt.kind, pt.surveyed_m) {
            (PointKind::Tie, _) | (_, None) => format!("{},tie,,,,,,", pt.id),
            (k, Some(s)) => {
                let sg = if k == PointKind::Check {
                    cfg.sigma_check_m
                } else {
                    sg
                };
                format!(
                    "{},{},{:.6},{:.6},{:.6},{},{},{}",
                    pt.id,
                    k.as_str(),
                    s[0],
                    s[1],
                    s[2],
                    sg[0],
                    sg[1],
                    sg[2]
                )
            }
        }),
    )?;

    // Exterior orientations as an external aerial triangulation would deliver them
    // (truth + noise of σ_eo), for EO-only calibration; not referenced by project.toml.
    let mut rng = super::rng::Rng::stream(cfg.seed, "eo-observations");
    let (se, sa) = (cfg.sigma_eo_m, cfg.sigma_eo_mdeg);
    csv(
        &p("eo_observations.csv"),
        "image_id,x_m,y_m,z_m,omega_deg,phi_deg,kappa_deg,sigma_x_m,sigma_y_m,sigma_z_m,sigma_omega_mdeg,sigma_phi_mdeg,sigma_kappa_mdeg",
        m.images.iter().map(|im| {
            let mut n = || if cfg.noise_free { 0.0 } else { rng.normal() };
            let x: [f64; 3] = std::array::from_fn(|i| im.x_m[i] + se[i] * n());
            let a: [f64; 3] = std::array::from_fn(|i| im.omega_phi_kappa_deg[i] + sa[i] * 1e-3 * n());
            format!(
                "{},{:.6},{:.6},{:.6},{:.10},{:.10},{:.10},{},{},{},{},{},{}",
                im.image_id, x[0], x[1], x[2], a[0], a[1], a[2], se[0], se[1], se[2], sa[0], sa[1], sa[2]
            )
        }),
    )?;

    // The exposure table, by the product's own ingestion of the CSV log.
    let exposures = p("exposures.csv");
    let traj = crate::io::csv_trajectory::read_trajectory(&traj_csv, &Default::default())?;
    let evs = crate::io::events::read_events(&events, crate::io::events::EventFormat::Csv, None)?;
    let ing = crate::ingest::ingest(
        traj,
        &evs,
        &events,
        &crate::ingest::IngestOptions {
            origin: Some(m.frame.origin),
            ..Default::default()
        },
    )?;
    crate::io::exposures::write(&exposures, &ing, "syncal simulate")?;

    // Project file.
    let o = m.frame.origin;
    let project = Project {
        block: BlockSection {
            name: format!("{} (simulated, seed {})", cfg.name, cfg.seed),
            origin_lat_deg: o.lat_rad.to_degrees(),
            origin_lon_deg: o.lon_rad.to_degrees(),
            origin_h_m: o.h_m,
        },
        files: FilesSection {
            images: "images.csv".into(),
            image_points: Some("image_points.csv".into()),
            points: Some("points.csv".into()),
            exposures: "exposures.csv".into(),
            eo_observations: None,
            trajectory: Some("trajectory.csv".into()),
            trajectory_gps_week: None,
        },
        cameras: {
            let mut cams = vec![CameraSection {
                id: "cam1".into(),
                c_mm: cfg.c_mm,
                x0_mm: 0.0,
                y0_mm: 0.0,
                format_x_mm: cfg.format_mm,
                format_y_mm: cfg.format_mm,
                pixel_mm: cfg.pixel_mm,
                lever_arm_m: cfg.lever_arm_m,
                boresight_deg: [0.0; 3],
                nodal_m: cfg.nodal_m,
                k1_per_mm2: 0.0,
                k2_per_mm4: 0.0,
                p1_per_mm: 0.0,
                p2_per_mm: 0.0,
            }];
            if let Some(c2) = &cfg.camera2 {
                let mut second = cams[0].clone();
                second.id = "cam2".into();
                second.lever_arm_m = c2.lever_arm_m;
                cams.push(second);
            }
            cams
        },
        adjustment: AdjustmentSection {
            control: ControlModel::SpatioTemporalAbsolute,
            shift: match cfg.shift {
                super::config::ShiftTruth::None => ShiftModel::None,
                super::config::ShiftTruth::Block => ShiftModel::Block,
                super::config::ShiftTruth::Strip => ShiftModel::Strip,
            },
            estimate_boresight: true,
            estimate_lever_arm: false,
            estimate_dt: true,
            attitude_rate: false,
            map_from_nav: crate::frames::MapFromNavForm::Rigorous,
            time_offset: crate::io::project::TimeOffsetModel::FirstOrder,
            dt_per_strip: false,
            shift_drift: false,
            estimate_interior: false,
            estimate_distortion: false,
        },
        sigmas: SigmasSection {
            image_mm: [cfg.sigma_image_mm; 2],
            position_m: cfg.sigma_position_m,
            attitude_mdeg: cfg.sigma_attitude_mdeg,
            velocity_mps: cfg.sigma_velocity_mps,
            relative_position_m: None,
            relative_attitude_mdeg: None,
        },
        snooping: SnoopingSection::default(),
        priors: Default::default(),
    };
    let project_path = p("project.toml");
    let text = project.to_toml()?;
    write_atomic(&project_path, |w| {
        writeln!(
            w,
            "# syncal block project, written by `syncal simulate` ({})",
            cfg.name
        )?;
        w.write_all(text.as_bytes())
    })?;

    // Truth.
    let truth_path = p("truth.json");
    let truth = serde_json::json!({
        "config": cfg,
        "dt_ms": cfg.dt_ms,
        "boresight_deg": cfg.boresight_deg,
        "lever_arm_m": cfg.lever_arm_m,
        "nodal_m": cfg.nodal_m,
        "shift_model": cfg.shift,
        "strip_shifts_m": m.strip_shifts_m,
        "images": m.images,
        "points": m.points,
        "blunders": m.measurements.iter().filter(|o| o.blunder).map(|o| serde_json::json!({
            "image_id": m.images[o.image].image_id, "point_id": m.points[o.point].id,
            "x_mm": o.x_mm, "true_x_mm": o.true_x_mm})).collect::<Vec<_>>(),
        "flight": { "length_m": m.flight.length_m, "duration_s": m.flight.duration_s(), "log_records": m.log.len() },
    });
    let json = serde_json::to_string_pretty(&truth).map_err(|e| Error::Config(e.to_string()))?;
    write_atomic(&truth_path, |w| w.write_all(json.as_bytes()))?;
    Ok(Written {
        dir: dir.to_path_buf(),
        project: project_path,
        trajectory_csv: traj_csv,
        trajectory_sbet: traj_sbet,
        trajectory_mcap: traj_mcap,
        events,
        exposures,
        truth: truth_path,
    })
}
