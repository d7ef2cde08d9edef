//! Derivatives of the Euler-angle rotations used by the models.
//!
//! For R(a, b, c) = R1(a) R2(b) R3(c) (camera attitude ω φ κ and boresight υ):
//! ∂R/∂a = R1'(a) R2 R3, ∂R/∂b = R1 R2'(b) R3, ∂R/∂c = R1 R2 R3'(c), with
//! R1'(a) = ∂R1/∂a = [[0,0,0],[0,−sin a,−cos a],[0,cos a,−sin a]] (and likewise for R2, R3).
//! For R3(ψ) R2(ϑ) R1(γ) (INS attitude) the product order is reversed.

use crate::frames::rotation::{r1, r2, r3};
use nalgebra::Matrix3;

pub fn dr1(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(0.0, 0.0, 0.0, 0.0, -s, -c, 0.0, c, -s)
}

pub fn dr2(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(-s, 0.0, c, 0.0, 0.0, 0.0, -c, 0.0, -s)
}

pub fn dr3(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(-s, -c, 0.0, c, -s, 0.0, 0.0, 0.0, 0.0)
}

/// R1(a) R2(b) R3(c) and its three partial derivatives.
pub fn opk_with_derivatives(a: f64, b: f64, c: f64) -> (Matrix3<f64>, [Matrix3<f64>; 3]) {
    let (ra, rb, rc) = (r1(a), r2(b), r3(c));
    (
        ra * rb * rc,
        [dr1(a) * rb * rc, ra * dr2(b) * rc, ra * rb * dr3(c)],
    )
}

/// R3(ψ) R2(ϑ) R1(γ) and its partial derivatives with respect to (ψ, ϑ, γ).
pub fn hpr_with_derivatives(h: f64, p: f64, r: f64) -> (Matrix3<f64>, [Matrix3<f64>; 3]) {
    let (rh, rp, rr) = (r3(h), r2(p), r1(r));
    (
        rh * rp * rr,
        [dr3(h) * rp * rr, rh * dr2(p) * rr, rh * rp * dr1(r)],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_central_differences() {
        type WithDerivatives = fn(f64, f64, f64) -> (Matrix3<f64>, [Matrix3<f64>; 3]);
        let (a, b, c) = (0.3, -0.7, 1.9);
        let h = 1e-6;
        let forms: [(&str, WithDerivatives); 2] = [
            ("ω-φ-κ", opk_with_derivatives),
            ("heading-pitch-roll", hpr_with_derivatives),
        ];
        for (name, with_derivatives) in forms {
            let (_, d) = with_derivatives(a, b, c);
            let f = |x: f64, y: f64, z: f64| with_derivatives(x, y, z).0;
            let num = [
                (f(a + h, b, c) - f(a - h, b, c)) / (2.0 * h),
                (f(a, b + h, c) - f(a, b - h, c)) / (2.0 * h),
                (f(a, b, c + h) - f(a, b, c - h)) / (2.0 * h),
            ];
            for k in 0..3 {
                assert!((d[k] - num[k]).norm() < 1e-9, "{name} angle {k}");
            }
        }
    }
}
