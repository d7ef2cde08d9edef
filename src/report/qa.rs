//! QA checks of an adjustment against thresholds, for pipelines that must decide without
//! a human. The checks read the documented `report.json` fields (docs/REPORT_SCHEMA.md),
//! so a report from any release with the same `schema_version` can be checked; the result
//! is [`QaReport`] (`syncal qa --json`, its own `schema_version` [`QA_SCHEMA_VERSION`],
//! documented in docs/REPORT_SCHEMA.md beside report.json).
//!
//! Thresholds (TOML, a `[thresholds]` table, every key optional; without a file the
//! documented defaults [`DEFAULT_THRESHOLDS_TOML`], which `syncal init` writes as `qa.toml`):
//! `max_abs_dt_ms`, `max_sigma_dt_ms`, `max_cp_rms_e_mm`, `max_cp_rms_n_mm`,
//! `max_cp_rms_u_mm`, `max_sigma0`, `max_group_sigma0` (each group's σ̂0),
//! `max_rejected`, `max_trajectory_gap_s`, `require_converged` (default true: a
//! non-converged adjustment fails QA unless this is set to false), `na_is_failure`
//! (default false).
//!
//! Every check is `pass`, `fail` or `na`. A check is n/a when the block does not carry
//! what it measures: no Δt estimated, no check points (an EO-only block), a group whose
//! σ̂0 is not testable (its redundancy is too small), no full trajectory log. An n/a is
//! not a pass: it is listed as such, and with `na_is_failure = true` it fails the run.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The default thresholds, as the file `syncal init` writes and `syncal qa
/// --print-default-thresholds` prints; `syncal qa` without `--thresholds` uses them.
pub const DEFAULT_THRESHOLDS_TOML: &str = r#"# Thresholds for `syncal qa PROJECT.toml|OUTDIR [--thresholds qa.toml]` (these are the
# defaults `syncal qa` uses without --thresholds). Every key is optional; only the checks
# named here are run. A check is PASS, FAIL or N/A (the block does not carry what it
# measures: no Δt, no check points, a group whose σ̂0 is not testable, data snooping off);
# N/A does not fail the run unless na_is_failure = true.
# Exit status: 0 no check failed, 1 a check failed, 2 the run itself failed.
[thresholds]
max_abs_dt_ms = 50.0          # |Δt|: a larger offset means the trigger wiring changed
max_sigma_dt_ms = 2.0         # σ_Δt: the block must determine Δt
max_cp_rms_e_mm = 150.0       # check-point RMS per axis
max_cp_rms_n_mm = 150.0
max_cp_rms_u_mm = 250.0
max_sigma0 = 2.0              # σ̂0 of the whole adjustment
max_group_sigma0 = 1.5        # σ̂0 of each testable group (a cycle slip shows in INS/GPS position)
max_rejected = 20             # observations rejected by data snooping (N/A when it was off)
max_trajectory_gap_s = 1.0    # longest gap of the full log ([files] trajectory)
require_converged = true      # the default: a non-converged adjustment fails (false drops the check)
na_is_failure = false         # true: a check the block cannot answer fails the run
"#;

/// Version of the `qa --json` layout. 1: the first versioned layout (ids, status, inputs).
pub const QA_SCHEMA_VERSION: u32 = 1;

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
    /// σ̂0 of every testable observation group (a cycle slip shows in INS/GPS position).
    pub max_group_sigma0: Option<f64>,
    pub max_rejected: Option<usize>,
    pub max_trajectory_gap_s: Option<f64>,
    /// Check that the adjustment converged (default true; false drops the check).
    pub require_converged: Option<bool>,
    /// An n/a check fails the run (default: n/a is reported and does not fail).
    pub na_is_failure: Option<bool>,
}

impl Thresholds {
    /// The documented defaults ([`DEFAULT_THRESHOLDS_TOML`]).
    pub fn defaults() -> Result<Thresholds> {
        Self::parse(DEFAULT_THRESHOLDS_TOML, Path::new("(default thresholds)"))
    }

