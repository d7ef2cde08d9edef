//! The least-squares engine against analytic and dense references.

use nalgebra::{DMatrix, DVector};
use std::sync::Arc;
use syncal::adjust::{
    adjust_with_snooping, check_jacobians, solve, AdjustError, Covariance, LinearSolver, Loss,
    Model, Noise, ParamId, Problem, SnoopingOptions, SolverOptions, SubsetManifold,
};

/// e = a + b x − y.
struct Line {
    x: f64,
    y: f64,
}
impl Model for Line {
    fn residual_count(&self) -> usize {
        1
    }
    fn parameter_sizes(&self) -> &[usize] {
        &[2]
    }
    fn evaluate(&self, p: &[&[f64]], r: &mut [f64], j: Option<&mut [f64]>) {
        r[0] = p[0][0] + p[0][1] * self.x - self.y;
        if let Some(j) = j {
            j[0] = 1.0;
            j[1] = self.x;
        }
    }
}

fn quiet() -> impl FnMut(&syncal::adjust::IterationInfo) {
    |_| {}
}

/// Adjusts with data snooping at the default options.
fn snoop(prob: &mut Problem) -> syncal::adjust::Snooped {
    adjust_with_snooping(
        prob,
        &SolverOptions::default(),
        Some(&SnoopingOptions::default()),
        &mut quiet(),
    )
    .unwrap()
}

/// Deterministic pseudo-noise in [−1, 1].
fn noise(i: usize) -> f64 {
    let v = ((i as f64 + 1.0) * 12.9898).sin() * 43758.5453;
    2.0 * (v - v.floor()) - 1.0
}

#[test]
fn linear_regression_matches_its_analytic_solution_and_covariance() {
    let n = 25;
    let (a0, b0) = (1.5, -0.3);
    let mut prob = Problem::new();
    let ab = prob.add_block("line", &[0.0, 0.0]).unwrap();
    let mut rows = vec![];
    for i in 0..n {
        let x = i as f64 * 0.4;
        let s = 0.01 * (1.0 + (i % 3) as f64);
        let y = a0 + b0 * x + s * noise(i);
        rows.push((x, y, s));
        prob.add_residual(
            "obs",
            i as u64,
            Arc::new(Line { x, y }),
            &Noise::Sigmas(vec![s]),
            &[ab],
        )
        .unwrap();
    }
    let summary = solve(&mut prob, &SolverOptions::default(), &mut quiet()).unwrap();
    assert!(summary.converged(), "{summary:?}");
    // Analytic weighted least squares.
    let mut nm = DMatrix::<f64>::zeros(2, 2);
    let mut rhs = DVector::<f64>::zeros(2);
    for &(x, y, s) in &rows {
        let w = 1.0 / (s * s);
        nm[(0, 0)] += w;
        nm[(0, 1)] += w * x;
        nm[(1, 0)] += w * x;
        nm[(1, 1)] += w * x * x;
        rhs[0] += w * y;
        rhs[1] += w * x * y;
    }
    let q = nm.clone().try_inverse().unwrap();
    let sol = &q * &rhs;
    let v = prob.values(ab);
    assert!(
        (v[0] - sol[0]).abs() < 1e-12 && (v[1] - sol[1]).abs() < 1e-12,
        "{v:?} vs {sol:?}: {summary:?}"
    );
    let vtpv: f64 = rows
        .iter()
        .map(|&(x, y, s)| ((sol[0] + sol[1] * x - y) / s).powi(2))
        .sum();
    let mut adj = Covariance::new(&prob, &SolverOptions::default()).unwrap();
    assert_eq!(adj.redundancy, n - 2);
    assert!((adj.sigma0 - (vtpv / (n - 2) as f64).sqrt()).abs() < 1e-12);
    let qe = adj.cofactor(&prob, ab, ab).unwrap();
    for i in 0..2 {
        for j in 0..2 {
            assert!(
                (qe[i * 2 + j] - q[(i, j)]).abs() < 1e-12 * q[(i, i)].abs().max(1.0),
                "Q[{i}{j}]"
            );
        }
    }
}

