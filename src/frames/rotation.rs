//! Elementary rotations, the two Euler conventions and the fixed frame rotations of
//! docs/CONVENTIONS.md (§2 frames, §3 angles).
//!
//! - Active elementary rotations R1, R2, R3 (about x, y, z).
//! - INS attitude χ = (ψ, ϑ, γ) (heading, pitch, roll): `nav_from_body` =
//!   R_b'^l'(χ) = R3(ψ) R2(ϑ) R1(γ). Inverse: ϑ = −asin r31, γ = atan2(r32, r33),
//!   ψ = atan2(r21, r11).
//! - Camera attitude Γ = (ω, φ, κ): `map_from_camera` = R_c^l(Γ) = R1(ω) R2(φ) R3(κ).
//!   Inverse: φ = asin r13, ω = atan2(−r23, r33), κ = atan2(−r12, r11).
//! - Boresight Υ: `body_from_camera` = R_c^b(Υ) = R1(υx) R2(υy) R3(υz) (same form as Γ).
//! - R_b^b' = diag(1, −1, −1) (forward-left-up → forward-right-down).
//! - R_l'^l (`map_from_nav`), constant form of the paper: [[0,1,0],[1,0,0],[0,0,−1]];
//!   rigorous form: R_e^l(φ0, λ0) · R_l'^e(φ, λ).
//! - `skew(w)` = [w×], so that [w×] v = w × v; `so3_exp`/`so3_log` are the rotation-vector
//!   maps (Rodrigues), and `right_jacobian_inv` is J_r⁻¹ of SO(3).

use super::geodesy::{enu_from_ecef, ned_from_ecef};
use nalgebra::{Matrix3, Vector3};

/// Rotation about x by `a` (active).
/// How far from unit length a quaternion read from a file may be (|‖q‖ − 1|): values
/// printed with three or more decimals, or converted through f32, stay well inside 1 %;
/// anything further is not an attitude (a wrong column, a scaled or garbled value).
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-2;

/// A deviation from unit length below this is rounding, not worth a warning.
pub const QUATERNION_NORM_NOTE: f64 = 1e-6;

/// The one intake of quaternions from files (CSV columns, ROS/Foxglove messages, /tf): the
/// components (w, x, y, z) as given → the normalised rotation and |‖q‖ − 1|, for the reader
/// to warn about when it exceeds [`QUATERNION_NORM_NOTE`]; refused with the reason when a
/// component is not finite or the norm is not within [`QUATERNION_NORM_TOLERANCE`] of 1.
pub fn unit_quaternion(
    w: f64,
    x: f64,
    y: f64,
    z: f64,
) -> Result<(nalgebra::UnitQuaternion<f64>, f64), String> {
    let q = nalgebra::Quaternion::new(w, x, y, z);
    let norm = q.norm();
    let deviation = (norm - 1.0).abs();
    if deviation.is_nan() || deviation > QUATERNION_NORM_TOLERANCE {
        return Err(format!(
            "quaternion (w {w}, x {x}, y {y}, z {z}) has norm {norm:.6}: a unit quaternion is expected (within {QUATERNION_NORM_TOLERANCE})"
        ));
    }
    Ok((nalgebra::UnitQuaternion::from_quaternion(q), deviation))
}

