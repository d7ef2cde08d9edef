//! `syncal demo`: the main job on an embedded default.
//!
//! 1. Ingestion of a bundled real log: 1 s of an airborne Applanix SBET at 200 Hz
//!    (gadomski/leeward, 110 m/s at 6992 m) with five exposure events.
//! 2. The paper's Pavia experiment (tables 3–5): the `pavia` block is simulated with
//!    known truth (Δt = 10 ms), ingested from its 200 Hz log, and adjusted in the
//!    configurations A–E; `pavia-nonconst` gives test E. Our figures are printed next to
//!    the paper's.

use super::common::run_ingest_job;
use clap::Args;
use std::path::{Path, PathBuf};
use syncal::block::project::{ControlModel, Project, ShiftModel};
use syncal::block::{Outcome, Severity};
use syncal::error::{Error, Result};
use syncal::ingest::IngestOptions;
use syncal::io::events::EventsInput;
use syncal::io::ingest::IngestJob;
use syncal::io::nav::{TrajectoryFormat, TrajectoryInput};
use syncal::report::ingest::summary;
use syncal::simulate::{write_project, Mission, SimConfig};

const SBET: &[u8] = include_bytes!("../../fixtures/sbet/leeward_sbet.out");
const EVENTS: &[u8] = include_bytes!("../../fixtures/demo/events.csv");
/// An SBET carries GPS seconds of week only, and the leeward file's week is documented
/// nowhere (the data were published in October 2020). Ingestion needs a week to place the
/// seconds on the GPS time scale; any week gives the same positions, velocities, attitudes
/// and rates (only `t_gps_s`, `gps_week` and calendar dates change), so the demo takes
/// one of 2020 and says so.
const DEMO_GPS_WEEK: i64 = 2100;

#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Where to write the demo's inputs and outputs (default: a syncal-demo folder in the temporary directory).
    #[arg(long, value_name = "DIR")]
    pub dir: Option<PathBuf>,
    /// Only the ingestion part (no simulation and adjustment).
    #[arg(long)]
    pub ingest_only: bool,
}

fn ingestion(dir: &Path) -> Result<()> {
    let traj = dir.join("leeward_sbet.out");
    let events = dir.join("events.csv");
    std::fs::write(&traj, SBET).map_err(|e| Error::io(&traj, e))?;
    std::fs::write(&events, EVENTS).map_err(|e| Error::io(&events, e))?;
    let output = dir.join("exposures.csv");
    sayln!("1. Ingestion of a real airborne SBET (200 Hz) and 5 exposure events");
    sayln!(
        "   An SBET records GPS seconds of week only and this file's week is not documented: the demo\n   places them in week {DEMO_GPS_WEEK} (2020). Another week changes t_gps_s and the dates, nothing else.\n"
    );
    let job = IngestJob {
        trajectory: traj,
        input: TrajectoryInput {
            format: TrajectoryFormat::Sbet,
            gps_week: Some(DEMO_GPS_WEEK),
            ..Default::default()
        },
        events_path: events,
        events: EventsInput::default(),
        options: IngestOptions::default(),
        output: output.clone(),
        columns_file: None,
        image_names: None,
        dry_run: false,
    };
    let ing = run_ingest_job(&job, true)?;
    say!("{}", summary(&ing, &output));
    sayln!(
        "\n{:<9} {:>14} {:>10} {:>10} {:>8} {:>8} {:>7} {:>8} {:>7} {:>7}",
        "image",
        "SOW (s)",
        "e (m)",
        "n (m)",
        "u (m)",
        "speed",
        "hdg",
        "pitch",
        "roll",
        "|w|"
    );
    sayln!(
        "{:<9} {:>14} {:>10} {:>10} {:>8} {:>8} {:>7} {:>8} {:>7} {:>7}",
        "",
        "",
        "",
        "",
        "",
        "(m/s)",
        "(deg)",
        "(deg)",
        "(deg)",
        "(deg/s)"
    );
    for r in &ing.table.rows {
        let (h, p, ro) = r.attitude.map_or((f64::NAN, f64::NAN, f64::NAN), |a| {
            (
                a.heading_rad.to_degrees(),
                a.pitch_rad.to_degrees(),
                a.roll_rad.to_degrees(),
            )
        });
        let w = r.gyro_radps.map_or(f64::NAN, |g| g.norm().to_degrees());
        sayln!(
            "{:<9} {:>14.6} {:>10.3} {:>10.3} {:>8.3} {:>8.2} {:>7.2} {:>8.3} {:>7.3} {:>7.3}",
            r.image_id,
            r.epoch.seconds_of_week(),
            r.position_map_m[0],
            r.position_map_m[1],
            r.position_map_m[2],
            r.velocity_map_mps.norm(),
            h,
            p,
            ro,
            w
        );
    }
    sayln!("   full exposure table: {}\n", output.display());
    Ok(())
}

