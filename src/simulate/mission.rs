//! A complete simulated mission: flight, exposures, ground, image measurements, the
//! logged (erroneous) trajectory, and the truth.
//!
//! - True exposure epoch t_k at each planned exposure point; the recorded time tag is
//!   t_k − Δt (docs/CONVENTIONS.md §1: true = recorded + Δt).
//! - Camera attitude R_c^l = R_l'^l(rigorous) · R_b'^l'(t_k) · R_b^b' · R_c^b(Υ); projection
//!   centre X = x_nav(t_k) − R_c^l (A^c + N^c) (eq. 1 without shift).
//! - Terrain U(E, N) = A (½ sin(2πE/3000) cos(2πN/4100) + 0.3 sin(2π(E+N)/2300)).
//! - Logged trajectory = truth + GPS shift (block/strip, with drift) + a smooth error
//!   process e(t) that takes independent N(0, σ²) values at the recorded exposure epochs
//!   (cosine-interpolated between them, so interpolating the log at an exposure epoch
//!   returns exactly that value) + cycle slip. Gyro rates get white noise of σ_gyro.

use super::config::{ShiftTruth, SimConfig};
use super::flight::{Flight, NavState};
use super::rng::Rng;
pub use crate::block::tables::PointKind;
use crate::frames::rotation::{
    body_frd_from_body_flu, map_from_nav_rigorous, HeadingPitchRoll, OmegaPhiKappa,
};
use crate::frames::{Geodetic, GpsTime, MappingFrame};
use crate::model::collinearity::Collinearity;
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

/// A ground point: truth and, for GCPs and check points, the surveyed coordinates.
#[derive(Clone, Debug, Serialize)]
pub struct GroundPoint {
    pub id: String,
    pub kind: PointKind,
    pub true_m: [f64; 3],
    pub surveyed_m: Option<[f64; 3]>,
}

/// One image: its strip, epochs and true exterior orientation.
#[derive(Clone, Debug, Serialize)]
pub struct ImageTruth {
    pub image_id: String,
    pub camera_id: String,
    pub strip_id: usize,
    pub t_true_gps_s: String,
    pub t_recorded_gps_s: String,
    /// Projection centre (m) and ω, φ, κ (deg) in the mapping frame.
    pub x_m: [f64; 3],
    pub omega_phi_kappa_deg: [f64; 3],
    /// Noise-free control at the recorded epoch: navigation point (m, mapping frame),
    /// velocity (m/s, mapping frame), INS attitude (deg).
    pub control_map_m: [f64; 3],
    pub control_velocity_map_mps: [f64; 3],
    pub control_heading_pitch_roll_deg: [f64; 3],
    /// The GPS shift applied to this image's control (m).
    pub shift_m: [f64; 3],
    #[serde(skip)]
    pub eo: [f64; 6],
    #[serde(skip)]
    pub t_recorded: GpsTime,
}

/// One image measurement.
#[derive(Clone, Debug, Serialize)]
pub struct Measurement {
    pub image: usize,
    pub point: usize,
    pub x_mm: f64,
    pub y_mm: f64,
    pub true_x_mm: f64,
    pub true_y_mm: f64,
    pub blunder: bool,
}

/// A logged trajectory sample.
#[derive(Clone, Copy, Debug)]
pub struct LogSample {
    pub t: GpsTime,
    pub position: Geodetic,
    pub velocity_ned_mps: Vector3<f64>,
    pub attitude: HeadingPitchRoll,
    pub gyro_radps: Vector3<f64>,
}

/// Everything simulated.
pub struct Mission {
    pub config: SimConfig,
    pub frame: MappingFrame,
    pub t0: GpsTime,
    pub flight: Flight,
    pub images: Vec<ImageTruth>,
    pub points: Vec<GroundPoint>,
    pub measurements: Vec<Measurement>,
    pub strip_shifts_m: Vec<[f64; 3]>,
    pub log: Vec<LogSample>,
}

