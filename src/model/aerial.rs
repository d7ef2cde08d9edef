//! Aerial control models (paper section 2.3), in the conventions of docs/CONVENTIONS.md (§5).
//!
//! Parameter blocks: EO `[X, Y, Z, ω, φ, κ]` (m, rad), GPS shift S^l `[3]` (m), lever arm
//! A^c `[3]` (m), boresight Υ `[3]` (rad), time offset Δt `[1]` (s), and, for the
//! spatio-temporal model, the exposure's INS/GPS velocity as a nuisance block V `[3]`
//! (m/s) that has its own direct observation ([`VelocityObservation`]).
//!
//! **Position, spatial (eq. 1)**: e = X + R_c^l(Γ)(A^c + N^c) + S − x_obs.
//! **Position, spatio-temporal (eq. 3)**: e = X + R_c^l(Γ)(A^c + N^c) + S − V Δt − x_obs.
//! Jacobians: ∂e/∂X = I, ∂e/∂Γ_k = (∂R/∂Γ_k)(A + N), ∂e/∂S = I, ∂e/∂A = R,
//! ∂e/∂V = −Δt I, ∂e/∂Δt = −V.
//!
//! **Attitude, spatial (eq. 2)** as an observation equation on the INS angles directly:
//! M(Γ, Υ) = R_l'^lᵀ R_c^l(Γ) R_c^b(Υ)ᵀ R_b^b'ᵀ (= R_b'^l'), e = wrap(χ(M) − χ_obs) with
//! χ(M) = (atan2(m21, m11), −asin m31, atan2(m32, m33)) (heading, pitch, roll).
//! **Attitude, spatio-temporal (eq. 4)**: R_b'^l'(χ + v) = M − Ṙ_b'^l' Δt, so
//! e = wrap(χ(M − Ṙ Δt) − χ_obs), with Ṙ the exposure's auxiliary value.
//! Jacobians through dχ/dM: dψ = (m11 dm21 − m21 dm11)/(m11² + m21²),
//! dϑ = −dm31/√(1 − m31²), dγ = (m33 dm32 − m32 dm33)/(m32² + m33²), and
//! ∂M/∂Γ_k = R_l'^lᵀ (∂R_c^l/∂Γ_k) R_c^bᵀ R_b^b'ᵀ, ∂M/∂Υ_k = R_l'^lᵀ R_c^l (∂R_c^b/∂Υ_k)ᵀ R_b^b'ᵀ,
//! ∂M/∂Δt = −Ṙ.

use super::rotation_derivatives::{opk_with_derivatives, opk_with_tangent_derivatives};
use crate::adjust::{split_jacobians, Model};
use crate::frames::rotation::{body_frd_from_body_flu, right_jacobian_inv, so3_log, wrap_pi};
use nalgebra::{Matrix3, Vector3};

/// Heading, pitch, roll of a (nearly orthogonal) matrix, and the derivative of each with
/// respect to a matrix perturbation dM.
fn hpr_and_derivative(m: &Matrix3<f64>) -> ([f64; 3], impl Fn(&Matrix3<f64>) -> [f64; 3] + '_) {
    let h = m[(1, 0)].atan2(m[(0, 0)]);
    let p = -(m[(2, 0)].clamp(-1.0, 1.0)).asin();
    let r = m[(2, 1)].atan2(m[(2, 2)]);
    let d = move |dm: &Matrix3<f64>| {
        let dh = (m[(0, 0)] * dm[(1, 0)] - m[(1, 0)] * dm[(0, 0)])
            / (m[(0, 0)].powi(2) + m[(1, 0)].powi(2));
        let dp = -dm[(2, 0)] / (1.0 - m[(2, 0)].powi(2)).max(1e-300).sqrt();
        let dr = (m[(2, 2)] * dm[(2, 1)] - m[(2, 1)] * dm[(2, 2)])
            / (m[(2, 1)].powi(2) + m[(2, 2)].powi(2));
        [dh, dp, dr]
    };
    ([h, p, r], d)
}

/// INS/GPS position control of one exposure (eq. 1, or eq. 3 when `temporal`).
/// Parameters: EO, shift, lever arm, and (temporal) velocity and Δt.
#[derive(Clone, Debug, PartialEq)]
pub struct PositionControl {
    /// Observed navigation-point position in the mapping frame (m).
    pub observed_m: [f64; 3],
    /// Nodal distance n of N^c = (0, 0, n) (m).
    pub nodal_m: f64,
    pub temporal: bool,
    /// With a shift drift D (m/s) per strip: τ = t − t̄_strip (s), and e gains + D τ.
    pub drift_tau_s: Option<f64>,
}

