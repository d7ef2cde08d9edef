//! An analytic trajectory with exactly known position, velocity, attitude and gyro
//! rates: a coordinated turn at constant speed and height in the mapping frame, with
//! pitch and roll wander. Tests measure interpolation and stencil errors against it;
//! the simulator builds its flight from the same mathematics.
//!
//! In the mapping frame l (ENU at `origin`), with heading ψ(t) = ψ0 + Ω t:
//! E(t) = E0 − (V/Ω)(cos ψ − cos ψ0), N(t) = N0 + (V/Ω)(sin ψ − sin ψ0), U = U0,
//! so v^l = V (sin ψ, cos ψ, 0). Attitude (relative to the NED frame at the vehicle)
//! χ(t) = (ψ(t), ϑ0 + aϑ sin(fϑ t), γ0 + aγ cos(fγ t)); its body rate relative to the
//! level frame is ω_l'b'^b' = R1(γ)ᵀ R2(ϑ)ᵀ (0, 0, ψ̇) + R1(γ)ᵀ (0, ϑ̇, 0) + (γ̇, 0, 0), and
//! the gyro rate ω_ib'^b' = ω_l'b'^b' + R_l'^b' ω_il'^l'.

use super::{Columns, SampleLocator, Trajectory};
use crate::frames::geodesy::ned_from_ecef;
use crate::frames::navigation::nav_rate_wrt_inertial_in_nav;
use crate::frames::rotation::{r1, r2};
use crate::frames::{Geodetic, GpsTime, HeadingPitchRoll, MappingFrame};
use nalgebra::Vector3;

/// A coordinated turn (Ω ≠ 0) or straight line (Ω = 0).
#[derive(Clone, Copy, Debug)]
pub struct CoordinatedTurn {
    pub frame: MappingFrame,
    pub start_map_m: Vector3<f64>,
    pub speed_mps: f64,
    pub heading0_rad: f64,
    pub turn_rate_radps: f64,
    pub pitch0_rad: f64,
    pub pitch_amp_rad: f64,
    pub pitch_freq_radps: f64,
    pub roll_amp_rad: f64,
    pub roll_freq_radps: f64,
}

/// The true state at one epoch.
#[derive(Clone, Copy, Debug)]
pub struct TrueState {
    pub position: Geodetic,
    pub map_m: Vector3<f64>,
    pub velocity_map_mps: Vector3<f64>,
    pub velocity_ned_mps: Vector3<f64>,
    pub attitude: HeadingPitchRoll,
    pub gyro_radps: Vector3<f64>,
}

impl CoordinatedTurn {
    /// 80 m/s, 3°/s turn at 1200 m over 45° N, with pitch and roll wander.
    pub fn example() -> Self {
        let v = 80.0_f64;
        let omega = 3f64.to_radians();
        CoordinatedTurn {
            frame: MappingFrame::new(Geodetic::from_deg(45.0, 9.0, 100.0)),
            start_map_m: Vector3::new(-500.0, 200.0, 1200.0),
            speed_mps: v,
            heading0_rad: 0.3,
            turn_rate_radps: omega,
            pitch0_rad: 2f64.to_radians(),
            pitch_amp_rad: 0.5f64.to_radians(),
            pitch_freq_radps: 0.4,
            roll_amp_rad: 1f64.to_radians(),
            roll_freq_radps: 0.3,
        }
    }

    fn roll0_rad(&self) -> f64 {
        (self.speed_mps * self.turn_rate_radps / 9.81).atan()
    }

    pub fn state(&self, t_s: f64) -> TrueState {
        let psi0 = self.heading0_rad;
        let om = self.turn_rate_radps;
        let psi = psi0 + om * t_s;
        let v = self.speed_mps;
        let map_m = if om.abs() < 1e-12 {
            self.start_map_m + Vector3::new(psi0.sin(), psi0.cos(), 0.0) * v * t_s
        } else {
            self.start_map_m
                + Vector3::new(
                    -(v / om) * (psi.cos() - psi0.cos()),
                    (v / om) * (psi.sin() - psi0.sin()),
                    0.0,
                )
        };
        let velocity_map = Vector3::new(psi.sin(), psi.cos(), 0.0) * v;
        let ecef = self.frame.map_to_ecef(&map_m);
        let position = crate::frames::geodesy::ecef_to_geodetic(&ecef);
        let vel_ecef = self.frame.map_from_ecef().transpose() * velocity_map;
        let velocity_ned = ned_from_ecef(position.lat_rad, position.lon_rad) * vel_ecef;

        let (fp, fr) = (self.pitch_freq_radps, self.roll_freq_radps);
        let pitch = self.pitch0_rad + self.pitch_amp_rad * (fp * t_s).sin();
        let pitch_rate = self.pitch_amp_rad * fp * (fp * t_s).cos();
        let roll = self.roll0_rad() + self.roll_amp_rad * (fr * t_s).cos();
        let roll_rate = -self.roll_amp_rad * fr * (fr * t_s).sin();
        let attitude = HeadingPitchRoll::new(crate::frames::rotation::wrap_pi(psi), pitch, roll);
        let r1t = r1(roll).transpose();
        let w_rel = r1t * r2(pitch).transpose() * Vector3::new(0.0, 0.0, om)
            + r1t * Vector3::new(0.0, pitch_rate, 0.0)
            + Vector3::new(roll_rate, 0.0, 0.0);
        let w_il = nav_rate_wrt_inertial_in_nav(position.lat_rad, position.h_m, &velocity_ned);
        let gyro = w_rel + attitude.nav_from_body().transpose() * w_il;
        TrueState {
            position,
            map_m,
            velocity_map_mps: velocity_map,
            velocity_ned_mps: velocity_ned,
            attitude,
            gyro_radps: gyro,
        }
    }

    /// A trajectory sampled at `rate_hz` for `duration_s`, with or without velocities and rates.
    pub fn sample(
        &self,
        t_ref: GpsTime,
        rate_hz: f64,
        duration_s: f64,
        with_velocity: bool,
        with_gyro: bool,
    ) -> Trajectory {
        let n = (duration_s * rate_hz).round() as usize + 1;
        // Whole nanoseconds from t_ref: the epochs are exact, and so are the t_s.
        let epochs: Vec<GpsTime> = (0..n)
            .map(|i| t_ref.saturating_plus_seconds(i as f64 / rate_hz))
            .collect();
        let states: Vec<TrueState> = epochs
            .iter()
            .map(|e| self.state(e.seconds_since(t_ref)))
            .collect();
        let columns = Columns {
            epochs,
            position: states.iter().map(|s| s.position).collect(),
            velocity_ned_mps: with_velocity
                .then(|| states.iter().map(|s| s.velocity_ned_mps).collect()),
            attitude: Some(states.iter().map(|s| s.attitude).collect()),
            gyro_radps: with_gyro.then(|| states.iter().map(|s| s.gyro_radps).collect()),
        };
        let lines = SampleLocator::Lines((1..=n).collect());
        // The columns are consistent by construction.
        Trajectory::new("analytic-coordinated-turn", lines, columns, vec![])
            .expect("an analytic trajectory has consistent columns")
    }
}
