//! Camera event marks in a Swift Navigation SBP log (Piksi, Duro): MSG_EXT_EVENT messages
//! (docs/FORMATS.md §2.11), which the receiver writes for each edge on an event pin.
//!
//! **Framing** (SBP specification, libsbp): preamble `0x55`, message type u16, sender u16,
//! payload length u8, the payload, and a CRC-16 (CCITT polynomial 0x1021, initial value 0,
//! "XMODEM") over type … payload, all little-endian. Bytes outside frames are skipped; a
//! frame whose CRC fails is skipped and counted (the first byte offset in a note), as the
//! libsbp framers resynchronise; a file without one valid frame is refused, as is an
//! MSG_EXT_EVENT of the wrong length.
//!
//! **MSG_EXT_EVENT** (0x0101, 12 bytes): `wn` u16 (GPS week), `tow` u32 (GPS ms of week,
//! rounded to the nearest ms), `ns_residual` i32 (−500 000 … 500 000 ns), `flags` u8
//! (bit 0 the pin's new level, 1 high; bit 1 time quality, 1 good), `pin` u8. The event's
//! time is `wn`, `tow` ms + `ns_residual` ns, on GPS time, exactly. A receiver set to log
//! both edges writes two messages per pulse: then the rising edges (new level high) are the
//! exposures and the falling ones are left out, with a note (a camera whose signal is
//! active-low exposes on the falling edge: set the receiver to log that edge alone). Events
//! whose time quality is not good (no navigation solution yet) are skipped and counted. Ids
//! are the events' ordinals per pin (`pinN-k` where a log has events on several pins).

use crate::error::{Error, Location, Result};
use crate::frames::GpsTime;
use crate::ingest::event::{EventTime, ExposureEvent};
use std::path::Path;

const PREAMBLE: u8 = 0x55;
const MSG_EXT_EVENT: u16 = 0x0101;
const EXT_EVENT_LEN: usize = 12;
const NS_PER_WEEK: i64 = 604_800 * 1_000_000_000;

/// CRC-16/XMODEM (polynomial 0x1021, initial 0, no reflection).
fn crc16(bytes: &[u8]) -> u16 {
    let mut crc = 0u16;
    for &b in bytes {
        crc ^= (b as u16) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x1021
            } else {
                crc << 1
            };
        }
    }
    crc
}

/// A frame at `k`: Some((type, payload, next)) if its CRC holds; Err(true) if the file
/// ends inside it, Err(false) for a bad CRC.
#[allow(clippy::type_complexity)]
fn frame_at(bytes: &[u8], k: usize) -> std::result::Result<(u16, &[u8], usize), bool> {
    let head = bytes.get(k..k + 6).ok_or(true)?;
    let len = head[5] as usize;
    let body = bytes.get(k + 1..k + 6 + len).ok_or(true)?;
    let crc = bytes.get(k + 6 + len..k + 8 + len).ok_or(true)?;
    if crc16(body) != u16::from_le_bytes([crc[0], crc[1]]) {
        return Err(false);
    }
    Ok((
        u16::from_le_bytes([head[1], head[2]]),
        &body[5..],
        k + 8 + len,
    ))
}

/// Whether bytes begin like an SBP log: two consecutive valid frames in the first 4 KiB
/// (one preamble byte alone is too common to be a sign).
pub fn is_sbp(bytes: &[u8]) -> bool {
    let head = &bytes[..bytes.len().min(4096)];
    (0..head.len())
        .filter(|&k| head[k] == PREAMBLE)
        .any(|k| matches!(frame_at(bytes, k), Ok((_, _, next)) if frame_at(bytes, next).is_ok()))
}

/// One MSG_EXT_EVENT, decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct PinEvent {
    offset: usize,
    week: u16,
    tow_ms: u32,
    ns_residual: i32,
    flags: u8,
    pin: u8,
}

/// The scan of an SBP log.
#[derive(Default)]
struct Scan {
    events: Vec<PinEvent>,
    frames: usize,
    bad_crc: Vec<usize>,
    truncated_at: Option<usize>,
}