impl PositionControl {
    /// Whether the parameters include the drift block (after EO, shift, lever arm).
    fn has_drift(&self) -> bool {
        self.drift_tau_s.is_some()
    }
}

impl Model for PositionControl {
    fn residual_count(&self) -> usize {
        3
    }
    fn parameter_sizes(&self) -> &[usize] {
        match (self.has_drift(), self.temporal) {
            (false, false) => &[6, 3, 3],
            (true, false) => &[6, 3, 3, 3],
            (false, true) => &[6, 3, 3, 3, 1],
            (true, true) => &[6, 3, 3, 3, 3, 1],
        }
    }
    fn evaluate(&self, p: &[&[f64]], r: &mut [f64], jac: Option<&mut [f64]>) {
        let (eo, s, a) = (p[0], p[1], p[2]);
        let (rot, drot) = opk_with_tangent_derivatives(eo[3], eo[4], eo[5]);
        let an = Vector3::new(a[0], a[1], a[2] + self.nodal_m);
        let ra = rot * an;
        let k0 = if self.has_drift() { 4 } else { 3 };
        let tau = self.drift_tau_s.unwrap_or(0.0);
        let (v, dt) = if self.temporal {
            (Some(p[k0]), p[k0 + 1][0])
        } else {
            (None, 0.0)
        };
        for i in 0..3 {
            let drift = if self.has_drift() { p[3][i] * tau } else { 0.0 };
            r[i] = eo[i] + ra[i] + s[i] + drift - self.observed_m[i] - v.map_or(0.0, |v| v[i] * dt);
        }
        let Some(j) = jac else { return };
        j.fill(0.0);
        let mut blocks = split_jacobians(j, 3, self.parameter_sizes()).into_iter();
        let (Some(je), Some(js), Some(ja)) = (blocks.next(), blocks.next(), blocks.next()) else {
            return;
        };
        if self.has_drift() {
            if let Some(jd) = blocks.next() {
                for i in 0..3 {
                    jd[i * 3 + i] = tau;
                }
            }
        }
        let dk: [Vector3<f64>; 3] = std::array::from_fn(|k| drot[k] * an);
        for i in 0..3 {
            je[i * 6 + i] = 1.0;
            for k in 0..3 {
                je[i * 6 + 3 + k] = dk[k][i];
            }
            js[i * 3 + i] = 1.0;
            for k in 0..3 {
                ja[i * 3 + k] = rot[(i, k)];
            }
        }
        if let (Some(v), Some(jv), Some(jt)) = (v, blocks.next(), blocks.next()) {
            for i in 0..3 {
                jv[i * 3 + i] = -dt;
                jt[i] = -v[i];
            }
        }
    }
}

/// The residual of a parameter block observed directly, e = x − x_obs, whose Jacobian is the
/// identity (row-major, `observed.len()` square).
fn observed_directly(x: &[f64], observed: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
    let n = observed.len();
    for i in 0..n {
        r[i] = x[i] - observed[i];
    }
    if let Some(j) = jac {
        j.fill(0.0);
        for i in 0..n {
            j[i * n + i] = 1.0;
        }
    }
}

/// A direct observation of the exposure's velocity nuisance block: e = V − v_obs.
#[derive(Clone, Debug, PartialEq)]
pub struct VelocityObservation {
    pub observed_mps: [f64; 3],
}

impl Model for VelocityObservation {
    fn residual_count(&self) -> usize {
        3
    }
    fn parameter_sizes(&self) -> &[usize] {
        &[3]
    }
    fn evaluate(&self, p: &[&[f64]], r: &mut [f64], jac: Option<&mut [f64]>) {
        observed_directly(p[0], &self.observed_mps, r, jac);
    }
}

/// INS attitude control of one exposure (eq. 2, or eq. 4 when `attitude_rate` is given).
/// Parameters: EO, boresight, and (eq. 4) Δt.
#[derive(Clone, Debug, PartialEq)]
pub struct AttitudeControl {
    /// Observed heading, pitch, roll (rad).
    pub observed_rad: [f64; 3],
    /// R_l'^l of this exposure (rigorous or the paper's constant form).
    pub map_from_nav: Matrix3<f64>,
    /// Ṙ_b'^l' (1/s) for eq. 4.
    pub attitude_rate: Option<Matrix3<f64>>,
}