/// Range and bearing from a 2-D station (x, y, θ) with a shared range bias to a landmark (x, y).
struct RangeBearing {
    range: f64,
    bearing: f64,
}
impl Model for RangeBearing {
    fn residual_count(&self) -> usize {
        2
    }
    fn parameter_sizes(&self) -> &[usize] {
        &[3, 2, 1]
    }
    fn evaluate(&self, p: &[&[f64]], r: &mut [f64], j: Option<&mut [f64]>) {
        let (s, l, b) = (p[0], p[1], p[2]);
        let dx = l[0] - s[0];
        let dy = l[1] - s[1];
        let d2 = dx * dx + dy * dy;
        let d = d2.sqrt();
        r[0] = d + b[0] - self.range;
        let mut ang = dy.atan2(dx) - s[2] - self.bearing;
        ang = (ang + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
            - std::f64::consts::PI;
        r[1] = ang;
        if let Some(j) = j {
            let mut bl = syncal::adjust::split_jacobians(j, 2, &[3, 2, 1]);
            let (js, jl) = bl.split_at_mut(1);
            let (jl, jb) = jl.split_at_mut(1);
            let (js, jl, jb) = (&mut js[0], &mut jl[0], &mut jb[0]);
            js.copy_from_slice(&[-dx / d, -dy / d, 0.0, dy / d2, -dx / d2, -1.0]);
            jl.copy_from_slice(&[dx / d, dy / d, -dy / d2, dx / d2]);
            jb.copy_from_slice(&[1.0, 0.0]);
        }
    }
}

struct Net {
    prob: Problem,
    stations: Vec<ParamId>,
    landmarks: Vec<ParamId>,
    bias: ParamId,
}

impl Net {
    /// Every block: the stations, the landmarks, the bias (the dense reference's order).
    fn ids(&self) -> Vec<ParamId> {
        let mut ids = self.stations.clone();
        ids.extend(&self.landmarks);
        ids.push(self.bias);
        ids
    }
}

/// 4 stations, 12 landmarks, a range bias; station 0 held by a tight prior, station 1's
/// heading by a prior (datum); starting values perturbed from the truth.
fn network(with_datum: bool, blunder: Option<usize>) -> Net {
    network_in_order(with_datum, blunder, false)
}

/// [`network`] with its observations added landmark by landmark instead of station by
/// station, and its landmarks created in reverse (the same observations and tags).
fn network_in_order(with_datum: bool, blunder: Option<usize>, landmark_major: bool) -> Net {
    let mut prob = Problem::new();
    let st_true = [
        [0.0, 0.0, 0.1],
        [40.0, 5.0, 1.2],
        [35.0, 45.0, -2.0],
        [-5.0, 38.0, 2.9],
    ];
    let lm_true: Vec<[f64; 2]> = (0..12)
        .map(|i| {
            [
                5.0 + 30.0 * noise(i).abs() + (i % 4) as f64,
                5.0 + 30.0 * noise(i + 50).abs() + (i / 4) as f64,
            ]
        })
        .collect();
    let bias_true = 0.3;
    let stations: Vec<ParamId> = st_true
        .iter()
        .enumerate()
        .map(|(i, s)| {
            prob.add_block(
                format!("station {i}"),
                &[
                    s[0] + 0.5 * noise(i + 100),
                    s[1] - 0.4 * noise(i + 101),
                    s[2] + 0.02,
                ],
            )
            .unwrap()
        })
        .collect();
    let mut landmarks: Vec<Option<ParamId>> = vec![None; lm_true.len()];
    let mut creation: Vec<usize> = (0..lm_true.len()).collect();
    if landmark_major {
        creation.reverse();
    }
    for i in creation {
        let l = lm_true[i];
        let id = prob
            .add_block(
                format!("landmark {i}"),
                &[l[0] + 0.7 * noise(i + 200), l[1] + 0.6 * noise(i + 300)],
            )
            .unwrap();
        prob.set_eliminable(id, true).unwrap();
        landmarks[i] = Some(id);
    }
    let landmarks: Vec<ParamId> = landmarks.into_iter().map(Option::unwrap).collect();
    let bias = prob.add_block("range bias", &[0.0]).unwrap();
    // Observation k of station si and landmark li, numbered station by station.
    let mut seen = vec![];
    for si in 0..st_true.len() {
        for li in 0..lm_true.len() {
            if (si + li) % 4 != 3 {
                // not every station sees every landmark
                seen.push((si, li, seen.len()));
            }
        }
    }
    if landmark_major {
        seen.sort_by_key(|&(si, li, _)| (li, si));
    }
    for (si, li, k) in seen {
        let (s, l) = (&st_true[si], &lm_true[li]);
        let dx = l[0] - s[0];
        let dy = l[1] - s[1];
        let mut range = (dx * dx + dy * dy).sqrt() + bias_true + 0.01 * noise(k);
        if blunder == Some(k) {
            range += 0.15;
        }
        let bearing = dy.atan2(dx) - s[2] + 0.001 * noise(k + 7);
        prob.add_residual(
            "range-bearing",
            k as u64,
            Arc::new(RangeBearing { range, bearing }),
            &Noise::Sigmas(vec![0.01, 0.001]),
            &[stations[si], landmarks[li], bias],
        )
        .unwrap();
    }
    if with_datum {
        prob.add_prior(
            stations[0],
            &st_true[0],
            &Noise::Sigmas(vec![1e-3, 1e-3, 1e-4]),
        )
        .unwrap();
        // Scale is fixed by the ranges; orientation and position by station 0.
    }
    Net {
        prob,
        stations,
        landmarks,
        bias,
    }
}

/// Dense Gauss–Newton on the same models (independent of the engine's assembly).
fn dense_reference(prob: &Problem) -> (DVector<f64>, f64, DMatrix<f64>) {
    let nb = prob.blocks().len();
    let offs: Vec<usize> = (0..nb)
        .scan(0, |o, i| {
            let r = *o;
            *o += prob.blocks()[i].size();
            Some(r)
        })
        .collect();
    let n: usize = prob.blocks().iter().map(|b| b.size()).sum();
    let mut x = DVector::from_iterator(n, prob.blocks().iter().flat_map(|b| b.values.clone()));
    let nobs: usize = prob
        .residual_blocks()
        .iter()
        .map(|r| r.model.residual_count())
        .sum();
    let build = |x: &DVector<f64>| {
        let mut jm = DMatrix::<f64>::zeros(nobs, n);
        let mut ev = DVector::<f64>::zeros(nobs);
        let mut row = 0;
        for r in prob.residual_blocks() {
            let m = r.model.residual_count();
            let params: Vec<Vec<f64>> = r
                .params
                .iter()
                .map(|p| {
                    x.rows(offs[p.0], prob.blocks()[p.0].size())
                        .iter()
                        .cloned()
                        .collect()
                })
                .collect();
            let refs: Vec<&[f64]> = params.iter().map(|v| v.as_slice()).collect();
            let total: usize = params.iter().map(|v| v.len()).sum();
            let mut e = vec![0.0; m];
            let mut jb = vec![0.0; m * total];
            r.model.evaluate(&refs, &mut e, Some(&mut jb));
            // Sigmas from the test's own construction: ranges 0.01, bearings 0.001, priors as added.
            let sig: Vec<f64> = match r.tag {
                _ if m == 2 => vec![0.01, 0.001],
                _ => vec![1e-3, 1e-3, 1e-4],
            };
            let mut o = 0;
            for p in &r.params {
                let s = prob.blocks()[p.0].size();
                for i in 0..m {
                    for c in 0..s {
                        jm[(row + i, offs[p.0] + c)] = jb[o + i * s + c] / sig[i];
                    }
                }
                o += m * s;
            }
            for i in 0..m {
                ev[row + i] = e[i] / sig[i];
            }
            row += m;
        }
        (jm, ev)
    };
    for _ in 0..30 {
        let (jm, ev) = build(&x);
        let nm = jm.transpose() * &jm;
        let dx = nm
            .clone()
            .cholesky()
            .unwrap()
            .solve(&(-(jm.transpose() * &ev)));
        x += dx;
    }
    let (jm, ev) = build(&x);
    let q = (jm.transpose() * &jm).try_inverse().unwrap();
    let s0 = (ev.norm_squared() / (nobs - n) as f64).sqrt();
    (x, s0, q)
}

#[test]
fn nonlinear_network_matches_a_dense_reference_and_schur_equals_plain() {
    let reference = {
        let net = network(true, None);
        dense_reference(&net.prob)
    };
    let mut results = vec![];
    for solver in [LinearSolver::Schur, LinearSolver::Plain] {
        let mut net = network(true, None);
        let opts = SolverOptions {
            linear_solver: solver,
            ..Default::default()
        };
        let summary = solve(&mut net.prob, &opts, &mut quiet()).unwrap();
        assert!(summary.converged(), "{solver:?}: {summary:?}");
        assert_eq!(summary.schur, solver == LinearSolver::Schur);
        let mut adj = Covariance::new(&net.prob, &opts).unwrap();
        let ids = net.ids();
        let mut q = vec![];
        for &a in &ids {
            for &b in &ids {
                q.push(adj.cofactor(&net.prob, a, b).unwrap());
            }
        }
        let x: Vec<f64> = ids
            .iter()
            .flat_map(|&i| net.prob.values(i).to_vec())
            .collect();
        results.push((x, adj.sigma0, q, ids));
    }
    let (xr, s0r, qr) = reference;
    for (x, s0, q, ids) in &results {
        // Block order of the dense reference is the problem's (stations, landmarks, bias).
        for (i, v) in x.iter().enumerate() {
            assert!(
                (v - xr[i]).abs() <= 1e-9 * xr[i].abs().max(1.0),
                "x[{i}] {v} vs {}",
                xr[i]
            );
        }
        assert!(((s0 - s0r) / s0r).abs() < 1e-9, "σ0 {s0} vs {s0r}");
        let sizes: Vec<usize> = ids.iter().map(|_| 0).collect();
        let _ = sizes;
        let offs = [
            0usize, 3, 6, 9, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30, 32, 34, 36,
        ];
        let size = |k: usize| {
            if k < 4 {
                3
            } else if k < 16 {
                2
            } else {
                1
            }
        };
        let mut k = 0;
        for a in 0..17 {
            for b in 0..17 {
                let blk = &q[k];
                k += 1;
                for r in 0..size(a) {
                    for c in 0..size(b) {
                        let want = qr[(offs[a] + r, offs[b] + c)];
                        let scale = (qr[(offs[a] + r, offs[a] + r)]
                            * qr[(offs[b] + c, offs[b] + c)])
                            .sqrt();
                        let got = blk[r * size(b) + c];
                        assert!(
                            (got - want).abs() <= 1e-9 * scale,
                            "Q[{a},{b}]({r},{c}) {got} vs {want}"
                        );
                    }
                }
            }
        }
    }
    // Schur and plain agree with each other too.
    for (a, b) in results[0].0.iter().zip(&results[1].0) {
        assert!((a - b).abs() < 1e-10 * a.abs().max(1.0));
    }
}

#[test]
fn data_snooping_finds_the_planted_blunder_and_only_it() {
    let mut net = network(true, Some(17));
    let snooped = snoop(&mut net.prob);
    assert_eq!(snooped.rejected.len(), 1, "{:?}", snooped.rejected);
    assert_eq!(snooped.rejected[0].tag, 17);
    assert_eq!(
        snooped.rejected[0].component, 0,
        "the range, not the bearing"
    );
    assert!(snooped.rejected[0].standardized.abs() > 3.29);
    // After rejection nothing exceeds the critical value; Σ r_i = n − u.
    let max_w = snooped
        .observations
        .iter()
        .filter(|o| o.standardized.is_finite())
        .map(|o| o.standardized.abs())
        .fold(0.0, f64::max);
    assert!(max_w < 3.29, "{max_w}");
    let sum_r: f64 = snooped.observations.iter().map(|o| o.redundancy).sum();
    assert!(
        (sum_r - snooped.adjusted.redundancy as f64).abs() < 1e-8,
        "{sum_r}"
    );
    let g: f64 = snooped.groups.iter().map(|g| g.redundancy).sum();
    assert!((g - sum_r).abs() < 1e-9);
    // MDB of a range in metres is δ0 σ / √r.
    let o = snooped
        .observations
        .iter()
        .find(|o| o.component == 0)
        .unwrap();
    assert!((o.mdb - 4.13 * 0.01 / o.redundancy.sqrt()).abs() < 1e-12);
}

#[test]
fn rank_defects_are_errors_naming_the_blocks() {
    // No datum: translation and rotation of the whole network are free.
    let mut net = network(false, None);
    let e = solve(&mut net.prob, &SolverOptions::default(), &mut quiet()).unwrap_err();
    match &e {
        AdjustError::RankDefect { blocks, .. } => {
            assert!(blocks.iter().any(|b| b.starts_with("station")), "{e}");
        }
        other => panic!("expected a rank defect, got {other}"),
    }
    // Two blocks observed only through their sum.
    struct Sum;
    impl Model for Sum {
        fn residual_count(&self) -> usize {
            1
        }
        fn parameter_sizes(&self) -> &[usize] {
            &[1, 1]
        }
        fn evaluate(&self, p: &[&[f64]], r: &mut [f64], j: Option<&mut [f64]>) {
            r[0] = p[0][0] + p[1][0] - 1.0;
            if let Some(j) = j {
                j[0] = 1.0;
                j[1] = 1.0;
            }
        }
    }
    let mut prob = Problem::new();
    let a = prob.add_block("alpha", &[0.0]).unwrap();
    let b = prob.add_block("beta", &[0.0]).unwrap();
    let c = prob.add_block("gamma", &[0.0]).unwrap();
    prob.add_residual("sum", 0, Arc::new(Sum), &Noise::Sigmas(vec![1.0]), &[a, b])
        .unwrap();
    prob.add_residual("sum", 1, Arc::new(Sum), &Noise::Sigmas(vec![1.0]), &[a, b])
        .unwrap();
    prob.add_prior(c, &[2.0], &Noise::Sigmas(vec![1.0]))
        .unwrap();
    let e = solve(&mut prob, &SolverOptions::default(), &mut quiet()).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("alpha") && msg.contains("beta") && !msg.contains("gamma"),
        "{msg}"
    );
    // A block that nothing observes.
    let mut prob = Problem::new();
    let a = prob.add_block("seen", &[0.0]).unwrap();
    prob.add_block("unseen", &[0.0]).unwrap();
    prob.add_prior(a, &[1.0], &Noise::Sigmas(vec![1.0]))
        .unwrap();
    let e = solve(&mut prob, &SolverOptions::default(), &mut quiet())
        .unwrap_err()
        .to_string();
    assert!(e.contains("unseen") && !e.contains("seen,"), "{e}");
}

