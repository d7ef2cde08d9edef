//! Derivatives of the Euler-angle rotations used by the models.
//!
//! For R(a, b, c) = R1(a) R2(b) R3(c) (camera attitude ω φ κ and boresight υ):
//! ∂R/∂a = R1'(a) R2 R3, ∂R/∂b = R1 R2'(b) R3, ∂R/∂c = R1 R2 R3'(c). An elementary
//! rotation's derivative is its generator times itself, R_k'(a) = G_k R_k(a) = R_k(a) G_k,
//! with G1 = [[0,0,0],[0,0,−1],[0,1,0]], G2 = [[0,0,1],[0,0,0],[−1,0,0]],
//! G3 = [[0,−1,0],[1,0,0],[0,0,0]] (so R1'(a) = [[0,0,0],[0,−sin a,−cos a],[0,cos a,−sin a]]).
//! Hence, with M = R2 R3 and R = R1 M:
//! ∂R/∂a = G1 R, ∂R/∂b = R1 (G2 M), ∂R/∂c = R G3 —
//! a product by a generator only moves and negates rows or columns, so R and its three
//! derivatives cost three sines and cosines and three 3 × 3 products. For an exterior
//! orientation they are computed once per image and evaluation ([`EoRotation`], a
//! derivation of the EO block that its image observations read in place).
//! For R3(ψ) R2(ϑ) R1(γ) (INS attitude) the order is reversed: with M = R2 R1, R = R3 M,
//! ∂R/∂ψ = G3 R, ∂R/∂ϑ = R3 (G2 M), ∂R/∂γ = R G1.

use crate::adjust::DerivedQuantities;
use crate::frames::rotation::{r1, r2, r3};
use nalgebra::{Matrix3, MatrixView3};

/// The derived quantities of an exterior-orientation block [X, Y, Z, ω, φ, κ]: R(ω, φ, κ)
/// and its three derivatives ([`opk_with_derivatives`]), each 3 × 3 column-major, for the
/// hundreds of image observations of one image to share.
#[derive(Clone, Copy, Debug, Default)]
pub struct EoRotation;

/// R and its three derivatives, as views into derived values or into a computed copy.
pub type RotationViews<'a> = (MatrixView3<'a, f64>, [MatrixView3<'a, f64>; 3]);

impl EoRotation {
    /// R and its derivatives read in place from the derived values (None unless there
    /// are 36).
    pub fn views(derived: &[f64]) -> Option<RotationViews<'_>> {
        if derived.len() != 36 {
            return None;
        }
        let m = |k: usize| MatrixView3::from_slice(&derived[9 * k..9 * k + 9]);
        Some((m(0), [m(1), m(2), m(3)]))
    }

    /// R and its derivatives of the exterior orientation `eo`: read in place from its
    /// derived values when they are given, else computed into `store` (the same values).
    pub fn of<'a>(
        eo: &[f64],
        derived: &'a [f64],
        store: &'a mut Option<(Matrix3<f64>, [Matrix3<f64>; 3])>,
    ) -> RotationViews<'a> {
        if let Some(views) = Self::views(derived) {
            return views;
        }
        let (r, [d0, d1, d2]) = store.insert(opk_with_tangent_derivatives(eo[3], eo[4], eo[5]));
        (r.as_view(), [d0.as_view(), d1.as_view(), d2.as_view()])
    }
}

impl DerivedQuantities for EoRotation {
    fn size(&self) -> usize {
        36
    }
    fn derive(&self, values: &[f64], out: &mut [f64]) {
        if values.len() < 6 || out.len() != 36 {
            out.fill(f64::NAN);
            return;
        }
        let (r, d) = opk_with_tangent_derivatives(values[3], values[4], values[5]);
        for (k, m) in [r, d[0], d[1], d[2]].iter().enumerate() {
            out[9 * k..9 * k + 9].copy_from_slice(m.as_slice());
        }
    }
}

