//! The paper's experiments on simulated Pavia blocks, written as `docs/VALIDATION.md`.
//!
//! Run: `cargo run --release --example experiments [-- RUNS]` (Monte Carlo runs, default 200).
//! Simulations use 10 Hz logs (the adjustment only needs the exposure epochs; 200 Hz is
//! the simulator's default and changes nothing here but file sizes).

#[path = "mc_common.rs"]
mod mc_common;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use syncal::block::project::{ControlModel, Project, ShiftModel};
use syncal::block::Outcome;
use syncal::io::project::block::adjust_file;
use syncal::simulate::{apply_overrides, write_project, Mission, SimConfig};

type R<T> = Result<T, Box<dyn std::error::Error>>;

fn simulate(preset: &str, sets: &[String], dir: &Path) -> R<(Mission, PathBuf)> {
    let mut items = vec!["rate_hz=10".to_string()];
    items.extend(sets.iter().cloned());
    let cfg = apply_overrides(&SimConfig::preset(preset).ok_or("preset")?, None, &items)?;
    let m = Mission::simulate(&cfg)?;
    let w = write_project(&m, dir)?;
    Ok((m, w.project))
}

fn adjust(project: &Path, name: &str, edit: impl Fn(&mut Project)) -> R<Outcome> {
    let mut p = Project::load(project)?;
    edit(&mut p);
    let path = project.with_file_name(name);
    std::fs::write(&path, p.to_toml()?)?;
    Ok(adjust_file(&path, &mut |_| {})?)
}

/// The rms deviation of the exposures' speed from their strip's mean speed, and the sum of
/// the squared deviations.
fn within_strip_speed(m: &Mission) -> (f64, f64) {
    let mut by: std::collections::BTreeMap<usize, Vec<f64>> = Default::default();
    for im in &m.images {
        let v = im.control_velocity_map_mps;
        by.entry(im.strip_id).or_default().push(v[0].hypot(v[1]));
    }
    let (mut sum, mut n) = (0.0, 0usize);
    for speeds in by.values() {
        let mean = speeds.iter().sum::<f64>() / speeds.len() as f64;
        sum += speeds.iter().map(|v| (v - mean).powi(2)).sum::<f64>();
        n += speeds.len();
    }
    ((sum / n.max(1) as f64).sqrt(), sum)
}

fn f3(v: [f64; 3], d: usize) -> String {
    format!("({:.d$}, {:.d$}, {:.d$})", v[0], v[1], v[2], d = d)
}

