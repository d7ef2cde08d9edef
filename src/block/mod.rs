//! Integrated sensor orientation of a block: read the project ([`data`]), build the
//! problem ([`build`]), adjust with the engine (optionally with data snooping), and
//! summarise the calibration, precision and check-point accuracy ([`Outcome`]).

pub mod build;
pub mod data;

use crate::adjust::{adjust_with_snooping, IterationInfo, SnoopingOptions, SolverOptions};
use crate::error::Result;
use crate::io::project::Project;
use build::{Built, ObsKind};
use data::{BlockData, Kind};
use serde::Serialize;
use std::path::Path;

/// A value with its a-posteriori σ.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Estimate3 {
    pub value: [f64; 3],
    pub sigma: [f64; 3],
}

/// One GPS shift.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ShiftEstimate {
    pub name: String,
    pub value_m: [f64; 3],
    pub sigma_m: [f64; 3],
    /// Linear drift (m/s) with σ, when estimated.
    pub drift_mps: Option<Estimate3>,
    /// Correlation of Δt with each component (when Δt is estimated).
    pub corr_dt: Option<[f64; 3]>,
}

/// The calibration of one camera (what is estimated).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CameraCalibration {
    pub id: String,
    pub boresight_mdeg: Option<Estimate3>,
    pub lever_arm_m: Option<Estimate3>,
    pub interior_mm: Option<Estimate3>,
}

/// A time offset of one strip (or of the block).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DtEstimate {
    pub strip: String,
    pub dt_ms: f64,
    pub sigma_dt_ms: f64,
}

/// Check-point accuracy.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CheckPoints {
    pub count: usize,
    pub rms_mm: [f64; 3],
    pub max_mm: [f64; 3],
}

/// σ̂0 of an observation group.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Group {
    pub name: String,
    pub observations: usize,
    pub redundancy: f64,
    pub sigma0: f64,
}

/// A rejected observation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Rejected {
    pub group: String,
    pub what: String,
    pub component: usize,
    pub w: f64,
}

/// Per-image results.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ImageResult {
    pub image_id: String,
    pub x_m: [f64; 3],
    pub omega_phi_kappa_deg: [f64; 3],
    pub sigma_x_mm: [f64; 3],
    pub sigma_opk_mdeg: [f64; 3],
}

/// Per-point results.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PointResult {
    pub point_id: String,
    pub kind: Kind,
    pub coords_m: [f64; 3],
    pub sigma_mm: [f64; 3],
    /// Adjusted − known, for check points (mm).
    pub check_diff_mm: Option<[f64; 3]>,
}

/// Everything an adjustment produces.
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    pub block: String,
    pub control: crate::io::project::ControlModel,
    pub shift_model: crate::io::project::ShiftModel,
    pub iterations: usize,
    pub converged: bool,
    pub final_cost: f64,
    pub observations: usize,
    pub unknowns: usize,
    pub redundancy: usize,
    pub sigma0: f64,
    pub groups: Vec<Group>,
    pub dt_ms: Option<f64>,
    pub sigma_dt_ms: Option<f64>,
    /// Every estimated Δt (one entry, "block", unless `dt_per_strip`).
    pub dt_estimates: Vec<DtEstimate>,
    pub shifts: Vec<ShiftEstimate>,
    pub boresight_mdeg: Option<Estimate3>,
    pub lever_arm_m: Option<Estimate3>,
    pub corr_dt_lever_arm: Option<[f64; 3]>,
    /// Self-calibrated interior orientation (c, x0, y0 in mm).
    pub interior_mm: Option<Estimate3>,
    /// Per camera (the single-camera fields above are the first camera's).
    pub cameras: Vec<CameraCalibration>,
    /// Self-calibrated distortion (k1, k2, p1, p2) and σ's.
    pub distortion: Option<([f64; 4], [f64; 4])>,
    pub check_points: CheckPoints,
    pub mean_eo_sigma_mm: [f64; 3],
    pub mean_eo_sigma_mdeg: [f64; 3],
    pub mean_tie_sigma_mm: [f64; 3],
    pub rejected: Vec<Rejected>,
    pub diagnostics: Vec<String>,
    pub images: Vec<ImageResult>,
    pub points: Vec<PointResult>,
    /// Per observation: (group, description, component, residual, redundancy, w, rejected).
    #[serde(skip)]
    pub residuals: Vec<(String, String, usize, f64, f64, f64, bool)>,
}