#[test]
fn a_point_seen_once_is_a_named_defect_on_the_schur_path() {
    let mut net = network(true, None);
    let lonely = net
        .prob
        .add_block("landmark lonely", &[10.0, 10.0])
        .unwrap();
    net.prob.set_eliminable(lonely, true).unwrap();
    struct Dist(f64);
    impl Model for Dist {
        fn residual_count(&self) -> usize {
            1
        }
        fn parameter_sizes(&self) -> &[usize] {
            &[3, 2]
        }
        fn evaluate(&self, p: &[&[f64]], r: &mut [f64], j: Option<&mut [f64]>) {
            let (dx, dy) = (p[1][0] - p[0][0], p[1][1] - p[0][1]);
            let d = (dx * dx + dy * dy).sqrt();
            r[0] = d - self.0;
            if let Some(j) = j {
                j.copy_from_slice(&[-dx / d, -dy / d, 0.0, dx / d, dy / d]);
            }
        }
    }
    net.prob
        .add_residual(
            "distance",
            999,
            Arc::new(Dist(14.0)),
            &Noise::Sigmas(vec![0.01]),
            &[net.stations[0], lonely],
        )
        .unwrap();
    let e = solve(&mut net.prob, &SolverOptions::default(), &mut quiet())
        .unwrap_err()
        .to_string();
    assert!(e.contains("landmark lonely"), "{e}");
}