pub fn r1(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// Rotation about y by `a` (active).
pub fn r2(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// Rotation about z by `a` (active).
pub fn r3(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Wraps an angle to (−π, π].
pub fn wrap_pi(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let mut r = a.rem_euclid(two_pi);
    if r > std::f64::consts::PI {
        r -= two_pi;
    }
    r
}

/// INS attitude angles (rad): heading ψ (clockwise from north), pitch ϑ, roll γ.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HeadingPitchRoll {
    pub heading_rad: f64,
    pub pitch_rad: f64,
    pub roll_rad: f64,
}

impl HeadingPitchRoll {
    pub fn new(heading_rad: f64, pitch_rad: f64, roll_rad: f64) -> Self {
        HeadingPitchRoll {
            heading_rad,
            pitch_rad,
            roll_rad,
        }
    }

    /// From heading, pitch, roll in degrees, the heading wrapped into (−π, π].
    pub fn from_deg(hpr_deg: [f64; 3]) -> Self {
        Self::new(
            wrap_pi(hpr_deg[0].to_radians()),
            hpr_deg[1].to_radians(),
            hpr_deg[2].to_radians(),
        )
    }

    /// R_b'^l'(χ) = R3(ψ) R2(ϑ) R1(γ).
    pub fn nav_from_body(&self) -> Matrix3<f64> {
        r3(self.heading_rad) * r2(self.pitch_rad) * r1(self.roll_rad)
    }

    /// Angles of a rotation R_b'^l'; heading in (−π, π].
    pub fn from_nav_from_body(r: &Matrix3<f64>) -> Self {
        let pitch = (-r[(2, 0)]).clamp(-1.0, 1.0).asin();
        let roll = r[(2, 1)].atan2(r[(2, 2)]);
        let heading = r[(1, 0)].atan2(r[(0, 0)]);
        HeadingPitchRoll::new(heading, pitch, roll)
    }
}

/// Photogrammetric angles (rad) ω, φ, κ.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OmegaPhiKappa {
    pub omega_rad: f64,
    pub phi_rad: f64,
    pub kappa_rad: f64,
}

impl OmegaPhiKappa {
    pub fn new(omega_rad: f64, phi_rad: f64, kappa_rad: f64) -> Self {
        OmegaPhiKappa {
            omega_rad,
            phi_rad,
            kappa_rad,
        }
    }

    /// R1(ω) R2(φ) R3(κ): R_c^l for camera attitude, R_c^b for the boresight.
    pub fn matrix(&self) -> Matrix3<f64> {
        r1(self.omega_rad) * r2(self.phi_rad) * r3(self.kappa_rad)
    }

    /// Angles of a rotation of the form R1(ω) R2(φ) R3(κ), exact everywhere. Near
    /// φ = ±90° (cos φ < 1e-8, gimbal lock: ω and κ turn about nearly the same axis, and
    /// only ω ± κ is well determined) κ keeps the usual formula and ω is taken from the
    /// sum, ω ± κ = atan2(r21, r22), exact to O(cos² φ), so that R(ω, φ, κ) = R to rounding;
    /// near the lock φ comes from atan2(r13, √(r11² + r12²)), whose precision asin loses.
    pub fn from_matrix(r: &Matrix3<f64>) -> Self {
        let cos_phi = r[(0, 0)].hypot(r[(0, 1)]);
        if cos_phi < 1e-8 {
            let phi = r[(0, 2)].atan2(cos_phi);
            let kappa = (-r[(0, 1)]).atan2(r[(0, 0)]);
            let turn = r[(1, 0)].atan2(r[(1, 1)]);
            let omega = if phi > 0.0 {
                turn - kappa
            } else {
                kappa - turn
            };
            return OmegaPhiKappa::new(wrap_pi(omega), phi, kappa);
        }
        let phi = if r[(0, 2)].abs() < 0.99 {
            r[(0, 2)].asin()
        } else {
            r[(0, 2)].atan2(cos_phi)
        };
        let omega = (-r[(1, 2)]).atan2(r[(2, 2)]);
        let kappa = (-r[(0, 1)]).atan2(r[(0, 0)]);
        OmegaPhiKappa::new(omega, phi, kappa)
    }
}

/// R_b^b' = diag(1, −1, −1): IMU forward-left-up to forward-right-down.
pub fn body_frd_from_body_flu() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
}

/// How R_l'^l is formed (docs/CONVENTIONS.md §2); written `rigorous` or `paper-constant`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MapFromNavForm {
    /// R_e^l(φ0, λ0) · R_l'^e(φ, λ): includes meridian convergence (the default).
    #[default]
    Rigorous,
    /// The paper's constant NED→ENU swap (`paper_constant` is read too, as earlier
    /// releases wrote it).
    #[serde(alias = "paper_constant")]
    PaperConstant,
}

/// The paper's constant R_l'^l: NED → ENU.
pub fn map_from_nav_constant() -> Matrix3<f64> {
    Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0)
}

