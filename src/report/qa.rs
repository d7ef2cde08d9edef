//! QA checks of an adjustment against thresholds, for pipelines that must decide without
//! a human. The checks read the documented `report.json` fields (docs/REPORT_SCHEMA.md),
//! so a report from any release with the same `schema_version` can be checked.
//!
//! Thresholds (TOML, every key optional; see `fixtures/qa.toml`):
//! `max_abs_dt_ms`, `max_sigma_dt_ms`, `max_cp_rms_e_mm`, `max_cp_rms_n_mm`,
//! `max_cp_rms_u_mm`, `max_sigma0`, `max_group_sigma0` (each group's σ̂0), `max_rejected`,
//! `max_trajectory_gap_s`,
//! `require_converged` (default true). A threshold whose value the report does not carry
//! (no Δt estimated, no check points, no full trajectory) fails: a pipeline that asked
//! for a check must not pass without it.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The thresholds.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Thresholds {
    pub max_abs_dt_ms: Option<f64>,
    pub max_sigma_dt_ms: Option<f64>,
    pub max_cp_rms_e_mm: Option<f64>,
    pub max_cp_rms_n_mm: Option<f64>,
    pub max_cp_rms_u_mm: Option<f64>,
    pub max_sigma0: Option<f64>,
    /// σ̂0 of every observation group (a cycle slip shows in the INS/GPS position group).
    pub max_group_sigma0: Option<f64>,
    pub max_rejected: Option<usize>,
    pub max_trajectory_gap_s: Option<f64>,
    pub require_converged: Option<bool>,
}

impl Thresholds {
    pub fn load(path: &Path) -> Result<Thresholds> {
        let text = crate::io::text::read_small_text(
            path,
            crate::io::text::MAX_SETTINGS_BYTES,
            "a thresholds file",
        )?;
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct File {
            thresholds: Thresholds,
        }
        let f: File = toml::from_str(&text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            Error::Config(format!(
                "{}{}: {}",
                path.display(),
                line.map(|l| format!(", line {l}")).unwrap_or_default(),
                e.message()
            ))
        })?;
        Ok(f.thresholds)
    }
}

/// One check's outcome.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Check {
    pub name: String,
    pub value: Option<f64>,
    pub limit: f64,
    pub pass: bool,
    /// Why a check without a value failed.
    pub note: Option<String>,
}

fn num(v: &serde_json::Value, path: &[&str]) -> Option<f64> {
    let mut cur = v;
    for p in path {
        cur = match p.parse::<usize>() {
            Ok(i) => cur.get(i)?,
            Err(_) => cur.get(p)?,
        };
    }
    cur.as_f64()
}

/// Runs the checks on a `report.json` value.
pub fn check(report: &serde_json::Value, t: &Thresholds) -> Vec<Check> {
    let mut out = Vec::new();
    let mut add = |name: &str, value: Option<f64>, limit: Option<f64>, missing: &str| {
        if let Some(limit) = limit {
            out.push(Check {
                name: name.into(),
                value,
                limit,
                pass: value.is_some_and(|v| v.is_finite() && v <= limit),
                note: value.is_none().then(|| missing.to_string()),
            });
        }
    };
    add(
        "abs_dt_ms",
        num(report, &["dt_ms"]).map(f64::abs),
        t.max_abs_dt_ms,
        "no Δt was estimated",
    );
    add(
        "sigma_dt_ms",
        num(report, &["sigma_dt_ms"]),
        t.max_sigma_dt_ms,
        "no Δt was estimated",
    );
    let cps = num(report, &["check_points", "count"]).unwrap_or(0.0) > 0.0;
    for (k, axis, limit) in [
        (0, "e", t.max_cp_rms_e_mm),
        (1, "n", t.max_cp_rms_n_mm),
        (2, "u", t.max_cp_rms_u_mm),
    ] {
        let v = cps
            .then(|| num(report, &["check_points", "rms_mm", &k.to_string()]))
            .flatten();
        add(
            &format!("cp_rms_{axis}_mm"),
            v,
            limit,
            "the block has no check points",
        );
    }
    add(
        "sigma0",
        num(report, &["sigma0"]),
        t.max_sigma0,
        "no σ̂0 in the report",
    );
    if let Some(groups) = report.get("groups").and_then(|g| g.as_array()) {
        for g in groups {
            let name = g.get("name").and_then(|n| n.as_str()).unwrap_or("?");
            add(
                &format!("sigma0[{name}]"),
                num(g, &["sigma0"]),
                t.max_group_sigma0,
                "no σ̂0 for the group",
            );
        }
    }
    let rejected = report
        .get("rejected")
        .and_then(|r| r.as_array())
        .map(|a| a.len() as f64);
    add(
        "rejected_observations",
        rejected,
        t.max_rejected.map(|m| m as f64),
        "no snooping result in the report",
    );
    add(
        "trajectory_gap_s",
        num(report, &["trajectory_max_gap_s"]),
        t.max_trajectory_gap_s,
        "the project names no full trajectory log ([files] trajectory)",
    );
    if t.require_converged.unwrap_or(true) {
        let c = report.get("converged").and_then(|c| c.as_bool());
        out.push(Check {
            name: "converged".into(),
            value: c.map(|b| if b { 1.0 } else { 0.0 }),
            limit: 1.0,
            pass: c == Some(true),
            note: c
                .is_none()
                .then(|| "no convergence flag in the report".into()),
        });
    }
    out
}

/// One line per check: `PASS name value <= limit`.
pub fn lines(checks: &[Check]) -> String {
    let mut s = String::new();
    for c in checks {
        let value = match (c.value, &c.note) {
            (Some(v), _) => format!("{v:.4}"),
            (None, Some(n)) => format!("n/a ({n})"),
            (None, None) => "n/a".into(),
        };
        let rel = if c.name == "converged" { "==" } else { "<=" };
        s += &format!(
            "{} {:<22} {} {rel} {}\n",
            if c.pass { "PASS" } else { "FAIL" },
            c.name,
            value,
            c.limit
        );
    }
    s
}
