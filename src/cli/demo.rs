//! `syncal demo`: the main job on an embedded default.
//!
//! Until the adjustment exists, the demo runs ingestion on a bundled real log: 1 s of
//! an airborne Applanix SBET at 200 Hz (gadomski/leeward, 110 m/s at 6992 m) and five
//! exposure events given as GPS seconds of week, and prints what it did.

use super::ingest::{ingest_to_file, summary, IngestArgs, TrajectoryFormat};
use clap::Args;
use std::path::PathBuf;
use syncal::error::{Error, Result};
use syncal::ingest::VelocityFrom;
use syncal::io::events::EventFormat;

const SBET: &[u8] = include_bytes!("../../fixtures/sbet/leeward_sbet.out");
const EVENTS: &[u8] = include_bytes!("../../fixtures/demo/events.csv");
/// The SBET carries seconds of week only and its week is not documented; the demo
/// states the week it assumes (it changes only the calendar date printed).
const DEMO_GPS_WEEK: i64 = 2100;

#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Where to write the demo's inputs and outputs (default: a syncal-demo folder in the temporary directory).
    #[arg(long, value_name = "DIR")]
    pub dir: Option<PathBuf>,
}

pub fn run(args: DemoArgs) -> Result<()> {
    let dir = args
        .dir
        .unwrap_or_else(|| std::env::temp_dir().join("syncal-demo"));
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let traj = dir.join("leeward_sbet.out");
    let events = dir.join("events.csv");
    std::fs::write(&traj, SBET).map_err(|e| Error::io(&traj, e))?;
    std::fs::write(&events, EVENTS).map_err(|e| Error::io(&events, e))?;
    let output = dir.join("exposures.csv");
    println!("syncal demo: ingestion of a real airborne SBET (200 Hz) and 5 exposure events");
    println!(
        "  (the adjustment is not built yet; this shows the exposure-epoch control it will use)"
    );
    println!("  assumed GPS week {DEMO_GPS_WEEK} for the SBET's seconds of week\n");
    let a = IngestArgs {
        trajectory: traj,
        format: TrajectoryFormat::Sbet,
        columns: None,
        columns_file: None,
        names: None,
        delimiter: None,
        gps_week: Some(DEMO_GPS_WEEK),
        gps_date: None,
        events,
        events_format: EventFormat::Auto,
        events_time_scale: None,
        origin: None,
        max_gap_s: 1.0,
        max_speed_mps: 400.0,
        velocity_from: VelocityFrom::Log,
        skip_refused: false,
        output: output.clone(),
        quiet: false,
    };
    let ing = ingest_to_file(&a)?;
    print!("{}", summary(&ing, &output));
    println!(
        "\n{:<9} {:>14} {:>10} {:>10} {:>8} {:>8} {:>7} {:>8} {:>7} {:>7}",
        "image", "SOW (s)", "e (m)", "n (m)", "u (m)", "speed", "hdg", "pitch", "roll", "|w|"
    );
    println!(
        "{:<9} {:>14} {:>10} {:>10} {:>8} {:>8} {:>7} {:>8} {:>7} {:>7}",
        "", "", "", "", "", "(m/s)", "(deg)", "(deg)", "(deg)", "(deg/s)"
    );
    for r in &ing.rows {
        let att = r.state.attitude();
        let (h, p, ro) = att.map_or((f64::NAN, f64::NAN, f64::NAN), |a| {
            (
                a.heading_rad.to_degrees(),
                a.pitch_rad.to_degrees(),
                a.roll_rad.to_degrees(),
            )
        });
        let w = r
            .state
            .gyro_radps
            .map_or(f64::NAN, |g| g.norm().to_degrees());
        println!(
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
    println!(
        "\nThe full exposure table (with velocities, gyro rates, Ω_il and Ṙ) is {}",
        output.display()
    );
    Ok(())
}