    pub fn load(path: &Path) -> Result<Thresholds> {
        let text = crate::io::text::read_small_text(
            path,
            crate::io::text::MAX_SETTINGS_BYTES,
            "a thresholds file",
        )?;
        Self::parse(&text, path)
    }

    fn parse(text: &str, path: &Path) -> Result<Thresholds> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct File {
            thresholds: Thresholds,
        }
        let f: File = toml::from_str(text).map_err(|e| {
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

/// A check's result.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Pass,
    Fail,
    /// The block does not carry what the check measures.
    Na,
}

impl Status {
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Pass => "PASS",
            Status::Fail => "FAIL",
            Status::Na => "N/A",
        }
    }
}

/// One check's outcome.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Check {
    /// Stable snake_case id (`abs_dt_ms`, `sigma0_ins_gps_position`, …).
    pub id: String,
    /// What is checked, in words.
    pub label: String,
    pub status: Status,
    pub value: Option<f64>,
    pub limit: f64,
    /// `<=` or `==`.
    pub relation: String,
    /// The unit of `value` and `limit`: `ms`, `mm`, `s`, `1` (a ratio such as σ̂0),
    /// `count`, or `bool` (1 true, 0 false).
    pub unit: String,
    /// Why the check is n/a.
    pub note: Option<String>,
}

/// A name as a snake_case id part: `INS/GPS position` → `ins_gps_position`.
pub fn snake_id(name: &str) -> String {
    let mut out = String::new();
    for c in name.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c.to_ascii_lowercase());
        } else if !out.ends_with('_') && !out.is_empty() {
            out.push('_');
        }
    }
    out.trim_end_matches('_').to_string()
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

/// The checks being collected.
struct Checks(Vec<Check>);

impl Checks {
    /// A `value <= limit` check when its threshold is set; n/a (with `why`) without a value.
    fn at_most(
        &mut self,
        id: &str,
        label: &str,
        value: Option<f64>,
        limit: Option<f64>,
        why: &str,
    ) {
        let unit = if id.ends_with("_ms") {
            "ms"
        } else if id.ends_with("_mm") {
            "mm"
        } else if id.ends_with("_s") {
            "s"
        } else if id == "rejected_observations" {
            "count"
        } else {
            "1"
        };
        let Some(limit) = limit else {
            return;
        };
        let status = match value {
            None => Status::Na,
            Some(v) if v.is_finite() && v <= limit => Status::Pass,
            Some(_) => Status::Fail,
        };
        self.0.push(Check {
            id: id.into(),
            label: label.into(),
            status,
            value,
            limit,
            relation: "<=".into(),
            unit: unit.into(),
            note: value.is_none().then(|| why.to_string()),
        });
    }
}

