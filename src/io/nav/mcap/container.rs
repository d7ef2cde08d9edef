//! The MCAP container: records, chunks, summary (docs/FORMATS.md §4).
//!
//! Records are parsed by the `mcap` crate ([`mcap::parse_record`]) after [`super::bounds`]
//! has checked every length they declare; chunks are decompressed by us (zstd, lz4 or
//! none) into exactly their checked size and their CRC verified. The walk over the file is
//! ours, so that every error names the byte offset of the record (or chunk) where it
//! happened. The file is memory-mapped, not read into the heap, after its magic bytes are
//! checked.
//!
//! Two ways through a file, same messages:
//! - **indexed**: the summary has chunk indexes and channel copies — read the channels
//!   from it and only the chunks that hold a wanted channel (by their message-index map);
//! - **streaming**: everything else (no summary, no channel copies in the summary,
//!   messages outside chunks, a damaged summary): records in order from byte 8.
//!
//! Damage: a bad magic, a record that does not parse, a chunk that fails its CRC or does
//! not decompress is an error naming the byte offset. A file that simply ends early
//! (recording not closed) yields the messages before the cut and a warning — or an error
//! with `strict`.

use crate::error::{Error, Location, Result};
use mcap::records::Record;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// A schema record.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Schema {
    pub id: u16,
    pub name: String,
    pub encoding: String,
    pub data: Vec<u8>,
}

/// A channel record.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Channel {
    pub id: u16,
    pub schema_id: u16,
    pub topic: String,
    pub message_encoding: String,
    pub metadata: BTreeMap<String, String>,
}

/// One message as the visitor sees it.
#[derive(Clone, Copy, Debug)]
pub struct Message<'a> {
    pub channel_id: u16,
    pub sequence: u32,
    /// Recorder clock, ns (ROS: Unix time).
    pub log_time_ns: u64,
    pub publish_time_ns: u64,
    pub data: &'a [u8],
    /// Byte offset of the record holding the message: the message itself, or its chunk.
    pub offset: u64,
}

/// What a reader does with the file's content.
pub trait Visitor {
    /// A channel became known (with its schema, if any); return whether its messages are wanted.
    fn channel(&mut self, channel: &Channel, schema: Option<&Schema>) -> Result<bool>;
    /// A message of a wanted channel.
    fn message(&mut self, message: &Message) -> Result<()>;
    /// Every record but messages and chunks (whose records come one by one), in file
    /// order, before it is handled: the record and its byte offset.
    fn other(&mut self, _record: &Record, _offset: u64) {}
}

/// How the file was read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Indexed,
    Streaming,
}

/// The outcome of a read besides the visitor's own results.
#[derive(Clone, Debug)]
pub struct ReadReport {
    pub mode: Mode,
    pub warnings: Vec<String>,
    pub profile: String,
    pub library: String,
    pub chunks_read: usize,
    pub chunks_skipped: usize,
}

/// Maps the file (after checking its magic bytes) and walks it.
pub fn read_file(path: &Path, strict: bool, visitor: &mut dyn Visitor) -> Result<ReadReport> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut magic = [0u8; 8];
    let n = std::io::Read::read(&mut std::io::Read::take(&file, 8), &mut magic)
        .map_err(|e| Error::io(path, e))?;
    if n < 8 || magic != *mcap::MAGIC {
        return Err(err(path, 0, NOT_MCAP));
    }
    // Mapped when settled, else read: an open recording is read as one that ends early.
    let bytes = crate::io::mapped::file_bytes(&file, path)?;
    read_bytes(path, &bytes, strict, visitor)
}

const NOT_MCAP: &str = "not an MCAP file: the magic bytes \\x89MCAP0\\r\\n are missing";

