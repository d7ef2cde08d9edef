//! `report.html`: one self-contained page (inline CSS and SVG, no network, printable) for
//! the engineer who must decide whether to trust a calibration.
//!
//! Sections (element ids): `overview` (the block on a map by strip, GCPs, check points,
//! tie points), `calibration` (Δt ± σ with its along-track equivalent, shifts, boresight,
//! lever arm, the correlation heat map), `quality` (σ̂0 per group, check-point vectors and
//! table, residual histograms against the normal curve, standardized residuals per image,
//! rejected observations), `trajectory` (speed, heading and angular-rate profiles with the
//! exposures marked, gaps, velocity source) and `diagnostics` (the findings of
//! `crate::block::diagnostics`, as report.json and report.txt carry them). The page is
//! well-formed XHTML; every plot is one `<svg class="plot">`.

use super::document::Document;
use super::svg::{colour, esc, heatmap, strip_colour, Plot, CHECK_COLOUR, GCP_COLOUR};
use crate::block::outcome::{WHistogram, W_HISTOGRAM_BIN, W_HISTOGRAM_LIMIT};
use crate::block::tables::PointKind;
use crate::block::{Outcome, PointResult};
use std::collections::BTreeMap;
use std::fmt::Write;

fn f(v: f64, d: usize) -> String {
    if v.is_finite() {
        format!("{v:.d$}")
    } else {
        "–".into()
    }
}

fn table(head: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = String::from("<table><thead><tr>");
    for h in head {
        let _ = write!(s, "<th>{}</th>", esc(h));
    }
    s += "</tr></thead><tbody>";
    for r in rows {
        s += "<tr>";
        for c in r {
            let _ = write!(s, "<td>{}</td>", esc(c));
        }
        s += "</tr>";
    }
    s += "</tbody></table>";
    s
}

/// "v0 ± s0, v1 ± s1, v2 ± s2 unit".
fn with_sigmas(v: &[f64; 3], s: &[f64; 3], d: usize, unit: &str) -> String {
    let parts: Vec<String> = (0..3)
        .map(|k| format!("{} ± {}", f(v[k], d), f(s[k], d)))
        .collect();
    format!("{} {unit}", parts.join(", "))
}

