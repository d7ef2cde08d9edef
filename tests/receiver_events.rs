//! Receiver event marks in binary logs as exposure events (issue 40, item 4): u-blox
//! UBX-TIM-TM2 (a log written by pyubx2) and Swift SBP MSG_EXT_EVENT (a log written by
//! libsbp's Python package), each read to the nanosecond against its library's own reading;
//! bad checksums, truncation, repeated and falling edges, marks without a valid time.

use std::path::{Path, PathBuf};
use std::process::Command;
use syncal::ingest::event::EventTime;
use syncal::io::events::{read_events_noted, EventFormat};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(name)
}

/// The rows of a fixture's expected.csv (the format library's own reading), as integers.
fn expected(dir: &str) -> Vec<Vec<i64>> {
    std::fs::read_to_string(fixture(&format!("{dir}/expected.csv")))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|f| f.parse().unwrap()).collect())
        .collect()
}

/// The events' GPS times (ns) and ids.
fn times_and_ids(events: &[syncal::ingest::event::ExposureEvent]) -> Vec<(i64, String)> {
    events
        .iter()
        .map(|e| match e.time {
            EventTime::Gps(t) => (t.ns(), e.id.clone()),
            EventTime::SecondsOfWeek(_) => panic!("{e:?}"),
        })
        .collect()
}

const NS_PER_WEEK: i64 = 604_800 * 1_000_000_000;

#[test]
fn tim_tm2_rising_edges_are_the_events_to_the_nanosecond() {
    let (events, notes) =
        read_events_noted(&fixture("ubx/camera_events.ubx"), EventFormat::Auto, None).unwrap();
    let rows = expected("ubx");
    assert_eq!(events.len(), rows.len());
    for ((t, id), r) in times_and_ids(&events).iter().zip(&rows) {
        assert_eq!(*id, r[0].to_string());
        assert_eq!(r[3], 1, "GNSS time base");
        assert_eq!(*t, r[1] * NS_PER_WEEK + r[2], "event {id}");
    }
    // The repeated edge and the mark without a valid time are said, not taken.
    let all = notes.join("\n");
    assert!(
        all.contains("22 TIM-TM2 marks") && all.contains("20 events"),
        "{all}"
    );
    assert!(
        all.contains("1 TIM-TM2 messages without a new rising edge"),
        "{all}"
    );
    assert!(
        all.contains("1 rising edges before the receiver's time was valid"),
        "{all}"
    );
    assert!(all.contains("GNSS taken as GPS time"), "{all}");
}

#[test]
fn a_corrupt_or_cut_log_is_read_as_far_as_it_is_sound() {
    let d = tempfile::tempdir().unwrap();
    let mut bytes = std::fs::read(fixture("ubx/camera_events.ubx")).unwrap();
    // Corrupt one byte inside the first TIM-TM2 payload, and cut the log inside its last frame.
    let first_tm2 = bytes
        .windows(4)
        .position(|w| w == [0xB5, 0x62, 0x0D, 0x03])
        .unwrap();
    bytes[first_tm2 + 10] ^= 0x55;
    bytes.truncate(bytes.len() - 5);
    let p = d.path().join("cut.ubx");
    std::fs::write(&p, &bytes).unwrap();
    let (events, notes) = read_events_noted(&p, EventFormat::Ubx, None).unwrap();
    // The first mark is lost to its checksum; the last frame is a NAV-PVT or TIM-TM2 cut off.
    assert!(events.iter().all(|e| e.id != "1"));
    assert!(events.len() >= 18, "{}", events.len());
    let all = notes.join("\n");
    assert!(
        all.contains(&format!(
            "1 UBX frames with a bad checksum skipped, the first at byte {first_tm2}"
        )),
        "{all}"
    );
    assert!(all.contains("the log ends inside a UBX frame"), "{all}");

    // Through the binary: `info` names the format; a text named ubx is refused by name.
    let bin = env!("CARGO_BIN_EXE_syncal");
    let o = Command::new(bin)
        .args(["info", p.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("(ubx)"));
    let text = d.path().join("not.ubx");
    std::fs::write(&text, "image_id,t_gps_s\nA,1300000000\n").unwrap();
    let o = Command::new(bin)
        .args(["info", text.to_str().unwrap(), "--events-format", "ubx"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("not a u-blox UBX log"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn sbp_ext_event_rising_edges_are_the_events_to_the_nanosecond() {
    let (events, notes) =
        read_events_noted(&fixture("sbp/camera_events.sbp"), EventFormat::Auto, None).unwrap();
    let rows = expected("sbp");
    assert_eq!(events.len(), rows.len());
    for ((t, id), r) in times_and_ids(&events).iter().zip(&rows) {
        assert_eq!(*id, r[0].to_string());
        assert_eq!(*t, r[1] * NS_PER_WEEK + r[2], "event {id}");
    }
    // The same exposures as the u-blox log's (both fixtures put them at the same times),
    // though SBP rounds TOW to the ms and carries a signed residual.
    let ubx = expected("ubx");
    let ubx_ns: Vec<i64> = ubx.iter().map(|r| r[1] * NS_PER_WEEK + r[2]).collect();
    assert!(times_and_ids(&events)
        .iter()
        .all(|(t, _)| ubx_ns.contains(t)));
    let all = notes.join("\n");
    assert!(all.contains("20 falling edges left out"), "{all}");
    assert!(
        all.contains("1 events without a good time quality"),
        "{all}"
    );

    // Cut inside the last frame: read up to it, with a warning.
    let d = tempfile::tempdir().unwrap();
    let mut bytes = std::fs::read(fixture("sbp/camera_events.sbp")).unwrap();
    bytes.truncate(bytes.len() - 3);
    let p = d.path().join("cut.sbp");
    std::fs::write(&p, &bytes).unwrap();
    let (cut, notes) = read_events_noted(&p, EventFormat::Sbp, None).unwrap();
    assert!(cut.len() >= rows.len() - 1);
    assert!(
        notes
            .join("\n")
            .contains("the log ends inside an SBP frame"),
        "{notes:?}"
    );
}
