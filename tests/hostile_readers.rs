//! Hostile inputs, part 2 (issue 46), through the binary: each defect of the mutation campaign
//! over the AT/SfM readers, geoid grids and survey logs as a small file. Each must end in one
//! clear error (exit 2) naming the file and its line or field — never a panic, never an abort.

mod common;

use common::{fixture, refused, s, syncal};
use std::path::{Path, PathBuf};
use std::process::Output;

/// `n` nested elements inside `<root>`, starting on line 3.
fn nested_xml(root: &str, n: usize) -> String {
    format!(
        "<?xml version=\"1.0\" ?>\n<{root}>\n{}{}\n</{root}>\n",
        "<x>".repeat(n),
        "</x>".repeat(n)
    )
}

#[test]
fn deeply_nested_xml_is_refused_at_its_line_in_micmac_and_metashape_files() {
    let d = tempfile::tempdir().unwrap();
    let ex = fixture("example-project");
    let mm = d.path().join("mm");
    std::fs::create_dir_all(&mm).unwrap();
    let points = mm.join("Ground-Pts3D.xml");
    std::fs::write(&points, nested_xml("DicoAppuisFlottant", 20_000)).unwrap();
    let o = syncal(&[
        "import",
        "micmac",
        s(&fixture("micmac/Ori-Ground_mm3d")),
        "--exposures",
        s(&ex.join("exposures.csv")),
        "--pixel-mm",
        "0.0048",
        "--micmac-points",
        s(&points),
        "--micmac-measures",
        s(&fixture("micmac/GroundMeasure.xml")),
        "-o",
        s(&d.path().join("out")),
    ]);
    refused(&o, &["Ground-Pts3D.xml, line 3", "256"]);
    let cameras = d.path().join("cameras.xml");
    std::fs::write(&cameras, nested_xml("document", 30_000)).unwrap();
    let o = syncal(&[
        "import",
        "metashape",
        s(&cameras),
        "--exposures",
        s(&ex.join("exposures.csv")),
        "--crs",
        "EPSG:4326",
        "-o",
        s(&d.path().join("out2")),
    ]);
    refused(&o, &["cameras.xml, line 3", "nested"]);
    assert!(!d.path().join("out").exists() && !d.path().join("out2").exists());
}

#[test]
fn an_isg_grid_whose_declared_size_overflows_is_refused_by_its_header_field() {
    let d = tempfile::tempdir().unwrap();
    let isg = d.path().join("geoid.isg");
    std::fs::write(
        &isg,
        "begin_of_head ================================================\nmodel name : x\nlat_min = 45.0\nlat_max = 46.5\nlon_min = 8.0\nlon_max = 10.0\ndelta_lat = 0.5\ndelta_lon = 0.5\nnrows = 4294967296\nncols = 4294967296\nnodata = -9999.0000\nISG format = 1.0\nend_of_head ==================================================\n",
    )
    .unwrap();
    let gcps = d.path().join("gcps.csv");
    std::fs::write(&gcps, "id,e,n,h\nG1,512568.7,5004069.8,100.0\n").unwrap();
    let o = syncal(&[
        "points",
        "--gcps",
        s(&gcps),
        "--crs",
        "EPSG:32632",
        "--heights",
        "orthometric",
        "--geoid",
        s(&isg),
        "--origin",
        "45.19,9.16,147",
        "-o",
        s(&d.path().join("p.csv")),
    ]);
    let at = std::fs::read_to_string(&isg)
        .unwrap()
        .find("nrows")
        .unwrap();
    refused(
        &o,
        &[
            "geoid.isg",
            &format!("byte {at}"),
            "field 'nrows'",
            "4294967296",
        ],
    );
    assert!(!d.path().join("p.csv").exists());
}

#[test]
fn text_with_multibyte_characters_where_ascii_is_expected_is_an_error_not_a_panic() {
    let d = tempfile::tempdir().unwrap();
    // A sentence type cut through 'é' (bytes 5..7): detection slices bytes, not text.
    let z = d.path().join("z.nmea");
    std::fs::write(&z, "$GPGG\u{e9},1\n").unwrap();
    let o = syncal(&["info", s(&z)]);
    refused(&o, &["z.nmea"]);
    // A latitude field whose degree digits end inside a multi-byte character.
    let rmc = d.path().join("rmc.nmea");
    let body = "GPRMC,120000.00,A,4\u{e9}07.038,N,01131.000,E,0.0,0.0,010120,,,A";
    let sum = body.bytes().fold(0u8, |a, b| a ^ b);
    std::fs::write(&rmc, format!("${body}*{sum:02X}\n")).unwrap();
    let o = syncal(&["info", s(&rmc), "--format", "nmea"]);
    refused(&o, &["rmc.nmea, line 1", "lat"]);
}

#[test]
fn a_point_given_twice_is_named_with_both_files_and_lines() {
    let d = tempfile::tempdir().unwrap();
    let gcps = d.path().join("gcps.csv");
    let checks = d.path().join("checks.csv");
    std::fs::write(
        &gcps,
        "id,e,n,h\nG1,512568.7,5004069.8,100.0\nCP001,512600.0,5004100.0,101.0\n",
    )
    .unwrap();
    std::fs::write(
        &checks,
        "id,e,n,h\n# surveyed twice\nCP001,512600.1,5004100.1,101.1\n",
    )
    .unwrap();
    let o = points_utm(
        &gcps,
        &d.path().join("p.csv"),
        &["--checkpoints", s(&checks)],
    );
    refused(
        &o,
        &["checks.csv, line 3", "'CP001'", "gcps.csv line 3", "check"],
    );
}