impl Model for AttitudeControl {
    fn residual_count(&self) -> usize {
        3
    }
    fn parameter_sizes(&self) -> &[usize] {
        if self.attitude_rate.is_some() {
            &[6, 3, 1]
        } else {
            &[6, 3]
        }
    }
    fn evaluate(&self, p: &[&[f64]], r: &mut [f64], jac: Option<&mut [f64]>) {
        let (eo, b) = (p[0], p[1]);
        let (map_from_camera, d_map_from_camera) =
            opk_with_tangent_derivatives(eo[3], eo[4], eo[5]);
        let (body_from_camera, d_body_from_camera) = opk_with_derivatives(b[0], b[1], b[2]);
        let camera_from_body = body_from_camera.transpose();
        let nav_from_map = self.map_from_nav.transpose();
        let flu_from_frd = body_frd_from_body_flu().transpose();
        let dt = if self.attitude_rate.is_some() {
            p[2][0]
        } else {
            0.0
        };
        let rdot = self.attitude_rate.unwrap_or_else(Matrix3::zeros);
        // M = R_l^l' R_c^l R_b^c R_b'^b − Ṙ Δt, the implied R_b'^l' at the recorded epoch.
        let m = nav_from_map * map_from_camera * camera_from_body * flu_from_frd - rdot * dt;
        let (hpr, d) = hpr_and_derivative(&m);
        for i in 0..3 {
            r[i] = wrap_pi(hpr[i] - self.observed_rad[i]);
        }
        let Some(j) = jac else { return };
        j.fill(0.0);
        let mut blocks = split_jacobians(j, 3, self.parameter_sizes()).into_iter();
        let (Some(je), Some(jb)) = (blocks.next(), blocks.next()) else {
            return;
        };
        for k in 0..3 {
            let dm = nav_from_map * d_map_from_camera[k] * camera_from_body * flu_from_frd;
            let dv = d(&dm);
            for i in 0..3 {
                je[i * 6 + 3 + k] = dv[i];
            }
            let dm =
                nav_from_map * map_from_camera * d_body_from_camera[k].transpose() * flu_from_frd;
            let dv = d(&dm);
            for i in 0..3 {
                jb[i * 3 + k] = dv[i];
            }
        }
        if let Some(jt) = blocks.next() {
            jt.copy_from_slice(&d(&(-rdot)));
        }
    }
}

/// Relative position control between consecutive exposures 1 → 2 of a strip (eq. 5, or
/// eq. 7 when `temporal`): the t1 control is a constant, the t2 position the observation.
/// e = X1 − X2 + (R1 − R2)(A + N) − [(v1 − V2) Δt] − (x1 − x2).
/// Parameters: EO1, EO2, lever arm, and (temporal) V2 and Δt.
#[derive(Clone, Debug, PartialEq)]
pub struct RelativePositionControl {
    pub x1_m: [f64; 3],
    pub x2_m: [f64; 3],
    /// v1 (m/s), the constant velocity at t1 (eq. 7).
    pub v1_mps: [f64; 3],
    pub nodal_m: f64,
    pub temporal: bool,
}

impl Model for RelativePositionControl {
    fn residual_count(&self) -> usize {
        3
    }
    fn parameter_sizes(&self) -> &[usize] {
        if self.temporal {
            &[6, 6, 3, 3, 1]
        } else {
            &[6, 6, 3]
        }
    }
    fn evaluate(&self, p: &[&[f64]], r: &mut [f64], jac: Option<&mut [f64]>) {
        let (e1, e2, a) = (p[0], p[1], p[2]);
        let (r1, d1) = opk_with_tangent_derivatives(e1[3], e1[4], e1[5]);
        let (r2, d2) = opk_with_tangent_derivatives(e2[3], e2[4], e2[5]);
        let an = Vector3::new(a[0], a[1], a[2] + self.nodal_m);
        let diff = (r1 - r2) * an;
        let (v2, dt) = if self.temporal {
            (Some(p[3]), p[4][0])
        } else {
            (None, 0.0)
        };
        for i in 0..3 {
            let vt = v2.map_or(0.0, |v| (self.v1_mps[i] - v[i]) * dt);
            r[i] = e1[i] - e2[i] + diff[i] - vt - (self.x1_m[i] - self.x2_m[i]);
        }
        let Some(j) = jac else { return };
        j.fill(0.0);
        let mut blocks = split_jacobians(j, 3, self.parameter_sizes()).into_iter();
        let (Some(j1), Some(j2), Some(ja)) = (blocks.next(), blocks.next(), blocks.next()) else {
            return;
        };
        for i in 0..3 {
            j1[i * 6 + i] = 1.0;
            j2[i * 6 + i] = -1.0;
            for k in 0..3 {
                j1[i * 6 + 3 + k] = (d1[k] * an)[i];
                j2[i * 6 + 3 + k] = -(d2[k] * an)[i];
                ja[i * 3 + k] = r1[(i, k)] - r2[(i, k)];
            }
        }
        if let (Some(v), Some(jv), Some(jt)) = (v2, blocks.next(), blocks.next()) {
            for i in 0..3 {
                jv[i * 3 + i] = dt;
                jt[i] = -(self.v1_mps[i] - v[i]);
            }
        }
    }
}

