//! The Monte Carlo of Δt shared by `monte_carlo` and `experiments`.

use syncal::block::adjust_file;
use syncal::io::project::{ControlModel, Project, ShiftModel};
use syncal::simulate::{apply_overrides, write_project, Mission, SimConfig};

/// Statistics of the time-offset errors over the runs.
pub struct McStats {
    pub mean_ms: f64,
    /// σ of the mean.
    pub mean_sigma_ms: f64,
    pub spread_ms: f64,
    pub mean_reported_sigma_ms: f64,
}

/// `runs` simulated blocks of `preset` (seeds 5000…), adjusted with spatio-temporal absolute
/// control and `shift`.
pub fn monte_carlo(
    preset: &str,
    shift: ShiftModel,
    runs: usize,
) -> Result<McStats, Box<dyn std::error::Error>> {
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
        err.push(o.dt_ms().ok_or("no dt")? - cfg.dt_ms);
        sig.push(o.sigma_dt_ms().ok_or("no sigma")?);
    }
    let n = runs as f64;
    let mean = err.iter().sum::<f64>() / n;
    let sd = (err.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    Ok(McStats {
        mean_ms: mean,
        mean_sigma_ms: sd / n.sqrt(),
        spread_ms: sd,
        mean_reported_sigma_ms: sig.iter().sum::<f64>() / n,
    })
}
