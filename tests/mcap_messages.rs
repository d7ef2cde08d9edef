//! Schema-driven decoding of real MCAP files against independent decodes of the same
//! messages (`fixtures/mcap/*/README.md`): rosbags' decode of the rosbag2 test bags (every
//! CDR primitive and array kind), the rosbags-decoded CSV oracles of the husky and u-blox
//! logs (CDR zstd and lz4; Foxglove JSON and protobuf of the same content), and the NovAtel
//! driver's own captures.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use syncal::frames::GpsTime;
use syncal::io::nav::mcap::container::{read_file, Channel, Message, Schema, Visitor};
use syncal::io::nav::mcap::decode::{family_of, Decoder};
use syncal::io::nav::mcap::ros2msg::parse_schema;
use syncal::io::nav::mcap::{list_topics, read_trajectory, McapOptions, Stamp};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/mcap")
}

/// One decoded message: log time, numeric values, strings.
type Row = (u64, Vec<f64>, Vec<String>);

/// Decodes `paths` (and string paths) of every message of one topic.
struct Grab {
    topic: String,
    paths: Vec<String>,
    strings: Vec<String>,
    decoder: Option<Decoder>,
    rows: Vec<Row>,
}

impl Visitor for Grab {
    fn channel(&mut self, c: &Channel, s: Option<&Schema>) -> syncal::error::Result<bool> {
        if c.topic != self.topic {
            return Ok(false);
        }
        let s = s.expect("schema");
        let fam = family_of(s, &c.message_encoding).expect("known encoding");
        let p: Vec<&str> = self.paths.iter().map(|x| x.as_str()).collect();
        let st: Vec<&str> = self.strings.iter().map(|x| x.as_str()).collect();
        self.decoder = Some(Decoder::compile(s, fam, &p, &st).unwrap_or_else(|e| panic!("{e}")));
        Ok(true)
    }
    fn message(&mut self, m: &Message) -> syncal::error::Result<()> {
        let d = self.decoder.as_ref().unwrap();
        let mut out = vec![f64::NAN; self.paths.len()];
        let mut strs = Vec::new();
        d.decode(m.data, &mut out, Some(&mut strs)).unwrap();
        self.rows.push((m.log_time_ns, out, strs));
        Ok(())
    }
}

fn grab(file: &Path, topic: &str, paths: &[&str], strings: &[&str]) -> Vec<Row> {
    let mut g = Grab {
        topic: topic.into(),
        paths: paths.iter().map(|s| s.to_string()).collect(),
        strings: strings.iter().map(|s| s.to_string()).collect(),
        decoder: None,
        rows: Vec::new(),
    };
    read_file(file, true, &mut g).unwrap();
    g.rows
}

/// A CSV oracle: header → column index, rows keyed by log_time_ns.
fn oracle(file: &Path) -> (HashMap<String, usize>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(file).unwrap();
    let mut lines = text.lines();
    let head: HashMap<String, usize> = lines
        .next()
        .unwrap()
        .split(',')
        .enumerate()
        .map(|(i, s)| (s.to_string(), i))
        .collect();
    (
        head,
        lines
            .map(|l| l.split(',').map(|s| s.to_string()).collect())
            .collect(),
    )
}

/// Checks decoded columns equal the oracle columns exactly, matching rows by log time.
fn assert_matches_oracle(rows: &[Row], oracle_file: &Path, columns: &[&str], min_rows: usize) {
    let (head, orows) = oracle(oracle_file);
    // Several messages can share a log time: one of them must match the oracle row.
    let mut by_time: HashMap<u64, Vec<&Row>> = HashMap::new();
    for r in rows {
        by_time.entry(r.0).or_default().push(r);
    }
    let mut n = 0;
    for o in &orows {
        let t: u64 = o[head["log_time_ns"]].parse().unwrap();
        let cands = by_time
            .get(&t)
            .unwrap_or_else(|| panic!("{}: no message at {t}", oracle_file.display()));
        let want: Vec<f64> = columns
            .iter()
            .map(|c| o[head[*c]].parse().unwrap())
            .collect();
        let hit = cands.iter().any(|r| r.1 == want);
        assert!(
            hit,
            "{} at {t}: oracle {want:?}, decoded {:?}",
            oracle_file.display(),
            cands.iter().map(|r| &r.1).collect::<Vec<_>>()
        );
        n += 1;
    }
    assert!(n >= min_rows, "{n} rows compared");
}