fn scan(path: &Path, bytes: &[u8]) -> Result<Scan> {
    let mut out = Scan::default();
    let (mut k, mut after_frame) = (0, Some(0));
    while k < bytes.len() {
        if bytes[k] != PREAMBLE {
            k += 1;
            continue;
        }
        match frame_at(bytes, k) {
            Err(true) => {
                // Cut off only where a frame was due (right after the last one); a stray
                // 0x55 in other data near the end is no frame.
                if after_frame == Some(k) {
                    out.truncated_at = Some(k);
                }
                k += 1;
            }
            Err(false) => {
                if after_frame == Some(k) {
                    out.bad_crc.push(k);
                }
                k += 1;
            }
            Ok((kind, payload, next)) => {
                out.frames += 1;
                if kind == MSG_EXT_EVENT {
                    if payload.len() != EXT_EVENT_LEN {
                        return Err(Error::input(
                            Location::byte(path, k as u64),
                            "MSG_EXT_EVENT length",
                            format!(
                                "{} payload bytes; MSG_EXT_EVENT has {EXT_EVENT_LEN}",
                                payload.len()
                            ),
                        ));
                    }
                    let p = payload;
                    out.events.push(PinEvent {
                        offset: k,
                        week: u16::from_le_bytes([p[0], p[1]]),
                        tow_ms: u32::from_le_bytes([p[2], p[3], p[4], p[5]]),
                        ns_residual: i32::from_le_bytes([p[6], p[7], p[8], p[9]]),
                        flags: p[10],
                        pin: p[11],
                    });
                }
                after_frame = Some(next);
                k = next;
            }
        }
    }
    if out.frames == 0 {
        return Err(Error::input_at(
            Location::file(path),
            "no SBP frame with a valid CRC: not a Swift Navigation SBP log",
        ));
    }
    Ok(out)
}

/// The GPS epoch of an event.
fn epoch(path: &Path, e: &PinEvent) -> Result<GpsTime> {
    let at = || Location::byte(path, e.offset as u64);
    if e.tow_ms >= 604_800_000 {
        return Err(Error::input(
            at(),
            "tow",
            format!("{} ms is not a time of week", e.tow_ms),
        ));
    }
    if !(-500_000..=500_000).contains(&e.ns_residual) {
        return Err(Error::input(
            at(),
            "ns_residual",
            format!("{} ns is outside ±500 000 ns", e.ns_residual),
        ));
    }
    // Week 65 535 is 3.96e19 ns: beyond i64, so checked.
    (e.week as i64)
        .checked_mul(NS_PER_WEEK)
        .map(|w| w + e.tow_ms as i64 * 1_000_000 + e.ns_residual as i64)
        .ok_or_else(|| {
            Error::input(
                at(),
                "wn",
                format!("week {} is beyond the GPS time range", e.week),
            )
        })
        .and_then(|ns| GpsTime::from_ns(ns).map_err(|x| Error::input(at(), "wn", x.to_string())))
}

/// The exposure events of an SBP log, with the notes of the reading.
pub fn read_events(path: &Path) -> Result<(Vec<ExposureEvent>, Vec<String>)> {
    let bytes = crate::io::mapped::open_bytes(path)?;
    events_of(path, &bytes)
}