fn variant(
    project: &Path,
    control: ControlModel,
    shift: ShiftModel,
    name: &str,
) -> Result<PathBuf> {
    let mut p = Project::load(project)?;
    p.adjustment.control = control;
    p.adjustment.shift = shift;
    let path = project.with_file_name(name);
    let text = p.to_toml()?;
    std::fs::write(&path, text).map_err(|e| Error::io(&path, e))?;
    Ok(path)
}

fn fmt3(v: [f64; 3]) -> String {
    format!("({:.0}, {:.0}, {:.0})", v[0], v[1], v[2])
}

/// The paper's figures of one test: name, CP RMS, EO σ, TP σ (mm), σΔt (ms).
type PaperRow = (
    &'static str,
    &'static str,
    &'static str,
    &'static str,
    &'static str,
);

/// Our results next to the paper's, every column as wide as its widest cell.
fn results_table(rows: &[(&str, Outcome, &str)], paper: &[PaperRow]) -> String {
    let head = [
        "test",
        "configuration",
        "CP RMS (mm)",
        "EO σ (mm)",
        "TP σ (mm)",
        "σΔt (ms)",
        "Δt (ms)",
    ];
    let dash = || "—".to_string();
    let mut cells: Vec<[String; 7]> = vec![head.map(String::from)];
    for ((name, o, what), p) in rows.iter().zip(paper) {
        cells.push([
            name.to_string(),
            what.to_string(),
            fmt3(o.check_points.rms_mm),
            fmt3(o.mean_eo_sigma_mm),
            fmt3(o.mean_tie_sigma_mm),
            o.sigma_dt_ms().map_or_else(dash, |v| format!("{v:.2}")),
            o.dt_ms().map_or_else(dash, |v| format!("{v:.2}")),
        ]);
        cells.push([
            String::new(),
            "  paper".into(),
            p.1.into(),
            p.2.into(),
            p.3.into(),
            p.4.into(),
            String::new(),
        ]);
    }
    let width: Vec<usize> = (0..7)
        .map(|k| {
            cells
                .iter()
                .map(|r| r[k].chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let pad = |s: &str, w: usize, right: bool| {
        let fill = " ".repeat(w.saturating_sub(s.chars().count()));
        if right {
            format!("{fill}{s}")
        } else {
            format!("{s}{fill}")
        }
    };
    let mut out = String::from("\n");
    for r in &cells {
        let line: Vec<String> = (0..7).map(|k| pad(&r[k], width[k], k >= 5)).collect();
        out += &format!("   {}\n", line.join("  ").trim_end());
    }
    out
}

fn pavia(dir: &Path) -> Result<()> {
    sayln!("2. The paper's Pavia experiment (Blázquez 2008, tables 3–5) on a simulated block");
    let mut rows: Vec<(&str, Outcome, &str)> = Vec::new();
    let paper = [
        ("A", "(36, 27, 25)", "(35, 36, 32)", "(29, 30, 47)", "—"),
        ("B", "(35, 25, 28)", "(35, 35, 32)", "(29, 30, 47)", "—"),
        ("C", "(36, 27, 25)", "(35, 36, 32)", "(29, 30, 46)", "2.2"),
        ("D", "(34, 24, 27)", "(35, 35, 32)", "(29, 30, 47)", "0.1"),
        ("E", "(35, 26, 25)", "(35, 36, 32)", "(28, 30, 46)", "0.2"),
    ];
    for preset in ["pavia", "pavia-nonconst"] {
        let mut cfg = SimConfig::preset(preset).ok_or_else(|| Error::Config("preset".into()))?;
        // 50 Hz keeps the demo's files (CSV, SBET, MCAP logs) small; `syncal simulate` defaults to 200 Hz.
        cfg.rate_hz = 50.0;
        let m = Mission::simulate(&cfg).map_err(Error::Config)?;
        let sim_dir = dir.join(preset);
        let w = write_project(&m, &sim_dir)?;
        if preset == "pavia" {
            sayln!(
                "   simulated {}: {} images in {} strips, {} image points, {} points; truth Δt = {} ms, shift per block; log {} records at {} Hz;\n   along-track speed varies as flown ({} m/s rms over {}–{} km)",
                preset,
                m.images.len(),
                m.flight.strips.len(),
                m.measurements.len(),
                m.points.len(),
                cfg.dt_ms,
                m.log.len(),
                cfg.rate_hz,
                cfg.speed_rms_mps,
                cfg.speed_wavelengths_m[0] / 1e3,
                cfg.speed_wavelengths_m[1] / 1e3
            );
        } else {
            sayln!(
                "   simulated {preset}: the first and last image of every strip at +{} m/s",
                cfg.end_speed_change_mps
            );
        }
        let tests: &[(&str, ControlModel, ShiftModel, &str)] = if preset == "pavia" {
            &[
                (
                    "A",
                    ControlModel::SpatialAbsolute,
                    ShiftModel::Strip,
                    "spatial, 1 shift per strip",
                ),
                (
                    "B",
                    ControlModel::SpatialAbsolute,
                    ShiftModel::Block,
                    "spatial, 1 shift per block",
                ),
                (
                    "C",
                    ControlModel::SpatioTemporalAbsolute,
                    ShiftModel::Strip,
                    "spatio-temporal, 1 shift per strip",
                ),
                (
                    "D",
                    ControlModel::SpatioTemporalAbsolute,
                    ShiftModel::Block,
                    "spatio-temporal, 1 shift per block",
                ),
            ]
        } else {
            &[(
                "E",
                ControlModel::SpatioTemporalAbsolute,
                ShiftModel::Strip,
                "spatio-temporal, 1 shift per strip, speed changes",
            )]
        };
        for (name, control, shift, what) in tests {
            let p = variant(&w.project, *control, *shift, &format!("test_{name}.toml"))?;
            let a = syncal::io::project::block::adjust_project(&Project::load(&p)?, &mut |_| {})?;
            let doc = syncal::report::Document::new(a.outcome.clone(), &a.data);
            let out = sim_dir.join(format!("test_{name}"));
            syncal::report::write_result_set(&doc, &out, true)?;
            rows.push((name, a.outcome, what));
        }
    }
    say!("{}", results_table(&rows, &paper));
    sayln!(
        "\n   Truth: Δt = 10 ms, boresight (50, −30, 100) mdeg, one GPS shift (0.12, −0.08, 0.15) m for the block.\n   A and B ignore Δt: 10 ms is 0.7 m along track, which one shift per strip absorbs (each strip keeps\n   its direction) but one shift per block cannot on strips flown in alternate directions — B's σ's grow.\n   C separates Δt from a shift per strip only through the speed's variation along each strip; D's one\n   shift cannot follow the alternating headings, so Δt is sharp; E adds speed changes at the strip ends.\n   E's σΔt beside the paper's 0.2 ms: the simulated block changes speed only at each strip's first and\n   last image; σΔt falls with that change (docs/VALIDATION.md, \"Test E\": 0.2 ms would need ~138 m/s)."
    );
    for (name, o, _) in &rows {
        for d in o
            .diagnostics
            .iter()
            .filter(|d| d.severity >= Severity::Warning)
        {
            sayln!("\n   test {name}: {d}");
        }
    }
    sayln!(
        "\n   Full reports (report.html, report.json, report.txt, eo.csv, points.csv, residuals.csv) in {}/pavia*/test_*",
        dir.display()
    );
    Ok(())
}

pub fn run(args: DemoArgs) -> Result<()> {
    let dir = args
        .dir
        .unwrap_or_else(|| std::env::temp_dir().join("syncal-demo"));
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    sayln!("syncal demo\n");
    ingestion(&dir)?;
    if !args.ingest_only {
        pavia(&dir)?;
    }
    Ok(())
}