/// Terrain height in the mapping frame (m).
pub fn terrain_m(cfg: &SimConfig, e: f64, n: f64) -> f64 {
    let tau = 2.0 * std::f64::consts::PI;
    cfg.terrain_amplitude_m
        * (0.5 * (tau * e / 3000.0).sin() * (tau * n / 4100.0).cos()
            + 0.3 * (tau * (e + n) / 2300.0).sin())
}

/// The camera model of the mission (image coordinates of a point, with distortion).
pub fn camera(cfg: &SimConfig) -> Collinearity {
    Collinearity {
        x_mm: 0.0,
        y_mm: 0.0,
        c_mm: cfg.c_mm,
        x0_mm: 0.0,
        y0_mm: 0.0,
    }
}

/// R_c^l and projection centre from a navigation state (eq. 1–2, rigorous R_l'^l).
pub fn camera_pose(
    cfg: &SimConfig,
    frame: &MappingFrame,
    st: &NavState,
) -> (Matrix3<f64>, Vector3<f64>) {
    camera_pose_with(frame, st, cfg.boresight_deg, cfg.lever_arm_m, cfg.nodal_m)
}

/// R_c^l and projection centre for a mount (boresight deg, lever arm m, nodal distance m).
pub fn camera_pose_with(
    frame: &MappingFrame,
    st: &NavState,
    boresight_deg: [f64; 3],
    lever_arm_m: [f64; 3],
    nodal_m: f64,
) -> (Matrix3<f64>, Vector3<f64>) {
    let b = boresight_deg;
    let body_from_camera =
        OmegaPhiKappa::new(b[0].to_radians(), b[1].to_radians(), b[2].to_radians()).matrix();
    let o = frame.origin;
    let map_from_nav = map_from_nav_rigorous(
        o.lat_rad,
        o.lon_rad,
        st.position.lat_rad,
        st.position.lon_rad,
    );
    let map_from_camera =
        map_from_nav * st.attitude.nav_from_body() * body_frd_from_body_flu() * body_from_camera;
    let a = Vector3::new(lever_arm_m[0], lever_arm_m[1], lever_arm_m[2] + nodal_m);
    (map_from_camera, st.map_m - map_from_camera * a)
}

/// The smooth error process through independent values at the nodes.
struct NodeNoise {
    t: Vec<f64>,
    v: Vec<[f64; 3]>,
}

impl NodeNoise {
    /// Values N(0, σ²) at the nodes (sorted by time), independent (`tau_s` = 0) or a
    /// first-order Gauss–Markov process: e_k = ρ e_{k−1} + √(1 − ρ²) σ n_k, ρ = exp(−Δt/τ).
    fn new(mut t: Vec<f64>, sigma: [f64; 3], rng: &mut Rng, off: bool, tau_s: f64) -> Self {
        t.sort_by(f64::total_cmp);
        let mut v: Vec<[f64; 3]> = Vec::with_capacity(t.len());
        for k in 0..t.len() {
            if off {
                v.push([0.0; 3]);
                continue;
            }
            let n = [rng.normal(), rng.normal(), rng.normal()];
            let rho = if tau_s > 0.0 && k > 0 {
                (-(t[k] - t[k - 1]) / tau_s).exp()
            } else {
                0.0
            };
            let prev = if k > 0 { v[k - 1] } else { [0.0; 3] };
            let q = (1.0 - rho * rho).sqrt();
            v.push(std::array::from_fn(|i| rho * prev[i] + q * sigma[i] * n[i]));
        }
        NodeNoise { t, v }
    }
    fn at(&self, t: f64) -> [f64; 3] {
        let n = self.t.len();
        if n == 0 {
            return [0.0; 3];
        }
        if t <= self.t[0] {
            return self.v[0];
        }
        if t >= self.t[n - 1] {
            return self.v[n - 1];
        }
        let k = self.t.partition_point(|&x| x <= t) - 1;
        let s = (t - self.t[k]) / (self.t[k + 1] - self.t[k]);
        let w = 0.5 * (1.0 - (std::f64::consts::PI * s).cos());
        std::array::from_fn(|i| self.v[k][i] * (1.0 - w) + self.v[k + 1][i] * w)
    }
}

