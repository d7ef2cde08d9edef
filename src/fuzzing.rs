//! Entry points for the fuzz targets (`fuzz/`, run by hand with `cargo +nightly fuzz`) and
//! for the stable regression test that replays what they found (`tests/fuzz_regressions.rs`,
//! inputs in `fixtures/fuzz/<target>/`). Each feeds arbitrary bytes to one reader the way
//! the program does — through a file where the reader takes a path — and ignores the
//! result: a reader may accept or refuse the bytes, but must not panic, abort or allocate
//! without bound.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The reader a target exercises.
pub type Target = fn(&[u8]);

/// Every target by name.
pub const TARGETS: [(&str, Target); 18] = [
    ("csv_trajectory", csv_trajectory),
    ("sbet", sbet),
    ("events", events),
    ("exposures", exposures),
    ("mcap_container", mcap_container),
    ("mcap_trajectory", mcap_trajectory),
    ("cdr", cdr),
    ("protobuf", protobuf),
    ("json", json),
    ("project", project),
    ("block_tables", block_tables),
    ("qa_thresholds", qa_thresholds),
    ("outcome", outcome),
    ("sfm_models", sfm_models),
    ("mrk", mrk),
    ("exif", exif),
    ("ubx", ubx),
    ("sbp", sbp),
];

fn scratch() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let base = if Path::new("/dev/shm").is_dir() {
            PathBuf::from("/dev/shm")
        } else {
            std::env::temp_dir()
        };
        let d = base.join(format!("syncal-fuzz-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&d);
        d
    })
}

/// Writes `data` as file `name` of the scratch folder.
fn file(name: &str, data: &[u8]) -> PathBuf {
    let p = scratch().join(name);
    let _ = std::fs::write(&p, data);
    p
}

/// A CSV/text trajectory log, without and with a column map; the same text as NMEA.
pub fn csv_trajectory(data: &[u8]) {
    use crate::io::nav::columns::ColumnMap;
    use crate::io::nav::csv::{read_trajectory, CsvOptions};
    let p = file("log.csv", data);
    let _ = read_trajectory(&p, &CsvOptions::default());
    let _ = crate::io::nav::nmea::read_trajectory(&p);
    let _ = crate::io::nav::rtklib::read_trajectory(&p, &[]);
    let _ = crate::io::nav::novatel::read_trajectory(&p);
    if let Ok(map) = ColumnMap::parse_cli("time=t:gps_sow_s,lat=a:deg,lon=b:deg,h=c:m") {
        let opts = CsvOptions {
            map,
            gps_week: Some(2000),
            origin: None,
            min_time: Some(crate::frames::GpsTime::EPOCH),
        };
        let _ = read_trajectory(&p, &opts);
    }
}

/// A DJI Timestamp.MRK, as events and as a trajectory (fixed photos only, and all).
pub fn mrk(data: &[u8]) {
    let p = file("flight_Timestamp.MRK", data);
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = crate::io::nav::mrk::read_events(text, &p);
    }
    let _ = crate::io::nav::mrk::read_trajectory(&p, &[1]);
    let _ = crate::io::nav::mrk::read_trajectory(&p, &[]);
}

/// An image's EXIF times: the file's tags, and a folder holding it as events (UTC with a
/// zone given, and GPS with none).
pub fn exif(data: &[u8]) {
    use crate::io::events::exif::{read_folder, read_tags, ClockScale, ExifOptions, SubSec};
    let dir = scratch().join("photos");
    let _ = std::fs::create_dir_all(&dir);
    let p = dir.join("IMG_0001.JPG");
    let _ = std::fs::write(&p, data);
    let _ = read_tags(&p);
    for opts in [
        ExifOptions {
            utc_offset_s: Some(10_800),
            subsec: SubSec::Fraction,
            scale: ClockScale::Utc,
        },
        ExifOptions {
            utc_offset_s: None,
            subsec: SubSec::Milliseconds,
            scale: ClockScale::Gps,
        },
    ] {
        let _ = read_folder(&dir, &opts);
    }
}

/// An SBET log.
pub fn sbet(data: &[u8]) {
    let p = file("log.out", data);
    let _ = crate::io::nav::sbet::read_trajectory(&p, 2100);
}

/// An events file, in the format the first byte picks.
pub fn events(data: &[u8]) {
    use crate::io::events::{read_events, EventFormat, TimeScale};
    let Some((&first, rest)) = data.split_first() else {
        return;
    };
    let (format, _) = EventFormat::NAMES[first as usize % EventFormat::NAMES.len()];
    let p = file("events.txt", rest);
    let _ = read_events(&p, format, Some(TimeScale::GpsSow));
}

