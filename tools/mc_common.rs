//! The Monte Carlo shared by `monte_carlo`, `experiments` and the CI-sized test: simulated
//! blocks with different seeds, adjusted in given configurations; for every estimated
//! calibration component (Δt, each shift component, each boresight angle, the lever arm)
//! the empirical spread of its error next to the σ the adjustment reported.
//!
//! For a component c over N runs with errors e_k = ĉ_k − c_true and reported σ_k:
//! spread = sd(e), σ = √(mean σ_k²), ratio = spread / σ (1 when the σ's are right), bias =
//! mean(e) with its σ sd(e)/√N. Components of the same kind and axis owned by different
//! strips (shifts per strip) are pooled as normalised errors e/σ.

#![allow(dead_code)]

use std::collections::BTreeMap;
use syncal::block::outcome::ComponentKind;
use syncal::block::project::{ControlModel, Project, ShiftModel};
use syncal::block::Outcome;
use syncal::simulate::{apply_overrides, write_project, Mission, SimConfig};

/// One adjustment configuration of a simulated block.
#[derive(Clone, Debug)]
pub struct Variant {
    pub name: &'static str,
    /// Simulator presets and overrides (`key=value`).
    pub preset: &'static str,
    pub overrides: Vec<String>,
    pub control: ControlModel,
    pub shift: ShiftModel,
    pub estimate_lever_arm: bool,
}

impl Variant {
    /// Paper test D: spatio-temporal, one shift per block (Δt, shift, boresight).
    pub fn d() -> Variant {
        Variant {
            name: "D (spatio-temporal, shift per block)",
            preset: "pavia",
            overrides: Vec::new(),
            control: ControlModel::SpatioTemporalAbsolute,
            shift: ShiftModel::Block,
            estimate_lever_arm: false,
        }
    }
    /// Paper test C: spatio-temporal, one shift per strip.
    pub fn c() -> Variant {
        Variant {
            name: "C (spatio-temporal, shift per strip)",
            shift: ShiftModel::Strip,
            ..Variant::d()
        }
    }
    /// Lever arm estimated with no GPS shift (a vertical lever arm and a vertical shift
    /// are not separable): simulated without a shift.
    pub fn lever() -> Variant {
        Variant {
            name: "L (spatio-temporal, lever arm, no shift)",
            overrides: vec!["shift_m=[0.0, 0.0, 0.0]".into()],
            shift: ShiftModel::None,
            estimate_lever_arm: true,
            ..Variant::d()
        }
    }
}

/// Errors and σ's of one component over the runs.
#[derive(Clone, Debug, Default)]
pub struct Samples {
    pub unit: String,
    pub errors: Vec<f64>,
    pub sigmas: Vec<f64>,
}

/// Statistics of one component.
#[derive(Clone, Debug)]
pub struct Stats {
    pub name: String,
    pub unit: String,
    pub n: usize,
    pub bias: f64,
    pub bias_sigma: f64,
    pub spread: f64,
    pub sigma: f64,
    /// spread / σ (for pooled components: sd of e/σ).
    pub ratio: f64,
    /// Σ (e/σ)² over the runs: pooled over components, a test of the reported σ's as a
    /// whole (its mean is 1 when they are right, 1/1.4² or 1/0.6² when 40 % off).
    pub sum_z2: f64,
}

fn sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (mean, var.sqrt())
}

impl Samples {
    fn stats(&self, name: &str, pooled: bool) -> Stats {
        let n = self.errors.len();
        let (bias, spread) = sd(&self.errors);
        let sigma = (self.sigmas.iter().map(|s| s * s).sum::<f64>() / n as f64).sqrt();
        let ratio = if pooled {
            let z: Vec<f64> = self
                .errors
                .iter()
                .zip(&self.sigmas)
                .map(|(e, s)| e / s)
                .collect();
            sd(&z).1
        } else {
            spread / sigma
        };
        Stats {
            name: name.into(),
            unit: self.unit.clone(),
            n,
            bias,
            bias_sigma: spread / (n as f64).sqrt(),
            spread,
            sigma,
            ratio,
            sum_z2: self
                .errors
                .iter()
                .zip(&self.sigmas)
                .map(|(e, s)| (e / s).powi(2))
                .sum(),
        }
    }
}

/// The truth of a component, in the unit the outcome reports it.
fn truth(cfg: &SimConfig, kind: ComponentKind, axis: usize) -> Option<f64> {
    match kind {
        ComponentKind::Dt => Some(cfg.dt_ms),
        ComponentKind::Shift => cfg.shift_m.get(axis).copied(),
        ComponentKind::Boresight => cfg.boresight_deg.get(axis).map(|d| d * 1e3),
        ComponentKind::LeverArm => cfg.lever_arm_m.get(axis).copied(),
        _ => None,
    }
}

const AXES: [&str; 3] = ["E", "N", "U"];
const ANGLES: [&str; 3] = ["ω", "φ", "κ"];
const XYZ: [&str; 3] = ["x", "y", "z"];

