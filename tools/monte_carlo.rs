//! Monte Carlo of every calibration parameter: RUNS simulated Pavia blocks (seeds 5000…)
//! adjusted as paper test D (Δt, block shift, boresight), test C (Δt, a shift per strip,
//! boresight) and with the lever arm estimated (no shift); prints, per component, the
//! empirical spread of the error next to the σ the adjustment reported (docs/VALIDATION.md).
//!
//! Run: `cargo run --release --example monte_carlo [-- RUNS [RATE_HZ]]` (default 200 runs,
//! 10 Hz logs).

#[path = "mc_common.rs"]
mod mc_common;

use mc_common::{monte_carlo, table, Variant};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let runs: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(200);
    let rate_hz: f64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(10.0);
    let start = std::time::Instant::now();
    let variants = [Variant::d(), Variant::c(), Variant::lever()];
    let results = monte_carlo(&variants, runs, 5000, rate_hz, &|k| {
        if k % 10 == 0 {
            eprintln!("{k}/{runs} runs, {:.0} s", start.elapsed().as_secs_f64());
        }
    })?;
    print!("{}", table(&results));
    println!(
        "\n{runs} runs at {rate_hz} Hz in {:.0} s",
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