/// A line fit with one blunder, the observations' group under `loss`.
fn fit_line_with_blunder(loss: Option<Loss>) -> Vec<f64> {
    let mut prob = Problem::new();
    let ab = prob.add_block("line", &[0.0, 0.0]).unwrap();
    for i in 0..30 {
        let x = i as f64;
        let mut y = 2.0 + 0.5 * x + 0.01 * noise(i);
        if i == 29 {
            y += 1.0;
        }
        prob.add_residual(
            "obs",
            i as u64,
            Arc::new(Line { x, y }),
            &Noise::Sigmas(vec![0.01]),
            &[ab],
        )
        .unwrap();
    }
    prob.set_loss("obs", loss).unwrap();
    let opts = SolverOptions {
        max_iterations: 100,
        ..Default::default()
    };
    solve(&mut prob, &opts, &mut |_| {}).unwrap();
    prob.values(ab).to_vec()
}

#[test]
fn robust_losses_of_a_group_resist_a_blunder() {
    let plain = fit_line_with_blunder(None);
    assert!(
        (plain[1] - 0.5).abs() > 5e-3,
        "the blunder pulls the plain fit: {plain:?}"
    );
    let huber = fit_line_with_blunder(Some(Loss::Huber { k: 1.345 }));
    assert!((huber[1] - 0.5).abs() < 1e-3, "Huber: {huber:?}");
    let cauchy = fit_line_with_blunder(Some(Loss::Cauchy { k: 2.0 }));
    assert!((cauchy[1] - 0.5).abs() < 1e-3, "Cauchy: {cauchy:?}");
    let mut prob = Problem::new();
    assert!(prob.set_loss("obs", Some(Loss::Huber { k: -1.0 })).is_err());
}

#[test]
fn a_model_given_blocks_of_other_sizes_is_refused_when_added() {
    let mut prob = Problem::new();
    let three = prob.add_block("three", &[0.0, 0.0, 0.0]).unwrap();
    let err = prob
        .add_residual(
            "obs",
            7,
            Arc::new(Line { x: 1.0, y: 2.0 }),
            &Noise::Sigmas(vec![0.1]),
            &[three],
        )
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("tag 7") && err.contains("'three' (3)") && err.contains("[2]"),
        "{err}"
    );
    let line = prob.add_block("line", &[0.0, 0.0]).unwrap();
    let err = prob
        .add_residual(
            "obs",
            8,
            Arc::new(Line { x: 1.0, y: 2.0 }),
            &Noise::Sigmas(vec![0.1]),
            &[line, three],
        )
        .unwrap_err()
        .to_string();
    assert!(err.contains("tag 8"), "{err}");
}

#[test]
fn subset_manifold_holds_components_constant() {
    let mut prob = Problem::new();
    let ab = prob.add_block("line", &[0.0, 0.7]).unwrap();
    prob.set_manifold(ab, Arc::new(SubsetManifold::new(2, &[1]).unwrap()))
        .unwrap();
    for i in 0..10 {
        let x = i as f64;
        prob.add_residual(
            "obs",
            i,
            Arc::new(Line {
                x,
                y: 1.0 + 0.5 * x,
            }),
            &Noise::Sigmas(vec![0.1]),
            &[ab],
        )
        .unwrap();
    }
    solve(&mut prob, &SolverOptions::default(), &mut |_| {}).unwrap();
    let v = prob.values(ab);
    assert_eq!(v[1], 0.7);
    // a absorbs the mean misfit: mean(y − 0.7 x) = 1 − 0.2 · 4.5.
    assert!((v[0] - (1.0 - 0.2 * 4.5)).abs() < 1e-12, "{v:?}");
    let mut adj = Covariance::new(&prob, &SolverOptions::default()).unwrap();
    assert_eq!(adj.unknowns, 1);
    assert_eq!(adj.sigmas(&prob, ab).unwrap().len(), 1);
}