/// Relative attitude control between consecutive exposures 1 → 2 (eq. 6, or eq. 8 with
/// the attitude rates): with N_k = R_b'^l'(χ_k), L_k = R_l'^l at epoch k, Ṅ_k the rates,
/// R1 R2ᵀ = L1 (N1 + Ṅ1 Δt)(N2 + Ṅ2 Δt)ᵀ L2ᵀ, solved for the observed χ2:
/// M = L2ᵀ R2 R1ᵀ L1 (N1 + Ṅ1 Δt) − Ṅ2 Δt, e = wrap(χ(M) − χ2_obs). No boresight appears.
/// Parameters: EO1, EO2, and (rates) Δt.
#[derive(Clone, Debug, PartialEq)]
pub struct RelativeAttitudeControl {
    pub nav_from_body1: Matrix3<f64>,
    pub observed2_rad: [f64; 3],
    pub map_from_nav1: Matrix3<f64>,
    pub map_from_nav2: Matrix3<f64>,
    /// (Ṅ1, Ṅ2) for eq. 8.
    pub rates: Option<(Matrix3<f64>, Matrix3<f64>)>,
}

impl Model for RelativeAttitudeControl {
    fn residual_count(&self) -> usize {
        3
    }
    fn parameter_sizes(&self) -> &[usize] {
        if self.rates.is_some() {
            &[6, 6, 1]
        } else {
            &[6, 6]
        }
    }
    fn evaluate(&self, p: &[&[f64]], r: &mut [f64], jac: Option<&mut [f64]>) {
        let (e1, e2) = (p[0], p[1]);
        let (map_from_camera1, d_map_from_camera1) =
            opk_with_tangent_derivatives(e1[3], e1[4], e1[5]);
        let (map_from_camera2, d_map_from_camera2) =
            opk_with_tangent_derivatives(e2[3], e2[4], e2[5]);
        let dt = if self.rates.is_some() { p[2][0] } else { 0.0 };
        let (rate1, rate2) = self.rates.unwrap_or((Matrix3::zeros(), Matrix3::zeros()));
        let nav_from_body1 = self.nav_from_body1 + rate1 * dt;
        let nav2_from_map = self.map_from_nav2.transpose();
        let map_from_nav1 = self.map_from_nav1;
        let m = nav2_from_map
            * map_from_camera2
            * map_from_camera1.transpose()
            * map_from_nav1
            * nav_from_body1
            - rate2 * dt;
        let (hpr, d) = hpr_and_derivative(&m);
        for i in 0..3 {
            r[i] = wrap_pi(hpr[i] - self.observed2_rad[i]);
        }
        let Some(j) = jac else { return };
        j.fill(0.0);
        let mut blocks = split_jacobians(j, 3, self.parameter_sizes()).into_iter();
        let (Some(j1), Some(j2)) = (blocks.next(), blocks.next()) else {
            return;
        };
        for k in 0..3 {
            let dv1 = d(&(nav2_from_map
                * map_from_camera2
                * d_map_from_camera1[k].transpose()
                * map_from_nav1
                * nav_from_body1));
            let dv2 = d(&(nav2_from_map
                * d_map_from_camera2[k]
                * map_from_camera1.transpose()
                * map_from_nav1
                * nav_from_body1));
            for i in 0..3 {
                j1[i * 6 + 3 + k] = dv1[i];
                j2[i * 6 + 3 + k] = dv2[i];
            }
        }
        if let Some(jt) = blocks.next() {
            jt.copy_from_slice(&d(&(nav2_from_map
                * map_from_camera2
                * map_from_camera1.transpose()
                * map_from_nav1
                * rate1
                - rate2)));
        }
    }
}

/// Position control with the *exact* time offset: the trajectory is re-interpolated at
/// the true epoch t + Δt in every evaluation instead of the first-order term of eq. 3:
/// e = X + R_c^l(Γ)(A + N) + S − x(t + Δt), ∂e/∂Δt = −v(t + Δt).
/// Parameters: EO, shift, lever arm, Δt.
pub struct PositionControlExact {
    pub trajectory: std::sync::Arc<crate::trajectory::interpolate::Interpolator>,
    pub frame: crate::frames::MappingFrame,
    /// Recorded epoch, seconds after the trajectory's reference epoch.
    pub t_recorded_s: f64,
    pub nodal_m: f64,
}

