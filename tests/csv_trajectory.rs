//! The CSV / text trajectory reader: real logs with column maps, delimiter and header
//! variants, frames and units, and bad input.

use std::path::{Path, PathBuf};
use syncal::frames::geodesy::geodetic_to_ecef;
use syncal::frames::GpsTime;
use syncal::io::nav::columns::ColumnMap;
use syncal::io::nav::csv::{read_trajectory, CsvOptions};
use syncal::io::nav::sbet;
use syncal::trajectory::analytic::CoordinatedTurn;
use syncal::trajectory::validate::validate;
use syncal::trajectory::Trajectory;

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(rel)
}

fn opts(map: &str) -> CsvOptions {
    CsvOptions {
        map: ColumnMap::parse_cli(map).unwrap(),
        ..Default::default()
    }
}

fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> PathBuf {
    let p = dir.path().join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const LEEWARD_MAP: &str = "time=time_s_gps_sow,lat=latitude_rad,lon=longitude_rad,h=altitude_m";

fn leeward_sbet() -> Trajectory {
    sbet::read_trajectory(&fixture("sbet/leeward_sbet.out"), 2100).unwrap()
}

fn same_positions(a: &Trajectory, b: &Trajectory) {
    assert_eq!(a.len(), b.len());
    assert_eq!(a.t_ref, b.t_ref);
    for i in 0..a.len() {
        assert!((a.t_s[i] - b.t_s[i]).abs() < 1e-9, "time {i}");
        assert_eq!(a.position[i], b.position[i], "position {i}");
    }
}

#[test]
fn real_sbet_export_as_csv_reads_with_a_column_map_to_the_sbet_values() {
    let mut o = opts(LEEWARD_MAP);
    o.gps_week = Some(2100);
    let csv = read_trajectory(&fixture("sbet/leeward_sbet.decoded.csv"), &o).unwrap();
    same_positions(&csv, &leeward_sbet());
    assert!(csv.velocity_ned_mps.is_none() && csv.attitude.is_none());
    // Seconds of week without a week are refused, not guessed.
    let e = read_trajectory(
        &fixture("sbet/leeward_sbet.decoded.csv"),
        &opts(LEEWARD_MAP),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("seconds of week") && e.contains("--gps-week"),
        "{e}"
    );
}

#[test]
fn delimiter_header_and_comment_variants_read_the_same() {
    let text = std::fs::read_to_string(fixture("sbet/leeward_sbet.decoded.csv")).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let rows: Vec<&str> = lines.collect();
    let dir = tempfile::tempdir().unwrap();
    let mut variants = vec![];
    for (name, sep) in [("tab.txt", "\t"), ("semi.csv", ";"), ("ws.txt", "   ")] {
        let mut s = format!("# exported by a test\n{}\n", header.replace(',', sep));
        for (i, r) in rows.iter().enumerate() {
            if i == 50 {
                s += "# a comment in the middle\n\n";
            }
            s += &r.replace(',', sep);
            s += "\r\n";
        }
        variants.push(write(&dir, name, &s));
    }
    let mut want = opts(LEEWARD_MAP);
    want.gps_week = Some(2100);
    let reference = leeward_sbet();
    for p in &variants {
        let t = read_trajectory(p, &want).unwrap();
        same_positions(&t, &reference);
    }
    // No header: names given by the user.
    let p = write(&dir, "noheader.csv", &(rows.join("\n") + "\n"));
    let mut o = want.clone();
    o.map.names = Some(header.split(',').map(String::from).collect());
    same_positions(&read_trajectory(&p, &o).unwrap(), &reference);
    // Line numbers survive the comment lines: corrupt the 120th data row of the tab file.
    let t = std::fs::read_to_string(&variants[0]).unwrap();
    let mut ls: Vec<String> = t.lines().map(String::from).collect();
    // line 1 comment, 2 header, 3.. rows, plus 2 lines inserted before row 50.
    let line_no = 2 + 120 + 2;
    ls[line_no - 1] = ls[line_no - 1].replacen("0.659", "zero.659", 1);
    let bad = write(&dir, "bad.txt", &ls.join("\n"));
    let e = read_trajectory(&bad, &want).unwrap_err().to_string();
    assert!(
        e.contains(&format!("bad.txt, line {line_no}: field 'latitude_rad'")),
        "{e}"
    );
}

#[test]
fn real_ublox_log_with_unix_nanosecond_times_goes_to_gps_time() {
    // u-blox log (2021-03-22): log_time 1616425418.473036858 Unix → GPS week 2150,
    // SOW 140636.473036858 (18 leap seconds); NAV-PVT iTOW of the same fix is 140636.800.
    let o = opts("time=log_time_ns:unix_ns,lat=latitude_deg,lon=longitude_deg,h=altitude_m");
    let t = read_trajectory(&fixture("ublox/gps_fix_head.csv"), &o).unwrap();
    assert_eq!(t.len(), 200);
    assert_eq!(t.t_ref.week(), 2150);
    assert!((t.t_ref.seconds_of_week() - 140_636.473_036_858).abs() < 1e-9);
    assert!((t.position[0].lat_rad.to_degrees() - 54.370_924_8).abs() < 1e-12);
    assert!(t.notes.iter().any(|n| n.contains("leap-second")));
    validate(&t, &Default::default()).unwrap();
}

#[test]
fn toml_map_file_with_units_in_the_map() {
    let dir = tempfile::tempdir().unwrap();
    let map = write(
        &dir,
        "map.toml",
        r##"
comment = "#"
[columns]
time = { column = "log_time_ns", unit = "unix_ns" }
lat = "latitude_deg"
lon = "longitude_deg:deg"
h = { column = "altitude_m" }
"##,
    );
    let o = CsvOptions {
        map: ColumnMap::from_toml_file(&map).unwrap(),
        ..Default::default()
    };
    let t = read_trajectory(&fixture("ublox/gps_fix_head.csv"), &o).unwrap();
    assert_eq!(t.len(), 200);
    let bad = write(&dir, "bad.toml", "[columns]\nlat = 5\n");
    let e = ColumnMap::from_toml_file(&bad).unwrap_err().to_string();
    assert!(e.contains("bad.toml"), "{e}");
}

/// Writes an analytic trajectory as CSV in ECEF (position + velocity) and in mapping-frame
/// ENU (position + ENU velocity, attitude in degrees, rates in deg/s), and reads both back.
#[test]
fn ecef_and_mapping_frame_positions_and_velocities_convert_to_the_truth() {
    let turn = CoordinatedTurn::example();
    let t_ref = GpsTime::from_week_sow(2200, 1000.0).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut ecef =
        String::from("t_gps_s,ecef_x_m,ecef_y_m,ecef_z_m,vx_ecef_mps,vy_ecef_mps,vz_ecef_mps\n");
    let mut enu =
        String::from("t_gps_s,e_m,n_m,u_m,ve_mps,vn_mps,vu_mps,heading_deg,pitch_deg,roll_deg,wx_degps,wy_degps,wz_degps\n");
    let frame = turn.frame;
    for i in 0..50 {
        let t = i as f64 * 0.1;
        let s = turn.state(t);
        let x = geodetic_to_ecef(&s.position);
        let v = frame.map_from_ecef().transpose() * s.velocity_map_mps;
        let tg = t_ref.plus_seconds(t).unwrap().to_gps_seconds_string();
        ecef += &format!(
            "{tg},{:.6},{:.6},{:.6},{:.9},{:.9},{:.9}\n",
            x[0], x[1], x[2], v[0], v[1], v[2]
        );
        // Local ENU velocity at the vehicle = NED swapped.
        let vn = s.velocity_ned_mps;
        let a = s.attitude;
        let w = s.gyro_radps;
        enu += &format!(
            "{tg},{:.6},{:.6},{:.6},{:.9},{:.9},{:.9},{:.12},{:.12},{:.12},{:.12},{:.12},{:.12}\n",
            s.map_m[0],
            s.map_m[1],
            s.map_m[2],
            vn[1],
            vn[0],
            -vn[2],
            a.heading_rad.to_degrees(),
            a.pitch_rad.to_degrees(),
            a.roll_rad.to_degrees(),
            w[0].to_degrees(),
            w[1].to_degrees(),
            w[2].to_degrees()
        );
    }
    let pe = write(&dir, "ecef.csv", &ecef);
    let pm = write(&dir, "enu.csv", &enu);
    let te = read_trajectory(&pe, &CsvOptions::default()).unwrap();
    // ENU needs the origin; without it a clear error.
    let e = read_trajectory(&pm, &CsvOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("--origin"), "{e}");
    let tm = read_trajectory(
        &pm,
        &CsvOptions {
            origin: Some(frame.origin),
            ..Default::default()
        },
    )
    .unwrap();
    for i in 0..50 {
        let s = turn.state(i as f64 * 0.1);
        for t in [&te, &tm] {
            let d = geodetic_to_ecef(&t.position[i]) - geodetic_to_ecef(&s.position);
            assert!(d.norm() < 2e-6, "position {i}: {}", d.norm());
            let dv = t.velocity_ned_mps.as_ref().unwrap()[i] - s.velocity_ned_mps;
            assert!(dv.norm() < 1e-8, "velocity {i}: {}", dv.norm());
        }
        let a = tm.attitude.as_ref().unwrap()[i];
        assert!((a.heading_rad - s.attitude.heading_rad).abs() < 1e-12);
        assert!((tm.gyro_radps.as_ref().unwrap()[i] - s.gyro_radps).norm() < 1e-12);
    }
}

fn err_of(text: &str, map: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let p = write(&dir, "log.csv", text);
    let o = opts(map);
    match read_trajectory(&p, &o) {
        Err(e) => e.to_string(),
        Ok(t) => validate(&t, &Default::default()).unwrap_err().to_string(),
    }
}

const MAP: &str = "time=t:gps_s,lat=lat_deg,lon=lon_deg,h=h_m";
const GOOD: &str = "t,lat_deg,lon_deg,h_m\n1300000000.0,45.0,9.0,1200\n1300000000.1,45.00001,9.0,1200\n1300000000.2,45.00002,9.0,1200\n";

#[test]
fn bad_csv_input_gives_one_clear_error_naming_file_line_and_field() {
    assert!(read_ok(GOOD), "the unmodified log reads");
    let cases = [
        // (text, expected fragments)
        (
            GOOD.replace("lon_deg", "lng"),
            vec!["log.csv, line 1", "'lon_deg'", "not in the file"],
        ),
        (
            GOOD.replace("45.00001", "4S.00001"),
            vec!["log.csv, line 3", "field 'lat_deg'", "'4S.00001'"],
        ),
        (
            GOOD.replace("45.00001", "NaN"),
            vec!["log.csv, line 3", "field 'latitude'", "not finite"],
        ),
        (
            GOOD.replace("1300000000.2", "1300000000.05"),
            vec!["log.csv, line 4", "field 'time'", "backwards"],
        ),
        (
            GOOD.replace("1300000000.2", "1300000000.1"),
            vec!["log.csv, line 4", "field 'time'", "duplicate"],
        ),
        (
            GOOD.replace(",1200\n1300000000.1", ",\n1300000000.1"),
            vec!["log.csv, line 2", "field 'h_m'"],
        ),
        (
            GOOD.replace("45.00002,9.0,1200", "45.00002,9.0"),
            vec!["log.csv, line 4", "field 'h_m'", "missing"],
        ),
        (
            GOOD.replace("45.00002", "95.0"),
            vec!["log.csv, line 4", "latitude", "outside"],
        ),
        (
            GOOD.replace("45.00002", "46.0"),
            vec!["log.csv, line 4", "position jumps"],
        ),
        (String::new(), vec!["log.csv: empty file"]),
        (
            "t,lat_deg,lon_deg,h_m\n".to_string(),
            vec!["log.csv: no data records"],
        ),
    ];
    for (text, want) in cases {
        let e = err_of(&text, MAP);
        for w in &want {
            assert!(e.contains(w), "expected '{w}' in: {e}");
        }
    }
    // A column whose unit is unknown is refused, never guessed.
    let e = err_of(
        &GOOD.replace("h_m", "height"),
        "time=t:gps_s,lat=lat_deg,lon=lon_deg,h=height",
    );
    assert!(e.contains("unit of column 'height'"), "{e}");
}

fn read_ok(text: &str) -> bool {
    let dir = tempfile::tempdir().unwrap();
    let p = write(&dir, "log.csv", text);
    read_trajectory(&p, &opts(MAP)).is_ok()
}

#[test]
fn the_example_map_file_reads_its_log() {
    let o = CsvOptions {
        map: ColumnMap::from_toml_file(&fixture("columns-example.toml")).unwrap(),
        ..Default::default()
    };
    let t = read_trajectory(&fixture("ublox/gps_fix_head.csv"), &o).unwrap();
    assert_eq!(t.len(), 200);
    assert_eq!(t.t_ref.week(), 2150);
}

#[test]
fn contiguous_crlf_file_with_trailing_blank_lines_reads_fully() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(&dir, "crlf.csv", &(GOOD.replace('\n', "\r\n") + "\r\n\r\n"));
    let t = read_trajectory(&p, &opts(MAP)).unwrap();
    assert_eq!(t.len(), 3);
    assert!((t.t_s[2] - 0.2).abs() < 1e-12);
    assert!((t.position[2].h_m - 1200.0).abs() < 1e-12);
}

