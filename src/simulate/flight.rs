//! The simulated flight: a continuous path of straight strips joined by coordinated
//! turns, flown with a smooth speed profile, with attitudes and gyro rates consistent
//! with it.
//!
//! **Path** (mapping frame, E/N; course χ clockwise from north, direction (sin χ, cos χ)):
//! straight segments (run-in, strip, run-out) joined by the shortest Dubins CSC path
//! (RSR, LSL, RSL, LSR) of radius R = V² / (g tan φ_bank). A right arc of centre c gives
//! p(u) = c − R (cos χ(u), −sin χ(u)), χ(u) = χ0 + u/R; a left arc p(u) = c + R (cos χ, −sin χ),
//! χ(u) = χ0 − u/R.
//!
//! **Speed** V(s) along the arc length s: V0 (1 + ε sin(2π s/λ + φ)) plus the variation
//! of a real flight (gusts, throttle), Σ_k a sin(2π s/λ_k + φ_k) over 8 waves with λ_k
//! log-uniform in `speed_wavelengths_m` (default 1.5–6 km), random φ_k, and
//! a = rms·√(2/8) so that the sum has rms `speed_rms_mps` (default 1.5 m/s: it is what
//! makes Δt separable from one GPS shift per strip, paper test C), plus, for paper test E,
//! a smooth plateau of ΔV around the first and last exposure of every strip. Time is
//! t(s) = ∫ ds / V(s) (Simpson on a 1 m grid, inverted by Newton steps).
//!
//! **Attitude** (relative to NED at the vehicle): the curvature κ(s) smoothed by
//! S(x) = ½(1 + tanh(x/w)) at every arc end gives a smooth course χ̃(s) = χ0 + Σ κ_i
//! [I(s − a_i) − I(s − b_i)], I(x) = ½(x + w ln cosh(x/w)) + ½ w ln 2; the heading is the
//! direction of the air velocity V(sin χ̃, cos χ̃) − W (crab), roll
//! atan(V² κ̃ / g) (coordinated), pitch a constant, plus slow wander of all three.
//! Gyro rates are the exact rotation rates: ω_l'b'^b' from the rotation vector of
//! R(t)ᵀ R(t + k h), k = ±1, ±2 (fourth-order central difference, h = 2 ms, on functions
//! smooth to all orders) and
//! ω_ib'^b' = ω_l'b'^b' + R_l'^b' ω_il'^l' (Earth and transport rate).

use super::config::SimConfig;
use super::rng::Rng;
use crate::frames::geodesy::ned_from_ecef;
use crate::frames::navigation::nav_rate_wrt_inertial_in_nav;
use crate::frames::rotation::{so3_log, wrap_pi};
use crate::frames::{Geodetic, HeadingPitchRoll, MappingFrame};
use nalgebra::Vector3;

const G: f64 = 9.80665;

/// A path segment.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Segment {
    Straight {
        start: [f64; 2],
        course: f64,
        length: f64,
    },
    /// `turn` = +1 right, −1 left.
    Arc {
        center: [f64; 2],
        radius: f64,
        course0: f64,
        turn: f64,
        length: f64,
    },
}

impl Segment {
    fn length(&self) -> f64 {
        match self {
            Segment::Straight { length, .. } | Segment::Arc { length, .. } => *length,
        }
    }
    /// Position, course and curvature at arc length u into the segment.
    fn eval(&self, u: f64) -> ([f64; 2], f64, f64) {
        match *self {
            Segment::Straight { start, course, .. } => {
                let (s, c) = course.sin_cos();
                ([start[0] + u * s, start[1] + u * c], course, 0.0)
            }
            Segment::Arc {
                center,
                radius,
                course0,
                turn,
                ..
            } => {
                let chi = course0 + turn * u / radius;
                let (s, c) = chi.sin_cos();
                (
                    [center[0] - turn * radius * c, center[1] + turn * radius * s],
                    chi,
                    turn / radius,
                )
            }
        }
    }
}

fn right_perp(course: f64) -> [f64; 2] {
    let (s, c) = course.sin_cos();
    [c, -s]
}

fn course_of(d: [f64; 2]) -> f64 {
    d[0].atan2(d[1])
}

fn modpos(a: f64) -> f64 {
    a.rem_euclid(2.0 * std::f64::consts::PI)
}

