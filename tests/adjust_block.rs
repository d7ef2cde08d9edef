//! Integrated sensor orientation of simulated blocks against their truth.

#[path = "../tools/mc_common.rs"]
mod mc_common;

use std::path::{Path, PathBuf};
use syncal::block::project::{ControlModel, Project, ShiftModel};
use syncal::block::Outcome;
use syncal::io::project::block::adjust_file;
use syncal::simulate::{apply_overrides, write_project, Mission, SimConfig};

fn simulate(preset: &str, sets: &[&str]) -> (Mission, tempfile::TempDir, PathBuf) {
    let mut items: Vec<String> = vec!["rate_hz=10".into()];
    items.extend(sets.iter().map(|s| s.to_string()));
    let cfg = apply_overrides(&SimConfig::preset(preset).unwrap(), None, &items).unwrap();
    let m = Mission::simulate(&cfg).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let w = write_project(&m, dir.path()).unwrap();
    (m, dir, w.project)
}

/// Writes a variant of a project with another control / shift model.
fn variant(project: &Path, control: ControlModel, shift: ShiftModel, name: &str) -> PathBuf {
    let mut p = Project::load(project).unwrap();
    p.adjustment.control = control;
    p.adjustment.shift = shift;
    let path = project.with_file_name(name);
    std::fs::write(&path, p.to_toml().unwrap()).unwrap();
    path
}

fn run(project: &Path) -> Outcome {
    adjust_file(project, &mut |_| {}).unwrap()
}

/// Adjusts a variant of a project edited by `edit`, written beside it as `name`.
fn run_edited(project: &Path, name: &str, edit: impl FnOnce(&mut Project)) -> Outcome {
    let mut p = Project::load(project).unwrap();
    edit(&mut p);
    let path = project.with_file_name(name);
    std::fs::write(&path, p.to_toml().unwrap()).unwrap();
    run(&path)
}

fn eo_errors(m: &Mission, o: &Outcome) -> (f64, f64) {
    let mut ep: f64 = 0.0;
    let mut ea: f64 = 0.0;
    for (im, r) in m.images.iter().zip(&o.images) {
        assert_eq!(im.image_id, r.image_id);
        for k in 0..3 {
            ep = ep.max((im.x_m[k] - r.x_m[k]).abs());
            ea = ea.max(
                (im.omega_phi_kappa_deg[k] - r.omega_phi_kappa_deg[k])
                    .abs()
                    .to_radians(),
            );
        }
    }
    (ep, ea)
}

#[test]
fn noise_free_spatial_absolute_block_recovers_the_truth() {
    // Δt = 0: eq. 1–2 then describe the simulation exactly.
    let (m, _d, project) = simulate("pavia", &["noise_free=true", "dt_ms=0"]);
    let p = variant(
        &project,
        ControlModel::SpatialAbsolute,
        ShiftModel::Block,
        "spatial.toml",
    );
    let o = run(&p);
    assert!(o.converged);
    assert!(o.dt_ms().is_none());
    let (ep, ea) = eo_errors(&m, &o);
    println!(
        "spatial, noise-free: EO position {ep:.2e} m, attitude {ea:.2e} rad, σ̂0 {:.2e}",
        o.sigma0.unwrap()
    );
    // Limits: R_l'^l is evaluated at the observed position, which carries the 0.2 m GPS
    // shift (0.2 m / 6.4e6 m ≈ 3e-8 rad of meridian convergence and level tilt, ≈ 1e-5 m at
    // the ground), and the files' printed digits (1e-6 m, 1e-9 mm).
    assert!(ep < 3e-5, "{ep}");
    assert!(ea < 4e-8, "{ea}");
    let s = &o.shifts[0].value_m;
    for k in 0..3 {
        assert!((s[k] - m.config.shift_m[k]).abs() < 3e-5, "shift {s:?}");
    }
    let b = o.boresight_mdeg().unwrap().value;
    for k in 0..3 {
        assert!(
            (b[k] - m.config.boresight_deg[k] * 1e3).abs() < 4e-3,
            "boresight {b:?} mdeg"
        );
    }
    for p in &o.points {
        let t = m.points.iter().find(|q| q.id == p.point_id).unwrap();
        for k in 0..3 {
            assert!(
                (p.coords_m[k] - t.true_m[k]).abs() < 3e-5,
                "{} {k}",
                p.point_id
            );
        }
    }
}

#[test]
fn noise_free_spatio_temporal_block_recovers_dt_shift_and_boresight() {
    // Straight, level strips at constant speed: eq. 3 holds to first order in Δt; the
    // remaining model error is the attitude change over Δt (≈ 1e-7 rad) that eq. 2 ignores.
    let (m, _d, project) = simulate(
        "pavia",
        &[
            "noise_free=true",
            "wander_deg=0",
            "speed_variation=0",
            "speed_rms_mps=0",
        ],
    );
    let o = run(&project);
    assert!(o.converged);
    let dt = o.dt_ms().unwrap();
    let (ep, ea) = eo_errors(&m, &o);
    println!(
        "spatio-temporal, noise-free: Δt {dt} ms, EO position {ep:.2e} m, attitude {ea:.2e} rad"
    );
    assert!((dt - m.config.dt_ms).abs() < 1e-5 * m.config.dt_ms, "{dt}");
    assert!(ep < 1e-4, "{ep}");
    assert!(ea < 1e-6, "{ea}");
    let s = &o.shifts[0].value_m;
    for k in 0..3 {
        assert!((s[k] - m.config.shift_m[k]).abs() < 1e-4, "shift {s:?}");
    }
}

