//! The camera's attitude on SO(3): an exterior orientation `[X, Y, Z, ω, φ, κ]` is stored
//! with the photogrammetric angles (what every output and input speaks), but the solver
//! steps on the rotation itself, as Ceres' manifolds and GTSAM's `Rot3::Retract` do:
//!
//! x ⊞ δ = (X + δX, Γ(R(ω, φ, κ) · exp([δθ×]))),  δ = (δX, δθ) ∈ ℝ⁶,
//!
//! a rotation-vector increment δθ about the camera's own axes (a right perturbation) and
//! Γ(R) the angles of a rotation ([`OmegaPhiKappa::from_matrix`], exact at gimbal lock).
//! The models differentiate with respect to δθ: ∂R/∂δθ_k = R G_k with G_k the generator of
//! axis k ([`crate::model::rotation_derivatives::opk_with_tangent_derivatives`]). Nothing is
//! singular: at φ = ±90° (a camera looking east or west along the horizon, an oblique or
//! terrestrial image) ω and κ turn about the same axis and their split is arbitrary, but
//! R — the only thing the models see — is exact, and so is every step.
//!
//! The angles' own derivatives ∂(ω, φ, κ)/∂δθ = B⁻¹, with B = [R3(κ)ᵀR2(φ)ᵀe₁, R3(κ)ᵀe₂,
//! e₃] the camera-frame axes of the three elementary rotations (R(Γ + dΓ) ≈ R exp([B dΓ×])),
//! det B = cos φ: they serve only the reports (σ's of ω, φ, κ from the covariance of δθ) and
//! EO observations given as angles ([`attitude_sigmas`]); where |cos φ| < [`GIMBAL_COS`] the
//! angles' σ's are taken about the camera axes instead.

use crate::adjust::Manifold;
use crate::frames::rotation::{r2, r3, so3_exp};
use crate::frames::OmegaPhiKappa;
use nalgebra::{Matrix3, Vector3};

/// Below this |cos φ| an attitude is at gimbal lock for the angles' σ's (φ within 0.06° of
/// ±90°): their conversion B⁻¹ would amplify by more than a thousand.
pub const GIMBAL_COS: f64 = 1e-3;

/// The exterior orientation's manifold: centre additive, attitude by right rotation
/// increments; the models give their Jacobians in the tangent space.
#[derive(Clone, Copy, Debug, Default)]
pub struct ExteriorOrientationManifold;

impl Manifold for ExteriorOrientationManifold {
    fn ambient_size(&self) -> usize {
        6
    }
    fn tangent_size(&self) -> usize {
        6
    }
    fn plus(&self, x: &[f64], delta: &[f64], out: &mut [f64]) {
        for k in 0..3 {
            out[k] = x[k] + delta[k];
        }
        let r = OmegaPhiKappa::new(x[3], x[4], x[5]).matrix()
            * so3_exp(&Vector3::new(delta[3], delta[4], delta[5]));
        let g = OmegaPhiKappa::from_matrix(&r);
        out[3] = g.omega_rad;
        out[4] = g.phi_rad;
        out[5] = g.kappa_rad;
    }
    /// diag(I, B⁻¹): the angles' derivatives (infinite at gimbal lock, where only the
    /// covariance of the centre and of δθ are meaningful).
    fn plus_jacobian(&self, x: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        for k in 0..3 {
            out[k * 6 + k] = 1.0;
        }
        let a = angle_axes(x[4], x[5])
            .try_inverse()
            .unwrap_or(Matrix3::from_element(f64::NAN));
        for i in 0..3 {
            for j in 0..3 {
                out[(3 + i) * 6 + 3 + j] = a[(i, j)];
            }
        }
    }
    fn jacobians_in_tangent(&self) -> bool {
        true
    }
}

/// B(φ, κ): column k is the camera-frame axis of the rotation by the k-th angle, so that
/// R(ω + dω, φ + dφ, κ + dκ) ≈ R(ω, φ, κ) exp([B (dω, dφ, dκ)×]).
pub fn angle_axes(phi_rad: f64, kappa_rad: f64) -> Matrix3<f64> {
    let r3t = r3(kappa_rad).transpose();
    let c0 = r3t * r2(phi_rad).transpose() * Vector3::x();
    let c1 = r3t * Vector3::y();
    Matrix3::from_columns(&[c0, c1, Vector3::z()])
}

/// How the σ's of an attitude's angles and the covariance of its rotation increments δθ
/// relate at (φ, κ): Σ_δθ = M diag(σ²) Mᵀ and Σ_angles = M⁻¹ Σ_δθ M⁻ᵀ, with M = B away from
/// gimbal lock and M = I (the σ's taken about the camera axes) within it.
pub fn attitude_sigmas(phi_rad: f64, kappa_rad: f64) -> Matrix3<f64> {
    if phi_rad.cos().abs() < GIMBAL_COS {
        Matrix3::identity()
    } else {
        angle_axes(phi_rad, kappa_rad)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::rotation::so3_log;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn the_angle_axes_turn_angle_increments_into_rotation_increments() {
        let h = 1e-7;
        for (o, p, k) in [
            (0.3, -0.7, 1.9),
            (-2.8, 1.4, -0.2),
            (0.1, FRAC_PI_2 - 1e-3, 0.4),
        ] {
            let r = OmegaPhiKappa::new(o, p, k).matrix();
            let b = angle_axes(p, k);
            for (i, d) in [[h, 0.0, 0.0], [0.0, h, 0.0], [0.0, 0.0, h]]
                .iter()
                .enumerate()
            {
                let r2 = OmegaPhiKappa::new(o + d[0], p + d[1], k + d[2]).matrix();
                let theta = so3_log(&(r.transpose() * r2)) / h;
                assert!(
                    (theta - b.column(i)).norm() < 1e-6,
                    "{i}: {theta} {}",
                    b.column(i)
                );
            }
            assert!((b.determinant() - p.cos()).abs() < 1e-12);
        }
    }

    #[test]
    fn plus_follows_the_rotation_through_gimbal_lock() {
        let m = ExteriorOrientationManifold;
        // A camera looking west along the horizon: φ = 90°.
        let x = [10.0, 20.0, 30.0, 0.2, FRAC_PI_2, -0.3];
        let r0 = OmegaPhiKappa::new(x[3], x[4], x[5]).matrix();
        for d in [
            [0.0, 0.0, 0.0],
            [0.01, -0.02, 0.03],
            [-0.2, 0.0, 0.1],
            [0.0, 1e-9, 0.0],
        ] {
            let delta = [1.0, -2.0, 0.5, d[0], d[1], d[2]];
            let mut out = [0.0; 6];
            m.plus(&x, &delta, &mut out);
            assert_eq!(&out[..3], &[11.0, 18.0, 30.5]);
            let r = OmegaPhiKappa::new(out[3], out[4], out[5]).matrix();
            let want = r0 * so3_exp(&Vector3::from(d));
            assert!((r - want).norm() < 1e-14, "{d:?}: {}", (r - want).norm());
        }
    }
}
