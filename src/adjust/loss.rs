//! Robust losses, one per observation group (as Ceres puts a `LossFunction` on a residual
//! block): the cost of a block with whitened residual ẽ is ½ ρ(s), s = ẽᵀẽ, instead of ½ s.
//!
//! The solver minimises it by iteratively reweighted least squares: the block's whitened
//! residual and Jacobian are scaled by √ρ'(s) at the current estimate, so that the normal
//! equations carry the weight ρ'(s).
//!
//! - Huber with threshold k (in σ units of ‖ẽ‖): ρ(s) = s for √s ≤ k, else 2k√s − k²;
//!   ρ'(s) = 1 or k/√s.
//! - Cauchy with scale k: ρ(s) = k² ln(1 + s/k²); ρ'(s) = 1/(1 + s/k²).

/// A robust loss of an observation group.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Loss {
    /// Huber: blocks with ‖ẽ‖ > k get weight k/‖ẽ‖.
    Huber { k: f64 },
    /// Cauchy: weight 1/(1 + ‖ẽ‖²/k²).
    Cauchy { k: f64 },
}

impl Loss {
    /// The scale √ρ'(s) of the whitened residual and Jacobian, and ρ(s), for s = ẽᵀẽ.
    pub fn weigh(&self, s2: f64) -> (f64, f64) {
        match *self {
            Loss::Huber { k } => {
                let s = s2.sqrt();
                if s > k {
                    ((k / s).sqrt(), 2.0 * k * s - k * k)
                } else {
                    (1.0, s2)
                }
            }
            Loss::Cauchy { k } => {
                let k2 = k * k;
                let q = 1.0 + s2 / k2;
                ((1.0 / q).sqrt(), k2 * q.ln())
            }
        }
    }

    /// The loss's parameter is finite and positive.
    pub fn is_valid(&self) -> bool {
        let k = match *self {
            Loss::Huber { k } | Loss::Cauchy { k } => k,
        };
        k.is_finite() && k > 0.0
    }
}

/// Scale and cost of a block under an optional loss.
pub(crate) fn weigh(loss: Option<&Loss>, e: &[f64]) -> (f64, f64) {
    let s2: f64 = e.iter().map(|v| v * v).sum();
    match loss {
        Some(l) => l.weigh(s2),
        None => (1.0, s2),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn losses_are_quadratic_near_zero_and_their_weights_are_the_derivatives() {
        for loss in [Loss::Huber { k: 1.5 }, Loss::Cauchy { k: 2.0 }] {
            // ρ(s) ≈ s for small s.
            let (w, c) = loss.weigh(1e-6);
            assert!((c - 1e-6).abs() < 1e-9, "{loss:?}");
            assert!((w - 1.0).abs() < 1e-6);
            // ρ'(s) = w² against a central difference.
            for s in [0.5, 4.0, 30.0] {
                let h = 1e-6 * s;
                let d = (loss.weigh(s + h).1 - loss.weigh(s - h).1) / (2.0 * h);
                let (w, _) = loss.weigh(s);
                assert!(
                    (w * w - d).abs() < 1e-6,
                    "{loss:?} at {s}: {} vs {d}",
                    w * w
                );
            }
        }
        assert!(!Loss::Cauchy { k: 0.0 }.is_valid());
        assert!(!Loss::Huber { k: f64::NAN }.is_valid());
    }
}
