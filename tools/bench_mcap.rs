//! MCAP ingestion throughput: a 720,000-message ROS 2 log (600,000 `sensor_msgs/Imu` at
//! 200 Hz + 120,000 `sensor_msgs/NavSatFix` at 40 Hz, 3000 s of an analytic turn), written
//! uncompressed and with zstd chunks, read (a) by the `mcap` crate's raw message iteration
//! (`MessageStream`, which decompresses chunks and yields every message) and (b) by
//! `syncal::io::nav::mcap::read_trajectory` into a validated-shape trajectory — on the
//! fixes' epochs (default) and on the IMU's epochs (`--epochs-from /imu/data`).
//!
//! `cargo run --release --example bench_mcap [-- REPEATS]` prints messages/s and the
//! ratio to raw iteration (the goal is ≤ 2×). Times are the best of REPEATS (default 3).

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;
use syncal::frames::GpsTime;
use syncal::io::nav::mcap::write::{imu_cdr, navsatfix_cdr, schemas};
use syncal::io::nav::mcap::{read_trajectory, McapOptions};
use syncal::trajectory::analytic::CoordinatedTurn;

const IMU_HZ: usize = 200;
const FIX_EVERY: usize = 5;
const SECONDS: usize = 3000;

fn write(path: &Path, compression: Option<mcap::Compression>) {
    let turn = CoordinatedTurn::example();
    let t0 = GpsTime::from_week_sow(2300, 100_000.0).unwrap();
    let f = std::fs::File::create(path).unwrap();
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(compression)
        .create(std::io::BufWriter::new(f))
        .unwrap();
    let sch = schemas();
    let fix_s = w
        .add_schema(sch[0].0, "ros2msg", sch[0].1.as_bytes())
        .unwrap();
    let imu_s = w
        .add_schema(sch[1].0, "ros2msg", sch[1].1.as_bytes())
        .unwrap();
    let fix_c = w
        .add_channel(fix_s, "/gnss/fix", "cdr", &BTreeMap::new())
        .unwrap();
    let imu_c = w
        .add_channel(imu_s, "/imu/data", "cdr", &BTreeMap::new())
        .unwrap();
    for i in 0..IMU_HZ * SECONDS {
        let ts = i as f64 / IMU_HZ as f64;
        let s = turn.state(ts);
        let ns = t0.plus_seconds(ts).unwrap().to_unix_ns();
        if i % FIX_EVERY == 0 {
            let fix = navsatfix_cdr(ns, "gnss", &s.position, [0.1, 0.1, 0.1]);
            w.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: fix_c,
                    sequence: i as u32,
                    log_time: ns as u64,
                    publish_time: ns as u64,
                },
                &fix,
            )
            .unwrap();
        }
        let imu = imu_cdr(ns, "base_link", &s.attitude, &s.gyro_radps);
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: imu_c,
                sequence: i as u32,
                log_time: ns as u64,
                publish_time: ns as u64,
            },
            &imu,
        )
        .unwrap();
    }
    w.finish().unwrap();
}

fn best<T>(repeats: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..repeats {
        let t = Instant::now();
        let r = f();
        best = best.min(t.elapsed().as_secs_f64());
        out = Some(r);
    }
    (best, out.expect("at least one repeat"))
}

fn main() {
    let repeats: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    let dir = tempfile::tempdir().unwrap();
    let messages = IMU_HZ * SECONDS + IMU_HZ * SECONDS / FIX_EVERY;
    println!(
        "{messages} messages (Imu {IMU_HZ} Hz + NavSatFix {} Hz, {SECONDS} s), best of {repeats}\n",
        IMU_HZ / FIX_EVERY
    );
    println!(
        "{:<13} {:>9} {:>12} {:>12} {:>12} {:>7} {:>12} {:>7}",
        "file", "MB", "raw s", "raw msg/s", "fix epochs s", "ratio", "imu epochs s", "ratio"
    );
    for (name, comp) in [
        ("uncompressed", None),
        ("zstd", Some(mcap::Compression::Zstd)),
    ] {
        let path = dir.path().join(format!("{name}.mcap"));
        write(&path, comp);
        let mb = std::fs::metadata(&path).unwrap().len() as f64 / 1e6;
        let (raw_s, n) = best(repeats, || {
            let buf = std::fs::read(&path).unwrap();
            let mut n = 0usize;
            let mut bytes = 0usize;
            for m in mcap::MessageStream::new(&buf).unwrap() {
                let m = m.unwrap();
                n += 1;
                bytes += m.data.len();
            }
            std::hint::black_box(bytes);
            n
        });
        assert_eq!(n, messages);
        let (fix_s, t) = best(repeats, || {
            read_trajectory(&path, &McapOptions::default()).unwrap().0
        });
        assert_eq!(t.len(), messages - IMU_HZ * SECONDS);
        let imu_opts = McapOptions {
            epochs_from: Some("/imu/data".into()),
            ..Default::default()
        };
        let (imu_s, t) = best(repeats, || read_trajectory(&path, &imu_opts).unwrap().0);
        assert!(t.len() + FIX_EVERY >= IMU_HZ * SECONDS);
        println!(
            "{name:<13} {mb:>9.1} {raw_s:>12.3} {:>12.0} {fix_s:>12.3} {:>7.2} {imu_s:>12.3} {:>7.2}",
            n as f64 / raw_s,
            fix_s / raw_s,
            imu_s / raw_s
        );
    }
}