/// A u-blox UBX log's time marks ([`crate::io::events::ubx`]), from bytes.
pub fn ubx(data: &[u8]) {
    let _ = crate::io::events::ubx::events_of(std::path::Path::new("fuzz.ubx"), data);
}

/// A Swift SBP log's event marks ([`crate::io::events::sbp`]), from bytes.
pub fn sbp(data: &[u8]) {
    let _ = crate::io::events::sbp::events_of(std::path::Path::new("fuzz.sbp"), data);
}

/// An exposure table.
pub fn exposures(data: &[u8]) {
    let p = file("exposures.csv", data);
    let _ = crate::io::project::exposures::read(&p);
}

/// A visitor that wants every channel and touches every message.
struct Everything(usize);

impl crate::io::nav::mcap::container::Visitor for Everything {
    fn channel(
        &mut self,
        _c: &crate::io::nav::mcap::container::Channel,
        _s: Option<&crate::io::nav::mcap::container::Schema>,
    ) -> crate::Result<bool> {
        Ok(true)
    }
    fn message(&mut self, m: &crate::io::nav::mcap::container::Message) -> crate::Result<()> {
        self.0 += m.data.len();
        Ok(())
    }
}

/// The MCAP container, both ways through it.
pub fn mcap_container(data: &[u8]) {
    use crate::io::nav::mcap::container::{read_bytes_mode, Mode};
    let p = Path::new("fuzz.mcap");
    for mode in [Mode::Indexed, Mode::Streaming] {
        for strict in [false, true] {
            let _ = read_bytes_mode(p, data, strict, mode, &mut Everything(0));
        }
    }
}

/// An MCAP log as a trajectory and as events (schemas and every decoder).
pub fn mcap_trajectory(data: &[u8]) {
    let p = file("log.mcap", data);
    let _ = crate::io::nav::mcap::read_trajectory(&p, &Default::default());
    let _ = crate::io::nav::mcap::list_topics(&p, false);
}

/// Splits `data` at the first `sep` byte: (before, after).
fn split(data: &[u8], sep: u8) -> (&[u8], &[u8]) {
    match data.iter().position(|&b| b == sep) {
        Some(k) => (&data[..k], &data[k + 1..]),
        None => (data, &[]),
    }
}

/// A ros2msg schema text and a CDR payload (separated by a NUL byte).
pub fn cdr(data: &[u8]) {
    use crate::io::nav::mcap::ros2msg::{parse_schema, Plan};
    let (schema, payload) = split(data, 0);
    let Ok(text) = std::str::from_utf8(schema) else {
        return;
    };
    let Ok(s) = parse_schema("fuzz/msg/Fuzz", text) else {
        return;
    };
    let leaves: Vec<String> = s.leaf_paths().into_iter().take(8).collect();
    let paths: Vec<&str> = leaves.iter().map(String::as_str).collect();
    if let Ok(plan) = Plan::compile(&s, &paths, &[]) {
        let mut out = vec![0.0; paths.len()];
        let _ = plan.decode(payload, &mut out, Some(&mut Vec::new()));
    }
}

/// A FileDescriptorSet and a protobuf payload (length-prefixed by a u16).
pub fn protobuf(data: &[u8]) {
    use crate::io::nav::mcap::protobuf::{Descriptors, ProtoPlan};
    if data.len() < 2 {
        return;
    }
    let n = (u16::from_le_bytes([data[0], data[1]]) as usize).min(data.len() - 2);
    let (set, payload) = data[2..].split_at(n);
    let Ok(d) = Descriptors::parse(set) else {
        return;
    };
    for name in ["foxglove.LocationFix", "foxglove.PoseInFrame", "fuzz.Fuzz"] {
        for paths in [
            &["latitude", "timestamp.seconds"][..],
            &["pose.position.x"][..],
        ] {
            if let Ok(plan) = ProtoPlan::compile(&d, name, paths) {
                let mut out = vec![0.0; paths.len()];
                let _ = plan.decode(payload, &mut out);
            }
        }
    }
}