#[test]
fn husky_cdr_navsatfix_imu_odometry_equal_the_oracle_in_every_compression() {
    let h = fixtures().join("husky");
    for file in ["husky_cdr_zstd.mcap", "husky_cdr_lz4.mcap"] {
        let f = h.join(file);
        let fix = grab(
            &f,
            "/fix",
            &[
                "header.stamp.sec",
                "header.stamp.nanosec",
                "status.status",
                "status.service",
                "latitude",
                "longitude",
                "altitude",
                "position_covariance[0]",
                "position_covariance[8]",
                "position_covariance_type",
            ],
            &["header.frame_id"],
        );
        assert_eq!(fix.len(), 989);
        assert!(fix.iter().all(|r| r.2[0] == "/gps"));
        assert_matches_oracle(
            &fix,
            &h.join("fix.csv"),
            &[
                "stamp_sec",
                "stamp_nanosec",
                "status",
                "service",
                "latitude_deg",
                "longitude_deg",
                "altitude_m",
                "cov0",
                "cov8",
                "cov_type",
            ],
            989,
        );
        let imu = grab(
            &f,
            "/imu/data",
            &[
                "header.stamp.sec",
                "header.stamp.nanosec",
                "orientation.x",
                "orientation.y",
                "orientation.z",
                "orientation.w",
                "angular_velocity.x",
                "angular_velocity.y",
                "angular_velocity.z",
                "linear_acceleration.x",
                "linear_acceleration.y",
                "linear_acceleration.z",
            ],
            &["header.frame_id"],
        );
        assert_eq!(imu.len(), 11865);
        assert_matches_oracle(
            &imu,
            &h.join("imu_data_every10.csv"),
            &[
                "stamp_sec",
                "stamp_nanosec",
                "qx",
                "qy",
                "qz",
                "qw",
                "wx",
                "wy",
                "wz",
                "ax",
                "ay",
                "az",
            ],
            1100,
        );
        let odom = grab(
            &f,
            "/husky_velocity_controller/odom",
            &[
                "header.stamp.sec",
                "header.stamp.nanosec",
                "pose.pose.position.x",
                "pose.pose.position.y",
                "pose.pose.position.z",
                "pose.pose.orientation.x",
                "pose.pose.orientation.y",
                "pose.pose.orientation.z",
                "pose.pose.orientation.w",
                "twist.twist.linear.x",
                "twist.twist.linear.y",
                "twist.twist.linear.z",
                "twist.twist.angular.x",
                "twist.twist.angular.y",
                "twist.twist.angular.z",
                "pose.covariance[0]",
                "pose.covariance[35]",
                "twist.covariance[0]",
                "twist.covariance[35]",
            ],
            &["header.frame_id", "child_frame_id"],
        );
        assert_eq!(odom[0].2, ["odom", "base_link"]);
        assert_matches_oracle(
            &odom,
            &h.join("odom_every10.csv"),
            &[
                "stamp_sec",
                "stamp_nanosec",
                "px",
                "py",
                "pz",
                "qx",
                "qy",
                "qz",
                "qw",
                "vx",
                "vy",
                "vz",
                "wx",
                "wy",
                "wz",
                "pose_cov_diag0",
                "pose_cov_diag5",
                "twist_cov_diag0",
                "twist_cov_diag5",
            ],
            390,
        );
    }
}

#[test]
fn foxglove_json_and_protobuf_equal_the_same_oracle() {
    let h = fixtures().join("husky");
    for (file, sec, nsec) in [
        (
            "husky_foxglove_json.mcap",
            "timestamp.sec",
            "timestamp.nsec",
        ),
        (
            "husky_foxglove_protobuf.mcap",
            "timestamp.seconds",
            "timestamp.nanos",
        ),
    ] {
        let f = h.join(file);
        let fix = grab(
            &f,
            "/fix",
            &[
                sec,
                nsec,
                "latitude",
                "longitude",
                "altitude",
                "position_covariance[0]",
                "position_covariance[8]",
            ],
            &[],
        );
        assert_eq!(fix.len(), 989, "{file}");
        assert_matches_oracle(
            &fix,
            &h.join("fix.csv"),
            &[
                "stamp_sec",
                "stamp_nanosec",
                "latitude_deg",
                "longitude_deg",
                "altitude_m",
                "cov0",
                "cov8",
            ],
            989,
        );
        let pose = grab(
            &f,
            "/husky_velocity_controller/odom_pose",
            &[
                sec,
                nsec,
                "pose.position.x",
                "pose.position.y",
                "pose.orientation.z",
                "pose.orientation.w",
            ],
            &[],
        );
        assert_eq!(pose.len(), 3952, "{file}");
        assert_matches_oracle(
            &pose,
            &h.join("odom_every10.csv"),
            &["stamp_sec", "stamp_nanosec", "px", "py", "qz", "qw"],
            390,
        );
    }
}