#[test]
fn noisy_blocks_estimate_dt_within_three_sigma_and_test_c_is_diagnosed() {
    let mut sigma_d = 0.0;
    for seed in ["seed=11", "seed=12", "seed=13"] {
        let (m, _d, project) = simulate("pavia", &[seed]);
        let o = run(&project);
        let (dt, sd) = (o.dt_ms().unwrap(), o.sigma_dt_ms().unwrap());
        println!(
            "{seed}: Δt = {dt:.3} ± {sd:.3} ms (truth {}), CP RMS {:?} mm",
            m.config.dt_ms, o.check_points.rms_mm
        );
        assert!((dt - m.config.dt_ms).abs() < 3.0 * sd, "{dt} ± {sd}");
        // Redundancy in the thousands: σ̂0 estimates 1 to a few per cent.
        let s0 = o.sigma0.unwrap();
        assert!((0.9..1.1).contains(&s0), "σ̂0 {s0} at r = {}", o.redundancy);
        let warnings: Vec<_> = o
            .diagnostics
            .iter()
            .filter(|d| d.severity >= syncal::block::Severity::Warning)
            .collect();
        assert!(warnings.is_empty(), "{warnings:?}");
        sigma_d = sd;
    }
    // Test C: one shift per strip at near-constant speed → Δt barely determinable, said
    // with the cure that fits (one shift per block, speed changes, cross strips).
    let (_m, _d, project) = simulate(
        "pavia",
        &["seed=11", "speed_variation=0.002", "speed_rms_mps=0"],
    );
    let c = run(&variant(
        &project,
        ControlModel::SpatioTemporalAbsolute,
        ShiftModel::Strip,
        "c.toml",
    ));
    let sd_c = c.sigma_dt_ms().unwrap();
    println!(
        "test C: σ_Δt = {sd_c:.2} ms (test D {sigma_d:.3} ms); {:?}",
        c.diagnostics
    );
    assert!(sd_c > 5.0 * sigma_d, "σ_Δt C {sd_c} vs D {sigma_d}");
    let d = c
        .diagnostics
        .iter()
        .find(|d| d.code == syncal::block::diagnostic::Code::DtStripShiftCorrelation)
        .unwrap_or_else(|| panic!("{:?}", c.diagnostics));
    assert!(d.message.contains("one shift per block"), "{}", d.message);
    assert!(d.values["max_abs_correlation"] > 0.99, "{d:?}");
    assert_eq!(c.shifts.len(), 11);
}

#[test]
fn test_e_speed_changes_at_strip_ends_decorrelate_dt_from_strip_shifts() {
    let (_m, _d, project) = simulate(
        "pavia",
        &["seed=21", "speed_variation=0.002", "speed_rms_mps=0"],
    );
    let c = run(&variant(
        &project,
        ControlModel::SpatioTemporalAbsolute,
        ShiftModel::Strip,
        "c.toml",
    ));
    let (_m, _d2, project) = simulate(
        "pavia-nonconst",
        &["seed=21", "speed_variation=0.002", "speed_rms_mps=0"],
    );
    let e = run(&variant(
        &project,
        ControlModel::SpatioTemporalAbsolute,
        ShiftModel::Strip,
        "e.toml",
    ));
    let (sc, se) = (c.sigma_dt_ms().unwrap(), e.sigma_dt_ms().unwrap());
    println!("σ_Δt: test C {sc:.3} ms, test E (ΔV = 15 m/s) {se:.3} ms");
    assert!(se < 0.5 * sc, "{se} vs {sc}");
    // σ_Δt ∝ 1/ΔV (docs/VALIDATION.md fits ΔV^−0.98): twice the change halves σ_Δt.
    let (_m, _d3, project) = simulate(
        "pavia-nonconst",
        &[
            "seed=21",
            "speed_variation=0.002",
            "speed_rms_mps=0",
            "end_speed_change_mps=30",
        ],
    );
    let e30 = run(&variant(
        &project,
        ControlModel::SpatioTemporalAbsolute,
        ShiftModel::Strip,
        "e30.toml",
    ));
    let s30 = e30.sigma_dt_ms().unwrap();
    let ratio = s30 / se;
    println!("σ_Δt: test E with ΔV = 30 m/s {s30:.3} ms, {ratio:.3} of ΔV = 15 m/s");
    assert!((0.4..0.6).contains(&ratio), "{s30} vs {se}: ratio {ratio}");
}

fn bad(project: &Path, file: &str, edit: impl Fn(&str) -> String) -> String {
    let dir = project.parent().unwrap();
    let path = dir.join(file);
    let orig = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, edit(&orig)).unwrap();
    let e = match adjust_file(project, &mut |_| {}) {
        Err(e) => e.to_string(),
        Ok(_) => "no error".into(),
    };
    std::fs::write(&path, orig).unwrap();
    e
}

