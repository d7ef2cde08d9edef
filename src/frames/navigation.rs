//! Navigation-frame angular rates and the attitude-rate matrix Ṙ (docs/CONVENTIONS.md §5,
//! "Aerial control").
//!
//! - Earth rate in l' (NED): ω_ie^l' = ωe (cos φ, 0, −sin φ).
//! - Transport rate in l': ω_el'^l' = (λ̇ cos φ, −φ̇, −λ̇ sin φ), with
//!   λ̇ = v_E / ((N + h) cos φ) and φ̇ = v_N / (M + h).
//! - Ω_il'^b' = R_l'^b' [ω_il'^l' ×] R_b'^l', ω_il'^l' = ω_ie^l' + ω_el'^l'.
//! - Ω_ib'^b' = [ω×], ω the calibrated gyro rates in b'.
//! - Ṙ_b'^l' = R_b'^l' (Ω_ib'^b' − Ω_il'^b').
//!
//! The body rate relative to the level frame, ω_l'b'^b' = ω − R_l'^b' ω_il'^l', is what
//! attitude interpolation integrates: Ṙ_b'^l' = R_b'^l' [ω_l'b'^b' ×].

use super::geodesy::{meridian_radius_m, prime_vertical_radius_m, EARTH_RATE_RADPS};
use super::rotation::skew;
use nalgebra::{Matrix3, Vector3};

/// ω_il'^l' (rad/s, NED) at latitude φ and height h, for a NED velocity (m/s).
pub fn nav_rate_wrt_inertial_in_nav(
    lat_rad: f64,
    h_m: f64,
    vel_ned_mps: &Vector3<f64>,
) -> Vector3<f64> {
    let (slat, clat) = lat_rad.sin_cos();
    let lat_rate = vel_ned_mps[0] / (meridian_radius_m(lat_rad) + h_m);
    let lon_rate = vel_ned_mps[1] / ((prime_vertical_radius_m(lat_rad) + h_m) * clat);
    let earth = Vector3::new(EARTH_RATE_RADPS * clat, 0.0, -EARTH_RATE_RADPS * slat);
    let transport = Vector3::new(lon_rate * clat, -lat_rate, -lon_rate * slat);
    earth + transport
}

/// Ω_il'^b' = R_l'^b' [ω_il'^l' ×] R_b'^l'.
pub fn omega_il_in_body(
    nav_from_body: &Matrix3<f64>,
    w_il_nav_radps: &Vector3<f64>,
) -> Matrix3<f64> {
    nav_from_body.transpose() * skew(w_il_nav_radps) * nav_from_body
}

/// Ṙ_b'^l' = R_b'^l' (Ω_ib'^b' − Ω_il'^b') (1/s).
pub fn nav_from_body_rate(
    nav_from_body: &Matrix3<f64>,
    gyro_body_radps: &Vector3<f64>,
    w_il_nav_radps: &Vector3<f64>,
) -> Matrix3<f64> {
    nav_from_body * (skew(gyro_body_radps) - omega_il_in_body(nav_from_body, w_il_nav_radps))
}

/// ω_l'b'^b' = ω − R_l'^b' ω_il'^l': the body's rate relative to the level frame, in b'.
pub fn body_rate_wrt_nav(
    nav_from_body: &Matrix3<f64>,
    gyro_body_radps: &Vector3<f64>,
    w_il_nav_radps: &Vector3<f64>,
) -> Vector3<f64> {
    gyro_body_radps - nav_from_body.transpose() * w_il_nav_radps
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::rotation::HeadingPitchRoll;

    #[test]
    fn stationary_rate_is_the_earth_rate() {
        let w = nav_rate_wrt_inertial_in_nav(0.7, 100.0, &Vector3::zeros());
        assert!((w.norm() - EARTH_RATE_RADPS).abs() < 1e-18);
        assert!((w[0] - EARTH_RATE_RADPS * 0.7f64.cos()).abs() < 1e-18);
    }

    #[test]
    fn transport_rate_of_an_eastward_flight() {
        // 100 m/s east at the equator: λ̇ = v / (a + h), rotation about north.
        let h = 1000.0;
        let w = nav_rate_wrt_inertial_in_nav(0.0, h, &Vector3::new(0.0, 100.0, 0.0));
        let expect = 100.0 / (crate::frames::geodesy::WGS84_A_M + h);
        assert!((w[0] - EARTH_RATE_RADPS - expect).abs() < 1e-15);
        assert!(w[1].abs() < 1e-18 && w[2].abs() < 1e-18);
    }

    #[test]
    fn rdot_is_consistent_with_body_rate_wrt_nav() {
        let r = HeadingPitchRoll::new(1.0, 0.1, -0.2).nav_from_body();
        let gyro = Vector3::new(0.01, -0.02, 0.05);
        let wil = nav_rate_wrt_inertial_in_nav(0.6, 1200.0, &Vector3::new(50.0, -30.0, 1.0));
        let rdot = nav_from_body_rate(&r, &gyro, &wil);
        let w_rel = body_rate_wrt_nav(&r, &gyro, &wil);
        assert!((rdot - r * skew(&w_rel)).norm() < 1e-16);
    }
}
