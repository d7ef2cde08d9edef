//! Camera event marks in a raw u-blox log: UBX-TIM-TM2 messages (docs/FORMATS.md §2.10),
//! which a u-blox receiver writes when the camera's trigger reaches its EXTINT input.
//!
//! **Framing** (u-blox interface description, "UBX frame structure"): `0xB5 0x62`, class,
//! id, a little-endian u16 payload length, the payload, and the two-byte 8-bit Fletcher
//! checksum `CK_A, CK_B` over class, id, length and payload. A log interleaves UBX frames
//! with NMEA and RTCM; bytes outside UBX frames are skipped, as u-blox's own tools do.
//! A frame whose checksum fails is skipped and counted (the first one's byte offset in a
//! note), as u-center and pyubx2 resynchronise past it; a file without one valid frame is
//! refused, as is a TIM-TM2 of the wrong length.
//!
//! **TIM-TM2** (class 0x0D, id 0x03, 28 bytes): `ch` u8 (0 = EXTINT0), `flags` u8 (bit 0
//! mode, bit 1 run, bit 2 newFallingEdge, bits 3–4 timeBase: 0 receiver, 1 GNSS, 2 UTC,
//! bit 5 utc available, bit 6 time valid, bit 7 newRisingEdge), `count` u16 (rising
//! edges), `wnR` u16, `wnF` u16, `towMsR` u32 (ms), `towSubMsR` u32 (ns), `towMsF` u32,
//! `towSubMsF` u32, `accEst` u32 (ns). One event per new rising edge
//! (`newRisingEdge` set; a message that repeats the last edge is not a second event) whose
//! time is valid; the event's time is `wnR`, `towMsR` + `towSubMsR` exactly to the ns.
//! Its id is the rising-edge counter (`EXTINTn-count` where a log has marks on both inputs);
//! its `line` is its ordinal among the events (a binary log has no lines; as for MCAP).
//!
//! **Time base**: GNSS (1) is taken as GPS time, the time base of a receiver configured
//! with GPS as its primary system (the default; a note says so); UTC (2) is converted
//! through the leap-second table; a receiver-time mark (0) is refused, since receiver time
//! is not tied to GNSS time.

use crate::error::{Error, Location, Result};
use crate::frames::GpsTime;
use crate::ingest::event::{EventTime, ExposureEvent};
use std::path::Path;

const SYNC: [u8; 2] = [0xB5, 0x62];
const TIM_TM2: (u8, u8) = (0x0D, 0x03);
const TM2_LEN: usize = 28;
const NS_PER_WEEK: i64 = 604_800 * 1_000_000_000;

/// Whether bytes begin like a UBX log: a valid frame within the first 4 KiB.
pub fn is_ubx(bytes: &[u8]) -> bool {
    let head = &bytes[..bytes.len().min(4096)];
    (0..head.len().saturating_sub(1))
        .filter(|&k| head[k..].starts_with(&SYNC))
        .any(|k| matches!(frame_at(bytes, k), Frame::Valid { .. }))
}

/// What starts at a sync word.
enum Frame<'a> {
    Valid {
        class: u8,
        id: u8,
        payload: &'a [u8],
        next: usize,
    },
    BadChecksum,
    /// The file ends inside the frame.
    Truncated,
}

/// The frame whose sync word is at `k`.
fn frame_at(bytes: &[u8], k: usize) -> Frame<'_> {
    let Some(head) = bytes.get(k..k + 6) else {
        return Frame::Truncated;
    };
    let len = u16::from_le_bytes([head[4], head[5]]) as usize;
    let Some(body) = bytes.get(k + 2..k + 6 + len) else {
        return Frame::Truncated;
    };
    let Some(ck) = bytes.get(k + 6 + len..k + 8 + len) else {
        return Frame::Truncated;
    };
    let (mut a, mut b) = (0u8, 0u8);
    for &x in body {
        a = a.wrapping_add(x);
        b = b.wrapping_add(a);
    }
    let next = k + 8 + len;
    if [a, b] != ck {
        return Frame::BadChecksum;
    }
    Frame::Valid {
        class: head[2],
        id: head[3],
        payload: &body[4..],
        next,
    }
}

