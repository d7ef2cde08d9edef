//! The MCAP container reader against the official conformance vectors and damaged files.
//!
//! `fixtures/mcap/conformance/` holds foxglove/mcap's conformance files with their expected
//! record sequences (`X.json` next to `X.mcap`); every record we read is serialized in that
//! JSON's format and compared whole. Damaged copies (every truncation length, a flipped
//! byte in a chunk, a bad magic) must give either the messages before the damage plus a
//! warning, or one error naming a byte offset — never a panic.

use mcap::records::Record;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use syncal::error::{Error, Position};
use syncal::io::nav::mcap::container::{
    read_bytes, read_bytes_mode, Channel, Message, Mode, Schema, Visitor,
};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/mcap")
}

fn bytes(b: &[u8]) -> Value {
    Value::Array(b.iter().map(|x| json!(x.to_string())).collect())
}

fn map<K: ToString, V: ToString>(m: &BTreeMap<K, V>) -> Value {
    Value::Object(
        m.iter()
            .map(|(k, v)| (k.to_string(), json!(v.to_string())))
            .collect(),
    )
}

fn rec(ty: &str, fields: Vec<(&str, Value)>) -> Value {
    let mut f: Vec<(&str, Value)> = fields;
    f.sort_by(|a, b| a.0.cmp(b.0));
    json!({"type": ty, "fields": f.into_iter().map(|(k, v)| json!([k, v])).collect::<Vec<_>>()})
}

fn s<T: ToString>(x: T) -> Value {
    json!(x.to_string())
}

/// Records every record in the conformance JSON format.
#[derive(Default)]
struct Recorder {
    records: Vec<Value>,
    messages: Vec<Value>,
}

impl Visitor for Recorder {
    fn channel(&mut self, _c: &Channel, _s: Option<&Schema>) -> syncal::error::Result<bool> {
        Ok(true)
    }
    fn message(&mut self, m: &Message) -> syncal::error::Result<()> {
        let r = rec(
            "Message",
            vec![
                ("channel_id", s(m.channel_id)),
                ("sequence", s(m.sequence)),
                ("log_time", s(m.log_time_ns)),
                ("publish_time", s(m.publish_time_ns)),
                ("data", bytes(m.data)),
            ],
        );
        self.records.push(r.clone());
        self.messages.push(r);
        Ok(())
    }
    fn other(&mut self, r: &Record, _offset: u64) {
        let v = match r {
            Record::Header(h) => rec(
                "Header",
                vec![("library", s(&h.library)), ("profile", s(&h.profile))],
            ),
            Record::Footer(f) => rec(
                "Footer",
                vec![
                    ("summary_crc", s(f.summary_crc)),
                    ("summary_offset_start", s(f.summary_offset_start)),
                    ("summary_start", s(f.summary_start)),
                ],
            ),
            Record::Schema { header, data } => rec(
                "Schema",
                vec![
                    ("id", s(header.id)),
                    ("name", s(&header.name)),
                    ("encoding", s(&header.encoding)),
                    ("data", bytes(data)),
                ],
            ),
            Record::Channel(c) => rec(
                "Channel",
                vec![
                    ("id", s(c.id)),
                    ("schema_id", s(c.schema_id)),
                    ("topic", s(&c.topic)),
                    ("message_encoding", s(&c.message_encoding)),
                    ("metadata", map(&c.metadata)),
                ],
            ),
            Record::Attachment { header, data, .. } => rec(
                "Attachment",
                vec![
                    ("log_time", s(header.log_time)),
                    ("create_time", s(header.create_time)),
                    ("name", s(&header.name)),
                    ("media_type", s(&header.media_type)),
                    ("data", bytes(data)),
                ],
            ),
            Record::Metadata(m) => rec(
                "Metadata",
                vec![("name", s(&m.name)), ("metadata", map(&m.metadata))],
            ),
            Record::DataEnd(d) => rec("DataEnd", vec![("data_section_crc", s(d.data_section_crc))]),
            Record::Statistics(st) => rec(
                "Statistics",
                vec![
                    ("message_count", s(st.message_count)),
                    ("schema_count", s(st.schema_count)),
                    ("channel_count", s(st.channel_count)),
                    ("attachment_count", s(st.attachment_count)),
                    ("metadata_count", s(st.metadata_count)),
                    ("chunk_count", s(st.chunk_count)),
                    ("message_start_time", s(st.message_start_time)),
                    ("message_end_time", s(st.message_end_time)),
                    ("channel_message_counts", map(&st.channel_message_counts)),
                ],
            ),
            Record::ChunkIndex(c) => rec(
                "ChunkIndex",
                vec![
                    ("message_start_time", s(c.message_start_time)),
                    ("message_end_time", s(c.message_end_time)),
                    ("chunk_start_offset", s(c.chunk_start_offset)),
                    ("chunk_length", s(c.chunk_length)),
                    ("message_index_offsets", map(&c.message_index_offsets)),
                    ("message_index_length", s(c.message_index_length)),
                    ("compression", s(&c.compression)),
                    ("compressed_size", s(c.compressed_size)),
                    ("uncompressed_size", s(c.uncompressed_size)),
                ],
            ),
            Record::AttachmentIndex(a) => rec(
                "AttachmentIndex",
                vec![
                    ("offset", s(a.offset)),
                    ("length", s(a.length)),
                    ("log_time", s(a.log_time)),
                    ("create_time", s(a.create_time)),
                    ("data_size", s(a.data_size)),
                    ("name", s(&a.name)),
                    ("media_type", s(&a.media_type)),
                ],
            ),
            Record::MetadataIndex(m) => rec(
                "MetadataIndex",
                vec![
                    ("offset", s(m.offset)),
                    ("length", s(m.length)),
                    ("name", s(&m.name)),
                ],
            ),
            Record::SummaryOffset(o) => rec(
                "SummaryOffset",
                vec![
                    ("group_opcode", s(o.group_opcode)),
                    ("group_start", s(o.group_start)),
                    ("group_length", s(o.group_length)),
                ],
            ),
            // The conformance dumps list chunk contents, not chunks or message indexes.
            Record::MessageIndex(_) | Record::Chunk { .. } => return,
            Record::Unknown { opcode, .. } => json!({"type": "Unknown", "opcode": opcode}),
            Record::Message { .. } => return,
        };
        self.records.push(v);
    }
}

