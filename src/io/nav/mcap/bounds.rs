//! Length checks of MCAP records before anything is parsed or allocated.
//!
//! Every length a record declares — strings, byte fields, maps and arrays (byte-length
//! prefixed), a chunk's compressed and uncompressed sizes — is checked against what the
//! record holds (and, for a chunk's uncompressed size, against the largest expansion its
//! compression allows and a cap), so that a damaged or hostile file is an error at a byte
//! offset, never a huge allocation. Fields are those of the MCAP specification
//! (docs/FORMATS.md §4); bytes after the last known field are allowed (records may grow).

/// A chunk never decompresses to more than this.
pub const MAX_CHUNK_BYTES: u64 = 1 << 30;

/// The largest expansion of each compression: a zstd RLE block codes 128 KiB in 4 bytes;
/// an lz4 frame expands at most 255 times.
fn max_ratio(compression: &str) -> Option<u64> {
    match compression {
        "" => Some(1),
        "zstd" => Some(40_000),
        "lz4" => Some(300),
        _ => None,
    }
}

/// A cursor over one record's content.
struct Fields<'a> {
    b: &'a [u8],
    p: usize,
}

impl<'a> Fields<'a> {
    fn take(&mut self, n: u64, what: &str) -> Result<&'a [u8], String> {
        let left = (self.b.len() - self.p) as u64;
        if n > left {
            return Err(format!(
                "{what} claims {n} bytes at offset {} of the record, {left} remain",
                self.p
            ));
        }
        let s = &self.b[self.p..self.p + n as usize];
        self.p += n as usize;
        Ok(s)
    }
    fn u16(&mut self, what: &str) -> Result<u16, String> {
        Ok(u16::from_le_bytes(
            self.take(2, what)?.try_into().unwrap_or([0; 2]),
        ))
    }
    fn u32(&mut self, what: &str) -> Result<u32, String> {
        Ok(u32::from_le_bytes(
            self.take(4, what)?.try_into().unwrap_or([0; 4]),
        ))
    }
    fn u64(&mut self, what: &str) -> Result<u64, String> {
        Ok(u64::from_le_bytes(
            self.take(8, what)?.try_into().unwrap_or([0; 8]),
        ))
    }
    fn skip(&mut self, n: u64, what: &str) -> Result<(), String> {
        self.take(n, what).map(|_| ())
    }
    fn string(&mut self, what: &str) -> Result<&'a [u8], String> {
        let n = self.u32(what)?;
        self.take(n as u64, what)
    }
    fn bytes32(&mut self, what: &str) -> Result<&'a [u8], String> {
        let n = self.u32(what)?;
        self.take(n as u64, what)
    }
    fn bytes64(&mut self, what: &str) -> Result<&'a [u8], String> {
        let n = self.u64(what)?;
        self.take(n, what)
    }
    /// A byte-length-prefixed map of strings to strings.
    fn string_map(&mut self, what: &str) -> Result<(), String> {
        let inner = self.bytes32(what)?;
        let mut m = Fields { b: inner, p: 0 };
        while m.p < inner.len() {
            m.string(what)?;
            m.string(what)?;
        }
        Ok(())
    }
    /// A byte-length-prefixed sequence of fixed-size entries.
    fn fixed_entries(&mut self, entry: u64, what: &str) -> Result<(), String> {
        let inner = self.bytes32(what)?;
        if inner.len() as u64 % entry != 0 {
            return Err(format!(
                "{what}: {} bytes is not a whole number of {entry}-byte entries",
                inner.len()
            ));
        }
        Ok(())
    }
}

/// The checked sizes of a chunk: compression, compressed data, uncompressed size.
#[derive(Debug)]
pub struct ChunkSizes<'a> {
    pub compression: String,
    pub data: &'a [u8],
    pub uncompressed_size: u64,
}

/// Checks a chunk record's content; its sizes for decompression.
pub fn chunk(body: &[u8]) -> Result<ChunkSizes<'_>, String> {
    let mut f = Fields { b: body, p: 0 };
    f.skip(16, "chunk start/end time")?;
    let uncompressed_size = f.u64("chunk uncompressed size")?;
    f.skip(4, "chunk CRC")?;
    let compression = String::from_utf8_lossy(f.string("chunk compression")?).into_owned();
    let data = f.bytes64("chunk records")?;
    let ratio = max_ratio(&compression)
        .ok_or_else(|| format!("unknown chunk compression '{compression}' (zstd, lz4 or none)"))?;
    let most = (data.len() as u64).saturating_mul(ratio).saturating_add(64);
    if uncompressed_size > most.min(MAX_CHUNK_BYTES)
        || (compression.is_empty() && uncompressed_size != data.len() as u64)
    {
        return Err(format!(
            "chunk claims {uncompressed_size} uncompressed bytes from {} {} bytes (at most {})",
            data.len(),
            if compression.is_empty() {
                "uncompressed"
            } else {
                compression.as_str()
            },
            most.min(MAX_CHUNK_BYTES)
        ));
    }
    Ok(ChunkSizes {
        compression,
        data,
        uncompressed_size,
    })
}

