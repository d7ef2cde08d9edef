//! The trajectory's state at any epoch inside its span (e.g. the exposure epochs).
//!
//! On the interval [t0, t1], h = t1 − t0, s = (t − t0)/h, with the cubic Hermite basis
//! h00 = 2s³ − 3s² + 1, h10 = s³ − 2s² + s, h01 = −2s³ + 3s², h11 = s³ − s²:
//!
//! - **Position** in ECEF: p(s) = h00 p0 + h10 h v0 + h01 p1 + h11 h v1, with the log's
//!   velocities (rotated NED → ECEF) or, where the log has none, stencil velocities.
//! - **Velocity**, where the log has velocities ([`Source::Log`]): the same cubic on the
//!   velocities, v(s) = h00 v0 + h10 h a0 + h01 v1 + h11 h a1, with the accelerations a_k
//!   the derivative at t_k of the Lagrange polynomial through the log's velocities at five
//!   neighbouring samples (t_{k−2} … t_{k+2}, shifted at the ends; none across a gap). It depends on the
//!   velocities and on time differences only, so time-tag jitter δ moves it by a·δ, not by
//!   v·δ/h as the slope of the position cubic would (80 m/s, ±2 µs at 200 Hz: 32 mm/s).
//!   Where the log has none, the same cubic runs on the three-point stencil velocities
//!   ([`Source::StencilLog`]): the position cubic's own slope between two samples is
//!   1.5 × the chord minus a quarter of the end velocities at s = ½, so it amplifies the
//!   position noise (the real 10 Hz u-blox fixes, quantised to 1e-7°: excursions of
//!   0.188 m/s from the fixes' velocities, 0.017 m/s with the velocity cubic).
//! - **Attitude** on SO(3), never on Euler angles (no ±180° heading wrap problem):
//!   R(s) = R0 exp([r(s)×]) with r(s) = h10 m0 + h01 θ + h11 m1, θ = log(R0ᵀ R1),
//!   m0 = h ω0 and m1 = h J_r⁻¹(θ) ω1, where ωk = ω_l'b'^b' is the body rate relative to
//!   the level frame from the gyro rates. This matches both attitudes and both rates at
//!   the ends. [`AttitudeMethod::Slerp`] (r(s) = s θ) is kept for comparison.
//! - **Gyro rates**: linear.
//! - Ω_il'^b' and Ṙ_b'^l' = R_b'^l' (Ω_ib'^b' − Ω_il'^b') from the interpolated values.
//!
//! An epoch before the first or after the last sample, or inside a gap longer than the
//! maximum, is refused ([`Refusal`]): never extrapolated. An epoch exactly on a sample
//! beside a gap is that sample (s = 0: its position, attitude and velocity; nothing is
//! taken from across the gap by the cubic); [`Interpolator::beside_gap`] says so, since the
//! sample's *derived* velocity or rates (stencils) may reach across it.
//!
//! Measured accuracy (tests `interpolation_errors_on_a_coordinated_turn_*`: 80 m/s,
//! 3°/s coordinated turn at 45° N, 1200 m, with pitch/roll wander; maximum over 50
//! off-sample epochs):
//!
//! | log rate | position | velocity | attitude (gyro Hermite) | attitude (slerp) | gyro |
//! |---|---|---|---|---|---|
//! | 200 Hz | 4e-9 m | 4e-14 m/s | 5e-16 rad | — | 2e-9 rad/s |
//! | 1 Hz | 3.0e-5 m | 1.8e-6 m/s (9.2e-5 as the position cubic's slope) | 7.2e-7 rad | 2.6e-4 rad | 8.9e-5 rad/s |
//!
//! With ±2 µs of time-tag jitter at 200 Hz (test `jittered_time_tags_*`) the velocity
//! from the log's velocities stays within 1e-4 m/s.

