//! Plausibility of a trajectory that validates: findings a user must see before trusting
//! it, each with its numbers. They catch the classic conversion faults — a velocity in
//! the wrong frame (a ROS twist in `base_link` rotated with another frame's attitude), an
//! attitude with an IMU mounting not applied — that no single value betrays.
//!
//! - **Velocity vs positions.** Over pairs of samples ≥ 1 s apart (no gap between), the
//!   mean of the log's velocities against the position difference / time: the median
//!   angle between them, and the median speed ratio, where the vehicle moves ≥ 0.5 m/s.
//!   A median angle above 30° or a ratio outside [0.8, 1.25] is a finding.
//! - **Heading vs track.** |heading − track| (track = direction of the horizontal
//!   velocity, speed ≥ 2 m/s) above 30° for ≥ 10 s in a row: wind crab stays well
//!   below that on an aircraft, and a ground vehicle has none.
//! - **Roll.** |roll| above 60° for ≥ 5 s in a row: beyond any survey aircraft's bank,
//!   and impossible for a ground vehicle (an IMU mounted on its side, not accounted for).

use super::Trajectory;
use crate::frames::geodesy::{geodetic_to_ecef, ned_from_ecef};
use crate::frames::rotation::wrap_pi;

/// Limits of the checks.
const MAX_ANGLE_DEG: f64 = 30.0;
const SPEED_RATIO: (f64, f64) = (0.8, 1.25);
const MAX_CRAB_DEG: f64 = 30.0;
const CRAB_RUN_S: f64 = 10.0;
const MAX_ROLL_DEG: f64 = 60.0;
const ROLL_RUN_S: f64 = 5.0;

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    Some(*v.select_nth_unstable_by(mid, f64::total_cmp).1)
}

/// The log's velocities against its positions: (median angle deg, median speed ratio).
pub fn velocity_vs_positions(traj: &Trajectory, max_gap_s: f64) -> Option<(f64, f64)> {
    let vel = traj.velocity_ned_mps.as_ref()?;
    let n = traj.len();
    let (mut angles, mut ratios) = (Vec::new(), Vec::new());
    let mut j = 0;
    let mut i = 0;
    while i < n {
        j = j.max(i + 1);
        while j < n && traj.t_s[j] - traj.t_s[i] < 1.0 {
            j += 1;
        }
        if j >= n {
            break;
        }
        let dt = traj.t_s[j] - traj.t_s[i];
        let gap = (i..j).any(|k| traj.t_s[k + 1] - traj.t_s[k] > max_gap_s);
        if !gap && dt < 10.0 {
            let p = &traj.position[i];
            let d = ned_from_ecef(p.lat_rad, p.lon_rad)
                * (geodetic_to_ecef(&traj.position[j]) - geodetic_to_ecef(p));
            let v_pos = d / dt;
            let v_log =
                (i..=j).map(|k| vel[k]).sum::<nalgebra::Vector3<f64>>() / (j - i + 1) as f64;
            if v_pos.norm() >= 0.5 {
                let c = v_pos.dot(&v_log) / (v_pos.norm() * v_log.norm().max(1e-12));
                angles.push(c.clamp(-1.0, 1.0).acos().to_degrees());
                ratios.push(v_log.norm() / v_pos.norm());
            }
        }
        i = j;
    }
    Some((median(angles)?, median(ratios)?))
}

/// The longest run of consecutive samples where `bad(i)` holds: (length s, start index).
fn longest_run(traj: &Trajectory, bad: impl Fn(usize) -> bool) -> (f64, usize) {
    let (mut best, mut best_start) = (0.0, 0);
    let mut start = None;
    for i in 0..traj.len() {
        if bad(i) {
            let s = *start.get_or_insert(i);
            let len = traj.t_s[i] - traj.t_s[s];
            if len > best {
                best = len;
                best_start = s;
            }
        } else {
            start = None;
        }
    }
    (best, best_start)
}

