//! Replays every target's corpus (`fixtures/fuzz/<target>/`: real seed files and every input
//! a fuzzer found troublesome) through the same entry points (`syncal::fuzzing`), on the
//! stable toolchain: each must be read or refused without a panic. A target without its
//! folder, an empty folder or a folder of no target fails: nothing is skipped silently.
//! The fuzzers themselves run by hand (README).

use std::path::Path;

#[test]
fn every_saved_fuzz_input_is_read_or_refused_without_a_panic() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/fuzz");
    let mut replayed = 0;
    for (name, target) in syncal::fuzzing::TARGETS {
        let dir = root.join(name);
        let entries = std::fs::read_dir(&dir).unwrap_or_else(|e| {
            panic!("target {name} has no corpus folder {}: {e}", dir.display())
        });
        let mut here = 0;
        for e in entries {
            let p = e.unwrap().path();
            let data = std::fs::read(&p).unwrap();
            let r = std::panic::catch_unwind(|| target(&data));
            assert!(r.is_ok(), "{name}: {} panics", p.display());
            here += 1;
        }
        assert!(here > 0, "the corpus folder of target {name} is empty");
        replayed += here;
    }
    // Every folder is a target's.
    for e in std::fs::read_dir(&root).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            let n = p.file_name().unwrap().to_string_lossy().to_string();
            assert!(
                syncal::fuzzing::TARGETS.iter().any(|(t, _)| *t == n),
                "fixtures/fuzz/{n} is the folder of no target"
            );
        }
    }
    println!("replayed {replayed} saved fuzz inputs");
    // The targets also take the real files they were seeded with.
    let f = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures");
    for (target, file) in [
        ("sbet", "sbet/leeward_sbet.out"),
        ("mcap_container", "mcap/rosbag2/talker.mcap"),
        ("exposures", "example-project/exposures.csv"),
        ("sfm_models", "colmap/example-binary/images.bin"),
        ("sfm_models", "bundler/Balbianello.out"),
        (
            "sfm_models",
            "micmac/Ori-Ground_mm3d/Orientation-IMGP4167.JPG.xml",
        ),
        ("sfm_models", "micmac/GroundMeasure.xml"),
    ] {
        let data = std::fs::read(f.join(file)).unwrap();
        let t = syncal::fuzzing::TARGETS
            .iter()
            .find(|(n, _)| *n == target)
            .unwrap()
            .1;
        t(&data);
    }
}