fn main() -> R<()> {
    let runs: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(200);
    let tmp = tempfile::tempdir()?;
    let mut doc = String::new();
    writeln!(
        doc,
        "# Validation: the paper's experiments on simulated Pavia blocks\n"
    )?;
    writeln!(
        doc,
        "Written by `cargo run --release --example experiments` (this file is committed; re-run it to refresh).\n\
         Blocks are simulated with `syncal simulate` (preset `pavia`: 1:8000, c = 150 mm, 230 mm format, 7 + 4 strips,\n\
         131 images, ≈ 31 image points per image, 8 GCPs, 24 check points, 60 % × 60 %; table 4 precisions), ingested by\n\
         the product from their trajectory logs and adjusted with `syncal adjust`. Truth: Δt = 10 ms, boresight\n\
         (50, −30, 100) mdeg, one GPS shift (0.12, −0.08, 0.15) m. σ's are a-posteriori (σ̂0 √q). The paper's figures come\n\
         from real data; ours from a simulation whose error model is stated in `src/simulate/mission.rs` — differences\n\
         are discussed after each table.\n"
    )?;

    // 1. Tables 3–5.
    let d1 = tmp.path().join("pavia");
    let (m1, p1) = simulate("pavia", &["seed=1".into()], &d1)?;
    let cfg1 = m1.config.clone();
    let d0 = tmp.path().join("constant");
    let (_m, p0) = simulate("pavia", &["seed=1".into(), "speed_rms_mps=0".into()], &d0)?;
    let sig_c0 = adjust(&p0, "c0.toml", |pr| {
        pr.adjustment.control = ControlModel::SpatioTemporalAbsolute;
        pr.adjustment.shift = ShiftModel::Strip;
    })?
    .sigma_dt_ms()
    .unwrap_or(f64::NAN);
    let d2 = tmp.path().join("nonconst");
    let (_m, p2) = simulate("pavia-nonconst", &["seed=1".into()], &d2)?;
    let paper5 = [
        (
            "A",
            "Spatial",
            "1 per strip",
            "(36, 27, 25)",
            "(35, 36, 32)",
            "(29, 30, 47)",
            "—",
        ),
        (
            "B",
            "Spatial",
            "1 per block",
            "(35, 25, 28)",
            "(35, 35, 32)",
            "(29, 30, 47)",
            "—",
        ),
        (
            "C",
            "Spatio-temporal",
            "1 per strip, ct",
            "(36, 27, 25)",
            "(35, 36, 32)",
            "(29, 30, 46)",
            "2.2",
        ),
        (
            "D",
            "Spatio-temporal",
            "1 per block",
            "(34, 24, 27)",
            "(35, 35, 32)",
            "(29, 30, 47)",
            "0.1",
        ),
        (
            "E",
            "Spatio-temporal",
            "1 per strip, non-ct",
            "(35, 26, 25)",
            "(35, 36, 32)",
            "(28, 30, 46)",
            "0.2",
        ),
    ];
    writeln!(
        doc,
        "## 1. Spatial absolute vs spatio-temporal absolute (paper tables 3–5)\n"
    )?;
    writeln!(doc, "| test | model | shift | CP RMS (mm) | EO σ (mm) | TP σ (mm) | σΔt (ms) | Δt (ms) | paper CP RMS | paper EO σ | paper TP σ | paper σΔt |")?;
    writeln!(doc, "|---|---|---|---|---|---|---|---|---|---|---|---|")?;
    let configs = [
        (&p1, ControlModel::SpatialAbsolute, ShiftModel::Strip),
        (&p1, ControlModel::SpatialAbsolute, ShiftModel::Block),
        (&p1, ControlModel::SpatioTemporalAbsolute, ShiftModel::Strip),
        (&p1, ControlModel::SpatioTemporalAbsolute, ShiftModel::Block),
        (&p2, ControlModel::SpatioTemporalAbsolute, ShiftModel::Strip),
    ];
    let mut sig_c = 0.0;
    let mut sig_d = 0.0;
    let mut eo_sigma_d = 0.0;
    for ((proj, c, s), p) in configs.iter().zip(&paper5) {
        let o = adjust(proj, &format!("t{}.toml", p.0), |pr| {
            pr.adjustment.control = *c;
            pr.adjustment.shift = *s;
        })?;
        if p.0 == "C" {
            sig_c = o.sigma_dt_ms().unwrap_or(0.0);
        }
        if p.0 == "D" {
            sig_d = o.sigma_dt_ms().unwrap_or(0.0);
            // Along-track σ of the projection centres (strips run east–west).
            eo_sigma_d = o.mean_eo_sigma_mm[0];
        }
        writeln!(
            doc,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            p.0,
            p.1,
            p.2,
            f3(o.check_points.rms_mm, 0),
            f3(o.mean_eo_sigma_mm, 0),
            f3(o.mean_tie_sigma_mm, 0),
            o.sigma_dt_ms().map_or("—".into(), |v| format!("{v:.2}")),
            o.dt_ms().map_or("—".into(), |v| format!("{v:.2}")),
            p.3,
            p.4,
            p.5,
            p.6
        )?;
    }
    // What separates Δt from a shift per strip: the speed's variation along each strip.
    let (dev_rms, sum_sq) = within_strip_speed(&m1);
    let along_mm = (cfg1.sigma_position_m[0].powi(2) * 1e6 + eo_sigma_d.powi(2)).sqrt();
    writeln!(
        doc,
        "\nD determines Δt to {sig_d:.2} ms (paper 0.1 ms): one shift cannot follow strips flown in alternate directions.\n\
         C (one shift per strip) gives {sig_c:.2} ms (paper 2.2 ms). A shift per strip takes up the strip's mean v·Δt, so\n\
         only the variation of the speed along each strip separates Δt from the shifts. The simulator flies as aircraft\n\
         do, with {} m/s rms of along-track speed variation over {:.1}–{:.0} km wavelengths (`speed_rms_mps`,\n\
         `speed_wavelengths_m`): at this block's exposures the speed deviates from its strip's mean by {dev_rms:.2} m/s rms,\n\
         Σ (v_i − v̄_strip)² = {sum_sq:.0} (m/s)². With the along-track difference of INS/GPS and photogrammetric\n\
         position known to √(σ_GPS² + σ_EO²) ≈ {along_mm:.0} mm, σΔt ≈ {along_mm:.0} mm / √{sum_sq:.0} (m/s) = {:.1} ms — the\n\
         figure above. The paper's 2.2 ms means its flight had more speed variation along its strips (Σ ≈ {:.0} (m/s)² at\n\
         our σ's), or more precise control; with a constant speed (`speed_rms_mps = 0`) C's σΔt is {sig_c0:.1} ms. Over seeds\n\
         the figure varies with the realised variation (Monte Carlo below: rms σΔt of C). A and B ignore Δt: 10 ms is\n\
         0.7 m along track, which a shift per strip absorbs (each strip keeps its direction) but one shift per block\n\
         cannot on strips flown in alternate directions, so B's σ̂0 and σ's grow — the paper's B suggests its time\n\
         perturbation was smaller. Our CP RMS includes 1–1.5 cm of check-point survey noise.\n",
        cfg1.speed_rms_mps,
        cfg1.speed_wavelengths_m[0] / 1e3,
        cfg1.speed_wavelengths_m[1] / 1e3,
        along_mm / sum_sq.sqrt(),
        (along_mm / 2.2).powi(2),
    )?;

    // Speed-change sweep for test E.
    writeln!(
        doc,
        "### Test E: σΔt against the speed change at strip ends (one shift per strip)\n"
    )?;
    writeln!(doc, "| ΔV at first/last image (m/s) | σΔt (ms) | Δt (ms) |")?;
    writeln!(doc, "|---|---|---|")?;
    let mut sweep: Vec<(f64, f64)> = Vec::new();
    for dv in [0.0, 5.0, 10.0, 15.0, 20.0, 30.0] {
        let d = tmp.path().join(format!("dv{dv}"));
        let (_m, p) = simulate(
            "pavia",
            &["seed=1".into(), format!("end_speed_change_mps={dv}")],
            &d,
        )?;
        let o = adjust(&p, "e.toml", |pr| pr.adjustment.shift = ShiftModel::Strip)?;
        writeln!(
            doc,
            "| {dv:.0} | {:.3} | {:.2} |",
            o.sigma_dt_ms().unwrap_or(f64::NAN),
            o.dt_ms().unwrap_or(f64::NAN)
        )?;
        if dv > 0.0 {
            sweep.push((dv, o.sigma_dt_ms().unwrap_or(f64::NAN)));
        }
    }
    // σΔt ≈ c · ΔV^b by least squares in logs; the ΔV where it reaches the paper's 0.2 ms.
    let n = sweep.len() as f64;
    let (sx, sy) = sweep
        .iter()
        .fold((0.0, 0.0), |a, (x, y)| (a.0 + x.ln(), a.1 + y.ln()));
    let (mx, my) = (sx / n, sy / n);
    let (sxy, sxx) = sweep.iter().fold((0.0, 0.0), |a, (x, y)| {
        (
            a.0 + (x.ln() - mx) * (y.ln() - my),
            a.1 + (x.ln() - mx).powi(2),
        )
    });
    let b = sxy / sxx;
    let c = (my - b * mx).exp();
    let dv_02 = (0.2f64 / c).powf(1.0 / b);
    writeln!(
        doc,
        "\nA fit σΔt ≈ {c:.1} ms · (ΔV / 1 m/s)^{b:.2} over 5–30 m/s puts the paper's 0.2 ms (11 shifts) at ΔV ≈ {dv_02:.0} m/s\n\
         at the strip ends of this block — more than its 70 m/s cruise speed allows. The paper's block must have carried\n\
         more speed variation than a change at the first and last image (more images at the changed speed, speed changes\n\
         within strips, or cross strips at other speeds); the trend, σΔt falling with ΔV, is the paper's.\n"
    )?;

    // 2. Tables 6–7.
    writeln!(
        doc,
        "## 2. Spatial absolute vs spatial relative (paper tables 6–7)\n"
    )?;
    let d3 = tmp.path().join("t6");
    // Table 6 precisions; INS/GPS errors correlated in time (Gauss–Markov, τ = 300 s), as real
    // INS/GPS errors are — what makes the short-term relative precision of table 6 realistic.
    let t6 = [
        "dt_ms=0".to_string(),
        "sigma_gcp_m=[0.08,0.08,0.10]".into(),
        "sigma_position_m=[0.07,0.07,0.11]".into(),
        "nav_error_correlation_s=300".into(),
    ];
    let (_m, p3) = simulate("pavia", &t6, &d3)?;
    let abs = adjust(&p3, "abs.toml", |p| {
        p.adjustment.control = ControlModel::SpatialAbsolute
    })?;
    let rel = adjust(&p3, "rel.toml", |p| {
        p.adjustment.control = ControlModel::SpatialRelative;
        p.sigmas.relative_position_m = Some([0.04, 0.04, 0.08]);
        p.sigmas.relative_attitude_mdeg = Some([2.7, 2.7, 2.7]);
    })?;
    writeln!(doc, "| test | CP RMS (mm) | EO σ (mm, mdeg) | TP σ (mm) | paper CP RMS | paper EO σ | paper TP σ |")?;
    writeln!(doc, "|---|---|---|---|---|---|---|")?;
    for (name, o, pc, pe, pt) in [
        (
            "Abs",
            &abs,
            "(35, 27, 26)",
            "(39, 40, 35, 1.3, 1.3, 0.8)",
            "(33, 34, 50)",
        ),
        (
            "Rel",
            &rel,
            "(33, 26, 27)",
            "(39, 42, 46, 1.4, 1.2, 0.8)",
            "(35, 36, 58)",
        ),
    ] {
        writeln!(
            doc,
            "| {name} | {} | {} {} | {} | {pc} | {pe} | {pt} |",
            f3(o.check_points.rms_mm, 0),
            f3(o.mean_eo_sigma_mm, 0),
            f3(o.mean_eo_sigma_mdeg, 1),
            f3(o.mean_tie_sigma_mm, 0)
        )?;
    }
    writeln!(
        doc,
        "\nAs in the paper, relative control costs height precision (EO Z σ {:.0} → {:.0} mm, TP U σ {:.0} → {:.0} mm; paper\n\
         35 → 46 and 50 → 58) without shift or boresight parameters. Here the simulated INS/GPS errors are correlated in\n\
         time (τ = 300 s), so consecutive differences are as precise as table 6 assumes; with independent errors (the\n\
         simulator's default) they would not be.\n",
        abs.mean_eo_sigma_mm[2], rel.mean_eo_sigma_mm[2], abs.mean_tie_sigma_mm[2], rel.mean_tie_sigma_mm[2]
    )?;

    // 3. Table 8: cycle slip.
    writeln!(
        doc,
        "## 3. Cycle slip (paper table 8): 50 cm on half the central strip\n"
    )?;
    let d4 = tmp.path().join("slip");
    let mut sl = t6.to_vec();
    sl.push("seed=1".into());
    let (_m, p4) = simulate("pavia-slip", &sl, &d4)?;
    writeln!(doc, "| control | snooping | CP RMS (mm) | rejected (control / image) | paper CP RMS (after snooping) |")?;
    writeln!(doc, "|---|---|---|---|---|")?;
    std::fs::create_dir_all("docs/figures")?;
    let mut figures = Vec::new();
    for (name, control, paper) in [
        ("absolute", ControlModel::SpatialAbsolute, "(41, 42, 29)"),
        ("relative", ControlModel::SpatialRelative, "(33, 26, 27)"),
    ] {
        let mut before_after = Vec::new();
        for snoop in [false, true] {
            let o = adjust(&p4, "slip.toml", |p| {
                p.adjustment.control = control;
                p.snooping.enabled = snoop;
                p.sigmas.relative_position_m = Some([0.04, 0.04, 0.08]);
                p.sigmas.relative_attitude_mdeg = Some([2.7, 2.7, 2.7]);
            })?;
            let ctrl = o
                .rejected
                .iter()
                .filter(|r| r.group.starts_with("INS/GPS"))
                .count();
            writeln!(
                doc,
                "| {name} | {} | {} | {ctrl} / {} | {} |",
                if snoop { "on" } else { "off" },
                f3(o.check_points.rms_mm, 0),
                o.rejected.len() - ctrl,
                if snoop { paper } else { "" }
            )?;
            before_after.push(o.points);
        }
        // Figures 2 (absolute) and 3 (relative): check-point differences before and after snooping.
        let svg = syncal::report::html::check_point_vectors(
            &format!("Cycle slip, spatial {name} control: check-point differences"),
            &[
                ("before data snooping", "#d55e00", &before_after[0]),
                ("after data snooping", "#0072b2", &before_after[1]),
            ],
        );
        let file = format!("figures/slip_{name}.svg");
        std::fs::write(format!("docs/{file}"), svg)?;
        figures.push((name, file));
    }
    writeln!(doc)?;
    for (name, file) in &figures {
        writeln!(
            doc,
            "![cycle slip, {name} control: check-point difference vectors]({file})\n"
        )?;
    }
    writeln!(
        doc,
        "\nData snooping (α0 = 0.1 %, |w| > 3.29) rejects the six slipped position observations of the absolute control\n\
         first (test `data_snooping_rejects_the_control_of_the_cycle_slip`); the remaining image rejections are the\n\
         expected 0.1 % false alarms among ≈ 8,300 image coordinates. Without snooping, relative control is the less\n\
         sensitive to the slip (the jump enters one difference only), as the paper found; after snooping both recover.\n\
         The figures above redraw the paper's figures 2 (absolute) and 3 (relative): horizontal check-point\n\
         differences before and after snooping, one arrow scale per figure.\n"
    )?;

    // 4. Beyond the paper.
    writeln!(doc, "## 4. Beyond the paper\n")?;
    let st_rel = adjust(&p2, "strel.toml", |p| {
        p.adjustment.control = ControlModel::SpatioTemporalRelative;
        p.adjustment.attitude_rate = true;
    })?;
    let eq4 = adjust(&p1, "eq4.toml", |p| p.adjustment.attitude_rate = true)?;
    writeln!(doc, "| configuration | σΔt (ms) | Δt (ms) | CP RMS (mm) |")?;
    writeln!(doc, "|---|---|---|---|")?;
    for (name, o) in [
        (
            "spatio-temporal absolute, block shift, eq. 4 on (pavia)",
            &eq4,
        ),
        (
            "spatio-temporal relative, eqs. 7–8 with Ṙ (pavia-nonconst)",
            &st_rel,
        ),
    ] {
        writeln!(
            doc,
            "| {name} | {:.3} | {:.3} | {} |",
            o.sigma_dt_ms().unwrap_or(f64::NAN),
            o.dt_ms().unwrap_or(f64::NAN),
            f3(o.check_points.rms_mm, 0)
        )?;
    }
    // Monte Carlo.
    writeln!(
        doc,
        "\n### Monte Carlo of every calibration parameter ({runs} runs each, seeds 5000…)\n"
    )?;
    writeln!(
        doc,
        "`cargo run --release --example monte_carlo -- {runs}` prints the same table. Per component: the mean error with\n\
         its σ, the empirical spread (sd) of the error, the rms of the σ's the adjustment reported, and their ratio;\n\
         strip shifts are pooled over the 11 strips as sd(error/σ). L estimates the lever arm with no shift (a vertical\n\
         lever arm and a vertical shift are not separable, `lever_arm_vertical_shift_correlation`) on blocks simulated\n\
         without a shift.\n"
    )?;
    let variants = [
        mc_common::Variant::d(),
        mc_common::Variant::c(),
        mc_common::Variant::lever(),
    ];
    let results = mc_common::monte_carlo(&variants, runs, 5000, 10.0, &|_| {})?;
    doc += &mc_common::table(&results);
    writeln!(
        doc,
        "\nA spread/σ near 1 says the reported σ is the real precision of the estimate; with {runs} runs a ratio is\n\
         itself uncertain by ≈ {:.0} % (1/√(2(N − 1))).",
        100.0 / (2.0 * (runs as f64 - 1.0)).sqrt()
    )?;
    std::fs::create_dir_all("docs")?;
    std::fs::write("docs/VALIDATION.md", &doc)?;
    print!("{doc}");
    Ok(())
}
