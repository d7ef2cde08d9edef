//! Coordinate reference systems: the EPSG Guidance Note 7-2 transverse Mercator example,
//! UTM points north and south against PROJ 9.5.1 (pyproj 3.7.2 from PyPI, printed to 0.1 mm),
//! and geoid grids in GTX and ISG written here after their published layouts.

use syncal::frames::crs::{Crs, Geoid, Heights};
use syncal::frames::Geodetic;

fn close(a: (f64, f64), b: (f64, f64), tol_m: f64) -> bool {
    (a.0 - b.0).abs() < tol_m && (a.1 - b.1).abs() < tol_m
}

#[test]
fn epsg_guidance_note_7_2_transverse_mercator_example() {
    // GN 7-2 §3.5.3 (OSGB 1936 / British National Grid, Airy 1830): φ = 50°30'N,
    // λ = 0°30'E → E = 577 274.99 m, N = 69 740.50 m (published to 1 cm; PROJ 9.5.1:
    // 577 274.9838, 69 740.4923). No datum shift is involved: the projection alone.
    let c = Crs::parse("+proj=tmerc +lat_0=49 +lon_0=-2 +k=0.9996012717 +x_0=400000 +y_0=-100000 +ellps=airy +units=m +no_defs").unwrap();
    let (e, n, _) = c.from_wgs84(&Geodetic::from_deg(50.5, 0.5, 0.0)).unwrap();
    assert!(close((e, n), (577_274.99, 69_740.50), 0.01), "{e} {n}");
    assert!(close((e, n), (577274.9838, 69740.4923), 0.001), "{e} {n}");
    let g = c.to_wgs84(577274.9838, 69740.4923, 0.0).unwrap();
    assert!(
        (g.lat_rad.to_degrees() - 50.5).abs() < 1e-8 && (g.lon_rad.to_degrees() - 0.5).abs() < 1e-8
    );
}

#[test]
fn utm_north_and_south_agree_with_proj_to_the_millimetre_both_ways() {
    let cases = [
        ("EPSG:32733", 15.0, -22.5, 500_000.0, 7511828.3558),
        ("EPSG:32733", 12.0, -8.8, 169934.1695, 9025936.2735),
        (
            "WGS84 UTM 55S",
            151.2153,
            -33.8568,
            890060.2054,
            6245719.0564,
        ),
        ("EPSG:32632", 9.16, 45.19, 512568.7002, 5004069.7948),
        ("UTM 33N", 18.6138, 54.3709, 734722.2477, 6030809.4280),
    ];
    for (name, lon, lat, e, n) in cases {
        let c = Crs::parse(name).unwrap();
        let (x, y, _) = c.from_wgs84(&Geodetic::from_deg(lat, lon, 100.0)).unwrap();
        assert!(close((x, y), (e, n), 0.001), "{name} {lon} {lat}: {x} {y}");
        let g = c.to_wgs84(e, n, 100.0).unwrap();
        let back = c.from_wgs84(&g).unwrap();
        assert!(close((back.0, back.1), (e, n), 1e-4), "{name}: round trip");
        assert!(
            (g.lat_rad.to_degrees() - lat).abs() < 2e-8
                && (g.lon_rad.to_degrees() - lon).abs() < 2e-8,
            "{name}"
        );
        assert!(
            (g.h_m - 100.0).abs() < 1e-6,
            "WGS84 → WGS84 keeps the height"
        );
    }
    // Geographic CRSs take x = longitude, y = latitude, degrees.
    let g = Crs::parse("EPSG:4326")
        .unwrap()
        .to_wgs84(9.16, 45.19, 5.0)
        .unwrap();
    assert!(
        (g.lat_rad.to_degrees() - 45.19).abs() < 1e-12
            && (g.lon_rad.to_degrees() - 9.16).abs() < 1e-12
    );
}

/// N(φ, λ) = 40 + 0.5 (φ − 45) − 0.25 (λ − 9) m: bilinear interpolation is exact for it.
fn plane(lat: f64, lon: f64) -> f64 {
    40.0 + 0.5 * (lat - 45.0) - 0.25 * (lon - 9.0)
}