#[test]
fn the_network_model_jacobians_pass_the_checker() {
    let m = RangeBearing {
        range: 10.0,
        bearing: 0.3,
    };
    let rep = check_jacobians(&m, &[&[1.0, -2.0, 0.4], &[7.0, 3.0], &[0.2]], 1e-6);
    assert!(rep.max_error < 1e-7, "{rep:?}");
}

#[test]
fn correlations_are_symmetric_with_unit_diagonal() {
    let mut net = network(true, None);
    solve(&mut net.prob, &SolverOptions::default(), &mut quiet()).unwrap();
    let mut adj = Covariance::new(&net.prob, &SolverOptions::default()).unwrap();
    let c = adj
        .correlations(&net.prob, &[net.bias, net.stations[2], net.landmarks[3]])
        .unwrap();
    assert_eq!(c.len(), 6);
    for (i, row) in c.iter().enumerate() {
        assert!((row[i] - 1.0).abs() < 1e-12);
        for (j, v) in row.iter().enumerate() {
            assert!((v - c[j][i]).abs() < 1e-12);
            assert!(v.abs() <= 1.0 + 1e-12);
        }
    }
}

/// Two observations of the line at x1, x2 with correlated errors.
struct LinePair {
    x: [f64; 2],
    y: [f64; 2],
}
impl Model for LinePair {
    fn residual_count(&self) -> usize {
        2
    }
    fn parameter_sizes(&self) -> &[usize] {
        &[2]
    }
    fn evaluate(&self, p: &[&[f64]], r: &mut [f64], j: Option<&mut [f64]>) {
        for (i, ri) in r.iter_mut().enumerate() {
            *ri = p[0][0] + p[0][1] * self.x[i] - self.y[i];
        }
        if let Some(j) = j {
            j.copy_from_slice(&[1.0, self.x[0], 1.0, self.x[1]]);
        }
    }
}

#[test]
fn full_covariance_noise_gives_the_generalised_least_squares_solution() {
    let cov = DMatrix::from_row_slice(2, 2, &[4e-4, 3e-4, 3e-4, 9e-4]);
    let p_block = cov.clone().try_inverse().unwrap();
    let mut prob = Problem::new();
    let ab = prob.add_block("line", &[0.0, 0.0]).unwrap();
    let mut nm = DMatrix::<f64>::zeros(2, 2);
    let mut rhs = DVector::<f64>::zeros(2);
    for k in 0..12 {
        let x = [k as f64, k as f64 + 0.5];
        let y = [
            1.0 + 0.2 * x[0] + 0.02 * noise(k),
            1.0 + 0.2 * x[1] + 0.03 * noise(k + 40),
        ];
        prob.add_residual(
            "pairs",
            k as u64,
            Arc::new(LinePair { x, y }),
            &Noise::Covariance(cov.clone()),
            &[ab],
        )
        .unwrap();
        let a = DMatrix::from_row_slice(2, 2, &[1.0, x[0], 1.0, x[1]]);
        nm += a.transpose() * &p_block * &a;
        rhs += a.transpose() * &p_block * DVector::from_column_slice(&y);
    }
    solve(&mut prob, &SolverOptions::default(), &mut quiet()).unwrap();
    let q = nm.try_inverse().unwrap();
    let sol = &q * rhs;
    let v = prob.values(ab);
    assert!(
        (v[0] - sol[0]).abs() < 1e-12 && (v[1] - sol[1]).abs() < 1e-12,
        "{v:?} vs {sol}"
    );
    let mut adj = Covariance::new(&prob, &SolverOptions::default()).unwrap();
    let qe = adj.cofactor(&prob, ab, ab).unwrap();
    for i in 0..2 {
        for j in 0..2 {
            assert!((qe[i * 2 + j] - q[(i, j)]).abs() < 1e-12 * q[(i, i)]);
        }
    }
}

#[test]
fn the_cofactor_of_a_linear_combination_matches_the_dense_reference() {
    // gᵀQg for a combination over landmarks (eliminated), a station and the bias (reduced),
    // against the dense inverse of the same problem.
    let net0 = network(true, None);
    let (_, _, q) = dense_reference(&net0.prob);
    for solver in [LinearSolver::Schur, LinearSolver::Plain] {
        let mut net = network(true, None);
        let opts = SolverOptions {
            linear_solver: solver,
            ..Default::default()
        };
        solve(&mut net.prob, &opts, &mut quiet()).unwrap();
        let adj = Covariance::new(&net.prob, &opts).unwrap();
        // Problem order: stations (3 each), landmarks (2 each), bias (1).
        let terms = vec![
            (net.landmarks[0], vec![0.5, -1.0]),
            (net.landmarks[7], vec![0.25, 0.75]),
            (net.stations[2], vec![1.0, 0.0, -2.0]),
            (net.bias, vec![3.0]),
        ];
        let mut g = vec![0.0; q.nrows()];
        let offset = |id: ParamId| -> usize {
            let s = net.stations.len() * 3;
            if let Some(k) = net.stations.iter().position(|x| *x == id) {
                3 * k
            } else if let Some(k) = net.landmarks.iter().position(|x| *x == id) {
                s + 2 * k
            } else {
                s + 2 * net.landmarks.len()
            }
        };
        for (id, c) in &terms {
            for (k, v) in c.iter().enumerate() {
                g[offset(*id) + k] = *v;
            }
        }
        let g = DVector::from_vec(g);
        let want = (g.transpose() * &q * &g)[(0, 0)];
        let got = adj.linear_cofactor(&net.prob, &terms).unwrap();
        assert!(
            (got - want).abs() <= 1e-9 * want.abs(),
            "{solver:?}: {got} vs {want}"
        );
    }
}