#[test]
fn bad_project_inputs_give_clear_errors() {
    let (_m, _d, project) = simulate(
        "pavia",
        &["strips=2", "cross_images=[]", "images_per_strip=5"],
    );
    // Missing file.
    let e = bad(&project, "project.toml", |t| {
        t.replace("image_points.csv", "nowhere.csv")
    });
    assert!(e.contains("nowhere.csv"), "{e}");
    // Unknown column.
    let e = bad(&project, "images.csv", |t| {
        t.replacen("strip_id", "strip", 1)
    });
    assert!(
        e.contains("images.csv, line 1: field 'strip_id': column missing"),
        "{e}"
    );
    // An image without control.
    let e = bad(&project, "exposures.csv", |t| {
        t.lines()
            .filter(|l| !l.starts_with("IMG_0003,"))
            .collect::<Vec<_>>()
            .join("\n")
    });
    assert!(
        e.contains("image 'IMG_0003' has no row in the exposure table"),
        "{e}"
    );
    // Duplicate ids.
    let e = bad(&project, "images.csv", |t| {
        let second = t.lines().nth(1).unwrap().to_string();
        format!("{t}{second}\n")
    });
    assert!(e.contains("duplicate image id 'IMG_0001'"), "{e}");
    // A point seen once.
    let e = bad(&project, "image_points.csv", |t| {
        let lines: Vec<&str> = t.lines().collect();
        let pid = lines[1].split(',').nth(1).unwrap().to_string();
        let mut kept = 0;
        lines
            .iter()
            .filter(|l| {
                if l.split(',').nth(1) == Some(pid.as_str()) {
                    kept += 1;
                    kept == 1
                } else {
                    true
                }
            })
            .copied()
            .collect::<Vec<_>>()
            .join("\n")
    });
    assert!(e.contains("is measured in one image only"), "{e}");
    // A broken project file.
    let e = bad(&project, "project.toml", |t| {
        t.replace("control = ", "kontrol = ")
    });
    assert!(e.contains("project.toml, line"), "{e}");
}

#[test]
fn monte_carlo_spread_of_every_calibration_parameter_matches_its_sigma() {
    // CI-sized (80 runs) check of the covariance of every calibration component (Δt, each
    // shift component, each boresight angle, the lever arm): the empirical spread of its
    // error over the rms σ the adjustment reported must lie in 0.75–1.3 (the 200-run
    // `cargo run --release --example monte_carlo` gives 0.91–1.04, docs/VALIDATION.md),
    // the mean error within 4 σ of the mean, and, pooled over a configuration's components,
    // the rms of error/σ within 0.9–1.1: σ's 40 % too large or too small give 0.71 or 1.67
    // (with ≈ 1,700 normalised errors per configuration, a 5σ margin each way).
    let variants = [
        mc_common::Variant::d(),
        mc_common::Variant::c(),
        mc_common::Variant::lever(),
    ];
    let results = mc_common::monte_carlo(&variants, 80, 1000, 5.0, &|_| {}).unwrap();
    print!("{}", mc_common::table(&results));
    let mut seen = std::collections::BTreeSet::new();
    for (config, stats) in &results {
        for st in stats {
            seen.insert(st.name.clone());
            assert!(
                (0.75..1.3).contains(&st.ratio),
                "{config} {}: spread/σ {:.3}",
                st.name,
                st.ratio
            );
            assert!(
                st.bias.abs() < 4.0 * st.bias_sigma,
                "{config} {}: mean error {} ± {}",
                st.name,
                st.bias,
                st.bias_sigma
            );
        }
        let n: usize = stats.iter().map(|st| st.n).sum();
        let rms_z = (stats.iter().map(|st| st.sum_z2).sum::<f64>() / n as f64).sqrt();
        println!("{config}: rms of error/σ over {n} normalised errors {rms_z:.3}");
        assert!(
            (0.9..1.1).contains(&rms_z),
            "{config}: rms error/σ {rms_z:.3}"
        );
    }
    for want in [
        "Δt",
        "shift E",
        "shift N",
        "shift U",
        "strip shifts E",
        "boresight ω",
        "boresight φ",
        "boresight κ",
        "lever arm x",
        "lever arm y",
        "lever arm z",
    ] {
        assert!(seen.contains(want), "{want} not estimated: {seen:?}");
    }
}

#[test]
fn noise_free_relative_control_recovers_the_block_without_shift_or_boresight() {
    // Eqs. 5–6: no shift and no boresight appear; the block is still recovered.
    let (m, _d, project) = simulate("pavia", &["noise_free=true", "dt_ms=0"]);
    let p = variant(
        &project,
        ControlModel::SpatialRelative,
        ShiftModel::Block,
        "rel.toml",
    );
    let o = run(&p);
    assert!(o.converged);
    assert!(o.shifts.is_empty() && o.boresight_mdeg().is_none());
    let (ep, ea) = eo_errors(&m, &o);
    println!(
        "spatial relative, noise-free: EO position {ep:.2e} m, attitude {ea:.2e} rad, σ̂0 {:.2e}",
        o.sigma0.unwrap()
    );
    assert!(ep < 1e-5, "{ep}");
    assert!(ea < 5e-9, "{ea}");
    assert!(
        o.check_points.rms_mm.iter().all(|v| *v < 0.1),
        "{:?}",
        o.check_points.rms_mm
    );
    // Eqs. 7–8 (with the attitude rates) estimate Δt too.
    let (m, _d, project) = simulate("pavia-nonconst", &["noise_free=true", "wander_deg=0"]);
    let o = run_edited(&project, "strel.toml", |p| {
        p.adjustment.control = ControlModel::SpatioTemporalRelative;
        p.adjustment.attitude_rate = true;
    });
    let dt = o.dt_ms().unwrap();
    println!(
        "spatio-temporal relative, noise-free: Δt {dt:.4} ms (truth {})",
        m.config.dt_ms
    );
    assert!((dt - m.config.dt_ms).abs() < 5e-3, "{dt}");
}

