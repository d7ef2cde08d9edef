//! The SBET reader against real Applanix files (`fixtures/sbet/`; their origin is in fixtures/README.md).

use std::path::{Path, PathBuf};
use syncal::frames::geodesy::{geodetic_to_ecef, ned_from_ecef};
use syncal::io::nav::sbet::{self, RECORD_BYTES};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/sbet")
        .join(name)
}

/// The decoded CSV oracle: 17 numbers per row (Python repr, so f64 parsing is exact).
fn oracle(name: &str) -> Vec<[f64; 17]> {
    let text = std::fs::read_to_string(fixture(name)).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            v.try_into().unwrap()
        })
        .collect()
}

#[test]
fn real_sbets_decode_bit_exactly_to_their_decoded_csvs() {
    for (bin, csv, n) in [
        ("leeward_sbet.out", "leeward_sbet.decoded.csv", 200),
        ("sbet-rs_2-points.sbet", "sbet-rs_2-points.decoded.csv", 2),
    ] {
        let bytes = std::fs::read(fixture(bin)).unwrap();
        let recs = sbet::decode(&bytes, &fixture(bin)).unwrap();
        let want = oracle(csv);
        assert_eq!(recs.len(), n);
        assert_eq!(want.len(), n);
        for (r, w) in recs.iter().zip(&want) {
            assert_eq!(r.fields(), *w, "{bin}");
        }
        // And encoding gives the same bytes back.
        assert_eq!(sbet::encode(&recs), bytes);
    }
}

#[test]
fn wander_angle_convention_matches_position_differences() {
    // Velocities from the reader (wander removed, NED) against central differences of
    // the ECEF positions rotated to NED: the convention of docs/FORMATS.md §1.1 fits to a few
    // cm/s; taking y as east instead would miss by ~2 × 39 m/s.
    let traj = sbet::read_trajectory(&fixture("leeward_sbet.out"), 2100).unwrap();
    let v = traj.velocity_ned_mps.as_ref().unwrap();
    let ecef: Vec<_> = traj.position.iter().map(geodetic_to_ecef).collect();
    let mut sq = 0.0;
    let mut n = 0;
    for i in 1..traj.len() - 1 {
        let d = (ecef[i + 1] - ecef[i - 1]) / (traj.t_s[i + 1] - traj.t_s[i - 1]);
        let p = traj.position[i];
        let d_ned = ned_from_ecef(p.lat_rad, p.lon_rad) * d;
        sq += (d_ned - v[i]).norm_squared();
        n += 1;
    }
    let rms = (sq / n as f64).sqrt();
    println!("leeward SBET: velocity vs position differences, rms {rms:.4} m/s");
    assert!(rms < 0.1, "rms {rms}");
    // Heading is platform heading − wander: ≈ 164° for this flight, a crab of a few degrees
    // from the course over ground (≈ 158°).
    let h = traj.attitude.as_ref().unwrap()[0].heading_rad.to_degrees();
    let course = v[0][1].atan2(v[0][0]).to_degrees();
    assert!((h - 164.0).abs() < 0.5, "heading {h}");
    assert!((h - course).abs() < 10.0, "heading {h} vs course {course}");
}

#[test]
fn times_are_gps_week_plus_seconds_of_week() {
    let traj = sbet::read_trajectory(&fixture("leeward_sbet.out"), 2100).unwrap();
    let (t0, t1) = traj.span().unwrap();
    assert_eq!(t0.week(), 2100);
    assert!((t0.seconds_of_week() - 400_825.001_312_999_2).abs() < 1e-6);
    assert!((t1.seconds_since(t0) - 0.995_218_679_3).abs() < 1e-6);
    assert!((traj.median_interval_s().unwrap() - 0.005).abs() < 1e-4);
}

#[test]
fn week_rollover_inside_a_file_advances_the_week() {
    let base = sbet::decode(
        &std::fs::read(fixture("sbet-rs_2-points.sbet")).unwrap(),
        Path::new("x"),
    )
    .unwrap();
    let mut a = base[0];
    let mut b = base[1];
    a.time_sow_s = 604_799.998;
    b.time_sow_s = 0.002;
    let traj = sbet::to_trajectory(&[a, b], 2000, Path::new("x.out")).unwrap();
    assert!((traj.t_s[1] - 0.004).abs() < 1e-9);
    assert_eq!(traj.epoch(1).week(), 2001);
}

#[test]
fn truncated_and_empty_files_are_refused_with_the_byte_offset() {
    let bytes = std::fs::read(fixture("leeward_sbet.out")).unwrap();
    let cut = &bytes[..RECORD_BYTES * 3 + 50];
    let e = sbet::decode(cut, Path::new("cut.out"))
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        format!(
            "cut.out, byte {}: truncated SBET record: 50 of 136 bytes (file size {} is not a multiple of 136)",
            RECORD_BYTES * 3,
            RECORD_BYTES * 3 + 50
        )
    );
    let e = sbet::decode(&[], Path::new("empty.out"))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("empty.out: empty SBET file"), "{e}");
}

#[test]
fn nan_in_a_record_names_its_byte_offset_and_field() {
    let mut recs = sbet::decode(
        &std::fs::read(fixture("leeward_sbet.out")).unwrap(),
        Path::new("x"),
    )
    .unwrap();
    recs[7].lat_rad = f64::NAN;
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("nan.out");
    std::fs::write(&p, sbet::encode(&recs)).unwrap();
    let traj = sbet::read_trajectory(&p, 2100).unwrap();
    let e = syncal::trajectory::validate::validate(&traj, &Default::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&format!("nan.out, byte {}", 7 * RECORD_BYTES)),
        "{e}"
    );
    assert!(e.contains("field 'latitude'"), "{e}");
}
