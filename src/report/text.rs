//! `report.txt`: the adjustment's tables for a person, in the layout of the paper's tables
//! 5 and 7.

use crate::block::Outcome;
use std::fmt::Write as _;

/// A number with `d` decimals, or "—" when it does not exist.
fn opt(v: Option<f64>, d: usize) -> String {
    v.map_or("—".to_string(), |v| format!("{v:.d$}"))
}

fn fmt3(v: [f64; 3], prec: usize) -> String {
    format!("({:.p$}, {:.p$}, {:.p$})", v[0], v[1], v[2], p = prec)
}

/// The human tables.
pub fn text(o: &Outcome) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "syncal adjustment — {}", o.block);
    let _ = writeln!(s, "model: {} control, shift {}", o.control, o.shift_model);
    let _ = writeln!(
        s,
        "{} iterations ({}), n = {}, u = {}, r = {}, σ̂0 = {}",
        o.iterations,
        if o.converged {
            "converged"
        } else {
            "NOT converged"
        },
        o.observations,
        o.unknowns,
        o.redundancy,
        opt(o.sigma0, 3)
    );
    let _ = writeln!(s, "\n{:<22} {:>8} {:>12} {:>8}", "group", "n", "Σr", "σ̂0");
    for g in &o.groups {
        let _ = writeln!(
            s,
            "{:<22} {:>8} {:>12} {:>8}",
            g.name,
            g.observations,
            crate::block::outcome::format_redundancy(g.redundancy),
            if g.testable {
                opt(g.sigma0, 3)
            } else {
                "not testable".into()
            }
        );
    }
    let _ = writeln!(s, "\nTable (as the paper's tables 5 and 7):");
    let _ = writeln!(
        s,
        "{:<20} {:<20} {:<20} {:<20} {:>10}",
        "CP RMS (mm)", "EO σ (mm)", "EO σ (mdeg)", "TP σ (mm)", "σΔt (ms)"
    );
    let _ = writeln!(
        s,
        "{:<20} {:<20} {:<20} {:<20} {:>10}",
        fmt3(o.check_points.rms_mm, 0),
        fmt3(o.mean_eo_sigma_mm, 0),
        fmt3(o.mean_eo_sigma_mdeg, 1),
        fmt3(o.mean_tie_sigma_mm, 0),
        o.sigma_dt_ms()
            .map_or("—".to_string(), |v| format!("{v:.2}"))
    );
    calibration(&mut s, o);
    check_points(&mut s, o);
    if !o.rejected.is_empty() {
        let _ = writeln!(s, "\nrejected by data snooping:");
        for r in &o.rejected {
            let _ = writeln!(
                s,
                "  {} {} {} (w = {:.2})",
                r.group, r.what, r.component_name, r.w
            );
        }
    }
    if let Some(f) = o.residual_detail.flagged_only() {
        let _ = writeln!(
            s,
            "\nresiduals.csv: {f} (syncal adjust --residuals all writes every row)"
        );
    }
    if !o.notes.is_empty() {
        let _ = writeln!(s, "\nnotes:");
        for n in &o.notes {
            let _ = writeln!(s, "  - {n}");
        }
    }
    if !o.diagnostics.is_empty() {
        let _ = writeln!(s, "\ndiagnostics:");
        for d in &o.diagnostics {
            let _ = writeln!(s, "  - {d}");
        }
    }
    s
}

/// Check points: RMS against the predicted RMS, the mean against its σ, the largest.
fn check_points(s: &mut String, o: &Outcome) {
    let cp = &o.check_points;
    if cp.count == 0 {
        let _ = writeln!(s, "check points: none");
        return;
    }
    let mean_sigma = cp.mean_sigma_mm.map_or("—".to_string(), |m| fmt3(m, 0));
    let _ = writeln!(
        s,
        "check points: {}, RMS {} mm (predicted {} mm), mean {} ± {} mm, max {} mm{}",
        cp.count,
        fmt3(cp.rms_mm, 0),
        fmt3(cp.predicted_rms_mm, 0),
        fmt3(cp.mean_mm, 0),
        mean_sigma,
        fmt3(cp.max_mm, 0),
        if cp.survey_sigmas_known {
            ""
        } else {
            " (survey σ's not given)"
        }
    );
    let _ = writeln!(
        s,
        "  {:<12} {:>8} {:>8} {:>8}   {:>8} {:>8} {:>8}",
        "point", "dE mm", "dN mm", "dU mm", "σE mm", "σN mm", "σU mm"
    );
    for p in &o.points {
        let (Some(d), Some(sg)) = (p.check_diff_mm, p.check_sigma_mm) else {
            continue;
        };
        let _ = writeln!(
            s,
            "  {:<12} {:>8.1} {:>8.1} {:>8.1}   {:>8.1} {:>8.1} {:>8.1}",
            p.point_id, d[0], d[1], d[2], sg[0], sg[1], sg[2]
        );
    }
}