/// The record at `pos`: (opcode, content, end), or None when the buffer ends first.
fn next_record(buf: &[u8], pos: usize) -> std::result::Result<(u8, &[u8], usize), (u8, u64)> {
    let op = buf.get(pos).copied().unwrap_or(0);
    let Some(len) = buf
        .get(pos + 1..pos + 9)
        .and_then(|b| b.try_into().ok())
        .map(u64::from_le_bytes)
    else {
        return Err((op, 0));
    };
    let body_start = pos + 9;
    match usize::try_from(len)
        .ok()
        .and_then(|l| l.checked_add(body_start))
        .filter(|&e| e <= buf.len())
    {
        Some(end) => Ok((op, &buf[body_start..end], end)),
        None => Err((op, len)),
    }
}

/// Parses a record whose lengths [`super::bounds::record`] accepted.
fn parse(path: &Path, offset: u64, op: u8, body: &[u8]) -> Result<Record<'static>> {
    super::bounds::record(op, body)
        .map_err(|e| err(path, offset, format!("record {op:#04x}: {e}")))?;
    mcap::parse_record(op, body)
        .map(|r| r.into_owned())
        .map_err(|e| err(path, offset, format!("record {op:#04x}: {e}")))
}

struct Walk<'p> {
    path: &'p Path,
    schemas: HashMap<u16, Schema>,
    channels: HashMap<u16, Channel>,
    wanted: HashMap<u16, bool>,
    report: ReadReport,
}

fn err(path: &Path, offset: u64, msg: impl Into<String>) -> Error {
    Error::input_at(Location::byte(path, offset), msg)
}

impl Walk<'_> {
    fn schema(&mut self, header: &mcap::records::SchemaHeader, data: &[u8]) {
        self.schemas.entry(header.id).or_insert_with(|| Schema {
            id: header.id,
            name: header.name.clone(),
            encoding: header.encoding.clone(),
            data: data.to_vec(),
        });
    }

    fn channel(&mut self, ch: Channel, offset: u64, visitor: &mut dyn Visitor) -> Result<()> {
        if self.channels.contains_key(&ch.id) {
            return Ok(());
        }
        let schema = if ch.schema_id == 0 {
            None
        } else {
            Some(self.schemas.get(&ch.schema_id).ok_or_else(|| {
                err(
                    self.path,
                    offset,
                    format!(
                        "channel {} ('{}') refers to schema {} which has not been defined",
                        ch.id, ch.topic, ch.schema_id
                    ),
                )
            })?)
        };
        let want = visitor.channel(&ch, schema)?;
        self.wanted.insert(ch.id, want);
        self.channels.insert(ch.id, ch);
        Ok(())
    }

    fn record(&mut self, rec: Record, offset: u64, visitor: &mut dyn Visitor) -> Result<()> {
        if !matches!(rec, Record::Message { .. }) {
            visitor.other(&rec, offset);
        }
        match rec {
            Record::Header(h) => {
                self.report.profile = h.profile;
                self.report.library = h.library;
            }
            Record::Schema { header, data } => self.schema(&header, &data),
            Record::Channel(c) => self.channel(
                Channel {
                    id: c.id,
                    schema_id: c.schema_id,
                    topic: c.topic,
                    message_encoding: c.message_encoding,
                    metadata: c.metadata,
                },
                offset,
                visitor,
            )?,
            Record::Message { header, data } => match self.wanted.get(&header.channel_id) {
                Some(true) => visitor.message(&Message {
                    channel_id: header.channel_id,
                    sequence: header.sequence,
                    log_time_ns: header.log_time,
                    publish_time_ns: header.publish_time,
                    data: &data,
                    offset,
                })?,
                Some(false) => {}
                None => {
                    return Err(err(
                        self.path,
                        offset,
                        format!(
                            "message on channel {} which has not been defined",
                            header.channel_id
                        ),
                    ))
                }
            },
            _ => {}
        }
        Ok(())
    }

    /// A chunk record's content at `offset`: its sizes checked, decompressed, its CRC
    /// verified, and its records walked (each checked like the file's own).
    fn chunk(&mut self, body: &[u8], offset: u64, visitor: &mut dyn Visitor) -> Result<()> {
        let sizes = super::bounds::chunk(body).map_err(|e| err(self.path, offset, e))?;
        let crc = u32::from_le_bytes(body[24..28].try_into().unwrap_or([0; 4]));
        let records = super::bounds::decompress(&sizes, crc).map_err(|e| {
            err(
                self.path,
                offset,
                format!("chunk ({}): {e}", sizes.compression),
            )
        })?;
        let mut pos = 0;
        while pos < records.len() {
            let (op, inner, end) = next_record(&records, pos).map_err(|(op, len)| {
                err(
                    self.path,
                    offset,
                    format!("chunk: record {op:#04x} at {pos} of the chunk claims {len} bytes past its end"),
                )
            })?;
            let rec = parse(self.path, offset, op, inner)?;
            self.record(rec, offset, visitor)?;
            pos = end;
        }
        self.report.chunks_read += 1;
        Ok(())
    }

    fn truncated(&mut self, strict: bool, offset: u64, what: &str) -> Result<()> {
        let msg = format!("the file ends early ({what}); kept the messages before byte {offset}");
        if strict {
            return Err(err(
                self.path,
                offset,
                format!("{msg} — refused with strict reading"),
            ));
        }
        self.report
            .warnings
            .push(format!("{}, byte {offset}: {msg}", self.path.display()));
        Ok(())
    }
}