/// One TIM-TM2 message, decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TimeMark {
    /// Byte offset of the frame's sync word.
    pub offset: usize,
    pub channel: u8,
    pub flags: u8,
    pub count: u16,
    pub week_rising: u16,
    pub tow_ms_rising: u32,
    pub tow_sub_ns_rising: u32,
    pub accuracy_ns: u32,
}

impl TimeMark {
    fn new_rising_edge(&self) -> bool {
        self.flags & 0x80 != 0
    }
    fn time_valid(&self) -> bool {
        self.flags & 0x40 != 0
    }
    fn time_base(&self) -> u8 {
        (self.flags >> 3) & 0b11
    }
}

/// The scan of a UBX log: its time marks and what was skipped.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UbxScan {
    pub marks: Vec<TimeMark>,
    /// UBX frames with a valid checksum (of any message).
    pub frames: usize,
    /// Byte offsets of frames whose checksum failed.
    pub bad_checksums: Vec<usize>,
    /// Bytes outside UBX frames (NMEA, RTCM, noise).
    pub other_bytes: usize,
    /// Whether the file ends inside a frame (a log cut off while it was written).
    pub truncated_at: Option<usize>,
}

fn u16_at(p: &[u8], k: usize) -> u16 {
    u16::from_le_bytes([p[k], p[k + 1]])
}

fn u32_at(p: &[u8], k: usize) -> u32 {
    u32::from_le_bytes([p[k], p[k + 1], p[k + 2], p[k + 3]])
}

/// Scans the bytes of a UBX log (named `path` in messages).
pub fn scan(path: &Path, bytes: &[u8]) -> Result<UbxScan> {
    let mut out = UbxScan::default();
    let mut k = 0;
    while k < bytes.len() {
        if !bytes[k..].starts_with(&SYNC) {
            out.other_bytes += 1;
            k += 1;
            continue;
        }
        match frame_at(bytes, k) {
            Frame::Truncated => {
                out.truncated_at = Some(k);
                break;
            }
            Frame::BadChecksum => {
                // Resynchronise on the next sync word, as u-blox's tools do: the length of
                // a corrupt frame cannot be trusted.
                out.bad_checksums.push(k);
                k += 2;
            }
            Frame::Valid {
                class,
                id,
                payload,
                next,
            } => {
                out.frames += 1;
                if (class, id) == TIM_TM2 {
                    if payload.len() != TM2_LEN {
                        return Err(Error::input(
                            Location::byte(path, k as u64),
                            "TIM-TM2 length",
                            format!("{} payload bytes; UBX-TIM-TM2 has {TM2_LEN}", payload.len()),
                        ));
                    }
                    out.marks.push(TimeMark {
                        offset: k,
                        channel: payload[0],
                        flags: payload[1],
                        count: u16_at(payload, 2),
                        week_rising: u16_at(payload, 4),
                        tow_ms_rising: u32_at(payload, 8),
                        tow_sub_ns_rising: u32_at(payload, 12),
                        accuracy_ns: u32_at(payload, 24),
                    });
                }
                k = next;
            }
        }
    }
    if out.frames == 0 {
        return Err(Error::input_at(
            Location::file(path),
            "no UBX frame with a valid checksum: not a u-blox UBX log",
        ));
    }
    Ok(out)
}