impl Model for PositionControlExact {
    fn residual_count(&self) -> usize {
        3
    }
    fn parameter_sizes(&self) -> &[usize] {
        &[6, 3, 3, 1]
    }
    fn evaluate(&self, p: &[&[f64]], r: &mut [f64], jac: Option<&mut [f64]>) {
        let (eo, s, a, dt) = (p[0], p[1], p[2], p[3][0]);
        let Ok(st) = self.trajectory.at(self.t_recorded_s + dt) else {
            r.fill(f64::NAN);
            return;
        };
        let x = self.frame.ecef_to_map(&st.position_ecef_m);
        let v = self.frame.map_from_ecef() * st.velocity_ecef_mps;
        let (rot, drot) = opk_with_tangent_derivatives(eo[3], eo[4], eo[5]);
        let an = Vector3::new(a[0], a[1], a[2] + self.nodal_m);
        let ra = rot * an;
        for i in 0..3 {
            r[i] = eo[i] + ra[i] + s[i] - x[i];
        }
        let Some(j) = jac else { return };
        j.fill(0.0);
        let [je, js, ja, jt] = &mut split_jacobians(j, 3, self.parameter_sizes())[..] else {
            return;
        };
        for i in 0..3 {
            je[i * 6 + i] = 1.0;
            for k in 0..3 {
                je[i * 6 + 3 + k] = (drot[k] * an)[i];
                ja[i * 3 + k] = rot[(i, k)];
            }
            js[i * 3 + i] = 1.0;
            jt[i] = -v[i];
        }
    }
}

/// Attitude control with the exact time offset: the INS attitude is re-interpolated at
/// t + Δt, e = wrap(χ(M(Γ, Υ)) − χ(t + Δt)), ∂e/∂Δt = −dχ/dM · Ṙ_b'^l'(t + Δt).
/// Parameters: EO, boresight, Δt.
pub struct AttitudeControlExact {
    pub trajectory: std::sync::Arc<crate::trajectory::interpolate::Interpolator>,
    pub t_recorded_s: f64,
    pub map_from_nav: Matrix3<f64>,
}

impl Model for AttitudeControlExact {
    fn residual_count(&self) -> usize {
        3
    }
    fn parameter_sizes(&self) -> &[usize] {
        &[6, 3, 1]
    }
    fn evaluate(&self, p: &[&[f64]], r: &mut [f64], jac: Option<&mut [f64]>) {
        let (eo, b, dt) = (p[0], p[1], p[2][0]);
        let st = match self.trajectory.at(self.t_recorded_s + dt) {
            Ok(st) => st,
            Err(_) => {
                r.fill(f64::NAN);
                return;
            }
        };
        let (Some(nav), Some(ndot)) = (st.nav_from_body, st.nav_from_body_rate) else {
            r.fill(f64::NAN);
            return;
        };
        let (obs, dobs) = hpr_and_derivative(&nav);
        let (map_from_camera, d_map_from_camera) =
            opk_with_tangent_derivatives(eo[3], eo[4], eo[5]);
        let (body_from_camera, d_body_from_camera) = opk_with_derivatives(b[0], b[1], b[2]);
        let camera_from_body = body_from_camera.transpose();
        let nav_from_map = self.map_from_nav.transpose();
        let flu_from_frd = body_frd_from_body_flu().transpose();
        let m = nav_from_map * map_from_camera * camera_from_body * flu_from_frd;
        let (hpr, d) = hpr_and_derivative(&m);
        for i in 0..3 {
            r[i] = wrap_pi(hpr[i] - obs[i]);
        }
        let Some(j) = jac else { return };
        j.fill(0.0);
        let [je, jb, jt] = &mut split_jacobians(j, 3, self.parameter_sizes())[..] else {
            return;
        };
        for k in 0..3 {
            let dv = d(&(nav_from_map * d_map_from_camera[k] * camera_from_body * flu_from_frd));
            let dw = d(&(nav_from_map
                * map_from_camera
                * d_body_from_camera[k].transpose()
                * flu_from_frd));
            for i in 0..3 {
                je[i * 6 + 3 + k] = dv[i];
                jb[i * 3 + k] = dw[i];
            }
        }
        let dt_obs = dobs(&ndot);
        for i in 0..3 {
            jt[i] = -dt_obs[i];
        }
    }
}