/// The true GPS shift of each strip and its drift.
struct Shifts<'a> {
    cfg: &'a SimConfig,
    flight: &'a Flight,
    strip_m: Vec<[f64; 3]>,
}

impl<'a> Shifts<'a> {
    fn new(cfg: &'a SimConfig, flight: &'a Flight) -> Shifts<'a> {
        let mut rng = Rng::stream(cfg.seed, "shift");
        let strip_m = (0..flight.strips.len())
            .map(|_| match cfg.shift {
                ShiftTruth::None => [0.0; 3],
                ShiftTruth::Block => cfg.shift_m,
                ShiftTruth::Strip => {
                    std::array::from_fn(|i| cfg.shift_m[i] + cfg.shift_sigma_m * rng.normal())
                }
            })
            .collect();
        Shifts {
            cfg,
            flight,
            strip_m,
        }
    }

    /// The shift at time t (s after the start) and path length s (m).
    fn at(&self, t: f64, s: f64) -> [f64; 3] {
        let k = self
            .flight
            .strips
            .iter()
            .rposition(|st| st.s_begin <= s)
            .unwrap_or(0);
        let tb = self.flight.time_at(self.flight.strips[k].s_begin);
        std::array::from_fn(|i| self.strip_m[k][i] + self.cfg.shift_drift_mps[i] * (t - tb))
    }
}

/// One image of a camera at a true exposure time.
fn image_truth(
    m: &Mounting,
    number: usize,
    strip: usize,
    t_true: f64,
    ctx: (&MappingFrame, &Flight, &Shifts, GpsTime, f64),
) -> ImageTruth {
    let (frame, flight, shifts, t0, nodal_m) = ctx;
    let nav = flight.state(t_true);
    let t_rec = t_true - m.dt_s;
    let (r, x) = camera_pose_with(frame, &nav, m.boresight_deg, m.lever_arm_m, nodal_m);
    let opk = OmegaPhiKappa::from_matrix(&r);
    let ctrl = flight.state(t_rec);
    ImageTruth {
        image_id: format!("IMG_{number:04}{}", m.suffix),
        camera_id: m.id.to_string(),
        strip_id: strip + 1,
        t_true_gps_s: t0.saturating_plus_seconds(t_true).to_gps_seconds_string(),
        t_recorded_gps_s: t0.saturating_plus_seconds(t_rec).to_gps_seconds_string(),
        x_m: [x[0], x[1], x[2]],
        omega_phi_kappa_deg: [
            opk.omega_rad.to_degrees(),
            opk.phi_rad.to_degrees(),
            opk.kappa_rad.to_degrees(),
        ],
        control_map_m: [ctrl.map_m[0], ctrl.map_m[1], ctrl.map_m[2]],
        control_velocity_map_mps: [
            ctrl.velocity_map_mps[0],
            ctrl.velocity_map_mps[1],
            ctrl.velocity_map_mps[2],
        ],
        control_heading_pitch_roll_deg: [
            ctrl.attitude.heading_rad.to_degrees(),
            ctrl.attitude.pitch_rad.to_degrees(),
            ctrl.attitude.roll_rad.to_degrees(),
        ],
        shift_m: shifts.at(t_rec, ctrl.s_m),
        eo: [x[0], x[1], x[2], opk.omega_rad, opk.phi_rad, opk.kappa_rad],
        t_recorded: t0.saturating_plus_seconds(t_rec),
    }
}

/// A camera's mounting and time offset.
struct Mounting {
    id: &'static str,
    suffix: &'static str,
    boresight_deg: [f64; 3],
    lever_arm_m: [f64; 3],
    dt_s: f64,
}

