//! Three-point stencil derivatives on non-uniform spacing.
//!
//! For nodes t0 < t1 < t2 with h1 = t1 − t0 and h2 = t2 − t1, the derivative of the
//! quadratic through (t_k, f_k) is, at each node (all second-order accurate):
//!
//! - centre:  f'(t1) = −h2/(h1(h1+h2)) f0 + (h2−h1)/(h1 h2) f1 + h1/(h2(h1+h2)) f2
//! - start:   f'(t0) = −(2h1+h2)/(h1(h1+h2)) f0 + (h1+h2)/(h1 h2) f1 − h1/(h2(h1+h2)) f2
//! - end:     f'(t2) = h2/(h1(h1+h2)) f0 − (h1+h2)/(h1 h2) f1 + (h1+2h2)/(h2(h1+h2)) f2
//!
//! Interior samples use the centred form, the first and last samples the one-sided forms.
//!
//! Velocities are differentiated in ECEF (no frame rotates under them) and then rotated
//! to NED at each sample. Attitude rates are differentiated as rotation vectors relative
//! to the sample itself, r_j = log(R_iᵀ R_j), whose derivative at t_i is the body rate
//! relative to the level frame ω_l'b'^b'; the gyro rate adds the level frame's inertial
//! rate: ω_ib'^b' = ω_l'b'^b' + R_l'^b' ω_il'^l'.

use crate::frames::geodesy::{geodetic_to_ecef, ned_from_ecef};
use crate::frames::navigation::nav_rate_wrt_inertial_in_nav;
use crate::frames::rotation::so3_log;
use crate::frames::{Geodetic, HeadingPitchRoll};
use nalgebra::Vector3;

/// Which node of a three-node window the derivative is taken at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Node {
    Start,
    Centre,
    End,
}

/// Weights (w0, w1, w2) of the derivative at `node` for nodes t0 < t1 < t2.
pub fn weights(t: [f64; 3], node: Node) -> [f64; 3] {
    let h1 = t[1] - t[0];
    let h2 = t[2] - t[1];
    let s = h1 + h2;
    match node {
        Node::Centre => [-h2 / (h1 * s), (h2 - h1) / (h1 * h2), h1 / (h2 * s)],
        Node::Start => [-(h1 + s) / (h1 * s), s / (h1 * h2), -h1 / (h2 * s)],
        Node::End => [h2 / (h1 * s), -s / (h1 * h2), (h2 + s) / (h2 * s)],
    }
}

/// The window (first index, node) used for sample `i` of `n ≥ 3`.
pub fn window(i: usize, n: usize) -> (usize, Node) {
    if i == 0 {
        (0, Node::Start)
    } else if i + 1 == n {
        (n - 3, Node::End)
    } else {
        (i - 1, Node::Centre)
    }
}

/// Derivative of vector samples `f` at every epoch `t` (n ≥ 3, strictly increasing).
pub fn derivative(t: &[f64], f: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let n = t.len();
    (0..n)
        .map(|i| {
            let (a, node) = window(i, n);
            let w = weights([t[a], t[a + 1], t[a + 2]], node);
            f[a] * w[0] + f[a + 1] * w[1] + f[a + 2] * w[2]
        })
        .collect()
}

/// NED velocities (m/s) from geodetic positions by the three-point stencil in ECEF.
pub fn velocities_ned_from_positions(t: &[f64], position: &[Geodetic]) -> Vec<Vector3<f64>> {
    let ecef: Vec<Vector3<f64>> = position.iter().map(geodetic_to_ecef).collect();
    derivative(t, &ecef)
        .iter()
        .zip(position)
        .map(|(v, p)| ned_from_ecef(p.lat_rad, p.lon_rad) * v)
        .collect()
}

/// Gyro rates ω_ib'^b' (rad/s) from attitudes by the three-point stencil on rotation
/// vectors, plus the level frame's rate from position and velocity.
pub fn gyro_rates_from_attitudes(
    t: &[f64],
    position: &[Geodetic],
    velocity_ned_mps: &[Vector3<f64>],
    attitude: &[HeadingPitchRoll],
) -> Vec<Vector3<f64>> {
    let n = t.len();
    let rot: Vec<_> = attitude
        .iter()
        .map(HeadingPitchRoll::nav_from_body)
        .collect();
    (0..n)
        .map(|i| {
            let (a, node) = window(i, n);
            let w = weights([t[a], t[a + 1], t[a + 2]], node);
            let ri_t = rot[i].transpose();
            let mut w_rel = Vector3::zeros();
            for (k, wk) in w.iter().enumerate() {
                let j = a + k;
                if j != i {
                    w_rel += so3_log(&(ri_t * rot[j])) * *wk;
                }
            }
            let w_il = nav_rate_wrt_inertial_in_nav(
                position[i].lat_rad,
                position[i].h_m,
                &velocity_ned_mps[i],
            );
            w_rel + ri_t * w_il
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_are_exact_for_quadratics_on_uneven_nodes() {
        let t = [0.3, 0.41, 0.78];
        let f = |x: f64| 2.0 - 3.0 * x + 5.0 * x * x;
        let df = |x: f64| -3.0 + 10.0 * x;
        for (node, at) in [(Node::Start, t[0]), (Node::Centre, t[1]), (Node::End, t[2])] {
            let w = weights(t, node);
            let d = w[0] * f(t[0]) + w[1] * f(t[1]) + w[2] * f(t[2]);
            assert!((d - df(at)).abs() < 1e-12, "{node:?}: {d} vs {}", df(at));
        }
    }

    #[test]
    fn derivative_is_second_order_halving_the_step_quarters_the_error() {
        // sin on jittered nodes: the max error must fall by ≈ 4 when h halves.
        let err = |h: f64| {
            let n = (2.0 / h) as usize;
            let t: Vec<f64> = (0..n)
                .map(|i| i as f64 * h + if i % 2 == 1 { 0.3 * h } else { 0.0 })
                .collect();
            let f: Vec<Vector3<f64>> = t.iter().map(|&x| Vector3::new(x.sin(), 0.0, 0.0)).collect();
            let d = derivative(&t, &f);
            t.iter()
                .zip(&d)
                .map(|(x, v)| (v[0] - x.cos()).abs())
                .fold(0.0, f64::max)
        };
        let (e1, e2, e3) = (err(0.02), err(0.01), err(0.005));
        let (r1, r2) = (e1 / e2, e2 / e3);
        assert!((3.5..4.5).contains(&r1), "ratio {r1}");
        assert!((3.5..4.5).contains(&r2), "ratio {r2}");
    }
}