fn mean3(v: &[[f64; 3]]) -> [f64; 3] {
    let n = v.len().max(1) as f64;
    std::array::from_fn(|i| v.iter().map(|x| x[i]).sum::<f64>() / n)
}

fn describe(data: &BlockData, k: &ObsKind) -> String {
    match k {
        ObsKind::Image { image, point } => format!(
            "{} {}",
            data.images[*image].image_id, data.points[*point].point_id
        ),
        ObsKind::Gcp { point } => data.points[*point].point_id.clone(),
        ObsKind::Eo { image } => data.images[*image].image_id.clone(),
        ObsKind::Prior { what } => what.clone(),
        ObsKind::Position { image } | ObsKind::Attitude { image } | ObsKind::Velocity { image } => {
            data.images[*image].image_id.clone()
        }
        ObsKind::RelativePosition { from, image } | ObsKind::RelativeAttitude { from, image } => {
            format!(
                "{}→{}",
                data.images[*from].image_id, data.images[*image].image_id
            )
        }
    }
}

/// Adjusts a project; `progress` sees every iteration.
pub fn adjust(project: &Project, progress: &mut dyn FnMut(&IterationInfo)) -> Result<Outcome> {
    let data = data::load(project)?;
    let built = build::build(project, &data)?;
    run(project, &data, built, progress)
}

fn to3(v: &[f64]) -> [f64; 3] {
    [v[0], v[1], v[2]]
}