/// The images of the first camera and (optionally) a second camera triggered with it, and
/// the first camera's recorded epochs (s after the start), the INS/GPS error nodes.
fn simulate_images(
    cfg: &SimConfig,
    frame: &MappingFrame,
    flight: &Flight,
    t0: GpsTime,
    shifts: &Shifts,
) -> (Vec<ImageTruth>, Vec<f64>) {
    let mut mounts = vec![Mounting {
        id: "cam1",
        suffix: "",
        boresight_deg: cfg.boresight_deg,
        lever_arm_m: cfg.lever_arm_m,
        dt_s: cfg.dt_ms * 1e-3,
    }];
    if let Some(c2) = &cfg.camera2 {
        mounts.push(Mounting {
            id: "cam2",
            suffix: "_B",
            boresight_deg: c2.boresight_deg,
            lever_arm_m: c2.lever_arm_m,
            dt_s: c2.dt_ms * 1e-3,
        });
    }
    let mut images = Vec::new();
    let mut recorded = Vec::new();
    let mut number = 0;
    for st in &flight.strips {
        for &s in &st.exposure_s {
            let t_true = flight.time_at(s);
            number += 1;
            for m in &mounts {
                let ctx = (frame, flight, shifts, t0, cfg.nodal_m);
                images.push(image_truth(m, number, st.id, t_true, ctx));
                if m.id == "cam1" {
                    recorded.push(t_true - m.dt_s);
                }
            }
        }
    }
    (images, recorded)
}

/// The ground covered by the images: E and N extents of the footprints on height 0.
fn covered_area(cfg: &SimConfig, images: &[ImageTruth]) -> [f64; 4] {
    let half_fmt = 0.5 * cfg.format_mm;
    let ground = |x: &[f64; 6], xi: f64, yi: f64| -> [f64; 2] {
        let r = OmegaPhiKappa::new(x[3], x[4], x[5]).matrix();
        let d = r * Vector3::new(xi, yi, -cfg.c_mm);
        let k = -x[2] / d[2];
        [x[0] + k * d[0], x[1] + k * d[1]]
    };
    let (mut emin, mut emax, mut nmin, mut nmax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for im in images {
        for (xi, yi) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
            let g = ground(&im.eo, xi * half_fmt, yi * half_fmt);
            emin = emin.min(g[0]);
            emax = emax.max(g[0]);
            nmin = nmin.min(g[1]);
            nmax = nmax.max(g[1]);
        }
    }
    [emin, emax, nmin, nmax]
}

/// Adds a ground point of a kind on the terrain, surveyed with the kind's σ.
fn add_point(
    cfg: &SimConfig,
    kind: PointKind,
    en: [f64; 2],
    points: &mut Vec<GroundPoint>,
    rng: &mut Rng,
    counts: &mut [usize; 3],
) {
    let u = terrain_m(cfg, en[0], en[1]);
    let true_m = [en[0], en[1], u];
    let surveyed_m = match kind {
        PointKind::Tie => None,
        _ if cfg.noise_free => Some(true_m),
        PointKind::Check => Some(std::array::from_fn(|i| {
            true_m[i] + cfg.sigma_check_m[i] * rng.normal()
        })),
        PointKind::Gcp => Some(std::array::from_fn(|i| {
            true_m[i] + cfg.sigma_gcp_m[i] * rng.normal()
        })),
    };
    let prefix = match kind {
        PointKind::Gcp => "GCP",
        PointKind::Check => "CP",
        PointKind::Tie => "T",
    };
    let k = match kind {
        PointKind::Gcp => 0,
        PointKind::Check => 1,
        PointKind::Tie => 2,
    };
    counts[k] += 1;
    let n = counts[k];
    points.push(GroundPoint {
        id: format!("{prefix}{n:03}"),
        kind,
        true_m,
        surveyed_m,
    });
}

