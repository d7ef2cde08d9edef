//! Eqs. 1–4 on configurations worked out by hand, independently of the product's rotation
//! code: which way the camera looks, what pitch and roll do to ω, φ, κ and to the lever
//! arm, and the signs of v·Δt and Ṙ·Δt. (The simulator uses the product's own models, so a
//! convention error shared by both could not show in the block tests; these can.)
//!
//! The hand geometry (docs/CONVENTIONS.md): a camera with zero boresight has its image x
//! axis forward, y to the left, z up (it looks down). Level, heading east, its axes are
//! E, N, U, so R_c^l = I and ω = φ = κ = 0. Nose up by ϑ turns the forward axis up:
//! camera x = (cos ϑ, 0, sin ϑ), which is the first column of R2(φ) for φ = −ϑ. Right wing
//! down by γ lifts the left axis: camera y = (0, cos γ, sin γ), the second column of
//! R1(ω) for ω = +γ.

use syncal::adjust::Model;
use syncal::frames::rotation::{map_from_nav_constant, map_from_nav_rigorous};
use syncal::model::aerial::{AttitudeControl, PositionControl};

fn rad(d: f64) -> f64 {
    d.to_radians()
}

fn position_residual(m: &PositionControl, params: &[&[f64]]) -> [f64; 3] {
    let mut r = [0.0; 3];
    m.evaluate(params, &mut r, None);
    r
}

fn attitude_residual(m: &AttitudeControl, params: &[&[f64]]) -> [f64; 3] {
    let mut r = [0.0; 3];
    m.evaluate(params, &mut r, None);
    r
}

fn small(r: [f64; 3], tol: f64) -> bool {
    r.iter().all(|v| v.abs() < tol)
}

const X: [f64; 3] = [100.0, 200.0, 1000.0];
const SHIFT: [f64; 3] = [0.3, -0.2, 0.1];
const ZERO: [f64; 3] = [0.0; 3];

#[test]
fn at_the_origin_the_rigorous_map_from_nav_is_the_papers_constant_swap() {
    let (lat, lon) = (rad(45.2), rad(9.1));
    let d = map_from_nav_rigorous(lat, lon, lat, lon) - map_from_nav_constant();
    assert!(d.abs().max() < 1e-15, "{d}");
}

#[test]
fn eq1_lever_arm_of_a_level_camera_heading_east() {
    // Lever arm (0.1 forward, 0.2 left, 1.5 up) → (0.1 E, 0.2 N, 1.5 U).
    let a = [0.1, 0.2, 1.5];
    let m = PositionControl {
        observed_m: [100.0 + 0.1 + 0.3, 200.0 + 0.2 - 0.2, 1000.0 + 1.5 + 0.1],
        nodal_m: 0.0,
        temporal: false,
        drift_tau_s: None,
    };
    let eo = [X[0], X[1], X[2], 0.0, 0.0, 0.0];
    assert!(small(position_residual(&m, &[&eo, &SHIFT, &a]), 1e-12));
    // The nodal distance adds along the camera's z (up here).
    let m = PositionControl {
        nodal_m: 0.25,
        observed_m: [m.observed_m[0], m.observed_m[1], m.observed_m[2] + 0.25],
        ..m
    };
    assert!(small(position_residual(&m, &[&eo, &SHIFT, &a]), 1e-12));
}

#[test]
fn eq1_an_antenna_above_a_pitched_up_camera_sits_behind_it() {
    // Nose up 2°: φ = −2°; the antenna 1.5 m above the camera is 1.5 sin 2° west of it.
    let pitch = rad(2.0);
    let a = [0.0, 0.0, 1.5];
    let m = PositionControl {
        observed_m: [X[0] - 1.5 * pitch.sin(), X[1], X[2] + 1.5 * pitch.cos()],
        nodal_m: 0.0,
        temporal: false,
        drift_tau_s: None,
    };
    let eo = [X[0], X[1], X[2], 0.0, -pitch, 0.0];
    assert!(small(position_residual(&m, &[&eo, &ZERO, &a]), 1e-12));
    // The opposite sign of φ puts it in front: a residual of 2 · 1.5 sin 2° in E.
    let wrong = [X[0], X[1], X[2], 0.0, pitch, 0.0];
    let r = position_residual(&m, &[&wrong, &ZERO, &a]);
    assert!((r[0] - 3.0 * pitch.sin()).abs() < 1e-12, "{r:?}");
}