/// Every finding, as a sentence with its numbers.
pub fn check(traj: &Trajectory, max_gap_s: f64) -> Vec<String> {
    let mut out = Vec::new();
    if let Some((angle, ratio)) = velocity_vs_positions(traj, max_gap_s) {
        if angle > MAX_ANGLE_DEG || !(SPEED_RATIO.0..=SPEED_RATIO.1).contains(&ratio) {
            out.push(format!(
                "the log's velocities disagree with its positions: median direction difference {angle:.1}° (limit {MAX_ANGLE_DEG}°), speed ratio {ratio:.2} (limits {}–{}) over pairs ≥ 1 s apart — a velocity in another frame (a body-frame twist turned with the wrong attitude, a missing ROS tf)?",
                SPEED_RATIO.0, SPEED_RATIO.1
            ));
        }
    }
    if let (Some(att), Some(vel)) = (&traj.attitude, &traj.velocity_ned_mps) {
        let crab = |i: usize| {
            let v = vel[i];
            let speed = v[0].hypot(v[1]);
            speed >= 2.0
                && wrap_pi(att[i].heading_rad - v[1].atan2(v[0]))
                    .abs()
                    .to_degrees()
                    > MAX_CRAB_DEG
        };
        let (len, start) = longest_run(traj, crab);
        if len >= CRAB_RUN_S {
            let v = vel[start];
            out.push(format!(
                "heading and track differ by more than {MAX_CRAB_DEG}° for {len:.1} s from {} (heading {:.1}°, track {:.1}°): more than any wind crab — an attitude or a velocity in another frame?",
                traj.epoch(start).describe(),
                att[start].heading_rad.to_degrees(),
                v[1].atan2(v[0]).to_degrees()
            ));
        }
    }
    if let Some(att) = &traj.attitude {
        let (len, start) = longest_run(traj, |i| att[i].roll_rad.abs().to_degrees() > MAX_ROLL_DEG);
        if len >= ROLL_RUN_S {
            out.push(format!(
                "|roll| above {MAX_ROLL_DEG}° for {len:.1} s from {} (roll {:.1}°): beyond an aircraft's bank and impossible for a ground vehicle — an IMU mounting not applied (ROS tf)?",
                traj.epoch(start).describe(),
                att[start].roll_rad.to_degrees()
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::GpsTime;
    use crate::trajectory::analytic::CoordinatedTurn;

    fn turn() -> Trajectory {
        let t_ref = GpsTime::from_week_sow(2200, 1000.0).unwrap();
        CoordinatedTurn::example().sample(t_ref, 10.0, 20.0, true, true)
    }

    #[test]
    fn a_consistent_turn_has_no_finding() {
        let t = turn();
        let (angle, ratio) = velocity_vs_positions(&t, 1.0).unwrap();
        // A 3°/s turn: the chord over 1 s is 1.5° off the mean velocity at most.
        assert!(angle < 2.0 && (ratio - 1.0).abs() < 0.01, "{angle} {ratio}");
        assert!(check(&t, 1.0).is_empty(), "{:?}", check(&t, 1.0));
    }

    #[test]
    fn a_velocity_the_wrong_way_a_side_mounted_imu_and_a_wrong_heading_are_found() {
        let mut t = turn();
        for v in t.velocity_ned_mps.as_mut().unwrap() {
            *v = -*v;
        }
        let f = check(&t, 1.0);
        assert!(
            f.iter()
                .any(|m| m.contains("disagree with its positions") && m.contains("180.0°")),
            "{f:?}"
        );
        // The negated velocity also turns the track by 180° against the heading.
        assert!(
            f.iter().any(|m| m.contains("heading and track differ")),
            "{f:?}"
        );

        let mut t = turn();
        for a in t.attitude.as_mut().unwrap() {
            a.roll_rad += 89.5f64.to_radians();
        }
        let f = check(&t, 1.0);
        assert_eq!(f.len(), 1, "{f:?}");
        assert!(
            f[0].contains("|roll| above 60°") && f[0].contains("20.0 s"),
            "{f:?}"
        );

        let mut t = turn();
        for a in t.attitude.as_mut().unwrap().iter_mut().skip(50).take(120) {
            a.heading_rad += 45f64.to_radians();
        }
        let f = check(&t, 1.0);
        assert_eq!(f.len(), 1, "{f:?}");
        assert!(
            f[0].contains("heading and track differ") && f[0].contains("11.9 s"),
            "{f:?}"
        );
    }
}