/// G_k X for the generator of axis k (0, 1, 2 for x, y, z): with (i, j) the two other
/// axes in cyclic order, row i is −row j of X, row j is row i of X, row k is zero.
fn generator_left(k: usize, x: &Matrix3<f64>) -> Matrix3<f64> {
    let (i, j) = ((k + 1) % 3, (k + 2) % 3);
    let mut out = Matrix3::zeros();
    for c in 0..3 {
        out[(i, c)] = -x[(j, c)];
        out[(j, c)] = x[(i, c)];
    }
    out
}

/// X G_k: column i is column j of X, column j is −column i of X, column k is zero
/// (G_k is skew, X G_k = −(G_k Xᵀ)ᵀ).
fn generator_right(k: usize, x: &Matrix3<f64>) -> Matrix3<f64> {
    let (i, j) = ((k + 1) % 3, (k + 2) % 3);
    let mut out = Matrix3::zeros();
    for r in 0..3 {
        out[(r, i)] = x[(r, j)];
        out[(r, j)] = -x[(r, i)];
    }
    out
}

/// R = R1(ω) R2(φ) R3(κ) of an exterior orientation and its derivatives with respect to the
/// rotation increment of its manifold ([`crate::model::attitude`]): ∂(R exp([δθ×]))/∂δθ_k
/// at 0 = R G_k, three column moves.
pub fn opk_with_tangent_derivatives(
    omega: f64,
    phi: f64,
    kappa: f64,
) -> (Matrix3<f64>, [Matrix3<f64>; 3]) {
    let r = r1(omega) * r2(phi) * r3(kappa);
    (
        r,
        [
            generator_right(0, &r),
            generator_right(1, &r),
            generator_right(2, &r),
        ],
    )
}

/// R1(a) R2(b) R3(c) and its three partial derivatives.
pub fn opk_with_derivatives(a: f64, b: f64, c: f64) -> (Matrix3<f64>, [Matrix3<f64>; 3]) {
    let ra = r1(a);
    let m = r2(b) * r3(c);
    let r = ra * m;
    let (da, db, dc) = (
        generator_left(0, &r),
        ra * generator_left(1, &m),
        generator_right(2, &r),
    );
    (r, [da, db, dc])
}

/// R3(ψ) R2(ϑ) R1(γ) and its partial derivatives with respect to (ψ, ϑ, γ).
pub fn hpr_with_derivatives(h: f64, p: f64, r: f64) -> (Matrix3<f64>, [Matrix3<f64>; 3]) {
    let rh = r3(h);
    let m = r2(p) * r1(r);
    let rot = rh * m;
    let (dh, dp, dr) = (
        generator_left(2, &rot),
        rh * generator_left(1, &m),
        generator_right(0, &rot),
    );
    (rot, [dh, dp, dr])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rotations_are_the_products_of_the_elementary_rotations() {
        for (a, b, c) in [(0.3, -0.7, 1.9), (-2.8, 1.4, -0.2), (0.0, 0.0, 0.0)] {
            let (opk, _) = opk_with_derivatives(a, b, c);
            assert!((opk - r1(a) * r2(b) * r3(c)).norm() < 1e-15);
            let (hpr, _) = hpr_with_derivatives(a, b, c);
            assert!((hpr - r3(a) * r2(b) * r1(c)).norm() < 1e-15);
        }
    }

    #[test]
    fn derivatives_match_central_differences() {
        type WithDerivatives = fn(f64, f64, f64) -> (Matrix3<f64>, [Matrix3<f64>; 3]);
        let h = 1e-6;
        let forms: [(&str, WithDerivatives); 2] = [
            ("ω-φ-κ", opk_with_derivatives),
            ("heading-pitch-roll", hpr_with_derivatives),
        ];
        for ((name, with_derivatives), (a, b, c)) in forms
            .iter()
            .flat_map(|f| [(f, (0.3, -0.7, 1.9)), (f, (-2.8, 1.4, -0.2))])
        {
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