/// The analytic turn as a CSV with attitude as quaternions, in the given frames and
/// column order (ROS's x, y, z, w or w first), plus a wander-azimuth variant.
fn quaternion_log(frd_ned: bool, w_first: bool) -> String {
    use nalgebra::{Matrix3, Rotation3, UnitQuaternion};
    let turn = CoordinatedTurn::example();
    let t_ref = GpsTime::from_week_sow(2200, 1000.0).unwrap();
    let mut s = String::from(if w_first {
        "t_gps_s,lat_deg,lon_deg,h_m,qw,qx,qy,qz\n"
    } else {
        "t_gps_s,lat_deg,lon_deg,h_m,qx,qy,qz,qw\n"
    });
    // S: ENU ↔ NED, D: FLU ↔ FRD (docs/CONVENTIONS.md).
    let sw = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
    let d = Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, -1.0, -1.0));
    for i in 0..30 {
        let t = i as f64 * 0.1;
        let st = turn.state(t);
        let r = st.attitude.nav_from_body();
        let m = if frd_ned { r } else { sw * r * d };
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
        let p = st.position;
        let (w, x, y, z) = (q.w, q.i, q.j, q.k);
        let qs = if w_first {
            format!("{w:.15},{x:.15},{y:.15},{z:.15}")
        } else {
            format!("{x:.15},{y:.15},{z:.15},{w:.15}")
        };
        s += &format!(
            "{},{:.13},{:.13},{:.9},{qs}\n",
            t_ref.plus_seconds(t).unwrap().to_gps_seconds_string(),
            p.lat_rad.to_degrees(),
            p.lon_rad.to_degrees(),
            p.h_m
        );
    }
    s
}