/// The standard normal density.
fn normal_pdf(x: f64) -> f64 {
    (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// Histogram of standardized residuals with the N(0, 1) curve scaled to the count.
fn residual_histogram(h: &WHistogram) -> String {
    let bw = W_HISTOGRAM_BIN;
    let lim = W_HISTOGRAM_LIMIT;
    let outside = h.outside + h.undefined;
    let bars: Vec<[f64; 3]> = h
        .counts
        .iter()
        .enumerate()
        .map(|(k, &c)| [-lim + bw * k as f64, -lim + bw * (k + 1) as f64, c as f64])
        .collect();
    let name = &h.group;
    let total = h.values + h.undefined;
    let n = total as f64;
    let curve: Vec<[f64; 2]> = (0..=200)
        .map(|k| {
            let x = -lim + 2.0 * lim * k as f64 / 200.0;
            [x, n * bw * normal_pdf(x)]
        })
        .collect();
    Plot::new(
        &format!("Standardized residuals — {name}"),
        "w (σ)",
        "count",
    )
    .size(440.0, 300.0)
    .bars(&bars, colour(0), Some("observed"))
    .line(&curve, colour(5), Some("N(0,1)"))
    .note(&format!("{total} values, {outside} beyond ±{lim}"))
    .render()
}

/// Check points with their horizontal differences (adjusted − known) as arrows, in the
/// style of the paper's figures 2–3: one arrow set per (label, colour, points), one scale
/// for all (the longest arrow is 8 % of the block's width).
pub fn check_point_vectors(title: &str, sets: &[(&str, &str, &[PointResult])]) -> String {
    let cps = |pts: &'_ [PointResult]| -> Vec<(PointResult, [f64; 3])> {
        pts.iter()
            .filter_map(|p| p.check_diff_mm.map(|d| (p.clone(), d)))
            .collect()
    };
    let all: Vec<(PointResult, [f64; 3])> = sets.iter().flat_map(|s| cps(s.2)).collect();
    let maxd = all
        .iter()
        .map(|(_, d)| d[0].hypot(d[1]))
        .fold(1.0, f64::max);
    let xs = || all.iter().map(|(p, _)| p.coords_m[0]);
    let extent = xs().fold(f64::NEG_INFINITY, f64::max) - xs().fold(f64::INFINITY, f64::min);
    let scale = if extent.is_finite() && extent > 0.0 {
        0.08 * extent / maxd
    } else {
        1.0
    };
    let from: Vec<[f64; 2]> = all
        .iter()
        .map(|(p, _)| [p.coords_m[0], p.coords_m[1]])
        .collect();
    let mut plot = Plot::new(title, "E (m)", "N (m)").equal_aspect().markers(
        &from,
        3.0,
        CHECK_COLOUR,
        false,
        Some("check point"),
    );
    for (label, c, pts) in sets {
        let v = cps(pts);
        let from: Vec<[f64; 2]> = v
            .iter()
            .map(|(p, _)| [p.coords_m[0], p.coords_m[1]])
            .collect();
        let to: Vec<[f64; 2]> = v
            .iter()
            .map(|(p, d)| [p.coords_m[0] + d[0] * scale, p.coords_m[1] + d[1] * scale])
            .collect();
        plot = plot.arrows(&from, &to, c, Some(label));
    }
    plot.note(&format!("arrow of {} m = {maxd:.0} mm", f(maxd * scale, 0)))
        .render()
}

/// A number with `d` decimals, or "–" when it does not exist.
fn fo(v: Option<f64>, d: usize) -> String {
    v.map_or("–".into(), |v| f(v, d))
}

/// The page being written.
struct Page {
    body: String,
}

impl Page {
    fn figure(&mut self, svg: String) {
        self.body.push_str("<figure>");
        self.body.push_str(&svg);
        self.body.push_str("</figure>");
    }
}

fn positions(o: &Outcome, kind: PointKind) -> Vec<[f64; 2]> {
    o.points
        .iter()
        .filter(|p| p.kind == kind)
        .map(|p| [p.coords_m[0], p.coords_m[1]])
        .collect()
}

/// Section 1: the block at a glance, on a map.
fn overview(page: &mut Page, doc: &Document) {
    let o = &doc.outcome;
    page.body += r#"<section id="overview"><h2>1. The block at a glance</h2>"#;
    let count = |k| o.points.iter().filter(|p| p.kind == k).count();
    let _ = write!(
        page.body,
        "<p>Block <b>{}</b>: {} images in {} strips, {} GCPs, {} check points, {} tie points; control {}, shifts {}. {} iterations ({}), σ̂0 = {}, {} observations, {} unknowns, redundancy {}.</p>",
        esc(&o.block),
        o.images.len(),
        doc.exposures.iter().map(|e| e.strip_id.as_str()).collect::<std::collections::BTreeSet<_>>().len(),
        count(PointKind::Gcp),
        o.check_points.count,
        count(PointKind::Tie),
        o.control.as_str(),
        o.shift_model.as_str(),
        o.iterations,
        if o.converged { "converged" } else { "NOT converged" },
        fo(o.sigma0, 3),
        o.observations,
        o.unknowns,
        o.redundancy
    );
    let mut map =
        Plot::new("Trajectory, exposures by strip, control", "E (m)", "N (m)").equal_aspect();
    if let Some(t) = &doc.trajectory {
        map = map.line(&t.map_en_m, "#bbbbbb", Some("trajectory"));
    }
    map = map.points(
        &positions(o, PointKind::Tie),
        1.2,
        "#999999",
        Some("tie points"),
    );
    let mut strips: BTreeMap<&str, Vec<[f64; 2]>> = BTreeMap::new();
    for e in &doc.exposures {
        strips
            .entry(&e.strip_id)
            .or_default()
            .push([e.position_map_m[0], e.position_map_m[1]]);
    }
    let many = strips.len() > 6;
    for (k, (name, pts)) in strips.iter().enumerate() {
        let label = if many && k > 0 {
            None
        } else if many {
            Some("exposures (colour = strip)".to_string())
        } else {
            Some(format!("strip {name}"))
        };
        map = map.points(pts, 3.0, strip_colour(k), label.as_deref());
    }
    map = map
        .markers(
            &positions(o, PointKind::Gcp),
            4.0,
            GCP_COLOUR,
            true,
            Some("GCP"),
        )
        .markers(
            &positions(o, PointKind::Check),
            5.0,
            CHECK_COLOUR,
            false,
            Some("check point"),
        );
    page.figure(map.render());
    page.body += "</section>";
}

/// The rows of the calibration table.
fn calibration_rows(o: &Outcome) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    if let Some(d) = o.dt() {
        let along = o.dt_along_track_mm.map_or(String::new(), |a| {
            format!(
                "{} ± {} mm along track at {} m/s",
                f(a[0], 0),
                f(a[1], 0),
                f(o.mean_speed_mps, 1)
            )
        });
        rows.push(vec![
            "time offset Δt".into(),
            format!("{} ± {} ms", f(d.dt_ms, 3), f(d.sigma_dt_ms, 3)),
            along,
        ]);
    }
    for e in o.dt_estimates.iter().filter(|_| o.dt_estimates.len() > 1) {
        rows.push(vec![
            format!("Δt strip {}", e.strip),
            format!("{} ± {} ms", f(e.dt_ms, 3), f(e.sigma_dt_ms, 3)),
            String::new(),
        ]);
    }
    for sh in &o.shifts {
        rows.push(vec![
            format!("GPS shift {}", sh.name),
            format!(
                "E {} ± {}, N {} ± {}, U {} ± {} m",
                f(sh.value_m[0], 3),
                f(sh.sigma_m[0], 3),
                f(sh.value_m[1], 3),
                f(sh.sigma_m[1], 3),
                f(sh.value_m[2], 3),
                f(sh.sigma_m[2], 3)
            ),
            sh.corr_dt.map_or(String::new(), |c| {
                format!("corr. with Δt {} {} {}", f(c[0], 2), f(c[1], 2), f(c[2], 2))
            }),
        ]);
    }
    for c in &o.cameras {
        if let Some(b) = &c.boresight_mdeg {
            rows.push(vec![
                format!("boresight ({})", c.id),
                with_sigmas(&b.value, &b.sigma, 1, "mdeg"),
                String::new(),
            ]);
        }
        if let Some(l) = &c.lever_arm_m {
            rows.push(vec![
                format!("lever arm ({})", c.id),
                with_sigmas(&l.value, &l.sigma, 3, "m"),
                String::new(),
            ]);
        }
    }
    rows
}