/// The shortest CSC Dubins path from (p0, χ0) to (p1, χ1).
fn dubins(p0: [f64; 2], chi0: f64, p1: [f64; 2], chi1: f64, r: f64) -> Vec<Segment> {
    let mut best: Option<(f64, Vec<Segment>)> = None;
    for (a, b) in [(1.0, 1.0), (-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0)] {
        let n0 = right_perp(chi0);
        let n1 = right_perp(chi1);
        let c0 = [p0[0] + a * r * n0[0], p0[1] + a * r * n0[1]];
        let c1 = [p1[0] + b * r * n1[0], p1[1] + b * r * n1[1]];
        let d = [c1[0] - c0[0], c1[1] - c0[1]];
        let dist = (d[0] * d[0] + d[1] * d[1]).sqrt();
        let theta = course_of(d);
        let (chis, l) = if a == b {
            (theta, dist)
        } else {
            if dist < 2.0 * r {
                continue;
            }
            let l = (dist * dist - 4.0 * r * r).sqrt();
            let beta = (2.0 * r).atan2(l);
            // RSL: χs = θ + β; LSR: χs = θ − β.
            (theta + a * beta, l)
        };
        let sweep0 = modpos(a * (chis - chi0));
        let sweep1 = modpos(b * (chi1 - chis));
        let total = r * (sweep0 + sweep1) + l;
        if best.as_ref().is_none_or(|(t, _)| total < *t) {
            let arc0 = Segment::Arc {
                center: c0,
                radius: r,
                course0: chi0,
                turn: a,
                length: r * sweep0,
            };
            let (t0, _, _) = arc0.eval(r * sweep0);
            let straight = Segment::Straight {
                start: t0,
                course: chis,
                length: l,
            };
            let (t1, _, _) = straight.eval(l);
            let arc1 = Segment::Arc {
                center: [
                    t1[0] + b * r * right_perp(chis)[0],
                    t1[1] + b * r * right_perp(chis)[1],
                ],
                radius: r,
                course0: chis,
                turn: b,
                length: r * sweep1,
            };
            best = Some((total, vec![arc0, straight, arc1]));
        }
    }
    best.map(|(_, v)| v).unwrap_or_default()
}

/// One planned strip.
#[derive(Clone, Debug, PartialEq)]
pub struct StripPlan {
    pub id: usize,
    /// Planned exposure positions (E, N).
    pub exposures: Vec<[f64; 2]>,
    pub course: f64,
    /// Arc length of each exposure on the flight path.
    pub exposure_s: Vec<f64>,
    /// Arc length where this strip's part of the flight begins (run-in) and ends.
    pub s_begin: f64,
    pub s_end: f64,
}

/// The full flight.
pub struct Flight {
    segments: Vec<Segment>,
    seg_start: Vec<f64>,
    /// Cumulative (signed) course change at each arc's start and end: (a_i, b_i, κ_i).
    arcs: Vec<(f64, f64, f64)>,
    chi_start: f64,
    pub strips: Vec<StripPlan>,
    pub length_m: f64,
    speed: SpeedProfile,
    /// t(s) at 1 m nodes.
    t_nodes: Vec<f64>,
    ds: f64,
    height_m: f64,
    frame: MappingFrame,
    wind: [f64; 2],
    pitch: f64,
    wander: [(f64, f64, f64); 6],
    smooth_w: f64,
}

#[derive(Clone, Debug)]
struct SpeedProfile {
    v0: f64,
    eps: f64,
    lambda: f64,
    phase: f64,
    /// Speed variation as flown: (amplitude m/s, wavenumber rad/m, phase rad) of each wave.
    waves: Vec<(f64, f64, f64)>,
    dv: f64,
    bumps: Vec<f64>,
    r: f64,
    w: f64,
}

/// Waves whose sum has rms `rms` (m/s), wavelengths log-uniform in `range` (m).
fn speed_waves(rms: f64, range: [f64; 2], rng: &mut Rng) -> Vec<(f64, f64, f64)> {
    const WAVES: usize = 8;
    if rms == 0.0 {
        return Vec::new();
    }
    let amplitude = rms * (2.0 / WAVES as f64).sqrt();
    let (a, b) = (range[0].ln(), range[1].ln());
    (0..WAVES)
        .map(|_| {
            let lambda = (a + (b - a) * rng.uniform()).exp();
            (
                amplitude,
                2.0 * std::f64::consts::PI / lambda,
                2.0 * std::f64::consts::PI * rng.uniform(),
            )
        })
        .collect()
}

impl SpeedProfile {
    fn at(&self, s: f64) -> f64 {
        let mut v = self.v0
            * (1.0 + self.eps * (2.0 * std::f64::consts::PI * s / self.lambda + self.phase).sin());
        for &(a, k, p) in &self.waves {
            v += a * (k * s + p).sin();
        }
        if self.dv != 0.0 {
            for &c in &self.bumps {
                let x = (s - c).abs();
                if x < self.r + 10.0 * self.w {
                    v += self.dv * 0.5 * (1.0 - ((x - self.r) / self.w).tanh());
                }
            }
        }
        v
    }
}