/// The GPS epoch of a mark's rising edge.
fn rising_epoch(path: &Path, m: &TimeMark) -> Result<GpsTime> {
    let at = || Location::byte(path, m.offset as u64);
    if m.tow_ms_rising >= 604_800_000 || m.tow_sub_ns_rising >= 1_000_000 {
        return Err(Error::input(
            at(),
            "towMsR",
            format!(
                "{} ms + {} ns is not a time of week",
                m.tow_ms_rising, m.tow_sub_ns_rising
            ),
        ));
    }
    // Week 65 535 is 3.96e19 ns: beyond i64, so checked (the range error names wnR).
    let ns = (m.week_rising as i64)
        .checked_mul(NS_PER_WEEK)
        .and_then(|w| {
            w.checked_add(m.tow_ms_rising as i64 * 1_000_000 + m.tow_sub_ns_rising as i64)
        })
        .ok_or_else(|| {
            Error::input(
                at(),
                "wnR",
                format!("week {} is beyond the GPS time range", m.week_rising),
            )
        })?;
    let t = match m.time_base() {
        1 => GpsTime::from_ns(ns),
        2 => (crate::frames::time::GPS_EPOCH_UNIX_S * 1_000_000_000)
            .checked_add(ns)
            .ok_or(crate::frames::time::TimeError::OutOfRange(format!(
                "week {}",
                m.week_rising
            )))
            .and_then(GpsTime::from_unix_ns),
        b => {
            return Err(Error::input(
                at(),
                "timeBase",
                format!(
                    "time base {b} ({}): only GNSS (1) and UTC (2) marks can be placed on GPS time",
                    if b == 0 { "receiver time" } else { "reserved" }
                ),
            ))
        }
    };
    t.map_err(|e| Error::input(at(), "wnR", e.to_string()))
}

/// The exposure events of a UBX log, with the notes of the reading.
pub fn read_events(path: &Path) -> Result<(Vec<ExposureEvent>, Vec<String>)> {
    let bytes = crate::io::mapped::open_bytes(path)?;
    events_of(path, &bytes)
}

