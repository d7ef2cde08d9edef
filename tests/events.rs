//! Exposure-event readers: CSV variants, POSPac exports, trigger logs, week resolution,
//! and bad input.

use std::path::PathBuf;
use syncal::frames::GpsTime;
use syncal::ingest::event::EventTime;
use syncal::io::events::{read_events, EventFormat, TimeScale};

fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> PathBuf {
    let p = dir.path().join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn gps(week: i64, sow: f64) -> GpsTime {
    GpsTime::from_week_sow(week, sow).unwrap()
}

#[test]
fn csv_events_in_every_time_scale_give_the_same_epochs() {
    // 2021-03-22T15:03:38.8 UTC = GPS week 2150, SOW 140636.8.
    let want = gps(2150, 140_636.8);
    let unix_s = 1_616_425_418.8;
    let dir = tempfile::tempdir().unwrap();
    let files = [
        format!("image_id,t_gps_s\nA,{}\n", want.to_gps_seconds_string()),
        "image_id;gps_week;gps_sow_s\nA;2150;140636.8\n".to_string(),
        "event_id\tt_utc\nA\t2021-03-22T15:03:38.800Z\n".to_string(),
        format!("id,t_unix_s\nA,{unix_s}\n"),
        "id,t_unix_ns\nA,1616425418800000000\n".to_string(),
        "image_id,time,time_scale\nA,2021-03-22 15:03:38.8,utc\n".to_string(),
        "# comment\nimage_id  time  time_scale\nA  140636.8  gps_sow\n".to_string(),
        // The scale spelt as the CLI flag spells it.
        "image_id,time,time_scale\nA,140636.8,gps-sow\n".to_string(),
        format!("image_id,time,time_scale\nA,{unix_s},Unix-S\n"),
    ];
    for (k, text) in files.iter().enumerate() {
        let p = write(&dir, &format!("e{k}.csv"), text);
        let ev = read_events(&p, EventFormat::Auto, None).unwrap();
        assert_eq!(ev.len(), 1, "{text}");
        assert_eq!(ev[0].id, "A");
        let t = ev[0].epoch(gps(2150, 100_000.0)).unwrap();
        assert!(
            (t.seconds_since(want)).abs() < 1e-6,
            "{text}: {}",
            t.seconds_since(want)
        );
    }
}

#[test]
fn seconds_of_week_resolve_to_the_week_nearest_the_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        &dir,
        "e.csv",
        "image_id,gps_sow_s\nlate,604799.5\nearly,0.5\n",
    );
    let ev = read_events(&p, EventFormat::Csv, None).unwrap();
    assert_eq!(ev[0].time, EventTime::SecondsOfWeek(604_799.5));
    // A trajectory straddling the rollover from week 2150 to 2151.
    let mid = gps(2151, 0.0);
    assert_eq!(ev[0].epoch(mid).unwrap(), gps(2150, 604_799.5));
    assert_eq!(ev[1].epoch(mid).unwrap(), gps(2151, 0.5));
}