/// [`read_events`] on bytes already read.
pub fn events_of(path: &Path, bytes: &[u8]) -> Result<(Vec<ExposureEvent>, Vec<String>)> {
    let s = scan(path, bytes)?;
    let pins: std::collections::BTreeSet<u8> = s.events.iter().map(|e| e.pin).collect();
    // Pins that logged both levels: only the rising edges are exposures.
    let both: std::collections::BTreeSet<u8> = pins
        .iter()
        .copied()
        .filter(|p| {
            let on = |level| s.events.iter().any(|e| e.pin == *p && e.flags & 1 == level);
            on(0) && on(1)
        })
        .collect();
    let (mut falling, mut poor) = (0, 0);
    let mut per_pin: std::collections::BTreeMap<u8, usize> = Default::default();
    let mut events = Vec::new();
    for e in &s.events {
        if both.contains(&e.pin) && e.flags & 1 == 0 {
            falling += 1;
            continue;
        }
        if e.flags & 0b10 == 0 {
            poor += 1;
            continue;
        }
        let k = per_pin.entry(e.pin).or_default();
        *k += 1;
        let id = if pins.len() > 1 {
            format!("pin{}-{k}", e.pin)
        } else {
            k.to_string()
        };
        events.push(ExposureEvent {
            id,
            time: EventTime::Gps(epoch(path, e)?),
            line: events.len() + 1,
            camera_offset_ned_m: None,
        });
    }
    let mut notes = vec![format!(
        "Swift SBP log: {} MSG_EXT_EVENT in {} valid frames → {} events on GPS time (ids are the ordinals{})",
        s.events.len(),
        s.frames,
        events.len(),
        if pins.len() > 1 { " per pin" } else { "" }
    )];
    if falling > 0 {
        notes.push(format!(
            "both edges logged: {falling} falling edges left out, the rising edges taken as the exposures (a camera with an active-low signal exposes on the falling edge: log that edge alone)"
        ));
    }
    if poor > 0 {
        notes.push(format!(
            "warning: {poor} events without a good time quality (no navigation solution yet) skipped"
        ));
    }
    notes.extend(super::framing::framing_notes(
        "an SBP",
        "CRC",
        &s.bad_crc,
        s.truncated_at,
    ));
    Ok((events, notes))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An SBP frame with its CRC.
    fn frame(kind: u16, payload: &[u8]) -> Vec<u8> {
        let mut f = vec![PREAMBLE];
        f.extend(kind.to_le_bytes());
        f.extend(0x42u16.to_le_bytes());
        f.push(payload.len() as u8);
        f.extend_from_slice(payload);
        let crc = crc16(&f[1..]);
        f.extend(crc.to_le_bytes());
        f
    }

    fn ext(week: u16, tow: u32, residual: i32, flags: u8, pin: u8) -> Vec<u8> {
        let mut p = week.to_le_bytes().to_vec();
        p.extend(tow.to_le_bytes());
        p.extend(residual.to_le_bytes());
        p.extend([flags, pin]);
        frame(MSG_EXT_EVENT, &p)
    }

    #[test]
    fn the_crc_is_xmodem() {
        // The CRC-16/XMODEM check value.
        assert_eq!(crc16(b"123456789"), 0x31C3);
    }

    #[test]
    fn pins_ids_bad_values_and_bad_crcs() {
        let p = Path::new("t.sbp");
        let mut bytes = ext(2300, 1000, -200, 0b11, 0);
        bytes.extend(ext(2300, 2000, 300, 0b11, 1));
        let (e, _) = events_of(p, &bytes).unwrap();
        assert_eq!(e[0].id, "pin0-1");
        assert_eq!(e[1].id, "pin1-1");
        let EventTime::Gps(t) = e[0].time else {
            panic!()
        };
        assert_eq!(t.ns(), 2300 * NS_PER_WEEK + 1_000_000_000 - 200);
        let e = events_of(p, &ext(2300, 1000, 600_000, 0b11, 0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("byte 0") && e.contains("ns_residual"), "{e}");
        let mut bad = ext(2300, 1000, 0, 0b11, 0);
        let n = bad.len();
        bad[n - 1] ^= 1;
        let mut bytes = ext(2300, 500, 0, 0b11, 0);
        let at = bytes.len();
        bytes.extend(&bad);
        bytes.extend(ext(2300, 1500, 0, 0b11, 0));
        let (e, notes) = events_of(p, &bytes).unwrap();
        assert_eq!(e.len(), 2);
        assert!(
            notes.iter().any(|n| n.contains(&format!(
                "1 SBP frames with a bad CRC skipped, the first at byte {at}"
            ))),
            "{notes:?}"
        );
        let e = events_of(p, &frame(MSG_EXT_EVENT, &[0; 5]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("MSG_EXT_EVENT length"), "{e}");
        let e = events_of(p, &ext(u16::MAX, 1000, 0, 0b11, 0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("byte 0") && e.contains("'wn'"), "{e}");
    }
}