#[test]
fn ublox_fix_velocity_heading_equal_the_oracle_and_the_clocks_are_told_apart() {
    let u = fixtures().join("ublox");
    let f = u.join("ublox_cdr_zstd.mcap");
    let fix = grab(
        &f,
        "/gps/fix",
        &[
            "header.stamp.sec",
            "header.stamp.nanosec",
            "latitude",
            "longitude",
            "altitude",
            "status.status",
        ],
        &[],
    );
    assert_matches_oracle(
        &fix,
        &u.join("gps_fix_every5.csv"),
        &[
            "stamp_sec",
            "stamp_nanosec",
            "latitude_deg",
            "longitude_deg",
            "altitude_m",
            "status",
        ],
        670,
    );
    let vel = grab(
        &f,
        "/gps/fix_velocity",
        &[
            "twist.twist.linear.x",
            "twist.twist.linear.y",
            "twist.twist.linear.z",
            "twist.covariance[0]",
            "twist.covariance[14]",
        ],
        &[],
    );
    assert_matches_oracle(
        &vel,
        &u.join("gps_fix_velocity_every5.csv"),
        &["vx", "vy", "vz", "cov0", "cov14"],
        670,
    );
    let head = grab(
        &f,
        "/gps/navheading",
        &[
            "orientation.x",
            "orientation.y",
            "orientation.z",
            "orientation.w",
            "angular_velocity.x",
        ],
        &[],
    );
    assert_matches_oracle(
        &head,
        &u.join("gps_navheading_every5.csv"),
        &["qx", "qy", "qz", "qw", "wx"],
        670,
    );

    // Header stamps are UTC; + 18 leap seconds they are the receiver's GPS time of week
    // (NAV-PVT iTOW, whole ms). The recorder's log_time runs ≈ 0.33 s behind.
    let opts = McapOptions {
        position_topic: Some("/gps/fix".into()),
        attitude_topic: Some("/gps/navheading".into()),
        velocity_topic: Some("/gps/fix_velocity".into()),
        ..Default::default()
    };
    let (traj, _) = read_trajectory(&f, &opts).unwrap();
    assert!(
        traj.notes.iter().any(|n| n.contains("UTC → GPS +18 s")),
        "{:?}",
        traj.notes
    );
    let (hc, pvt) = oracle(&u.join("gps_navpvt_every5.csv"));
    let stamps: std::collections::HashSet<GpsTime> = fix
        .iter()
        .map(|r| GpsTime::from_unix_ns(r.1[0] as i64 * 1_000_000_000 + r.1[1] as i64).unwrap())
        .collect();
    // Every trajectory epoch is a fix stamp; almost every fix made it (epochs that the
    // heading topic does not bracket are dropped and counted in the notes).
    assert!((0..traj.len()).all(|k| stamps.contains(&traj.epoch(k))));
    assert!(
        traj.len() as f64 > 0.95 * stamps.len() as f64,
        "{} of {}",
        traj.len(),
        stamps.len()
    );
    let mut compared = 0;
    for r in &pvt {
        let n = |c: &str| -> i64 { r[hc[c]].parse().unwrap() };
        // The receiver's UTC solution time (date, time, nano) is what the driver stamps.
        let utc =
            chrono::NaiveDate::from_ymd_opt(n("year") as i32, n("month") as u32, n("day") as u32)
                .unwrap()
                .and_hms_opt(n("hour") as u32, n("min") as u32, n("sec") as u32)
                .unwrap()
                .and_utc();
        let unix_ns = utc.timestamp() * 1_000_000_000 + n("nano");
        let t = GpsTime::from_unix_ns(unix_ns).unwrap();
        assert!(
            stamps.contains(&t),
            "no fix is stamped with the NAV-PVT UTC time {utc} + {} ns",
            n("nano")
        );
        let d = t.seconds_of_week() - n("iTOW") as f64 / 1000.0;
        assert!(d.abs() < 1e-3, "stamp + leap seconds is {d} s from iTOW");
        compared += 1;
    }
    assert!(compared > 600, "{compared}");
    let log = McapOptions {
        stamp: Stamp::Log,
        ..opts.clone()
    };
    let (tl, _) = read_trajectory(&f, &log).unwrap();
    let logs: std::collections::HashSet<GpsTime> = fix
        .iter()
        .map(|r| GpsTime::from_unix_ns(r.0 as i64).unwrap())
        .collect();
    assert!(
        (0..tl.len()).all(|k| logs.contains(&tl.epoch(k))),
        "log_time epochs are the recorder's"
    );
    let mut lag: Vec<f64> = fix
        .iter()
        .map(|r| r.1[0] + r.1[1] * 1e-9 - r.0 as f64 * 1e-9)
        .collect();
    lag.sort_by(f64::total_cmp);
    let median = lag[lag.len() / 2];
    assert!(
        (median - 0.327).abs() < 0.05,
        "log_time is {median} s behind the stamps"
    );
}

