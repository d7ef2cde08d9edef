//! Findings on an adjusted block, made once after the adjustment and carried identically
//! by every output (report.json `diagnostics[]`, report.txt, stdout, report.html). Each has
//! a stable snake_case `code` (docs/REPORT_SCHEMA.md), a severity, the parameters it is
//! about, its numbers, and words that say what to do.
//!
//! - **Correlations** above 0.9 between estimated calibration components, each pair with
//!   the cure that fits it: Δt with strip shifts (constant speed per strip, the paper's test
//!   C), Δt with the along-track shift of a block flown in one direction, a vertical lever
//!   arm with a vertical shift (no flight separates them), horizontal lever arm with
//!   horizontal shifts, Δt with the lever arm, shifts of different strips with each other
//!   (through what they share), a shift with its drift, the interior orientation with
//!   anything; pairs of one kind are reported together.
//! - **σ̂0 per group**: not testable below Σr = 2; outside 1 ± 3.29/√(2 Σr) (α = 0.1 %) the
//!   group's a-priori σ's are too optimistic or pessimistic.
//! - **Estimates smaller than their σ**.
//! - **Check points**: a mean bias beyond 3.29 σ of the mean (σ from the full covariance of
//!   the adjusted check points); an RMS beyond what the adjustment predicts
//!   (Σ d²/σ_pred² above the 99.9 % point of χ²(n)).
//! - **No convergence**.

use super::data::BlockData;
use super::diagnostic::{Code, Diagnostic, Severity, CORRELATION_LIMIT};
use super::outcome::{
    format_redundancy, CalibrationComponent, ComponentKind, Outcome, MIN_GROUP_REDUNDANCY,
};
use crate::block::project::ShiftModel;
use std::collections::BTreeMap;

/// The two-sided 0.1 % point of N(0, 1), the test limit of σ̂0 and check-point biases.
const Z_CRIT: f64 = 3.29;

/// Whether the strips are flown in one direction only (no two strips more than 90° apart).
fn one_heading(data: &BlockData) -> bool {
    let mut strips: BTreeMap<&str, (f64, f64)> = BTreeMap::new();
    for (im, e) in data.images.iter().zip(&data.exposures) {
        let v = e.velocity_map_mps;
        let n = v[0].hypot(v[1]).max(1e-9);
        let s = strips.entry(im.strip_id.as_str()).or_default();
        s.0 += v[0] / n;
        s.1 += v[1] / n;
    }
    let dirs: Vec<f64> = strips.values().map(|(e, n)| e.atan2(*n)).collect();
    dirs.iter().all(|a| {
        dirs.iter()
            .all(|b| crate::frames::rotation::wrap_pi(a - b).abs() < std::f64::consts::FRAC_PI_2)
    })
}