/// A solve that ends on a Gauss–Newton step below the step tolerance hands that step's
/// undamped factor to the covariance pass. Its cofactors are those of the linearisation one
/// negligible step before the solution: every σ and redundancy number agrees with a fresh
/// assembly and factorisation at the solution, and the redundancy numbers still add up to
/// n − u (the Jacobians and the factor are of the same linearisation). A damped start keeps
/// λ > 0 to the end, so its covariance is assembled afresh: the same bits as a fresh one.
#[test]
fn the_last_gauss_newton_factor_serves_the_covariance() {
    for initial_lambda in [0.0, 1e-3] {
        let mut net = network(true, None);
        let opts = SolverOptions {
            initial_lambda,
            ..Default::default()
        };
        let snooped = adjust_with_snooping(&mut net.prob, &opts, None, &mut quiet()).unwrap();
        let last = snooped.summary.history.last().unwrap();
        assert!(snooped.summary.converged(), "{:?}", snooped.summary);
        assert_eq!(last.lambda == 0.0, initial_lambda == 0.0, "{last:?}");
        let mut kept = snooped.adjusted;
        let mut fresh = Covariance::new(&net.prob, &opts).unwrap();
        let (fresh_obs, _) = syncal::adjust::reliability(&net.prob, &mut fresh, 4.13).unwrap();
        let ids = net.ids();
        let tol = if initial_lambda == 0.0 { 1e-9 } else { 0.0 };
        // The Gauss–Newton solve ends on a step below the tolerance (the path that keeps
        // the factor), not on the cost tolerance.
        let x_norm = ids
            .iter()
            .flat_map(|&i| net.prob.values(i).to_vec())
            .map(|v| v * v)
            .sum::<f64>()
            .sqrt();
        let small = last.step_norm <= opts.tol_step * (x_norm + opts.tol_step) * (1.0 + 1e-6);
        assert!(small || initial_lambda > 0.0, "{last:?}");
        for &id in &ids {
            let (a, b) = (
                kept.sigmas(&net.prob, id).unwrap(),
                fresh.sigmas(&net.prob, id).unwrap(),
            );
            for (x, y) in a.iter().zip(&b) {
                assert!((x - y).abs() <= tol * y, "{id:?}: σ {x} vs {y}");
            }
        }
        assert_eq!(kept.sigma0, fresh.sigma0, "the same values and residuals");
        let mut sum_r = 0.0;
        for (k, f) in snooped.observations.iter().zip(fresh_obs.iter()) {
            assert!(
                (k.redundancy - f.redundancy).abs() <= tol,
                "r {} vs {}",
                k.redundancy,
                f.redundancy
            );
            assert_eq!(k.residual, f.residual);
            sum_r += k.redundancy;
        }
        let r = kept.redundancy as f64;
        assert!((sum_r - r).abs() <= 1e-9 * r, "Σr = {sum_r}, n − u = {r}");
    }
}

/// e = atan(x), σ 1: from x = 10 the Gauss–Newton step overshoots to x ≈ −138, where the
/// cost is higher, and the solver has to back off.
struct Atan;
impl Model for Atan {
    fn residual_count(&self) -> usize {
        1
    }
    fn parameter_sizes(&self) -> &[usize] {
        &[1]
    }
    fn evaluate(&self, p: &[&[f64]], r: &mut [f64], j: Option<&mut [f64]>) {
        let x = p[0][0];
        r[0] = x.atan();
        if let Some(j) = j {
            j[0] = 1.0 / (1.0 + x * x);
        }
    }
}

#[test]
fn a_rejected_step_is_retried_from_the_restored_point_with_more_damping() {
    let mut prob = Problem::new();
    let x = prob.add_block("x", &[10.0]).unwrap();
    prob.add_residual("obs", 0, Arc::new(Atan), &Noise::Sigmas(vec![1.0]), &[x])
        .unwrap();
    let opts = SolverOptions {
        max_iterations: 200,
        initial_lambda: 0.0,
        ..Default::default()
    };
    let summary = solve(&mut prob, &opts, &mut quiet()).unwrap();
    assert!(summary.converged(), "{summary:?}");
    assert!(prob.values(x)[0].abs() < 1e-6, "x = {}", prob.values(x)[0]);
    let h = &summary.history;
    assert!(
        !h[0].accepted,
        "the Gauss–Newton step from x = 10 raises the cost"
    );
    let mut cost = 0.5 * 10f64.atan().powi(2);
    for k in 0..h.len() {
        if h[k].accepted {
            assert!(
                h[k].cost <= cost,
                "iteration {}: {} > {cost}",
                k + 1,
                h[k].cost
            );
            cost = h[k].cost;
            continue;
        }
        // A rejected step leaves the cost where it was; the next step is the damped step
        // from the same point, δ = −J e / (J² (1 + λ)): the same J and e, only λ grows. A
        // solver still holding the rejected trial's residuals would step elsewhere.
        assert_eq!(h[k].cost, cost, "iteration {}", k + 1);
        if let Some(next) = h.get(k + 1) {
            assert!(next.lambda > h[k].lambda);
            let expected = h[k].step_norm * (1.0 + h[k].lambda) / (1.0 + next.lambda);
            assert!(
                (next.step_norm - expected).abs() <= 1e-10 * expected,
                "iteration {}: step {} instead of {expected}",
                k + 2,
                next.step_norm
            );
        }
    }
}

