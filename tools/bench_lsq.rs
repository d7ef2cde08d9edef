//! Bundle-adjustment-shaped benchmark of the least-squares engine.
//!
//! Cameras (6-parameter exterior orientations) on a grid at 1200 m with c = 150 mm,
//! each sharing points with ≈ 20 neighbours; ground points seen in 3–10 cameras
//! (eliminated by the Schur complement); ≈ 300 image observations per camera; a
//! GNSS-like prior on every projection centre fixes the datum. Starting values are
//! perturbed from the truth.
//!
//! Run: `cargo run --release --example bench_lsq -- CAMERAS [ITERATIONS] [--no-stats] [--export FILE]`
//! (e.g. 1000, 10000). Prints the time per iteration, the σ/reliability pass and the
//! peak resident memory; asserts nothing about time. `--export` writes the same problem
//! as text (cameras, points, observations) for an outside solver.

use std::sync::Arc;
use std::time::Instant;
use syncal::adjust::{reliability, solve, Covariance, LinearSolver, Noise, Problem, SolverOptions};
use syncal::model::collinearity::Collinearity;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.next().max(1e-300), self.next());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|v| v.parse::<f64>().ok())
            })
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let n_cam: usize = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(1000);
    let iters: usize = args
        .get(2)
        .filter(|s| !s.starts_with("--"))
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(3);
    let stats = !args.iter().any(|a| a == "--no-stats");
    let export = args
        .iter()
        .position(|a| a == "--export")
        .and_then(|i| args.get(i + 1))
        .cloned();
    let mut text = String::new();
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let t0 = Instant::now();

    // Cameras on a grid: 60 % forward / 60 % side overlap of a 230 mm frame at 1:8000.
    let nx = (n_cam as f64).sqrt().ceil() as usize;
    let base = 0.4 * 0.23 * 8000.0; // ≈ 736 m
    let cams: Vec<[f64; 6]> = (0..n_cam)
        .map(|i| {
            let (ix, iy) = (i % nx, i / nx);
            [
                ix as f64 * base,
                iy as f64 * base,
                1200.0,
                0.01 * rng.normal(),
                0.01 * rng.normal(),
                0.02 * rng.normal(),
            ]
        })
        .collect();
    let mut prob = Problem::new();
    let cam_ids: Vec<_> = cams
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let start: Vec<f64> = c
                .iter()
                .enumerate()
                .map(|(k, v)| {
                    v + if k < 3 {
                        0.3 * rng.normal()
                    } else {
                        2e-4 * rng.normal()
                    }
                })
                .collect();
            if export.is_some() {
                text += &format!(
                    "C {}\n",
                    start
                        .iter()
                        .chain(cams[i].iter())
                        .map(|v| format!("{v:.17e}"))
                        .collect::<Vec<_>>()
                        .join(" ")
                );
            }
            prob.add_block(format!("image {i}"), &start)
        })
        .collect::<Result<_, _>>()?;
    for (id, c) in cam_ids.iter().zip(&cams) {
        prob.add_prior(
            *id,
            c,
            &Noise::Sigmas(vec![0.05, 0.05, 0.07, 1.0, 1.0, 1.0]),
        )?;
    }
    // Points: ≈ 300 observations per camera, 3–10 rays each (mean 6.5).
    let n_obs_target = 300 * n_cam / 2; // image points (2 observations each)
    let mut n_img = 0usize;
    let mut n_pts = 0usize;
    let half = 1.5 * base;
    while n_img < n_obs_target {
        let rays = 3 + (rng.next() * 8.0) as usize;
        let c0 = (rng.next() * n_cam as f64) as usize % n_cam;
        let p = [
            cams[c0][0] + (rng.next() - 0.5) * base,
            cams[c0][1] + (rng.next() - 0.5) * base,
            20.0 * rng.normal(),
        ];
        // The `rays` nearest cameras within ±1.5 bases (a 5 × 5 neighbourhood).
        let (cx, cy) = (c0 % nx, c0 / nx);
        let mut near: Vec<(f64, usize)> = Vec::new();
        for dy in -2i64..=2 {
            for dx in -2i64..=2 {
                let (x, y) = (cx as i64 + dx, cy as i64 + dy);
                if x < 0 || y < 0 || x as usize >= nx {
                    continue;
                }
                let j = y as usize * nx + x as usize;
                if j >= n_cam {
                    continue;
                }
                let d = (cams[j][0] - p[0]).abs().max((cams[j][1] - p[1]).abs());
                if d <= half {
                    near.push((d + 1e-3 * rng.next(), j));
                }
            }
        }
        near.sort_by(|a, b| a.0.total_cmp(&b.0));
        near.truncate(rays);
        if near.len() < 3 {
            continue;
        }
        let start = [
            p[0] + 0.5 * rng.normal(),
            p[1] + 0.5 * rng.normal(),
            p[2] + 1.0 * rng.normal(),
        ];
        let pid = prob.add_block(format!("point {n_pts}"), &start)?;
        if export.is_some() {
            text += &format!("P {:.17e} {:.17e} {:.17e}\n", start[0], start[1], start[2]);
        }
        prob.set_eliminable(pid, true)?;
        for &(_, j) in &near {
            let model = Collinearity {
                x_mm: 0.0,
                y_mm: 0.0,
                c_mm: 150.0,
                x0_mm: 0.0,
                y0_mm: 0.0,
            };
            let Some((x, y)) = model.project(&cams[j], &p) else {
                continue;
            };
            let obs = Collinearity {
                x_mm: x + 0.005 * rng.normal(),
                y_mm: y + 0.005 * rng.normal(),
                ..model
            };
            if export.is_some() {
                text += &format!("O {j} {n_pts} {:.17e} {:.17e}\n", obs.x_mm, obs.y_mm);
            }
            prob.add_residual(
                "image coordinates",
                n_img as u64,
                Arc::new(obs),
                &Noise::Sigmas(vec![0.005, 0.005]),
                &[cam_ids[j], pid],
            )?;
            n_img += 1;
        }
        n_pts += 1;
    }
    println!(
        "{n_cam} cameras, {n_pts} points, {n_img} image points ({} observations), built in {:.2} s",
        2 * n_img,
        t0.elapsed().as_secs_f64()
    );

    if let Some(path) = &export {
        std::fs::write(path, &text)?;
        println!("wrote the problem to {path}");
    }
    let opts = SolverOptions {
        max_iterations: iters,
        initial_lambda: 0.0,
        tol_step: 0.0,
        tol_cost: 0.0,
        tol_gradient: 0.0,
        linear_solver: LinearSolver::Schur,
    };
    let t = Instant::now();
    let mut stamps = vec![];
    let summary = solve(&mut prob, &opts, &mut |info| {
        stamps.push((
            info.iteration,
            t.elapsed().as_secs_f64(),
            info.cost,
            info.assemble_s,
            info.solve_s,
            info.evaluate_s,
        ));
    })?;
    let total = t.elapsed().as_secs_f64();
    let mut prev = 0.0;
    for (it, s, cost, a, f, e) in &stamps {
        println!(
            "  iteration {it}: cost {cost:.6e}, {:.3} s (assembly + Schur {a:.3}, factor + solve {f:.3}, evaluation {e:.3})",
            s - prev
        );
        prev = *s;
    }
    let per_iter = total / summary.iterations.max(1) as f64;
    println!(
        "solve: {} iterations in {total:.2} s ({per_iter:.3} s per iteration incl. setup), cost {:.4e} → {:.4e}",
        summary.iterations, summary.initial_cost, summary.final_cost
    );
    if stats {
        let t = Instant::now();
        let mut adj = Covariance::new(&prob, &opts)?;
        let t_fac = t.elapsed().as_secs_f64();
        let (obs, groups) = reliability(&prob, &mut adj, 4.13)?;
        let t_all = t.elapsed().as_secs_f64();
        println!(
            "σ/reliability pass: {t_all:.2} s ({:.1}× one iteration; factorisation {t_fac:.2} s), σ̂0 = {:.3}, r = {}, {} observations tested",
            t_all / per_iter,
            adj.sigma0,
            adj.redundancy,
            obs.len()
        );
        for g in groups {
            println!(
                "  group {:<20} n = {:>8}  σ̂0 = {:.3}  Σr = {:.1}",
                g.name, g.observations, g.sigma0, g.redundancy
            );
        }
    }
    println!("peak resident memory: {:.0} MB", peak_rss_mb());
    Ok(())
}
