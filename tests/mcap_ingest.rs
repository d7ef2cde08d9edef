//! MCAP logs built in memory with the `mcap` writer — every message type syncal reads, from
//! an analytic coordinated turn with exactly known position, velocity, attitude and gyro
//! rates — read back through `read_trajectory`, `read_events` and `syncal ingest`, so that
//! each convention at the border (REP 103 quaternions and FLU rates, ENU twists, Odometry
//! body twists, NovAtel angles/increments/GNSS time, Foxglove JSON, UTC → GPS) is checked
//! against the truth. Then every bad input the issue names.

use nalgebra::{Matrix3, Vector3};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;
use syncal::error::Error;
use syncal::frames::geodesy::EARTH_RATE_RADPS;
use syncal::frames::GpsTime;
use syncal::io::nav::mcap::write::{imu_cdr, navsatfix_cdr, ros_orientation, schemas, Cdr};
use syncal::io::nav::mcap::{read_events, read_trajectory, McapOptions, Stamp};
use syncal::trajectory::analytic::{CoordinatedTurn, TrueState};
use syncal::trajectory::Trajectory;

const SEP: &str =
    "================================================================================";
const HEADER: &str = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n";
const TIME: &str = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";
const VEC3: &str = "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n";
const QUAT: &str = "MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n";
const NOV_HEADER: &str = "MSG: novatel_oem7_msgs/Oem7Header\nuint16 OEM7MSGTYPE_LOG=0\nstring message_name\nuint16 message_id\nuint8 message_type\nuint32 sequence_number\nuint8 time_status\nuint16 gps_week_number\nuint32 gps_week_milliseconds\nuint32 receiver_status\nfloat32 idle_time\n";

fn with_deps(top: &str, deps: &[&str]) -> String {
    let mut s = top.to_string();
    for d in deps {
        s += &format!("{SEP}\n{d}");
    }
    s
}

fn odometry_schema() -> String {
    with_deps(
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n",
        &[
            HEADER,
            TIME,
            "MSG: geometry_msgs/PoseWithCovariance\nPose pose\nfloat64[36] covariance\n",
            "MSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n",
            "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n",
            QUAT,
            "MSG: geometry_msgs/TwistWithCovariance\nTwist twist\nfloat64[36] covariance\n",
            "MSG: geometry_msgs/Twist\nVector3 linear\nVector3 angular\n",
            VEC3,
        ],
    )
}

fn twist_cov_schema() -> String {
    with_deps(
        "std_msgs/Header header\ngeometry_msgs/TwistWithCovariance twist\n",
        &[
            HEADER,
            TIME,
            "MSG: geometry_msgs/TwistWithCovariance\nTwist twist\nfloat64[36] covariance\n",
            "MSG: geometry_msgs/Twist\nVector3 linear\nVector3 angular\n",
            VEC3,
        ],
    )
}

fn inspvax_schema() -> String {
    with_deps(
        "std_msgs/Header header\nnovatel_oem7_msgs/Oem7Header nov_header\nnovatel_oem7_msgs/InertialSolutionStatus ins_status\nnovatel_oem7_msgs/PositionOrVelocityType pos_type\nfloat64 latitude\nfloat64 longitude\nfloat64 height\nfloat32 undulation\nfloat64 north_velocity\nfloat64 east_velocity\nfloat64 up_velocity\nfloat64 roll\nfloat64 pitch\nfloat64 azimuth\nfloat32 latitude_stdev\nfloat32 longitude_stdev\nfloat32 height_stdev\nfloat32 north_velocity_stdev\nfloat32 east_velocity_stdev\nfloat32 up_velocity_stdev\nfloat32 roll_stdev\nfloat32 pitch_stdev\nfloat32 azimuth_stdev\nnovatel_oem7_msgs/INSExtendedSolutionStatus ext_sol_status\nuint16 time_since_update\n",
        &[
            HEADER,
            TIME,
            NOV_HEADER,
            "MSG: novatel_oem7_msgs/InertialSolutionStatus\nuint32 INS_SOLUTION_GOOD=3\nuint32 status\n",
            "MSG: novatel_oem7_msgs/PositionOrVelocityType\nuint32 type\n",
            "MSG: novatel_oem7_msgs/INSExtendedSolutionStatus\nuint32 status\n",
        ],
    )
}

fn corrimu_schema() -> String {
    with_deps(
        "std_msgs/Header header\nnovatel_oem7_msgs/Oem7Header nov_header\nuint32 imu_data_count\nfloat64 pitch_rate\nfloat64 roll_rate\nfloat64 yaw_rate\nfloat64 lateral_acc\nfloat64 longitudinal_acc\nfloat64 vertical_acc\nuint32 reserved1\nuint32 reserved2\n",
        &[HEADER, TIME, NOV_HEADER],
    )
}

fn time_reference_schema() -> String {
    with_deps(
        "std_msgs/Header header\nbuiltin_interfaces/Time time_ref\nstring source\n",
        &[HEADER, TIME],
    )
}

fn compressed_image_schema() -> String {
    with_deps(
        "std_msgs/Header header\nstring format\nuint8[] data\n",
        &[HEADER, TIME],
    )
}