/// The code and the cure of a highly correlated pair.
fn pair_cure(
    a: &CalibrationComponent,
    b: &CalibrationComponent,
    strip_shifts: bool,
    one_way: bool,
) -> (Code, &'static str) {
    use ComponentKind::*;
    let (a, b) = if (a.kind as u8) <= (b.kind as u8) {
        (a, b)
    } else {
        (b, a)
    };
    match (a.kind, b.kind) {
        (Dt, Shift) if b.axis < 2 && strip_shifts => (
            Code::DtStripShiftCorrelation,
            "a shift per strip takes up the mean v·Δt of its strip, so only the variation of the speed along each strip separates Δt from the shifts (the paper's test C). Cure: one shift per block if the GPS reference allows, speed changes at the strip ends (test E), or cross strips",
        ),
        (Dt, Shift) if b.axis < 2 && one_way => (
            Code::DtAlongTrackShiftCorrelation,
            "on a block flown in one direction Δt moves every exposure along track as a shift does. Cure: fly strips in opposite directions, vary the speed, or fix the shift (shift = \"none\", or a prior in [priors] shift_m)",
        ),
        (Dt, Shift) => (
            Code::DtShiftCorrelation,
            "the flight does not separate Δt from the GPS shift. Cure: opposite headings, speed changes, or a prior on the shift",
        ),
        (Dt, Boresight) => (
            Code::DtBoresightCorrelation,
            "Δt and a boresight angle both move the images along track when the strips are flown one way. Cure: strips in opposite directions, or speed changes",
        ),
        (Dt, LeverArm) => (
            Code::DtLeverArmCorrelation,
            "Δt and the lever arm both displace the exposures along track. Cure: measure the lever arm and fix it (estimate_lever_arm = false), or give it a prior",
        ),
        (Shift, Boresight) => (
            Code::BoresightShiftCorrelation,
            "at one flying height a boresight tilt moves the ground footprint as a shift does. Cure: ground control spread over the block (and at different heights), opposite headings, or a second flying height",
        ),
        (Shift, LeverArm) if a.axis == 2 && b.axis == 2 => (
            Code::LeverArmVerticalShiftCorrelation,
            "a vertical lever arm and a vertical shift move every position alike in level flight; no flight pattern separates them. Cure: measure the lever arm and fix it, or give it a prior ([priors] lever_arm_m)",
        ),
        (Shift, LeverArm) => (
            Code::LeverArmShiftCorrelation,
            "a horizontal lever arm turns with the heading and is separated from a shift only by opposite headings. Cure: fly opposite headings, or measure and fix the lever arm",
        ),
        (Shift, Shift) => (
            Code::ShiftShiftCorrelation,
            "the shifts of different strips move together: each is tied to a parameter they share (usually Δt, or the lever arm), and their correlation goes when that one is separated (see its own finding)",
        ),
        (Shift, ShiftDrift) => (
            Code::ShiftDriftCorrelation,
            "a strip's shift and its drift are not separated (a short or evenly imaged strip). Cure: estimate no drift (shift_drift = false), or longer strips with ground control at their ends",
        ),
        (_, Interior) | (Interior, _) => (
            Code::InteriorOrientationCorrelation,
            "the self-calibration is not separated from the other parameters. Cure: ground control at different heights, two flying heights or cross strips; or fix the interior orientation",
        ),
        _ => (
            Code::CalibrationCorrelation,
            "the data barely separate these parameters. Cure: fix one of them, or fly what separates them (opposite headings, speed changes, cross strips)",
        ),
    }
}

/// One diagnostic per kind of highly correlated pair.
fn correlations(o: &Outcome, data: &BlockData) -> Vec<Diagnostic> {
    let Some(c) = &o.calibration_correlation else {
        return Vec::new();
    };
    let comps = &o.calibration_components;
    let strip_shifts = o.shift_model == ShiftModel::Strip;
    let one_way = one_heading(data);
    // code → (cure, pairs, worst |ρ|)
    let mut found: BTreeMap<Code, (&str, Vec<String>, f64)> = BTreeMap::new();
    for i in 0..comps.len() {
        for j in i + 1..comps.len() {
            let r = c
                .matrix
                .get(i)
                .and_then(|row| row.get(j))
                .copied()
                .unwrap_or(0.0);
            if r.abs() <= CORRELATION_LIMIT {
                continue;
            }
            let (code, cure) = pair_cure(&comps[i], &comps[j], strip_shifts, one_way);
            let e = found.entry(code).or_insert((cure, Vec::new(), 0.0));
            e.1.push(format!("{} / {} ({r:+.3})", comps[i].label, comps[j].label));
            e.2 = e.2.max(r.abs());
        }
    }
    found
        .into_iter()
        .map(|(code, (cure, pairs, worst))| {
            let shown = pairs.iter().take(4).cloned().collect::<Vec<_>>().join(", ");
            let more = if pairs.len() > 4 {
                format!(" and {} more", pairs.len() - 4)
            } else {
                String::new()
            };
            Diagnostic::new(
                code,
                Severity::Warning,
                format!(
                    "{} correlated pair(s), |ρ| up to {worst:.3}: {shown}{more}. In words: {cure}.",
                    pairs.len()
                ),
            )
            .value("max_abs_correlation", worst)
            .value("pairs", pairs.len() as f64)
            .subjects(pairs)
        })
        .collect()
}