/// GCPs at the block's corners and edges, check points on an inner grid, tie points on a
/// jittered grid over the covered area.
fn ground_points(cfg: &SimConfig, images: &[ImageTruth]) -> Vec<GroundPoint> {
    let [emin, emax, nmin, nmax] = covered_area(cfg, images);
    let base = cfg.base_m();
    let main_len = (cfg.images_per_strip - 1) as f64 * base;
    let main_w = (cfg.strips - 1) as f64 * cfg.strip_spacing_m();
    let chi = cfg.strip_course_deg.to_radians();
    let (dir, perp) = ([chi.sin(), chi.cos()], [chi.cos(), -chi.sin()]);
    let at = |a: f64, p: f64| [a * dir[0] + p * perp[0], a * dir[1] + p * perp[1]];
    let mut rng = Rng::stream(cfg.seed, "points");
    let mut points = Vec::new();
    let mut counts = [0; 3];
    // GCPs: corners then edge midpoints of the main block (inset by a quarter base).
    let (ha, hp) = (0.5 * main_len - 0.25 * base, 0.5 * main_w);
    let gcp_sites = [
        (-ha, -hp),
        (ha, -hp),
        (ha, hp),
        (-ha, hp),
        (0.0, -hp),
        (0.0, hp),
        (-ha, 0.0),
        (ha, 0.0),
    ];
    for k in 0..cfg.gcps {
        let (a, p) = gcp_sites[k % gcp_sites.len()];
        let j = (k / gcp_sites.len()) as f64 * 0.3 * base;
        add_point(
            cfg,
            PointKind::Gcp,
            at(a + j, p),
            &mut points,
            &mut rng,
            &mut counts,
        );
    }
    // Check points: a grid inside the block.
    let ncols = ((cfg.check_points as f64 * main_len / main_w.max(1.0))
        .sqrt()
        .ceil() as usize)
        .max(1);
    let nrows = cfg.check_points.div_ceil(ncols).max(1);
    for k in 0..cfg.check_points {
        let (i, j) = (k % ncols, k / ncols);
        let a = -0.4 * main_len + 0.8 * main_len * (i as f64 + 0.5) / ncols as f64;
        let p = -0.45 * main_w + 0.9 * main_w * (j as f64 + 0.5) / nrows as f64;
        add_point(
            cfg,
            PointKind::Check,
            at(a, p),
            &mut points,
            &mut rng,
            &mut counts,
        );
    }
    let sp = cfg.tie_spacing_m;
    let mut n_ = nmin + 0.5 * sp;
    while n_ < nmax {
        let mut e_ = emin + 0.5 * sp;
        while e_ < emax {
            let en = [
                e_ + 0.3 * sp * (rng.uniform() - 0.5),
                n_ + 0.3 * sp * (rng.uniform() - 0.5),
            ];
            add_point(cfg, PointKind::Tie, en, &mut points, &mut rng, &mut counts);
            e_ += sp;
        }
        n_ += sp;
    }
    points
}

/// The images by their centre on a horizontal grid, so that a point is projected only into
/// the images that can see it (every image whose centre is within twice the half-diagonal of
/// the ground footprint: tilts of tens of degrees and the terrain stay inside), in index
/// order — the measurements and their noise are those of trying every image.
struct ImageGrid {
    cell_m: f64,
    cells: std::collections::HashMap<(i64, i64), Vec<usize>>,
}

impl ImageGrid {
    fn new(cfg: &SimConfig, images: &[ImageTruth]) -> ImageGrid {
        let cell_m =
            (2.0 * std::f64::consts::SQRT_2 * 0.5 * cfg.format_mm * 1e-3 * cfg.scale).max(1.0);
        let mut cells: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
        for (i, im) in images.iter().enumerate() {
            let key = (
                (im.x_m[0] / cell_m).floor() as i64,
                (im.x_m[1] / cell_m).floor() as i64,
            );
            cells.entry(key).or_default().push(i);
        }
        ImageGrid { cell_m, cells }
    }