#[test]
fn novatel_inspva_inspvax_corrimu_carry_gnss_time() {
    let n = fixtures().join("novatel");
    let f = n.join("novatel_bestpos.mcap");
    let rows = grab(
        &f,
        "/novatel/oem7/inspva",
        &[
            "latitude",
            "nov_header.gps_week_number",
            "nov_header.gps_week_milliseconds",
            "azimuth",
        ],
        &["nov_header.message_name"],
    );
    assert_eq!(rows.len(), 10);
    assert_eq!(rows[0].1[..3], [51.15043791739192, 2134.0, 506_710_000.0]);
    assert_eq!(rows[0].2[0], "INSPVA");
    // INSPVA is the preferred source of everything it carries; the odometry topic of this
    // capture is stamped by another clock and is left out with a note.
    let (t, _) = read_trajectory(&f, &McapOptions::default()).unwrap();
    assert!(
        t.notes
            .iter()
            .any(|n| n.contains("not used") && n.contains("/novatel/oem7/odom")),
        "{:?}",
        t.notes
    );
    assert_eq!(t.t_ref, GpsTime::from_week_sow(2134, 506_710.0).unwrap());
    let (t_fix, _) = read_trajectory(
        &f,
        &McapOptions {
            position_topic: Some("/novatel/oem7/fix".into()),
            ..Default::default()
        },
    )
    .unwrap();
    // NavSatFix altitude (BESTPOS hgt 1094.10 m above MSL + undulation −17 m) and INSPVA's
    // ellipsoidal height agree: the same antenna, a static receiver.
    assert!(
        (t_fix.position[0].h_m - t.position[0].h_m).abs() < 0.05,
        "{} vs {}",
        t_fix.position[0].h_m,
        t.position[0].h_m
    );

    // ins2: INSPVAX (with undulation) + CORRIMU increments → rates with Earth rotation added back.
    let ins2 = n.join("novatel_ins2.mcap");
    let (t2, _) = read_trajectory(&ins2, &McapOptions::default()).unwrap();
    assert!(t2.len() >= 2);
    // The epochs are the GNSS times of nov_header, not the (replay) header stamps.
    let x = grab(
        &ins2,
        "/novatel/oem7/inspvax",
        &[
            "nov_header.gps_week_number",
            "nov_header.gps_week_milliseconds",
            "header.stamp.sec",
        ],
        &[],
    );
    let gnss: Vec<GpsTime> = x
        .iter()
        .map(|r| GpsTime::from_week_sow(r.1[0] as i64, r.1[1] / 1000.0).unwrap())
        .collect();
    assert!((0..t2.len()).all(|k| gnss.contains(&t2.epoch(k))));
    let first = gnss[0];
    let header_t = GpsTime::from_unix_ns(x[0].1[2] as i64 * 1_000_000_000).unwrap();
    assert!(
        header_t.seconds_since(first).abs() > 1e6,
        "the capture was replayed long after"
    );
    assert!((t2.position[0].lat_rad.to_degrees() - 51.1504).abs() < 1e-3);
    let w = t2.gyro_radps.as_ref().expect("rates from CORRIMU");
    let att = t2.attitude.as_ref().expect("attitude from INSPVA");
    // A static receiver: the inertial rate is the Earth's. Rotated into NED with the
    // attitude and averaged over the capture, it must be ω_ie^l' = ωe (cos φ, 0, −sin φ),
    // direction and size, to the gyro's bias (measured: 1.5 % of ωe on this capture).
    let lat = t2.position[0].lat_rad;
    let earth = nalgebra::Vector3::new(lat.cos(), 0.0, -lat.sin()) * 7.292115e-5;
    let mean = w
        .iter()
        .zip(att)
        .map(|(r, a)| a.nav_from_body() * r)
        .sum::<nalgebra::Vector3<f64>>()
        / w.len() as f64;
    let spread = (w
        .iter()
        .zip(att)
        .map(|(r, a)| (a.nav_from_body() * r - mean).norm_squared())
        .sum::<f64>()
        / w.len() as f64)
        .sqrt();
    println!(
        "CORRIMU: {} samples, mean ω in NED {mean:?} (Earth {earth:?}), spread {spread:.2e} rad/s",
        w.len()
    );
    assert!(
        (mean - earth).norm() < 0.05 * earth.norm(),
        "mean {mean:?} vs Earth rate {earth:?}"
    );
    assert!(
        t2.notes.iter().any(|s| s.contains("CORRIMU")),
        "{:?}",
        t2.notes
    );
}