#[test]
fn the_order_of_observations_and_points_changes_nothing_but_rounding() {
    // Station by station (landmarks not grouped, first seen out of order: the engine
    // regroups them) and landmark by landmark with the landmarks created in reverse.
    let run = |landmark_major: bool| {
        let mut net = network_in_order(true, Some(17), landmark_major);
        let snooped = snoop(&mut net.prob);
        let mut adj = snooped.adjusted;
        let sigmas: Vec<Vec<f64>> = net
            .landmarks
            .iter()
            .chain(&net.stations)
            .map(|&id| adj.sigmas(&net.prob, id).unwrap())
            .collect();
        let values: Vec<f64> = net
            .landmarks
            .iter()
            .chain(&net.stations)
            .flat_map(|&id| net.prob.values(id).to_vec())
            .collect();
        // The records in the problem's order of observations: keyed by tag here.
        let mut records: Vec<(u64, usize, f64, f64)> = snooped
            .observations
            .iter()
            .map(|o| {
                let tag = net
                    .prob
                    .residual(syncal::adjust::ResidualId(o.residual_block))
                    .tag;
                (tag, o.component, o.redundancy, o.standardized)
            })
            .collect();
        let all: Vec<_> = snooped.observations.iter().collect();
        assert_eq!(all.len(), snooped.observations.len());
        let in_problem_order = all
            .windows(2)
            .all(|w| (w[0].residual_block, w[0].component) < (w[1].residual_block, w[1].component));
        records.sort_by_key(|r| (r.0, r.1));
        let rejected: Vec<u64> = snooped.rejected.iter().map(|r| r.tag).collect();
        (values, sigmas, records, in_problem_order, rejected)
    };
    let (xa, sa, ra, oa, ja) = run(false);
    let (xb, sb, rb, ob, jb) = run(true);
    assert!(oa && ob, "records in the order of the observations");
    assert_eq!(ja, vec![17]);
    assert_eq!(ja, jb);
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-6);
    assert!(
        xa.iter().zip(&xb).all(|(a, b)| close(*a, *b)),
        "{xa:?} vs {xb:?}"
    );
    for (a, b) in sa.iter().zip(&sb) {
        assert!(
            a.iter().zip(b).all(|(a, b)| close(*a, *b)),
            "{a:?} vs {b:?}"
        );
    }
    assert_eq!(ra.len(), rb.len());
    for (a, b) in ra.iter().zip(&rb) {
        assert_eq!((a.0, a.1), (b.0, b.1));
        assert!(close(a.2, b.2), "redundancy {a:?} vs {b:?}");
        assert!(
            a.3.is_nan() && b.3.is_nan() || close(a.3, b.3),
            "w {a:?} vs {b:?}"
        );
    }
}

/// A two-row projection of a point (x, y, z) into a camera (centre c, small rotation ω:
/// p = d + ω × d with d = X − c), scaled by an optional focal factor (u, v) = f (p_x, p_y)
/// / p_z: the shapes of an image observation (a 6-component exterior orientation, a
/// 3-component point), with or without a shared 1-component block.
struct Projection {
    u: f64,
    v: f64,
    with_focal: bool,
}

impl Projection {
    /// d = X − c and p = d + ω × d.
    fn rotated(cam: &[f64], pt: &[f64]) -> ([f64; 3], [f64; 3]) {
        let d = [pt[0] - cam[0], pt[1] - cam[1], pt[2] - cam[2]];
        let w = &cam[3..6];
        let p = [
            d[0] + w[1] * d[2] - w[2] * d[1],
            d[1] + w[2] * d[0] - w[0] * d[2],
            d[2] + w[0] * d[1] - w[1] * d[0],
        ];
        (d, p)
    }

    fn predict(cam: &[f64], pt: &[f64], f: f64) -> [f64; 2] {
        let (_, p) = Self::rotated(cam, pt);
        [f * p[0] / p[2], f * p[1] / p[2]]
    }
}

impl Model for Projection {
    fn residual_count(&self) -> usize {
        2
    }
    fn parameter_sizes(&self) -> &[usize] {
        if self.with_focal {
            &[6, 3, 1]
        } else {
            &[6, 3]
        }
    }
    fn evaluate(&self, p: &[&[f64]], r: &mut [f64], j: Option<&mut [f64]>) {
        let f = if self.with_focal { p[2][0] } else { 1.0 };
        let (cam, pt) = (p[0], p[1]);
        let uv = Self::predict(cam, pt, f);
        r[0] = uv[0] - self.u;
        r[1] = uv[1] - self.v;
        let Some(j) = j else { return };
        let (d, pp) = Self::rotated(cam, pt);
        let w = &cam[3..6];
        // ∂(u, v)/∂p, then ∂p/∂X = I + [ω]×, ∂p/∂c = −(I + [ω]×), ∂p/∂ω = −[d]×.
        let z = pp[2];
        let duv = [
            [f / z, 0.0, -f * pp[0] / (z * z)],
            [0.0, f / z, -f * pp[1] / (z * z)],
        ];
        let dp_dx = [[1.0, -w[2], w[1]], [w[2], 1.0, -w[0]], [-w[1], w[0], 1.0]];
        let dp_dw = [[0.0, d[2], -d[1]], [-d[2], 0.0, d[0]], [d[1], -d[0], 0.0]];
        let sizes: &[usize] = self.parameter_sizes();
        let mut bl = syncal::adjust::split_jacobians(j, 2, sizes);
        for row in 0..2 {
            for c in 0..3 {
                let (mut gx, mut gw) = (0.0, 0.0);
                for k in 0..3 {
                    gx += duv[row][k] * dp_dx[k][c];
                    gw += duv[row][k] * dp_dw[k][c];
                }
                bl[0][row * 6 + c] = -gx;
                bl[0][row * 6 + 3 + c] = gw;
                bl[1][row * 3 + c] = gx;
            }
        }
        if self.with_focal {
            bl[2][0] = uv[0] / f;
            bl[2][1] = uv[1] / f;
        }
    }
}