#[test]
fn data_snooping_rejects_the_control_of_the_cycle_slip() {
    let (m, _d, project) = simulate("pavia-slip", &[]);
    let o = run_edited(&project, "slip.toml", |p| {
        p.adjustment.control = ControlModel::SpatialAbsolute;
        p.snooping.enabled = true;
    });
    // The slip covers the second half of the central strip (strip 4: images 39–44).
    let slipped: Vec<String> = m
        .images
        .iter()
        .filter(|i| i.strip_id == 4)
        .skip(5)
        .map(|i| i.image_id.clone())
        .collect();
    assert_eq!(slipped.len(), 6);
    let first: Vec<&str> = o.rejected.iter().take(6).map(|r| r.what.as_str()).collect();
    println!("first rejections: {first:?}; {} in all", o.rejected.len());
    for r in o.rejected.iter().take(6) {
        assert_eq!(r.group, "INS/GPS position");
        assert!(
            slipped.contains(&r.what),
            "{} is not a slipped image",
            r.what
        );
    }
    // No other control observation is rejected.
    assert!(
        o.rejected
            .iter()
            .skip(6)
            .all(|r| r.group == "image coordinates"),
        "{:?}",
        o.rejected
    );
}

#[test]
fn eo_observations_alone_calibrate_dt_shift_and_boresight() {
    // An engineer with an external AT result: EO + trajectory, no image measurements.
    for noise_free in [true, false] {
        let sets: Vec<&str> = if noise_free {
            vec![
                "noise_free=true",
                "wander_deg=0",
                "speed_variation=0",
                "speed_rms_mps=0",
            ]
        } else {
            vec!["seed=31"]
        };
        let (m, _d, project) = simulate("pavia", &sets);
        let mut p = Project::load(&project).unwrap();
        p.files.image_points = None;
        p.files.points = None;
        p.files.eo_observations = Some(project.with_file_name("eo_observations.csv"));
        let path = project.with_file_name("eo_only.toml");
        std::fs::write(&path, p.to_toml().unwrap()).unwrap();
        let o = run(&path);
        let (dt, sd) = (o.dt_ms().unwrap(), o.sigma_dt_ms().unwrap());
        let b = o.boresight_mdeg().unwrap();
        println!("EO only (noise-free {noise_free}): Δt = {dt:.4} ± {sd:.4} ms, boresight {:?} ± {:?} mdeg", b.value, b.sigma);
        assert!(o.points.is_empty());
        if noise_free {
            assert!((dt - m.config.dt_ms).abs() < 1e-3, "{dt}");
            for k in 0..3 {
                assert!((b.value[k] - m.config.boresight_deg[k] * 1e3).abs() < 0.01);
                assert!((o.shifts[0].value_m[k] - m.config.shift_m[k]).abs() < 1e-3);
            }
        } else {
            assert!((dt - m.config.dt_ms).abs() < 3.0 * sd, "{dt} ± {sd}");
            for k in 0..3 {
                assert!((b.value[k] - m.config.boresight_deg[k] * 1e3).abs() < 3.0 * b.sigma[k]);
            }
        }
    }
}

#[test]
fn an_offset_of_hundreds_of_milliseconds_is_recovered_with_the_exact_time_offset() {
    let (m, _d, project) = simulate("pavia", &["noise_free=true", "dt_ms=300", "rate_hz=20"]);
    let first = run(&project);
    let exact = run_edited(&project, "exact.toml", |p| {
        p.adjustment.time_offset = syncal::block::project::TimeOffsetModel::Exact;
    });
    let (d1, d2) = (
        first.dt_ms().unwrap() - 300.0,
        exact.dt_ms().unwrap() - 300.0,
    );
    let (e1, _) = eo_errors(&m, &first);
    let (e2, _) = eo_errors(&m, &exact);
    println!("Δt = 300 ms, noise-free: first-order error {d1:.4} ms (EO {e1:.3} m, σ̂0 {:.3}), exact error {d2:.5} ms (EO {e2:.2e} m, σ̂0 {:.2e})", first.sigma0.unwrap(), exact.sigma0.unwrap());
    assert!(d2.abs() < 1e-3, "{d2}");
    assert!(e2 < 1e-3, "{e2}");
    assert!(d1.abs() > 10.0 * d2.abs());
    // The first-order form leaves ½ a Δt² and the attitude change over Δt in the model:
    // centimetres of EO error and σ̂0 ≫ 0 on noise-free data; the exact form does not.
    assert!(e1 > 100.0 * e2, "{e1} vs {e2}");
    assert!(first.sigma0.unwrap() > 50.0 * exact.sigma0.unwrap());
    // The exact form takes its gap limit from the project: below the log's 50 ms interval
    // nothing can be interpolated, and the error names the image and the project key.
    let mut p = Project::load(&project).unwrap();
    p.adjustment.time_offset = syncal::block::project::TimeOffsetModel::Exact;
    p.files.trajectory_max_gap_s = Some(0.01);
    let path = project.with_file_name("exact_gap.toml");
    std::fs::write(&path, p.to_toml().unwrap()).unwrap();
    let err = syncal::io::project::block::adjust_file(&path, &mut |_| {})
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("image '") && err.contains("trajectory_max_gap_s = 0.01 s"),
        "{err}"
    );
    assert!(err.contains("gap"), "{err}");
}

