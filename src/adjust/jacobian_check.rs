//! The shared Jacobian checker: analytic Jacobians of a [`Model`] against central
//! finite differences, ∂e/∂x_j ≈ (e(x + h e_j) − e(x − h e_j)) / 2h with
//! h = step · max(1, |x_j|). Every model's tests use it at generic states. It also checks
//! that the blocks given have the sizes the model declares ([`Model::parameter_sizes`]).
//! For a block on a manifold whose models differentiate in its tangent space
//! ([`Manifold::jacobians_in_tangent`]), the differences are taken along the manifold:
//! ∂e/∂δ_j ≈ (e(x ⊞ h e_j) − e(x ⊞ −h e_j)) / 2h ([`check_jacobians_on`]).

use super::problem::{Manifold, Model};

/// The worst disagreement found.
#[derive(Clone, Debug, PartialEq)]
pub struct JacobianReport {
    /// Largest |analytic − numeric| / max(1, |numeric|).
    pub max_error: f64,
    /// (parameter block, component, residual) of the largest error.
    pub worst: (usize, usize, usize),
    /// The blocks given have the sizes the model declares (if not, `max_error` is ∞).
    pub sizes_match: bool,
}

/// Compares the model's Jacobians at `params` with central differences.
pub fn check_jacobians(model: &dyn Model, params: &[&[f64]], step: f64) -> JacobianReport {
    check_jacobians_on(model, params, &vec![None; params.len()], step)
}

/// [`check_jacobians`] with a manifold per block (None: plain additive steps); for a
/// manifold with tangent Jacobians the step is x ⊞ ±h e_j, with h = `step` · max(1, |x_j|).
pub fn check_jacobians_on(
    model: &dyn Model,
    params: &[&[f64]],
    manifolds: &[Option<&dyn Manifold>],
    step: f64,
) -> JacobianReport {
    let m = model.residual_count();
    let sizes: Vec<usize> = params.iter().map(|p| p.len()).collect();
    let total: usize = sizes.iter().sum();
    let mut e = vec![0.0; m];
    let mut jac = vec![0.0; m * total];
    model.evaluate(params, &mut e, Some(&mut jac));
    let sizes_match = model.parameter_sizes() == sizes;
    let mut report = JacobianReport {
        max_error: if sizes_match { 0.0 } else { f64::INFINITY },
        worst: (0, 0, 0),
        sizes_match,
    };
    if !sizes_match {
        return report;
    }
    let mut offset = 0;
    let mut ep = vec![0.0; m];
    let mut em = vec![0.0; m];
    for (k, &size) in sizes.iter().enumerate() {
        let on = manifolds
            .get(k)
            .copied()
            .flatten()
            .filter(|m| m.jacobians_in_tangent() && m.tangent_size() == size);
        for j in 0..size {
            let mut xp: Vec<Vec<f64>> = params.iter().map(|p| p.to_vec()).collect();
            let mut xm = xp.clone();
            let h = match on {
                Some(m) => {
                    // Scaled by the ambient component of the same index (a centre's
                    // coordinate, an angle), as the plain step is.
                    let h = step * params[k].get(j).map_or(1.0, |x| x.abs().max(1.0));
                    let mut d = vec![0.0; size];
                    d[j] = h;
                    m.plus(params[k], &d, &mut xp[k]);
                    d[j] = -h;
                    m.plus(params[k], &d, &mut xm[k]);
                    h
                }
                None => {
                    let h = step * params[k][j].abs().max(1.0);
                    xp[k][j] += h;
                    xm[k][j] -= h;
                    h
                }
            };
            let rp: Vec<&[f64]> = xp.iter().map(|v| v.as_slice()).collect();
            let rm: Vec<&[f64]> = xm.iter().map(|v| v.as_slice()).collect();
            model.evaluate(&rp, &mut ep, None);
            model.evaluate(&rm, &mut em, None);
            for i in 0..m {
                let num = (ep[i] - em[i]) / (2.0 * h);
                let ana = jac[offset + i * size + j];
                let err = (ana - num).abs() / num.abs().max(1.0);
                if err > report.max_error || err.is_nan() {
                    report.max_error = if err.is_nan() { f64::INFINITY } else { err };
                    report.worst = (k, j, i);
                }
            }
        }
        offset += m * size;
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    /// e = (x0² x1 − 3, sin(x0) + y0).
    struct Toy {
        wrong: bool,
    }
    impl Model for Toy {
        fn residual_count(&self) -> usize {
            2
        }
        fn parameter_sizes(&self) -> &[usize] {
            &[2, 1]
        }
        fn evaluate(&self, p: &[&[f64]], r: &mut [f64], jac: Option<&mut [f64]>) {
            let (x, y) = (p[0], p[1]);
            r[0] = x[0] * x[0] * x[1] - 3.0;
            r[1] = x[0].sin() + y[0];
            if let Some(j) = jac {
                // block 0: 2×2, block 1: 2×1
                j[0] = 2.0 * x[0] * x[1];
                j[1] = x[0] * x[0];
                j[2] = x[0].cos();
                j[3] = 0.0;
                j[4] = 0.0;
                j[5] = if self.wrong { 2.0 } else { 1.0 };
            }
        }
    }

    #[test]
    fn checker_accepts_right_and_finds_wrong_jacobians() {
        let x = [1.3, -0.7];
        let y = [0.4];
        let ok = check_jacobians(&Toy { wrong: false }, &[&x, &y], 1e-6);
        assert!(ok.max_error < 1e-8, "{ok:?}");
        let bad = check_jacobians(&Toy { wrong: true }, &[&x, &y], 1e-6);
        assert!(bad.max_error > 0.5);
        assert_eq!(bad.worst, (1, 0, 1));
        // Blocks of other sizes than the model declares are refused.
        let z = [0.4, 0.1];
        let wrong = check_jacobians(&Toy { wrong: false }, &[&x, &z], 1e-6);
        assert!(!wrong.sizes_match && wrong.max_error.is_infinite());
    }
}