    /// The images in the 3 × 3 cells around a point, ascending.
    fn candidates(&self, p: &[f64; 3]) -> Vec<usize> {
        let (cx, cy) = (
            (p[0] / self.cell_m).floor() as i64,
            (p[1] / self.cell_m).floor() as i64,
        );
        let mut v: Vec<usize> = (-1..=1)
            .flat_map(|dx| (-1..=1).map(move |dy| (cx + dx, cy + dy)))
            .filter_map(|k| self.cells.get(&k))
            .flatten()
            .copied()
            .collect();
        v.sort_unstable();
        v
    }
}

/// Image measurements of every point inside the format (5 mm margin), with noise; the
/// points with too few rays dropped (control and check points need two, tie points three:
/// the block's fringe, which an operator would not measure); blunders added.
fn measure(
    cfg: &SimConfig,
    images: &[ImageTruth],
    points: Vec<GroundPoint>,
) -> (Vec<GroundPoint>, Vec<Measurement>) {
    let cam = camera(cfg);
    let mut rng_img = Rng::stream(cfg.seed, "image");
    let limit = 0.5 * cfg.format_mm - 5.0;
    let mut measurements = Vec::new();
    let near = ImageGrid::new(cfg, images);
    for (pi, p) in points.iter().enumerate() {
        for ii in near.candidates(&p.true_m) {
            let im = &images[ii];
            let Some((x, y)) = cam.project(&im.eo, &p.true_m) else {
                continue;
            };
            // In front of the camera: the point lies below it.
            if p.true_m[2] >= im.eo[2] || x.abs() > limit || y.abs() > limit {
                continue;
            }
            let (xd, yd) = distort(cfg, x, y);
            let (nx, ny) = if cfg.noise_free {
                (0.0, 0.0)
            } else {
                (
                    cfg.sigma_image_mm * rng_img.normal(),
                    cfg.sigma_image_mm * rng_img.normal(),
                )
            };
            measurements.push(Measurement {
                image: ii,
                point: pi,
                x_mm: xd + nx,
                y_mm: yd + ny,
                true_x_mm: xd,
                true_y_mm: yd,
                blunder: false,
            });
        }
    }
    let mut rays = vec![0usize; points.len()];
    for m in &measurements {
        rays[m.point] += 1;
    }
    let keep: Vec<bool> = rays
        .iter()
        .zip(&points)
        .map(|(&r, p)| r >= if p.kind == PointKind::Tie { 3 } else { 2 })
        .collect();
    let mut new_index = vec![usize::MAX; points.len()];
    let mut kept = Vec::new();
    for (i, p) in points.into_iter().enumerate() {
        if keep[i] {
            new_index[i] = kept.len();
            kept.push(p);
        }
    }
    measurements.retain(|m| keep[m.point]);
    for m in measurements.iter_mut() {
        m.point = new_index[m.point];
    }
    let mut rng_bl = Rng::stream(cfg.seed, "blunders");
    for _ in 0..cfg.blunders.min(measurements.len()) {
        let k = (rng_bl.uniform() * measurements.len() as f64) as usize % measurements.len();
        let sign = if rng_bl.uniform() < 0.5 { -1.0 } else { 1.0 };
        measurements[k].x_mm += sign * cfg.blunder_mm;
        measurements[k].blunder = true;
    }
    (kept, measurements)
}