fn t0() -> GpsTime {
    GpsTime::from_week_sow(2300, 300_000.0).unwrap()
}

fn turn() -> CoordinatedTurn {
    CoordinatedTurn::example()
}

/// Unix ns (UTC) of a GPS epoch.
fn utc_ns(t: GpsTime) -> i64 {
    t.to_unix_ns()
}

type Gen = Box<dyn Fn(f64, GpsTime, &TrueState) -> Vec<u8>>;

/// One channel: topic, schema name, schema encoding, schema data, message encoding, rate, generator.
struct Topic {
    topic: &'static str,
    schema: String,
    schema_encoding: &'static str,
    schema_data: String,
    message_encoding: &'static str,
    rate_hz: f64,
    gen: Gen,
}

fn ros(topic: &'static str, schema: &str, data: String, rate_hz: f64, gen: Gen) -> Topic {
    Topic {
        topic,
        schema: schema.into(),
        schema_encoding: "ros2msg",
        schema_data: data,
        message_encoding: "cdr",
        rate_hz,
        gen,
    }
}

/// Writes an MCAP file of `duration_s` seconds with these topics (zstd chunks).
fn write_mcap(path: &Path, duration_s: f64, topics: &[Topic]) {
    let f = std::fs::File::create(path).unwrap();
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(Some(mcap::Compression::Zstd))
        .create(std::io::BufWriter::new(f))
        .unwrap();
    let mut chans = Vec::new();
    for t in topics {
        let sid = w
            .add_schema(&t.schema, t.schema_encoding, t.schema_data.as_bytes())
            .unwrap();
        chans.push(
            w.add_channel(sid, t.topic, t.message_encoding, &BTreeMap::new())
                .unwrap(),
        );
    }
    // Messages interleaved by time, as a recorder writes them.
    let mut events: Vec<(GpsTime, usize, f64)> = Vec::new();
    for (k, t) in topics.iter().enumerate() {
        let n = (duration_s * t.rate_hz).round() as usize;
        for i in 0..=n {
            let ts = i as f64 / t.rate_hz;
            events.push((t0().plus_seconds(ts).unwrap(), k, ts));
        }
    }
    events.sort_by_key(|e| (e.0, e.1));
    let mut seq = vec![0u32; topics.len()];
    let tr = turn();
    for (t, k, ts) in events {
        let data = (topics[k].gen)(ts, t, &tr.state(ts));
        seq[k] += 1;
        let log = utc_ns(t) as u64 + 3_000_000; // the recorder logs 3 ms later
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: chans[k],
                sequence: seq[k],
                log_time: log,
                publish_time: log,
            },
            &data,
        )
        .unwrap();
    }
    w.finish().unwrap();
}

fn flu() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
}

fn navsatfix() -> Topic {
    let (name, text) = schemas()[0].clone();
    ros(
        "/fix",
        name,
        text,
        10.0,
        Box::new(|_, t, s| navsatfix_cdr(utc_ns(t), "gps", &s.position, [0.1, 0.1, 0.1])),
    )
}

fn imu(rate_hz: f64) -> Topic {
    let (name, text) = schemas()[1].clone();
    ros(
        "/imu",
        name,
        text,
        rate_hz,
        Box::new(|_, t, s| imu_cdr(utc_ns(t), "imu_link", &s.attitude, &s.gyro_radps)),
    )
}

fn twist_cov() -> Topic {
    ros(
        "/vel",
        "geometry_msgs/msg/TwistWithCovarianceStamped",
        twist_cov_schema(),
        10.0,
        Box::new(|_, t, s| {
            let mut c = Cdr::new();
            c.header(utc_ns(t), "enu");
            let v = s.velocity_ned_mps;
            for x in [v[1], v[0], -v[2], 0.0, 0.0, 0.0] {
                c.f64(x);
            }
            for _ in 0..36 {
                c.f64(0.0);
            }
            c.into_bytes()
        }),
    )
}

fn odometry(rate_hz: f64) -> Topic {
    ros(
        "/odom",
        "nav_msgs/msg/Odometry",
        odometry_schema(),
        rate_hz,
        Box::new(|_, t, s| {
            let mut c = Cdr::new();
            c.header(utc_ns(t), "odom");
            c.string("base_link");
            for x in [1.0, 2.0, 3.0] {
                c.f64(x);
            }
            let q = ros_orientation(&s.attitude);
            for x in [q.i, q.j, q.k, q.w] {
                c.f64(x);
            }
            for _ in 0..36 {
                c.f64(0.0);
            }
            // Twist in the child (body FLU) frame.
            let vb = s.attitude.nav_from_body().transpose() * s.velocity_ned_mps;
            let v = flu() * vb;
            let w = flu() * s.gyro_radps;
            for x in v.iter().chain(w.iter()) {
                c.f64(*x);
            }
            for _ in 0..36 {
                c.f64(0.0);
            }
            c.into_bytes()
        }),
    )
}

fn nov_header(c: &mut Cdr, name: &str, t: GpsTime) {
    c.string(name);
    c.u16(1465);
    c.u8(0);
    c.u32(0);
    c.u8(180);
    c.u16(t.week() as u16);
    c.u32((t.seconds_of_week() * 1000.0).round() as u32);
    c.u32(0);
    c.f32(50.0);
}