use super::{Source, Trajectory};
use crate::error::{Error, Result};
use crate::frames::geodesy::{ecef_to_geodetic, geodetic_to_ecef, ned_from_ecef};
use crate::frames::navigation::{
    body_rate_wrt_nav, nav_from_body_rate, nav_rate_wrt_inertial_in_nav,
};
use crate::frames::rotation::{right_jacobian_inv, so3_exp, so3_log};
use crate::frames::{Geodetic, HeadingPitchRoll};
use nalgebra::{Matrix3, Vector3};

/// How attitudes are interpolated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum AttitudeMethod {
    /// Cubic on SO(3) using the body rates at both ends (default).
    #[default]
    GyroHermite,
    /// Spherical linear interpolation.
    Slerp,
}

/// Why an epoch has no interpolated state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Refusal {
    BeforeStart { first_s: f64 },
    AfterEnd { last_s: f64 },
    InGap { start_s: f64, length_s: f64 },
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refusal::BeforeStart { first_s } => {
                write!(f, "before the trajectory starts ({:.6} s earlier)", first_s)
            }
            Refusal::AfterEnd { last_s } => write!(f, "after the trajectory ends ({:.6} s later)", last_s),
            Refusal::InGap { start_s, length_s } => write!(
                f,
                "inside a {length_s:.3} s trajectory gap starting {start_s:.6} s after the trajectory reference epoch"
            ),
        }
    }
}

/// The interpolated state at one epoch.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    pub t_s: f64,
    pub position: Geodetic,
    pub position_ecef_m: Vector3<f64>,
    pub velocity_ecef_mps: Vector3<f64>,
    pub velocity_ned_mps: Vector3<f64>,
    pub nav_from_body: Option<Matrix3<f64>>,
    pub gyro_radps: Option<Vector3<f64>>,
    /// ω_il'^l' (NED).
    pub nav_rate_radps: Vector3<f64>,
    /// Ṙ_b'^l'.
    pub nav_from_body_rate: Option<Matrix3<f64>>,
}

impl State {
    pub fn attitude(&self) -> Option<HeadingPitchRoll> {
        self.nav_from_body
            .as_ref()
            .map(HeadingPitchRoll::from_nav_from_body)
    }
}

/// Interpolates a trajectory (whose velocities are present, see [`Trajectory::derive_missing`]).
/// It keeps its own copy of what it needs, so it can be shared (e.g. by observation models).
pub struct Interpolator {
    t_s: Vec<f64>,
    gyro: Option<Vec<Vector3<f64>>>,
    max_gap_s: f64,
    method: AttitudeMethod,
    ecef: Vec<Vector3<f64>>,
    vel_ecef: Vec<Vector3<f64>>,
    rot: Option<Vec<Matrix3<f64>>>,
    /// ω_l'b'^b' at the samples.
    body_rate_rel: Option<Vec<Vector3<f64>>>,
    /// ECEF accelerations from the log's velocities (None: velocities are stencil values).
    acc_ecef: Option<Vec<Vector3<f64>>>,
}

/// d/dt at `t[k]` of the Lagrange polynomial through (t[j], v[j]), j in `lo..=hi`.
fn lagrange_slope(t: &[f64], v: &[Vector3<f64>], k: usize, lo: usize, hi: usize) -> Vector3<f64> {
    let mut out = Vector3::zeros();
    for j in lo..=hi {
        let w = if j == k {
            (lo..=hi)
                .filter(|&l| l != k)
                .map(|l| 1.0 / (t[k] - t[l]))
                .sum::<f64>()
        } else {
            let num: f64 = (lo..=hi)
                .filter(|&l| l != k && l != j)
                .map(|l| t[k] - t[l])
                .product();
            let den: f64 = (lo..=hi).filter(|&l| l != j).map(|l| t[j] - t[l]).product();
            num / den
        };
        out += v[j] * w;
    }
    out
}