/// Section 2: the calibration and the correlations of its parameters.
fn calibration(page: &mut Page, o: &Outcome) {
    page.body += r#"<section id="calibration"><h2>2. Calibration</h2>"#;
    let rows = calibration_rows(o);
    if rows.is_empty() {
        page.body += "<p>No calibration parameter was estimated in this configuration.</p>";
    } else {
        page.body += &table(&["parameter", "estimate ± σ", "note"], &rows);
    }
    match &o.calibration_correlation {
        Some(c) if c.labels.len() <= MAX_HEATMAP_LABELS => page.figure(heatmap(
            "Correlations of the calibration parameters",
            &c.labels,
            &c.matrix,
        )),
        Some(c) => {
            let _ = write!(
                page.body,
                "<p>{} calibration components are too many for a readable correlation map: the pairs above {} are in section 5, the full matrix in report.json (<code>calibration_correlation</code>).</p>",
                c.labels.len(),
                crate::block::diagnostic::CORRELATION_LIMIT
            );
        }
        None => {}
    }
    page.body += "</section>";
}

/// A correlation map with more labels than this is not drawn.
const MAX_HEATMAP_LABELS: usize = 64;

/// Check-point vectors and table: each difference beside its predicted σ, the RMS beside
/// the predicted RMS, the mean beside its σ.
fn check_point_section(page: &mut Page, o: &Outcome) {
    let cp: Vec<&PointResult> = o
        .points
        .iter()
        .filter(|p| p.check_diff_mm.is_some())
        .collect();
    if cp.is_empty() {
        return;
    }
    page.body += "<h3>Check points</h3>";
    page.figure(check_point_vectors(
        "Check-point differences (adjusted − known), horizontal",
        &[("difference", "#d55e00", &o.points)],
    ));
    let pm = |v: f64, s: f64| format!("{} ± {}", f(v, 1), f(s, 1));
    let c = &o.check_points;
    let mut rows: Vec<Vec<String>> = cp
        .iter()
        .map(|p| {
            let d = p.check_diff_mm.unwrap_or_default();
            let s = p.check_sigma_mm.unwrap_or_default();
            let mut row = vec![p.point_id.clone()];
            row.extend((0..3).map(|k| pm(d[k], s[k])));
            row
        })
        .collect();
    let mut rms = vec!["RMS (predicted)".to_string()];
    rms.extend((0..3).map(|k| format!("{} ({})", f(c.rms_mm[k], 1), f(c.predicted_rms_mm[k], 1))));
    rows.push(rms);
    let mut mean = vec!["mean ± σ of the mean".to_string()];
    mean.extend((0..3).map(|k| match c.mean_sigma_mm {
        Some(m) => pm(c.mean_mm[k], m[k]),
        None => f(c.mean_mm[k], 1),
    }));
    rows.push(mean);
    page.body += &table(
        &[
            "check point",
            "ΔE ± σ_pred (mm)",
            "ΔN ± σ_pred (mm)",
            "ΔU ± σ_pred (mm)",
        ],
        &rows,
    );
    if !c.survey_sigmas_known {
        page.body += "<p>The check points' survey σ's are not given (points.csv <code>sigma_*_m</code>): the predicted σ's are the adjustment's alone.</p>";
    }
}