/// The logged trajectory: truth + shift + the error processes + cycle slip, at the log rate.
fn logged_trajectory(
    cfg: &SimConfig,
    frame: &MappingFrame,
    flight: &Flight,
    t0: GpsTime,
    shifts: &Shifts,
    recorded: &[f64],
) -> Vec<LogSample> {
    let mut rng_nav = Rng::stream(cfg.seed, "navigation");
    let mut noise = |sigma: [f64; 3]| {
        NodeNoise::new(
            recorded.to_vec(),
            sigma,
            &mut rng_nav,
            cfg.noise_free,
            cfg.nav_error_correlation_s,
        )
    };
    let pos_noise = noise(cfg.sigma_position_m);
    let att_noise = noise(cfg.sigma_attitude_mdeg.map(|v| (v * 1e-3).to_radians()));
    let vel_noise = noise(cfg.sigma_velocity_mps);
    let slip_strip = cfg.slip_strip.unwrap_or(cfg.strips / 2);
    let slip = flight.strips.get(slip_strip).map(|st| {
        let mid = 0.5 * (st.exposure_s[0] + st.exposure_s[st.exposure_s.len() - 1]);
        (mid, st.s_end)
    });
    let dt = 1.0 / cfg.rate_hz;
    let n = (flight.duration_s() * cfg.rate_hz).floor() as usize + 1;
    let mut rng_gyro = Rng::stream(cfg.seed, "gyro");
    let mut log = Vec::with_capacity(n);
    for i in 0..n {
        let t = i as f64 * dt;
        let st = flight.state(t);
        let sh = shifts.at(t, st.s_m);
        let pn = pos_noise.at(t);
        let mut d = [sh[0] + pn[0], sh[1] + pn[1], sh[2] + pn[2]];
        if let Some((a, b)) = slip {
            if st.s_m >= a && st.s_m <= b {
                d.iter_mut().zip(&cfg.slip_m).for_each(|(x, s)| *x += s);
            }
        }
        let map = st.map_m + Vector3::new(d[0], d[1], d[2]);
        let position = frame.map_to_geodetic(&map);
        let vn = vel_noise.at(t);
        // Velocity errors given in the mapping frame's axes (E, N, U), applied in NED.
        let velocity_ned_mps = st.velocity_ned_mps + Vector3::new(vn[1], vn[0], -vn[2]);
        let an = att_noise.at(t);
        let attitude = HeadingPitchRoll::new(
            crate::frames::rotation::wrap_pi(st.attitude.heading_rad + an[0]),
            st.attitude.pitch_rad + an[1],
            st.attitude.roll_rad + an[2],
        );
        let gyro_radps = if cfg.noise_free || cfg.sigma_gyro_radps == 0.0 {
            st.gyro_radps
        } else {
            st.gyro_radps
                + Vector3::new(rng_gyro.normal(), rng_gyro.normal(), rng_gyro.normal())
                    * cfg.sigma_gyro_radps
        };
        log.push(LogSample {
            t: t0.saturating_plus_seconds(t),
            position,
            velocity_ned_mps,
            attitude,
            gyro_radps,
        });
    }
    log
}

impl Mission {
    /// Simulates a mission.
    pub fn simulate(cfg: &SimConfig) -> Result<Mission, String> {
        cfg.validate()?;
        let origin = Geodetic::from_deg(cfg.origin_lat_deg, cfg.origin_lon_deg, cfg.origin_h_m);
        let frame = MappingFrame::new(origin);
        let flight = Flight::plan(cfg, frame);
        let t0 =
            GpsTime::from_week_sow(cfg.gps_week, cfg.start_sow_s).map_err(|e| e.to_string())?;
        let shifts = Shifts::new(cfg, &flight);
        let (images, recorded) = simulate_images(cfg, &frame, &flight, t0, &shifts);
        let points = ground_points(cfg, &images);
        let (points, measurements) = measure(cfg, &images, points);
        let log = logged_trajectory(cfg, &frame, &flight, t0, &shifts, &recorded);
        let strip_shifts_m = shifts.strip_m.clone();
        Ok(Mission {
            config: cfg.clone(),
            frame,
            t0,
            flight,
            images,
            points,
            measurements,
            strip_shifts_m,
            log,
        })
    }
}

/// Radial distortion x_d = x (1 + k1 r² + k2 r⁴).
pub fn distort(cfg: &SimConfig, x: f64, y: f64) -> (f64, f64) {
    let r2 = x * x + y * y;
    let f = 1.0 + cfg.k1_per_mm2 * r2 + cfg.k2_per_mm4 * r2 * r2;
    (x * f, y * f)
}