fn max_attitude_error(t: &Trajectory) -> f64 {
    let turn = CoordinatedTurn::example();
    let a = t.attitude.as_ref().expect("attitude from the quaternions");
    (0..t.len())
        .map(|i| {
            let r = a[i].nav_from_body();
            let truth = turn.state(t.t_s[i]).attitude.nav_from_body();
            syncal::frames::rotation::so3_log(&(r.transpose() * truth)).norm()
        })
        .fold(0.0, f64::max)
}

#[test]
fn quaternion_attitudes_in_ros_or_ned_frames_and_either_order_give_the_true_attitude() {
    let dir = tempfile::tempdir().unwrap();
    // ROS (FLU in ENU), x y z w: no map needed.
    let p = write(&dir, "ros.csv", &quaternion_log(false, false));
    let t = read_trajectory(&p, &CsvOptions::default()).unwrap();
    let e = max_attitude_error(&t);
    assert!(e < 1e-12, "{e}");
    assert!(
        t.notes.iter().any(|n| n.contains("flu-enu")),
        "{:?}",
        t.notes
    );
    // FRD in NED, w first, named in the map.
    let p = write(&dir, "ned.csv", &quaternion_log(true, true));
    let map = ColumnMap {
        quaternion_frame: syncal::io::nav::columns::QuaternionFrame::parse("frd-ned"),
        ..Default::default()
    };
    let o = CsvOptions {
        map,
        ..Default::default()
    };
    let e = max_attitude_error(&read_trajectory(&p, &o).unwrap());
    assert!(e < 1e-12, "{e}");
    // The same file read as ROS is not the truth: the frames matter.
    let e = max_attitude_error(&read_trajectory(&p, &CsvOptions::default()).unwrap());
    assert!(e > 0.1, "{e}");
    // A quaternion that is not a unit one: the line and the field.
    let bad = quaternion_log(false, false).replacen(
        &quaternion_log(false, false)
            .lines()
            .nth(3)
            .unwrap()
            .to_string(),
        "1300000000.3,45,9,1200,0.5,0.5,0.5,0.2",
        1,
    );
    let p = write(&dir, "bad.csv", &bad);
    let e = read_trajectory(&p, &CsvOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("line 4: field 'quaternion'") && e.contains("norm"),
        "{e}"
    );
    // Quaternions scaled by 1.004 (within the one tolerance of 1 %) are normalised, give
    // the true attitude and a warning with the largest deviation; by 1.02 they are refused.
    let scaled = |k: f64| {
        let text = quaternion_log(false, false);
        let mut out = String::new();
        for (i, l) in text.lines().enumerate() {
            if i == 0 {
                out += l;
            } else {
                let f: Vec<&str> = l.split(',').collect();
                let q: Vec<String> = f[4..]
                    .iter()
                    .map(|v| format!("{:.15}", v.parse::<f64>().unwrap() * k))
                    .collect();
                out += &format!("{},{}", f[..4].join(","), q.join(","));
            }
            out += "\n";
        }
        out
    };
    let t = read_trajectory(
        &write(&dir, "scaled.csv", &scaled(1.004)),
        &CsvOptions::default(),
    )
    .unwrap();
    assert!(max_attitude_error(&t) < 1e-12);
    assert!(
        t.notes
            .iter()
            .any(|n| n.contains("warning: 30 quaternions normalised") && n.contains("4.00e-3")),
        "{:?}",
        t.notes
    );
    let e = read_trajectory(
        &write(&dir, "scaled2.csv", &scaled(1.02)),
        &CsvOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("line 2: field 'quaternion'") && e.contains("norm 1.02"),
        "{e}"
    );
    // Incomplete quaternion and both attitudes are refused by name.
    let half = "t_gps_s,lat_deg,lon_deg,h_m,qw,qx\n1300000000,45,9,1200,1,0\n";
    let e = read_trajectory(&write(&dir, "half.csv", half), &CsvOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("quaternion attitude is incomplete") && e.contains("qy"),
        "{e}"
    );
    let both = "t_gps_s,lat_deg,lon_deg,h_m,heading_deg,pitch_deg,roll_deg,qw,qx,qy,qz\n1300000000,45,9,1200,0,0,0,1,0,0,0\n";
    let e = read_trajectory(&write(&dir, "both.csv", both), &CsvOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("map one attitude"), "{e}");
}