/// Walks an MCAP file held in memory, through its index where it can.
pub fn read_bytes(
    path: &Path,
    buf: &[u8],
    strict: bool,
    visitor: &mut dyn Visitor,
) -> Result<ReadReport> {
    read_bytes_mode(path, buf, strict, Mode::Indexed, visitor)
}

/// Walks an MCAP file held in memory: `Mode::Streaming` reads every record in order
/// (attachments and metadata reach [`Visitor::other`]); `Mode::Indexed` uses the index
/// when the file has a usable one.
pub fn read_bytes_mode(
    path: &Path,
    buf: &[u8],
    strict: bool,
    prefer: Mode,
    visitor: &mut dyn Visitor,
) -> Result<ReadReport> {
    if buf.len() < 8 || &buf[..8] != mcap::MAGIC {
        return Err(err(path, 0, NOT_MCAP));
    }
    let mut walk = Walk {
        path,
        schemas: HashMap::new(),
        channels: HashMap::new(),
        wanted: HashMap::new(),
        report: ReadReport {
            mode: Mode::Streaming,
            warnings: Vec::new(),
            profile: String::new(),
            library: String::new(),
            chunks_read: 0,
            chunks_skipped: 0,
        },
    };
    if let Some(summary) = (prefer == Mode::Indexed)
        .then(|| indexable_summary(buf))
        .flatten()
    {
        walk.report.mode = Mode::Indexed;
        read_indexed(&mut walk, buf, &summary, visitor)?;
        return Ok(walk.report);
    }
    let mut pos = 8usize;
    loop {
        if pos == buf.len() {
            walk.truncated(strict, pos as u64, "no footer")?;
            break;
        }
        if buf.len() - pos < 9 {
            walk.truncated(strict, pos as u64, "a record header is cut")?;
            break;
        }
        let (op, body, end) = match next_record(buf, pos) {
            Ok(r) => r,
            Err((op, len)) => {
                walk.truncated(
                    strict,
                    pos as u64,
                    &format!("record {op:#04x} claims {len} bytes"),
                )?;
                break;
            }
        };
        if op == 0x06 {
            super::bounds::record(op, body)
                .map_err(|e| err(path, pos as u64, format!("record {op:#04x}: {e}")))?;
            walk.chunk(body, pos as u64, visitor)?;
            pos = end;
            continue;
        }
        match parse(path, pos as u64, op, body)? {
            Record::Footer(f) => {
                walk.record(Record::Footer(f), pos as u64, visitor)?;
                if buf.len() < end + 8 || &buf[end..end + 8] != mcap::MAGIC {
                    walk.truncated(strict, end as u64, "the closing magic bytes are missing")?;
                }
                break;
            }
            other => walk.record(other, pos as u64, visitor)?,
        }
        pos = end;
    }
    Ok(walk.report)
}

