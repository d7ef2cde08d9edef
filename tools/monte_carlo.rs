//! Monte Carlo of the time offset: N simulated blocks (different seeds) of paper test D
//! (spatio-temporal, one shift per block) and test E (per strip, speed changes at strip
//! ends), adjusted; prints the empirical spread of Δt next to the mean σ_Δt.
//!
//! Run: `cargo run --release --example monte_carlo [-- RUNS]` (default 100).

#[path = "mc_common.rs"]
mod mc_common;

use syncal::io::project::ShiftModel;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let runs: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(100);
    for (test, preset, shift) in [
        ("D", "pavia", ShiftModel::Block),
        ("E", "pavia-nonconst", ShiftModel::Strip),
    ] {
        let s = mc_common::monte_carlo(preset, shift, runs)?;
        println!(
            "test {test}: {runs} runs, mean Δt error {:+.4} ms (± {:.4}), empirical spread {:.4} ms, mean σ_Δt {:.4} ms, ratio {:.3}",
            s.mean_ms,
            s.mean_sigma_ms,
            s.spread_ms,
            s.mean_reported_sigma_ms,
            s.spread_ms / s.mean_reported_sigma_ms
        );
    }
    Ok(())
}
