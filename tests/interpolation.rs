//! Interpolation, stencils, Ω_il and Ṙ against an analytic coordinated turn.

use nalgebra::{Matrix3, Vector3};
use syncal::frames::geodesy::geodetic_to_ecef;
use syncal::frames::navigation::{nav_from_body_rate, nav_rate_wrt_inertial_in_nav};
use syncal::frames::rotation::so3_log;
use syncal::frames::GpsTime;
use syncal::trajectory::analytic::CoordinatedTurn;
use syncal::trajectory::interpolate::{AttitudeMethod, Interpolator};
use syncal::trajectory::{stencil, Trajectory};

fn t_ref() -> GpsTime {
    GpsTime::from_week_sow(2200, 300_000.0).unwrap()
}

/// Max position (m), velocity (m/s), attitude (rad) and gyro (rad/s) errors at off-sample epochs.
fn errors(
    turn: &CoordinatedTurn,
    traj: &Trajectory,
    method: AttitudeMethod,
) -> (f64, f64, f64, f64) {
    let interp = Interpolator::new(traj, 10.0, method).unwrap();
    let (mut ep, mut ev, mut ea, mut ew) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut t = 0.1234;
    while t < 19.0 {
        let s = interp.at(t).unwrap();
        let truth = turn.state(t);
        ep = ep.max((s.position_ecef_m - geodetic_to_ecef(&truth.position)).norm());
        ev = ev.max((s.velocity_ned_mps - truth.velocity_ned_mps).norm());
        let r = s.nav_from_body.unwrap();
        ea = ea.max(so3_log(&(r.transpose() * truth.attitude.nav_from_body())).norm());
        ew = ew.max((s.gyro_radps.unwrap() - truth.gyro_radps).norm());
        t += 0.377;
    }
    (ep, ev, ea, ew)
}

#[test]
fn interpolation_errors_on_a_coordinated_turn_at_200_hz() {
    let turn = CoordinatedTurn::example();
    let traj = turn.sample(t_ref(), 200.0, 20.0, true, true);
    let (ep, ev, ea, ew) = errors(&turn, &traj, AttitudeMethod::GyroHermite);
    println!("200 Hz: position {ep:.3e} m, velocity {ev:.3e} m/s, attitude {ea:.3e} rad, gyro {ew:.3e} rad/s");
    assert!(ep < 1e-7, "position {ep}");
    // From the log's velocities; the position cubic's slope would have a floor of
    // nanometre round trips of geodetic storage divided by a 5 ms step (1e-6 m/s).
    assert!(ev < 1e-9, "velocity {ev}");
    assert!(ea < 1e-12, "attitude {ea}");
    assert!(ew < 1e-7, "gyro {ew}");
}

#[test]
fn interpolation_errors_on_a_coordinated_turn_at_1_hz() {
    let turn = CoordinatedTurn::example();
    let traj = turn.sample(t_ref(), 1.0, 20.0, true, true);
    let (ep, ev, ea, ew) = errors(&turn, &traj, AttitudeMethod::GyroHermite);
    let (_, _, ea_slerp, _) = errors(&turn, &traj, AttitudeMethod::Slerp);
    println!("1 Hz: position {ep:.3e} m, velocity {ev:.3e} m/s, attitude {ea:.3e} rad (slerp {ea_slerp:.3e}), gyro {ew:.3e} rad/s");
    assert!(ep < 1e-4, "position {ep}");
    // From the log's velocities (the slope of the position cubic gives 9e-5 m/s).
    assert!(ev < 2e-5, "velocity {ev}");
    assert!(ea < 5e-6, "attitude {ea}");
    assert!(
        ea_slerp > 20.0 * ea,
        "the gyro-aided Hermite must beat slerp clearly: {ea} vs {ea_slerp}"
    );
    assert!(ew < 5e-4, "gyro {ew}");
}

#[test]
fn heading_wrap_is_interpolated_through_180_degrees() {
    // Heading from 179.5° to −179.5° between two samples: the midpoint is ±180°, not 0°.
    let mut turn = CoordinatedTurn::example();
    turn.heading0_rad = 179.0f64.to_radians();
    turn.turn_rate_radps = 1.0f64.to_radians();
    let traj = turn.sample(t_ref(), 1.0, 4.0, true, true);
    let interp = Interpolator::new(&traj, 10.0, AttitudeMethod::Slerp).unwrap();
    let a = interp.at(1.0).unwrap().attitude().unwrap();
    assert!(
        (a.heading_rad.abs() - 180.0f64.to_radians()).abs() < 1e-3,
        "{}",
        a.heading_rad.to_degrees()
    );
}