/// ln cosh without overflow.
fn ln_cosh(y: f64) -> f64 {
    let a = y.abs();
    a + (-2.0 * a).exp().ln_1p() - std::f64::consts::LN_2
}

/// The true state of the navigation reference point at a time.
#[derive(Clone, Copy, Debug)]
pub struct NavState {
    pub t_s: f64,
    pub s_m: f64,
    pub map_m: Vector3<f64>,
    pub velocity_map_mps: Vector3<f64>,
    pub position: Geodetic,
    pub velocity_ned_mps: Vector3<f64>,
    pub attitude: HeadingPitchRoll,
    pub gyro_radps: Vector3<f64>,
}

/// The planned exposure points and course of each line: the main strips (alternating
/// directions, laid out to the right of the first), then the cross strips (perpendicular,
/// spread along the strips).
fn lines(cfg: &SimConfig) -> Vec<(Vec<[f64; 2]>, f64)> {
    let base = cfg.base_m();
    let spacing = cfg.strip_spacing_m();
    let chi = cfg.strip_course_deg.to_radians();
    let (dir, perp) = ([chi.sin(), chi.cos()], right_perp(chi));
    let strip_len = (cfg.images_per_strip - 1) as f64 * base;
    let line = |a: [f64; 2], d: [f64; 2], n: usize| -> Vec<[f64; 2]> {
        (0..n)
            .map(|k| [a[0] + k as f64 * base * d[0], a[1] + k as f64 * base * d[1]])
            .collect()
    };
    let mut plans: Vec<(Vec<[f64; 2]>, f64)> = Vec::new();
    for i in 0..cfg.strips {
        let off = i as f64 * spacing - 0.5 * (cfg.strips - 1) as f64 * spacing;
        let a = [
            -0.5 * strip_len * dir[0] + off * perp[0],
            -0.5 * strip_len * dir[1] + off * perp[1],
        ];
        let mut pts = line(a, dir, cfg.images_per_strip);
        let mut course = chi;
        if i % 2 == 1 {
            pts.reverse();
            course = chi + std::f64::consts::PI;
        }
        plans.push((pts, wrap_pi(course)));
    }
    let nc = cfg.cross_images.len();
    for (j, &n) in cfg.cross_images.iter().enumerate() {
        let along = (j as f64 + 0.5) / nc as f64 * strip_len - 0.5 * strip_len;
        let len = (n - 1) as f64 * base;
        let a = [
            along * dir[0] - 0.5 * len * perp[0],
            along * dir[1] - 0.5 * len * perp[1],
        ];
        let mut pts = line(a, perp, n);
        let mut course = chi + std::f64::consts::FRAC_PI_2;
        if j % 2 == 1 {
            pts.reverse();
            course += std::f64::consts::PI;
        }
        plans.push((pts, wrap_pi(course)));
    }
    plans
}

/// The path: each line with its run-in and run-out, joined to the next by Dubins turns of
/// the radius of a coordinated turn at the nominal speed and bank.
fn route(cfg: &SimConfig, plans: &[(Vec<[f64; 2]>, f64)]) -> (Vec<Segment>, Vec<StripPlan>) {
    let base = cfg.base_m();
    let radius = cfg.speed_mps * cfg.speed_mps / (G * cfg.bank_deg.to_radians().tan());
    let mut segments = Vec::new();
    let mut strips = Vec::new();
    let mut s_acc = 0.0;
    let mut prev_end: Option<([f64; 2], f64)> = None;
    for (id, (pts, course)) in plans.iter().enumerate() {
        let d = [course.sin(), course.cos()];
        let start = [
            pts[0][0] - cfg.run_in_m * d[0],
            pts[0][1] - cfg.run_in_m * d[1],
        ];
        if let Some((p, c)) = prev_end {
            for seg in dubins(p, c, start, *course, radius) {
                s_acc += seg.length();
                segments.push(seg);
            }
        }
        let s_begin = s_acc;
        let len = ((pts[pts.len() - 1][0] - pts[0][0]).powi(2)
            + (pts[pts.len() - 1][1] - pts[0][1]).powi(2))
        .sqrt();
        let total = len + 2.0 * cfg.run_in_m;
        segments.push(Segment::Straight {
            start,
            course: *course,
            length: total,
        });
        let exposure_s: Vec<f64> = (0..pts.len())
            .map(|k| s_begin + cfg.run_in_m + k as f64 * base)
            .collect();
        s_acc += total;
        strips.push(StripPlan {
            id,
            exposures: pts.clone(),
            course: *course,
            exposure_s,
            s_begin,
            s_end: s_acc,
        });
        prev_end = Some(([start[0] + total * d[0], start[1] + total * d[1]], *course));
    }
    (segments, strips)
}