#[test]
fn a_wander_angle_column_turns_the_platform_heading_into_the_true_heading() {
    // The real SBET decoded to CSV: its heading column is the platform heading.
    let map = "time=time_s_gps_sow,lat=latitude_rad,lon=longitude_rad,h=altitude_m,heading=platform_heading_rad,pitch=pitch_rad,roll=roll_rad";
    let mut o = opts(map);
    o.gps_week = Some(2100);
    let path = fixture("sbet/leeward_sbet.decoded.csv");
    let plain = read_trajectory(&path, &o).unwrap();
    let mut o = opts(&format!("{map},wander=wander_angle_rad"));
    o.gps_week = Some(2100);
    let with_wander = read_trajectory(&path, &o).unwrap();
    let sbet = leeward_sbet();
    let h = |t: &Trajectory| t.attitude.as_ref().unwrap()[0].heading_rad.to_degrees();
    let truth = h(&sbet);
    println!(
        "heading: platform {:.3}°, with wander {:.3}°, SBET reader {truth:.3}°",
        h(&plain),
        h(&with_wander)
    );
    assert!(
        (h(&with_wander) - truth).abs() < 1e-9,
        "{} vs {truth}",
        h(&with_wander)
    );
    assert!((h(&plain) - truth).abs() > 0.5);
}