/// Residual histograms per group and the largest standardized residual per image (both
/// computed from every observation, whether or not residuals.csv holds every row).
fn residual_section(page: &mut Page, o: &Outcome) {
    page.body += "<h3>Residuals</h3>";
    // A group whose σ̂0 is not testable has r_i ≈ 0: its w's are noise, not a test.
    let testable = |name: &str| o.groups.iter().any(|g| g.name == name && g.testable);
    let mut hists: Vec<&WHistogram> = o
        .residual_detail
        .histograms
        .iter()
        .filter(|h| h.values + h.undefined >= 10 && testable(&h.group))
        .collect();
    hists.sort_by_key(|h| std::cmp::Reverse(h.values + h.undefined));
    for h in hists.iter().take(4) {
        page.figure(residual_histogram(h));
    }
    if let Some(f) = o.residual_detail.flagged_only() {
        page.body += &format!(
            "<p>residuals.csv holds {}; <code>syncal adjust --residuals all</code> writes every row.</p>",
            esc(&f)
        );
    }
    // The largest |w| per image (image-coordinate group).
    let pts: Vec<[f64; 2]> = o
        .images
        .iter()
        .enumerate()
        .filter_map(|(k, i)| i.max_abs_w.map(|w| [k as f64, w]))
        .collect();
    if pts.is_empty() {
        return;
    }
    let (crit, label) = match o.snooping_critical {
        Some(c) => (c, format!("snooping critical {c}")),
        None => (3.29, "3.29 (snooping was off)".to_string()),
    };
    let plot = Plot::new(
        "Largest standardized image residual per image",
        "image (in project order)",
        "max |w|",
    )
    .points(&pts, 2.5, colour(0), Some("max |w| of the image"))
    .hline(crit, "#d55e00", Some(&label));
    page.figure(plot.render());
}

/// What data snooping rejected.
fn snooping_section(page: &mut Page, o: &Outcome) {
    page.body += "<h3>Rejected by data snooping</h3>";
    if o.snooping_critical.is_none() {
        page.body += "<p>Data snooping was off for this adjustment (<code>[snooping] enabled = true</code> in the project turns it on); nothing was rejected.</p>";
    } else if o.rejected.is_empty() {
        page.body += "<p>None: no standardized residual exceeded the critical value.</p>";
    } else {
        let rows: Vec<Vec<String>> = o
            .rejected
            .iter()
            .map(|r| {
                vec![
                    r.group.clone(),
                    r.what.clone(),
                    r.component_name.clone(),
                    f(r.w, 2),
                    "|w| above the critical value: removed and re-adjusted".into(),
                ]
            })
            .collect();
        page.body += &table(&["group", "observation", "component", "w", "why"], &rows);
    }
}

/// Section 3: σ̂0 per group, check points, residuals, rejections.
fn quality(page: &mut Page, o: &Outcome) {
    page.body += r#"<section id="quality"><h2>3. Quality</h2><h3>σ̂0 per observation group</h3>"#;
    let rows: Vec<Vec<String>> = o
        .groups
        .iter()
        .map(|g| {
            vec![
                g.name.clone(),
                g.observations.to_string(),
                crate::block::outcome::format_redundancy(g.redundancy),
                if g.testable {
                    fo(g.sigma0, 3)
                } else {
                    "not testable".into()
                },
            ]
        })
        .collect();
    page.body += &table(&["group", "observations", "redundancy Σr", "σ̂0"], &rows);
    check_point_section(page, o);
    residual_section(page, o);
    snooping_section(page, o);
    page.body += "</section>";
}