/// An exterior orientation observed directly (an external aerial triangulation):
/// e = (X − X_obs, log(R(Γ_obs)ᵀ R(Γ))) — the centre's difference and the rotation from the
/// observed attitude to the estimated one, about the camera axes (never a difference of
/// angles, which has no meaning at φ = ±90°) —, or the centre alone, e = X − X_obs, when
/// the triangulation gives no attitude. Jacobians in the EO's tangent space
/// ([`crate::model::attitude`]): ∂e/∂δX = I, ∂e_att/∂δθ = J_r⁻¹(e_att). The angles' σ's
/// become the covariance of e_att in the builder ([`crate::model::attitude::attitude_sigmas`]).
#[derive(Clone, Debug, PartialEq)]
pub struct EoObservation {
    /// X, Y, Z (m), ω, φ, κ (rad; unused without `attitude`).
    pub observed: [f64; 6],
    /// Whether ω, φ, κ are observed.
    pub attitude: bool,
    /// R(ω, φ, κ) observed, transposed.
    camera_from_map_observed: Matrix3<f64>,
}

impl EoObservation {
    pub fn new(observed: [f64; 6], attitude: bool) -> EoObservation {
        let r = crate::frames::OmegaPhiKappa::new(observed[3], observed[4], observed[5]).matrix();
        EoObservation {
            observed,
            attitude,
            camera_from_map_observed: r.transpose(),
        }
    }
}

impl Model for EoObservation {
    fn residual_count(&self) -> usize {
        if self.attitude {
            6
        } else {
            3
        }
    }
    fn parameter_sizes(&self) -> &[usize] {
        &[6]
    }
    fn evaluate(&self, p: &[&[f64]], r: &mut [f64], jac: Option<&mut [f64]>) {
        let eo = p[0];
        for i in 0..3 {
            r[i] = eo[i] - self.observed[i];
        }
        let e_att = self.attitude.then(|| {
            let (map_from_camera, _) = opk_with_tangent_derivatives(eo[3], eo[4], eo[5]);
            so3_log(&(self.camera_from_map_observed * map_from_camera))
        });
        if let Some(e) = e_att {
            r[3..6].copy_from_slice(e.as_slice());
        }
        if let Some(j) = jac {
            j.fill(0.0);
            for i in 0..3 {
                j[i * 6 + i] = 1.0;
            }
            if let Some(e) = e_att {
                let jr = right_jacobian_inv(&e);
                for a in 0..3 {
                    for b in 0..3 {
                        j[(3 + a) * 6 + 3 + b] = jr[(a, b)];
                    }
                }
            }
        }
    }
}

/// A ground control point: the point block observed directly, e = P − P_obs.
#[derive(Clone, Debug, PartialEq)]
pub struct PointObservation {
    pub observed_m: [f64; 3],
}