#[test]
fn tum_files_with_or_without_a_commented_header_and_euroc_headers_read() {
    use syncal::frames::{Geodetic, MappingFrame};
    let origin = Geodetic::from_deg(48.0, 11.0, 500.0);
    let o = CsvOptions {
        origin: Some(origin),
        ..Default::default()
    };
    // Real TUM RGB-D ground truth: `# timestamp tx ty tz qx qy qz qw`, Unix seconds.
    let path = fixture("tum/freiburg1_xyz-groundtruth-head.txt");
    let t = read_trajectory(&path, &o).unwrap();
    assert_eq!(t.len(), 200);
    let first = std::fs::read_to_string(&path).unwrap();
    let row: Vec<f64> = first
        .lines()
        .nth(3)
        .unwrap()
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect();
    let expect = GpsTime::parse_unix_seconds("1305031098.6659").unwrap();
    assert_eq!(t.t_ref, expect);
    let frame = MappingFrame::new(origin);
    let enu =
        frame.map_from_ecef() * (geodetic_to_ecef(&t.position[0]) - geodetic_to_ecef(&origin));
    for k in 0..3 {
        assert!((enu[k] - row[1 + k]).abs() < 1e-6, "{enu:?} vs {row:?}");
    }
    assert!(t.attitude.is_some() && t.notes.iter().any(|n| n.contains("TUM")));
    assert_eq!(
        t.location(0).to_string(),
        format!("{}, line 4", path.display())
    );
    // Real TUM without a header (evo's georeferenced example, %.18e numbers).
    let t = read_trajectory(&fixture("tum/georeferenced-head.tum"), &o).unwrap();
    assert_eq!(t.len(), 50);
    assert!(t.attitude.is_some());
    // EuRoC/ASL ground truth: a commented header with bracketed units, w-first quaternions.
    let dir = tempfile::tempdir().unwrap();
    let euroc = "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z [],v_RS_R_x [m s^-1],v_RS_R_y [m s^-1],v_RS_R_z [m s^-1]\n\
1403636579758555392,4.688319,-1.786938,0.783338,0.534108,-0.153029,-0.827383,-0.082152,-0.027876,0.033207,0.800006\n\
1403636579763555584,4.688177,-1.786770,0.787350,0.534640,-0.152990,-0.826976,-0.082863,-0.029272,0.033992,0.804259\n\
1403636579768555520,4.688028,-1.786598,0.791382,0.535178,-0.152945,-0.826562,-0.083605,-0.030043,0.034588,0.808463\n";
    let p = write(&dir, "data.csv", euroc);
    let t = read_trajectory(&p, &o).unwrap();
    assert_eq!(t.len(), 3);
    assert_eq!(t.t_ref, GpsTime::from_unix_ns(1403636579758555392).unwrap());
    let v = t.velocity_ned_mps.as_ref().unwrap()[0];
    // v_R (taken as ENU) = (−0.027876, 0.033207, 0.800006) → NED (0.033207, −0.027876, −0.800006).
    assert!(
        (v - nalgebra::Vector3::new(0.033207, -0.027876, -0.800006)).norm() < 1e-9,
        "{v}"
    );
    assert!(t.attitude.is_some());
    assert_eq!(
        t.location(0).to_string(),
        format!("{}, line 2", p.display())
    );
    // Numbers in the first line and no way to name them: one clear error.
    let e = read_trajectory(&write(&dir, "n.csv", "1,2,3\n4,5,6\n"), &o)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no header") && e.contains("--names"), "{e}");
}