#[test]
fn eq3_the_tag_precedes_the_exposure_by_dt() {
    // Flying east at 70 m/s with Δt = 10 ms: the INS/GPS position at the tag is 0.7 m west
    // of the navigation point at the exposure.
    let v = [70.0, 0.0, 0.0];
    let dt = [0.010];
    let a = [0.0, 0.0, 1.5];
    let m = PositionControl {
        observed_m: [X[0] - 0.7, X[1], X[2] + 1.5],
        nodal_m: 0.0,
        temporal: true,
        drift_tau_s: None,
    };
    let eo = [X[0], X[1], X[2], 0.0, 0.0, 0.0];
    assert!(small(
        position_residual(&m, &[&eo, &ZERO, &a, &v, &dt]),
        1e-12
    ));
    let r = position_residual(&m, &[&eo, &ZERO, &a, &v, &[-0.010]]);
    assert!((r[0] - 1.4).abs() < 1e-12, "{r:?}");
}

#[test]
fn eq2_pitch_and_roll_map_to_phi_and_omega() {
    let model = |h: f64, p: f64, r: f64| AttitudeControl {
        observed_rad: [rad(h), rad(p), rad(r)],
        map_from_nav: map_from_nav_constant(),
        attitude_rate: None,
    };
    let b = [0.0; 3];
    // Level, heading east: ω = φ = κ = 0.
    assert!(small(
        attitude_residual(&model(90.0, 0.0, 0.0), &[&[0.0; 6], &b]),
        1e-15
    ));
    // Heading north: the camera's x is north, κ = +90° (x → y of the map).
    let eo = [0.0, 0.0, 0.0, 0.0, 0.0, rad(90.0)];
    assert!(small(
        attitude_residual(&model(0.0, 0.0, 0.0), &[&eo, &b]),
        1e-15
    ));
    // Nose up 2° → φ = −2°.
    let eo = [0.0, 0.0, 0.0, 0.0, rad(-2.0), 0.0];
    assert!(small(
        attitude_residual(&model(90.0, 2.0, 0.0), &[&eo, &b]),
        1e-14
    ));
    // Right wing down 3° → ω = +3°.
    let eo = [0.0, 0.0, 0.0, rad(3.0), 0.0, 0.0];
    assert!(small(
        attitude_residual(&model(90.0, 0.0, 3.0), &[&eo, &b]),
        1e-14
    ));
    // A boresight υx of the camera about its forward axis reads as that much less roll.
    let eo = [0.0, 0.0, 0.0, rad(3.0), 0.0, 0.0];
    let r = attitude_residual(&model(90.0, 0.0, 2.0), &[&eo, &[rad(1.0), 0.0, 0.0]]);
    assert!(small(r, 1e-14), "{r:?}");
}

#[test]
fn eq4_a_turning_aircraft_is_seen_dt_earlier_at_the_tag() {
    // Turning right at 3°/s (yaw rate about the body's down axis), level, no Earth rate:
    // Ṙ = R [ω×] with ω = (0, 0, 3°/s). With Δt = 0.1 s the tag's heading is 0.3° short
    // of the heading at the exposure (90°).
    let w = rad(3.0);
    let heading = rad(90.0);
    let r = nalgebra::Matrix3::new(
        heading.cos(),
        -heading.sin(),
        0.0,
        heading.sin(),
        heading.cos(),
        0.0,
        0.0,
        0.0,
        1.0,
    );
    let skew = nalgebra::Matrix3::new(0.0, -w, 0.0, w, 0.0, 0.0, 0.0, 0.0, 0.0);
    let m = AttitudeControl {
        observed_rad: [rad(90.0 - 0.3), 0.0, 0.0],
        map_from_nav: map_from_nav_constant(),
        attitude_rate: Some(r * skew),
    };
    let eo = [0.0; 6];
    let b = [0.0; 3];
    // First order in Δt: δ − atan δ ≈ δ³/3 ≈ 5e-8 rad of model error.
    let res = attitude_residual(&m, &[&eo, &b, &[0.1]]);
    assert!(small(res, 1e-7), "{res:?}");
    // The wrong sign of Δt doubles the misfit: the model then sees 90.3° against 89.7°.
    let res = attitude_residual(&m, &[&eo, &b, &[-0.1]]);
    assert!((res[0] - rad(0.6)).abs() < 1e-6, "{res:?}");
}