#[test]
fn stencil_velocities_on_the_log_are_second_order() {
    let turn = CoordinatedTurn::example();
    let err = |rate: f64| {
        let traj = turn.sample(t_ref(), rate, 20.0, false, false);
        let v = stencil::velocities_ned_from_positions(&traj.t_s, &traj.position);
        // Interior samples (the centred stencil).
        (1..traj.len() - 1)
            .map(|i| (v[i] - turn.state(traj.t_s[i]).velocity_ned_mps).norm())
            .fold(0.0, f64::max)
    };
    let (e1, e2, e4) = (err(1.0), err(2.0), err(4.0));
    println!("stencil velocity error: 1 Hz {e1:.3e}, 2 Hz {e2:.3e}, 4 Hz {e4:.3e} m/s");
    assert!((3.6..4.4).contains(&(e1 / e2)), "ratio {}", e1 / e2);
    assert!((3.6..4.4).contains(&(e2 / e4)), "ratio {}", e2 / e4);
}

#[test]
fn stencil_gyro_rates_from_attitudes_match_the_true_rates() {
    let turn = CoordinatedTurn::example();
    let mut traj = turn.sample(t_ref(), 50.0, 10.0, true, false);
    traj.derive_missing();
    let g = traj.gyro_radps.as_ref().unwrap();
    assert_eq!(
        traj.rates_source,
        Some(syncal::trajectory::Source::StencilLog)
    );
    let e = (0..traj.len())
        .map(|i| (g[i] - turn.state(traj.t_s[i]).gyro_radps).norm())
        .fold(0.0, f64::max);
    println!("stencil gyro error at 50 Hz: {e:.3e} rad/s");
    // The pitch/roll wander's second derivative bounds it: ~aω³h² ≈ 1e-6.
    assert!(e < 1e-5, "{e}");
}

#[test]
fn omega_il_and_rdot_match_finite_differences_of_the_analytic_rotation() {
    let turn = CoordinatedTurn::example();
    for t in [0.0, 3.3, 11.7] {
        let s = turn.state(t);
        let w_il =
            nav_rate_wrt_inertial_in_nav(s.position.lat_rad, s.position.h_m, &s.velocity_ned_mps);
        let rdot = nav_from_body_rate(&s.attitude.nav_from_body(), &s.gyro_radps, &w_il);
        let h = 1e-4;
        let fd: Matrix3<f64> = (turn.state(t + h).attitude.nav_from_body()
            - turn.state(t - h).attitude.nav_from_body())
            / (2.0 * h);
        assert!((rdot - fd).norm() < 1e-8, "t={t}: {}", (rdot - fd).norm());

        // ω_il'^l': the rate of the NED frame along the path, from finite differences of
        // R_e^l'(φ(t), λ(t)) plus the Earth rate: [ω_el'^l' ×] = −Ṙ_e^l' R_l'^e.
        let ned = |t: f64| {
            let p = turn.state(t).position;
            syncal::frames::geodesy::ned_from_ecef(p.lat_rad, p.lon_rad)
        };
        let r = ned(t);
        let dr = (ned(t + h) - ned(t - h)) / (2.0 * h);
        let w_el = syncal::frames::rotation::unskew(&(-dr * r.transpose()));
        let w_ie = r * Vector3::new(0.0, 0.0, syncal::frames::geodesy::EARTH_RATE_RADPS);
        assert!(
            (w_il - (w_el + w_ie)).norm() < 1e-11,
            "t={t}: {}",
            (w_il - (w_el + w_ie)).norm()
        );
    }
}

#[test]
fn epochs_outside_or_in_gaps_are_refused() {
    let turn = CoordinatedTurn::example();
    let mut traj = turn.sample(t_ref(), 10.0, 10.0, true, true);
    // Open a 2 s gap by dropping samples 31..=49.
    traj.t_s.drain(31..50);
    traj.position.drain(31..50);
    traj.velocity_ned_mps.as_mut().unwrap().drain(31..50);
    traj.attitude.as_mut().unwrap().drain(31..50);
    traj.gyro_radps.as_mut().unwrap().drain(31..50);
    let interp = Interpolator::new(&traj, 1.0, AttitudeMethod::GyroHermite).unwrap();
    assert!(interp.at(-0.01).is_err());
    assert!(interp.at(10.01).is_err());
    assert!(interp.at(4.0).is_err(), "inside the gap");
    assert!(interp.at(2.95).is_ok());
    assert!(interp.at(10.0).is_ok(), "the last sample itself");
}