/// Paper table 6 precisions of the ground control and of the INS/GPS positions.
const TABLE6_GCP_SIGMA: &str = "sigma_gcp_m=[0.08,0.08,0.10]";
const TABLE6_POSITION_SIGMA: &str = "sigma_position_m=[0.07,0.07,0.11]";

/// The project adjusted twice: spatial absolute control with one block shift, and spatial
/// relative control with the table 6 precisions of the relative observations.
fn absolute_and_relative(project: &Path) -> (Outcome, Outcome) {
    let abs = run(&variant(
        project,
        ControlModel::SpatialAbsolute,
        ShiftModel::Block,
        "abs.toml",
    ));
    let rel = run_edited(project, "rel.toml", |p| {
        p.adjustment.control = ControlModel::SpatialRelative;
        p.sigmas.relative_position_m = Some([0.04, 0.04, 0.08]);
        p.sigmas.relative_attitude_mdeg = Some([2.7, 2.7, 2.7]);
    });
    (abs, rel)
}

#[test]
fn spatial_relative_control_gives_larger_height_sigmas_than_absolute() {
    // Paper table 7: relative control determines heights of projection centres and tie
    // points less precisely (table 6 precisions).
    let (_m, _d, project) = simulate(
        "pavia",
        &["dt_ms=0", TABLE6_GCP_SIGMA, TABLE6_POSITION_SIGMA],
    );
    let (abs, rel) = absolute_and_relative(&project);
    println!(
        "EO σ abs {:?} rel {:?} mm; TP σ abs {:?} rel {:?} mm",
        abs.mean_eo_sigma_mm, rel.mean_eo_sigma_mm, abs.mean_tie_sigma_mm, rel.mean_tie_sigma_mm
    );
    assert!(rel.mean_eo_sigma_mm[2] > 1.1 * abs.mean_eo_sigma_mm[2]);
    assert!(rel.mean_tie_sigma_mm[2] > 1.1 * abs.mean_tie_sigma_mm[2]);
}

#[test]
fn a_prior_on_dt_bounds_an_otherwise_undeterminable_offset() {
    let (m, _d, project) = simulate(
        "pavia",
        &["seed=41", "speed_variation=0.002", "speed_rms_mps=0"],
    );
    let mut p = Project::load(&project).unwrap();
    p.adjustment.shift = ShiftModel::Strip;
    p.priors.dt_ms = Some(syncal::block::project::Prior {
        value: 9.5,
        sigma: 1.0,
    });
    let path = project.with_file_name("prior.toml");
    std::fs::write(&path, p.to_toml().unwrap()).unwrap();
    let o = run(&path);
    let (dt, sd) = (o.dt_ms().unwrap(), o.sigma_dt_ms().unwrap());
    println!("test C with a 1 ms prior: Δt = {dt:.3} ± {sd:.3} ms");
    assert!(sd < 1.0 && sd > 0.5, "{sd}");
    assert!((dt - m.config.dt_ms).abs() < 3.0 * sd);
    assert!(o
        .groups
        .iter()
        .any(|g| g.name == "prior" && g.observations == 1));
}

#[test]
fn with_a_cycle_slip_relative_control_has_smaller_check_point_errors_than_absolute() {
    // Paper section 3.2 / table 8, with time-correlated INS/GPS errors (τ = 300 s) and the
    // table 6 precisions; no data snooping.
    let (_m, _d, project) = simulate(
        "pavia-slip",
        &[
            TABLE6_GCP_SIGMA,
            TABLE6_POSITION_SIGMA,
            "nav_error_correlation_s=300",
        ],
    );
    let (abs, rel) = absolute_and_relative(&project);
    let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    println!(
        "CP RMS with the slip: absolute {:?}, relative {:?} mm",
        abs.check_points.rms_mm, rel.check_points.rms_mm
    );
    assert!(norm(rel.check_points.rms_mm) < norm(abs.check_points.rms_mm));
}

#[test]
fn one_time_offset_per_strip_is_estimated_for_every_strip() {
    let (m, _d, project) = simulate("pavia", &["seed=51"]);
    let o = run_edited(&project, "dtstrip.toml", |p| {
        p.adjustment.dt_per_strip = true;
    });
    assert_eq!(o.dt_estimates.len(), 11);
    let mut worst: f64 = 0.0;
    for d in &o.dt_estimates {
        worst = worst.max(((d.dt_ms - m.config.dt_ms) / d.sigma_dt_ms).abs());
    }
    println!(
        "Δt per strip: worst |error|/σ = {worst:.2}; strip 1 {:?}",
        o.dt_estimates[0]
    );
    assert!(worst < 3.5, "{worst}");
    // The σ's against the block's own Δt: eleven alike strips each carry about an
    // eleventh of the information one Δt for the block gets, a little less since each
    // strip's Δt shares more with the shift and boresight: Σ 1/σ_strip² is 0.79 of
    // 1/σ_block² here. σ's 40 % off would put it at 0.40 or 2.2. And every strip's σ is
    // near the others' (the 40 × wide window this replaces took any σ from 0.05 to 2 ms).
    let one = run(&project);
    let block = one.dt_estimates[0].sigma_dt_ms;
    let info: f64 = o.dt_estimates.iter().map(|d| d.sigma_dt_ms.powi(-2)).sum();
    let ratio = info * block * block;
    println!("Σ 1/σ_strip² · σ_block² = {ratio:.3} (σ_block {block:.4} ms)");
    assert!((0.65..1.05).contains(&ratio), "{ratio}");
    let mut s: Vec<f64> = o.dt_estimates.iter().map(|d| d.sigma_dt_ms).collect();
    s.sort_by(f64::total_cmp);
    let median = s[5];
    assert!(s.iter().all(|v| (v / median - 1.0).abs() < 0.25), "{s:?}");
}