#[test]
fn seconds_of_week_across_the_week_boundary_advance_the_week_as_an_sbet_does() {
    // A 1 Hz log in seconds of week from SOW 604 797 of week 2150 to SOW 2 of week 2151,
    // read with --gps-week 2150: the week rolls over where the time drops by more than
    // half a week (not "time going backwards"), the same rule as the SBET reader's.
    let dir = tempfile::tempdir().unwrap();
    let mut text = String::from("gps_sow_s,lat_deg,lon_deg,h_m\n");
    for sow in [604_797.0, 604_798.0, 604_799.0, 0.0, 1.0, 2.0] {
        text += &format!("{sow},45.0,9.0,100.0\n");
    }
    let p = write(&dir, "sow.csv", &text);
    let o = CsvOptions {
        gps_week: Some(2150),
        ..Default::default()
    };
    let t = read_trajectory(&p, &o).unwrap();
    assert_eq!(t.len(), 6);
    for k in 0..6 {
        assert_eq!(t.t_s[k], k as f64, "{k}");
    }
    assert_eq!(t.epoch(2).week(), 2150);
    assert_eq!(t.epoch(3), GpsTime::from_week_sow(2151, 0.0).unwrap());
    assert!(
        t.notes
            .iter()
            .any(|n| n.contains("GPS week rollover to week 2151 at line 5")),
        "{:?}",
        t.notes
    );
    validate(&t, &Default::default()).unwrap();
    // A drop of less than half a week is not a rollover: the validation refuses it.
    let back = "gps_sow_s,lat_deg,lon_deg,h_m\n1000,45,9,100\n999,45,9,100\n";
    let t = read_trajectory(&write(&dir, "back.csv", back), &o).unwrap();
    assert!(validate(&t, &Default::default()).is_err());
}