#[test]
fn geoid_grids_in_gtx_and_isg_interpolate_and_refuse_outside() {
    let d = tempfile::tempdir().unwrap();
    // 4 rows (45°–46.5°, 0.5°) × 5 columns (8°–10°, 0.5°); one node without data.
    let (rows, cols) = (4usize, 5usize);
    let node = |r: usize, c: usize| (45.0 + 0.5 * r as f64, 8.0 + 0.5 * c as f64);
    let mut gtx = Vec::new();
    for v in [45.0f64, 8.0, 0.5, 0.5] {
        gtx.extend_from_slice(&v.to_be_bytes());
    }
    gtx.extend_from_slice(&(rows as i32).to_be_bytes());
    gtx.extend_from_slice(&(cols as i32).to_be_bytes());
    let mut isg = String::from("begin_of_head ================================================\nmodel name : test\nlat_min = 45.0\nlat_max = 46.5\nlon_min = 8.0\nlon_max = 10.0\ndelta_lat = 0.5\ndelta_lon = 0.5\nnrows = 4\nncols = 5\nnodata = -9999.0000\nISG format = 1.0\nend_of_head ==================================================\n");
    for r in 0..rows {
        for c in 0..cols {
            let (la, lo) = node(r, c);
            let v = if (r, c) == (3, 4) {
                -88.8888
            } else {
                plane(la, lo)
            };
            gtx.extend_from_slice(&(v as f32).to_be_bytes());
        }
    }
    for r in (0..rows).rev() {
        let line: Vec<String> = (0..cols)
            .map(|c| {
                let (la, lo) = node(r, c);
                if (r, c) == (3, 4) {
                    "-9999.0000".to_string()
                } else {
                    format!("{:.4}", plane(la, lo))
                }
            })
            .collect();
        isg += &(line.join(" ") + "\n");
    }
    std::fs::write(d.path().join("g.gtx"), &gtx).unwrap();
    std::fs::write(d.path().join("g.isg"), &isg).unwrap();
    for f in ["g.gtx", "g.isg"] {
        let g = syncal::io::project::geoid::read(&d.path().join(f)).unwrap();
        for (la, lo) in [
            (45.19, 9.16),
            (45.0, 8.0),
            (46.2, 9.2),
            (45.75, 8.25),
            (46.5, 8.0),
        ] {
            let n = g.undulation_m(la, lo).unwrap();
            assert!((n - plane(la, lo)).abs() < 1e-5, "{f} {la} {lo}: {n}");
        }
        assert!(g.undulation_m(44.9, 9.0).unwrap_err().contains("outside"));
        assert!(
            g.undulation_m(46.4, 9.9).unwrap_err().contains("no data"),
            "{f}"
        );
        let h = Heights::Orthometric(Geoid::Grid(g))
            .to_ellipsoidal(Geodetic::from_deg(45.19, 9.16, 100.0))
            .unwrap();
        assert!((h.h_m - 100.0 - plane(45.19, 9.16)).abs() < 1e-5);
    }
    // A short GTX file is refused at its place.
    std::fs::write(d.path().join("short.gtx"), &gtx[..100]).unwrap();
    let e = syncal::io::project::geoid::read(&d.path().join("short.gtx"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("short.gtx, byte 40") && e.contains("needs 120 bytes"),
        "{e}"
    );
}

fn syncal(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_syncal"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn syncal_points_turns_utm_gcps_with_orthometric_heights_into_the_mapping_frame() {
    use syncal::block::tables::ImageCoordinates;
    use syncal::io::project::tables::{read_image_points, read_points};
    let d = tempfile::tempdir().unwrap();
    let p = |n: &str| d.path().join(n).to_str().unwrap().to_string();
    // Orthometric heights 100 m with N = 47 m: h = 147 m.
    std::fs::write(
        p("gcps.csv"),
        "Name;Easting;Northing;Elevation;sx;sy;sz\nG1;512568.7002;5004069.7948;100.0;0.02;0.02;0.03\nG2;513568.7002;5004569.7948;100.0;0.02;0.02;0.03\n",
    )
    .unwrap();
    let out = syncal(&[
        "points",
        "--gcps",
        &p("gcps.csv"),
        "--crs",
        "EPSG:32632",
        "--heights",
        "orthometric",
        "--undulation-m",
        "47",
        "--origin",
        "45.19,9.16,147",
        "-o",
        &p("points.csv"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let pts = read_points(&d.path().join("points.csv")).unwrap();
    // G1 is the origin itself (PROJ: 45.1900000001°, 9.1599999997°): (0, 0, 0) to the mm.
    let g1 = pts[0].coords_m.unwrap();
    assert!(g1.iter().all(|v| v.abs() < 1e-3), "{g1:?}");
    // G2 at PROJ's 45.1944822480°, 9.1727435942°, h 147 m.
    let map = syncal::frames::MappingFrame::new(Geodetic::from_deg(45.19, 9.16, 147.0));
    let want = map.geodetic_to_map(&Geodetic::from_deg(45.1944822480, 9.1727435942, 147.0));
    let g2 = pts[1].coords_m.unwrap();
    assert!(
        (g2[0] - want.x).abs() < 1e-3
            && (g2[1] - want.y).abs() < 1e-3
            && (g2[2] - want.z).abs() < 1e-3,
        "{g2:?} vs {want}"
    );
    assert_eq!(pts[1].sigma_m, Some([0.02, 0.02, 0.03]));

    // An OpenDroneMap gcp_list: its CRS on line 1, two measurements of G1 → one point and
    // two image measurements, pixel centres +0.5.
    std::fs::write(
        p("gcp_list.txt"),
        "WGS84 UTM 32N\n512568.7002 5004069.7948 147.0 1000 2000 IMG_0001.JPG G1\n512568.7002 5004069.7948 147.0 1010.5 1990 IMG_0002.JPG G1\n",
    )
    .unwrap();
    let out = syncal(&[
        "points",
        "--checkpoints",
        &p("gcp_list.txt"),
        "--origin",
        "45.19,9.16,147",
        "-o",
        &p("check.csv"),
        "--image-points",
        &p("ip.csv"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let pts = read_points(&d.path().join("check.csv")).unwrap();
    assert_eq!(pts.len(), 1);
    assert_eq!(pts[0].kind.as_str(), "check");
    let ip = read_image_points(&d.path().join("ip.csv")).unwrap();
    assert_eq!(ip.len(), 2);
    assert_eq!(
        ip[1].coordinates,
        ImageCoordinates::Px {
            col: 1011.0,
            row: 1990.5
        }
    );

    // Refusals: a GCP file without σ's, a CRS that is not one, a point in both files.
    for (args, want) in [
        (vec!["--gcps", "gcp_list.txt"], "--sigma-m"),
        (vec!["--gcps", "gcps.csv", "--crs", "EPSG:1"], "EPSG:1"),
        (
            vec![
                "--gcps",
                "gcps.csv",
                "--crs",
                "EPSG:32632",
                "--checkpoints",
                "gcp_list.txt",
            ],
            "both a GCP and a check point",
        ),
    ] {
        let mut a = vec!["points".to_string()];
        for (k, x) in args.iter().enumerate() {
            a.push(if k % 2 == 1 && x.contains('.') {
                p(x)
            } else {
                x.to_string()
            });
        }
        a.extend(
            [
                "--origin",
                "45.19,9.16,147",
                "-o",
                &p("x.csv"),
                "--image-points",
                &p("xi.csv"),
            ]
            .map(String::from),
        );
        let refs: Vec<&str> = a.iter().map(String::as_str).collect();
        let out = syncal(&refs);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(e.contains(want), "{args:?}: {e}");
        assert!(
            !d.path().join("x.csv").exists(),
            "nothing written on refusal"
        );
    }
}