/// A JSON message of the Foxglove schemas.
pub fn json(data: &[u8]) {
    use crate::io::nav::mcap::container::Schema;
    use crate::io::nav::mcap::decode::Decoder;
    use crate::io::nav::mcap::messages::Family;
    let schema = Schema {
        id: 1,
        name: "foxglove.LocationFix".into(),
        encoding: "jsonschema".into(),
        data: Vec::new(),
    };
    let paths = [
        "latitude",
        "timestamp.sec",
        "velocity.x",
        "position_covariance[3]",
    ];
    if let Ok(d) = Decoder::compile(&schema, Family::Json, &paths, &["frame_id"]) {
        let mut out = vec![0.0; paths.len()];
        let _ = d.decode(data, &mut out, Some(&mut Vec::new()));
    }
}

/// The example block (fixtures/example-project) copied into a scratch folder once.
fn example_block() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = scratch().join("block");
        let _ = std::fs::create_dir_all(&dir);
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/example-project");
        for f in [
            "images.csv",
            "image_points.csv",
            "points.csv",
            "exposures.csv",
        ] {
            let _ = std::fs::copy(src.join(f), dir.join(f));
        }
        // Without its full log: the tables are what is exercised.
        let text = std::fs::read_to_string(src.join("project.toml")).unwrap_or_default();
        let text: String = text
            .lines()
            .filter(|l| !l.starts_with("trajectory"))
            .map(|l| format!("{l}\n"))
            .collect();
        let _ = std::fs::write(dir.join("project.toml"), text);
        dir
    })
}

/// A project file (TOML) over the example block's tables, loaded and read.
pub fn project(data: &[u8]) {
    let p = example_block().join("fuzzed.toml");
    let _ = std::fs::write(&p, data);
    if let Ok(project) = crate::block::project::Project::load(&p) {
        let _ = crate::io::project::block::load_block(&project);
    }
}

/// One of the example block's tables (the first byte picks which) replaced by the bytes,
/// the block loaded and cross-checked.
pub fn block_tables(data: &[u8]) {
    let Some((&first, rest)) = data.split_first() else {
        return;
    };
    let dir = scratch().join("tables");
    let _ = std::fs::create_dir_all(&dir);
    let src = example_block();
    let names = [
        "images.csv",
        "image_points.csv",
        "points.csv",
        "exposures.csv",
    ];
    for f in names.iter().chain(&["project.toml"]) {
        let _ = std::fs::copy(src.join(f), dir.join(f));
    }
    let _ = std::fs::write(dir.join(names[first as usize % names.len()]), rest);
    if let Ok(project) = crate::block::project::Project::load(&dir.join("project.toml")) {
        let _ = crate::io::project::block::load_block(&project);
    }
}

/// A thresholds file of `syncal qa`.
pub fn qa_thresholds(data: &[u8]) {
    let p = file("qa.toml", data);
    let _ = crate::report::qa::Thresholds::load(&p);
}

/// An `outcome.json` of a result folder.
pub fn outcome(data: &[u8]) {
    let dir = scratch().join("result");
    let _ = std::fs::create_dir_all(&dir);
    let _ = std::fs::write(dir.join("outcome.json"), data);
    let _ = crate::report::read_document(&dir);
}

/// The AT/SfM model and ground-point readers: COLMAP (text cameras/images, binary cameras/
/// images), Bundler, OpenSfM, ground-point CSV / ODM lists, geoid grids, CRS names.
pub fn sfm_models(data: &[u8]) {
    let d = scratch().join("sfm");
    let _ = std::fs::create_dir_all(&d);
    for (a, b) in [("cameras.txt", "images.txt"), ("images.txt", "cameras.txt")] {
        let _ = std::fs::remove_file(d.join("cameras.bin"));
        let _ = std::fs::write(d.join(a), data);
        let _ = std::fs::write(d.join(b), "1 PINHOLE 10 10 5 5 5 5\n");
        let _ = crate::io::sfm::colmap::read(&d);
    }
    for (a, b) in [("cameras.bin", "images.bin"), ("images.bin", "cameras.bin")] {
        let _ = std::fs::write(d.join(a), data);
        let _ = std::fs::write(d.join(b), [0u8; 8]);
        let _ = crate::io::sfm::colmap::read(&d);
    }
    let _ = std::fs::write(d.join("list.txt"), "a.jpg\nb.jpg\n");
    let _ = crate::io::sfm::bundler::read(
        &file("bundle.out", data),
        Some(&d.join("list.txt")),
        (100, 80),
    );
    let _ = std::fs::write(d.join("tracks.csv"), data);
    let _ = std::fs::write(d.join("reconstruction.json"), data);
    let _ = crate::io::sfm::opensfm::read(&d.join("reconstruction.json"));
    let _ = crate::io::project::geoid::read(&file("g.gtx", data));
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = crate::frames::crs::Crs::parse(text);
    }
    if let Ok(crs) = crate::frames::crs::Crs::parse("EPSG:32632") {
        let map =
            crate::frames::MappingFrame::new(crate::frames::Geodetic::from_deg(45.0, 9.0, 100.0));
        let heights = crate::frames::crs::Heights::Ellipsoidal;
        let frame = crate::io::project::ground_points::GroundFrame {
            crs: Some(&crs),
            heights: &heights,
            map: &map,
            default_sigma_m: Some([0.01; 3]),
        };
        let p = file("gcps.csv", data);
        let _ = crate::io::project::ground_points::read(
            &p,
            crate::block::tables::PointKind::Gcp,
            &frame,
        );
    }
    at_readers(data);
}