/// R_l'^l = R_e^l(φ0, λ0) · R_l'^e(φ, λ): NED at the vehicle → ENU at the block origin.
pub fn map_from_nav_rigorous(
    origin_lat_rad: f64,
    origin_lon_rad: f64,
    lat_rad: f64,
    lon_rad: f64,
) -> Matrix3<f64> {
    enu_from_ecef(origin_lat_rad, origin_lon_rad) * ned_from_ecef(lat_rad, lon_rad).transpose()
}

/// [w×]: the skew-symmetric matrix with [w×] v = w × v.
pub fn skew(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w[2], w[1], w[2], 0.0, -w[0], -w[1], w[0], 0.0)
}

/// The vector w of a skew-symmetric matrix [w×] (its antisymmetric part, if not exactly skew).
pub fn unskew(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        0.5 * (m[(2, 1)] - m[(1, 2)]),
        0.5 * (m[(0, 2)] - m[(2, 0)]),
        0.5 * (m[(1, 0)] - m[(0, 1)]),
    )
}

/// Rodrigues: exp([θ×]).
pub fn so3_exp(theta: &Vector3<f64>) -> Matrix3<f64> {
    let a = theta.norm();
    let k = skew(theta);
    if a < 1e-8 {
        return Matrix3::identity() + k + 0.5 * k * k;
    }
    Matrix3::identity() + (a.sin() / a) * k + ((1.0 - a.cos()) / (a * a)) * k * k
}

/// Rotation vector θ with exp([θ×]) = R, |θ| ≤ π.
pub fn so3_log(r: &Matrix3<f64>) -> Vector3<f64> {
    // sin a = |vee(R − Rᵀ)/2|, cos a = (tr R − 1)/2: atan2 keeps full precision at 0 and π.
    let v = unskew(r);
    let s = v.norm();
    let c = (r.trace() - 1.0) * 0.5;
    let a = s.atan2(c);
    if a < 1e-6 {
        // a / sin a ≈ 1 + a²/6.
        return v * (1.0 + a * a / 6.0);
    }
    if std::f64::consts::PI - a < 1e-6 {
        // Near π: the axis from the symmetric part (R + I)/2 = n nᵀ (for a = π).
        let b = (r + Matrix3::identity()) * 0.5;
        let i = (0..3)
            .max_by(|&x, &y| b[(x, x)].total_cmp(&b[(y, y)]))
            .unwrap_or(0);
        let mut axis = Vector3::new(b[(0, i)], b[(1, i)], b[(2, i)]);
        axis /= axis.norm().max(f64::MIN_POSITIVE);
        if axis.dot(&v) < 0.0 {
            axis = -axis;
        }
        return axis * a;
    }
    v * (a / s)
}