/// Checks the declared lengths of one record's content against the content.
pub fn record(op: u8, body: &[u8]) -> Result<(), String> {
    let mut f = Fields { b: body, p: 0 };
    match op {
        0x01 => {
            f.string("header profile")?;
            f.string("header library")?;
        }
        0x02 => f.skip(20, "footer")?,
        0x03 => {
            f.u16("schema id")?;
            f.string("schema name")?;
            f.string("schema encoding")?;
            f.bytes32("schema data")?;
        }
        0x04 => {
            f.skip(4, "channel ids")?;
            f.string("channel topic")?;
            f.string("channel message encoding")?;
            f.string_map("channel metadata")?;
        }
        0x05 => f.skip(22, "message header")?,
        0x06 => {
            chunk(body)?;
        }
        0x07 => {
            f.u16("message index channel")?;
            f.fixed_entries(16, "message index records")?;
        }
        0x08 => {
            f.skip(32, "chunk index offsets")?;
            f.fixed_entries(10, "chunk index message index offsets")?;
            f.skip(8, "chunk index message index length")?;
            f.string("chunk index compression")?;
            f.skip(16, "chunk index sizes")?;
        }
        0x09 => {
            f.skip(16, "attachment times")?;
            f.string("attachment name")?;
            f.string("attachment media type")?;
            f.bytes64("attachment data")?;
            f.skip(4, "attachment CRC")?;
        }
        0x0A => {
            f.skip(40, "attachment index")?;
            f.string("attachment index name")?;
            f.string("attachment index media type")?;
        }
        0x0B => {
            f.skip(42, "statistics counts and times")?;
            f.fixed_entries(10, "statistics channel message counts")?;
        }
        0x0C => {
            f.string("metadata name")?;
            f.string_map("metadata")?;
        }
        0x0D => {
            f.skip(16, "metadata index offsets")?;
            f.string("metadata index name")?;
        }
        0x0E => f.skip(17, "summary offset")?,
        0x0F => f.skip(4, "data end")?,
        _ => {}
    }
    Ok(())
}

/// Decompresses a checked chunk into exactly its uncompressed size, and checks its CRC
/// (0: not recorded).
pub fn decompress(sizes: &ChunkSizes, crc: u32) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let n = sizes.uncompressed_size;
    let mut out = Vec::with_capacity(n as usize);
    match sizes.compression.as_str() {
        "" => out.extend_from_slice(sizes.data),
        "zstd" => {
            let d = zstd::stream::read::Decoder::new(sizes.data).map_err(|e| e.to_string())?;
            d.take(n + 1)
                .read_to_end(&mut out)
                .map_err(|e| format!("zstd: {e}"))?;
        }
        "lz4" => {
            let d = lz4::Decoder::new(sizes.data).map_err(|e| e.to_string())?;
            d.take(n + 1)
                .read_to_end(&mut out)
                .map_err(|e| format!("lz4: {e}"))?;
        }
        other => return Err(format!("unknown chunk compression '{other}'")),
    }
    if out.len() as u64 != n {
        return Err(format!(
            "chunk decompresses to {} bytes, its header says {n}",
            out.len()
        ));
    }
    if crc != 0 {
        let got = crc32fast::hash(&out);
        if got != crc {
            return Err(format!(
                "chunk CRC mismatch: {got:#010x} computed, {crc:#010x} recorded"
            ));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_beyond_the_record_are_refused_before_anything_is_read() {
        // A schema whose data claims 4 GB in a 20-byte record.
        let mut b = vec![1, 0];
        b.extend(1u32.to_le_bytes());
        b.push(b'x');
        b.extend(0u32.to_le_bytes());
        b.extend(u32::MAX.to_le_bytes());
        let e = record(0x03, &b).unwrap_err();
        assert!(e.contains("schema data claims 4294967295 bytes"), "{e}");
        // A chunk that claims an absurd uncompressed size.
        let mut c = vec![0u8; 16];
        c.extend(3_912_502_176_278_118_478u64.to_le_bytes());
        c.extend(0u32.to_le_bytes());
        c.extend(4u32.to_le_bytes());
        c.extend(b"zstd");
        c.extend(8u64.to_le_bytes());
        c.extend([0u8; 8]);
        let e = chunk(&c).unwrap_err();
        assert!(e.contains("3912502176278118478 uncompressed bytes"), "{e}");
        // A map whose byte length is not a whole number of entries.
        let mut m = vec![0u8; 42];
        m.extend(7u32.to_le_bytes());
        m.extend([0u8; 7]);
        assert!(record(0x0B, &m).unwrap_err().contains("10-byte entries"));
        // Bytes after the known fields are allowed.
        let mut h = vec![];
        h.extend(0u32.to_le_bytes());
        h.extend(0u32.to_le_bytes());
        h.extend([9u8; 5]);
        assert!(record(0x01, &h).is_ok());
    }
}
