//! Hostile inputs and output safety (issue 15), through the binary: every defect of the
//! mutation campaign as a case — damaged MCAP lengths, files far larger than their content,
//! outputs that would overwrite inputs, half result sets, a closed stdout, nothing matched,
//! and errors that must name their place. Each must end in one clear error (exit 2), never
//! a panic or an abort, and leave the inputs as they were.

mod common;

use common::{fixture, refused, s, syncal};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// Patches a u64 field of the first record with opcode `op` of an MCAP file.
fn patch_u64(bytes: &mut [u8], op: u8, field_offset: usize, value: u64) -> usize {
    let mut pos = 8;
    while pos + 9 <= bytes.len() {
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
        if bytes[pos] == op {
            let at = pos + 9 + field_offset;
            bytes[at..at + 8].copy_from_slice(&value.to_le_bytes());
            return pos;
        }
        pos += 9 + len;
    }
    panic!("no record {op:#04x}");
}

#[test]
fn a_chunk_claiming_an_absurd_size_is_an_error_at_its_offset_not_an_abort() {
    let d = tempfile::tempdir().unwrap();
    let mut bytes = std::fs::read(fixture("mcap/husky/husky_cdr_zstd.mcap")).unwrap();
    // The chunk's uncompressed_size (content offset 16) → 3.9e18 bytes.
    let at = patch_u64(&mut bytes, 0x06, 16, 3_912_502_176_278_118_478);
    let p = d.path().join("bad.mcap");
    std::fs::write(&p, &bytes).unwrap();
    let o = syncal(&["ingest", "--list-topics", s(&p)]);
    refused(&o, &[&format!("byte {at}"), "uncompressed bytes"]);
    // A schema record whose data claims 4 GB (its u32 length after id and two strings).
    let mut bytes = std::fs::read(fixture("mcap/rosbag2/talker.mcap")).unwrap();
    let mut pos = 8;
    loop {
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
        if bytes[pos] == 0x03 {
            let mut q = pos + 9 + 2;
            for _ in 0..2 {
                let n = u32::from_le_bytes(bytes[q..q + 4].try_into().unwrap()) as usize;
                q += 4 + n;
            }
            bytes[q..q + 4].copy_from_slice(&u32::MAX.to_le_bytes());
            break;
        }
        pos += 9 + len;
    }
    std::fs::write(&p, &bytes).unwrap();
    let o = syncal(&["ingest", "--list-topics", s(&p)]);
    refused(
        &o,
        &[
            &format!("byte {pos}"),
            "schema data claims 4294967295 bytes",
        ],
    );
}

