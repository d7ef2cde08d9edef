//! The survey logs engineers have, read against their own values:
//! - NMEA 0183: a real RMC + PTNTHPR log, and GGA/RMC/ZDA/PASHR logs written here with
//!   their checksums;
//! - RTKLIB `.pos` / `_events.pos` written by RTKLIB's rnx2rtkp (fixtures/rtklib/README.md):
//!   every layout against the lat/lon/height GPST file, time systems against each other.

use std::path::{Path, PathBuf};
use syncal::frames::GpsTime;
use syncal::io::nav::nmea;
use syncal::io::nav::{read_trajectory, TrajectoryFormat, TrajectoryInput};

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
    assert_eq!(log.date, Some((2010, 4, 24)));
    assert_eq!(log.epochs.len(), 3);
    let e = &log.epochs[0];
    assert_eq!(e.ns_of_day, (11 * 3600 + 27 * 60 + 23) * 1_000_000_000);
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

// ---------------------------------------------------------------- RTKLIB

fn rtklib(name: &str) -> syncal::trajectory::Trajectory {
    read_trajectory(
        &fixture(&format!("rtklib/{name}")),
        &TrajectoryInput::default(),
    )
    .unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Largest distance (m) between the positions of two trajectories with the same epochs.
fn max_distance_m(a: &syncal::trajectory::Trajectory, b: &syncal::trajectory::Trajectory) -> f64 {
    use syncal::frames::geodesy::geodetic_to_ecef;
    assert_eq!(a.len(), b.len());
    (0..a.len())
        .map(|i| {
            assert_eq!(a.epoch(i), b.epoch(i), "epoch {i}");
            (geodetic_to_ecef(&a.position[i]) - geodetic_to_ecef(&b.position[i])).norm()
        })
        .fold(0.0, f64::max)
}

#[test]
fn rtklib_pos_files_give_the_same_epochs_and_positions_in_every_layout() {
    let llh = rtklib("kin_gpst.pos");
    assert_eq!(llh.len(), 11);
    // First line: 2005/04/02 00:00:00.000 GPST = week 1316, SOW 518400 (no leap seconds).
    assert_eq!(
        llh.epoch(0),
        GpsTime::from_week_sow(1316, 518_400.0).unwrap()
    );
    assert_eq!(llh.epoch(10).seconds_since(llh.epoch(0)), 300.0);
    let p = llh.position[0];
    assert!((p.lat_rad.to_degrees() - 35.160872247).abs() < 1e-12);
    assert!((p.lon_rad.to_degrees() - 139.613829942).abs() < 1e-12);
    assert!((p.h_m - 70.6869).abs() < 1e-12);
    assert!(llh.velocity_ned_mps.is_none());
    assert!(
        llh.notes
            .iter()
            .any(|n| n.contains("fix (Q=1) 7, float (Q=2) 4")),
        "{:?}",
        llh.notes
    );
    // Week/SOW times: identical. Degrees-minutes-seconds: 1e-5″ ≈ 0.3 mm. ECEF and the
    // baselines from the header's base: RTKLIB rounds them to 0.1 mm.
    assert_eq!(max_distance_m(&llh, &rtklib("kin_tow.pos")), 0.0);
    let dms = max_distance_m(&llh, &rtklib("kin_dms.pos"));
    assert!(dms < 5e-4, "dms {dms}");
    let xyz = max_distance_m(&llh, &rtklib("kin_xyz.pos"));
    assert!(xyz < 5e-4, "xyz {xyz}");
    let enu = max_distance_m(&llh, &rtklib("kin_enu.pos"));
    assert!(enu < 5e-4, "enu {enu}");
}

#[test]
fn rtklib_utc_times_are_gps_times_minus_the_leap_seconds_and_unestimated_velocities_are_not_used() {
    let utc = rtklib("kin_utc_vel.pos");
    let gpst = rtklib("kin_gpst_vel_comma.pos");
    // 2005: GPS − UTC = 13 s; the UTC file prints 2005/04/01 23:59:47 for 00:00:00 GPST.
    assert_eq!(max_distance_m(&utc, &gpst), 0.0);
    assert_eq!(
        utc.epoch(0),
        GpsTime::from_week_sow(1316, 518_400.0).unwrap()
    );
    for t in [&utc, &gpst] {
        assert!(
            t.velocity_ned_mps.is_none(),
            "velocities of σ 10–300 m/s must not be used"
        );
        assert!(
            t.notes
                .iter()
                .any(|n| n.contains("velocities are not used")),
            "{:?}",
            t.notes
        );
    }
}

#[test]
fn rtklib_velocities_with_small_sigmas_are_the_logs_in_ned() {
    // RTKLIB's lat/lon/height layout with velocities (values written here).
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("vel.pos");
    let mut text = String::from("% (lat/lon/height=WGS84/ellipsoidal,Q=1:fix,2:float,3:sbas,4:dgps,5:single,6:ppp,ns=# of satellites)\n%  GPST          latitude(deg) longitude(deg)  height(m)   Q  ns   sdn(m)   sde(m)   sdu(m)  sdne(m)  sdeu(m)  sdun(m) age(s)  ratio    vn(m/s)    ve(m/s)    vu(m/s)      sdvn     sdve     sdvu    sdvne    sdveu    sdvun\n");
    for k in 0..5 {
        text += &format!(
            "2100 {:.3}   45.000000000   {:.9}   500.0000   1  12   0.0100   0.0100   0.0200   0.0000   0.0000   0.0000   0.00  999.9   1.00000   50.00000   -2.00000   0.01000  0.01000  0.02000  0.00000  0.00000  0.00000\n",
            1000.0 + 0.2 * k as f64,
            7.0 + 0.2 * k as f64 * 50.0 / (6_388_838.0 * 45f64.to_radians().cos()) * 57.29577951308232
        );
    }
    std::fs::write(&p, text).unwrap();
    let t = read_trajectory(&p, &TrajectoryInput::default()).unwrap();
    let v = t.velocity_ned_mps.as_ref().expect("velocities used");
    assert_eq!(
        v[2],
        nalgebra::Vector3::new(1.0, 50.0, 2.0),
        "vu −2 m/s (sinking) is vd +2"
    );
    assert_eq!(t.velocity_source, Some(syncal::trajectory::Source::Log));
}

#[test]
fn rtklib_keep_q_drops_other_qualities_and_refusals_name_their_place() {
    let fix = read_trajectory(
        &fixture("rtklib/kin_gpst.pos"),
        &TrajectoryInput {
            keep_q: vec![1],
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(fix.len(), 7);
    assert!(fix
        .notes
        .iter()
        .any(|n| n.contains("4 epochs of other qualities dropped")));
    let geodetic = read_trajectory(
        &fixture("rtklib/kin_geodetic.pos"),
        &TrajectoryInput::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        geodetic.contains("kin_geodetic.pos, line 9")
            && geodetic.contains("out-height=ellipsoidal"),
        "{geodetic}"
    );
    let dir = tempfile::tempdir().unwrap();
    let src = std::fs::read_to_string(fixture("rtklib/kin_gpst.pos")).unwrap();
    let cases = [
        (
            src.replace("2005/04/02 00:01:30.000", "2005/04/02 00:61:30.000"),
            "line 14",
            "time",
        ),
        (
            src.replace("  70.0215   2   7", "  70.0215"),
            "line 14",
            "fields",
        ),
        (src.replace("  70.0215 ", "  7O.0215 "), "line 14", "height"),
        (
            // Without its column line the file is read as a headerless LLH; its first
            // epoch cut to 14 fields is then not one.
            src.lines()
                .filter(|l| !l.starts_with("%  GPST"))
                .collect::<Vec<_>>()
                .join("\n")
                .replace("  70.6869   2   7", "  70.6869   2"),
            "line 10",
            "no RTKLIB column header",
        ),
    ];
    for (k, (text, place, what)) in cases.iter().enumerate() {
        let p = dir.path().join(format!("bad{k}.pos"));
        std::fs::write(&p, text).unwrap();
        let format = if what.starts_with("no RTKLIB") {
            TrajectoryFormat::Rtklib
        } else {
            TrajectoryFormat::Auto
        };
        let e = read_trajectory(
            &p,
            &TrajectoryInput {
                format,
                ..Default::default()
            },
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains(&format!("bad{k}.pos")) && e.contains(place) && e.contains(what),
            "case {k}: {e}"
        );
    }
}

/// An epoch as (time, lat lon h, Q, σ's).
type Epoch = (GpsTime, [f64; 3], u8, Option<[f64; 3]>);

/// The epochs of a solution file and its notes, for comparing layouts.
fn pos_epochs(name: &str) -> (Vec<Epoch>, Vec<String>) {
    let p = fixture(&format!("rtklib/{name}"));
    let f = syncal::io::nav::rtklib::parse(&std::fs::read_to_string(&p).unwrap(), &p)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let e = f
        .epochs
        .iter()
        .map(|e| {
            let g = e.position;
            (
                e.time,
                [g.lat_rad.to_degrees(), g.lon_rad.to_degrees(), g.h_m],
                e.q,
                e.sd_neu_m,
            )
        })
        .collect();
    (e, f.notes)
}

#[test]
fn headerless_emlid_llh_equals_the_headed_pos_of_the_same_rtklib_run() {
    // fixtures/rtklib: one rnx2rtkp run written with the full header, with out-outhead=off
    // (column line only), and as Emlid's headerless .LLH (CRLF) in both time forms.
    let (headed, notes) = pos_epochs("llh_run_headed.pos");
    assert_eq!(headed.len(), 11);
    assert!(notes.is_empty(), "{notes:?}");
    let (off, off_notes) = pos_epochs("llh_run_outhead_off.pos");
    assert_eq!(off, headed);
    assert!(off_notes
        .iter()
        .any(|n| n.contains("heights taken as ellipsoidal")));
    for name in ["emlid_gpst.LLH", "emlid_tow.LLH"] {
        let (e, notes) = pos_epochs(name);
        assert_eq!(e, headed, "{name}");
        assert!(
            notes
                .iter()
                .any(|n| n.contains("no header") && n.contains("taken as GPST")),
            "{name}: {notes:?}"
        );
    }
    // Hand-worked first line: 2005/04/02 (a Saturday) 00:00:00 GPST is week 1316,
    // 6 × 86400 s into it; lat/lon/h and Q as written.
    let (t, llh, q, sd) = headed[0];
    assert_eq!(t, GpsTime::from_week_sow(1316, 518_400.0).unwrap());
    assert_eq!(llh, [35.160874407, 139.613835436, 70.9880]);
    assert_eq!((q, sd), (2, Some([1.5867, 1.2230, 3.6707])));
    // LF line ends read the same, and detection needs no name: `info` and --format rtklib.
    let d = tempfile::tempdir().unwrap();
    let lf = d.path().join("rover");
    let text = std::fs::read_to_string(fixture("rtklib/emlid_gpst.LLH")).unwrap();
    assert!(text.contains("\r\n"));
    std::fs::write(&lf, text.replace("\r\n", "\n")).unwrap();
    for format in [TrajectoryFormat::Auto, TrajectoryFormat::Rtklib] {
        let t = read_trajectory(
            &lf,
            &TrajectoryInput {
                format,
                keep_q: vec![1],
                ..Default::default()
            },
        )
        .unwrap();
        let fixes = headed.iter().filter(|e| e.2 == 1).count();
        assert_eq!(t.len(), fixes);
        assert!(t.notes.iter().any(|n| n.contains("taken as GPST")));
    }
    let info = std::process::Command::new(env!("CARGO_BIN_EXE_syncal"))
        .args(["info", fixture("rtklib/emlid_gpst.LLH").to_str().unwrap()])
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&info.stdout);
    assert!(
        info.status.success(),
        "{}",
        String::from_utf8_lossy(&info.stderr)
    );
    assert!(
        said.contains("format: rtklib") && said.contains("records: 11"),
        "{said}"
    );
    assert!(said.contains("taken as GPST"), "{said}");
}

#[test]
fn an_llh_line_with_a_field_missing_is_named_by_its_line() {
    let d = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(fixture("rtklib/emlid_gpst.LLH")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    // The 5th epoch loses its ratio: 14 fields.
    let cut = lines[4].rsplit_once(' ').unwrap().0.trim_end().to_string();
    lines[4] = cut;
    let p = d.path().join("rover.LLH");
    std::fs::write(&p, lines.join("\r\n")).unwrap();
    let e = read_trajectory(&p, &TrajectoryInput::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("rover.LLH, line 5") && e.contains("14 fields") && e.contains("15"),
        "{e}"
    );
}

#[test]
fn rtklib_events_pos_gives_one_event_per_mark_at_its_gps_time() {
    use syncal::ingest::event::EventTime;
    use syncal::io::events::{read_events, EventFormat};
    let events = read_events(&fixture("rtklib/ev_events.pos"), EventFormat::Auto, None).unwrap();
    let times: Vec<_> = events.iter().map(|e| (e.id.clone(), e.time)).collect();
    assert_eq!(
        times,
        vec![
            (
                "1".to_string(),
                EventTime::Gps(GpsTime::from_week_sow(1316, 518_441.25).unwrap())
            ),
            (
                "2".to_string(),
                EventTime::Gps(GpsTime::from_week_sow(1316, 518_624.0).unwrap())
            ),
        ]
    );
}

// ---------------------------------------------------------------- NovAtel ASCII

fn novatel(name: &str) -> PathBuf {
    fixture(&format!("novatel_ascii/{name}"))
}

#[test]
fn novatel_ascii_inspvasa_agrees_with_the_drivers_mcap_of_the_same_capture() {
    let ascii = read_trajectory(&novatel("bestpos.asc"), &TrajectoryInput::default()).unwrap();
    let mcap = read_trajectory(
        &fixture("mcap/novatel/novatel_bestpos.mcap"),
        &TrajectoryInput::default(),
    )
    .unwrap();
    // 10 INSPVASA, the first two INS_ALIGNING (no solution): 8, at 1 Hz from SOW 506712.
    assert_eq!(ascii.len(), 8);
    assert_eq!(
        ascii.epoch(0),
        GpsTime::from_week_sow(2134, 506_712.0).unwrap()
    );
    assert!(ascii
        .notes
        .iter()
        .any(|n| n.contains("2 records skipped: INSPVA INS_ALIGNING")));
    let mut matched = 0;
    for i in 0..ascii.len() {
        let Some(j) = (0..mcap.len()).find(|&j| mcap.epoch(j) == ascii.epoch(i)) else {
            continue;
        };
        matched += 1;
        let (a, b) = (ascii.position[i], mcap.position[j]);
        assert!(
            (a.lat_rad - b.lat_rad).abs() < 1e-13 && (a.h_m - b.h_m).abs() < 1e-4,
            "epoch {i}"
        );
        let (va, vb) = (
            ascii.velocity_ned_mps.as_ref().unwrap()[i],
            mcap.velocity_ned_mps.as_ref().unwrap()[j],
        );
        assert!((va - vb).norm() < 1e-4, "velocity {i}: {va} vs {vb}");
        let (ha, hb) = (
            ascii.attitude.as_ref().unwrap()[i],
            mcap.attitude.as_ref().unwrap()[j],
        );
        for (x, y) in [
            (ha.heading_rad, hb.heading_rad),
            (ha.pitch_rad, hb.pitch_rad),
            (ha.roll_rad, hb.roll_rad),
        ] {
            assert!((x - y).abs() < 1e-8, "attitude {i}: {x} vs {y}");
        }
    }
    assert_eq!(matched, 8, "every ASCII epoch is one of the driver's");
    // Azimuth 90.001352967° → heading; INSPVASA line of SOW 506712.
    assert!(
        (ascii.attitude.as_ref().unwrap()[0].heading_rad.to_degrees() - 90.001352967).abs() < 1e-9
    );
}

#[test]
fn novatel_inspvaxa_heights_plus_undulation_are_the_inspvasa_ellipsoidal_heights() {
    let text = std::fs::read_to_string(novatel("ins2.asc")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let only = |kind: &str| {
        let p = dir.path().join(format!("{kind}.asc"));
        std::fs::write(
            &p,
            text.lines()
                .filter(|l| l.starts_with(kind))
                .collect::<Vec<_>>()
                .join("\n"),
        )
        .unwrap();
        read_trajectory(&p, &TrajectoryInput::default()).unwrap()
    };
    let (x, s) = (only("#INSPVAXA"), only("%INSPVASA"));
    assert_eq!(x.len(), 3);
    assert!(x.notes[0].contains("INSPVAX records"), "{:?}", x.notes);
    assert_eq!(
        max_distance_m(&x, &s),
        0.0,
        "same epochs, h = MSL height + undulation"
    );
    // Both kinds in one file: the INS kind with the most records, ties to INSPVAS.
    let both = read_trajectory(&novatel("ins2.asc"), &TrajectoryInput::default()).unwrap();
    assert!(both.notes[0].contains("INSPVA records"), "{:?}", both.notes);
}

#[test]
fn novatel_lines_with_a_wrong_crc_are_dropped_and_counted() {
    let text = std::fs::read_to_string(novatel("ins1.asc")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let pva: Vec<usize> = (0..lines.len())
        .filter(|&i| lines[i].starts_with("%INSPVASA"))
        .collect();
    // Two consecutive INSPVASA lines: one to break, the next to make non-numeric.
    let k = *pva.iter().find(|&&i| pva.contains(&(i + 1))).unwrap();
    lines[k] = lines[k].replacen("51.150438", "51.150439", 1);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.asc");
    std::fs::write(&p, lines.join("\n")).unwrap();
    let good = read_trajectory(&novatel("ins1.asc"), &TrajectoryInput::default()).unwrap();
    let bad = read_trajectory(&p, &TrajectoryInput::default()).unwrap();
    assert_eq!(bad.len(), good.len() - 1);
    let note = format!(
        "1 NovAtel log lines with a wrong or missing CRC dropped (first: line {})",
        k + 1
    );
    assert!(
        bad.notes.iter().any(|n| n.contains(&note)),
        "{:?}",
        bad.notes
    );
    // A field that is not a number, CRC made right: refused at its line and field.
    let body = lines[k + 1].replacen("51.15", "5x.15", 1);
    let data = &body[1..body.rfind('*').unwrap()];
    let crc = syncal::io::nav::novatel::crc32(data.as_bytes());
    lines[k + 1] = format!("%{data}*{crc:08x}");
    std::fs::write(&p, lines.join("\n")).unwrap();
    let e = read_trajectory(&p, &TrajectoryInput::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&format!("bad.asc, line {}", k + 2)) && e.contains("latitude"),
        "{e}"
    );
}

#[test]
fn novatel_mark_logs_are_events_at_gps_time() {
    use syncal::ingest::event::EventTime;
    use syncal::io::events::{read_events, EventFormat};
    let with_crc = |body: &str| {
        format!(
            "#{body}*{:08x}",
            syncal::io::nav::novatel::crc32(body.as_bytes())
        )
    };
    // A real MARK1PVAA line (a public logger's receiver output; its CRC checks) and two
    // MARKTIMEA lines written here after the OEM7 reference: GPS time = seconds − offset.
    let pva = "#MARK1PVAA,USB1,0,92.0,EXACT,1753,238273.050,00000000,0000,470;1753,238273.050000025,37.856359728,-122.494864165,110.390118713,16.041177523,-24.789919285,-1.752024973,-3.954175540,4.393638450,32.292000751,INS_SOLUTION_GOOD*016857cc";
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("marks.asc");
    let t1 = with_crc("MARKTIMEA,COM1,0,77.5,FINESTEERING,2100,1000.000,02000000,292e,32768;2100,1000.125000000,0.000000020,0.000000010,-18.00000000,VALID");
    let t2 = with_crc("MARKTIMEA,COM1,0,77.5,FINESTEERING,2100,1001.000,02000000,292e,32768;2100,1001.375000000,-0.000000030,0.000000010,-18.00000000,VALID");
    std::fs::write(&p, format!("{t1}\n{t2}\n")).unwrap();
    let ev = read_events(&p, EventFormat::Auto, None).unwrap();
    assert_eq!(ev.len(), 2);
    assert_eq!(
        ev[0].time,
        EventTime::Gps(
            GpsTime::from_ns(GpsTime::from_week_sow(2100, 1000.125).unwrap().ns() - 20).unwrap()
        )
    );
    assert_eq!(
        ev[1].time,
        EventTime::Gps(
            GpsTime::from_ns(GpsTime::from_week_sow(2100, 1001.375).unwrap().ns() + 30).unwrap()
        )
    );
    // PVA marks are preferred to TIME marks of the same port.
    std::fs::write(&p, format!("{t1}\n{pva}\n{t2}\n")).unwrap();
    let ev = read_events(&p, EventFormat::Novatel, None).unwrap();
    assert_eq!(ev.len(), 1);
    assert_eq!(
        ev[0].time,
        EventTime::Gps(
            GpsTime::from_ns(GpsTime::from_week_sow(1753, 238_273.05).unwrap().ns() + 25).unwrap()
        )
    );
    assert_eq!(ev[0].line, 2);
    // A mark with a wrong CRC is refused: dropping it would renumber the later events.
    std::fs::write(
        &p,
        format!("{t1}\n{}\n", t2.replace("1001.375", "1001.376")),
    )
    .unwrap();
    let e = read_events(&p, EventFormat::Novatel, None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("marks.asc, line 2") && e.contains("renumber"),
        "{e}"
    );
}

// ---------------------------------------------------------------- KITTI oxts

/// KITTI raw 2011_09_26_drive_0001, oxts frame 0 (the devkit's 30 values, as published).
const KITTI_FRAME0: &str = "49.015003823272 8.4342971002335 116.43032836914 0.035752 0.00903 -2.6087069803847 -6.811441479104 -11.275641809511 13.172716663769 -0.12475264293164 -0.032919903047354 -0.44519814607457 0.042957369847256 10.209865300506 -0.34030092211055 -0.31686915378551 10.209117821189 0.0090951755733632 -0.023140741253985 -0.017909034508194 0.0089018002187228 -0.022495299354602 -0.018809330937153 0.027658633371879 0.012727922061358 4 11 6 6 6";

/// An oxts folder: the real frame 0, then frames moving on at its velocity (10 Hz).
fn kitti_folder(dir: &Path, frames: usize) -> PathBuf {
    let oxts = dir.join("2011_09_26_drive_0001_sync").join("oxts");
    std::fs::create_dir_all(oxts.join("data")).unwrap();
    let v0: Vec<f64> = KITTI_FRAME0
        .split(' ')
        .map(|t| t.parse().unwrap())
        .collect();
    let mut stamps = String::new();
    for k in 0..frames {
        let dt = 0.1 * k as f64;
        let mut v = v0.clone();
        v[0] = v0[0] + (v0[6] * dt / 6_366_000.0).to_degrees();
        v[1] = v0[1] + (v0[7] * dt / (6_389_000.0 * v0[0].to_radians().cos())).to_degrees();
        let line = if k == 0 {
            KITTI_FRAME0.to_string()
        } else {
            v.iter()
                .map(|x| format!("{x:.12}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        std::fs::write(oxts.join("data").join(format!("{k:010}.txt")), line + "\n").unwrap();
        stamps += &format!("2011-09-26 13:02:{:012.9}\n", 25.964389445 + dt);
    }
    std::fs::write(oxts.join("timestamps.txt"), stamps).unwrap();
    oxts.parent().unwrap().to_path_buf()
}

#[test]
fn kitti_oxts_frames_give_gps_times_ellipsoidal_heights_and_our_angle_conventions() {
    let dir = tempfile::tempdir().unwrap();
    let drive = kitti_folder(dir.path(), 20);
    let input = TrajectoryInput {
        undulation_m: Some(47.6),
        ..Default::default()
    };
    let t = read_trajectory(&drive, &input).unwrap();
    assert_eq!(t.len(), 20);
    // 2011-09-26 13:02:25.964389445 UTC + 15 leap seconds.
    let utc0 = 1_317_042_145_i64 * 1_000_000_000 + 964_389_445;
    assert_eq!(t.epoch(0), GpsTime::from_unix_ns(utc0).unwrap());
    assert_eq!(t.epoch(0).to_unix_ns(), utc0);
    assert!((t.position[0].h_m - (116.43032836914 + 47.6)).abs() < 1e-9);
    // yaw −2.6087 rad (CCW from east) is a heading of 239.47°; the velocity's track is
    // atan2(ve, vn) = 238.87°: the car drives where it points.
    let a = t.attitude.as_ref().unwrap()[0];
    let heading = a.heading_rad.to_degrees().rem_euclid(360.0);
    assert!((heading - (90.0 + 2.6087069803847_f64.to_degrees())).abs() < 1e-9);
    let track = (-11.275641809511_f64)
        .atan2(-6.811441479104)
        .to_degrees()
        .rem_euclid(360.0);
    assert!(
        (heading - track).abs() < 1.0,
        "heading {heading} track {track}"
    );
    assert!((a.pitch_rad + 0.00903).abs() < 1e-15 && (a.roll_rad - 0.035752).abs() < 1e-15);
    let v = t.velocity_ned_mps.as_ref().unwrap()[0];
    assert_eq!(
        v,
        nalgebra::Vector3::new(-6.811441479104, -11.275641809511, 0.032919903047354)
    );
    let w = t.gyro_radps.as_ref().unwrap()[0];
    assert_eq!(
        w,
        nalgebra::Vector3::new(0.0090951755733632, 0.023140741253985, 0.017909034508194)
    );
    // The frames move at the logged velocity: the plausibility checks find nothing.
    let f = syncal::trajectory::plausibility::check(&t, 1.0);
    assert!(f.is_empty(), "{f:?}");
}

#[test]
fn kitti_oxts_needs_an_undulation_and_names_a_bad_frame() {
    let dir = tempfile::tempdir().unwrap();
    let drive = kitti_folder(dir.path(), 5);
    let e = read_trajectory(&drive, &TrajectoryInput::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("--undulation-m"), "{e}");
    let bad = drive.join("oxts/data/0000000003.txt");
    let text = std::fs::read_to_string(&bad)
        .unwrap()
        .replacen(' ', " x", 1);
    std::fs::write(&bad, text).unwrap();
    let input = TrajectoryInput {
        undulation_m: Some(0.0),
        ..Default::default()
    };
    let e = read_trajectory(&drive, &input).unwrap_err().to_string();
    assert!(
        e.contains("0000000003.txt, line 1") && e.contains("'lon'"),
        "{e}"
    );
    let e = read_trajectory(dir.path(), &input).unwrap_err().to_string();
    assert!(e.contains("a folder, not a log"), "{e}");
}

// ---------------------------------------------------------------- u-blox NAV-PVT in MCAP

#[test]
fn ublox_nav_pvt_in_mcap_gives_gps_time_of_week_positions_and_ned_velocities() {
    let t = read_trajectory(
        &fixture("mcap/ublox/ublox_cdr_zstd.mcap"),
        &TrajectoryInput::default(),
    )
    .unwrap();
    assert!(
        t.notes
            .iter()
            .any(|n| n.contains("position ← topic '/gps/navpvt'")),
        "{:?}",
        t.notes
    );
    // The oracle: raw NAV-PVT integers decoded by another tool (every 5th message).
    let text = std::fs::read_to_string(fixture("mcap/ublox/gps_navpvt_every5.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let mut checked = 0;
    for l in lines {
        let f: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        // Week 2150: 2021-03-22 is its Monday.
        let epoch = GpsTime::from_week_sow(2150, f[col("iTOW")] / 1000.0).unwrap();
        let Some(i) = (0..t.len()).find(|&i| t.epoch(i) == epoch) else {
            continue;
        };
        let p = t.position[i];
        assert!((p.lat_rad.to_degrees() - f[col("lat")] * 1e-7).abs() < 1e-12);
        assert!((p.lon_rad.to_degrees() - f[col("lon")] * 1e-7).abs() < 1e-12);
        assert!((p.h_m - f[col("height")] * 1e-3).abs() < 1e-9);
        let v = t.velocity_ned_mps.as_ref().unwrap()[i];
        let want = nalgebra::Vector3::new(f[col("velN")], f[col("velE")], f[col("velD")]) * 1e-3;
        assert!((v - want).norm() < 1e-12, "{v} vs {want}");
        checked += 1;
    }
    assert!(checked > 600, "{checked} oracle rows matched");
}