/// Runs the checks on a `report.json` value.
pub fn check(report: &serde_json::Value, t: &Thresholds) -> Vec<Check> {
    let mut c = Checks(Vec::new());
    let no_dt = "no Δt was estimated";
    c.at_most(
        "abs_dt_ms",
        "|Δt| (ms)",
        num(report, &["dt_ms"]).map(f64::abs),
        t.max_abs_dt_ms,
        no_dt,
    );
    c.at_most(
        "sigma_dt_ms",
        "σ of Δt (ms)",
        num(report, &["sigma_dt_ms"]),
        t.max_sigma_dt_ms,
        no_dt,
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
        c.at_most(
            &format!("cp_rms_{axis}_mm"),
            &format!("check-point RMS {} (mm)", axis.to_uppercase()),
            v,
            limit,
            "the block has no check points",
        );
    }
    c.at_most(
        "sigma0",
        "σ̂0 of the adjustment",
        num(report, &["sigma0"]),
        t.max_sigma0,
        "the adjustment has no redundancy",
    );
    for g in report
        .get("groups")
        .and_then(|g| g.as_array())
        .into_iter()
        .flatten()
    {
        let name = g.get("name").and_then(|n| n.as_str()).unwrap_or("?");
        let r = num(g, &["redundancy"]).unwrap_or(0.0);
        // A report of schema 2 has no `testable`: a σ̂0 there is taken as testable.
        let testable = g.get("testable").and_then(|v| v.as_bool()).unwrap_or(true);
        c.at_most(
            &format!("sigma0_{}", snake_id(name)),
            &format!("σ̂0 of {name}"),
            num(g, &["sigma0"]).filter(|_| testable),
            t.max_group_sigma0,
            &format!(
                "σ̂0 of the group is not testable (Σr = {})",
                crate::block::outcome::format_redundancy(r)
            ),
        );
    }
    // With data snooping off nothing was looked for: n/a, never "0 rejected, pass". A
    // report without `snooping_critical` (older schemas) is judged by `rejected` alone.
    let snooping_off = report.get("snooping_critical").is_some_and(|c| c.is_null());
    c.at_most(
        "rejected_observations",
        "observations rejected by data snooping",
        report
            .get("rejected")
            .and_then(|r| r.as_array())
            .filter(|_| !snooping_off)
            .map(|a| a.len() as f64),
        t.max_rejected.map(|m| m as f64),
        if snooping_off {
            "data snooping was off: no blunders were looked for"
        } else {
            "no snooping result in the report"
        },
    );
    c.at_most(
        "trajectory_gap_s",
        "longest gap of the full trajectory log (s)",
        num(report, &["trajectory_max_gap_s"]),
        t.max_trajectory_gap_s,
        "the project names no full trajectory log ([files] trajectory)",
    );
    let mut out = c.0;
    if t.require_converged != Some(false) {
        let v = report.get("converged").and_then(|c| c.as_bool());
        out.push(Check {
            id: "converged".into(),
            label: "the adjustment converged".into(),
            status: match v {
                Some(true) => Status::Pass,
                Some(false) => Status::Fail,
                None => Status::Na,
            },
            value: v.map(|b| if b { 1.0 } else { 0.0 }),
            limit: 1.0,
            relation: "==".into(),
            unit: "bool".into(),
            note: v
                .is_none()
                .then(|| "no convergence flag in the report".into()),
        });
    }
    out
}

/// Whether the checks pass: no failure, and no n/a when n/a is a failure.
pub fn passed(checks: &[Check], t: &Thresholds) -> bool {
    let na_fails = t.na_is_failure == Some(true);
    checks
        .iter()
        .all(|c| c.status == Status::Pass || (c.status == Status::Na && !na_fails))
}

/// A value of a check in its unit, as people read it: `1.240 ms`, `3`, `yes`.
fn with_unit(v: f64, unit: &str) -> String {
    match unit {
        "bool" => if v != 0.0 { "yes" } else { "no" }.to_string(),
        "count" => format!("{v:.0}"),
        "1" => format!("{v:.3}"),
        u => format!("{v:.3} {u}"),
    }
}

/// One line per check (`PASS abs_dt_ms  1.240 ms <= 50.000 ms  |Δt| (ms)`, n/a with its
/// reason), then one summary line: the verdict and the counts.
pub fn lines(checks: &[Check], t: &Thresholds) -> String {
    let mut s = String::new();
    for c in checks {
        let value = match (c.value, &c.note) {
            (Some(v), _) => with_unit(v, &c.unit),
            (None, _) => "n/a".into(),
        };
        s += &format!(
            "{:<4} {:<28} {:>14} {} {:<12} {}{}\n",
            c.status.as_str(),
            c.id,
            value,
            c.relation,
            with_unit(c.limit, &c.unit),
            c.label,
            c.note.as_ref().map_or(String::new(), |n| format!(" — {n}"))
        );
    }
    let count = |st: Status| checks.iter().filter(|c| c.status == st).count();
    let na_fails = t.na_is_failure == Some(true);
    s += &format!(
        "qa: {} — {} checks: {} pass, {} fail, {} n/a ({})\n",
        if passed(checks, t) { "PASS" } else { "FAIL" },
        checks.len(),
        count(Status::Pass),
        count(Status::Fail),
        count(Status::Na),
        if na_fails {
            "n/a fails the run: na_is_failure = true"
        } else {
            "n/a does not fail the run"
        }
    );
    s
}

/// A file the checked result came from.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct QaInput {
    /// `project`, `report`, or the project key (`[files] exposures`, …).
    pub role: String,
    pub path: String,
}

/// How many checks ended each way.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Counts {
    pub pass: usize,
    pub fail: usize,
    pub na: usize,
}

