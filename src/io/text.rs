//! Plain-text table helpers shared by the readers: delimiter detection, field
//! splitting, and iteration over data lines with their 1-based line numbers (comment
//! and blank lines skipped, CRLF accepted).

use crate::error::{Error, Location, Result};
use std::path::Path;

/// A file's bytes, mapped read-only (an empty file maps to no bytes).
pub enum Mapped {
    Empty,
    Map(memmap2::Mmap),
}

impl std::ops::Deref for Mapped {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            Mapped::Empty => &[],
            Mapped::Map(m) => m,
        }
    }
}

/// Maps an open file: its bytes without reading them into the heap.
pub fn map_file(file: &std::fs::File, path: &Path) -> Result<Mapped> {
    let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    if len == 0 {
        return Ok(Mapped::Empty);
    }
    // SAFETY: the map is read-only and private; a file changed by another process while
    // it is read gives wrong bytes (then refused as bad input), nothing worse.
    unsafe { memmap2::Mmap::map(file) }
        .map(Mapped::Map)
        .map_err(|e| Error::io(path, e))
}

/// No line of a text input is longer than this (1 MiB): a longer one is not text.
pub const MAX_LINE_BYTES: usize = 1 << 20;

/// A text file mapped and checked: no NUL byte in its first 64 KiB, UTF-8 throughout, no
/// line over [`MAX_LINE_BYTES`] — each refusal at its byte offset or line, found without
/// copying the file.
pub struct MappedText(Mapped);

impl MappedText {
    pub fn open(path: &Path) -> Result<MappedText> {
        let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        let map = map_file(&file, path)?;
        if let Some(k) = map.iter().take(64 << 10).position(|&b| b == 0) {
            return Err(Error::input_at(
                Location::byte(path, k as u64),
                "binary data (a NUL byte): not a text file",
            ));
        }
        let mut start = 0;
        for (n, line) in map.split(|&b| b == b'\n').enumerate() {
            if line.len() > MAX_LINE_BYTES {
                return Err(Error::input_at(
                    Location::line(path, n + 1),
                    format!(
                        "the line is longer than {MAX_LINE_BYTES} bytes: not a text table (starts at byte {start})"
                    ),
                ));
            }
            if let Err(e) = std::str::from_utf8(line) {
                return Err(Error::input_at(
                    Location::byte(path, (start + e.valid_up_to()) as u64),
                    format!("line {}: the file is not valid UTF-8 text", n + 1),
                ));
            }
            start += line.len() + 1;
        }
        Ok(MappedText(map))
    }

    pub fn as_str(&self) -> &str {
        // Checked in `open`.
        std::str::from_utf8(&self.0).unwrap_or_default()
    }
}

/// The largest settings file (project, thresholds, column map) read: 16 MiB.
pub const MAX_SETTINGS_BYTES: u64 = 16 << 20;

/// Reads a small text file (a settings file, a table): refused without reading when it is
/// larger than `max_bytes`; bytes that are not UTF-8 are an error at their offset.
pub fn read_small_text(path: &Path, max_bytes: u64, what: &str) -> Result<String> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    if len > max_bytes {
        return Err(Error::input_at(
            Location::file(path),
            format!("{len} bytes: {what} is at most {max_bytes} bytes"),
        ));
    }
    let mut bytes = Vec::with_capacity(len as usize);
    std::io::Read::read_to_end(&mut std::io::Read::take(file, max_bytes + 1), &mut bytes)
        .map_err(|e| Error::io(path, e))?;
    String::from_utf8(bytes).map_err(|e| {
        Error::input_at(
            Location::byte(path, e.utf8_error().valid_up_to() as u64),
            "the file is not valid UTF-8 text",
        )
    })
}

/// Reads a text file through a map; bytes that are not UTF-8 are an error at their offset.
pub fn read_to_string(path: &Path) -> Result<String> {
    Ok(MappedText::open(path)?.as_str().to_string())
}

/// How the fields of a line are separated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Delimiter {
    /// One byte: `,`, `\t` or `;`.
    Byte(u8),
    /// Runs of spaces and tabs.
    Whitespace,
}

impl Delimiter {
    /// From a user's text: `,` `;` `tab` `\t` `space` `whitespace`.
    pub fn parse(text: &str) -> Option<Self> {
        match text {
            "," | "comma" => Some(Delimiter::Byte(b',')),
            ";" | "semicolon" => Some(Delimiter::Byte(b';')),
            "\t" | "\\t" | "tab" => Some(Delimiter::Byte(b'\t')),
            " " | "space" | "whitespace" | "ws" => Some(Delimiter::Whitespace),
            _ => None,
        }
    }

    /// The delimiter of a sample line: the most frequent of `,` `\t` `;`, else whitespace.
    pub fn detect(line: &str) -> Self {
        let count = |c: char| line.chars().filter(|&x| x == c).count();
        let candidates = [(b',', count(',')), (b'\t', count('\t')), (b';', count(';'))];
        match candidates.iter().max_by_key(|(_, n)| *n) {
            Some(&(b, n)) if n > 0 => Delimiter::Byte(b),
            _ => Delimiter::Whitespace,
        }
    }
}

/// Splits a line into trimmed fields.
pub fn split_fields(line: &str, delimiter: Delimiter) -> Vec<&str> {
    match delimiter {
        Delimiter::Byte(b) => line.split(b as char).map(str::trim).collect(),
        Delimiter::Whitespace => line.split_whitespace().collect(),
    }
}

/// Whether a line is blank or a comment.
pub fn is_skipped(line: &str, comment: Option<&str>) -> bool {
    let t = line.trim();
    t.is_empty() || comment.is_some_and(|c| t.starts_with(c))
}

/// Data lines of a text with their 1-based line numbers.
pub fn data_lines<'a>(
    text: &'a str,
    comment: Option<&'a str>,
) -> impl Iterator<Item = (usize, &'a str)> + 'a {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)))
        .filter(move |(_, l)| !is_skipped(l, comment))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detects_delimiters() {
        assert_eq!(Delimiter::detect("a,b,c"), Delimiter::Byte(b','));
        assert_eq!(Delimiter::detect("a\tb\tc"), Delimiter::Byte(b'\t'));
        assert_eq!(Delimiter::detect("a;b;c"), Delimiter::Byte(b';'));
        assert_eq!(Delimiter::detect("a  b c"), Delimiter::Whitespace);
        assert_eq!(
            split_fields("  1.5   2 \t3 ", Delimiter::Whitespace),
            vec!["1.5", "2", "3"]
        );
        assert_eq!(
            split_fields("1, 2 ,3", Delimiter::Byte(b',')),
            vec!["1", "2", "3"]
        );
    }

    #[test]
    fn data_lines_skip_comments_and_blanks_with_true_line_numbers() {
        let text = "# head\r\nx,y\r\n\r\n1,2\r\n  # note\r\n3,4\r\n";
        let lines: Vec<_> = data_lines(text, Some("#")).collect();
        assert_eq!(lines, vec![(2, "x,y"), (4, "1,2"), (6, "3,4")]);
    }
}
