//! Outputs of an adjustment, each written atomically: `report.json` (the published
//! summary, [`schema`], documented in docs/REPORT_SCHEMA.md), `outcome.json` (the
//! [`Document`]: everything `syncal report` needs to draw the page again), `report.txt`
//! ([`text`]: tables in the layout of the paper's tables 5 and 7), `eo.csv`, `points.csv`,
//! `residuals.csv` ([`tables`]), `calibration.json` and, on request, `report.html`
//! ([`html`], plots from [`svg`]). [`qa`] checks a report against thresholds.

pub mod document;
pub mod export;
pub mod html;
pub mod ingest;
pub mod profile;
pub mod qa;
pub mod schema;
pub mod svg;
pub mod tables;
pub mod text;

use crate::block::Outcome;
use crate::error::{Error, Location, Result};
use crate::io::atomic::write_atomic;
use std::path::{Path, PathBuf};

pub use document::Document;
pub use schema::{CalibrationJson, ReportJson, SCHEMA_VERSION};
pub use text::text;

/// The `report.json` value of an outcome.
pub fn summary_json(o: &Outcome) -> Result<serde_json::Value> {
    schema::to_value(&ReportJson::new(o))
}

/// Reads a JSON file as it streams in (no copy of the text is kept); an error names its
/// line and column.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Result<T> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_reader(std::io::BufReader::new(file)).map_err(|e| {
        Error::input(
            Location::line(path, e.line()),
            what,
            format!("column {}: {e}", e.column()),
        )
    })
}

/// Reads `outcome.json` of an output folder.
pub fn read_document(dir: &Path) -> Result<Document> {
    let path = dir.join("outcome.json");
    read_json(&path, "outcome").map_err(|e| match e {
        Error::Input {
            location,
            field,
            message,
        } => Error::Input {
            location,
            field,
            message: format!("not an outcome.json of this syncal: {message}"),
        },
        other => other,
    })
}

/// Writes `report.html` into `dir`.
pub fn write_html(doc: &Document, dir: &Path) -> Result<PathBuf> {
    let path = dir.join("report.html");
    let page = html::render(doc);
    write_atomic(&path, |w| w.write_all(page.as_bytes()))?;
    Ok(path)
}

/// The files of a result folder.
pub const OUTPUT_FILES: [&str; 10] = [
    "report.json",
    "outcome.json",
    "report.txt",
    "eo.csv",
    "points.csv",
    "eo_crs.csv",
    "points_crs.csv",
    "residuals.csv",
    "calibration.json",
    "report.html",
];

/// Writes the result folder `dir` all at once ([`write_dir_atomic`]): every output, and
/// the page when `html`. A folder holding other files is refused.
pub fn write_result_set(doc: &Document, dir: &Path, html: bool) -> Result<()> {
    crate::io::atomic::write_dir_atomic(dir, &OUTPUT_FILES, |tmp| {
        write_outputs(doc, tmp)?;
        if html {
            write_html(doc, tmp)?;
        }
        Ok(())
    })
}

/// Writes every output but the page into `dir` (each file atomically).
pub fn write_outputs(doc: &Document, dir: &Path) -> Result<()> {
    let o = &doc.outcome;
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let j = schema::to_pretty(&ReportJson {
        timings: doc.timings.clone(),
        ..ReportJson::new(o)
    })?;
    write_atomic(&dir.join("report.json"), |w| w.write_all(j.as_bytes()))?;
    // Streamed: the text of a large outcome is never held in memory.
    write_atomic(&dir.join("outcome.json"), |w| {
        serde_json::to_writer(&mut *w, doc).map_err(std::io::Error::from)?;
        w.write_all(b"\n")
    })?;
    let t = text(o);
    write_atomic(&dir.join("report.txt"), |w| w.write_all(t.as_bytes()))?;
    tables::write_eo(&dir.join("eo.csv"), o)?;
    tables::write_points(&dir.join("points.csv"), o)?;
    tables::write_crs_tables(dir, o)?;
    tables::write_residuals(&dir.join("residuals.csv"), o)?;
    let c = schema::to_pretty(&CalibrationJson::new(o))?;
    write_atomic(&dir.join("calibration.json"), |w| w.write_all(c.as_bytes()))?;
    Ok(())
}