/// `syncal points --gcps GCPS --sigma-m … --crs EPSG:32632 --origin … -o OUT` and more args.
fn points_utm(gcps: &Path, out: &Path, more: &[&str]) -> Output {
    let mut args = vec![
        "points",
        "--gcps",
        s(gcps),
        "--sigma-m",
        "0.02,0.02,0.03",
        "--crs",
        "EPSG:32632",
        "--origin",
        "45.19,9.16,147",
        "-o",
        s(out),
    ];
    args.extend(more);
    syncal(&args)
}

#[test]
fn a_gcp_file_with_cr_line_ends_is_read_and_a_header_only_file_is_named() {
    let d = tempfile::tempdir().unwrap();
    let gcps = d.path().join("gcps.csv");
    std::fs::write(
        &gcps,
        "id,e,n,h\rG1,512568.7,5004069.8,100.0\rG2,513568.7,5004569.8,100.0\r",
    )
    .unwrap();
    let out = d.path().join("p.csv");
    let o = points_utm(&gcps, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let p = syncal::io::project::tables::read_points(&out).unwrap();
    assert_eq!(
        p.iter().map(|p| p.point_id.as_str()).collect::<Vec<_>>(),
        ["G1", "G2"]
    );
    // The same points as with LF line ends.
    let lf = d.path().join("lf.csv");
    std::fs::write(
        &lf,
        std::fs::read_to_string(&gcps).unwrap().replace('\r', "\n"),
    )
    .unwrap();
    let out_lf = d.path().join("p_lf.csv");
    let o = points_utm(&lf, &out_lf, &[]);
    assert!(o.status.success());
    assert_eq!(
        std::fs::read(&out).unwrap(),
        std::fs::read(&out_lf).unwrap()
    );
    let head = d.path().join("head.csv");
    std::fs::write(&head, "id,e,n,h\n").unwrap();
    let o = points_utm(&head, &out, &[]);
    refused(
        &o,
        &["head.csv, line 1", "no point records after its header"],
    );
}

/// The example block's adjusted EO as an EO table (`syncal export eo-csv`).
fn eo_table(dir: &Path) -> PathBuf {
    let out = dir.join("adjusted");
    let o = syncal(&[
        "adjust",
        s(&fixture("example-project/project.toml")),
        "-o",
        s(&out),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let eo = dir.join("eo.csv");
    let o = syncal(&["export", "eo-csv", s(&out), "-o", s(&eo)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    eo
}

fn import_eo(table: &Path, out: &Path, extra: &[&str]) -> Output {
    let ex = fixture("example-project/exposures.csv");
    let mut args = vec![
        "import",
        "eo-csv",
        s(table),
        "--exposures",
        s(&ex),
        "--crs",
        "EPSG:32632",
        "-o",
        s(out),
    ];
    args.extend(extra);
    syncal(&args)
}

#[test]
fn eo_table_faults_are_named_by_file_row_and_field_in_a_readable_form() {
    let d = tempfile::tempdir().unwrap();
    let eo = eo_table(d.path());
    let text = std::fs::read_to_string(&eo).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    // A centre of 300 digits: refused by name, printed short.
    let mut huge: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    let mut f: Vec<&str> = lines[2].split(',').collect();
    f[1] = "1e300";
    huge[2] = f.join(",");
    let bad = d.path().join("huge.csv");
    std::fs::write(&bad, huge.join("\n")).unwrap();
    let e = refused(
        &import_eo(&bad, &d.path().join("p1"), &[]),
        &[
            "huge.csv, line 3",
            "field 'x_m'",
            "1e300",
            "not a coordinate",
        ],
    );
    assert!(e.len() < 300, "{e}");
    // A row without σ's (the others have them) and no --eo-sigmas: that row is named.
    let mut gap: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    let f: Vec<&str> = lines[4].split(',').collect();
    gap[4] = format!("{},{}", f[..7].join(","), ",,,,,");
    let bad = d.path().join("gap.csv");
    std::fs::write(&bad, gap.join("\n")).unwrap();
    refused(
        &import_eo(&bad, &d.path().join("p2"), &[]),
        &["gap.csv, line 5", f[0], "no σ's"],
    );
}

#[test]
fn import_replaces_its_own_earlier_folder_and_nothing_else() {
    let d = tempfile::tempdir().unwrap();
    let eo = eo_table(d.path());
    let dir = d.path().join("project");
    let first = import_eo(&eo, &dir, &[]);
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    // Again into the same folder: the earlier import is replaced, as the message promises.
    let again = import_eo(&eo, &dir, &["--eo-sigmas", "0.05,0.05,0.05,5,5,5"]);
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    assert!(std::fs::read_to_string(dir.join("eo_observations.csv"))
        .unwrap()
        .contains("0.05"));
    // An adjustment's output inside it is the user's: the folder is no longer replaced,
    // and the message says what may be.
    std::fs::create_dir_all(dir.join("out")).unwrap();
    std::fs::write(dir.join("out/report.json"), "{}").unwrap();
    let e = refused(&import_eo(&eo, &dir, &[]), &["(out)", "earlier run"]);
    assert!(e.contains("nothing but its files"), "{e}");
    assert!(dir.join("out/report.json").exists());
}