/// The AT-tool readers of the same target: MicMac orientations, calibrations and GCP files,
/// Metashape cameras XML, EO tables, event image names.
fn at_readers(data: &[u8]) {
    let ori = scratch().join("Ori-Fuzz");
    let _ = std::fs::create_dir_all(&ori);
    let _ = std::fs::write(ori.join("Orientation-a.jpg.xml"), data);
    let _ = std::fs::write(ori.join("AutoCal.xml"), data);
    let _ = crate::io::sfm::micmac::read(&ori);
    let mut m = crate::io::sfm::model::Model::default();
    let p = file("pts.xml", data);
    let _ = crate::io::sfm::micmac::add_ground(&mut m, Some(&p), Some(&p));
    let _ = crate::io::sfm::metashape::read(&file("cameras.xml", data));
    let _ = crate::io::sfm::eo_table::read(&file("eo.csv", data));
    sync_pairing(data);
    let mut events = vec![crate::ingest::event::ExposureEvent {
        id: "1".into(),
        time: crate::ingest::event::EventTime::SecondsOfWeek(1.0),
        line: 1,
        camera_offset_ned_m: None,
    }];
    let _ = crate::io::events::name_events(&mut events, &file("names.txt", data));
}

/// `syncal sync`'s path from the bytes: an EO table (map frame, and up to a similarity)
/// paired with events every 10 s along a straight 70 m/s track; the bytes as events too
/// (their time order checked), and as the model's image times.
fn sync_pairing(data: &[u8]) {
    use crate::frames::{Geodetic, GpsTime, MappingFrame};
    use crate::io::sfm::import::{model_of_eo_rows, placed_centres, ModelFrame};
    use crate::sync::{synchronise, windows, Placement, SyncEvent, SyncOptions};
    use nalgebra::Vector3;
    let map = MappingFrame::new(Geodetic::from_deg(45.0, 9.0, 100.0));
    let Ok(t0) = GpsTime::from_week_sow(2300, 100_000.0) else {
        return;
    };
    let p = file("sync.csv", data);
    let events: Vec<SyncEvent> = (0..40)
        .map(|k| SyncEvent {
            id: format!("{k}"),
            t_s: 10.0 * k as f64,
        })
        .collect();
    let n = 400 * 10;
    let track = crate::sync::track::Track::new(
        (0..=n).map(|k| k as f64 * 0.1).collect(),
        (0..=n)
            .map(|k| Vector3::new(7.0 * k as f64, 0.0, 1000.0))
            .collect(),
        vec![Vector3::new(70.0, 0.0, 0.0); n + 1],
        30.0,
    );
    if let Ok((read, _)) =
        crate::io::events::read_events_noted(&p, crate::io::events::EventFormat::Auto, None)
    {
        let _ = crate::io::sync::events_of(&read, &p, t0, t0);
    }
    let Ok(table) = crate::io::sfm::eo_table::read(&p) else {
        return;
    };
    let Ok(mut model) = model_of_eo_rows(&p, &table, &map, Some(ModelFrame::Map), None, None)
    else {
        return;
    };
    if let Ok((read, _)) =
        crate::io::events::read_events_noted(&p, crate::io::events::EventFormat::Auto, None)
    {
        let _ = crate::io::sfm::sequence::attach_times(&mut model, &read, &p, t0);
    }
    let Ok(centres) = placed_centres(&model, Some(ModelFrame::Map), &map, None) else {
        return;
    };
    let Ok((images, _)) = crate::io::sfm::sequence::images_of(&model, &centres, &p, t0, t0) else {
        return;
    };
    for placement in [Placement::Known, Placement::Similarity] {
        let _ = synchronise(
            &images,
            &events,
            &track,
            &SyncOptions {
                placement,
                windows: windows(120.0, false),
                radius_m: 30.0,
                sparse_track: false,
            },
        );
    }
}
