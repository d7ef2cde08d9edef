//! A seeded mutation campaign over every reader, through the binary as a user runs it:
//! real fixture files mutated (bit flips, byte runs, truncations, insertions, huge numbers,
//! NaN, broken headers, dropped and doubled lines), each mutant run by `syncal` under a
//! memory limit, and the outcome classified:
//! - accepted (exit 0), or a clean refusal (exit 2, one `error:` message, no panic);
//! - a defect: any other status (a panic exits 101, an abort 134, a signal), a panic
//!   message, a time-out, or an input file changed. Defects are printed with their command
//!   and saved under the output folder.
//!
//! `cargo run --release --example mutate -- [--seed N] [--per-reader N] [--out DIR]
//! [--only SUBSTRING]`
//! (the binary must be built: `cargo build --release`; or name a copy in `SYNCAL_BIN`).
//! By hand, not in CI.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};
use syncal::simulate::rng::Rng;

const MEMORY_LIMIT_KB: u64 = 4 << 20;
const TIME_LIMIT: Duration = Duration::from_secs(60);

/// Offsets of the newline bytes.
fn newlines(d: &[u8]) -> Vec<usize> {
    d.iter()
        .enumerate()
        .filter(|(_, b)| **b == b'\n')
        .map(|(i, _)| i)
        .collect()
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn fixture(p: &str) -> PathBuf {
    root().join("fixtures").join(p)
}

/// One mutation of the bytes.
fn mutate_once(d: &mut Vec<u8>, rng: &mut Rng) {
    let n = d.len().max(1);
    let at = |rng: &mut Rng| (rng.uniform() * n as f64) as usize % n;
    match (rng.uniform() * 10.0) as u32 {
        0 => {
            if !d.is_empty() {
                let k = at(rng);
                d[k] ^= 1 << ((rng.uniform() * 8.0) as u32);
            }
        }
        1 => {
            // A run of 0x00 / 0xff / random bytes.
            let k = at(rng);
            let len = 1 + (rng.uniform() * 16.0) as usize;
            let v = [0u8, 0xff, (rng.uniform() * 256.0) as u8][(rng.uniform() * 3.0) as usize % 3];
            for b in d.iter_mut().skip(k).take(len) {
                *b = v;
            }
        }
        2 => d.truncate(at(rng)),
        3 => {
            let k = at(rng).min(d.len());
            let len = 1 + (rng.uniform() * 64.0) as usize;
            let ins: Vec<u8> = (0..len).map(|_| (rng.uniform() * 256.0) as u8).collect();
            d.splice(k..k, ins);
        }
        4 | 5 => {
            // A number in text replaced by a hostile one.
            let nums = [
                "1e308",
                "-1e308",
                "NaN",
                "inf",
                "-inf",
                "99999999999999999999",
                "-0",
                "1e-320",
                "0",
            ];
            let w = nums[(rng.uniform() * nums.len() as f64) as usize % nums.len()];
            let k = at(rng);
            if let Some(s) = (k..d.len()).find(|&i| d[i].is_ascii_digit()) {
                let e = (s..d.len())
                    .find(|&i| {
                        !(d[i].is_ascii_digit() || d[i] == b'.' || d[i] == b'e' || d[i] == b'-')
                    })
                    .unwrap_or(d.len());
                d.splice(s..e, w.bytes());
            }
        }
        6 => {
            // A broken first line / header (text) or magic (binary).
            let end = d.iter().position(|&b| b == b'\n').unwrap_or(d.len().min(8));
            for b in d.iter_mut().take(end) {
                if rng.uniform() < 0.3 {
                    *b = b'#' + (rng.uniform() * 20.0) as u8;
                }
            }
        }
        7 => {
            // A line dropped.
            let lines = newlines(d);
            if lines.len() > 2 {
                let k = (rng.uniform() * (lines.len() - 1) as f64) as usize;
                d.drain(lines[k] + 1..=lines[k + 1]);
            }
        }
        8 => {
            // A line doubled.
            let lines = newlines(d);
            if lines.len() > 2 {
                let k = (rng.uniform() * (lines.len() - 1) as f64) as usize;
                let line: Vec<u8> = d[lines[k] + 1..=lines[k + 1]].to_vec();
                d.splice(lines[k] + 1..lines[k] + 1, line);
            }
        }
        _ => {
            // A field separator changed.
            let k = at(rng);
            if let Some(i) = (k..d.len()).find(|&i| d[i] == b',' || d[i] == b' ') {
                d[i] = [b';', b'\t', b'"', b',', b' '][(rng.uniform() * 5.0) as usize % 5];
            }
        }
    }
}

/// A reader under test: the file it mutates and how the binary is run on the mutant.
struct Case {
    name: &'static str,
    seed: PathBuf,
    /// Where the mutant goes in the work folder.
    file: &'static str,
    /// The command (after `syncal`), with `{work}` for the work folder.
    args: Vec<String>,
    /// Files copied into the work folder first (from, to).
    setup: Vec<(PathBuf, &'static str)>,
}

fn cases() -> Vec<Case> {
    let ex = |f: &str| fixture(&format!("example-project/{f}"));
    let example: Vec<(PathBuf, &'static str)> = [
        "project.toml",
        "images.csv",
        "image_points.csv",
        "points.csv",
        "exposures.csv",
        "events.csv",
        "trajectory.csv",
    ]
    .iter()
    .map(|f| (ex(f), *f))
    .collect();
    let strs = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let sbet = fixture("sbet/leeward_sbet.out").display().to_string();
    let demo_ev = fixture("demo/events.csv").display().to_string();
    let mut v = vec![
        Case {
            name: "csv trajectory",
            seed: ex("trajectory.csv"),
            file: "trajectory.csv",
            args: strs(&[
                "ingest",
                "--trajectory",
                "{work}/trajectory.csv",
                "--events",
                "{work}/events.csv",
                "-o",
                "{work}/out.csv",
            ]),
            setup: vec![(ex("events.csv"), "events.csv")],
        },
        Case {
            name: "sbet",
            seed: fixture("sbet/leeward_sbet.out"),
            file: "log.out",
            args: strs(&[
                "ingest",
                "--trajectory",
                "{work}/log.out",
                "--gps-week",
                "2100",
                "--events",
                &demo_ev,
                "-o",
                "{work}/out.csv",
            ]),
            setup: vec![],
        },
        Case {
            name: "events csv",
            seed: fixture("demo/events.csv"),
            file: "events.csv",
            args: strs(&[
                "ingest",
                "--trajectory",
                &sbet,
                "--gps-week",
                "2100",
                "--events",
                "{work}/events.csv",
                "-o",
                "{work}/out.csv",
            ]),
            setup: vec![],
        },
        Case {
            name: "photo log",
            seed: root().join("tools/fuzz/photo.log"),
            file: "photo.log",
            args: strs(&[
                "ingest",
                "--trajectory",
                "{work}/photo.log",
                "--events",
                "{work}/photo.log",
                "--skip-refused",
                "-o",
                "{work}/out.csv",
            ]),
            setup: vec![],
        },
        Case {
            name: "project toml",
            seed: ex("project.toml"),
            file: "project.toml",
            args: strs(&[
                "adjust",
                "{work}/project.toml",
                "-o",
                "{work}/out",
                "--quiet",
            ]),
            setup: example.clone(),
        },
        Case {
            name: "qa thresholds",
            seed: fixture("qa.toml"),
            file: "qa.toml",
            args: strs(&[
                "qa",
                "{work}/project.toml",
                "--thresholds",
                "{work}/qa.toml",
            ]),
            setup: example.clone(),
        },
    ];
    for t in [
        "images.csv",
        "image_points.csv",
        "points.csv",
        "exposures.csv",
    ] {
        v.push(Case {
            name: t,
            seed: ex(t),
            file: t,
            args: strs(&[
                "adjust",
                "{work}/project.toml",
                "-o",
                "{work}/out",
                "--quiet",
            ]),
            setup: example.clone(),
        });
    }
    for (name, f, topic) in [
        (
            "mcap novatel",
            "mcap/novatel/novatel_bestpos.mcap",
            "/novatel/oem7/fix",
        ),
        (
            "mcap rosbag2",
            "mcap/rosbag2/cdr_test_0.mcap",
            "/test_topic",
        ),
        (
            "mcap ublox zstd",
            "mcap/ublox/ublox_cdr_zstd.mcap",
            "/gps/fix",
        ),
        (
            "mcap foxglove protobuf",
            "mcap/husky/husky_foxglove_protobuf.mcap",
            "/fix",
        ),
    ] {
        v.push(Case {
            name,
            seed: fixture(f),
            file: "log.mcap",
            args: strs(&[
                "ingest",
                "--trajectory",
                "{work}/log.mcap",
                "--events",
                "{work}/log.mcap",
                "--events-topic",
                topic,
                "--skip-refused",
                "-o",
                "{work}/out.csv",
            ]),
            setup: vec![],
        });
        v.push(Case {
            name,
            seed: fixture(f),
            file: "log.mcap",
            args: strs(&["ingest", "--list-topics", "{work}/log.mcap"]),
            setup: vec![],
        });
    }
    v.extend(readers_of_models_and_logs());
    v
}

/// Every file of `dir`, each to be copied to `<prefix>/<name>` in the work folder.
fn folder_files(dir: &Path, prefix: &str) -> Vec<(PathBuf, &'static str)> {
    std::fs::read_dir(dir)
        .map(|d| {
            d.filter_map(|e| e.ok())
                .filter_map(|e| {
                    let n = e.file_name().to_str()?.to_string();
                    Some((
                        e.path(),
                        &*Box::leak(format!("{prefix}/{n}").into_boxed_str()),
                    ))
                })
                .collect()
        })
        .unwrap_or_default()
}

/// The AT/SfM readers, ground points with geoid grids, `export`, and `info` on every
/// trajectory format (issue 46's campaign). The Metashape seed (tools/fuzz/
/// metashape_cameras.xml) is the example block as written by tests/import.rs'
/// `metashape_example`, in Metashape 1.5's cameras-XML layout.
fn readers_of_models_and_logs() -> Vec<Case> {
    let ex = |f: &str| {
        fixture(&format!("example-project/{f}"))
            .display()
            .to_string()
    };
    let strs = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    // The example block's exposures with their ids renamed to the images of a model.
    let renamed = |tag: &str, names: &[&str]| {
        let mut text = std::fs::read_to_string(ex("exposures.csv")).unwrap_or_default();
        for (k, n) in names.iter().enumerate() {
            text = text.replace(&format!("\nIMG_{:04},", k + 1), &format!("\n{n},"));
        }
        let p = std::env::temp_dir().join(format!("syncal-mutate-exposures-{tag}.csv"));
        let _ = std::fs::write(&p, text);
        p.display().to_string()
    };
    let exposures = ex("exposures.csv");
    let opensfm_exposures = renamed("opensfm", &["01.jpg", "02.jpg", "03.jpg"]);
    let micmac_exposures = renamed(
        "micmac",
        &[
            "IMGP4167.JPG",
            "IMGP4168.JPG",
            "IMGP4169.JPG",
            "IMGP4170.JPG",
        ],
    );
    let import_with = |exposures: &str, format: &str, path: &str, extra: &[&str]| {
        let mut a = strs(&[
            "import",
            format,
            path,
            "--exposures",
            exposures,
            "-o",
            "{work}/out",
        ]);
        a.extend(strs(extra));
        a
    };
    let import =
        |format: &str, path: &str, extra: &[&str]| import_with(&exposures, format, path, extra);
    let mut v = Vec::new();
    for (form, dir, files) in [
        (
            "colmap text",
            "colmap/example-text",
            ["cameras.txt", "images.txt", "points3D.txt"],
        ),
        (
            "colmap binary",
            "colmap/example-binary",
            ["cameras.bin", "images.bin", "points3D.bin"],
        ),
    ] {
        let all: Vec<(PathBuf, &'static str)> = folder_files(&fixture(dir), "model");
        for f in files {
            let file: &'static str = Box::leak(format!("model/{f}").into_boxed_str());
            v.push(Case {
                name: Box::leak(format!("{form} {f}").into_boxed_str()),
                seed: fixture(&format!("{dir}/{f}")),
                file,
                args: import("colmap", "{work}/model", &["--pixel-mm", "0.012"]),
                setup: all.iter().filter(|(_, to)| *to != file).cloned().collect(),
            });
        }
    }
    v.push(Case {
        name: "bundler",
        seed: fixture("bundler/Balbianello.out"),
        file: "bundle.out",
        args: import(
            "bundler",
            "{work}/bundle.out",
            &[
                "--image-size",
                "1024,768",
                "--pixel-mm",
                "0.005",
                "--list",
                "{work}/list.txt",
            ],
        ),
        setup: vec![(root().join("tools/fuzz/bundler_list.txt"), "list.txt")],
    });
    for f in [
        "reconstruction.json",
        "tracks.csv",
        "ground_control_points.json",
    ] {
        let setup = [
            "reconstruction.json",
            "tracks.csv",
            "ground_control_points.json",
        ]
        .iter()
        .filter(|g| **g != f)
        .map(|g| (fixture(&format!("opensfm/{g}")), *g))
        .collect();
        v.push(Case {
            name: Box::leak(format!("opensfm {f}").into_boxed_str()),
            seed: fixture(&format!("opensfm/{f}")),
            file: f,
            args: import_with(
                &opensfm_exposures,
                "opensfm",
                "{work}/reconstruction.json",
                &["--pixel-mm", "0.005", "--sigma-m", "0.02,0.02,0.03"],
            ),
            setup,
        });
    }
    let ori: Vec<(PathBuf, &'static str)> =
        folder_files(&fixture("micmac/Ori-Ground_mm3d"), "Ori-Ground_mm3d");
    let micmac_args = import_with(
        &micmac_exposures,
        "micmac",
        "{work}/Ori-Ground_mm3d",
        &[
            "--pixel-mm",
            "0.0048",
            "--micmac-points",
            "{work}/Ground-Pts3D.xml",
            "--micmac-measures",
            "{work}/GroundMeasure.xml",
        ],
    );
    let mut micmac_setup = ori.clone();
    micmac_setup.push((fixture("micmac/Ground-Pts3D.xml"), "Ground-Pts3D.xml"));
    micmac_setup.push((fixture("micmac/GroundMeasure.xml"), "GroundMeasure.xml"));
    for (name, seed, file) in [
        (
            "micmac points",
            fixture("micmac/Ground-Pts3D.xml"),
            "Ground-Pts3D.xml",
        ),
        (
            "micmac measures",
            fixture("micmac/GroundMeasure.xml"),
            "GroundMeasure.xml",
        ),
    ]
    .into_iter()
    .chain(
        ori.iter()
            .filter(|(_, to)| to.contains("Orientation"))
            .take(2)
            .map(|(p, to)| ("micmac orientation", p.clone(), *to)),
    ) {
        v.push(Case {
            name,
            seed,
            file,
            args: micmac_args.clone(),
            setup: micmac_setup
                .iter()
                .filter(|(_, to)| *to != file)
                .cloned()
                .collect(),
        });
    }
    v.push(Case {
        name: "metashape xml",
        seed: root().join("tools/fuzz/metashape_cameras.xml"),
        file: "cameras.xml",
        args: import("metashape", "{work}/cameras.xml", &["--crs", "EPSG:4326"]),
        setup: vec![],
    });
    // syncal sync: the example block's events and a COLMAP-written model, each mutated.
    let example = |f: &str| fixture(&format!("example-project/{f}"));
    let model: Vec<(PathBuf, &'static str)> =
        folder_files(&fixture("colmap/example-text"), "model");
    let sync_args = |events: &str| {
        [
            "sync",
            "--trajectory",
            "{work}/trajectory.csv",
            "--events",
            events,
            "--model",
            "colmap:{work}/model",
            "-o",
            "{work}/out.csv",
            "--pairs",
            "{work}/sync.json",
            "--quiet",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect::<Vec<_>>()
    };
    let mut with_log = model.clone();
    with_log.push((example("trajectory.csv"), "trajectory.csv"));
    v.push(Case {
        name: "sync events",
        seed: example("events.csv"),
        file: "events.csv",
        args: sync_args("{work}/events.csv"),
        setup: with_log.clone(),
    });
    let mut with_events = vec![
        (example("trajectory.csv"), "trajectory.csv"),
        (example("events.csv"), "events.csv"),
    ];
    with_events.extend(
        model
            .iter()
            .filter(|(_, to)| *to != "model/images.txt")
            .cloned(),
    );
    v.push(Case {
        name: "sync colmap images.txt",
        seed: fixture("colmap/example-text/images.txt"),
        file: "model/images.txt",
        args: sync_args("{work}/events.csv"),
        setup: with_events,
    });
    v.push(Case {
        name: "eo table",
        seed: root().join("tools/fuzz/eo_table.csv"),
        file: "eo.csv",
        args: import("eo-csv", "{work}/eo.csv", &["--crs", "EPSG:32632"]),
        setup: vec![],
    });
    for (name, seed, file, extra) in [
        (
            "points csv",
            root().join("fixtures/fuzz/sfm_models/seed-gcps.csv"),
            "gcps.csv",
            vec!["--sigma-m", "0.02,0.02,0.03"],
        ),
        (
            "points odm",
            root().join("fixtures/fuzz/sfm_models/seed-odm.txt"),
            "gcps.csv",
            vec![
                "--sigma-m",
                "0.02,0.02,0.03",
                "--image-points",
                "{work}/ip.csv",
            ],
        ),
    ] {
        let mut args = strs(&[
            "points",
            "--gcps",
            "{work}/gcps.csv",
            "--crs",
            "EPSG:32632",
            "--origin",
            "45.19,9.16,147",
            "-o",
            "{work}/p.csv",
        ]);
        args.extend(strs(&extra));
        v.push(Case {
            name,
            seed,
            file,
            args,
            setup: vec![],
        });
    }
    for (name, seed, file) in [
        (
            "geoid isg",
            root().join("tools/fuzz/geoid.isg"),
            "geoid.grid",
        ),
        (
            "geoid gtx",
            root().join("tools/fuzz/geoid.gtx"),
            "geoid.grid",
        ),
    ] {
        v.push(Case {
            name,
            seed,
            file,
            args: strs(&[
                "points",
                "--gcps",
                "{work}/gcps.csv",
                "--sigma-m",
                "0.02,0.02,0.03",
                "--crs",
                "EPSG:32632",
                "--heights",
                "orthometric",
                "--geoid",
                "{work}/geoid.grid",
                "--origin",
                "45.19,9.16,147",
                "-o",
                "{work}/p.csv",
            ]),
            setup: vec![(
                root().join("fixtures/fuzz/sfm_models/seed-gcps.csv"),
                "gcps.csv",
            )],
        });
    }
    // `export` reads an adjustment's result folder: the example block's, adjusted once.
    let result = std::env::temp_dir().join("syncal-mutate-result");
    if !result.join("report.json").is_file() {
        let _ = Command::new(root().join("target/release/syncal"))
            .args(["adjust", &ex("project.toml"), "-o"])
            .arg(&result)
            .output();
    }
    let result_files: Vec<(PathBuf, &'static str)> = folder_files(&result, "result");
    for (f, format) in [
        ("outcome.json", "colmap"),
        ("outcome.json", "eo-csv"),
        ("outcome.json", "metashape"),
    ] {
        let file: &'static str = Box::leak(format!("result/{f}").into_boxed_str());
        let out = if format == "colmap" {
            "{work}/model"
        } else {
            "{work}/out.txt"
        };
        v.push(Case {
            name: Box::leak(format!("export {format} ({f})").into_boxed_str()),
            seed: result.join(f),
            file,
            args: strs(&["export", format, "{work}/result", "-o", out]),
            setup: result_files
                .iter()
                .filter(|(_, to)| *to != file)
                .cloned()
                .collect(),
        });
    }
    // The drone path: a headerless LLH (11:59:50–12:00:40 GPST on 2024-05-01, 5 Hz) that
    // covers the EXIF fixtures' photos and a MRK seed's exposures.
    let rover = std::env::temp_dir().join("syncal-mutate-rover.LLH");
    let mut llh = String::new();
    for k in 0..=250 {
        let ms = (11 * 3600 + 59 * 60 + 50) * 1000 + k * 200;
        llh += &format!(
            "2024/05/01 {:02}:{:02}:{:06.3}   45.000000000   {:.9}   150.0000   1  18   0.0100   0.0100   0.0200   0.0000   0.0000   0.0000   1.00  999.9\r\n",
            ms / 3_600_000,
            ms / 60_000 % 60,
            (ms % 60_000) as f64 / 1e3,
            9.0 + k as f64 * 2.5e-5
        );
    }
    let _ = std::fs::write(&rover, llh);
    let rover = rover.display().to_string();
    v.push(Case {
        name: "ingest dji mrk",
        seed: root().join("fixtures/fuzz/mrk/seed-placeholder_fixed_float"),
        file: "flight_Timestamp.MRK",
        args: strs(&[
            "ingest",
            "--trajectory",
            &rover,
            "--events",
            "{work}/flight_Timestamp.MRK",
            "-o",
            "{work}/out.csv",
        ]),
        setup: vec![],
    });
    let photos: Vec<(PathBuf, &'static str)> =
        ["IMG_9.JPG", "IMG_10.JPG", "IMG_11.JPG", "IMG_12.TIF"]
            .iter()
            .map(|f| {
                (
                    fixture(&format!("exif/{f}")),
                    &*Box::leak(format!("photos/{f}").into_boxed_str()),
                )
            })
            .collect();
    for f in ["IMG_9.JPG", "IMG_12.TIF"] {
        let file: &'static str = Box::leak(format!("photos/{f}").into_boxed_str());
        v.push(Case {
            name: Box::leak(format!("ingest exif {f}").into_boxed_str()),
            seed: fixture(&format!("exif/{f}")),
            file,
            args: strs(&[
                "ingest",
                "--trajectory",
                &rover,
                "--events",
                "{work}/photos",
                "--camera-utc-offset",
                "+03:00",
                "-o",
                "{work}/out.csv",
            ]),
            setup: photos
                .iter()
                .filter(|(_, to)| *to != file)
                .cloned()
                .collect(),
        });
    }
    v.push(Case {
        name: "ingest rinex events",
        seed: fixture("rinex/rover_events.05o"),
        file: "rover.05o",
        args: strs(&[
            "ingest",
            "--trajectory",
            &fixture("rtklib/llh_run_headed.pos").display().to_string(),
            "--events",
            "{work}/rover.05o",
            "--max-gap-s",
            "45",
            "-o",
            "{work}/out.csv",
        ]),
        setup: vec![],
    });
    for (name, args) in [
        ("info ubx events", &["info", "{work}/marks.ubx"][..]),
        (
            "info ubx events json",
            &[
                "info",
                "{work}/marks.ubx",
                "--events-format",
                "ubx",
                "--json",
            ][..],
        ),
    ] {
        v.push(Case {
            name,
            seed: fixture("ubx/camera_events.ubx"),
            file: "marks.ubx",
            args: strs(args),
            setup: vec![],
        });
    }
    v.push(Case {
        name: "info sbp events",
        seed: fixture("sbp/camera_events.sbp"),
        file: "log.sbp",
        args: strs(&["info", "{work}/log.sbp"]),
        setup: vec![],
    });
    v.push(Case {
        name: "info dji mrk",
        seed: root().join("fixtures/fuzz/mrk/seed-placeholder_fixed_float"),
        file: "log",
        args: strs(&["info", "{work}/log"]),
        setup: vec![],
    });
    for (name, seed, extra) in [
        ("info rtklib", fixture("rtklib/kin_gpst.pos"), &[][..]),
        ("info rtklib tow", fixture("rtklib/kin_tow.pos"), &[]),
        ("info rtklib events", fixture("rtklib/ev_events.pos"), &[]),
        ("info emlid llh", fixture("rtklib/emlid_gpst.LLH"), &[]),
        ("info emlid llh tow", fixture("rtklib/emlid_tow.LLH"), &[]),
        ("info novatel", fixture("novatel_ascii/ins1.asc"), &[]),
        (
            "info novatel bestpos",
            fixture("novatel_ascii/bestpos.asc"),
            &[],
        ),
        ("info nmea", root().join("tools/fuzz/gga_rmc.nmea"), &[]),
        (
            "info tum",
            fixture("tum/freiburg1_xyz-groundtruth-head.txt"),
            &["--origin", "48,11,500"],
        ),
        (
            "info ublox csv",
            fixture("ublox/gps_fix_head.csv"),
            &[
                "--columns",
                "time=log_time_ns:unix_ns,lat=latitude_deg,lon=longitude_deg,h=altitude_m",
            ],
        ),
        ("info photo", root().join("tools/fuzz/photo.log"), &[]),
        (
            "info sbet",
            fixture("sbet/leeward_sbet.out"),
            &["--gps-week", "2100", "--format", "sbet"],
        ),
        ("info csv", fixture("example-project/trajectory.csv"), &[]),
    ] {
        let mut args = strs(&["info", "{work}/log"]);
        args.extend(strs(extra));
        v.push(Case {
            name,
            seed,
            file: "log",
            args,
            setup: vec![],
        });
    }
    v
}

/// Every path under `dir` (relative), for telling what a run left behind.
fn listing(dir: &Path) -> std::collections::BTreeSet<String> {
    let mut out = std::collections::BTreeSet::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p.clone());
            }
            out.insert(p.strip_prefix(dir).unwrap_or(&p).display().to_string());
        }
    }
    out
}

/// How one run ended.
enum Verdict {
    Accepted,
    /// A clean refusal; whether its message names the mutated file.
    Refused(bool, String),
    Defect(String),
}

fn run(bin: &Path, case: &Case, work: &Path) -> Verdict {
    let args: Vec<String> = case
        .args
        .iter()
        .map(|a| a.replace("{work}", &work.display().to_string()))
        .collect();
    let quoted: Vec<String> = args.iter().map(|a| format!("'{a}'")).collect();
    let script = format!(
        "ulimit -v {MEMORY_LIMIT_KB}; exec timeout {} '{}' {}",
        TIME_LIMIT.as_secs(),
        bin.display(),
        quoted.join(" ")
    );
    let o = match Command::new("sh").arg("-c").arg(&script).output() {
        Ok(o) => o,
        Err(e) => return Verdict::Defect(format!("could not run: {e}")),
    };
    let err = String::from_utf8_lossy(&o.stderr);
    // `qa` exits 1 when a check fails, `adjust` 3 when it does not converge (a documented
    // status with its outputs): answers, not defects.
    let answered =
        |c: i32| c == 0 || (c == 1 && case.args[0] == "qa") || (c == 3 && case.args[0] == "adjust");
    match o.status.code() {
        Some(c) if answered(c) && !err.contains("panicked") => Verdict::Accepted,
        Some(2) if err.starts_with("error:") && !err.contains("panicked") => {
            let names = err.contains(case.file);
            if !names && std::env::var_os("SHOW_UNNAMED").is_some() {
                println!("  unnamed ({}): {}", case.name, err.trim());
            }
            Verdict::Refused(names, err.trim().to_string())
        }
        Some(124) => Verdict::Defect(format!("time-out after {} s", TIME_LIMIT.as_secs())),
        code => Verdict::Defect(format!(
            "status {code:?}: {}",
            err.lines().take(3).collect::<Vec<_>>().join(" | ")
        )),
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut seed = 1u64;
    let mut per = 300usize;
    let mut out = std::env::temp_dir().join("syncal-mutants");
    let mut only: Option<String> = None;
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut i = 0;
    while i < args.len() {
        match args[i].as_str() {
            "--seed" => seed = args[i + 1].parse()?,
            "--per-reader" => per = args[i + 1].parse()?,
            "--out" => out = PathBuf::from(&args[i + 1]),
            "--only" => only = Some(args[i + 1].clone()),
            other => return Err(format!("unknown option {other}").into()),
        }
        i += 2;
    }
    // SYNCAL_BIN: a copy of the binary, so that a rebuild during a long campaign changes
    // nothing under it.
    let bin = std::env::var_os("SYNCAL_BIN")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target/release/syncal"));
    if !bin.is_file() {
        return Err("build the binary first: cargo build --release".into());
    }
    std::fs::create_dir_all(&out)?;
    let t0 = Instant::now();
    let (mut total, mut accepted, mut refused, mut defects) = (0, 0, 0, 0);
    println!(
        "{:<26} {:>8} {:>9} {:>8} {:>8} {:>8}",
        "reader", "mutants", "accepted", "refused", "naming", "defects"
    );
    let mut naming_all = 0;
    for (ci, case) in cases().iter().enumerate() {
        if only
            .as_ref()
            .is_some_and(|o| !case.name.contains(o.as_str()))
        {
            continue;
        }
        let original = std::fs::read(&case.seed)?;
        let mut rng = Rng::stream(seed, &format!("{}-{ci}", case.name));
        let (mut a, mut r, mut d, mut named) = (0, 0, 0, 0);
        // The unmutated seed must be accepted, or the mutants test only a refusal path.
        {
            let work = tempfile::tempdir()?;
            for (from, to) in &case.setup {
                let to = work.path().join(to);
                if let Some(p) = to.parent() {
                    std::fs::create_dir_all(p)?;
                }
                std::fs::copy(from, to)?;
            }
            let path = work.path().join(case.file);
            if let Some(p) = path.parent() {
                std::fs::create_dir_all(p)?;
            }
            std::fs::write(&path, &original)?;
            match run(&bin, case, work.path()) {
                Verdict::Accepted => {}
                Verdict::Refused(_, e) | Verdict::Defect(e) => {
                    println!("  (seed of {} not accepted: {e})", case.name)
                }
            }
        }
        for k in 0..per {
            let work = tempfile::tempdir()?;
            for (from, to) in &case.setup {
                let to = work.path().join(to);
                if let Some(p) = to.parent() {
                    std::fs::create_dir_all(p)?;
                }
                std::fs::copy(from, to)?;
            }
            let mut m = original.clone();
            for _ in 0..1 + (rng.uniform() * 3.0) as usize {
                mutate_once(&mut m, &mut rng);
            }
            let path = work.path().join(case.file);
            if let Some(p) = path.parent() {
                std::fs::create_dir_all(p)?;
            }
            std::fs::write(&path, &m)?;
            let before = listing(work.path());
            let verdict = match run(&bin, case, work.path()) {
                // A refusal writes nothing: no output, no temporary file left behind.
                Verdict::Refused(..) if listing(work.path()) != before => {
                    let new: Vec<String> =
                        listing(work.path()).difference(&before).cloned().collect();
                    Verdict::Defect(format!("stray output after a refusal: {new:?}"))
                }
                v => v,
            };
            match verdict {
                Verdict::Accepted => a += 1,
                Verdict::Refused(names, _) => {
                    r += 1;
                    named += names as usize;
                }
                Verdict::Defect(why) => {
                    d += 1;
                    let keep = out.join(format!("{}-{ci}-{k}", case.name.replace(' ', "_")));
                    std::fs::write(&keep, &m)?;
                    println!(
                        "  DEFECT {} #{k}: {why} (saved {})",
                        case.name,
                        keep.display()
                    );
                }
            }
            // Inputs are never changed by a run.
            if std::fs::read(&path)? != m {
                d += 1;
                println!("  DEFECT {} #{k}: the input was overwritten", case.name);
            }
        }
        println!(
            "{:<26} {:>8} {:>9} {:>8} {:>8} {:>8}",
            case.name, per, a, r, named, d
        );
        naming_all += named;
        total += per;
        accepted += a;
        refused += r;
        defects += d;
    }
    println!(
        "{:<26} {total:>8} {accepted:>9} {refused:>8} {naming_all:>8} {defects:>8}   ({:.0} s, seed {seed})",
        "all",
        t0.elapsed().as_secs_f64()
    );
    println!("naming: refusals whose message names the mutated file");
    if defects > 0 {
        return Err(format!("{defects} defects").into());
    }
    Ok(())
}