/// σ̂0 of each group: testable or not, and within its expected range.
fn groups(o: &Outcome) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    for g in &o.groups {
        match g.sigma0 {
            None => out.push(
                Diagnostic::new(
                    Code::Sigma0NotTestable,
                    Severity::Info,
                    format!(
                        "σ̂0 of {} is not testable: its observations are hardly checked by the others (Σr = {} of {} observations, below {MIN_GROUP_REDUNDANCY}); nothing is said about its a-priori σ's",
                        g.name, format_redundancy(g.redundancy), g.observations
                    ),
                )
                .value("redundancy", g.redundancy)
                .subjects(vec![g.name.clone()]),
            ),
            Some(s0) => {
                let half = Z_CRIT / (2.0 * g.redundancy).sqrt();
                if (s0 - 1.0).abs() > half {
                    let way = if s0 > 1.0 {
                        "too optimistic (or the group holds blunders or a model error)"
                    } else {
                        "too pessimistic"
                    };
                    out.push(
                        Diagnostic::new(
                            Code::Sigma0Implausible,
                            Severity::Warning,
                            format!(
                                "σ̂0 of {} is {s0:.3} where 1 ± {half:.3} is expected (Σr = {:.1}): its a-priori σ's are {way}; revisit them before trusting the σ's",
                                g.name, g.redundancy
                            ),
                        )
                        .value("sigma0", s0)
                        .value("redundancy", g.redundancy)
                        .value("expected_half_width", half)
                        .subjects(vec![g.name.clone()]),
                    );
                }
            }
        }
    }
    out
}

/// Estimates smaller than their σ (not distinguishable from zero).
fn insignificant(o: &Outcome) -> Vec<Diagnostic> {
    let small: Vec<&CalibrationComponent> = o
        .calibration_components
        .iter()
        .filter(|c| c.sigma > c.value.abs())
        .collect();
    if small.is_empty() {
        return Vec::new();
    }
    let list: Vec<String> = small
        .iter()
        .map(|c| format!("{} = {:.4} ± {:.4} {}", c.label, c.value, c.sigma, c.unit))
        .collect();
    vec![Diagnostic::new(
        Code::EstimateBelowSigma,
        Severity::Info,
        format!(
            "{} estimate(s) smaller than their σ, not distinguishable from zero: {}",
            small.len(),
            list.iter().take(6).cloned().collect::<Vec<_>>().join(", ")
        ),
    )
    .value("count", small.len() as f64)
    .subjects(small.iter().map(|c| c.label.clone()).collect())]
}

/// χ²(n) upper point for probability α = 0.001 (Wilson–Hilferty).
fn chi2_999(n: f64) -> f64 {
    let a = 2.0 / (9.0 * n);
    n * (1.0 - a + 3.09 * a.sqrt()).powi(3)
}

/// What a check-point test leaves out when the survey σ's are unknown.
fn survey_caveat(cp: &super::outcome::CheckPoints) -> &'static str {
    if cp.survey_sigmas_known {
        ""
    } else {
        " (the check points' survey σ's are not given in points.csv: the prediction leaves them out)"
    }
}

