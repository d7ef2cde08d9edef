//! Ingest throughput of a one-hour 200 Hz log (720,000 records) as CSV and as SBET,
//! next to the raw read speed of the same bytes and polars' own CSV read.
//!
//! Run: `cargo run --release --example bench_ingest [-- RECORDS]`
//! Prints figures; asserts nothing about time.

use std::path::Path;
use std::time::Instant;
use syncal::frames::geodesy::{geodetic_to_ecef, ned_from_ecef};
use syncal::frames::GpsTime;
use syncal::io::nav::csv::{read_trajectory, CsvOptions};
use syncal::io::nav::sbet::{self, SbetRecord};
use syncal::trajectory::analytic::CoordinatedTurn;
use syncal::trajectory::interpolate::{AttitudeMethod, Interpolator};
use syncal::trajectory::validate::{validate, Limits};

fn best_of<T>(runs: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..runs {
        let t = Instant::now();
        let v = f();
        best = best.min(t.elapsed().as_secs_f64());
        out = Some(v);
    }
    (best, out.expect("at least one run"))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(720_000);
    let dir = tempfile::tempdir()?;
    let mut turn = CoordinatedTurn::example();
    turn.turn_rate_radps = 0.02f64.to_radians();
    let t0 = GpsTime::from_week_sow(2200, 100_000.0)?;
    println!(
        "generating {n} records at 200 Hz ({:.0} s)…",
        n as f64 / 200.0
    );
    let mut csv = String::with_capacity(n * 260);
    csv += syncal::io::nav::csv::CANONICAL_HEADER;
    csv.push('\n');
    let mut recs = Vec::with_capacity(n);
    for i in 0..n {
        let t = i as f64 / 200.0;
        let s = turn.state(t);
        let (p, v, a, w) = (s.position, s.velocity_ned_mps, s.attitude, s.gyro_radps);
        csv += &syncal::io::nav::csv::canonical_row(t0.plus_seconds(t).unwrap(), &p, &v, &a, &w);
        csv.push('\n');
        recs.push(SbetRecord::from_nav(
            t0.plus_seconds(t).unwrap().seconds_of_week(),
            &p,
            &v,
            &a,
            0.01,
            [0.0; 3],
            [w[0], w[1], w[2]],
        ));
    }
    let csv_path = dir.path().join("log.csv");
    let sbet_path = dir.path().join("log.out");
    std::fs::write(&csv_path, &csv)?;
    std::fs::write(&sbet_path, sbet::encode(&recs))?;
    drop(csv);
    let mb = |p: &Path| {
        std::fs::metadata(p)
            .map(|m| m.len() as f64 / 1e6)
            .unwrap_or(0.0)
    };
    println!(
        "CSV  {:.1} MB, SBET {:.1} MB\n",
        mb(&csv_path),
        mb(&sbet_path)
    );

    let runs = 3;
    let (raw_sbet, _) = best_of(runs, || std::fs::read(&sbet_path).map(|b| b.len()));
    let (sbet_s, traj) = best_of(runs, || sbet::read_trajectory(&sbet_path, 2200));
    let traj = traj?;
    let (raw_csv, _) = best_of(runs, || std::fs::read(&csv_path).map(|b| b.len()));
    let (polars_s, df) = best_of(runs, || {
        use polars::prelude::*;
        CsvReadOptions::default()
            .with_has_header(true)
            .try_into_reader_with_file_path(Some(csv_path.clone()))
            .and_then(|r| r.finish())
    });
    let df = df?;
    let (csv_s, traj_csv) = best_of(runs, || read_trajectory(&csv_path, &CsvOptions::default()));
    let traj_csv = traj_csv?;
    assert_eq!(traj_csv.len(), n);
    assert_eq!(df.height(), n);

    let (val_s, _) = best_of(runs, || validate(&traj, &Limits::default()));
    let n_exp = 3600;
    let (interp_s, _) = best_of(runs, || -> Result<usize, syncal::Error> {
        let it = Interpolator::new(&traj, 1.0, AttitudeMethod::GyroHermite)?;
        let span = traj.t_s[traj.len() - 1];
        Ok((0..n_exp)
            .filter(|k| it.at(span * (*k as f64 + 0.5) / n_exp as f64).is_ok())
            .count())
    });
    let rate = |s: f64| n as f64 / s / 1e6;
    println!("{:<44} {:>10} {:>14}", "step", "time (s)", "M records/s");
    println!(
        "{:<44} {:>10.4} {:>14.2}",
        "raw read of the SBET bytes",
        raw_sbet,
        rate(raw_sbet)
    );
    println!(
        "{:<44} {:>10.4} {:>14.2}",
        "SBET → validated-ready trajectory",
        sbet_s,
        rate(sbet_s)
    );
    println!(
        "{:<44} {:>10.4} {:>14.2}",
        "raw read of the CSV bytes",
        raw_csv,
        rate(raw_csv)
    );
    println!(
        "{:<44} {:>10.4} {:>14.2}",
        "polars' own CSV read (all columns, inferred)",
        polars_s,
        rate(polars_s)
    );
    println!(
        "{:<44} {:>10.4} {:>14.2}",
        "syncal CSV → trajectory (exact times)",
        csv_s,
        rate(csv_s)
    );
    println!("{:<44} {:>10.4} {:>14.2}", "validation", val_s, rate(val_s));
    println!(
        "{:<44} {:>10.4} {:>14.2}",
        format!("interpolation setup + {n_exp} exposures"),
        interp_s,
        rate(interp_s)
    );
    println!("\nCSV reader / polars' own read: {:.2}×", csv_s / polars_s);
    // Keep the compiler from dropping the conversions.
    let p = traj.position[n / 2];
    let _ = ned_from_ecef(p.lat_rad, p.lon_rad) * geodetic_to_ecef(&p);
    Ok(())
}
