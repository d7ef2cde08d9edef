//! NMEA 0183 logs: a real RMC + PTNTHPR log, and GGA/RMC/ZDA/PASHR logs written here with
//! their checksums, against the values in the sentences.

use std::path::{Path, PathBuf};
use syncal::frames::GpsTime;
use syncal::io::nmea;
use syncal::io::trajectory::{read_trajectory, TrajectoryFormat, TrajectoryInput};

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(rel)
}

/// `$body*hh` with the XOR checksum.
fn sentence(body: &str) -> String {
    let x = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{x:02X}")
}

#[test]
fn the_real_rmc_and_ptnthpr_log_gives_its_epochs_and_is_refused_without_heights() {
    let path = fixture("nmea/Geotag2.log");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(nmea::is_nmea(&text));
    let log = nmea::parse(&text, &path).unwrap();
    assert_eq!(log.date, chrono::NaiveDate::from_ymd_opt(2010, 4, 24));
    assert_eq!(log.epochs.len(), 3);
    let e = &log.epochs[0];
    assert_eq!(e.seconds_of_day, 11.0 * 3600.0 + 27.0 * 60.0 + 23.0);
    assert!((e.lat_deg.unwrap() - (50.0 + 40.3182 / 60.0)).abs() < 1e-12);
    assert!((e.lon_deg.unwrap() - (5.0 + 5.9469 / 60.0)).abs() < 1e-12);
    // Its PTNTHPR lines were edited by hand without their checksums (ExifTool does not
    // check them): every one fails, and is dropped and counted, not trusted.
    assert!(log.epochs.iter().all(|e| e.hpr_deg.is_none()));
    assert!(
        log.notes.iter().any(
            |n| n.contains("4 sentence(s) with a wrong checksum dropped (the first at line 1)")
        ),
        "{:?}",
        log.notes
    );
    // With their checksums repaired, the PTNTHPR after each RMC belongs to it; the first,
    // before any time, is dropped.
    let repaired: String = text
        .lines()
        .map(|l| {
            let body = l[1..].rsplit_once('*').unwrap().0;
            sentence(body) + "\n"
        })
        .collect();
    let log = nmea::parse(&repaired, &path).unwrap();
    assert_eq!(log.epochs[0].hpr_deg, Some([253.9, -2.2, -10.7]));
    assert_eq!(log.epochs[2].hpr_deg, Some([254.3, -3.7, -5.5]));
    assert!(
        log.notes.iter().any(|n| n.contains("1 PTNTHPR")),
        "{:?}",
        log.notes
    );
    // RMC has no height: the trajectory is refused at the first epoch, not given h = 0.
    let e = read_trajectory(&path, &TrajectoryInput::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("Geotag2.log, line 2: field 'height'") && e.contains("RMC carries none"),
        "{e}"
    );
}

#[test]
fn gga_rmc_zda_and_pashr_give_positions_heights_gps_times_and_attitudes() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = String::new();
    for (k, t) in ["235959.50", "000000.00", "000000.50"].iter().enumerate() {
        let lat = format!("4807.{:04}", 38 + k);
        s += &(sentence(&format!("GPZDA,{t},31,12,2019,00,00")) + "\n");
        s += &(sentence(&format!(
            "GNGGA,{t},{lat},N,01131.000,E,4,12,0.9,545.4,M,46.9,M,,"
        )) + "\n");
        s += &(sentence("GPVTG,054.7,T,034.4,M,005.5,N,010.2,K") + "\n");
        s += &(sentence(&format!("GPHDT,{}.0,T", 10 + k)) + "\n");
        s += &(sentence(&format!(
            "PASHR,{t},{}.50,T,-1.25,2.50,0.00,0.01,0.01,0.02,1,1",
            10 + k
        )) + "\n");
    }
    let p = dir.path().join("log.nmea");
    std::fs::write(&p, &s).unwrap();
    assert_eq!(
        TrajectoryFormat::Auto.resolve(&p).unwrap(),
        TrajectoryFormat::Nmea
    );
    let t = read_trajectory(&p, &TrajectoryInput::default()).unwrap();
    assert_eq!(t.len(), 3);
    // 2019-12-31 23:59:59.5 UTC = GPS + 18 s; the next two cross midnight.
    let want = GpsTime::parse_utc_iso("2019-12-31T23:59:59.5Z").unwrap();
    assert_eq!(t.t_ref, want);
    assert!(
        (t.t_s[1] - 0.5).abs() < 1e-9 && (t.t_s[2] - 1.0).abs() < 1e-9,
        "{:?}",
        t.t_s
    );
    let p0 = t.position[0];
    assert!((p0.lat_rad.to_degrees() - (48.0 + 7.0038 / 60.0)).abs() < 1e-12);
    assert!((p0.lon_rad.to_degrees() - (11.0 + 31.0 / 60.0)).abs() < 1e-12);
    assert!((p0.h_m - (545.4 + 46.9)).abs() < 1e-9, "{}", p0.h_m);
    let a = t.attitude.as_ref().unwrap()[2];
    assert!((a.heading_rad.to_degrees() - 12.5).abs() < 1e-9);
    assert!(
        (a.pitch_rad.to_degrees() - 2.5).abs() < 1e-9
            && (a.roll_rad.to_degrees() + 1.25).abs() < 1e-9
    );
    assert!(t.notes.iter().any(|n| n.contains("VTG")) && t.notes.iter().any(|n| n.contains("HDT")));
    // An epoch's place is its first sentence (here the ZDA).
    assert_eq!(
        t.location(1).to_string(),
        format!("{}, line 6", p.display())
    );

    // A corrupted sentence: its line and the checksum.
    let bad = s.replacen("545.4", "555.4", 1);
    std::fs::write(&p, bad).unwrap();
    let t = read_trajectory(&p, &TrajectoryInput::default()).unwrap();
    assert_eq!(t.len(), 2, "the corrupted GGA's epoch has no position left");
    assert!(
        t.notes.iter().any(
            |n| n.contains("1 sentence(s) with a wrong checksum dropped (the first at line 2)")
        ),
        "{:?}",
        t.notes
    );
    // Times of day without any date.
    let nodate: String = s
        .lines()
        .filter(|l| !l.contains("ZDA"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(&p, nodate).unwrap();
    let e = read_trajectory(&p, &TrajectoryInput::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("without a date") && e.contains("GGA ×3"), "{e}");
}