fn run(
    project: &Project,
    data: &BlockData,
    mut b: Built,
    progress: &mut dyn FnMut(&IterationInfo),
) -> Result<Outcome> {
    let opts = SolverOptions {
        max_iterations: 30,
        ..Default::default()
    };
    let snoop = SnoopingOptions {
        critical: project.snooping.critical,
        ..Default::default()
    };
    let mut sn = adjust_with_snooping(
        &mut b.problem,
        &opts,
        project.snooping.enabled.then_some(&snoop),
        progress,
    )?;
    let prob = &b.problem;
    let adj = &mut sn.adjusted;
    let s0 = adj.sigma0;
    let sig = |adj: &mut crate::adjust::Adjusted, id| {
        adj.sigmas(prob, id).unwrap_or_else(|| vec![f64::NAN; 3])
    };
    // Calibration.
    let (dt_ms, sigma_dt_ms) = match b.dt {
        Some(id) => (Some(prob.values(id)[0] * 1e3), Some(sig(adj, id)[0] * 1e3)),
        None => (None, None),
    };
    let dt_estimates: Vec<DtEstimate> = b
        .dts
        .iter()
        .map(|(n, id)| DtEstimate {
            strip: n.clone(),
            dt_ms: prob.values(*id)[0] * 1e3,
            sigma_dt_ms: sig(adj, *id)[0] * 1e3,
        })
        .collect();
    let mut shifts = Vec::new();
    for (k, &id) in b.shifts.iter().enumerate() {
        let corr_dt =
            b.dt.and_then(|dt| adj.correlations(prob, &[dt, id]))
                .map(|c| [c[0][1], c[0][2], c[0][3]]);
        let drift_mps = b.drifts.get(k).map(|&d| Estimate3 {
            value: to3(prob.values(d)),
            sigma: to3(&sig(adj, d)),
        });
        shifts.push(ShiftEstimate {
            name: b.shift_names[k].clone(),
            value_m: to3(prob.values(id)),
            sigma_m: to3(&sig(adj, id)),
            drift_mps,
            corr_dt,
        });
    }
    let boresight_mdeg = b.boresight.map(|id| Estimate3 {
        value: to3(prob.values(id)).map(|v| v.to_degrees() * 1e3),
        sigma: to3(&sig(adj, id)).map(|v| v.to_degrees() * 1e3),
    });
    let lever_arm_m = b.lever_arm.map(|id| Estimate3 {
        value: to3(prob.values(id)),
        sigma: to3(&sig(adj, id)),
    });
    let interior_mm = b.interior.map(|id| Estimate3 {
        value: to3(prob.values(id)),
        sigma: to3(&sig(adj, id)),
    });
    let distortion = b.distortion.map(|id| {
        let v = prob.values(id);
        let s = adj.sigmas(prob, id).unwrap_or_else(|| vec![f64::NAN; 4]);
        ([v[0], v[1], v[2], v[3]], [s[0], s[1], s[2], s[3]])
    });
    let cameras: Vec<CameraCalibration> = b
        .cameras
        .iter()
        .map(|c| CameraCalibration {
            id: c.id.clone(),
            boresight_mdeg: c.boresight.map(|id| Estimate3 {
                value: to3(prob.values(id)).map(|v| v.to_degrees() * 1e3),
                sigma: to3(&sig(adj, id)).map(|v| v.to_degrees() * 1e3),
            }),
            lever_arm_m: c.lever_arm.map(|id| Estimate3 {
                value: to3(prob.values(id)),
                sigma: to3(&sig(adj, id)),
            }),
            interior_mm: c.interior.map(|id| Estimate3 {
                value: to3(prob.values(id)),
                sigma: to3(&sig(adj, id)),
            }),
        })
        .collect();
    let corr_dt_lever_arm = match (b.dt, b.lever_arm) {
        (Some(dt), Some(la)) => adj
            .correlations(prob, &[dt, la])
            .map(|c| [c[0][1], c[0][2], c[0][3]]),
        _ => None,
    };
    // Images and points.
    let mut images = Vec::new();
    for (i, &id) in b.eo.iter().enumerate() {
        let v = prob.values(id);
        let s = sig(adj, id);
        images.push(ImageResult {
            image_id: data.images[i].image_id.clone(),
            x_m: [v[0], v[1], v[2]],
            omega_phi_kappa_deg: [v[3].to_degrees(), v[4].to_degrees(), v[5].to_degrees()],
            sigma_x_mm: [s[0] * 1e3, s[1] * 1e3, s[2] * 1e3],
            sigma_opk_mdeg: [
                s[3].to_degrees() * 1e3,
                s[4].to_degrees() * 1e3,
                s[5].to_degrees() * 1e3,
            ],
        });
    }
    let mut points = Vec::new();
    for (k, &id) in b.points.iter().enumerate() {
        let p = &data.points[k];
        let v = to3(prob.values(id));
        let s = sig(adj, id);
        let check_diff_mm = match (p.kind, p.coords_m) {
            (Kind::Check, Some(c)) => Some(std::array::from_fn(|i| (v[i] - c[i]) * 1e3)),
            _ => None,
        };
        points.push(PointResult {
            point_id: p.point_id.clone(),
            kind: p.kind,
            coords_m: v,
            sigma_mm: [s[0] * 1e3, s[1] * 1e3, s[2] * 1e3],
            check_diff_mm,
        });
    }
    let diffs: Vec<[f64; 3]> = points.iter().filter_map(|p| p.check_diff_mm).collect();
    let check_points = CheckPoints {
        count: diffs.len(),
        rms_mm: std::array::from_fn(|i| {
            (diffs.iter().map(|d| d[i] * d[i]).sum::<f64>() / diffs.len().max(1) as f64).sqrt()
        }),
        max_mm: std::array::from_fn(|i| diffs.iter().map(|d| d[i].abs()).fold(0.0, f64::max)),
    };
    let mean_eo_sigma_mm = mean3(&images.iter().map(|i| i.sigma_x_mm).collect::<Vec<_>>());
    let mean_eo_sigma_mdeg = mean3(&images.iter().map(|i| i.sigma_opk_mdeg).collect::<Vec<_>>());
    let mean_tie_sigma_mm = mean3(
        &points
            .iter()
            .filter(|p| p.kind == Kind::Tie)
            .map(|p| p.sigma_mm)
            .collect::<Vec<_>>(),
    );
    let groups = sn
        .groups
        .iter()
        .filter(|g| g.observations > 0)
        .map(|g| Group {
            name: g.name.clone(),
            observations: g.observations,
            redundancy: g.redundancy,
            sigma0: g.sigma0,
        })
        .collect();
    let rejected: Vec<Rejected> = sn
        .rejected
        .iter()
        .map(|r| Rejected {
            group: r.group.clone(),
            what: b.obs.get(r.residual_block).map_or_else(
                || format!("observation {}", r.residual_block),
                |k| describe(data, k),
            ),
            component: r.component,
            w: r.standardized,
        })
        .collect();
    let rejected_blocks: std::collections::HashSet<usize> =
        sn.rejected.iter().map(|r| r.residual_block).collect();
    let residuals = sn
        .observations
        .iter()
        .map(|o| {
            let g = prob
                .group_name(
                    prob.residual(crate::adjust::ResidualId(o.residual_block))
                        .group,
                )
                .to_string();
            (
                g,
                b.obs.get(o.residual_block).map_or_else(
                    || format!("observation {}", o.residual_block),
                    |k| describe(data, k),
                ),
                o.component,
                o.residual,
                o.redundancy,
                o.standardized,
                rejected_blocks.contains(&o.residual_block),
            )
        })
        .collect();
    // Diagnostics in words.
    let mut diagnostics = Vec::new();
    if let (Some(sdt), Some(_)) = (sigma_dt_ms, dt_ms) {
        let worst = shifts
            .iter()
            .filter_map(|s| s.corr_dt)
            .flat_map(|c| c.into_iter())
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let speed = data
            .exposures
            .iter()
            .map(|e| e.velocity_map_mps.norm())
            .sum::<f64>()
            / data.exposures.len().max(1) as f64;
        if worst > 0.99 {
            diagnostics.push(format!(
                "the time offset is barely determinable: σ_Δt = {sdt:.2} ms ({:.0} mm along track at {speed:.0} m/s), correlation with the GPS shifts up to {worst:.3}. At near-constant speed a shift per strip absorbs v·Δt. Cure: one shift per block (if the GPS reference allows), speed changes at the strip ends, or cross strips.",
                sdt * 1e-3 * speed * 1e3
            ));
        }
    }
    if !sn.summary.converged {
        diagnostics.push(format!(
            "the adjustment did not converge: {}",
            sn.summary.reason
        ));
    }
    Ok(Outcome {
        block: project.block.name.clone(),
        control: project.adjustment.control,
        shift_model: project.adjustment.shift,
        iterations: sn.summary.iterations,
        converged: sn.summary.converged,
        final_cost: sn.summary.final_cost,
        observations: adj.observations,
        unknowns: adj.unknowns,
        redundancy: adj.redundancy,
        sigma0: s0,
        groups,
        dt_ms,
        sigma_dt_ms,
        dt_estimates,
        shifts,
        boresight_mdeg,
        lever_arm_m,
        corr_dt_lever_arm,
        interior_mm,
        cameras,
        distortion,
        check_points,
        mean_eo_sigma_mm,
        mean_eo_sigma_mdeg,
        mean_tie_sigma_mm,
        rejected,
        diagnostics,
        images,
        points,
        residuals,
    })
}

/// Loads a project file and adjusts it.
pub fn adjust_file(path: &Path, progress: &mut dyn FnMut(&IterationInfo)) -> Result<Outcome> {
    let project = Project::load(path)?;
    adjust(&project, progress)
}