fn conformance_files() -> Vec<PathBuf> {
    let mut v = Vec::new();
    for dir in std::fs::read_dir(fixtures().join("conformance")).unwrap() {
        for f in std::fs::read_dir(dir.unwrap().path()).unwrap() {
            let p = f.unwrap().path();
            if p.extension().is_some_and(|e| e == "mcap") {
                v.push(p);
            }
        }
    }
    v.sort();
    v
}

#[test]
fn every_conformance_file_reads_with_exactly_the_expected_records() {
    let files = conformance_files();
    assert_eq!(files.len(), 62);
    let mut indexed = 0;
    for f in &files {
        let buf = std::fs::read(f).unwrap();
        let expected: Value =
            serde_json::from_slice(&std::fs::read(f.with_extension("json")).unwrap()).unwrap();
        let mut r = Recorder::default();
        let rep = read_bytes_mode(f, &buf, true, Mode::Streaming, &mut r)
            .unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert!(
            rep.warnings.is_empty(),
            "{}: {:?}",
            f.display(),
            rep.warnings
        );
        assert_eq!(
            Value::Array(r.records.clone()),
            expected["records"],
            "{}",
            f.display()
        );
        // The indexed path (where the file allows it) yields the same messages.
        let mut ri = Recorder::default();
        let rep = read_bytes(f, &buf, true, &mut ri).unwrap();
        if rep.mode == Mode::Indexed {
            indexed += 1;
        }
        assert_eq!(ri.messages, r.messages, "{} ({:?})", f.display(), rep.mode);
    }
    // The rch-rsh-st-sum variants with chunk indexes are read through the index.
    assert!(indexed >= 4, "{indexed} files read through their index");
}

fn byte_position(e: &Error) -> Option<u64> {
    match e {
        Error::Input { location, .. } => match location.position {
            Position::Byte(b) => Some(b),
            _ => None,
        },
        _ => None,
    }
}