/// Section 4: speed, heading and angular rate along the log (or at the exposures).
fn trajectory(page: &mut Page, doc: &Document) {
    page.body += r#"<section id="trajectory"><h2>4. The trajectory</h2>"#;
    let ex = &doc.exposures;
    let ex_t: Vec<f64> = ex.iter().map(|e| e.t_s).collect();
    let ex_speed: Vec<f64> = ex.iter().map(|e| e.speed_mps).collect();
    let ex_heading: Vec<f64> = ex
        .iter()
        .map(|e| e.heading_deg.unwrap_or(e.course_deg))
        .collect();
    let ex_rate: Vec<f64> = ex
        .iter()
        .map(|e| e.rate_degps.unwrap_or(f64::NAN))
        .collect();
    let nan = |v: &[Option<f64>]| -> Vec<f64> { v.iter().map(|x| x.unwrap_or(f64::NAN)).collect() };
    let (t, speed, heading, rate, gaps, src) = match &doc.trajectory {
        Some(t) => (
            t.t_s.clone(),
            nan(&t.speed_mps),
            nan(&t.heading_deg),
            nan(&t.rate_degps),
            t.gaps.clone(),
            format!(
                "full log {} ({} samples), velocity source: {}",
                t.source, t.samples, t.velocity_source
            ),
        ),
        None => (
            ex_t.clone(),
            ex_speed.clone(),
            ex_heading.clone(),
            ex_rate.clone(),
            Vec::new(),
            format!(
                "values at the exposures (the project names no full log), velocity source: {}",
                ex.first().map_or("–", |e| e.velocity_source.as_str())
            ),
        ),
    };
    let _ = write!(
        page.body,
        "<p>{}. Gaps: {}.</p>",
        esc(&src),
        if gaps.is_empty() {
            "none".to_string()
        } else {
            gaps.iter()
                .map(|g| format!("{} s at {} s", f(g[1], 2), f(g[0], 1)))
                .collect::<Vec<_>>()
                .join(", ")
        }
    );
    let band: Vec<[f64; 2]> = gaps.iter().map(|g| [g[0], g[0] + g[1]]).collect();
    for (title, unit, y, marks) in [
        ("Speed", "m/s", &speed, &ex_speed),
        ("Heading", "deg", &heading, &ex_heading),
        ("Angular rate |ω|", "deg/s", &rate, &ex_rate),
    ] {
        let line: Vec<[f64; 2]> = t.iter().zip(y.iter()).map(|(a, b)| [*a, *b]).collect();
        let marks: Vec<[f64; 2]> = ex_t.iter().zip(marks).map(|(a, b)| [*a, *b]).collect();
        let plot = Plot::new(title, "time after the first exposure (s)", unit)
            .size(900.0, 260.0)
            .bands(&band, "#d55e00", (!band.is_empty()).then_some("gap"))
            .line(&line, colour(0), Some(title))
            .points(&marks, 2.5, colour(1), Some("exposures"));
        page.figure(plot.render());
    }
    page.body += "</section>";
}

/// Section 5: the findings made after the adjustment (the same as report.json's
/// `diagnostics[]` and report.txt's), most severe first.
fn diagnostics(page: &mut Page, o: &Outcome) {
    page.body += r#"<section id="diagnostics"><h2>5. Diagnostics</h2>"#;
    if o.diagnostics.is_empty() {
        page.body += "<p>Nothing to report: the adjustment converged, every testable group's σ̂0 is plausible, the check points agree with their predicted σ's and no calibration parameters are highly correlated.</p>";
    } else {
        page.body += "<ul>";
        for d in &o.diagnostics {
            let _ = write!(
                page.body,
                r#"<li class="{}"><b>{}</b> <code>{}</code>: {}</li>"#,
                d.severity.as_str(),
                d.severity.as_str(),
                d.code.as_str(),
                esc(&d.message)
            );
        }
        page.body += "</ul>";
    }
    page.body += "</section>";
}

/// Renders the page.
pub fn render(doc: &Document) -> String {
    let o = &doc.outcome;
    let mut p = Page {
        body: String::new(),
    };
    overview(&mut p, doc);
    calibration(&mut p, o);
    quality(&mut p, o);
    trajectory(&mut p, doc);
    diagnostics(&mut p, o);
    let mut page = String::from(
        r#"<!DOCTYPE html>
<html xmlns="http://www.w3.org/1999/xhtml" lang="en"><head><meta charset="utf-8"/><meta name="viewport" content="width=device-width, initial-scale=1"/>"#,
    );
    let _ = write!(page, "<title>syncal report — {}</title>", esc(&o.block));
    page += r#"<style>
body{font-family:sans-serif;margin:2em auto;max-width:1000px;color:#222;line-height:1.4}
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;margin-top:1.6em}
table{border-collapse:collapse;margin:0.6em 0;font-size:0.9em}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}
td:first-child,th:first-child{text-align:left}figure{margin:0.8em 0;display:inline-block;vertical-align:top}
@media print{section{page-break-inside:avoid}body{margin:0}}
</style></head><body>"#;
    let _ = write!(
        page,
        "<h1>syncal calibration report — {}</h1><p>Numbers carry their units; σ's are a-posteriori (scaled by σ̂0).</p>",
        esc(&o.block),
    );
    page += &p.body;
    page += "</body></html>\n";
    page
}