/// INSPVAX with a host clock 0.5 s off in header.stamp; the GNSS time in nov_header.
fn inspvax() -> Topic {
    ros(
        "/novatel/oem7/inspvax",
        "novatel_oem7_msgs/msg/INSPVAX",
        inspvax_schema(),
        20.0,
        Box::new(|_, t, s| {
            let mut c = Cdr::new();
            c.header(utc_ns(t) + 500_000_000, "gps");
            nov_header(&mut c, "INSPVAX", t);
            c.u32(3);
            c.u32(56);
            c.f64(s.position.lat_rad.to_degrees());
            c.f64(s.position.lon_rad.to_degrees());
            let undulation = 47.25f32;
            c.f64(s.position.h_m - undulation as f64);
            c.f32(undulation);
            let v = s.velocity_ned_mps;
            for x in [v[0], v[1], -v[2]] {
                c.f64(x);
            }
            let a = s.attitude;
            for x in [a.roll_rad, a.pitch_rad, a.heading_rad] {
                c.f64(x.to_degrees());
            }
            for _ in 0..9 {
                c.f32(0.01);
            }
            c.u32(0);
            c.u16(0);
            c.into_bytes()
        }),
    )
}

/// CORRIMU increments over the preceding 1/100 s with Earth rotation removed (midpoint rule).
fn corrimu() -> Topic {
    ros(
        "/novatel/oem7/corrimu",
        "novatel_oem7_msgs/msg/CORRIMU",
        corrimu_schema(),
        100.0,
        Box::new(|ts, t, _| {
            let dt = 0.01;
            let mid = turn().state(ts - dt / 2.0);
            let wie = Vector3::new(mid.position.lat_rad.cos(), 0.0, -mid.position.lat_rad.sin())
                * EARTH_RATE_RADPS;
            let w = mid.gyro_radps - mid.attitude.nav_from_body().transpose() * wie;
            let inc = w * dt;
            let mut c = Cdr::new();
            c.header(utc_ns(t), "imu");
            nov_header(&mut c, "CORRIMUS", t);
            c.u32(2);
            // pitch about x (right) = FRD y, roll about y (forward) = FRD x, yaw about z (up) = −FRD z.
            for x in [inc[1], inc[0], -inc[2], 0.0, 0.0, 0.0] {
                c.f64(x);
            }
            c.u32(0);
            c.u32(0);
            c.into_bytes()
        }),
    )
}

fn json_topic(topic: &'static str, schema: &str, rate_hz: f64, gen: Gen) -> Topic {
    Topic {
        topic,
        schema: schema.into(),
        schema_encoding: "jsonschema",
        schema_data: "{}".into(),
        message_encoding: "json",
        rate_hz,
        gen,
    }
}

fn stamp_json(t: GpsTime) -> serde_json::Value {
    let ns = utc_ns(t);
    serde_json::json!({"sec": ns.div_euclid(1_000_000_000), "nsec": ns.rem_euclid(1_000_000_000)})
}

fn location_fix() -> Topic {
    json_topic(
        "/location",
        "foxglove.LocationFix",
        5.0,
        Box::new(|_, t, s| {
            let v = s.velocity_ned_mps;
            serde_json::to_vec(&serde_json::json!({
                "timestamp": stamp_json(t), "frame_id": "antenna",
                "latitude": s.position.lat_rad.to_degrees(), "longitude": s.position.lon_rad.to_degrees(),
                "altitude": s.position.h_m, "position_covariance": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], "position_covariance_type": 0,
                "velocity": {"x": v[1], "y": v[0], "z": -v[2]},
            }))
            .unwrap()
        }),
    )
}

fn pose_in_frame() -> Topic {
    json_topic(
        "/pose",
        "foxglove.PoseInFrame",
        25.0,
        Box::new(|_, t, s| {
            let q = ros_orientation(&s.attitude);
            serde_json::to_vec(&serde_json::json!({
                "timestamp": stamp_json(t), "frame_id": "enu",
                "pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": {"x": q.i, "y": q.j, "z": q.k, "w": q.w}},
            }))
            .unwrap()
        }),
    )
}

/// Trigger messages every 1.8 s from 1 s: time_ref = the exposure, header 20 ms later.
fn time_reference() -> Topic {
    ros(
        "/camera/trigger",
        "sensor_msgs/msg/TimeReference",
        time_reference_schema(),
        0.5,
        Box::new(|ts, _, _| {
            let t = t0().plus_seconds(1.0 + 0.9 * ts).unwrap();
            let mut c = Cdr::new();
            c.header(utc_ns(t) + 20_000_000, "camera");
            let ns = utc_ns(t);
            c.i32(ns.div_euclid(1_000_000_000) as i32);
            c.u32(ns.rem_euclid(1_000_000_000) as u32);
            c.string("pps-trigger");
            c.into_bytes()
        }),
    )
}

