//! Writes a simulated mission as a ready project, in exactly the formats a user feeds
//! the product: the high-rate trajectory log as CSV, SBET and ROS 2 MCAP, the exposure events, the
//! exposure table (made by the product's own ingestion of the CSV log), the block CSVs,
//! `project.toml`, and `truth.json`. Every file is written atomically.

use super::mission::Mission;
use crate::block::project::{
    AdjustmentSection, BlockSection, CameraSection, ControlModel, FilesSection, Project,
    ShiftModel, SigmasSection, SnoopingSection,
};
use crate::block::tables::{
    EoObservationRow, ImageCoordinates, ImagePointRow, ImageRow, PointKind, PointRow,
};
use crate::error::{Error, Result};
use crate::frames::rotation::wrap_pi;
use crate::io::atomic::write_atomic;
use crate::io::nav::sbet::{self, SbetRecord};
use crate::io::project::tables::{
    write_eo_observations, write_image_points, write_images, write_points,
};
use std::path::{Path, PathBuf};

/// Which formats the trajectory log is written in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LogFormats {
    pub csv: bool,
    pub sbet: bool,
    pub mcap: bool,
}

impl Default for LogFormats {
    /// CSV only (the log read by the project and the exposure table).
    fn default() -> Self {
        LogFormats {
            csv: true,
            sbet: false,
            mcap: false,
        }
    }
}

impl LogFormats {
    /// Every format.
    pub fn all() -> Self {
        LogFormats {
            csv: true,
            sbet: true,
            mcap: true,
        }
    }

    /// From a list like `csv,sbet,mcap`.
    pub fn parse(text: &str) -> std::result::Result<Self, String> {
        let mut f = LogFormats {
            csv: false,
            sbet: false,
            mcap: false,
        };
        for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            match item {
                "csv" => f.csv = true,
                "sbet" => f.sbet = true,
                "mcap" => f.mcap = true,
                other => return Err(format!("unknown log format '{other}' (csv, sbet, mcap)")),
            }
        }
        if !(f.csv || f.sbet || f.mcap) {
            return Err("give at least one log format (csv, sbet, mcap)".into());
        }
        Ok(f)
    }
}

/// The files written (the logs only in the formats asked for).
#[derive(Clone, Debug)]
pub struct Written {
    pub dir: PathBuf,
    pub project: PathBuf,
    pub trajectory_csv: Option<PathBuf>,
    pub trajectory_sbet: Option<PathBuf>,
    pub trajectory_mcap: Option<PathBuf>,
    pub events: PathBuf,
    pub exposures: PathBuf,
    pub truth: PathBuf,
}