impl Model for PointObservation {
    fn residual_count(&self) -> usize {
        3
    }
    fn parameter_sizes(&self) -> &[usize] {
        &[3]
    }
    fn evaluate(&self, p: &[&[f64]], r: &mut [f64], jac: Option<&mut [f64]>) {
        observed_directly(p[0], &self.observed_m, r, jac);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::adjust::{check_jacobians_on, JacobianReport, Manifold};
    use crate::frames::rotation::map_from_nav_rigorous;
    use crate::model::attitude::ExteriorOrientationManifold;

    /// The checker with the exterior orientations (the first `eos` blocks) on their
    /// manifold: the models differentiate with respect to the rotation increment.
    fn check_jacobians(m: &dyn Model, params: &[&[f64]], step: f64) -> JacobianReport {
        check(m, params, 1, step)
    }

    fn check(m: &dyn Model, params: &[&[f64]], eos: usize, step: f64) -> JacobianReport {
        let on = ExteriorOrientationManifold;
        let manifolds: Vec<Option<&dyn Manifold>> = (0..params.len())
            .map(|k| (k < eos).then_some(&on as &dyn Manifold))
            .collect();
        check_jacobians_on(m, params, &manifolds, step)
    }

    #[test]
    fn position_control_jacobians_at_a_generic_state() {
        let eo = [120.0, -40.0, 1300.0, 0.03, -0.05, 1.7];
        let (s, a, v, dt) = (
            [0.1, -0.2, 0.3],
            [0.4, -0.3, 1.1],
            [60.0, -35.0, 1.5],
            [0.012],
        );
        for temporal in [false, true] {
            let drift = [0.002, -0.001, 0.0005];
            for with_drift in [false, true] {
                let m = PositionControl {
                    observed_m: [119.0, -41.0, 1301.0],
                    nodal_m: 0.05,
                    temporal,
                    drift_tau_s: with_drift.then_some(-37.5),
                };
                let mut params: Vec<&[f64]> = vec![&eo, &s, &a];
                if with_drift {
                    params.push(&drift);
                }
                if temporal {
                    params.push(&v);
                    params.push(&dt);
                }
                let rep = check_jacobians(&m, &params, 1e-6);
                assert!(
                    rep.max_error < 1e-7,
                    "temporal {temporal} drift {with_drift}: {rep:?}"
                );
            }
        }
    }

    #[test]
    fn attitude_control_jacobians_at_a_generic_state() {
        let eo = [0.0, 0.0, 1200.0, 0.02, -0.04, 2.9];
        let b = [0.003, -0.002, 0.01];
        let rdot = Matrix3::new(0.01, -0.02, 0.003, 0.02, 0.004, -0.01, -0.002, 0.01, 0.0);
        for rate in [None, Some(rdot)] {
            let m = AttitudeControl {
                observed_rad: [1.4, 0.03, -0.02],
                map_from_nav: map_from_nav_rigorous(0.79, 0.16, 0.7905, 0.161),
                attitude_rate: rate,
            };
            let dt = [0.02];
            let params: Vec<&[f64]> = if rate.is_some() {
                vec![&eo, &b, &dt]
            } else {
                vec![&eo, &b]
            };
            let rep = check_jacobians(&m, &params, 1e-7);
            assert!(rep.max_error < 1e-6, "{rate:?}: {rep:?}");
        }
    }

    #[test]
    fn relative_control_jacobians_at_a_generic_state() {
        use crate::frames::rotation::HeadingPitchRoll;
        let e1 = [100.0, 20.0, 1250.0, 0.02, -0.03, 1.4];
        let e2 = [830.0, 35.0, 1248.0, -0.01, 0.02, 1.45];
        let (a, v2, dt) = ([0.3, -0.2, 1.1], [71.0, 2.0, 0.5], [0.015]);
        for temporal in [false, true] {
            let m = RelativePositionControl {
                x1_m: [100.5, 20.2, 1251.0],
                x2_m: [830.4, 35.1, 1249.2],
                v1_mps: [70.0, 1.5, 0.2],
                nodal_m: 0.02,
                temporal,
            };
            let params: Vec<&[f64]> = if temporal {
                vec![&e1, &e2, &a, &v2, &dt]
            } else {
                vec![&e1, &e2, &a]
            };
            let rep = check(&m, &params, 2, 1e-6);
            assert!(rep.max_error < 1e-7, "position {temporal}: {rep:?}");
        }
        let n1dot = Matrix3::new(0.01, -0.02, 0.003, 0.02, 0.004, -0.01, -0.002, 0.01, 0.0);
        for rates in [None, Some((n1dot, n1dot * 0.7))] {
            let m = RelativeAttitudeControl {
                nav_from_body1: HeadingPitchRoll::new(1.5, 0.03, -0.02).nav_from_body(),
                observed2_rad: [1.52, 0.02, 0.01],
                map_from_nav1: map_from_nav_rigorous(0.79, 0.16, 0.7905, 0.161),
                map_from_nav2: map_from_nav_rigorous(0.79, 0.16, 0.7906, 0.1615),
                rates,
            };
            let params: Vec<&[f64]> = if rates.is_some() {
                vec![&e1, &e2, &dt]
            } else {
                vec![&e1, &e2]
            };
            let rep = check(&m, &params, 2, 1e-7);
            assert!(rep.max_error < 1e-6, "attitude {rates:?}: {rep:?}");
        }
    }

    #[test]
    fn exact_time_offset_jacobians_on_an_analytic_trajectory() {
        use crate::trajectory::analytic::CoordinatedTurn;
        use crate::trajectory::interpolate::{AttitudeMethod, Interpolator};
        let turn = CoordinatedTurn::example();
        let traj = turn.sample(crate::frames::GpsTime::EPOCH, 50.0, 20.0, true, true);
        let interp = std::sync::Arc::new(
            Interpolator::new(&traj, 1.0, AttitudeMethod::GyroHermite).unwrap(),
        );
        let eo = [-480.0, 190.0, 1199.0, 0.02, -0.03, 1.2];
        let (s, a, b, dt) = (
            [0.1, -0.2, 0.3],
            [0.4, -0.3, 1.1],
            [0.003, -0.002, 0.01],
            [0.137],
        );
        let m = PositionControlExact {
            trajectory: interp.clone(),
            frame: turn.frame,
            t_recorded_s: 5.3,
            nodal_m: 0.0,
        };
        // A larger step: ECEF coordinates (~6e6 m) make 1e-6 s differences noisy.
        let rep = check_jacobians(&m, &[&eo, &s, &a, &dt], 1e-4);
        assert!(rep.max_error < 1e-5, "position: {rep:?}");
        let m = AttitudeControlExact {
            trajectory: interp,
            t_recorded_s: 5.3,
            map_from_nav: map_from_nav_rigorous(0.78, 0.15, 0.785, 0.157),
        };
        let rep = check_jacobians(&m, &[&eo, &b, &dt], 1e-5);
        assert!(rep.max_error < 1e-5, "attitude: {rep:?}");
    }

    #[test]
    fn attitude_control_is_zero_when_eq_2_holds() {
        // Build Γ from χ and Υ by eq. 2 and check the residual vanishes.
        use crate::frames::rotation::{HeadingPitchRoll, OmegaPhiKappa};
        let chi = HeadingPitchRoll::new(-2.0, 0.04, 0.1);
        let ups = OmegaPhiKappa::new(0.001, -0.002, 0.003);
        let l = map_from_nav_rigorous(0.79, 0.16, 0.7905, 0.161);
        let rc = l * chi.nav_from_body() * body_frd_from_body_flu() * ups.matrix();
        let g = OmegaPhiKappa::from_matrix(&rc);
        let m = AttitudeControl {
            observed_rad: [chi.heading_rad, chi.pitch_rad, chi.roll_rad],
            map_from_nav: l,
            attitude_rate: None,
        };
        let mut r = [0.0; 3];
        m.evaluate(
            &[
                &[0.0, 0.0, 0.0, g.omega_rad, g.phi_rad, g.kappa_rad],
                &[ups.omega_rad, ups.phi_rad, ups.kappa_rad],
            ],
            &mut r,
            None,
        );
        assert!(r.iter().all(|v| v.abs() < 1e-12), "{r:?}");
    }

    #[test]
    fn eo_observation_jacobians_hold_at_gimbal_lock_and_the_residual_is_a_rotation() {
        use std::f64::consts::FRAC_PI_2;
        for (observed, eo) in [
            (
                [100.0, 20.0, 1250.0, 0.02, -0.03, 1.4],
                [100.3, 19.8, 1250.5, 0.025, -0.028, 1.41],
            ),
            // A camera looking east along the horizon, observed and estimated.
            (
                [100.0, 20.0, 30.0, 0.3, FRAC_PI_2, -0.4],
                [100.3, 19.8, 30.5, 0.31, FRAC_PI_2 - 0.002, -0.39],
            ),
        ] {
            let m = EoObservation::new(observed, true);
            let rep = check_jacobians(&m, &[&eo], 1e-6);
            assert!(rep.max_error < 1e-7, "{observed:?}: {rep:?}");
            // At the observed values the residual vanishes; a rotation δ about the camera
            // axes gives δ.
            let mut r = [0.0; 6];
            m.evaluate(&[&observed], &mut r, None);
            assert!(r.iter().all(|v| v.abs() < 1e-12), "{r:?}");
            let mut turned = [0.0; 6];
            ExteriorOrientationManifold.plus(
                &observed,
                &[0.0, 0.0, 0.0, 1e-3, -2e-3, 5e-4],
                &mut turned,
            );
            m.evaluate(&[&turned], &mut r, None);
            assert!(
                (r[3] - 1e-3).abs() < 1e-12
                    && (r[4] + 2e-3).abs() < 1e-12
                    && (r[5] - 5e-4).abs() < 1e-12,
                "{r:?}"
            );
        }
        let centre_only = EoObservation::new([1.0, 2.0, 3.0, 0.0, 0.0, 0.0], false);
        let rep = check_jacobians(&centre_only, &[&[1.1, 2.2, 3.3, 0.3, FRAC_PI_2, 0.1]], 1e-6);
        assert!(rep.max_error < 1e-9, "{rep:?}");
    }

    #[test]
    fn aerial_control_jacobians_hold_at_gimbal_lock() {
        let eo = [120.0, -40.0, 1300.0, 0.03, std::f64::consts::FRAC_PI_2, 1.7];
        let m = PositionControl {
            observed_m: [119.0, -41.0, 1301.0],
            nodal_m: 0.05,
            temporal: false,
            drift_tau_s: None,
        };
        let rep = check_jacobians(&m, &[&eo, &[0.1, -0.2, 0.3], &[0.4, -0.3, 1.1]], 1e-6);
        assert!(rep.max_error < 1e-7, "{rep:?}");
    }
}