fn compressed_image() -> Topic {
    ros(
        "/camera/image/compressed",
        "sensor_msgs/msg/CompressedImage",
        compressed_image_schema(),
        1.0,
        Box::new(|_, t, _| {
            let mut c = Cdr::new();
            c.header(utc_ns(t.plus_seconds(0.25).unwrap()), "camera");
            c.string("jpeg");
            c.u32(5);
            for b in [0xffu8, 0xd8, 0xff, 0xd9, 0] {
                c.u8(b);
            }
            c.into_bytes()
        }),
    )
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// Largest differences against the truth at the trajectory's epochs:
/// (position m, attitude rad, velocity m/s, gyro rad/s).
fn errors(traj: &Trajectory) -> (f64, f64, f64, f64) {
    let tr = turn();
    let mut e = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for k in 0..traj.len() {
        let ts = traj.epoch(k).seconds_since(t0());
        let s = tr.state(ts);
        let p = traj.position[k];
        let dn = (p.lat_rad - s.position.lat_rad) * 6.37e6;
        let de = (p.lon_rad - s.position.lon_rad) * 6.37e6 * p.lat_rad.cos();
        let dh = p.h_m - s.position.h_m;
        e.0 = e.0.max((dn * dn + de * de + dh * dh).sqrt());
        if let Some(a) = &traj.attitude {
            let r = a[k].nav_from_body().transpose() * s.attitude.nav_from_body();
            e.1 = e.1.max(syncal::frames::rotation::so3_log(&r).norm());
        }
        if let Some(v) = &traj.velocity_ned_mps {
            e.2 = e.2.max((v[k] - s.velocity_ned_mps).norm());
        }
        if let Some(w) = &traj.gyro_radps {
            e.3 = e.3.max((w[k] - s.gyro_radps).norm());
        }
    }
    e
}

fn note_has(traj: &Trajectory, text: &str) -> bool {
    traj.notes.iter().any(|n| n.contains(text))
}

#[test]
fn ros2_navsatfix_imu_twist_odometry_round_trip_to_the_truth() {
    let d = tmp();
    let f = d.path().join("ros.mcap");
    write_mcap(
        &f,
        20.0,
        &[navsatfix(), imu(50.0), twist_cov(), odometry(10.0)],
    );
    let (traj, rep) = read_trajectory(&f, &McapOptions::default()).unwrap();
    assert!(rep.warnings.is_empty(), "{:?}", rep.warnings);
    // Sources chosen by schema: the Imu for attitude and rates, the ENU twist for velocity.
    assert!(
        note_has(&traj, "position ← topic '/fix'"),
        "{:?}",
        traj.notes
    );
    assert!(
        note_has(&traj, "attitude ← topic '/imu'"),
        "{:?}",
        traj.notes
    );
    assert!(note_has(&traj, "rates ← topic '/imu'"), "{:?}", traj.notes);
    assert!(
        note_has(&traj, "velocity ← topic '/vel'"),
        "{:?}",
        traj.notes
    );
    assert!(note_has(&traj, "UTC → GPS +18 s"), "{:?}", traj.notes);
    assert_eq!(traj.len(), 201);
    assert_eq!(traj.t_ref, t0());
    let (ep, ea, ev, ew) = errors(&traj);
    assert!(
        ep < 1e-6 && ea < 1e-9 && ev < 1e-9 && ew < 1e-12,
        "{ep} {ea} {ev} {ew}"
    );

    // The IMU's 50 Hz epochs: positions between the 10 Hz fixes by the ECEF Hermite.
    let (t50, _) = read_trajectory(
        &f,
        &McapOptions {
            epochs_from: Some("/imu".into()),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(t50.len(), 1001);
    let (ep, ea, ev, _) = errors(&t50);
    assert!(ep < 1e-4 && ea < 1e-9 && ev < 1e-3, "{ep} {ea} {ev}");
    assert!(note_has(&t50, "cubic Hermite in ECEF"), "{:?}", t50.notes);

    // Odometry as the attitude and velocity source: its twist is in the body frame.
    let (to, _) = read_trajectory(
        &f,
        &McapOptions {
            attitude_topic: Some("/odom".into()),
            velocity_topic: Some("/odom".into()),
            rates_topic: Some("/odom".into()),
            ..Default::default()
        },
    )
    .unwrap();
    assert!(
        note_has(&to, "frame ids: odom → base_link"),
        "{:?}",
        to.notes
    );
    let (_, ea, ev, ew) = errors(&to);
    assert!(ea < 1e-9 && ev < 1e-9 && ew < 1e-12, "{ea} {ev} {ew}");
}

#[test]
fn novatel_inspvax_and_corrimu_round_trip_with_gnss_time() {
    let d = tmp();
    let f = d.path().join("novatel.mcap");
    write_mcap(&f, 10.0, &[inspvax(), corrimu()]);
    let (traj, _) = read_trajectory(&f, &McapOptions::default()).unwrap();
    assert!(
        note_has(&traj, "GNSS time in the message"),
        "{:?}",
        traj.notes
    );
    // The epochs are nov_header's GNSS times; the first and last INSPVAX lie outside the
    // CORRIMU interval midpoints and are dropped, as the notes say.
    assert_eq!(traj.t_ref, t0().plus_seconds(0.05).unwrap());
    assert_eq!(traj.len(), 199);
    assert!(note_has(&traj, "2 epochs dropped"), "{:?}", traj.notes);
    let (ep, ea, ev, ew) = errors(&traj);
    // Positions to the float32 undulation's rounding; rates from increments to 1e-6 rad/s.
    assert!(
        ep < 1e-5 && ea < 1e-9 && ev < 1e-9 && ew < 1e-6,
        "{ep} {ea} {ev} {ew}"
    );
    // header.stamp is the host clock here, 0.5 s off.
    let (th, _) = read_trajectory(
        &f,
        &McapOptions {
            stamp: Stamp::Header,
            ..Default::default()
        },
    )
    .unwrap();
    // (the first INSPVAX, GNSS time t0, carries the stamp t0 + 0.5 s, inside the CORRIMU span).
    assert_eq!(th.t_ref, t0().plus_seconds(0.5).unwrap());
    assert!(note_has(&th, "header.stamp (UTC)"), "{:?}", th.notes);
}

#[test]
fn foxglove_json_location_fix_and_pose_round_trip() {
    let d = tmp();
    let f = d.path().join("foxglove.mcap");
    write_mcap(&f, 10.0, &[location_fix(), pose_in_frame()]);
    let (traj, _) = read_trajectory(&f, &McapOptions::default()).unwrap();
    assert_eq!(traj.len(), 51);
    assert!(
        note_has(&traj, "velocity ← topic '/location'"),
        "{:?}",
        traj.notes
    );
    assert!(
        note_has(&traj, "attitude ← topic '/pose'"),
        "{:?}",
        traj.notes
    );
    let (ep, ea, ev, _) = errors(&traj);
    assert!(ep < 1e-6 && ea < 1e-9 && ev < 1e-12, "{ep} {ea} {ev}");
    assert!(traj.gyro_radps.is_none());
}

#[test]
fn events_come_from_trigger_or_image_topics() {
    let d = tmp();
    let f = d.path().join("events.mcap");
    write_mcap(
        &f,
        20.0,
        &[
            navsatfix(),
            imu(50.0),
            twist_cov(),
            time_reference(),
            compressed_image(),
        ],
    );
    let (ev, _) = read_events(&f, "/camera/trigger", Stamp::Message, false).unwrap();
    assert_eq!(ev.len(), 11);
    let epoch = |e: &syncal::ingest::event::ExposureEvent| match e.time {
        syncal::ingest::event::EventTime::Gps(t) => t,
        _ => panic!("GPS time expected"),
    };
    for (k, e) in ev.iter().enumerate() {
        assert_eq!(e.id, format!("{}", k + 1));
        assert_eq!(epoch(e), t0().plus_seconds(1.0 + 1.8 * k as f64).unwrap());
    }
    let (eh, _) = read_events(&f, "/camera/trigger", Stamp::Header, false).unwrap();
    assert!((epoch(&eh[0]).seconds_since(epoch(&ev[0])) - 0.020).abs() < 1e-12);
    let (ei, _) = read_events(&f, "/camera/image/compressed", Stamp::Message, false).unwrap();
    assert_eq!(ei.len(), 21);
    assert_eq!(epoch(&ei[3]), t0().plus_seconds(3.25).unwrap());

    // Through the binary: trajectory and events from the same file.
    let out = d.path().join("exposures.csv");
    let o = Command::new(env!("CARGO_BIN_EXE_syncal"))
        .args(["ingest", "--trajectory"])
        .arg(&f)
        .args(["--events-topic", "/camera/trigger", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("11 matched, 0 refused"), "{text}");
    assert!(text.contains("position ← topic '/fix'"), "{text}");
    let rows = syncal::io::project::exposures::read(&out).unwrap().rows;
    assert_eq!(rows.len(), 11);
    let tr = turn();
    for (k, r) in rows.iter().enumerate() {
        let s = tr.state(1.0 + 1.8 * k as f64);
        assert!(
            (r.position.lat_rad - s.position.lat_rad).abs() < 1e-9,
            "{k}"
        );
    }
    // --json: the same summary for a pipeline.
    let o = Command::new(env!("CARGO_BIN_EXE_syncal"))
        .args(["ingest", "--json", "--trajectory"])
        .arg(&f)
        .args(["--events-topic", "/camera/trigger", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["matched"], 11);
    assert_eq!(v["records"], 201);
    assert!(v["notes"]
        .as_array()
        .unwrap()
        .iter()
        .any(|n| n.as_str().unwrap().contains("position ← topic '/fix'")));
    // --list-topics
    let o = Command::new(env!("CARGO_BIN_EXE_syncal"))
        .args(["ingest", "--list-topics"])
        .arg(&f)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success());
    for (topic, count) in [
        ("/fix", "201"),
        ("/imu", "1001"),
        ("/camera/trigger", "11"),
        ("/camera/image/compressed", "21"),
    ] {
        let line = text
            .lines()
            .find(|l| l.starts_with(topic))
            .unwrap_or_else(|| panic!("{text}"));
        assert!(line.split_whitespace().any(|w| w == count), "{line}");
        // First and last log time of the topic, as ISO UTC.
        assert_eq!(
            line.matches("Z ").count() + line.ends_with('Z') as usize,
            2,
            "{line}"
        );
    }
    assert!(
        text.lines()
            .next()
            .unwrap()
            .contains("first (log time, UTC)"),
        "{text}"
    );
}

fn input_message(e: &Error) -> String {
    e.to_string()
}

#[test]
fn bad_mcap_inputs_are_one_clear_error_each() {
    let d = tmp();
    // Unknown schema on a named topic; a schema without the needed fields; zero messages.
    let f = d.path().join("bad.mcap");
    let diag = ros(
        "/diagnostics",
        "diagnostic_msgs/msg/DiagnosticStatus",
        "byte level\nstring name\nstring message\nstring hardware_id\n".into(),
        1.0,
        Box::new(|_, _, _| {
            let mut c = Cdr::new();
            c.u8(0);
            for s in ["a", "b", "c"] {
                c.string(s);
            }
            c.into_bytes()
        }),
    );
    let no_alt = ros(
        "/fix_without_altitude",
        "sensor_msgs/msg/NavSatFix",
        with_deps(
            "std_msgs/Header header\nsensor_msgs/NavSatStatus status\nfloat64 latitude\nfloat64 longitude\n",
            &[HEADER, TIME, "MSG: sensor_msgs/NavSatStatus\nint8 status\nuint16 service\n"],
        ),
        1.0,
        Box::new(|_, t, s| {
            let mut c = Cdr::new();
            c.header(utc_ns(t), "gps");
            c.i8(0);
            c.u16(1);
            c.f64(s.position.lat_rad.to_degrees());
            c.f64(s.position.lon_rad.to_degrees());
            c.into_bytes()
        }),
    );
    write_mcap(&f, 5.0, &[navsatfix(), diag, no_alt]);
    // A channel with no messages.
    let z = d.path().join("zero.mcap");
    {
        let file = std::fs::File::create(&z).unwrap();
        let mut w = mcap::WriteOptions::new()
            .create(std::io::BufWriter::new(file))
            .unwrap();
        let (name, text) = schemas()[0].clone();
        let sid = w.add_schema(name, "ros2msg", text.as_bytes()).unwrap();
        w.add_channel(sid, "/fix", "cdr", &BTreeMap::new()).unwrap();
        w.finish().unwrap();
    }
    let named = |pos: &str| McapOptions {
        position_topic: Some(pos.into()),
        ..Default::default()
    };
    let e = read_trajectory(&f, &named("/diagnostics")).unwrap_err();
    let m = input_message(&e);
    assert!(
        m.contains("'/diagnostics'") && m.contains("not a message type syncal reads"),
        "{m}"
    );
    let e = read_trajectory(&f, &named("/fix_without_altitude")).unwrap_err();
    let m = input_message(&e);
    assert!(
        m.contains("does not have the fields") && m.contains("altitude"),
        "{m}"
    );
    let e = read_trajectory(&f, &named("/nowhere")).unwrap_err();
    let m = input_message(&e);
    assert!(
        m.contains("no such topic") && m.contains("/fix (sensor_msgs/msg/NavSatFix)"),
        "{m}"
    );
    let e = read_trajectory(&z, &McapOptions::default()).unwrap_err();
    let m = input_message(&e);
    assert!(m.contains("no topic gives positions"), "{m}");
    let e = read_trajectory(&z, &named("/fix")).unwrap_err();
    let m = input_message(&e);
    assert!(m.contains("zero messages on the chosen topic"), "{m}");
    // Unnamed, the bad topics are passed over with a warning; the good /fix is used.
    let (t, rep) = read_trajectory(&f, &McapOptions::default()).unwrap();
    assert!(note_has(&t, "position ← topic '/fix'"));
    assert!(
        rep.warnings
            .iter()
            .any(|w| w.contains("/fix_without_altitude") && w.contains("altitude")),
        "{:?}",
        rep.warnings
    );
    // Events from a topic without a header stamp.
    let e = read_events(&f, "/diagnostics", Stamp::Message, false).unwrap_err();
    assert!(input_message(&e).contains("header.stamp"), "{e}");

    // Through the binary: a corrupt file is exit status 2 with the byte offset.
    let mut bytes = std::fs::read(&f).unwrap();
    let n = bytes.len();
    bytes.truncate(n / 2);
    let cut = d.path().join("cut.mcap");
    std::fs::write(&cut, &bytes).unwrap();
    let run = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_syncal"))
            .args(["ingest", "--trajectory"])
            .arg(&cut)
            .args(["--events-topic", "/fix", "-o"])
            .arg(d.path().join("o.csv"))
            .args(extra)
            .output()
            .unwrap()
    };
    let o = run(&["--strict"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("cut.mcap, byte ") && err.contains("ends early"),
        "{err}"
    );
    assert!(!d.path().join("o.csv").exists(), "no output on failure");
    let o = run(&[]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        text.contains("warning:") && text.contains("ends early"),
        "{text}"
    );
}

fn tf_schema() -> String {
    with_deps(
        "geometry_msgs/TransformStamped[] transforms\n",
        &[
            "MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\nTransform transform\n",
            HEADER,
            TIME,
            "MSG: geometry_msgs/Transform\nVector3 translation\nQuaternion rotation\n",
            VEC3,
            QUAT,
        ],
    )
}

/// The IMU's mounting on the vehicle: R_base_from_imu (FLU) = Rz(180°) Rx(90°), at (0.1, 0, 0.2).
fn imu_mounting() -> nalgebra::UnitQuaternion<f64> {
    use nalgebra::{UnitQuaternion, Vector3};
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2)
}

/// `/tf_static`: base_link → imu_link (the mounting) and base_link → gps (identity).
fn tf_static() -> Topic {
    ros(
        "/tf_static",
        "tf2_msgs/msg/TFMessage",
        tf_schema(),
        0.05,
        Box::new(|_, _, _| {
            let mut c = Cdr::new();
            c.u32(2);
            let q = imu_mounting();
            for (child, t, q) in [
                ("imu_link", [0.1, 0.0, 0.2], [q.i, q.j, q.k, q.w]),
                ("/gps", [0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0]),
            ] {
                c.header(0, "base_link");
                c.string(child);
                for x in t.iter().chain(q.iter()) {
                    c.f64(*x);
                }
            }
            c.into_bytes()
        }),
    )
}

/// An IMU mounted as [`imu_mounting`]: the orientation and rates of imu_link.
fn mounted_imu() -> Topic {
    let (name, text) = schemas()[1].clone();
    ros(
        "/imu",
        name,
        text,
        50.0,
        Box::new(|_, t, s| {
            let m = flu() * imu_mounting().to_rotation_matrix().into_inner() * flu();
            let att = syncal::frames::HeadingPitchRoll::from_nav_from_body(
                &(s.attitude.nav_from_body() * m),
            );
            imu_cdr(utc_ns(t), "imu_link", &att, &(m.transpose() * s.gyro_radps))
        }),
    )
}

#[test]
fn ros_frames_from_tf_static_carry_a_mounted_imu_and_a_base_link_twist_into_the_body_frame() {
    let d = tmp();
    let with_tf = d.path().join("tf.mcap");
    let without = d.path().join("notf.mcap");
    write_mcap(
        &with_tf,
        20.0,
        &[navsatfix(), mounted_imu(), odometry(10.0), tf_static()],
    );
    write_mcap(
        &without,
        20.0,
        &[navsatfix(), mounted_imu(), odometry(10.0)],
    );
    let odom_velocity = McapOptions {
        velocity_topic: Some("/odom".into()),
        ..Default::default()
    };
    // Body frame = base_link: the IMU's attitude and rates carried through the mounting.
    let base = McapOptions {
        body_frame: Some("base_link".into()),
        ..odom_velocity.clone()
    };
    let (t, _) = read_trajectory(&with_tf, &base).unwrap();
    assert!(
        note_has(&t, "frames: 2 static transforms (/tf_static)"),
        "{:?}",
        t.notes
    );
    assert!(
        note_has(
            &t,
            "attitude of topic '/imu' turned from frame 'imu_link' into 'base_link'"
        ),
        "{:?}",
        t.notes
    );
    let (_, ea, ev, ew) = errors(&t);
    assert!(ea < 1e-9 && ev < 1e-9 && ew < 1e-12, "{ea} {ev} {ew}");
    // Default body frame = the IMU's: the base_link twist is carried into imu_link and
    // turned into NED with the IMU's attitude: the true velocity again.
    let (t, _) = read_trajectory(&with_tf, &odom_velocity).unwrap();
    assert!(note_has(&t, "body frame b' = 'imu_link'"), "{:?}", t.notes);
    assert!(note_has(
        &t,
        "velocity of topic '/odom' turned from frame 'base_link' into 'imu_link'"
    ));
    let (_, _, ev, _) = errors(&t);
    assert!(ev < 1e-9, "{ev}");
    // Without /tf_static: a warning naming both frames, and the velocity goes wrong.
    let (t, _) = read_trajectory(&without, &odom_velocity).unwrap();
    assert!(
        note_has(&t, "warning: no transform between 'base_link' (velocity of topic '/odom') and the body frame 'imu_link'"),
        "{:?}",
        t.notes
    );
    let (_, _, ev, _) = errors(&t);
    assert!(ev > 1.0, "{ev}");
}

#[test]
fn the_nav2_turtlebot4_tf_static_tree_composes_to_its_urdf() {
    use syncal::io::nav::mcap::read_frames;
    let tree = read_frames(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/mcap/nav2/nav2_turtlebot.mcap"),
        false,
    )
    .unwrap();
    // The one /tf_static message holds 29 transforms; /tf moves the wheels, odom → base_link
    // and map → odom (not used).
    assert_eq!(tree.notes[0], "frames: 29 static transforms (/tf_static), 0 constant ones from /tf; moving, not used: base_link → left_wheel, base_link → right_wheel, map → odom, odom → base_link");
    // The IMU sits at (0.0506, 0.0437, 0.0844) m in base_link (the data's README, decoded
    // independently, to 0.1 mm).
    let (_, t) = tree.isometry("base_link", "imu_link").unwrap();
    assert!(
        (t - Vector3::new(0.0506, 0.0437, 0.0844)).norm() < 1e-4,
        "{t}"
    );
    // The OAK-D's optical frame (x right, y down, z forward, REP 103) through five
    // transforms: the camera looks forward, its x points to the robot's right.
    let (r, _) = tree
        .isometry("base_link", "oakd_rgb_camera_optical_frame")
        .unwrap();
    assert!(
        (r * Vector3::z() - Vector3::x()).norm() < 1e-6,
        "{}",
        r * Vector3::z()
    );
    assert!((r * Vector3::x() + Vector3::y()).norm() < 1e-6);
    assert!((r * Vector3::y() + Vector3::z()).norm() < 1e-6);
}

/// An Imu topic whose orientation quaternions are scaled by `k` (a driver that does not
/// normalise, or a garbled field).
fn scaled_imu(k: f64) -> Topic {
    let (name, text) = schemas()[1].clone();
    ros(
        "/imu",
        name,
        text,
        50.0,
        Box::new(move |_, t, s| {
            let mut c = Cdr::new();
            c.header(utc_ns(t), "imu_link");
            let q = ros_orientation(&s.attitude);
            for x in [q.i, q.j, q.k, q.w] {
                c.f64(x * k);
            }
            for _ in 0..9 {
                c.f64(0.0);
            }
            for x in (flu() * s.gyro_radps).iter() {
                c.f64(*x);
            }
            for _ in 0..12 {
                c.f64(0.0);
            }
            c.f64(-1.0);
            for _ in 0..8 {
                c.f64(0.0);
            }
            c.into_bytes()
        }),
    )
}

#[test]
fn imu_quaternions_go_through_the_one_intake_normalised_with_a_warning_or_refused() {
    let d = tmp();
    // Off unit length by 0.3 %: normalised, the true attitude, and a warning naming the topic.
    let f = d.path().join("scaled.mcap");
    write_mcap(&f, 5.0, &[navsatfix(), scaled_imu(1.003)]);
    let (traj, _) = read_trajectory(&f, &McapOptions::default()).unwrap();
    let (_, att, _, _) = errors(&traj);
    assert!(att < 1e-9, "{att}");
    assert!(
        note_has(&traj, "orientation quaternions of topic '/imu' normalised")
            && note_has(&traj, "3.00e-3"),
        "{:?}",
        traj.notes
    );
    // Unit ones: no warning.
    let f = d.path().join("unit.mcap");
    write_mcap(&f, 5.0, &[navsatfix(), scaled_imu(1.0)]);
    let (traj, _) = read_trajectory(&f, &McapOptions::default()).unwrap();
    assert!(!note_has(&traj, "normalised"), "{:?}", traj.notes);
    // Off by 5 %: refused, naming the file, the byte, the topic and the norm (it was
    // silently normalised anywhere in [0.5, 1.5] before).
    let f = d.path().join("bad.mcap");
    write_mcap(&f, 5.0, &[navsatfix(), scaled_imu(1.05)]);
    let e = read_trajectory(&f, &McapOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad.mcap, byte ") && e.contains("'/imu'") && e.contains("norm 1.05"),
        "{e}"
    );
}

#[test]
fn positions_between_fixes_follow_the_ecef_curve_on_a_turn_and_across_the_antimeridian() {
    let d = tmp();
    // 1 Hz fixes on the 3°/s, 80 m/s turn, sampled at the IMU's 50 Hz: a chord in
    // latitude, longitude and height is up to R (1 − cos(θ/2)) ≈ 0.52 m off the arc.
    let f = d.path().join("turn.mcap");
    let mut fix = navsatfix();
    fix.rate_hz = 1.0;
    write_mcap(&f, 20.0, &[fix, imu(50.0)]);
    let opts = McapOptions {
        epochs_from: Some("/imu".into()),
        ..Default::default()
    };
    let (t50, _) = read_trajectory(&f, &opts).unwrap();
    assert_eq!(t50.len(), 1001);
    let (ep, _, _, _) = errors(&t50);
    // The Hermite on stencil velocities: 14 mm at worst (the ends, one-sided stencils).
    assert!(ep < 0.05, "{ep} m");
    // A straight eastward line at 10° N through the antimeridian, 1 Hz fixes.
    let lon_deg = |ts: f64| {
        let l = 179.9995 + 0.0008 * ts;
        if l > 180.0 {
            l - 360.0
        } else {
            l
        }
    };
    let (name, text) = schemas()[0].clone();
    let line = ros(
        "/fix",
        name,
        text,
        1.0,
        Box::new(move |ts, t, _| {
            let p = syncal::frames::Geodetic::from_deg(10.0, lon_deg(ts), 500.0);
            navsatfix_cdr(utc_ns(t), "gps", &p, [0.1, 0.1, 0.1])
        }),
    );
    let f = d.path().join("antimeridian.mcap");
    write_mcap(&f, 2.0, &[line, imu(10.0)]);
    let (t10, _) = read_trajectory(&f, &opts).unwrap();
    assert_eq!(t10.len(), 21);
    let mut worst: f64 = 0.0;
    for k in 0..t10.len() {
        let ts = t10.epoch(k).seconds_since(t0());
        let truth = syncal::frames::Geodetic::from_deg(10.0, lon_deg(ts), 500.0);
        let (a, b) = (
            syncal::frames::geodesy::geodetic_to_ecef(&t10.position[k]),
            syncal::frames::geodesy::geodetic_to_ecef(&truth),
        );
        worst = worst.max((a - b).norm());
    }
    // The line is a small circle, the curve its Hermite: millimetres (a chord in longitude
    // would go round the Earth through 0°).
    assert!(worst < 0.01, "{worst} m");
}
