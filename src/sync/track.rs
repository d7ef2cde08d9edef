//! The trajectory as a curve in the mapping frame: its position at any epoch (cubic Hermite
//! between records, from their positions and velocities) and the epochs at which it passes a
//! point.
//!
//! **Breaks.** A track may be sparse (the exposure rows of a table, one per photo): an
//! interval longer than `break_s` (a turn between strips) is not interpolated. Within
//! `reach_s` of a record on either side of a break, and of the first and last records, the
//! position follows the record's tangent, p(t) = p_k + v_k (t − t_k); farther, the track has
//! no position.
//!
//! **Passes.** The records, thinned to one every `step_m` metres of path (or one second),
//! are binned in a grid of cells of the search radius. The records within the radius of a
//! point x form runs of consecutive records: one run per pass. In each run the nearest
//! record k gives the epoch t* = t_k + (x − p_k)·v_k / |v_k|² (the foot of x on the local
//! tangent, kept within the neighbouring records), and the distance |x − p(t*)|.

use nalgebra::Vector3;
use rustc_hash::FxHashMap;

/// A trajectory in the mapping frame.
#[derive(Clone, Debug)]
pub struct Track {
    t_s: Vec<f64>,
    p_m: Vec<Vector3<f64>>,
    v_mps: Vec<Vector3<f64>>,
    /// Thinned record indices and their grid.
    thin: Vec<usize>,
    /// Longer intervals are breaks; the tangent reaches this far from a break's records.
    break_s: f64,
    reach_s: f64,
    cell_m: f64,
    grid: FxHashMap<(i64, i64, i64), Vec<u32>>,
}

/// Where the trajectory passes a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pass {
    pub t_s: f64,
    pub distance_m: f64,
}

impl Track {
    /// A dense track from records (times ascending) with a grid of `radius_m` cells: no
    /// breaks, the tangent reaching one record interval beyond the ends.
    pub fn new(
        t_s: Vec<f64>,
        p_m: Vec<Vector3<f64>>,
        v_mps: Vec<Vector3<f64>>,
        radius_m: f64,
    ) -> Self {
        let reach_s = match (t_s.first(), t_s.get(1)) {
            (Some(a), Some(b)) => (b - a).abs().max(1e-3),
            _ => 1.0,
        };
        Self::with_breaks(t_s, p_m, v_mps, radius_m, f64::INFINITY, reach_s)
    }

    /// A track whose intervals longer than `break_s` are breaks, the tangent reaching
    /// `reach_s` from the records beside them (see the module docs).
    pub fn with_breaks(
        t_s: Vec<f64>,
        p_m: Vec<Vector3<f64>>,
        v_mps: Vec<Vector3<f64>>,
        radius_m: f64,
        break_s: f64,
        reach_s: f64,
    ) -> Self {
        let mut thin = Vec::new();
        let step_m = (radius_m / 4.0).max(0.5);
        let mut last: Option<usize> = None;
        for k in 0..t_s.len() {
            let keep = match last {
                None => true,
                Some(l) => (p_m[k] - p_m[l]).norm() >= step_m || t_s[k] - t_s[l] >= 1.0,
            };
            if keep || k + 1 == t_s.len() {
                thin.push(k);
                last = Some(k);
            }
        }
        let mut t = Track {
            t_s,
            p_m,
            v_mps,
            thin,
            break_s,
            reach_s,
            cell_m: radius_m.max(1.0),
            grid: FxHashMap::default(),
        };
        for (n, &k) in t.thin.iter().enumerate() {
            let c = t.cell(&t.p_m[k]);
            t.grid.entry(c).or_default().push(n as u32);
        }
        t
    }

    fn cell(&self, x: &Vector3<f64>) -> (i64, i64, i64) {
        let f = |v: f64| (v / self.cell_m).floor() as i64;
        (f(x.x), f(x.y), f(x.z))
    }

    pub fn span_s(&self) -> Option<(f64, f64)> {
        Some((*self.t_s.first()?, *self.t_s.last()?))
    }