/// [`read_events`] on bytes already read.
pub fn events_of(path: &Path, bytes: &[u8]) -> Result<(Vec<ExposureEvent>, Vec<String>)> {
    let s = scan(path, bytes)?;
    let channels: std::collections::BTreeSet<u8> = s.marks.iter().map(|m| m.channel).collect();
    let mut events = Vec::new();
    let (mut repeated, mut invalid) = (0, 0);
    let mut bases = std::collections::BTreeSet::new();
    let mut last: std::collections::HashMap<u8, u16> = std::collections::HashMap::new();
    let mut accuracy_ns = Vec::new();
    for m in &s.marks {
        if !m.new_rising_edge() || last.get(&m.channel) == Some(&m.count) {
            repeated += 1;
            continue;
        }
        if !m.time_valid() {
            invalid += 1;
            continue;
        }
        last.insert(m.channel, m.count);
        bases.insert(m.time_base());
        accuracy_ns.push(m.accuracy_ns as f64);
        let id = if channels.len() > 1 {
            format!("EXTINT{}-{}", m.channel, m.count)
        } else {
            m.count.to_string()
        };
        events.push(ExposureEvent {
            id,
            time: EventTime::Gps(rising_epoch(path, m)?),
            line: events.len() + 1,
            camera_offset_ned_m: None,
        });
    }
    let mut notes = vec![format!(
        "u-blox UBX log: {} TIM-TM2 marks in {} valid frames → {} events (rising edges; ids are the edge counter{})",
        s.marks.len(),
        s.frames,
        events.len(),
        if channels.len() > 1 { " per EXTINT input" } else { "" }
    )];
    if bases.contains(&1) {
        notes.push(
            "TIM-TM2 time base GNSS taken as GPS time (a receiver with GPS as its primary system)"
                .into(),
        );
    }
    if bases.contains(&2) {
        notes.push("TIM-TM2 time base UTC converted to GPS time with the leap-second table".into());
    }
    if let Some(a) = crate::sync::align::median_of(accuracy_ns) {
        notes.push(format!("TIM-TM2 accuracy estimate: median {a:.0} ns"));
    }
    if repeated > 0 {
        notes.push(format!(
            "{repeated} TIM-TM2 messages without a new rising edge (the last edge repeated) not taken as events"
        ));
    }
    if invalid > 0 {
        notes.push(format!(
            "warning: {invalid} rising edges before the receiver's time was valid skipped"
        ));
    }
    notes.extend(super::framing::framing_notes(
        "a UBX",
        "checksum",
        &s.bad_checksums,
        s.truncated_at,
    ));
    Ok((events, notes))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A UBX frame with its checksum.
    fn frame(class: u8, id: u8, payload: &[u8]) -> Vec<u8> {
        let mut f = vec![0xB5, 0x62, class, id];
        f.extend_from_slice(&(payload.len() as u16).to_le_bytes());
        f.extend_from_slice(payload);
        let (mut a, mut b) = (0u8, 0u8);
        for &x in &f[2..] {
            a = a.wrapping_add(x);
            b = b.wrapping_add(a);
        }
        f.extend([a, b]);
        f
    }

    fn tm2(flags: u8, count: u16, week: u16, tow_ms: u32, sub_ns: u32) -> Vec<u8> {
        let mut p = vec![0u8, flags];
        p.extend(count.to_le_bytes());
        p.extend(week.to_le_bytes());
        p.extend(week.to_le_bytes());
        p.extend(tow_ms.to_le_bytes());
        p.extend(sub_ns.to_le_bytes());
        p.extend((tow_ms + 5).to_le_bytes());
        p.extend(0u32.to_le_bytes());
        p.extend(25u32.to_le_bytes());
        frame(0x0D, 0x03, &p)
    }

    #[test]
    fn utc_marks_go_through_the_leap_seconds_and_receiver_time_is_refused() {
        let p = Path::new("t.ubx");
        // flags: new rising edge, time valid, time base UTC (2 << 3).
        let bytes = tm2(0x80 | 0x40 | (2 << 3), 1, 2300, 302_400_000, 7);
        let (e, notes) = events_of(p, &bytes).unwrap();
        let EventTime::Gps(t) = e[0].time else {
            panic!()
        };
        // GPS is 18 s ahead of UTC in 2024.
        let gnss = GpsTime::from_ns(2300 * NS_PER_WEEK + 302_400_000_000_000 + 7).unwrap();
        assert_eq!(t.ns() - gnss.ns(), 18_000_000_000);
        assert!(notes.iter().any(|n| n.contains("leap-second")), "{notes:?}");
        let bytes = tm2(0x80 | 0x40, 1, 2300, 302_400_000, 7);
        let e = events_of(p, &bytes).unwrap_err().to_string();
        assert!(
            e.contains("byte 0") && e.contains("timeBase") && e.contains("receiver time"),
            "{e}"
        );
    }

    #[test]
    fn a_week_beyond_the_time_range_is_an_error_not_a_wrap() {
        // Found by cargo fuzz (target ubx): week 65 535 overflowed i64 nanoseconds.
        let p = Path::new("t.ubx");
        for base in [1u8, 2] {
            let bytes = tm2(0x80 | 0x40 | (base << 3), 1, u16::MAX, 1000, 0);
            let e = events_of(p, &bytes).unwrap_err().to_string();
            assert!(e.contains("byte 0") && e.contains("wnR"), "{e}");
        }
    }

    #[test]
    fn bad_checksums_are_skipped_and_counted_a_wrong_length_is_an_error() {
        let p = Path::new("t.ubx");
        let good = tm2(0x80 | 0x40 | (1 << 3), 4, 2300, 1000, 0);
        let mut bad = good.clone();
        let n = bad.len();
        bad[n - 1] ^= 0xFF;
        let mut bytes = b"$GNGGA,junk*00\r\n".to_vec();
        bytes.extend(&bad);
        bytes.extend(&good);
        let (e, notes) = events_of(p, &bytes).unwrap();
        assert_eq!(e.len(), 1);
        assert_eq!(e[0].id, "4");
        assert!(
            notes
                .iter()
                .any(|n| n
                    .contains("1 UBX frames with a bad checksum skipped, the first at byte 16")),
            "{notes:?}"
        );
        let short = frame(0x0D, 0x03, &[0u8; 20]);
        let e = events_of(p, &short).unwrap_err().to_string();
        assert!(
            e.contains("TIM-TM2 length") && e.contains("20 payload bytes"),
            "{e}"
        );
        let e = events_of(p, &bad).unwrap_err().to_string();
        assert!(e.contains("no UBX frame with a valid checksum"), "{e}");
    }
}