/// J_r⁻¹(θ): maps a body-frame angular velocity to the rate of the rotation vector,
/// θ̇ = J_r⁻¹(θ) ω, for R = exp([θ×]) and Ṙ = R [ω×].
pub fn right_jacobian_inv(theta: &Vector3<f64>) -> Matrix3<f64> {
    let a = theta.norm();
    let k = skew(theta);
    if a < 1e-6 {
        return Matrix3::identity() + 0.5 * k + (1.0 / 12.0) * k * k;
    }
    let coef = 1.0 / (a * a) - (1.0 + a.cos()) / (2.0 * a * a.sin());
    Matrix3::identity() + 0.5 * k + coef * k * k
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn close(a: &Matrix3<f64>, b: &Matrix3<f64>, tol: f64) -> bool {
        (a - b).norm() < tol
    }

    #[test]
    fn elementary_rotations_are_active() {
        // R3(90°) turns x onto y.
        let v = r3(FRAC_PI_2) * Vector3::x();
        assert!((v - Vector3::y()).norm() < 1e-15);
        // R1(90°) turns y onto z; R2(90°) turns z onto x.
        assert!((r1(FRAC_PI_2) * Vector3::y() - Vector3::z()).norm() < 1e-15);
        assert!((r2(FRAC_PI_2) * Vector3::z() - Vector3::x()).norm() < 1e-15);
    }

    #[test]
    fn heading_pitch_roll_known_cases() {
        // Heading 90° (east), level: body forward axis points east (NED (0, 1, 0)).
        let r = HeadingPitchRoll::new(FRAC_PI_2, 0.0, 0.0).nav_from_body();
        assert!((r * Vector3::x() - Vector3::y()).norm() < 1e-15);
        // Pitch up 30°: forward axis rises, i.e. has a negative down component.
        let r = HeadingPitchRoll::new(0.0, 30f64.to_radians(), 0.0).nav_from_body();
        let f = r * Vector3::x();
        assert!((f[2] + 0.5).abs() < 1e-15);
        // Right wing down (positive roll): body right axis (y) gets a positive down component.
        let r = HeadingPitchRoll::new(0.0, 0.0, 10f64.to_radians()).nav_from_body();
        assert!((r * Vector3::y())[2] > 0.17);
    }

    #[test]
    fn euler_round_trips_including_heading_wrap() {
        for &(h, p, r) in &[
            (0.3, -0.2, 0.1),
            (179.9f64.to_radians(), 0.05, -0.03),
            (-179.9f64.to_radians(), 0.05, -0.03),
            (-2.5, 1.2, 3.0),
        ] {
            let m = HeadingPitchRoll::new(h, p, r).nav_from_body();
            let a = HeadingPitchRoll::from_nav_from_body(&m);
            assert!((wrap_pi(a.heading_rad - h)).abs() < 1e-12);
            assert!((a.pitch_rad - p).abs() < 1e-12);
            assert!((wrap_pi(a.roll_rad - r)).abs() < 1e-12);
            let o = OmegaPhiKappa::new(r, p, h);
            let back = OmegaPhiKappa::from_matrix(&o.matrix());
            assert!(close(&back.matrix(), &o.matrix(), 1e-12));
            assert!((back.phi_rad - p).abs() < 1e-12);
        }
    }

    #[test]
    fn map_from_nav_rigorous_equals_constant_at_the_origin() {
        let m = map_from_nav_rigorous(0.8, 0.2, 0.8, 0.2);
        assert!(close(&m, &map_from_nav_constant(), 1e-15));
        // 1 km east at 45° N: meridian convergence ≈ Δλ sin φ about the up axis.
        let lat0 = 45f64.to_radians();
        let dlon = 1000.0 / (6_388_838.29 * lat0.cos());
        let m = map_from_nav_rigorous(lat0, 0.0, lat0, dlon);
        let north_at_vehicle_in_map = m * Vector3::x();
        let convergence = (-north_at_vehicle_in_map[0]).atan2(north_at_vehicle_in_map[1]);
        assert!(
            (convergence - dlon * lat0.sin()).abs() < 1e-8,
            "{convergence}"
        );
    }

    #[test]
    fn so3_exp_log_and_right_jacobian() {
        for th in [
            Vector3::new(0.1, -0.2, 0.3),
            Vector3::new(1e-9, 0.0, 2e-9),
            Vector3::new(0.0, PI - 1e-9, 0.0),
            Vector3::new(1.0, 1.0, -1.0),
        ] {
            let r = so3_exp(&th);
            assert!(close(&(r * r.transpose()), &Matrix3::identity(), 1e-14));
            let back = so3_log(&r);
            assert!(close(&so3_exp(&back), &r, 1e-9), "{th:?} {back:?}");
        }
        // θ̇ = J_r⁻¹ ω: check with a finite difference of log(R exp(ω dt)).
        let th = Vector3::new(0.4, -0.7, 0.2);
        let w = Vector3::new(0.3, 0.1, -0.5);
        let dt = 1e-6;
        let th2 = so3_log(&(so3_exp(&th) * so3_exp(&(w * dt))));
        let rate = (th2 - th) / dt;
        assert!((rate - right_jacobian_inv(&th) * w).norm() < 1e-5);
    }

    #[test]
    fn body_flu_to_frd() {
        let m = body_frd_from_body_flu();
        assert_eq!(
            m * Vector3::new(1.0, 2.0, 3.0),
            Vector3::new(1.0, -2.0, -3.0)
        );
        assert!((wrap_pi(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_pi(-PI) - PI).abs() < 1e-12);
    }
}