    /// Position and velocity at t (None beyond the tangents' reach).
    pub fn state(&self, t: f64) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let (a, b) = self.span_s()?;
        if !t.is_finite() {
            return None;
        }
        let n = self.t_s.len();
        let tangent = |k: usize| {
            ((t - self.t_s[k]).abs() <= self.reach_s).then(|| {
                (
                    self.p_m[k] + self.v_mps[k] * (t - self.t_s[k]),
                    self.v_mps[k],
                )
            })
        };
        if t < a {
            return tangent(0);
        }
        if t > b || n == 1 {
            return tangent(n - 1);
        }
        let k = self.t_s.partition_point(|&x| x <= t).clamp(1, n - 1) - 1;
        let h = self.t_s[k + 1] - self.t_s[k];
        if h <= 0.0 {
            return Some((self.p_m[k], self.v_mps[k]));
        }
        if h > self.break_s {
            return tangent(k).or_else(|| tangent(k + 1));
        }
        let s = (t - self.t_s[k]) / h;
        let (p0, p1, m0, m1) = (
            self.p_m[k],
            self.p_m[k + 1],
            self.v_mps[k] * h,
            self.v_mps[k + 1] * h,
        );
        let (s2, s3) = (s * s, s * s * s);
        let p = p0 * (2.0 * s3 - 3.0 * s2 + 1.0)
            + m0 * (s3 - 2.0 * s2 + s)
            + p1 * (-2.0 * s3 + 3.0 * s2)
            + m1 * (s3 - s2);
        let v = (p0 * (6.0 * s2 - 6.0 * s)
            + m0 * (3.0 * s2 - 4.0 * s + 1.0)
            + p1 * (-6.0 * s2 + 6.0 * s)
            + m1 * (3.0 * s2 - 2.0 * s))
            / h;
        Some((p, v))
    }

    /// The passes of the trajectory within `radius_m` of x (at most the grid's radius),
    /// in time order.
    pub fn epochs_near(&self, x: &Vector3<f64>, radius_m: f64) -> Vec<Pass> {
        let r = radius_m.min(self.cell_m);
        let (cx, cy, cz) = self.cell(x);
        let mut hits: Vec<u32> = Vec::new();
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(v) = self.grid.get(&(cx + dx, cy + dy, cz + dz)) {
                        hits.extend(
                            v.iter()
                                .filter(|&&n| (self.p_m[self.thin[n as usize]] - x).norm() <= r),
                        );
                    }
                }
            }
        }
        hits.sort_unstable();
        let mut passes = Vec::new();
        let mut run_start = 0;
        for i in 0..hits.len() {
            let end = i + 1 == hits.len() || hits[i + 1] != hits[i] + 1 || {
                let (a, b) = (self.thin[hits[i] as usize], self.thin[hits[i + 1] as usize]);
                self.t_s[b] - self.t_s[a] > self.break_s
            };
            if end {
                let best = hits[run_start..=i]
                    .iter()
                    .map(|&n| self.thin[n as usize])
                    .min_by(|&a, &b| {
                        (self.p_m[a] - x)
                            .norm_squared()
                            .total_cmp(&(self.p_m[b] - x).norm_squared())
                    });
                if let Some(k) = best {
                    passes.push(self.foot(x, k));
                }
                run_start = i + 1;
            }
        }
        passes
    }

    /// The foot of x on the track near record k: tangent steps from t_k, kept within
    /// the neighbouring records (or the tangent's reach beside a break or an end).
    fn foot(&self, x: &Vector3<f64>, k: usize) -> Pass {
        let last = self.t_s.len() - 1;
        let side = |j: Option<usize>| match j {
            Some(j) if (self.t_s[j] - self.t_s[k]).abs() <= self.break_s => self.t_s[j],
            _ => f64::NAN,
        };
        let lo = side(k.checked_sub(1));
        let lo = if lo.is_nan() {
            self.t_s[k] - self.reach_s
        } else {
            lo
        };
        let hi = side((k < last).then_some(k + 1));
        let hi = if hi.is_nan() {
            self.t_s[k] + self.reach_s
        } else {
            hi
        };
        let mut t = self.t_s[k];
        for _ in 0..4 {
            let Some((p, v)) = self.state(t) else { break };
            let vv = v.norm_squared();
            if vv < 1e-6 {
                break;
            }
            t = (t + (x - p).dot(&v) / vv).clamp(lo, hi);
        }
        let d = self.state(t).map_or(f64::INFINITY, |(p, _)| (x - p).norm());
        Pass {
            t_s: t,
            distance_m: d,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two strips at 50 m/s, 200 m apart, flown opposite ways, joined by a turn.
    fn racetrack() -> Track {
        let (mut t, mut p, mut v) = (Vec::new(), Vec::new(), Vec::new());
        let r = 100.0;
        let speed = 50.0;
        let l = 2000.0;
        let turn_s = std::f64::consts::PI * r / speed;
        let strip_s = l / speed;
        let mut k = 0.0;
        while k <= 2.0 * strip_s + turn_s {
            let (x, vel) = if k <= strip_s {
                (
                    Vector3::new(speed * k, 0.0, 500.0),
                    Vector3::new(speed, 0.0, 0.0),
                )
            } else if k <= strip_s + turn_s {
                let a = (k - strip_s) * speed / r;
                (
                    Vector3::new(l + r * a.sin(), r - r * a.cos(), 500.0),
                    Vector3::new(speed * a.cos(), speed * a.sin(), 0.0),
                )
            } else {
                let s = k - strip_s - turn_s;
                (
                    Vector3::new(l - speed * s, 2.0 * r, 500.0),
                    Vector3::new(-speed, 0.0, 0.0),
                )
            };
            t.push(k);
            p.push(x);
            v.push(vel);
            k += 0.1;
        }
        Track::new(t, p, v, 50.0)
    }

    #[test]
    fn finds_each_pass_at_its_epoch() {
        let tr = racetrack();
        // A point 3 m beside the first strip at x = 730 m: passed at 14.6 s.
        let passes = tr.epochs_near(&Vector3::new(730.0, 3.0, 500.0), 50.0);
        assert_eq!(passes.len(), 1, "{passes:?}");
        assert!((passes[0].t_s - 14.6).abs() < 1e-6, "{passes:?}");
        assert!((passes[0].distance_m - 3.0).abs() < 1e-6);
        // Between the strips (100 m from each) with a wide radius: nothing within 50 m.
        assert!(tr
            .epochs_near(&Vector3::new(730.0, 100.0, 500.0), 50.0)
            .is_empty());
        // Positions between records follow the curve (the turn's radius kept).
        let (p, v) = tr.state(40.0 + 1.05).unwrap();
        assert!(((p - Vector3::new(2000.0, 100.0, 500.0)).norm() - 100.0).abs() < 1e-3);
        assert!((v.norm() - 50.0).abs() < 0.05);
        assert!(tr.state(-1.0).is_none());
        assert!(tr.state(-0.05).is_some());
        // Beyond the last record, on its tangent (one interval out at most).
        let end = tr.span_s().unwrap().1;
        let (p, _) = tr.state(end).unwrap();
        let passes = tr.epochs_near(&(p + Vector3::new(-1.0, 0.5, 0.0)), 50.0);
        assert!((passes[0].t_s - (end + 0.02)).abs() < 1e-9, "{passes:?}");
    }

    #[test]
    fn a_sparse_track_is_not_interpolated_across_its_breaks() {
        // Records every 10 s along x at 70 m/s, a 60 s turn to the strip 200 m north flown
        // back: the turn is a break, the tangents reach 10 s beyond each strip's ends.
        let (mut t, mut p, mut v) = (Vec::new(), Vec::new(), Vec::new());
        for k in 0..5 {
            t.push(10.0 * k as f64);
            p.push(Vector3::new(700.0 * k as f64, 0.0, 0.0));
            v.push(Vector3::new(70.0, 0.0, 0.0));
        }
        for k in 0..5 {
            t.push(100.0 + 10.0 * k as f64);
            p.push(Vector3::new(2800.0 - 700.0 * k as f64, 200.0, 0.0));
            v.push(Vector3::new(-70.0, 0.0, 0.0));
        }
        let tr = Track::with_breaks(t, p, v, 300.0, 30.0, 10.0);
        // 3.5 s past the strip's last record: on its tangent, 245 m on.
        let (q, _) = tr.state(43.5).unwrap();
        assert!((q - Vector3::new(3045.0, 0.0, 0.0)).norm() < 1e-9);
        // Mid-turn: no position.
        assert!(tr.state(70.0).is_none());
        // A point beyond the strip's end is passed on the tangent; one before the next
        // strip's start, on its tangent.
        let passes = tr.epochs_near(&Vector3::new(3045.0, 2.0, 0.0), 300.0);
        assert_eq!(passes.len(), 1, "{passes:?}");
        assert!((passes[0].t_s - 43.5).abs() < 1e-9, "{passes:?}");
        let passes = tr.epochs_near(&Vector3::new(3080.0, 201.0, 0.0), 300.0);
        assert!((passes[0].t_s - 96.0).abs() < 1e-9, "{passes:?}");
        // Between the two ends (within reach of both): one pass on each side of the break.
        let passes = tr.epochs_near(&Vector3::new(3000.0, 100.0, 0.0), 300.0);
        assert_eq!(passes.len(), 2, "{passes:?}");
        assert!(passes[0].t_s < 50.0 && passes[1].t_s > 90.0, "{passes:?}");
    }
}