#[test]
fn jittered_time_tags_leave_velocities_from_the_logs_velocities_exact() {
    // A 200 Hz log whose time tags carry ±2 µs of logger jitter; its positions and
    // velocities are the true ones at the true epochs.
    let turn = CoordinatedTurn::example();
    let mut traj = turn.sample(t_ref(), 200.0, 20.0, true, true);
    let mut x = 12345u64;
    for t in traj.t_s.iter_mut().skip(1) {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        *t += ((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 4e-6;
    }
    let (ep, ev, _, _) = errors(&turn, &traj, AttitudeMethod::GyroHermite);
    // The same log with velocities of no stated source: the slope of the position cubic.
    traj.velocity_source = None;
    let (_, ev_slope, _, _) = errors(&turn, &traj, AttitudeMethod::GyroHermite);
    println!("±2 µs jitter at 200 Hz: position {ep:.2e} m, velocity {ev:.2e} m/s from the log's velocities, {ev_slope:.2e} m/s as the position slope");
    assert!(ep < 5e-4, "position {ep}");
    assert!(ev < 1e-4, "velocity {ev}");
    assert!(
        ev_slope > 1e-2,
        "the position slope should show the jitter: {ev_slope}"
    );
}

/// The real 10 Hz u-blox NavSatFix log (no velocities): the exposure velocity between two
/// fixes against the straight line between the fixes' own (stencil) velocities — the largest
/// excursion over s = 0.25, 0.5, 0.75 of every interval, and the speeds' range.
#[test]
fn stencil_velocities_of_a_real_10_hz_log_do_not_ripple_between_fixes() {
    use syncal::io::nav::columns::ColumnMap;
    use syncal::io::nav::csv::{read_trajectory, CsvOptions};
    // The receiver's own epochs (header stamps, UTC), not the host's jittery log_time.
    let src = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/ublox/gps_fix_head.csv"),
    )
    .unwrap();
    let mut csv = String::from("t_unix_ns,lat_deg,lon_deg,h_m\n");
    for l in src.lines().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        let ns = f[1].parse::<i64>().unwrap() * 1_000_000_000 + f[2].parse::<i64>().unwrap();
        csv += &format!("{ns},{},{},{}\n", f[6], f[7], f[8]);
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fix.csv");
    std::fs::write(&path, csv).unwrap();
    let opts = CsvOptions {
        map: ColumnMap::parse_cli("time=t_unix_ns:unix_ns,lat=lat_deg,lon=lon_deg,h=h_m").unwrap(),
        ..Default::default()
    };
    let mut t = read_trajectory(&path, &opts).unwrap();
    t.derive_missing();
    assert_eq!(
        t.velocity_source,
        Some(syncal::trajectory::Source::StencilLog)
    );
    let v = t.velocity_ned_mps.clone().unwrap();
    // (largest excursion, slowest, fastest speed) of an interpolator of `traj`.
    let ripple = |traj: &Trajectory| {
        let it = Interpolator::new(traj, 1.0, AttitudeMethod::GyroHermite).unwrap();
        let (mut worst, mut lo, mut hi) = (0.0f64, f64::INFINITY, 0.0f64);
        // Rows 2–150: before the RTK jump of 1.2 m in 0.1 s at row 159 (a real position
        // step that no interpolation can smooth).
        for k in 1..150 {
            for s in [0.25, 0.5, 0.75] {
                let ts = traj.t_s[k] + s * (traj.t_s[k + 1] - traj.t_s[k]);
                let got = it.at(ts).unwrap().velocity_ned_mps;
                worst = worst.max((got - (v[k] * (1.0 - s) + v[k + 1] * s)).norm());
                lo = lo.min(got.xy().norm());
                hi = hi.max(got.xy().norm());
            }
        }
        (worst, lo, hi)
    };
    let (worst, lo, hi) = ripple(&t);
    let mut slope = t.clone();
    slope.velocity_source = None;
    let (worst_slope, lo_s, hi_s) = ripple(&slope);
    println!("between fixes: largest excursion from the fixes' velocities {worst:.4} m/s (speeds {lo:.3}–{hi:.3} m/s); the position cubic's slope: {worst_slope:.4} m/s ({lo_s:.3}–{hi_s:.3} m/s)");
    assert!(worst < 0.25 * worst_slope, "{worst} vs {worst_slope}");
}