/// `syncal qa --json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct QaReport {
    pub schema_version: u32,
    pub tool: String,
    pub tool_version: String,
    /// `pass` or `fail` (`error` only in [`error_json`]).
    pub status: String,
    pub pass: bool,
    /// `project` (adjusted now) or `output_folder` (its report.json).
    pub input_kind: String,
    pub inputs: Vec<QaInput>,
    /// The `schema_version` of the report.json checked.
    pub report_schema_version: Option<u64>,
    pub thresholds_file: String,
    pub thresholds: Thresholds,
    pub na_is_failure: bool,
    pub counts: Counts,
    pub checks: Vec<Check>,
}

impl QaReport {
    /// The document of checks run on `report` from `inputs`.
    pub fn new(
        report: &serde_json::Value,
        input_kind: &str,
        inputs: Vec<QaInput>,
        thresholds_file: &Path,
        thresholds: &Thresholds,
    ) -> QaReport {
        let checks = check(report, thresholds);
        let pass = passed(&checks, thresholds);
        let count = |s: Status| checks.iter().filter(|c| c.status == s).count();
        QaReport {
            schema_version: QA_SCHEMA_VERSION,
            tool: "syncal".into(),
            tool_version: env!("CARGO_PKG_VERSION").into(),
            status: if pass { "pass" } else { "fail" }.into(),
            pass,
            input_kind: input_kind.into(),
            inputs,
            report_schema_version: report.get("schema_version").and_then(|v| v.as_u64()),
            thresholds_file: thresholds_file.display().to_string(),
            thresholds: thresholds.clone(),
            na_is_failure: thresholds.na_is_failure == Some(true),
            counts: Counts {
                pass: count(Status::Pass),
                fail: count(Status::Fail),
                na: count(Status::Na),
            },
            checks,
        }
    }
}

/// The one JSON object `qa --json` prints on stdout when the run itself fails (exit 2).
pub fn error_json(message: &str) -> serde_json::Value {
    serde_json::json!({
        "schema_version": QA_SCHEMA_VERSION,
        "tool": "syncal",
        "tool_version": env!("CARGO_PKG_VERSION"),
        "status": "error",
        "pass": false,
        "error": message,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn group_names_become_snake_case_ids() {
        assert_eq!(snake_id("INS/GPS position"), "ins_gps_position");
        assert_eq!(snake_id("image coordinates"), "image_coordinates");
        assert_eq!(snake_id("  GPS shift (cam 2) "), "gps_shift_cam_2");
    }

    #[test]
    fn an_untestable_group_is_na_and_fails_only_when_asked() {
        let report = serde_json::json!({
            "groups": [
                {"name": "INS/GPS position", "redundancy": 250.0, "sigma0": 0.97, "testable": true},
                {"name": "INS/GPS velocity", "redundancy": 0.0002, "sigma0": null, "testable": false},
            ],
            "check_points": {"count": 0, "rms_mm": [0.0, 0.0, 0.0]},
            "converged": false,
        });
        let mut t = Thresholds {
            max_group_sigma0: Some(1.5),
            max_cp_rms_e_mm: Some(100.0),
            require_converged: Some(false),
            ..Default::default()
        };
        let c = check(&report, &t);
        let status: Vec<(&str, Status)> = c.iter().map(|c| (c.id.as_str(), c.status)).collect();
        assert_eq!(
            status,
            [
                ("cp_rms_e_mm", Status::Na),
                ("sigma0_ins_gps_position", Status::Pass),
                ("sigma0_ins_gps_velocity", Status::Na),
            ]
        );
        // Not converged, but the check was switched off.
        assert!(passed(&c, &t));
        t.na_is_failure = Some(true);
        assert!(!passed(&c, &t));
        t.na_is_failure = None;
        // Unset, require_converged is true: the non-converged report fails.
        for require in [None, Some(true)] {
            t.require_converged = require;
            let c = check(&report, &t);
            assert_eq!(
                c.last().map(|c| (c.id.as_str(), c.status)),
                Some(("converged", Status::Fail))
            );
            assert!(!passed(&c, &t));
        }
    }
}