/// t(s) on a grid of `ds` (Simpson on each interval) up to path length `length`.
fn time_nodes(speed: &SpeedProfile, length: f64, ds: f64) -> Vec<f64> {
    let n = (length / ds).ceil() as usize + 2;
    let mut t_nodes = Vec::with_capacity(n);
    let mut t = 0.0;
    for i in 0..n {
        t_nodes.push(t);
        let s = i as f64 * ds;
        t += ds / 6.0 * (1.0 / speed.at(s) + 4.0 / speed.at(s + 0.5 * ds) + 1.0 / speed.at(s + ds));
    }
    t_nodes
}

impl Flight {
    /// Plans strips, cross strips and turns, and the speed and time profile.
    pub fn plan(cfg: &SimConfig, frame: MappingFrame) -> Flight {
        let base = cfg.base_m();
        let (segments, strips) = route(cfg, &lines(cfg));
        let mut seg_start = Vec::with_capacity(segments.len());
        let mut arcs = Vec::new();
        let mut acc = 0.0;
        for seg in &segments {
            seg_start.push(acc);
            if let Segment::Arc {
                radius,
                turn,
                length,
                ..
            } = seg
            {
                arcs.push((acc, acc + length, turn / radius));
            }
            acc += seg.length();
        }
        let mut rng = Rng::stream(cfg.seed, "flight");
        let bumps: Vec<f64> = strips
            .iter()
            .flat_map(|st| [st.exposure_s[0], st.exposure_s[st.exposure_s.len() - 1]])
            .collect();
        let speed = SpeedProfile {
            v0: cfg.speed_mps,
            eps: cfg.speed_variation,
            lambda: 9000.0,
            phase: 2.0 * std::f64::consts::PI * rng.uniform(),
            waves: speed_waves(
                cfg.speed_rms_mps,
                cfg.speed_wavelengths_m,
                &mut Rng::stream(cfg.seed, "speed"),
            ),
            dv: cfg.end_speed_change_mps,
            bumps,
            r: 0.3 * base,
            w: 0.06 * base,
        };
        let ds = 1.0;
        let t_nodes = time_nodes(&speed, acc, ds);
        let wander: [(f64, f64, f64); 6] = std::array::from_fn(|_| {
            (
                cfg.wander_deg.to_radians() * (0.5 + 0.5 * rng.uniform()) / 2f64.sqrt(),
                2.0 * std::f64::consts::PI / (15.0 + 45.0 * rng.uniform()),
                2.0 * std::f64::consts::PI * rng.uniform(),
            )
        });
        let chi_start = match segments.first() {
            Some(s) => s.eval(0.0).1,
            None => cfg.strip_course_deg.to_radians(),
        };
        Flight {
            segments,
            seg_start,
            arcs,
            chi_start,
            strips,
            length_m: acc,
            speed,
            t_nodes,
            ds,
            height_m: cfg.flying_height_m(),
            frame,
            wind: cfg.wind_mps,
            pitch: cfg.pitch_deg.to_radians(),
            wander,
            smooth_w: 40.0,
        }
    }

    /// Time (s since the start of the path) at arc length s.
    pub fn time_at(&self, s: f64) -> f64 {
        let i = ((s / self.ds).floor() as usize).min(self.t_nodes.len() - 2);
        let s0 = i as f64 * self.ds;
        let h = s - s0;
        let v = |x: f64| 1.0 / self.speed.at(x);
        self.t_nodes[i] + h / 6.0 * (v(s0) + 4.0 * v(s0 + 0.5 * h) + v(s))
    }

    /// Arc length at time t (Newton on t(s)).
    pub fn s_at(&self, t: f64) -> f64 {
        let i = self
            .t_nodes
            .partition_point(|&x| x <= t)
            .clamp(1, self.t_nodes.len() - 1)
            - 1;
        let mut s = i as f64 * self.ds;
        for _ in 0..4 {
            s += (t - self.time_at(s)) * self.speed.at(s);
        }
        s
    }

    /// Duration of the flight (s).
    pub fn duration_s(&self) -> f64 {
        self.time_at(self.length_m)
    }

    fn segment_at(&self, s: f64) -> (usize, f64) {
        let k = self
            .seg_start
            .partition_point(|&x| x <= s)
            .clamp(1, self.segments.len())
            - 1;
        (
            k,
            (s - self.seg_start[k]).clamp(0.0, self.segments[k].length()),
        )
    }