#[test]
fn shift_drift_per_strip_is_recovered() {
    // Strip shifts with a linear drift of (5, −5, 3) mm/s within each strip (±25 cm).
    let (_m, _d, project) = simulate(
        "pavia",
        &[
            "seed=61",
            "shift=\"strip\"",
            "shift_sigma_m=0.1",
            "shift_drift_mps=[0.005,-0.005,0.003]",
            "end_speed_change_mps=15",
        ],
    );
    let o = run_edited(&project, "drift.toml", |p| {
        p.adjustment.shift = ShiftModel::Strip;
        p.adjustment.shift_drift = true;
    });
    let truth = [0.005, -0.005, 0.003];
    let mut worst: f64 = 0.0;
    for sh in &o.shifts {
        let d = sh.drift_mps.as_ref().unwrap();
        for (k, t) in truth.iter().enumerate() {
            worst = worst.max(((d.value[k] - t) / d.sigma[k]).abs());
        }
    }
    println!(
        "shift drift: worst |error|/σ {worst:.2}; strip 1 {:?}",
        o.shifts[0].drift_mps
    );
    assert!(worst < 4.0, "{worst}");
    // Without the drift parameters the misfit shows in σ̂0 of the position group.
    let o2 = run_edited(&project, "nodrift.toml", |p| {
        p.adjustment.shift = ShiftModel::Strip
    });
    let s0 = |o: &Outcome| {
        o.groups
            .iter()
            .find(|g| g.name == "INS/GPS position")
            .unwrap()
            .sigma0
            .unwrap()
    };
    println!(
        "σ̂0 INS/GPS position: with drift {:.2}, without {:.2}",
        s0(&o),
        s0(&o2)
    );
    assert!(s0(&o2) > 1.3 * s0(&o));
}

#[test]
fn radial_distortion_is_self_calibrated() {
    // k1 = 1e-8 /mm² shifts image points by up to ≈ 40 µm at the format's corners.
    let (m, _d, project) = simulate("pavia", &["noise_free=true", "dt_ms=0", "k1_per_mm2=1e-8"]);
    let ignored = run(&variant(
        &project,
        ControlModel::SpatialAbsolute,
        ShiftModel::Block,
        "nodist.toml",
    ));
    let o = run_edited(&project, "dist.toml", |p| {
        p.adjustment.control = ControlModel::SpatialAbsolute;
        p.adjustment.estimate_distortion = true;
    });
    let d = o.cameras[0].distortion.clone().unwrap();
    let (v, s) = (d.value, d.sigma);
    println!(
        "k1 = {:.4e} ± {:.1e} (truth {:.1e}); σ̂0 without self-calibration {:.2}, with {:.2e}",
        v[0],
        s[0],
        m.config.k1_per_mm2,
        ignored.sigma0.unwrap(),
        o.sigma0.unwrap()
    );
    assert!((v[0] - 1e-8).abs() < 1e-11, "{v:?}");
    assert!(
        v[1].abs() < 1e-15 && v[2].abs() < 1e-8 && v[3].abs() < 1e-8,
        "{v:?}"
    );
    assert!(ignored.sigma0.unwrap() > 100.0 * o.sigma0.unwrap());
}

#[test]
fn interior_orientation_is_self_calibrated_from_wrong_starting_values() {
    let (_m, _d, project) = simulate("pavia", &["noise_free=true", "dt_ms=0"]);
    let o = run_edited(&project, "io.toml", |p| {
        p.adjustment.control = ControlModel::SpatialAbsolute;
        p.adjustment.estimate_interior = true;
        p.cameras[0].c_mm = 150.05;
        p.cameras[0].x0_mm = 0.01;
        p.cameras[0].y0_mm = -0.01;
    });
    let io = o.interior_mm().unwrap();
    println!("interior orientation {:?} ± {:?} mm", io.value, io.sigma);
    assert!((io.value[0] - 150.0).abs() < 1e-5, "{:?}", io.value);
    assert!(
        io.value[1].abs() < 1e-5 && io.value[2].abs() < 1e-5,
        "{:?}",
        io.value
    );
}

#[test]
fn two_cameras_are_calibrated_each_with_its_own_boresight_and_time_offset() {
    let (m, _d, project) = simulate(
        "pavia",
        &["seed=71", "camera2={ boresight_deg = [-0.04, 0.06, -0.2], lever_arm_m = [0.3, 0.1, 1.0], dt_ms = 4.0 }"],
    );
    assert_eq!(m.images.len(), 262);
    let o = run(&project);
    assert_eq!(o.cameras.len(), 2);
    assert_eq!(o.dt_estimates.len(), 2, "{:?}", o.dt_estimates);
    let truth_dt = [("cam1", 10.0), ("cam2", 4.0)];
    for (d, (id, t)) in o.dt_estimates.iter().zip(truth_dt) {
        println!(
            "Δt {}: {:.3} ± {:.3} ms (truth {t})",
            d.strip, d.dt_ms, d.sigma_dt_ms
        );
        assert_eq!(d.strip, id);
        assert!((d.dt_ms - t).abs() < 3.0 * d.sigma_dt_ms);
    }
    let truth_b = [[0.05, -0.03, 0.1], [-0.04, 0.06, -0.2]];
    for (c, t) in o.cameras.iter().zip(truth_b) {
        let b = c.boresight_mdeg.as_ref().unwrap();
        println!("boresight {}: {:?} ± {:?} mdeg", c.id, b.value, b.sigma);
        for (k, tk) in t.iter().enumerate() {
            assert!(
                (b.value[k] - tk * 1e3).abs() < 3.0 * b.sigma[k],
                "{} {k}",
                c.id
            );
        }
    }
}