/// Whether the summary section (from the footer's `summary_start` to the footer) is a run
/// of records whose lengths all check, so that it can be handed to the mcap crate.
fn summary_is_sound(buf: &[u8]) -> bool {
    // Footer record: opcode 0x02, length 20, then 20 bytes, then the magic.
    let Some(footer) = buf.len().checked_sub(8 + 29) else {
        return false;
    };
    if buf[footer] != 0x02 || buf[footer + 1..footer + 9] != 20u64.to_le_bytes() {
        return false;
    }
    let start = u64::from_le_bytes(buf[footer + 9..footer + 17].try_into().unwrap_or([0; 8]));
    let Ok(mut pos) = usize::try_from(start) else {
        return false;
    };
    if start == 0 {
        return true;
    }
    if pos < 8 || pos > footer {
        return false;
    }
    while pos < footer {
        match next_record(&buf[..footer], pos) {
            Ok((op, body, end)) if super::bounds::record(op, body).is_ok() => pos = end,
            _ => return false,
        }
    }
    pos == footer
}

/// The summary, if the file can be read through its chunk indexes.
fn indexable_summary(buf: &[u8]) -> Option<mcap::Summary> {
    if !summary_is_sound(buf) {
        return None;
    }
    let summary = mcap::Summary::read(buf).ok()??;
    if summary.chunk_indexes.is_empty() || summary.channels.is_empty() {
        return None;
    }
    // Every message must be in a chunk that the index names: compare with the statistics.
    let stats = summary.stats.as_ref()?;
    if stats.chunk_count as usize != summary.chunk_indexes.len() {
        return None;
    }
    Some(summary)
}

fn read_indexed(
    walk: &mut Walk,
    buf: &[u8],
    summary: &mcap::Summary,
    visitor: &mut dyn Visitor,
) -> Result<()> {
    let path = walk.path;
    if let Ok(mut lr) = mcap::read::LinearReader::new(&buf[..buf.len().min(4096)]) {
        if let Some(Ok(Record::Header(h))) = lr.next() {
            walk.report.profile = h.profile;
            walk.report.library = h.library;
        }
    }
    let mut schemas: Vec<_> = summary.schemas.values().collect();
    schemas.sort_by_key(|s| s.id);
    for s in schemas {
        walk.schemas.insert(
            s.id,
            Schema {
                id: s.id,
                name: s.name.clone(),
                encoding: s.encoding.clone(),
                data: s.data.to_vec(),
            },
        );
    }
    let mut channels: Vec<_> = summary.channels.values().collect();
    channels.sort_by_key(|c| c.id);
    for c in channels {
        walk.channel(
            Channel {
                id: c.id,
                schema_id: c.schema.as_ref().map(|s| s.id).unwrap_or(0),
                topic: c.topic.clone(),
                message_encoding: c.message_encoding.clone(),
                metadata: c.metadata.clone(),
            },
            0,
            visitor,
        )?;
    }
    let mut indexes: Vec<_> = summary.chunk_indexes.iter().collect();
    indexes.sort_by_key(|c| c.chunk_start_offset);
    for ci in indexes {
        let wanted = ci.message_index_offsets.is_empty()
            || ci
                .message_index_offsets
                .keys()
                .any(|id| walk.wanted.get(id).copied().unwrap_or(false));
        if !wanted {
            walk.report.chunks_skipped += 1;
            continue;
        }
        let start = ci.chunk_start_offset as usize;
        let end = start
            .checked_add(ci.chunk_length as usize)
            .filter(|&e| e <= buf.len() && start + 9 <= e);
        let Some(end) = end else {
            return Err(err(
                path,
                ci.chunk_start_offset,
                "the chunk index points outside the file",
            ));
        };
        if buf[start] != 0x06 {
            return Err(err(
                path,
                start as u64,
                "the chunk index does not point at a chunk",
            ));
        }
        let body = &buf[start + 9..end];
        super::bounds::record(0x06, body)
            .map_err(|e| err(path, start as u64, format!("chunk: {e}")))?;
        walk.chunk(body, start as u64, visitor)?;
    }
    Ok(())
}