impl Written {
    /// The log the project reads: CSV, else SBET, else MCAP.
    pub fn trajectory(&self) -> Option<&PathBuf> {
        self.trajectory_csv
            .as_ref()
            .or(self.trajectory_sbet.as_ref())
            .or(self.trajectory_mcap.as_ref())
    }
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

fn image_rows(m: &Mission) -> Vec<ImageRow> {
    m.images
        .iter()
        .map(|im| ImageRow {
            image_id: im.image_id.clone(),
            camera_id: im.camera_id.clone(),
            strip_id: im.strip_id.to_string(),
            t_recorded_gps_s: im.t_recorded_gps_s.clone(),
            line: 0,
        })
        .collect()
}

fn image_point_rows(m: &Mission) -> Vec<ImagePointRow> {
    m.measurements
        .iter()
        .map(|o| ImagePointRow {
            image_id: m.images[o.image].image_id.clone(),
            point_id: m.points[o.point].id.clone(),
            coordinates: ImageCoordinates::Mm {
                x: o.x_mm,
                y: o.y_mm,
            },
            line: 0,
        })
        .collect()
}

/// GCPs and check points with their surveyed coordinates and σ's; tie points without.
fn point_rows(m: &Mission) -> Vec<PointRow> {
    let cfg = &m.config;
    m.points
        .iter()
        .map(|pt| {
            let (coords_m, sigma_m) = match (pt.kind, pt.surveyed_m) {
                (PointKind::Tie, _) | (_, None) => (None, None),
                (PointKind::Check, Some(s)) => (Some(s), Some(cfg.sigma_check_m)),
                (PointKind::Gcp, Some(s)) => (Some(s), Some(cfg.sigma_gcp_m)),
            };
            let kind = if coords_m.is_none() {
                PointKind::Tie
            } else {
                pt.kind
            };
            PointRow {
                point_id: pt.id.clone(),
                kind,
                coords_m,
                sigma_m,
                line: 0,
            }
        })
        .collect()
}

/// The true exterior orientations with noise of σ_eo (none when noise-free).
fn eo_rows(m: &Mission) -> Vec<EoObservationRow> {
    let cfg = &m.config;
    let mut rng = super::rng::Rng::stream(cfg.seed, "eo-observations");
    let (se, sa) = (cfg.sigma_eo_m, cfg.sigma_eo_mdeg);
    m.images
        .iter()
        .map(|im| {
            let mut n = || if cfg.noise_free { 0.0 } else { rng.normal() };
            let x: [f64; 3] = std::array::from_fn(|i| im.x_m[i] + se[i] * n());
            let a: [f64; 3] =
                std::array::from_fn(|i| im.omega_phi_kappa_deg[i] + sa[i] * 1e-3 * n());
            EoObservationRow {
                image_id: im.image_id.clone(),
                values: [x[0], x[1], x[2], a[0], a[1], a[2]],
                sigmas: [se[0], se[1], se[2], sa[0], sa[1], sa[2]],
                attitude: true,
                line: 0,
            }
        })
        .collect()
}

/// The log as CSV.
fn write_csv_log(m: &Mission, path: &Path) -> Result<()> {
    csv(
        path,
        crate::io::nav::csv::CANONICAL_HEADER,
        m.log.iter().map(|s| {
            crate::io::nav::csv::canonical_row(
                s.t,
                &s.position,
                &s.velocity_ned_mps,
                &s.attitude,
                &s.gyro_radps,
            )
        }),
    )
}

/// The log as an SBET, with a slowly varying wander angle.
fn write_sbet_log(m: &Mission, path: &Path) -> Result<()> {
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
    write_atomic(path, |w| w.write_all(&bytes))
}

/// The log as a ROS 2 MCAP: NavSatFix + Imu + TwistStamped (the GNSS topics at ≤ 10 Hz).
fn write_mcap_log(m: &Mission, path: &Path) -> Result<()> {
    let cfg = &m.config;
    let samples: Vec<crate::io::nav::mcap::write::NavSample> = m
        .log
        .iter()
        .map(|s| crate::io::nav::mcap::write::NavSample {
            t: s.t,
            position: s.position,
            velocity_ned_mps: s.velocity_ned_mps,
            attitude: s.attitude,
            gyro_radps: s.gyro_radps,
        })
        .collect();
    let gnss_every = (cfg.rate_hz / 10.0).round().max(1.0) as usize;
    crate::io::nav::mcap::write::write_ros2(path, &samples, gnss_every, cfg.sigma_position_m)
}

/// The logs in the formats asked for.
fn write_logs(m: &Mission, dir: &Path, logs: LogFormats) -> Result<[Option<PathBuf>; 3]> {
    let mut out = [None, None, None];
    if logs.csv {
        let p = dir.join("trajectory.csv");
        write_csv_log(m, &p)?;
        out[0] = Some(p);
    }
    if logs.sbet {
        let p = dir.join("trajectory.out");
        write_sbet_log(m, &p)?;
        out[1] = Some(p);
    }
    if logs.mcap {
        let p = dir.join("trajectory.mcap");
        write_mcap_log(m, &p)?;
        out[2] = Some(p);
    }
    Ok(out)
}

/// The exposure table, by the product's own ingestion of the written log at every image's
/// recorded epoch (on GPS time: the table a perfect pairing of the logged events gives).
fn write_exposures(m: &Mission, log: &Path, events: &Path, path: &Path) -> Result<()> {
    let input = crate::io::nav::TrajectoryInput {
        gps_week: Some(m.config.gps_week),
        ..Default::default()
    };
    let traj = crate::io::nav::read_trajectory(log, &input)?;
    let evs: Vec<crate::ingest::event::ExposureEvent> = m
        .images
        .iter()
        .enumerate()
        .map(|(k, im)| crate::ingest::event::ExposureEvent {
            id: im.image_id.clone(),
            time: crate::ingest::event::EventTime::Gps(im.t_recorded),
            line: k + 2,
            camera_offset_ned_m: None,
        })
        .collect();
    let ing = crate::ingest::ingest(
        traj,
        &evs,
        events,
        &crate::ingest::IngestOptions {
            origin: Some(m.frame.origin),
            ..Default::default()
        },
    )?;
    crate::io::project::exposures::write(path, &ing.table, "syncal simulate")
}

/// `model.csv`: the images as an SfM/AT tool delivers them — file name, projection centre
/// and ω φ κ (deg) in the mapping frame, no time (`syncal sync --model eo-csv:model.csv
/// --model-frame map --origin …`).
fn write_model(m: &Mission, path: &Path) -> Result<()> {
    csv(
        path,
        "name,x,y,z,omega,phi,kappa",
        m.images.iter().map(|im| {
            let [x, y, z] = im.x_m;
            let [o, p, k] = im.omega_phi_kappa_deg;
            format!(
                "{}.jpg,{x:.4},{y:.4},{z:.4},{o:.6},{p:.6},{k:.6}",
                im.image_id
            )
        }),
    )
}

/// The mission's cameras as the project declares them: the nominal interior orientation,
/// the lever arm known, the boresight to be estimated from zero.
fn cameras(cfg: &super::config::SimConfig) -> Vec<CameraSection> {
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
}

/// The project file of a mission: test D of the paper (spatio-temporal absolute control,
/// the simulated shift model, boresight and Δt estimated), the simulated σ's; its full log
/// is `trajectory` (a file name in the project's folder).
pub fn project_of(m: &Mission, trajectory: &str) -> Project {
    let cfg = &m.config;
    let o = m.frame.origin;
    Project {
        block: BlockSection {
            name: format!("{} (simulated, seed {})", cfg.name, cfg.seed),
            origin_lat_deg: o.lat_rad.to_degrees(),
            origin_lon_deg: o.lon_rad.to_degrees(),
            origin_h_m: o.h_m,
            crs: None,
            undulation_m: None,
            geoid: None,
        },
        files: FilesSection {
            images: "images.csv".into(),
            image_points: Some("image_points.csv".into()),
            points: Some("points.csv".into()),
            exposures: "exposures.csv".into(),
            eo_observations: None,
            trajectory: Some(trajectory.into()),
            trajectory_gps_week: trajectory.ends_with(".out").then_some(cfg.gps_week),
            trajectory_max_gap_s: None,
            trajectory_max_speed_mps: None,
        },
        cameras: cameras(cfg),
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
            time_offset: crate::block::project::TimeOffsetModel::FirstOrder,
            dt_per_strip: false,
            shift_drift: false,
            estimate_interior: false,
            estimate_distortion: false,
            max_iterations: None,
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
        output: Default::default(),
    }
}

/// `truth.json`: the configuration, the true calibration and every image and point.
fn write_truth(m: &Mission, logged: &[super::events::LoggedEvent], path: &Path) -> Result<()> {
    let cfg = &m.config;
    let of_image = |k: usize| {
        logged
            .iter()
            .find(|e| e.image == Some(k))
            .map(|e| e.id.clone())
    };
    let sync = serde_json::json!({
        "clock_offset_s": cfg.clock_offset_s,
        // exposure epoch = event tag + offset_s (the first camera's).
        "offset_s": cfg.dt_ms * 1e-3 - cfg.clock_offset_s,
        "pairs": m.images.iter().enumerate().filter_map(|(k, im)| Some(serde_json::json!({
            "image": format!("{}.jpg", im.image_id), "event": of_image(k)?}))).collect::<Vec<_>>(),
        "missed_images": m.images.iter().enumerate().filter(|(k, _)| of_image(*k).is_none())
            .map(|(_, im)| format!("{}.jpg", im.image_id)).collect::<Vec<_>>(),
        "extra_events": logged.iter().filter(|e| e.image.is_none()).map(|e| e.id.clone()).collect::<Vec<_>>(),
    });
    let truth = serde_json::json!({
        "config": cfg,
        "dt_ms": cfg.dt_ms,
        "boresight_deg": cfg.boresight_deg,
        "lever_arm_m": cfg.lever_arm_m,
        "nodal_m": cfg.nodal_m,
        "shift_model": cfg.shift,
        "strip_shifts_m": m.strip_shifts_m,
        "sync": sync,
        "images": m.images,
        "points": m.points,
        "blunders": m.measurements.iter().filter(|o| o.blunder).map(|o| serde_json::json!({
            "image_id": m.images[o.image].image_id, "point_id": m.points[o.point].id,
            "x_mm": o.x_mm, "true_x_mm": o.true_x_mm})).collect::<Vec<_>>(),
        "flight": { "length_m": m.flight.length_m, "duration_s": m.flight.duration_s(), "log_records": m.log.len() },
    });
    let json = serde_json::to_string_pretty(&truth).map_err(|e| Error::Config(e.to_string()))?;
    write_atomic(path, |w| w.write_all(json.as_bytes()))
}

/// Writes everything into `dir` (created if needed), the log as CSV.
pub fn write_project(m: &Mission, dir: &Path) -> Result<Written> {
    write_project_with(m, dir, LogFormats::default())
}

/// Writes everything into `dir` (created if needed), the log in the formats asked for.
pub fn write_project_with(m: &Mission, dir: &Path, logs: LogFormats) -> Result<Written> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let p = |name: &str| dir.join(name);
    let [traj_csv, traj_sbet, traj_mcap] = write_logs(m, dir, logs)?;
    let events = p("events.csv");
    let logged = super::events::logged_events(m);
    csv(
        &events,
        "image_id,t_gps_s",
        logged
            .iter()
            .map(|e| format!("{},{}", e.id, e.t.to_gps_seconds_string())),
    )?;
    write_model(m, &p("model.csv"))?;
    write_images(&p("images.csv"), &image_rows(m))?;
    write_image_points(&p("image_points.csv"), &image_point_rows(m))?;
    write_points(&p("points.csv"), &point_rows(m))?;
    // Exterior orientations as an external aerial triangulation would deliver them
    // (truth + noise of σ_eo), for EO-only calibration; not referenced by project.toml.
    write_eo_observations(&p("eo_observations.csv"), &eo_rows(m))?;
    let written = Written {
        dir: dir.to_path_buf(),
        project: p("project.toml"),
        trajectory_csv: traj_csv,
        trajectory_sbet: traj_sbet,
        trajectory_mcap: traj_mcap,
        events,
        exposures: p("exposures.csv"),
        truth: p("truth.json"),
    };
    let log = written
        .trajectory()
        .cloned()
        .ok_or_else(|| Error::Config("no log format to write".into()))?;
    write_exposures(m, &log, &written.events, &written.exposures)?;
    let log_name = log
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let text = project_of(m, &log_name).to_toml()?;
    write_atomic(&written.project, |w| {
        writeln!(
            w,
            "# syncal block project, written by `syncal simulate` ({})",
            m.config.name
        )?;
        w.write_all(text.as_bytes())
    })?;
    write_truth(m, &logged, &written.truth)?;
    Ok(written)
}