#[test]
fn a_truncated_file_keeps_what_came_before_or_is_refused_when_strict() {
    for name in [
        "TenMessages/TenMessages-ch-chx-mx-st-sum.mcap",
        "TenMessages/TenMessages-st.mcap",
    ] {
        let f = fixtures().join("conformance").join(name);
        let buf = std::fs::read(&f).unwrap();
        let mut full = Recorder::default();
        read_bytes(&f, &buf, true, &mut full).unwrap();
        assert_eq!(full.messages.len(), 10);
        for cut in 0..buf.len() {
            let part = &buf[..cut];
            let mut r = Recorder::default();
            match read_bytes(&f, part, false, &mut r) {
                Ok(rep) => {
                    assert!(!rep.warnings.is_empty(), "{name} cut at {cut}: no warning");
                    assert!(rep.warnings[0].contains("ends early"), "{:?}", rep.warnings);
                    assert_eq!(
                        r.messages[..],
                        full.messages[..r.messages.len()],
                        "{name} cut at {cut}"
                    );
                }
                Err(e) => {
                    // Only the magic can be missing this early.
                    assert!(cut < 8, "{name} cut at {cut}: {e}");
                    assert_eq!(byte_position(&e), Some(0), "{e}");
                }
            }
            let mut r = Recorder::default();
            let e = read_bytes(&f, part, true, &mut r)
                .expect_err("strict reading refuses a truncated file");
            assert!(byte_position(&e).is_some(), "{e}");
        }
    }
}

/// Top-level records: (offset, opcode, length).
fn records_of(buf: &[u8]) -> Vec<(usize, u8, usize)> {
    let mut v = Vec::new();
    let mut pos = 8;
    while pos + 9 <= buf.len() {
        let len = u64::from_le_bytes(buf[pos + 1..pos + 9].try_into().unwrap()) as usize;
        v.push((pos, buf[pos], len));
        if buf[pos] == 0x02 {
            break;
        }
        pos += 9 + len;
    }
    v
}

#[test]
fn a_corrupt_chunk_and_a_bad_magic_are_errors_at_their_byte_offset() {
    // lz4 chunks with CRCs (re-chunked by python mcap): flip one byte in the middle of the
    // third chunk's compressed records.
    let f = fixtures().join("husky/husky_cdr_lz4.mcap");
    let mut buf = std::fs::read(&f).unwrap();
    let chunks: Vec<_> = records_of(&buf)
        .into_iter()
        .filter(|r| r.1 == 0x06)
        .collect();
    assert!(chunks.len() >= 3);
    let (off, _, len) = chunks[2];
    buf[off + 9 + len / 2] ^= 0x5a;
    for mode in [Mode::Streaming, Mode::Indexed] {
        let mut r = Recorder::default();
        let e = read_bytes_mode(&f, &buf, false, mode, &mut r).expect_err("corrupt chunk");
        assert_eq!(byte_position(&e), Some(off as u64), "{e}");
        assert!(e.to_string().contains("chunk (lz4)"), "{e}");
    }
    let mut bad = std::fs::read(fixtures().join("rosbag2/talker.mcap")).unwrap();
    bad[1] = b'X';
    let e = read_bytes(&f, &bad, false, &mut Recorder::default()).unwrap_err();
    assert_eq!(byte_position(&e), Some(0));
    assert!(e.to_string().contains("magic"), "{e}");
}

#[test]
fn the_index_skips_chunks_without_wanted_channels() {
    // husky zstd: 8 chunks; wanting only a channel that is in none of them reads none.
    struct Only(&'static str, usize);
    impl Visitor for Only {
        fn channel(&mut self, c: &Channel, _s: Option<&Schema>) -> syncal::error::Result<bool> {
            Ok(c.topic == self.0)
        }
        fn message(&mut self, _m: &Message) -> syncal::error::Result<()> {
            self.1 += 1;
            Ok(())
        }
    }
    let f = fixtures().join("husky/husky_cdr_zstd.mcap");
    let buf = std::fs::read(&f).unwrap();
    let mut v = Only("/fix", 0);
    let rep = read_bytes(&f, &buf, true, &mut v).unwrap();
    assert_eq!(rep.mode, Mode::Indexed);
    assert_eq!(v.1, 989);
    assert_eq!(rep.chunks_read + rep.chunks_skipped, 8);
    let mut v = Only("/nothing", 0);
    let rep = read_bytes(&f, &buf, true, &mut v).unwrap();
    assert_eq!((v.1, rep.chunks_read, rep.chunks_skipped), (0, 0, 8));
    assert_eq!(rep.profile, "ros2");
}