/// The check points' scatter about their mean against the scatter the adjustment
/// predicts. The differences d_i share the block's datum errors (their mean has a σ far
/// above σ_i/√n), so Σ d_i² is not χ²(n)·σ²: the common part is tested by the bias test
/// and this one takes it out. With Σ the check points' covariance on one axis,
/// E[Σ (d_i − d̄)²] = tr Σ − n·σ_d̄², tested as (n − 1)·ratio² against χ²(n − 1) at
/// α = 0.001. Without σ_d̄ (no covariance) the points are taken as independent.
fn scatter_test(o: &Outcome, k: usize, axis: &str) -> Option<Diagnostic> {
    let cp = &o.check_points;
    let pairs: Vec<(f64, f64)> = o
        .points
        .iter()
        .filter_map(|p| Some((p.check_diff_mm?[k], p.check_sigma_mm?[k])))
        .collect();
    let n = pairs.len() as f64;
    if pairs.len() < 2 {
        return None;
    }
    let mean = cp.mean_mm[k];
    let scatter2 = pairs.iter().map(|p| (p.0 - mean).powi(2)).sum::<f64>();
    let trace = pairs.iter().map(|p| p.1 * p.1).sum::<f64>();
    let expected = match cp.mean_sigma_mm {
        Some(m) => trace - n * m[k] * m[k],
        None => trace * (n - 1.0) / n,
    };
    if expected.is_nan() || expected <= 0.0 {
        return None;
    }
    let ratio = (scatter2 / expected).sqrt();
    let (scatter_mm, predicted_mm) = ((scatter2 / (n - 1.0)).sqrt(), (expected / (n - 1.0)).sqrt());
    if (n - 1.0) * ratio * ratio <= chi2_999(n - 1.0) {
        return None;
    }
    Some(
        Diagnostic::new(
            Code::CheckPointRmsAbovePrediction,
            Severity::Warning,
            format!(
                "check points scatter {scatter_mm:.1} mm about their mean in {axis}, {ratio:.2} × the {predicted_mm:.1} mm the adjustment predicts (RMS {:.1} mm, predicted {:.1} mm): the image measurements, the GCPs or the check points' survey are worse than their σ's{}",
                cp.rms_mm[k],
                cp.predicted_rms_mm[k],
                survey_caveat(cp)
            ),
        )
        .value("axis", k as f64)
        .value("ratio", ratio)
        .value("scatter_mm", scatter_mm)
        .value("predicted_scatter_mm", predicted_mm),
    )
}

/// Check points against what the adjustment predicts.
fn check_points(o: &Outcome) -> Vec<Diagnostic> {
    let cp = &o.check_points;
    if cp.count == 0 {
        return Vec::new();
    }
    let mut out = Vec::new();
    let axes = ["E", "N", "U"];
    for k in 0..3 {
        let mean_sigma = cp.mean_sigma_mm.map_or(f64::INFINITY, |m| m[k]);
        let z = cp.mean_mm[k] / mean_sigma.max(1e-12);
        if z.abs() > Z_CRIT {
            out.push(
                Diagnostic::new(
                    Code::CheckPointBias,
                    Severity::Warning,
                    format!(
                        "the check points are biased in {}: mean {:+.1} mm where its σ is {:.1} mm ({z:+.1} σ): a shift or datum error the adjustment does not model (GCPs, the GPS reference, heights in another datum){}",
                        axes[k], cp.mean_mm[k], mean_sigma, survey_caveat(cp)
                    ),
                )
                .value("axis", k as f64)
                .value("mean_mm", cp.mean_mm[k])
                .value("mean_sigma_mm", mean_sigma)
                .value("z", z),
            );
        }
        if let Some(d) = scatter_test(o, k, axes[k]) {
            out.push(d);
        }
    }
    out
}

/// Every finding on an adjusted block, most severe first.
pub fn diagnose(o: &Outcome, data: &BlockData) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    if !o.converged {
        out.push(
            Diagnostic::new(
                Code::NotConverged,
                Severity::Error,
                format!(
                    "the adjustment did not converge ({}): the figures are not a solution",
                    o.termination
                ),
            )
            .value("iterations", o.iterations as f64),
        );
    }
    out.extend(correlations(o, data));
    out.extend(groups(o));
    out.extend(check_points(o));
    out.extend(insignificant(o));
    out.sort_by_key(|d| std::cmp::Reverse(d.severity));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn code_names_are_their_serialized_form() {
        for c in Code::ALL {
            assert_eq!(serde_json::to_value(c).unwrap(), c.as_str());
        }
    }

    #[test]
    fn the_chi_square_point_is_close_to_tabulated_values() {
        // χ²(0.999) for 10, 24 and 100 degrees of freedom: 29.59, 51.18, 149.45.
        for (n, want) in [(10.0, 29.59), (24.0, 51.18), (100.0, 149.45)] {
            assert!(
                (chi2_999(n) - want).abs() < 0.02 * want,
                "{n}: {}",
                chi2_999(n)
            );
        }
    }
}