#[test]
fn pospac_event_export_and_eo_file() {
    let dir = tempfile::tempdir().unwrap();
    let export = "POS OUTPUT Utility\nCopyright (C) 1997-2008 by Applanix Corporation\nProject: test\n\
(time in Sec, distance in Meters, position in Meters, lat, long in Degrees, orientation angles and SD in Degrees, velocity in Meter/Sec, position SD in Meters)\n\
  TIME  DISTANCE  EASTING  NORTHING  ELLIPSOID HEIGHT  LATITUDE  LONGITUDE  ELLIPSOID HEIGHT  ROLL  PITCH  HEADING  EAST VEL  NORTH VEL  UP VEL  EAST SD  NORTH SD  HEIGHT SD  ROLL SD  PITCH SD  HEADING SD\n\
 400825.100  10.0  500000.0  4180000.0  6991.6  37.76  -119.02  6991.6  0.1  2.9  164.0  40.6  -102.6  0.0  0.02 0.02 0.03 0.005 0.005 0.01\n\
 400825.300  32.0  500008.0  4179979.0  6991.6  37.76  -119.02  6991.6  0.1  2.9  164.0  40.6  -102.6  0.0  0.02 0.02 0.03 0.005 0.005 0.01\n";
    let p = write(&dir, "mission_event1.txt", export);
    let ev = read_events(&p, EventFormat::Auto, None).unwrap();
    assert_eq!(ev.len(), 2);
    assert_eq!(ev[1].id, "2");
    assert_eq!(ev[1].time, EventTime::SecondsOfWeek(400_825.3));
    assert_eq!(ev[1].line, 7);

    let eo = "(position in Meters, orientation in Degrees, lat, long in Deg)\n\
ID\t#EVENT\tTIME(s)\tEASTING\tNORTHING\tELLIPSOID HEIGHT\tOMEGA\tPHI\tKAPPA\n\
IMG_0101\t3\t564155.65\t365324.63\t3096141.49\t2088.37\t-1.05\t0.32\t179.18\n";
    let p = write(&dir, "eo.txt", eo);
    let ev = read_events(&p, EventFormat::Auto, None).unwrap();
    assert_eq!(ev.len(), 1);
    assert_eq!(ev[0].id, "IMG_0101");
    assert_eq!(ev[0].time, EventTime::SecondsOfWeek(564_155.65));
}

#[test]
fn trigger_logs() {
    let dir = tempfile::tempdir().unwrap();
    // iXblue InsSynchro: UTC date + time of day + counter.
    let p = write(
        &dir,
        "sync.txt",
        "# InsSynchro version 3 export\r\n2021/03/22\t15:03:38.8000\t17\r\n",
    );
    let ev = read_events(&p, EventFormat::Auto, None).unwrap();
    assert_eq!(ev[0].id, "17");
    assert_eq!(ev[0].time, EventTime::Gps(gps(2150, 140_636.8)));
    // Logger PHOTO lines: Unix seconds.
    let p = write(
        &dir,
        "photo.log",
        "PHOTO 1616425418.8 18.6138 54.3709 44.8 10.0 1.0 0.5 1234.5\n",
    );
    let ev = read_events(&p, EventFormat::Auto, None).unwrap();
    assert!(
        (ev[0]
            .epoch(gps(2150, 0.0))
            .unwrap()
            .seconds_since(gps(2150, 140_636.8)))
        .abs()
            < 1e-6
    );
    // Plain list of times needs its scale.
    let p = write(&dir, "times.txt", "140636.8\n140637.8\n");
    let e = read_events(&p, EventFormat::Auto, None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("times.txt, line 1") && e.contains("--events-time-scale"),
        "{e}"
    );
    let ev = read_events(&p, EventFormat::Trigger, Some(TimeScale::GpsSow)).unwrap();
    assert_eq!(ev.len(), 2);
    assert_eq!(ev[1].id, "2");
}

#[test]
fn bad_event_files_name_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "image_id,t_gps_s\nA,1300000000\nA,1300000001\n",
            vec!["line 3", "field 'id'", "duplicate event id 'A'"],
        ),
        (
            "image_id,t_gps_s\nA,13OO\n",
            vec!["line 2", "field 't_gps_s'", "not a number"],
        ),
        (
            "image_id,t_gps_s\nA,\n",
            vec!["line 2", "field 't_gps_s'", "missing"],
        ),
        ("image_id,when\nA,1\n", vec!["line 1", "no time column"]),
        (
            "image_id,time,time_scale\nA,1,tai\n",
            vec!["line 2", "field 'time_scale'", "unknown time scale 'tai'"],
        ),
        (
            "image_id,gps_sow_s\nA,700000\n",
            vec!["line 2", "outside [0, 604800)"],
        ),
        ("image_id,t_gps_s\n", vec!["no exposure events"]),
        ("", vec!["no exposure events"]),
    ];
    for (k, (text, want)) in cases.iter().enumerate() {
        let name = format!("bad{k}.csv");
        let p = write(&dir, &name, text);
        let e = read_events(&p, EventFormat::Auto, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains(&name), "{e}");
        for w in want {
            assert!(e.contains(w), "expected '{w}' in: {e}");
        }
    }
}
