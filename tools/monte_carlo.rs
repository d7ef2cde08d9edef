//! Monte Carlo of the time offset: N simulated blocks (different seeds) of paper test D
//! (spatio-temporal, one shift per block) and test E (per strip, speed changes at strip
//! ends), adjusted; prints the empirical spread of Δt next to the mean σ_Δt.
//!
//! Run: `cargo run --release --example monte_carlo [-- RUNS]` (default 100).

use syncal::block::adjust_file;
use syncal::io::project::{ControlModel, Project, ShiftModel};
use syncal::simulate::{apply_overrides, write_project, Mission, SimConfig};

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
        let mut err = Vec::new();
        let mut sig = Vec::new();
        for k in 0..runs {
            let cfg = apply_overrides(
                &SimConfig::preset(preset).ok_or("preset")?,
                None,
                &[format!("seed={}", 5000 + k), "rate_hz=5".into()],
            )?;
            let m = Mission::simulate(&cfg)?;
            let dir = tempfile::tempdir()?;
            let w = write_project(&m, dir.path())?;
            let mut p = Project::load(&w.project)?;
            p.adjustment.control = ControlModel::SpatioTemporalAbsolute;
            p.adjustment.shift = shift;
            let path = dir.path().join("mc.toml");
            std::fs::write(&path, p.to_toml()?)?;
            let o = adjust_file(&path, &mut |_| {})?;
            err.push(o.dt_ms.ok_or("no dt")? - cfg.dt_ms);
            sig.push(o.sigma_dt_ms.ok_or("no sigma")?);
        }
        let n = runs as f64;
        let mean = err.iter().sum::<f64>() / n;
        let sd = (err.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let ms = sig.iter().sum::<f64>() / n;
        println!(
            "test {test}: {runs} runs, mean Δt error {mean:+.4} ms (± {:.4}), empirical spread {sd:.4} ms, mean σ_Δt {ms:.4} ms, ratio {:.3}",
            sd / n.sqrt(),
            sd / ms
        );
    }
    Ok(())
}