/// Accelerations at every sample from its velocities at five neighbouring samples
/// (centred where it can, fewer where the run is shorter), never across an interval longer than `max_gap_s` (zero for an isolated sample).
fn accelerations(t: &[f64], v: &[Vector3<f64>], max_gap_s: f64) -> Vec<Vector3<f64>> {
    let n = t.len();
    let ok = |i: usize| t[i + 1] - t[i] <= max_gap_s && t[i + 1] > t[i];
    (0..n)
        .map(|k| {
            // The gap-free run around k (up to 4 either side), then 5 nodes as centred
            // on k as the run allows.
            let (mut a, mut b) = (k, k);
            while a > 0 && k - a < 4 && ok(a - 1) {
                a -= 1;
            }
            while b + 1 < n && b - k < 4 && ok(b) {
                b += 1;
            }
            let lo = a.max(k.saturating_sub(2).min(b.saturating_sub(4)));
            let hi = b.min(lo + 4);
            if hi == lo {
                Vector3::zeros()
            } else {
                lagrange_slope(t, v, k, lo, hi)
            }
        })
        .collect()
}

impl Interpolator {
    pub fn new(traj: &Trajectory, max_gap_s: f64, method: AttitudeMethod) -> Result<Self> {
        let vel = traj.velocity_ned_mps.as_ref().ok_or_else(|| {
            Error::input_at(
                crate::error::Location::file(&traj.source),
                "the trajectory has no velocities and fewer than 3 records to derive them",
            )
        })?;
        let ecef: Vec<_> = traj.position.iter().map(geodetic_to_ecef).collect();
        let vel_ecef: Vec<_> = traj
            .position
            .iter()
            .zip(vel)
            .map(|(p, v)| ned_from_ecef(p.lat_rad, p.lon_rad).transpose() * v)
            .collect();
        let rot: Option<Vec<_>> = traj
            .attitude
            .as_ref()
            .map(|a| a.iter().map(HeadingPitchRoll::nav_from_body).collect());
        let body_rate_rel = match (&rot, &traj.gyro_radps) {
            (Some(rot), Some(gyro)) => Some(
                (0..traj.len())
                    .map(|i| {
                        let p = &traj.position[i];
                        let w_il = nav_rate_wrt_inertial_in_nav(p.lat_rad, p.h_m, &vel[i]);
                        body_rate_wrt_nav(&rot[i], &gyro[i], &w_il)
                    })
                    .collect(),
            ),
            _ => None,
        };
        let acc_ecef = matches!(traj.velocity_source, Some(Source::Log | Source::StencilLog))
            .then(|| accelerations(&traj.t_s, &vel_ecef, max_gap_s));
        Ok(Interpolator {
            acc_ecef,
            t_s: traj.t_s.clone(),
            gyro: traj.gyro_radps.clone(),
            max_gap_s,
            method,
            ecef,
            vel_ecef,
            rot,
            body_rate_rel,
        })
    }

    /// Index of the interval containing `t_s`, or why there is none.
    fn interval(&self, t_s: f64) -> std::result::Result<usize, Refusal> {
        let t = &self.t_s;
        let n = t.len();
        if t_s < t[0] {
            return Err(Refusal::BeforeStart {
                first_s: t[0] - t_s,
            });
        }
        if t_s > t[n - 1] {
            return Err(Refusal::AfterEnd {
                last_s: t_s - t[n - 1],
            });
        }
        if n == 1 {
            return Ok(0);
        }
        let k = t.partition_point(|&x| x <= t_s).clamp(1, n - 1) - 1;
        let h = t[k + 1] - t[k];
        if h > self.max_gap_s && t_s != t[k] {
            return Err(Refusal::InGap {
                start_s: t[k],
                length_s: h,
            });
        }
        Ok(k)
    }