#[test]
fn a_schema_declaring_a_hundred_million_strings_is_read_without_expanding_it() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("huge.mcap");
    let f = std::fs::File::create(&p).unwrap();
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .create(std::io::BufWriter::new(f))
        .unwrap();
    let schema = "std_msgs/Header header\nstring[100000000] s\n================================================================================\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n================================================================================\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";
    let sid = w
        .add_schema("pkg/msg/Huge", "ros2msg", schema.as_bytes())
        .unwrap();
    let ch = w
        .add_channel(sid, "/huge", "cdr", &BTreeMap::new())
        .unwrap();
    // A header and a string array cut short.
    let mut data = vec![0, 1, 0, 0];
    data.extend(1_700_000_000i32.to_le_bytes());
    data.extend(0u32.to_le_bytes());
    data.extend(1u32.to_le_bytes());
    data.push(0);
    w.write_to_known_channel(
        &mcap::records::MessageHeader {
            channel_id: ch,
            sequence: 1,
            log_time: 1,
            publish_time: 1,
        },
        &data,
    )
    .unwrap();
    w.finish().unwrap();
    drop(w);
    let o = syncal(&["ingest", "--list-topics", s(&p)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = d.path().join("e.csv");
    let o = syncal(&[
        "ingest",
        "--trajectory",
        s(&p),
        "--events",
        s(&p),
        "--events-topic",
        "/huge",
        "-o",
        s(&out),
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
}

/// A sparse file of `len` zero bytes (no disk, no time).
fn sparse(path: &Path, len: u64) {
    let f = std::fs::File::create(path).unwrap();
    f.set_len(len).unwrap();
}

#[test]
fn huge_files_are_refused_from_their_size_or_first_bytes() {
    let d = tempfile::tempdir().unwrap();
    let ev = fixture("demo/events.csv");
    let out = d.path().join("x.csv");
    // 2 GiB + 1 byte: not a whole number of SBET records, said from the size alone.
    let sbet = d.path().join("big.out");
    sparse(&sbet, (2u64 << 30) + 1);
    let o = syncal(&[
        "ingest",
        "--trajectory",
        s(&sbet),
        "--gps-week",
        "2100",
        "--events",
        s(&ev),
        "-o",
        s(&out),
    ]);
    // 2 GiB + 1 = 15 790 320 records of 136 bytes + 129 bytes.
    refused(&o, &["byte 2147483520", "not a multiple of 136"]);
    // 2 GiB of zeros named .mcap: no magic at byte 0.
    let mcap = d.path().join("big.mcap");
    sparse(&mcap, 2u64 << 30);
    refused(
        &syncal(&["ingest", "--list-topics", s(&mcap)]),
        &["byte 0", "magic"],
    );
    // The same as a CSV log, events file, project and thresholds: binary at byte 0, or
    // larger than any settings file.
    let csv = d.path().join("big.csv");
    sparse(&csv, 2u64 << 30);
    let o = syncal(&[
        "ingest",
        "--trajectory",
        s(&csv),
        "--events",
        s(&ev),
        "-o",
        s(&out),
    ]);
    refused(&o, &["big.csv, byte 0", "not a text file"]);
    let o = syncal(&[
        "ingest",
        "--trajectory",
        s(&fixture("sbet/leeward_sbet.out")),
        "--gps-week",
        "2100",
        "--events",
        s(&csv),
        "-o",
        s(&out),
    ]);
    refused(&o, &["big.csv, byte 0"]);
    let toml = d.path().join("project.toml");
    sparse(&toml, 2u64 << 30);
    refused(
        &syncal(&["adjust", s(&toml), "-o", s(&d.path().join("o"))]),
        &["at most"],
    );
    let qa = d.path().join("qa.toml");
    sparse(&qa, 2u64 << 30);
    let proj = fixture("example-project/project.toml");
    refused(
        &syncal(&["qa", s(&proj), "--thresholds", s(&qa)]),
        &["qa.toml", "at most"],
    );
    assert!(!out.exists());
}

/// The example project copied into `dir`.
fn copy_example(dir: &Path) -> PathBuf {
    for f in std::fs::read_dir(fixture("example-project")).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, dir.join(f.file_name().unwrap())).unwrap();
    }
    dir.join("project.toml")
}

#[test]
fn an_output_is_never_an_input() {
    let d = tempfile::tempdir().unwrap();
    let proj = d.path().join("proj");
    std::fs::create_dir(&proj).unwrap();
    let project = copy_example(&proj);
    let points = std::fs::read(proj.join("points.csv")).unwrap();
    let o = syncal(&["adjust", s(&project), "-o", s(&proj), "--quiet"]);
    refused(
        &o,
        &[
            "would overwrite the input",
            "proj/images.csv",
            "[files] images",
        ],
    );
    assert_eq!(std::fs::read(proj.join("points.csv")).unwrap(), points);
    // A parent of the inputs is refused too (it would be replaced as a whole).
    let o = syncal(&["adjust", s(&project), "-o", s(d.path()), "--quiet"]);
    refused(&o, &["would overwrite the input"]);
    // ingest: the output is the trajectory, or the events file.
    let log = proj.join("trajectory.csv");
    let ev = proj.join("events.csv");
    let before = std::fs::read(&log).unwrap();
    let o = syncal(&[
        "ingest",
        "--trajectory",
        s(&log),
        "--events",
        s(&ev),
        "-o",
        s(&log),
    ]);
    refused(&o, &["--trajectory"]);
    assert_eq!(std::fs::read(&log).unwrap(), before);
    let o = syncal(&[
        "ingest",
        "--trajectory",
        s(&log),
        "--events",
        s(&ev),
        "-o",
        s(&ev),
    ]);
    refused(&o, &["--events"]);
}

#[test]
fn result_sets_are_all_or_nothing_and_never_sweep_away_other_files() {
    let d = tempfile::tempdir().unwrap();
    let project = copy_example(d.path());
    let out = d.path().join("out");
    let o = syncal(&["adjust", s(&project), "-o", s(&out), "--quiet", "--html"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let first = std::fs::read(out.join("report.json")).unwrap();
    // Without --html the new set has no page: none is left over from the first run.
    let o = syncal(&["adjust", s(&project), "-o", s(&out), "--quiet"]);
    assert!(o.status.success());
    assert!(!out.join("report.html").exists());
    assert_eq!(std::fs::read(out.join("report.json")).unwrap(), first);
    // A run that fails (a damaged project) leaves the earlier set whole.
    let bad = d.path().join("bad.toml");
    let text = std::fs::read_to_string(&project).unwrap();
    std::fs::write(&bad, text.replace("c_mm = 150.0", "c_mm = 0.0")).unwrap();
    refused(
        &syncal(&["adjust", s(&bad), "-o", s(&out), "--quiet"]),
        &["cameras[0].c_mm"],
    );
    assert_eq!(std::fs::read(out.join("report.json")).unwrap(), first);
    // A folder with someone else's files is not a result folder: refused, files kept.
    let mine = d.path().join("mine");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("thesis.tex"), "x").unwrap();
    refused(
        &syncal(&["adjust", s(&project), "-o", s(&mine), "--quiet"]),
        &["holds other files", "thesis.tex"],
    );
    assert!(mine.join("thesis.tex").exists());
    // Nothing but the result folders is left beside them.
    let stray: Vec<String> = std::fs::read_dir(d.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".syncal"))
        .collect();
    assert!(stray.is_empty(), "{stray:?}");
}

#[test]
fn a_closed_stdout_ends_quietly_with_a_non_zero_status() {
    let d = tempfile::tempdir().unwrap();
    let project = copy_example(d.path());
    let mut child = Command::new(env!("CARGO_BIN_EXE_syncal"))
        .args([
            "adjust",
            s(&project),
            "-o",
            s(&d.path().join("o")),
            "--json",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The reader goes away before anything is written (as `| head -0` would).
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        !err.contains("panicked") && !err.contains("Broken pipe"),
        "{err}"
    );
}

#[test]
fn nothing_matched_is_an_error_even_when_refusals_are_skipped() {
    let d = tempfile::tempdir().unwrap();
    let ev = d.path().join("late.csv");
    std::fs::write(&ev, "image_id,gps_sow_s\nA,100\nB,101\n").unwrap();
    let out = d.path().join("x.csv");
    let o = syncal(&[
        "ingest",
        "--trajectory",
        s(&fixture("sbet/leeward_sbet.out")),
        "--gps-week",
        "2100",
        "--events",
        s(&ev),
        "--skip-refused",
        "-o",
        s(&out),
    ]);
    refused(&o, &["no exposure could be interpolated", "all 2 refused"]);
    assert!(!out.exists());
}

#[test]
fn bad_values_are_named_by_their_place() {
    let d = tempfile::tempdir().unwrap();
    let project = copy_example(d.path());
    let text = std::fs::read_to_string(&project).unwrap();
    let run = |name: &str, edited: String| {
        let p = d.path().join(name);
        std::fs::write(&p, edited).unwrap();
        syncal(&["adjust", s(&p), "-o", s(&d.path().join("out")), "--quiet"])
    };
    // σ ≤ 0, NaN in a prior, c = 0: the key and its line.
    let o = run(
        "s.toml",
        text.replacen("image_mm = [\n    0.005", "image_mm = [\n    -0.005", 1),
    );
    refused(&o, &["s.toml, line 54", "sigmas.image_mm", "positive"]);
    let o = run(
        "p.toml",
        text.replace("[priors]", "[priors]\ndt_ms = { value = nan, sigma = 5.0 }"),
    );
    refused(&o, &["priors.dt_ms", "finite"]);
    // A missing table named with the key that names it.
    let o = run(
        "m.toml",
        text.replace("points = \"points.csv\"", "points = \"nope.csv\""),
    );
    refused(&o, &["files.points", "nope.csv"]);
    // Not UTF-8: the byte offset.
    let mut bytes = text.clone().into_bytes();
    bytes[3] = 0xff;
    let p = d.path().join("u.toml");
    std::fs::write(&p, bytes).unwrap();
    refused(
        &syncal(&["adjust", s(&p), "-o", s(&d.path().join("out"))]),
        &["u.toml, byte 3"],
    );
    // A CSV line with more fields than the header: its line.
    let log = d.path().join("trajectory.csv");
    let mut lines: Vec<String> = std::fs::read_to_string(&log)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    lines[5] += ",1.0";
    std::fs::write(&log, lines.join("\n") + "\n").unwrap();
    let ev = d.path().join("events.csv");
    let out = d.path().join("x.csv");
    let o = syncal(&[
        "ingest",
        "--trajectory",
        s(&log),
        "--events",
        s(&ev),
        "-o",
        s(&out),
    ]);
    refused(&o, &["trajectory.csv, line 6", "fields"]);
    // Options out of range.
    let sbet = fixture("sbet/leeward_sbet.out");
    let base = [
        "ingest",
        "--trajectory",
        s(&sbet),
        "--gps-week",
        "2100",
        "--events",
        s(&ev),
        "-o",
        s(&out),
    ];
    refused(
        &syncal(&[&base[..], &["--max-gap-s", "nan"]].concat()),
        &["max_gap_s"],
    );
    refused(
        &syncal(&[&base[..], &["--origin", "95,0,0"]].concat()),
        &["latitude 95"],
    );
    // Negative values after --origin without '=' are values, not flags.
    let o = syncal(
        &[
            &base[..],
            &["--origin", "-21.79,-138.85,0", "--skip-refused"],
        ]
        .concat(),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("unexpected argument"), "{err}");
}

#[test]
fn image_measurements_with_unknown_ids_repeats_or_bad_numbers_are_named_by_their_line() {
    let d = tempfile::tempdir().unwrap();
    let project = copy_example(d.path());
    let path = d.path().join("image_points.csv");
    let original = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = original.lines().collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (ci, cp) = (col("image_id"), col("point_id"));
    let run = |edit: &dyn Fn(&mut Vec<String>)| {
        let mut rows: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
        edit(&mut rows);
        std::fs::write(&path, rows.join("\n") + "\n").unwrap();
        syncal(&[
            "adjust",
            s(&project),
            "-o",
            s(&d.path().join("out")),
            "--quiet",
        ])
    };
    let set = |row: &str, c: usize, v: &str| {
        let mut f: Vec<String> = row.split(',').map(String::from).collect();
        f[c] = v.into();
        f.join(",")
    };
    // An unknown point on line 7 and an unknown image on line 40: the first is the error.
    let o = run(&|r| {
        r[6] = set(&r[6], cp, "no-such-point");
        r[39] = set(&r[39], ci, "no-such-image");
    });
    refused(
        &o,
        &["image_points.csv, line 7", "point_id", "no-such-point"],
    );
    let o = run(&|r| r[12] = set(&r[12], ci, "no-such-image"));
    refused(
        &o,
        &["image_points.csv, line 13", "image_id", "no-such-image"],
    );
    // Line 30 repeats line 3 (the same point in the same image): line 30 is named.
    let o = run(&|r| r[29] = r[2].clone());
    let (img, pt) = {
        let f: Vec<&str> = lines[2].split(',').collect();
        (f[ci].to_string(), f[cp].to_string())
    };
    refused(
        &o,
        &["image_points.csv, line 30", "measured twice", &img, &pt],
    );
    // A coordinate that is not a number.
    let xc = header
        .iter()
        .position(|h| *h == "x_mm" || *h == "col_px")
        .unwrap();
    let o = run(&|r| r[20] = set(&r[20], xc, "1.2.3"));
    refused(
        &o,
        &["image_points.csv, line 21", header[xc], "not a number"],
    );
}

/// A recording another process is still writing — here rewound and rewritten in a loop,
/// the file shrinking and growing under the reader — is read, never mapped: every run
/// ends with an answer or one clear error, never a SIGBUS (a mapped file truncated under
/// its reader faults when a page past the new end is touched).
#[test]
fn a_recording_being_rewritten_while_it_is_read_never_faults() {
    use std::os::unix::process::ExitStatusExt;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    let d = tempfile::tempdir().unwrap();
    let rec = d.path().join("recording.mcap");
    let full = std::fs::read(fixture("mcap/husky/husky_cdr_zstd.mcap")).unwrap();
    std::fs::write(&rec, &full).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let writer = {
        let (rec, stop) = (rec.clone(), stop.clone());
        std::thread::spawn(move || {
            use std::io::Write;
            let mut k = 0usize;
            while !stop.load(Ordering::Relaxed) {
                let f = std::fs::OpenOptions::new().write(true).open(&rec).unwrap();
                // Truncated to a varying length, then written out again.
                f.set_len((full.len() / 7 * (1 + k % 6)) as u64).unwrap();
                let mut f = std::fs::OpenOptions::new().write(true).open(&rec).unwrap();
                f.write_all(&full).unwrap();
                k += 1;
            }
        })
    };
    for _ in 0..25 {
        let o = syncal(&["info", s(&rec)]);
        assert_eq!(
            o.status.signal(),
            None,
            "killed by a signal: {:?}",
            o.status
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked"), "{err}");
        if !o.status.success() {
            assert_eq!(o.status.code(), Some(2), "{err}");
        }
    }
    stop.store(true, Ordering::Relaxed);
    writer.join().unwrap();
    // Once the writer stops and the file settles, it reads as the recording it is.
    let o = syncal(&["info", s(&rec)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