/// The calibration lines: Δt's, shifts, boresight, lever arm, interior orientation.
fn calibration(s: &mut String, o: &Outcome) {
    let _ = writeln!(s, "\ncalibration:");
    if o.dt_estimates.len() > 1 {
        for d in &o.dt_estimates {
            let _ = writeln!(
                s,
                "  Δt strip {:<6} = {:.3} ± {:.3} ms",
                d.strip, d.dt_ms, d.sigma_dt_ms
            );
        }
    } else if let (Some(dt), Some(sd)) = (o.dt_ms(), o.sigma_dt_ms()) {
        let _ = writeln!(s, "  Δt = {dt:.3} ± {sd:.3} ms");
    }
    for sh in &o.shifts {
        let _ = writeln!(
            s,
            "  shift {:<10} = {} ± {} m",
            sh.name,
            fmt3(sh.value_m, 3),
            fmt3(sh.sigma_m, 3)
        );
    }
    if o.cameras.len() > 1 {
        for c in &o.cameras {
            if let Some(b) = &c.boresight_mdeg {
                let _ = writeln!(
                    s,
                    "  boresight {:<5}= {} ± {} mdeg",
                    c.id,
                    fmt3(b.value, 1),
                    fmt3(b.sigma, 1)
                );
            }
            if let Some(l) = &c.lever_arm_m {
                let _ = writeln!(
                    s,
                    "  lever arm {:<5}= {} ± {} m",
                    c.id,
                    fmt3(l.value, 3),
                    fmt3(l.sigma, 3)
                );
            }
        }
    } else if let Some(b) = o.boresight_mdeg() {
        let _ = writeln!(
            s,
            "  boresight      = {} ± {} mdeg",
            fmt3(b.value, 1),
            fmt3(b.sigma, 1)
        );
    }
    if let Some(i) = o.interior_mm() {
        let _ = writeln!(
            s,
            "  c, x0, y0      = {} ± {} mm",
            fmt3(i.value, 4),
            fmt3(i.sigma, 4)
        );
    }
    if let Some(d) = o.first_camera().and_then(|c| c.distortion.as_ref()) {
        let (v, sg) = (d.value, d.sigma);
        let _ = writeln!(
            s,
            "  distortion     = k1 {:.3e} ± {:.1e}, k2 {:.3e} ± {:.1e}, p1 {:.3e} ± {:.1e}, p2 {:.3e} ± {:.1e}",
            v[0], sg[0], v[1], sg[1], v[2], sg[2], v[3], sg[3]
        );
    }
    if let Some(l) = o.lever_arm_m() {
        let _ = writeln!(
            s,
            "  lever arm      = {} ± {} m",
            fmt3(l.value, 3),
            fmt3(l.sigma, 3)
        );
    }
}

/// The phase wall times of `syncal adjust --timings`, one line each.
pub fn timings(t: &crate::block::outcome::Timings) -> String {
    let mut s = format!(
        "timings (s): read {:.3}, build {:.3}; solver set-up: symbolic analysis {:.3}, first evaluation {:.3}, conditioning check {:.3}\n",
        t.read_s, t.build_s, t.symbolic_s, t.first_evaluation_s, t.rank_check_s
    );
    for i in &t.iterations {
        s += &format!(
            "  iteration {:>2}: assembly + Schur {:.3}, factorisation + solve {:.3}, evaluation {:.3}\n",
            i.iteration, i.assemble_s, i.solve_s, i.evaluate_s
        );
    }
    s += &format!(
        "  iterations {:.3} ({} snooping rounds), covariance {:.3}, reliability {:.3} (selected inverse {:.3}), σ's + summary {:.3}; adjustment {:.3}",
        t.solve_s, t.snooping_rounds, t.covariance_s, t.reliability_s, t.selected_inverse_s, t.sigmas_and_summary_s, t.total_s
    );
    if let Some(w) = t.write_s {
        s += &format!(", write {w:.3}");
    }
    s + "\n"
}