    /// The length of the longest gap (an interval above the maximum) next to the sample
    /// that `t_s` falls exactly on; None when `t_s` is not on a sample or none is next to it.
    pub fn beside_gap(&self, t_s: f64) -> Option<f64> {
        let t = &self.t_s;
        let k = t.partition_point(|&x| x < t_s);
        if t.get(k) != Some(&t_s) {
            return None;
        }
        let before = k.checked_sub(1).map(|j| t[k] - t[j]);
        let after = t.get(k + 1).map(|x| x - t[k]);
        [before, after]
            .into_iter()
            .flatten()
            .filter(|&h| h > self.max_gap_s)
            .reduce(f64::max)
    }

    /// The state at `t_s` seconds after the trajectory's reference epoch.
    pub fn at(&self, t_s: f64) -> std::result::Result<State, Refusal> {
        let k = self.interval(t_s)?;
        let t = &self.t_s;
        let (pos_ecef, vel_ecef, k1, s, h) = if t.len() == 1 {
            (self.ecef[0], self.vel_ecef[0], 0, 0.0, 1.0)
        } else {
            let h = t[k + 1] - t[k];
            let s = (t_s - t[k]) / h;
            let (s2, s3) = (s * s, s * s * s);
            // h00 = 1 − h01 and h00' = −h01': written on the difference p1 − p0 so that
            // no digits of the ~6e6 m ECEF coordinates are lost.
            let (h10, h01, h11) = (s3 - 2.0 * s2 + s, -2.0 * s3 + 3.0 * s2, s3 - s2);
            let (d10, d01, d11) = (
                3.0 * s2 - 4.0 * s + 1.0,
                -6.0 * s2 + 6.0 * s,
                3.0 * s2 - 2.0 * s,
            );
            let (p0, dp) = (self.ecef[k], self.ecef[k + 1] - self.ecef[k]);
            let (v0, v1) = (self.vel_ecef[k] * h, self.vel_ecef[k + 1] * h);
            let p = p0 + (dp * h01 + v0 * h10 + v1 * h11);
            let v = match &self.acc_ecef {
                Some(a) => {
                    let (w0, w1) = (self.vel_ecef[k], self.vel_ecef[k + 1]);
                    w0 + ((w1 - w0) * h01 + a[k] * (h * h10) + a[k + 1] * (h * h11))
                }
                None => (dp * d01 + v0 * d10 + v1 * d11) / h,
            };
            (p, v, k + 1, s, h)
        };
        let position = ecef_to_geodetic(&pos_ecef);
        let velocity_ned = ned_from_ecef(position.lat_rad, position.lon_rad) * vel_ecef;
        let nav_rate = nav_rate_wrt_inertial_in_nav(position.lat_rad, position.h_m, &velocity_ned);

        let nav_from_body = self.rot.as_ref().map(|rot| {
            if k1 == k {
                return rot[k];
            }
            let theta = so3_log(&(rot[k].transpose() * rot[k1]));
            let r = match (&self.body_rate_rel, self.method) {
                (Some(w), AttitudeMethod::GyroHermite) => {
                    let (s2, s3) = (s * s, s * s * s);
                    let m0 = w[k] * h;
                    let m1 = right_jacobian_inv(&theta) * w[k1] * h;
                    m0 * (s3 - 2.0 * s2 + s) + theta * (-2.0 * s3 + 3.0 * s2) + m1 * (s3 - s2)
                }
                _ => theta * s,
            };
            rot[k] * so3_exp(&r)
        });
        let gyro = self.gyro.as_ref().map(|g| {
            if k1 == k {
                g[k]
            } else {
                g[k] * (1.0 - s) + g[k1] * s
            }
        });
        let rdot = match (&nav_from_body, &gyro) {
            (Some(r), Some(w)) => Some(nav_from_body_rate(r, w, &nav_rate)),
            _ => None,
        };
        Ok(State {
            t_s,
            position,
            position_ecef_m: pos_ecef,
            velocity_ecef_mps: vel_ecef,
            velocity_ned_mps: velocity_ned,
            nav_from_body,
            gyro_radps: gyro,
            nav_rate_radps: nav_rate,
            nav_from_body_rate: rdot,
        })
    }
}