#[test]
fn the_example_project_adjusts_and_pixel_coordinates_give_the_same_result() {
    let fixture =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/example-project/project.toml");
    let o = run(&fixture);
    assert!(o.converged);
    assert_eq!(o.images.len(), 12);
    assert!((o.dt_ms().unwrap() - 10.0).abs() < 3.0 * o.sigma_dt_ms().unwrap());
    // The same measurements as col_px, row_px (pixel corner origin at the top left,
    // 12 µm pixels, 230 mm format).
    let dir = tempfile::tempdir().unwrap();
    let src = fixture.parent().unwrap();
    copy_example_but_measurements(dir.path());
    let text = std::fs::read_to_string(src.join("image_points.csv")).unwrap();
    let mut px = String::from("image_id,point_id,col_px,row_px\n");
    for l in text.lines().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        let (x, y): (f64, f64) = (f[2].parse().unwrap(), f[3].parse().unwrap());
        px += &format!(
            "{},{},{:.9},{:.9}\n",
            f[0],
            f[1],
            (x + 115.0) / 0.012,
            (115.0 - y) / 0.012
        );
    }
    std::fs::write(dir.path().join("image_points.csv"), px).unwrap();
    let o2 = run(&dir.path().join("project.toml"));
    assert!((o2.dt_ms().unwrap() - o.dt_ms().unwrap()).abs() < 1e-6);
    for (a, b) in o.images.iter().zip(&o2.images) {
        for k in 0..3 {
            assert!((a.x_m[k] - b.x_m[k]).abs() < 1e-6);
        }
    }
}

/// Copies the example project into `dir`, all but its image measurements.
fn copy_example_but_measurements(dir: &Path) {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/example-project");
    for f in [
        "project.toml",
        "images.csv",
        "points.csv",
        "exposures.csv",
        "trajectory.csv",
    ] {
        std::fs::copy(src.join(f), dir.join(f)).unwrap();
    }
}

/// Rewrites a CSV table (with `#` comment lines) with the named columns emptied.
fn blank_columns(path: &Path, names: &[&str]) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut cols: Vec<usize> = Vec::new();
    let mut out = String::new();
    for l in text.lines() {
        if l.starts_with('#') {
            out += l;
        } else if cols.is_empty() {
            cols = l
                .split(',')
                .enumerate()
                .filter(|(_, h)| names.contains(h))
                .map(|(i, _)| i)
                .collect();
            assert_eq!(cols.len(), names.len(), "{l}");
            out += l;
        } else {
            let f: Vec<&str> = l
                .split(',')
                .enumerate()
                .map(|(i, v)| if cols.contains(&i) { "" } else { v })
                .collect();
            out += &f.join(",");
        }
        out.push('\n');
    }
    std::fs::write(path, out).unwrap();
}

#[test]
fn centres_only_eo_and_exposures_without_attitude_recover_dt() {
    // A real-mission case (issue 13 §3): AT camera centres without attitudes, a logger
    // without attitude. Δt comes from the positions and velocities alone; the boresight
    // cannot be estimated, and is said so rather than solved.
    for noise_free in [true, false] {
        let mut sets = vec!["lever_arm_m=[0,0,0]", "dt_ms=25"];
        if noise_free {
            sets.extend(["noise_free=true", "speed_variation=0", "speed_rms_mps=0"]);
        } else {
            sets.push("seed=7");
        }
        let (m, _d, project) = simulate("pavia", &sets);
        blank_columns(
            &project.with_file_name("exposures.csv"),
            &["heading_deg", "pitch_deg", "roll_deg"],
        );
        let eo = project.with_file_name("eo_observations.csv");
        blank_columns(
            &eo,
            &[
                "omega_deg",
                "phi_deg",
                "kappa_deg",
                "sigma_omega_mdeg",
                "sigma_phi_mdeg",
                "sigma_kappa_mdeg",
            ],
        );
        let edit = |p: &mut Project| {
            p.files.image_points = None;
            p.files.points = None;
            p.files.eo_observations = Some(eo.clone());
            p.adjustment.estimate_boresight = true;
            p.adjustment.estimate_lever_arm = false;
        };
        let o = run_edited(&project, "centres_only.toml", edit);
        let (dt, sd) = (o.dt_ms().unwrap(), o.sigma_dt_ms().unwrap());
        println!("centres-only EO (noise-free {noise_free}): Δt = {dt:.4} ± {sd:.4} ms (true 25)");
        assert!(o.boresight_mdeg().is_none(), "the boresight is not solved");
        assert!(
            o.images.iter().all(|i| i.attitude_held),
            "nothing observes the angles: held, and eo.csv leaves them empty"
        );
        assert!(
            o.notes.iter().any(
                |n| n.contains("boresight is not estimated: no exposure observes the attitude")
            ),
            "{:?}",
            o.notes
        );
        assert!(o.groups.iter().all(|g| g.name != "INS/GPS attitude"));
        if noise_free {
            assert!((dt - m.config.dt_ms).abs() < 1e-3, "{dt}");
        } else {
            assert!((dt - m.config.dt_ms).abs() < 3.0 * sd, "{dt} ± {sd}");
            assert!(sd < 5.0, "{sd}");
        }
    }
    // With a lever arm, the attitude is needed and its absence is an error, not a guess.
    let (_m, _d, project) = simulate("pavia", &["noise_free=true"]);
    blank_columns(
        &project.with_file_name("exposures.csv"),
        &["heading_deg", "pitch_deg", "roll_deg"],
    );
    let mut p = Project::load(&project).unwrap();
    p.files.image_points = None;
    p.files.points = None;
    p.files.eo_observations = Some(project.with_file_name("eo_observations.csv"));
    let with_angles = project.with_file_name("with_angles.toml");
    std::fs::write(&with_angles, p.to_toml().unwrap()).unwrap();
    // EO attitudes carry the lever arm: it adjusts.
    assert!(run(&with_angles).dt_ms().is_some());
    blank_columns(
        &project.with_file_name("eo_observations.csv"),
        &[
            "omega_deg",
            "phi_deg",
            "kappa_deg",
            "sigma_omega_mdeg",
            "sigma_phi_mdeg",
            "sigma_kappa_mdeg",
        ],
    );
    let err = adjust_file(&with_angles, &mut |_| {})
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("exposures.csv") && err.contains("heading_deg") && err.contains("lever arm"),
        "{err}"
    );
}

