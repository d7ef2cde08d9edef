//! What an ingestion did, for people (a short text) and for pipelines (JSON): the log's
//! records, rate and span, the reader's notes, gaps, the exposures matched and refused,
//! the velocity source and the mapping-frame origin.

use crate::frames::GpsTime;
use crate::ingest::Ingested;
use std::path::Path;

/// A short human summary of an ingestion.
pub fn summary(ing: &Ingested, output: &Path) -> String {
    let (t0, t1) = ing.trajectory_span;
    let mut s = String::new();
    s += &format!(
        "trajectory  {}: {} records at {:.1} Hz, {:.3} s from {} (GPS week {}, SOW {:.3})\n",
        ing.table.trajectory_source.display(),
        ing.trajectory_records,
        ing.trajectory_rate_hz,
        t1.seconds_since(t0),
        t0.to_utc().format("%Y-%m-%dT%H:%M:%S%.3fZ"),
        t0.week(),
        t0.seconds_of_week()
    );
    for n in &ing.table.notes {
        s += &format!("  note: {n}\n");
    }
    if ing.validation.gaps.is_empty() {
        s += "  gaps: none\n";
    } else {
        s += &format!("  gaps: {}\n", ing.validation.gaps.len());
        for g in ing.validation.gaps.iter().take(10) {
            s += &format!(
                "    {:.3} s long, from {}\n",
                g.length_s,
                t0.saturating_plus_seconds(g.start_s).describe()
            );
        }
    }
    s += &format!(
        "exposures   {} matched, {} refused\n",
        ing.table.rows.len(),
        ing.refused.len()
    );
    for r in &ing.refused {
        s += &format!(
            "  refused '{}' (line {}) at {}: {}\n",
            r.event.id,
            r.event.line,
            r.epoch.map(|e| e.describe()).unwrap_or_default(),
            r.reason
        );
    }
    if let Some(r) = ing.table.rows.first() {
        s += &format!("  velocity source: {}\n", r.velocity_source.as_str());
    }
    let o = ing.table.frame.origin;
    s += &format!(
        "mapping frame origin {:.9} deg, {:.9} deg, {:.3} m\nwrote {}\n",
        o.lat_rad.to_degrees(),
        o.lon_rad.to_degrees(),
        o.h_m,
        output.display()
    );
    s
}

/// The summary as JSON.
pub fn summary_json(ing: &Ingested, output: &Path) -> serde_json::Value {
    let (t0, t1) = ing.trajectory_span;
    serde_json::json!({
        "trajectory": ing.table.trajectory_source.display().to_string(),
        "records": ing.trajectory_records,
        "rate_hz": ing.trajectory_rate_hz,
        "span_s": GpsTime::round_ns(t1.seconds_since(t0)),
        "start_gps_s": t0.to_gps_seconds_string(),
        "notes": ing.table.notes,
        "gaps": ing.validation.gaps.iter().map(|g| serde_json::json!({
            "start_s": GpsTime::round_ns(g.start_s),
            "start_gps_s": t0.saturating_plus_seconds(g.start_s).to_gps_seconds_string(),
            "length_s": GpsTime::round_ns(g.length_s),
        })).collect::<Vec<_>>(),
        "matched": ing.table.rows.len(),
        "refused": ing.refused.iter().map(|r| serde_json::json!({"id": r.event.id, "line": r.event.line, "reason": r.reason})).collect::<Vec<_>>(),
        "velocity_source": ing.table.rows.first().map(|r| r.velocity_source.as_str()),
        "origin_deg_m": [ing.table.frame.origin.lat_rad.to_degrees(), ing.table.frame.origin.lon_rad.to_degrees(), ing.table.frame.origin.h_m],
        "output": output.display().to_string(),
    })
}