    /// Smoothed course χ̃ and curvature κ̃ at s.
    fn smooth_course(&self, s: f64) -> (f64, f64) {
        let w = self.smooth_w;
        let big = 40.0 * w;
        let i_fn = |x: f64| 0.5 * (x + w * ln_cosh(x / w)) + 0.5 * w * std::f64::consts::LN_2;
        let s_fn = |x: f64| 0.5 * (1.0 + (x / w).tanh());
        let mut chi = self.chi_start;
        let mut kappa = 0.0;
        for &(a, b, k) in &self.arcs {
            if s > b + big {
                chi += k * (b - a);
            } else if s > a - big {
                chi += k * (i_fn(s - a) - i_fn(s - b));
                kappa += k * (s_fn(s - a) - s_fn(s - b));
            }
        }
        (chi, kappa)
    }

    fn attitude_at(&self, t: f64) -> HeadingPitchRoll {
        let s = self.s_at(t);
        let v = self.speed.at(s);
        let (chi, kappa) = self.smooth_course(s);
        let air = [v * chi.sin() - self.wind[0], v * chi.cos() - self.wind[1]];
        let wander = |k: usize| {
            let (a1, f1, p1) = self.wander[2 * k];
            let (a2, f2, p2) = self.wander[2 * k + 1];
            a1 * (f1 * t + p1).sin() + a2 * (f2 * t + p2).sin()
        };
        let heading = air[0].atan2(air[1]) + wander(0);
        let roll = (v * v * kappa / G).atan() + wander(1);
        let pitch = self.pitch + wander(2);
        HeadingPitchRoll::new(wrap_pi(heading), pitch, roll)
    }

    /// The true state at time t.
    pub fn state(&self, t: f64) -> NavState {
        let s = self.s_at(t);
        let (k, u) = self.segment_at(s);
        let (p, chi, _) = self.segments[k].eval(u);
        let v = self.speed.at(s);
        let up = self.height_m + 2.0 * (2.0 * std::f64::consts::PI * s / 7000.0).sin();
        let dup_ds = 2.0
            * (2.0 * std::f64::consts::PI / 7000.0)
            * (2.0 * std::f64::consts::PI * s / 7000.0).cos();
        let map_m = Vector3::new(p[0], p[1], up);
        let velocity_map_mps = Vector3::new(chi.sin(), chi.cos(), dup_ds) * v;
        let ecef = self.frame.map_to_ecef(&map_m);
        let position = crate::frames::geodesy::ecef_to_geodetic(&ecef);
        let vel_ecef = self.frame.map_from_ecef().transpose() * velocity_map_mps;
        let velocity_ned_mps = ned_from_ecef(position.lat_rad, position.lon_rad) * vel_ecef;
        let attitude = self.attitude_at(t);
        // Fourth-order central difference of the rotation vector relative to R(t).
        let h = 2e-3;
        let r0 = attitude.nav_from_body();
        let rv = |dt: f64| so3_log(&(r0.transpose() * self.attitude_at(t + dt).nav_from_body()));
        let w_rel = (rv(-2.0 * h) - rv(2.0 * h) + (rv(h) - rv(-h)) * 8.0) / (12.0 * h);
        let w_il = nav_rate_wrt_inertial_in_nav(position.lat_rad, position.h_m, &velocity_ned_mps);
        let gyro_radps = w_rel + r0.transpose() * w_il;
        NavState {
            t_s: t,
            s_m: s,
            map_m,
            velocity_map_mps,
            position,
            velocity_ned_mps,
            attitude,
            gyro_radps,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dubins_paths_join_their_end_points_with_continuous_course() {
        for (p1, c1) in [
            ([3000.0, 736.0], std::f64::consts::PI * 1.5),
            ([-500.0, 4000.0], 0.3),
            ([200.0, 100.0], 2.0),
        ] {
            let segs = dubins([0.0, 0.0], std::f64::consts::FRAC_PI_2, p1, c1, 900.0);
            assert_eq!(segs.len(), 3);
            let (end, chi, _) = segs[2].eval(segs[2].length());
            assert!(
                ((end[0] - p1[0]).powi(2) + (end[1] - p1[1]).powi(2)).sqrt() < 1e-6,
                "{end:?}"
            );
            assert!(wrap_pi(chi - c1).abs() < 1e-9);
            for w in segs.windows(2) {
                let (a, ca, _) = w[0].eval(w[0].length());
                let (b, cb, _) = w[1].eval(0.0);
                assert!(((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt() < 1e-6);
                assert!(wrap_pi(ca - cb).abs() < 1e-9);
            }
        }
    }
}
