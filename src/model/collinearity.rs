//! Collinearity (the frame camera's sensor model), docs/CONVENTIONS.md §4:
//!
//! p = Rᵀ (P − X), R = R_c^l(ω, φ, κ) = R1(ω) R2(φ) R3(κ),
//! x = x0 − c · p_x / p_z,  y = y0 − c · p_y / p_z   (mm, camera frame),
//!
//! with the projection centre X^l and attitude (ω, φ, κ) in one exterior-orientation
//! block `[X, Y, Z, ω, φ, κ]` (m, rad) and the ground point P^l in a block `[E, N, U]`
//! (m). The misclosure is e = (x(X, Γ, P) − x_obs, y(…) − y_obs).
//!
//! Jacobians: with u = (−c/p_z)(1, 0, −p_x/p_z) and w = (−c/p_z)(0, 1, −p_y/p_z),
//! ∂x/∂P = uᵀ Rᵀ, ∂x/∂X = −uᵀ Rᵀ, ∂x/∂Γ_k = uᵀ (∂R/∂Γ_k)ᵀ (P − X), and likewise for y.
//!
//! R and ∂R/∂Γ_k depend on the exterior orientation only: the engine hands them over once
//! per image ([`EoRotation`], a derivation of the EO block) instead of every observation
//! recomputing them; without them the model computes the same values itself.

use super::rotation_derivatives::{opk_with_tangent_derivatives, EoRotation};
use crate::adjust::{split_jacobians, Model};
use nalgebra::Vector3;

/// One image measurement (x, y) in mm of a camera with principal distance c and principal point (x0, y0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Collinearity {
    pub x_mm: f64,
    pub y_mm: f64,
    pub c_mm: f64,
    pub x0_mm: f64,
    pub y0_mm: f64,
}

impl Collinearity {
    /// The image coordinates (mm) of `point` seen from exterior orientation `eo`.
    pub fn project(&self, eo: &[f64], point: &[f64]) -> Option<(f64, f64)> {
        let (r, _) = opk_with_tangent_derivatives(eo[3], eo[4], eo[5]);
        let d = Vector3::new(point[0] - eo[0], point[1] - eo[1], point[2] - eo[2]);
        let p = r.transpose() * d;
        if p[2].abs() < 1e-12 {
            return None;
        }
        Some((
            self.x0_mm - self.c_mm * p[0] / p[2],
            self.y0_mm - self.c_mm * p[1] / p[2],
        ))
    }
}

impl Model for Collinearity {
    fn residual_count(&self) -> usize {
        2
    }
    fn parameter_sizes(&self) -> &[usize] {
        &[6, 3]
    }

    fn evaluate(&self, params: &[&[f64]], residuals: &mut [f64], jacobians: Option<&mut [f64]>) {
        self.evaluate_derived(params, &[], residuals, jacobians);
    }

    /// With the exterior orientation's R and derivatives ([`EoRotation`]) when given.
    fn evaluate_derived(
        &self,
        params: &[&[f64]],
        derived: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<&mut [f64]>,
    ) {
        let (eo, pt) = (params[0], params[1]);
        let mut store = None;
        let (r, dr) = EoRotation::of(eo, derived.first().copied().unwrap_or(&[]), &mut store);
        let d = Vector3::new(pt[0] - eo[0], pt[1] - eo[1], pt[2] - eo[2]);
        let p = r.transpose() * d;
        let c = self.c_mm;
        let iz = 1.0 / p[2];
        residuals[0] = self.x0_mm - c * p[0] * iz - self.x_mm;
        residuals[1] = self.y0_mm - c * p[1] * iz - self.y_mm;
        let Some(j) = jacobians else { return };
        // Rows of ∂(x, y)/∂p.
        let u = Vector3::new(-c * iz, 0.0, c * p[0] * iz * iz);
        let w = Vector3::new(0.0, -c * iz, c * p[1] * iz * iz);
        // ∂/∂P = (u, w)ᵀ Rᵀ: rows are R u, R w.
        let ru = r * u;
        let rw = r * w;
        // ∂/∂EO (2 × 6) then ∂/∂P (2 × 3), row-major: split here rather than through
        // `split_jacobians`, whose list of slices costs as much as these products.
        let Some((je, rest)) = j.split_at_mut_checked(12) else {
            return;
        };
        let Some(jp) = rest.get_mut(..6) else {
            return;
        };
        for k in 0..3 {
            jp[k] = ru[k];
            jp[3 + k] = rw[k];
            je[k] = -ru[k];
            je[6 + k] = -rw[k];
        }
        for k in 0..3 {
            let dp = dr[k].transpose() * d;
            je[3 + k] = u.dot(&dp);
            je[9 + k] = w.dot(&dp);
        }
    }
}