#[test]
fn rosbag2_files_read_and_every_cdr_primitive_equals_rosbags_decode() {
    let r = fixtures().join("rosbag2");
    // Every file lists its topics with the counts of its metadata.yaml.
    let expect: &[(&str, &[(&str, u64)])] = &[
        (
            "talker.mcap",
            &[("/rosout", 10), ("/parameter_events", 0), ("/topic", 10)],
        ),
        (
            "cdr_test_0.mcap",
            &[("/test_topic", 3), ("/array_topic", 4)],
        ),
        ("wbag_0.mcap", &[]),
        ("rewriter_b_0.mcap", &[("c_strings", 50), ("a_empty", 25)]),
        ("test_bag_for_seek_0.mcap", &[("topic1", 5)]),
        ("topics_and_services.mcap", &[]),
    ];
    for (file, topics) in expect {
        let (list, rep) = list_topics(&r.join(file), true).unwrap();
        assert!(rep.warnings.is_empty());
        for (t, n) in *topics {
            let row = list
                .iter()
                .find(|x| x.topic == *t)
                .unwrap_or_else(|| panic!("{file}: {t}"));
            assert_eq!(row.count, *n, "{file} {t}");
        }
        assert!(!list.is_empty(), "{file}");
    }
    let oracle: serde_json::Value =
        serde_json::from_slice(&std::fs::read(r.join("oracle_rosbags.json")).unwrap()).unwrap();
    let mut checked = 0;
    for file in ["cdr_test_0.mcap", "test_bag_for_seek_0.mcap"] {
        for topic in ["/test_topic", "/array_topic", "topic1"] {
            let msgs: Vec<&serde_json::Value> = oracle[file]
                .as_array()
                .unwrap()
                .iter()
                .filter(|m| m["topic"] == topic)
                .collect();
            if msgs.is_empty() {
                continue;
            }
            // Every scalar leaf the schema has (primitives and fixed arrays element by element).
            let mut schema_paths = Vec::new();
            struct S(String, Option<(String, String)>);
            impl Visitor for S {
                fn channel(
                    &mut self,
                    c: &Channel,
                    s: Option<&Schema>,
                ) -> syncal::error::Result<bool> {
                    if c.topic == self.0 {
                        let s = s.unwrap();
                        self.1 = Some((s.name.clone(), String::from_utf8(s.data.clone()).unwrap()));
                    }
                    Ok(false)
                }
                fn message(&mut self, _m: &Message) -> syncal::error::Result<()> {
                    Ok(())
                }
            }
            let mut s = S(topic.into(), None);
            read_file(&r.join(file), true, &mut s).unwrap();
            let (name, text) = s.1.unwrap();
            schema_paths.extend(parse_schema(&name, &text).unwrap().leaf_paths());
            let leaves = msgs[0]["leaves"].as_object().unwrap();
            // The oracle's numeric leaves that are not inside sequences are exactly ours.
            for p in &schema_paths {
                assert!(
                    leaves.contains_key(p),
                    "{file} {topic}: {p} not in the oracle"
                );
            }
            let paths: Vec<&str> = schema_paths.iter().map(|s| s.as_str()).collect();
            let strings: Vec<&str> = leaves
                .iter()
                .filter(|(_, v)| v.is_string())
                .map(|(k, _)| k.as_str())
                .collect();
            let rows = grab(&r.join(file), topic, &paths, &strings);
            assert_eq!(rows.len(), msgs.len());
            for (row, m) in rows.iter().zip(&msgs) {
                assert_eq!(row.0, m["log_time"].as_u64().unwrap());
                for (k, p) in paths.iter().enumerate() {
                    let mut want = m["leaves"][*p].as_f64().unwrap();
                    // ROS 2 `byte` is an unsigned octet; rosbags reads it as ROS 1's int8.
                    if p.starts_with("byte_") {
                        want = (want as i64).rem_euclid(256) as f64;
                    }
                    assert_eq!(row.1[k], want, "{file} {topic} {p}");
                    checked += 1;
                }
                for (k, p) in strings.iter().enumerate() {
                    assert_eq!(
                        row.2[k],
                        m["leaves"][*p].as_str().unwrap(),
                        "{file} {topic} {p}"
                    );
                }
            }
        }
    }
    assert!(checked > 300, "{checked} values compared");
}