/// The name a component is pooled under (strip shifts of one axis together).
fn pooled_name(kind: ComponentKind, axis: usize, owner: &str) -> (String, bool) {
    match kind {
        ComponentKind::Dt if owner == "block" => ("Δt".into(), false),
        ComponentKind::Dt => ("Δt per strip".into(), true),
        ComponentKind::Shift if owner == "block" => (format!("shift {}", AXES[axis]), false),
        ComponentKind::Shift => (format!("strip shifts {}", AXES[axis]), true),
        ComponentKind::Boresight => (format!("boresight {}", ANGLES[axis]), false),
        ComponentKind::LeverArm => (format!("lever arm {}", XYZ[axis]), false),
        _ => (format!("{kind:?} {axis}"), false),
    }
}

/// One outcome's calibration errors: (pooled name, unit, error, σ).
type Errors = Vec<((String, bool), String, f64, f64)>;

/// A variant's name and the statistics of each of its components.
pub type VariantStats = (String, Vec<Stats>);

fn errors(cfg: &SimConfig, o: &Outcome) -> Errors {
    o.calibration_components
        .iter()
        .filter_map(|c| {
            let t = truth(cfg, c.kind, c.axis)?;
            Some((
                pooled_name(c.kind, c.axis, &c.owner),
                c.unit.clone(),
                c.value - t,
                c.sigma,
            ))
        })
        .collect()
}

/// Run `k` of every variant; variants with the same simulation share it.
fn one_run(variants: &[Variant], seed: u64, rate_hz: f64) -> Result<Vec<Errors>, String> {
    let e = |e: &dyn std::fmt::Display| e.to_string();
    let mut sims: BTreeMap<
        (String, Vec<String>),
        (SimConfig, tempfile::TempDir, std::path::PathBuf),
    > = BTreeMap::new();
    let mut out = Vec::with_capacity(variants.len());
    for v in variants {
        let key = (v.preset.to_string(), v.overrides.clone());
        if !sims.contains_key(&key) {
            let mut over = vec![format!("seed={seed}"), format!("rate_hz={rate_hz}")];
            over.extend(v.overrides.iter().cloned());
            let base = SimConfig::preset(v.preset).ok_or("preset")?;
            let cfg = apply_overrides(&base, None, &over).map_err(|x| e(&x))?;
            let m = Mission::simulate(&cfg)?;
            let dir = tempfile::tempdir().map_err(|x| e(&x))?;
            let w = write_project(&m, dir.path()).map_err(|x| e(&x))?;
            sims.insert(key.clone(), (cfg, dir, w.project));
        }
        let (cfg, dir, project) = &sims[&key];
        let mut p = Project::load(project).map_err(|x| e(&x))?;
        p.adjustment.control = v.control;
        p.adjustment.shift = v.shift;
        p.adjustment.estimate_lever_arm = v.estimate_lever_arm;
        let path = dir.path().join(format!("mc{}.toml", out.len()));
        std::fs::write(&path, p.to_toml().map_err(|x| e(&x))?).map_err(|x| e(&x))?;
        let o = syncal::io::project::block::adjust_file(&path, &mut |_| {}).map_err(|x| e(&x))?;
        out.push(errors(cfg, &o));
    }
    Ok(out)
}

/// Simulates `runs` blocks (seeds `seed0`…) for each variant at `rate_hz`, adjusts them
/// (runs in parallel) and returns each variant's component statistics.
pub fn monte_carlo(
    variants: &[Variant],
    runs: usize,
    seed0: u64,
    rate_hz: f64,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<VariantStats>, Box<dyn std::error::Error>> {
    use rayon::prelude::*;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let per_run: Vec<Vec<Errors>> = (0..runs)
        .into_par_iter()
        .map(|k| {
            let r = one_run(variants, seed0 + k as u64, rate_hz);
            progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
            r
        })
        .collect::<Result<_, String>>()?;
    let mut acc: Vec<BTreeMap<(String, bool), Samples>> = vec![BTreeMap::new(); variants.len()];
    for run in per_run {
        for (a, errs) in acc.iter_mut().zip(run) {
            for (key, unit, err, sigma) in errs {
                let s = a.entry(key).or_default();
                s.unit = unit;
                s.errors.push(err);
                s.sigmas.push(sigma);
            }
        }
    }
    Ok(variants
        .iter()
        .zip(acc)
        .map(|(v, a)| {
            let stats = a
                .iter()
                .map(|((name, pooled), s)| s.stats(name, *pooled))
                .collect();
            (v.name.to_string(), stats)
        })
        .collect())
}

/// A Markdown table of the statistics.
pub fn table(results: &[(String, Vec<Stats>)]) -> String {
    let mut s = String::from(
        "| configuration | component | unit | runs | mean error ± σ of mean | spread | σ (rms reported) | spread/σ |\n|---|---|---|---|---|---|---|---|\n",
    );
    for (name, stats) in results {
        for st in stats {
            s += &format!(
                "| {name} | {} | {} | {} | {:+.4} ± {:.4} | {:.4} | {:.4} | {:.3} |\n",
                st.name, st.unit, st.n, st.bias, st.bias_sigma, st.spread, st.sigma, st.ratio
            );
        }
    }
    s
}