/// Collinearity with self-calibration of interior orientation and lens distortion.
///
/// With x̄ = −c p_x/p_z, ȳ = −c p_y/p_z (the ideal coordinates about the principal point)
/// and r² = x̄² + ȳ²:
/// x = x0 + x̄ (1 + k1 r² + k2 r⁴) + p1 (r² + 2x̄²) + 2 p2 x̄ȳ,
/// y = y0 + ȳ (1 + k1 r² + k2 r⁴) + 2 p1 x̄ȳ + p2 (r² + 2ȳ²)
/// (radial and decentring distortion). Blocks: EO [6], point [3], interior orientation
/// [c, x0, y0] (mm), distortion [k1 (1/mm²), k2 (1/mm⁴), p1, p2 (1/mm)].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CollinearitySelfCal {
    pub x_mm: f64,
    pub y_mm: f64,
}

impl Model for CollinearitySelfCal {
    fn residual_count(&self) -> usize {
        2
    }
    fn parameter_sizes(&self) -> &[usize] {
        &[6, 3, 3, 4]
    }

    fn evaluate(&self, params: &[&[f64]], residuals: &mut [f64], jacobians: Option<&mut [f64]>) {
        self.evaluate_derived(params, &[], residuals, jacobians);
    }

    /// With the exterior orientation's R and derivatives ([`EoRotation`]) when given.
    fn evaluate_derived(
        &self,
        params: &[&[f64]],
        derived: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<&mut [f64]>,
    ) {
        let (eo, pt, io, dist) = (params[0], params[1], params[2], params[3]);
        let (c, x0, y0) = (io[0], io[1], io[2]);
        let (k1, k2, p1, p2) = (dist[0], dist[1], dist[2], dist[3]);
        let mut store = None;
        let (r, dr) = EoRotation::of(eo, derived.first().copied().unwrap_or(&[]), &mut store);
        let d = Vector3::new(pt[0] - eo[0], pt[1] - eo[1], pt[2] - eo[2]);
        let p = r.transpose() * d;
        let iz = 1.0 / p[2];
        let (xb, yb) = (-c * p[0] * iz, -c * p[1] * iz);
        let r2 = xb * xb + yb * yb;
        let f = 1.0 + k1 * r2 + k2 * r2 * r2;
        residuals[0] = x0 + xb * f + p1 * (r2 + 2.0 * xb * xb) + 2.0 * p2 * xb * yb - self.x_mm;
        residuals[1] = y0 + yb * f + 2.0 * p1 * xb * yb + p2 * (r2 + 2.0 * yb * yb) - self.y_mm;
        let Some(j) = jacobians else { return };
        // ∂(x, y)/∂(x̄, ȳ).
        let df = 2.0 * k1 + 4.0 * k2 * r2; // ∂f/∂(r²)
        let dxdxb = f + xb * df * 2.0 * xb + p1 * 6.0 * xb + 2.0 * p2 * yb;
        let dxdyb = xb * df * 2.0 * yb + p1 * 2.0 * yb + 2.0 * p2 * xb;
        let dydxb = yb * df * 2.0 * xb + 2.0 * p1 * yb + p2 * 2.0 * xb;
        let dydyb = f + yb * df * 2.0 * yb + 2.0 * p1 * xb + p2 * 6.0 * yb;
        // ∂(x̄, ȳ)/∂p.
        let u = Vector3::new(-c * iz, 0.0, c * p[0] * iz * iz);
        let w = Vector3::new(0.0, -c * iz, c * p[1] * iz * iz);
        let gx = u * dxdxb + w * dxdyb;
        let gy = u * dydxb + w * dydyb;
        let (rgx, rgy) = (r * gx, r * gy);
        let [je, jp, ji, jd] = &mut split_jacobians(j, 2, self.parameter_sizes())[..] else {
            return;
        };
        for k in 0..3 {
            jp[k] = rgx[k];
            jp[3 + k] = rgy[k];
            je[k] = -rgx[k];
            je[6 + k] = -rgy[k];
        }
        for k in 0..3 {
            let dp = dr[k].transpose() * d;
            je[3 + k] = gx.dot(&dp);
            je[9 + k] = gy.dot(&dp);
        }
        // Interior orientation: ∂x̄/∂c = x̄/c.
        let (dxbc, dybc) = (xb / c, yb / c);
        ji.copy_from_slice(&[
            dxdxb * dxbc + dxdyb * dybc,
            1.0,
            0.0,
            dydxb * dxbc + dydyb * dybc,
            0.0,
            1.0,
        ]);
        jd.copy_from_slice(&[
            xb * r2,
            xb * r2 * r2,
            r2 + 2.0 * xb * xb,
            2.0 * xb * yb,
            yb * r2,
            yb * r2 * r2,
            2.0 * xb * yb,
            r2 + 2.0 * yb * yb,
        ]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::adjust::{check_jacobians_on, JacobianReport, Manifold};
    use crate::model::attitude::ExteriorOrientationManifold;

    /// The checker with the exterior orientation (the first block) on its manifold.
    fn check_on_so3(m: &dyn Model, params: &[&[f64]], step: f64) -> JacobianReport {
        let on = ExteriorOrientationManifold;
        let mut manifolds: Vec<Option<&dyn Manifold>> = vec![None; params.len()];
        manifolds[0] = Some(&on);
        check_jacobians_on(m, params, &manifolds, step)
    }

    #[test]
    fn with_the_eo_rotation_handed_over_both_models_give_the_same_bits() {
        use crate::adjust::DerivedQuantities;
        let eo = [100.0, -50.0, 1250.0, 0.05, -0.08, 2.3];
        let (pt, io, dist) = (
            [180.0, 30.0, 40.0],
            [150.2, 0.01, -0.02],
            [2e-8, -1e-13, 3e-7, -2e-7],
        );
        let mut rot = vec![0.0; EoRotation.size()];
        EoRotation.derive(&eo, &mut rot);
        let plain = Collinearity {
            x_mm: 12.0,
            y_mm: -40.0,
            c_mm: 150.0,
            x0_mm: 0.01,
            y0_mm: -0.02,
        };
        let selfcal = CollinearitySelfCal {
            x_mm: 12.0,
            y_mm: -40.0,
        };
        let cases: [(&dyn Model, Vec<&[f64]>); 2] = [
            (&plain, vec![&eo, &pt]),
            (&selfcal, vec![&eo, &pt, &io, &dist]),
        ];
        for (model, params) in cases {
            let n: usize = model.parameter_sizes().iter().sum::<usize>() * 2;
            let (mut e0, mut j0) = ([0.0; 2], vec![0.0; n]);
            model.evaluate(&params, &mut e0, Some(&mut j0));
            let mut derived: Vec<&[f64]> = vec![&[]; params.len()];
            // Given (in place), of the wrong size (ignored: computed), or none.
            for given in [&rot[..], &rot[..35], &[]] {
                derived[0] = given;
                let (mut e, mut j) = ([0.0; 2], vec![0.0; n]);
                model.evaluate_derived(&params, &derived, &mut e, Some(&mut j));
                assert_eq!(e.map(f64::to_bits), e0.map(f64::to_bits));
                assert!(j.iter().zip(&j0).all(|(a, b)| a.to_bits() == b.to_bits()));
            }
        }
        // The derived values are R and its derivatives, column by column.
        let (r, d) = opk_with_tangent_derivatives(eo[3], eo[4], eo[5]);
        assert_eq!(&rot[..9], r.as_slice());
        assert_eq!(&rot[27..], d[2].as_slice());
    }

    #[test]
    fn every_jacobian_matches_central_differences_at_a_tilted_camera() {
        let m = Collinearity {
            x_mm: 12.0,
            y_mm: -40.0,
            c_mm: 150.0,
            x0_mm: 0.01,
            y0_mm: -0.02,
        };
        let pt = [180.0, 30.0, 40.0];
        // Tilted, and a camera looking east along the horizon (φ = 90°: gimbal lock of
        // the angles, nothing singular for the rotation).
        for eo in [
            [100.0, -50.0, 1250.0, 0.05, -0.08, 2.3],
            [100.0, -50.0, 40.0, 0.3, std::f64::consts::FRAC_PI_2, -0.4],
        ] {
            let rep = check_on_so3(&m, &[&eo, &pt], 1e-6);
            assert!(rep.max_error < 1e-6, "{eo:?}: {rep:?}");
        }
    }

    #[test]
    fn self_calibration_jacobians_at_a_distorted_tilted_camera() {
        let m = CollinearitySelfCal {
            x_mm: 12.0,
            y_mm: -40.0,
        };
        let eo = [100.0, -50.0, 1250.0, 0.05, -0.08, 2.3];
        let pt = [180.0, 30.0, 40.0];
        let io = [150.2, 0.01, -0.02];
        let dist = [2e-8, -1e-13, 3e-7, -2e-7];
        // x and y are linear in the distortion coefficients, so the checker's absolute
        // step (1e-6) is exact for them despite their small values.
        let full = check_on_so3(&m, &[&eo, &pt, &io, &dist], 1e-6);
        assert!(full.max_error < 1e-5, "{full:?}");
        // With zero distortion and the same IO it equals the plain model.
        let plain = Collinearity {
            x_mm: 12.0,
            y_mm: -40.0,
            c_mm: 150.2,
            x0_mm: 0.01,
            y0_mm: -0.02,
        };
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        m.evaluate(&[&eo, &pt, &io, &[0.0; 4]], &mut a, None);
        plain.evaluate(&[&eo, &pt], &mut b, None);
        assert!((a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12);
    }

    #[test]
    fn a_nadir_camera_sees_a_point_below_it_at_the_principal_point() {
        let m = Collinearity {
            x_mm: 0.0,
            y_mm: 0.0,
            c_mm: 150.0,
            x0_mm: 0.0,
            y0_mm: 0.0,
        };
        let (x, y) = m
            .project(&[10.0, 20.0, 1200.0, 0.0, 0.0, 0.0], &[10.0, 20.0, 0.0])
            .unwrap();
        assert!(x.abs() < 1e-12 && y.abs() < 1e-12);
        // A point 120 m east at 1200 m below: x = −c p_x/p_z = −150 · 120 / −1200 = 15 mm.
        let (x, _) = m
            .project(&[0.0, 0.0, 1200.0, 0.0, 0.0, 0.0], &[120.0, 0.0, 0.0])
            .unwrap();
        assert!((x - 15.0).abs() < 1e-12);
    }
}