#[test]
fn residual_rows_follow_the_measurement_file_in_any_order_with_the_same_results() {
    // The example project, and the same with its image measurements listed in another
    // order: the block is held and solved point by point either way (the same sequence of
    // measurements); the rows keep each file's order.
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/example-project");
    let text = std::fs::read_to_string(src.join("image_points.csv")).unwrap();
    let (header, lines) = text.split_once('\n').unwrap();
    let lines: Vec<&str> = lines.lines().filter(|l| !l.trim().is_empty()).collect();
    let n = lines.len();
    let mut shuffled: Vec<&str> = (0..n).map(|i| lines[(i * 7919 + 13) % n]).collect();
    shuffled.dedup();
    assert_eq!(
        shuffled.len(),
        n,
        "a permutation (7919 is prime to the row count)"
    );
    let (mut outcomes, mut measured) = (vec![], vec![]);
    for order in [&lines, &shuffled] {
        let dir = tempfile::tempdir().unwrap();
        copy_example_but_measurements(dir.path());
        let table = format!("{header}\n{}\n", order.join("\n"));
        std::fs::write(dir.path().join("image_points.csv"), table).unwrap();
        // Whatever the file's order, the block holds the measurements point by point, the
        // points by the first image that sees them (the order the adjustment visits them).
        let data = syncal::io::project::block::load_block(
            &Project::load(&dir.path().join("project.toml")).unwrap(),
        )
        .unwrap();
        let ms = &data.measurements;
        assert_eq!(ms.len(), n);
        let mut first = vec![usize::MAX; data.points.len()];
        ms.iter()
            .for_each(|m| first[m.point] = first[m.point].min(m.image));
        assert!(ms
            .windows(2)
            .all(|w| (first[w[0].point], w[0].point) <= (first[w[1].point], w[1].point)));
        // The same points in the same order; within a point, the file's order.
        let mut points: Vec<usize> = ms.iter().map(|m| m.point).collect();
        points.dedup();
        let mut rays: Vec<_> = ms
            .iter()
            .map(|m| (m.point, m.image, m.x_mm.to_bits()))
            .collect();
        rays.sort_unstable();
        measured.push((points, rays));
        let o = run_edited(&dir.path().join("project.toml"), "all.toml", |p| {
            p.output.residuals = syncal::block::project::ResidualRows::All;
        });
        // The image-coordinate rows, x then y of each measurement, in the file's order.
        let rows: Vec<_> = o
            .residuals
            .iter()
            .filter(|r| r.group == "image coordinates")
            .collect();
        assert_eq!(rows.len(), 2 * n);
        for (pair, line) in rows.chunks(2).zip(order.iter()) {
            let f: Vec<&str> = line.split(',').collect();
            let want = format!("{} {}", f[0].trim(), f[1].trim());
            assert_eq!(pair[0].observation, want);
            assert_eq!(pair[1].observation, want);
            assert_eq!((pair[0].component, pair[1].component), (0, 1));
        }
        outcomes.push(o);
    }
    assert_eq!(measured[0], measured[1]);
    let (a, b) = (&outcomes[0], &outcomes[1]);
    assert!((a.dt_ms().unwrap() - b.dt_ms().unwrap()).abs() < 1e-9);
    for (p, q) in a.images.iter().zip(&b.images) {
        for k in 0..3 {
            assert!((p.x_m[k] - q.x_m[k]).abs() < 1e-9);
        }
    }
    // The same redundancy number for the same measurement.
    let by_label = |o: &Outcome| {
        let mut v: Vec<(String, usize, f64)> = o
            .residuals
            .iter()
            .map(|r| (r.observation.clone(), r.component, r.redundancy))
            .collect();
        v.sort_by(|x, y| (&x.0, x.1).cmp(&(&y.0, y.1)));
        v
    };
    for (x, y) in by_label(a).iter().zip(&by_label(b)) {
        assert_eq!((&x.0, x.1), (&y.0, y.1));
        assert!((x.2 - y.2).abs() < 1e-9, "{x:?} vs {y:?}");
    }
}
