//! The CSV / text trajectory reader: real logs with column maps, delimiter and header
//! variants, frames and units, and bad input.

use std::path::{Path, PathBuf};
use syncal::frames::geodesy::geodetic_to_ecef;
use syncal::frames::GpsTime;
use syncal::io::columns::ColumnMap;
use syncal::io::csv_trajectory::{read_trajectory, CsvOptions};
use syncal::io::sbet;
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
        let tg = t_ref.plus_seconds(t).to_gps_seconds_string();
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