/// Cameras on a 3 × 2 grid above a field of points (created in a scrambled order), each
/// point seen by the 2–4 cameras nearest to it; cameras held by priors. With
/// `with_focal`, the observations of every third point share a focal factor as well.
fn projection_block(with_focal: bool) -> (Problem, Vec<ParamId>) {
    let mut prob = Problem::new();
    let mut ids = vec![];
    let cams: Vec<[f64; 6]> = (0..6)
        .map(|i| {
            let (cx, cy) = ((i % 3) as f64 * 4.0, (i / 3) as f64 * 5.0);
            [
                cx,
                cy,
                -10.0 - 0.3 * noise(i),
                0.01 * noise(i + 20),
                -0.02 * noise(i + 30),
                0.03,
            ]
        })
        .collect();
    for (i, c) in cams.iter().enumerate() {
        let start: Vec<f64> = c
            .iter()
            .enumerate()
            .map(|(k, v)| v + 0.01 * noise(10 * i + k))
            .collect();
        let id = prob.add_block(format!("camera {i}"), &start).unwrap();
        prob.add_prior(
            id,
            c,
            &Noise::Sigmas(vec![0.05, 0.05, 0.05, 0.002, 0.002, 0.002]),
        )
        .unwrap();
        ids.push(id);
    }
    let focal_true = 1.02;
    let focal = with_focal.then(|| {
        let f = prob.add_block("focal", &[1.0]).unwrap();
        ids.push(f);
        f
    });
    let mut k = 0;
    for q in 0..60 {
        // Points in a scrambled order over the field, their cameras by distance.
        let s = (q * 37) % 60;
        let x = [
            (s % 10) as f64 * 0.9 - 0.5,
            (s / 10) as f64 * 1.0 - 0.5,
            2.0 + 0.5 * noise(s + 400),
        ];
        let mut near: Vec<usize> = (0..6).collect();
        let dist = |c: usize| (cams[c][0] - x[0]).powi(2) + (cams[c][1] - x[1]).powi(2);
        near.sort_by(|&a, &b| dist(a).total_cmp(&dist(b)));
        let seen = 2 + s % 3;
        let start = [
            x[0] + 0.05 * noise(s + 500),
            x[1] - 0.05 * noise(s + 600),
            x[2] + 0.1,
        ];
        let pt = prob.add_block(format!("point {s}"), &start).unwrap();
        prob.set_eliminable(pt, true).unwrap();
        ids.push(pt);
        let f = focal.filter(|_| s % 3 == 0);
        for &c in &near[..seen] {
            let uv = Projection::predict(&cams[c], &x, if f.is_some() { focal_true } else { 1.0 });
            let model = Projection {
                u: uv[0] + 1e-4 * noise(k + 700),
                v: uv[1] - 1e-4 * noise(k + 800),
                with_focal: f.is_some(),
            };
            let mut params = vec![ids[c], pt];
            params.extend(f);
            prob.add_residual(
                "image",
                k as u64,
                Arc::new(model),
                &Noise::Sigmas(vec![1e-4, 1e-4]),
                &params,
            )
            .unwrap();
            k += 1;
        }
    }
    (prob, ids)
}

/// The values of blocks `ids`, one after the other.
fn values_of(prob: &Problem, ids: &[ParamId]) -> Vec<f64> {
    ids.iter().flat_map(|&i| prob.values(i).to_vec()).collect()
}

/// The largest |a − b| over two equally long lists.
fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (u, v)| m.max((u - v).abs()))
}

#[test]
fn one_schur_step_of_image_shaped_blocks_equals_the_plain_step() {
    // A single iteration from the perturbed start: the points' step comes from the
    // back-substitution alone (a wrong one would still converge to the same solution,
    // which the test below compares), the cameras' from the reduced system.
    for with_focal in [false, true] {
        let mut values = vec![];
        for solver in [LinearSolver::Schur, LinearSolver::Plain] {
            let (mut prob, ids) = projection_block(with_focal);
            let start = values_of(&prob, &ids);
            let opts = SolverOptions {
                linear_solver: solver,
                max_iterations: 1,
                ..Default::default()
            };
            solve(&mut prob, &opts, &mut quiet()).unwrap();
            let x = values_of(&prob, &ids);
            let moved = max_abs_diff(&x, &start);
            assert!(
                moved > 1e-6,
                "{solver:?}: the step moved nothing ({moved:e})"
            );
            values.push(x);
        }
        let scale = values[1].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let worst = max_abs_diff(&values[0], &values[1]);
        assert!(
            worst <= 1e-9 * scale,
            "focal {with_focal}: Schur and plain steps differ by {worst:e} (scale {scale:e})"
        );
    }
}

#[test]
fn the_schur_elimination_of_image_shaped_blocks_equals_the_plain_solve() {
    // Six-component cameras and three-component points with two-row observations take the
    // Schur elimination's fixed-size kernels (and the cameras' packed diagonal blocks),
    // a shared one-component block the general code: all must give the plain solve's
    // values, σ0, cofactors and σ's.
    for with_focal in [false, true] {
        let mut results = vec![];
        for solver in [LinearSolver::Schur, LinearSolver::Plain] {
            let (mut prob, ids) = projection_block(with_focal);
            let opts = SolverOptions {
                linear_solver: solver,
                ..Default::default()
            };
            let summary = solve(&mut prob, &opts, &mut quiet()).unwrap();
            assert!(summary.converged(), "{solver:?}: {summary:?}");
            let mut adj = Covariance::new(&prob, &opts).unwrap();
            let x = values_of(&prob, &ids);
            let mut q = vec![];
            for &a in &ids[..8] {
                for &b in &ids {
                    q.extend(adj.cofactor(&prob, a, b).unwrap());
                }
            }
            let sig: Vec<f64> = ids
                .iter()
                .flat_map(|&i| adj.sigmas(&prob, i).unwrap())
                .collect();
            results.push((x, adj.sigma0, q, sig));
        }
        let (a, b) = (&results[0], &results[1]);
        let close = |u: f64, v: f64, scale: f64| (u - v).abs() <= 1e-9 * scale;
        let xs = a.0.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            a.0.iter().zip(&b.0).all(|(u, v)| close(*u, *v, xs)),
            "values, focal {with_focal}"
        );
        assert!(close(a.1, b.1, b.1), "σ0 {} vs {}", a.1, b.1);
        let qs = b.2.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            a.2.iter().zip(&b.2).all(|(u, v)| close(*u, *v, qs)),
            "cofactors, focal {with_focal}"
        );
        assert!(
            // The focal factor is nearly collinear with the cameras' heights: σ's to 1e-8.
            a.3.iter()
                .zip(&b.3)
                .all(|(u, v)| close(*u, *v, 10.0 * v.abs())),
            "σ's, focal {with_focal}: {:?}",
            a.3.iter()
                .zip(&b.3)
                .map(|(u, v)| (u - v).abs() / v.abs())
                .fold(0.0f64, f64::max)
        );
        assert!(a.1 > 0.3 && a.1 < 3.0, "σ0 {} of unit-weight noise", a.1);
    }
}
