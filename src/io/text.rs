//! Plain-text table helpers shared by the readers: delimiter detection, field
//! splitting, and iteration over data lines with their 1-based line numbers (comment
//! and blank lines skipped, CRLF and CR-only line ends accepted). A large text is checked and parsed in pieces
//! of about 1 MiB cut at line ends ([`line_chunks`], [`chunk_lines`]), in parallel, each
//! piece knowing the number of its first line; the first fault in file order is the one
//! reported.

use crate::error::{Error, Location, Result};
use crate::io::mapped::{file_bytes, FileBytes};
use rayon::prelude::*;
use std::path::Path;

/// No line of a text input is longer than this (1 MiB): a longer one is not text.
pub const MAX_LINE_BYTES: usize = 1 << 20;

/// A text file mapped and checked: no NUL byte in its first 64 KiB, UTF-8 throughout, no
/// line over [`MAX_LINE_BYTES`] — each refusal at its byte offset or line, found without
/// copying the file.
pub struct MappedText(FileBytes);

impl MappedText {
    pub fn open(path: &Path) -> Result<MappedText> {
        let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        let map = cr_line_ends_as_lf(file_bytes(&file, path)?);
        if let Some(k) = map.iter().take(64 << 10).position(|&b| b == 0) {
            return Err(Error::input_at(
                Location::byte(path, k as u64),
                "binary data (a NUL byte): not a text file",
            ));
        }
        // Checked in pieces cut at line ends, in parallel (tables of millions of lines); a
        // '\n' byte is never inside a UTF-8 sequence, so each piece is checked on its own,
        // and the first bad piece in file order holds the first fault.
        let pieces = line_pieces(&map, CHUNK_BYTES);
        let fault = pieces
            .par_iter()
            .map(|r| check_piece(&map[r.clone()]).map(|f| (r.start, f)))
            .find_first(|f| f.is_some())
            .flatten();
        if let Some((start, fault)) = fault {
            let line_of = |at: usize| 1 + count_lines(&map[..at]);
            return Err(match fault {
                TextFault::LongLine { at } => Error::input_at(
                    Location::line(path, line_of(start + at)),
                    format!(
                        "the line is longer than {MAX_LINE_BYTES} bytes: not a text table (starts at byte {})",
                        start + at
                    ),
                ),
                TextFault::NotUtf8 { at } => Error::input_at(
                    Location::byte(path, (start + at) as u64),
                    format!(
                        "line {}: the file is not valid UTF-8 text",
                        line_of(start + at)
                    ),
                ),
            });
        }
        Ok(MappedText(map))
    }

    pub fn as_str(&self) -> &str {
        // Checked in `open`.
        std::str::from_utf8(&self.0).unwrap_or_default()
    }
}

/// Natural order of names: runs of digits compare as numbers (`IMG_9.jpg` before
/// `IMG_10.jpg`), the rest byte by byte; equal numbers with more leading zeros sort after.
pub fn natural_cmp(a: &str, b: &str) -> std::cmp::Ordering {
    use std::cmp::Ordering;
    let (a, b) = (a.as_bytes(), b.as_bytes());
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        if a[i].is_ascii_digit() && b[j].is_ascii_digit() {
            let (si, sj) = (i, j);
            while i < a.len() && a[i].is_ascii_digit() {
                i += 1;
            }
            while j < b.len() && b[j].is_ascii_digit() {
                j += 1;
            }
            let (da, db) = (&a[si..i], &b[sj..j]);
            let trim = |d: &[u8]| {
                let k = d.iter().position(|&c| c != b'0').unwrap_or(d.len());
                d[k..].to_vec()
            };
            let (ta, tb) = (trim(da), trim(db));
            let o = ta
                .len()
                .cmp(&tb.len())
                .then(ta.cmp(&tb))
                .then(da.len().cmp(&db.len()));
            if o != Ordering::Equal {
                return o;
            }
        } else {
            let o = a[i].cmp(&b[j]);
            if o != Ordering::Equal {
                return o;
            }
            i += 1;
            j += 1;
        }
    }
    (a.len() - i).cmp(&(b.len() - j))
}

/// No coordinate on Earth exceeds this in magnitude in any CRS (m, or degrees): 1e8, sixteen
/// Earth radii.
pub const MAX_COORDINATE: f64 = 1e8;

/// A coordinate read from `field` at `at`, refused by name when it cannot be on Earth.
pub fn coordinate(at: &Location, field: &str, v: f64) -> Result<f64> {
    if v.abs() > MAX_COORDINATE {
        return Err(Error::input(
            at.clone(),
            field,
            format!(
                "{} is not a coordinate on Earth (|value| > {} in any CRS)",
                crate::error::shown(v),
                crate::error::shown(MAX_COORDINATE)
            ),
        ));
    }
    Ok(v)
}

/// A text whose lines end in a lone CR (classic Mac OS, some spreadsheet exports) — a CR
/// within its first line's length limit, no LF anywhere — with every CR made an LF: the
/// same bytes at the same offsets, so lines are found and numbered as in any other file.
fn cr_line_ends_as_lf(bytes: FileBytes) -> FileBytes {
    let head = &bytes[..bytes.len().min(MAX_LINE_BYTES + 1)];
    if !head.contains(&b'\r') || bytes.contains(&b'\n') {
        return bytes;
    }
    let mut owned = bytes.to_vec();
    owned
        .iter_mut()
        .filter(|b| **b == b'\r')
        .for_each(|b| *b = b'\n');
    FileBytes::Read(owned)
}

/// What is wrong in a piece of a text file, at a byte offset in the piece.
enum TextFault {
    /// A line (starting at `at`) longer than [`MAX_LINE_BYTES`].
    LongLine { at: usize },
    /// Bytes that are not UTF-8, from `at`.
    NotUtf8 { at: usize },
}

/// The first fault of a piece of text: a line too long (checked first, as a line's fault
/// comes before the bytes after it), else bytes that are not UTF-8.
fn check_piece(piece: &[u8]) -> Option<TextFault> {
    let mut start = 0;
    for line in piece.split(|&b| b == b'\n') {
        if line.len() > MAX_LINE_BYTES {
            return Some(TextFault::LongLine { at: start });
        }
        if let Err(e) = std::str::from_utf8(line) {
            return Some(TextFault::NotUtf8 {
                at: start + e.valid_up_to(),
            });
        }
        start += line.len() + 1;
    }
    None
}

/// The size of the pieces a large text is cut into for parallel work (1 MiB).
pub const CHUNK_BYTES: usize = 1 << 20;

/// Newlines in some bytes.
fn count_lines(bytes: &[u8]) -> usize {
    bytes.iter().filter(|&&b| b == b'\n').count()
}

/// Byte ranges covering `bytes`, each about `target` bytes and ending just after a
/// newline (the last one at the end).
fn line_pieces(bytes: &[u8], target: usize) -> Vec<std::ops::Range<usize>> {
    let mut pieces = Vec::with_capacity(bytes.len() / target.max(1) + 1);
    let mut start = 0;
    while start < bytes.len() {
        let probe = start.saturating_add(target.max(1)).min(bytes.len());
        let end = match bytes[probe..].iter().position(|&b| b == b'\n') {
            Some(k) => probe + k + 1,
            None => bytes.len(),
        };
        pieces.push(start..end);
        start = end;
    }
    pieces
}

/// A text cut at line ends into pieces of about [`CHUNK_BYTES`], each with the number of
/// its first line (the text's first is `first_line`): for parsing a large table in
/// parallel, every line still known by its true number.
pub fn line_chunks(text: &str, first_line: usize) -> Vec<(usize, &str)> {
    let pieces = line_pieces(text.as_bytes(), CHUNK_BYTES);
    let counts: Vec<usize> = pieces
        .par_iter()
        .map(|r| count_lines(&text.as_bytes()[r.clone()]))
        .collect();
    let mut first = first_line;
    pieces
        .into_iter()
        .zip(counts)
        .map(|(r, n)| {
            let chunk = (first, &text[r]);
            first += n;
            chunk
        })
        .collect()
}

/// The lines of a chunk of [`line_chunks`] with their numbers, `first_line` being the
/// chunk's first (CR of CRLF removed, blank and comment lines skipped). A chunk ends at a
/// line end, so its lines are those the whole text has there.
pub fn chunk_lines<'a>(
    first_line: usize,
    chunk: &'a str,
    comment: Option<&'a str>,
) -> impl Iterator<Item = (usize, &'a str)> + 'a {
    chunk
        .lines()
        .enumerate()
        .map(move |(i, l)| (first_line + i, l.strip_suffix('\r').unwrap_or(l)))
        .filter(move |(_, l)| !is_skipped(l, comment))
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
    let mut fields = Vec::new();
    split_into(line, delimiter, &mut fields);
    fields
}

/// Splits a line into trimmed fields, appended to `fields` (a buffer kept across lines).
pub fn split_into<'a>(line: &'a str, delimiter: Delimiter, fields: &mut Vec<&'a str>) {
    match delimiter {
        Delimiter::Byte(b) => fields.extend(line.split(b as char).map(str::trim)),
        Delimiter::Whitespace => fields.extend(line.split_whitespace()),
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
    chunk_lines(1, text, comment)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn natural_order_compares_digit_runs_as_numbers() {
        let mut v = vec![
            "IMG_10.jpg",
            "IMG_9.jpg",
            "IMG_0010.jpg",
            "DJI_0100.JPG",
            "DJI_0099.JPG",
            "a",
            "IMG_9a.jpg",
        ];
        v.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(
            v,
            [
                "DJI_0099.JPG",
                "DJI_0100.JPG",
                "IMG_9.jpg",
                "IMG_9a.jpg",
                "IMG_10.jpg",
                "IMG_0010.jpg",
                "a"
            ]
        );
    }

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

    #[test]
    fn a_file_with_cr_only_line_ends_reads_as_lines_and_a_crlf_file_is_left_alone() {
        let d = tempfile::tempdir().unwrap();
        let cr = d.path().join("cr.csv");
        std::fs::write(&cr, "point_id,e_m\r# c\rA,1\rB,2\r").unwrap();
        let t = MappedText::open(&cr).unwrap();
        let lines: Vec<_> = data_lines(t.as_str(), Some("#")).collect();
        assert_eq!(lines, vec![(1, "point_id,e_m"), (3, "A,1"), (4, "B,2")]);
        let crlf = d.path().join("crlf.csv");
        std::fs::write(&crlf, "a\r\nb\r\n").unwrap();
        assert_eq!(MappedText::open(&crlf).unwrap().as_str(), "a\r\nb\r\n");
    }

    /// A text of several chunks: lines of varying length, comments, blank lines, CRLF.
    fn big_text(lines: usize) -> String {
        let mut t = String::new();
        for i in 0..lines {
            match i % 97 {
                5 => t.push_str("# a comment\n"),
                11 => t.push_str("   \r\n"),
                _ => t.push_str(&format!("row{i},{}\r\n", "x".repeat(i % 53))),
            }
        }
        t
    }

    #[test]
    fn chunks_of_a_large_text_give_the_lines_and_numbers_of_data_lines() {
        let text = big_text(120_000);
        assert!(text.len() > 4 * CHUNK_BYTES);
        let chunks = line_chunks(&text, 1);
        assert!(chunks.len() >= 4);
        // Chunks tile the text and end at line ends.
        assert_eq!(chunks.iter().map(|c| c.1.len()).sum::<usize>(), text.len());
        assert!(chunks[..chunks.len() - 1]
            .iter()
            .all(|c| c.1.ends_with('\n')));
        let by_chunks: Vec<(usize, &str)> = chunks
            .iter()
            .flat_map(|&(first, c)| chunk_lines(first, c, Some("#")))
            .collect();
        let whole: Vec<(usize, &str)> = data_lines(&text, Some("#")).collect();
        assert_eq!(by_chunks, whole);
        // A text without a final newline, and one starting at another line number.
        let t = "a\nb\n\nc";
        let lines: Vec<_> = line_chunks(t, 10)
            .into_iter()
            .flat_map(|(f, c)| chunk_lines(f, c, None))
            .collect();
        assert_eq!(lines, vec![(10, "a"), (11, "b"), (13, "c")]);
        // Small pieces: each at least the target long, cut just after a newline.
        let pieces = line_pieces(t.as_bytes(), 1);
        assert_eq!(pieces, vec![0..2, 2..4, 4..6]);
    }

    #[test]
    fn faults_deep_in_a_large_file_are_named_at_their_line_and_byte() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.csv");
        let text = big_text(120_000);
        let line_start =
            |n: usize| -> usize { text.split_inclusive('\n').take(n - 1).map(str::len).sum() };
        let message = |bytes: &[u8]| {
            std::fs::write(&path, bytes).unwrap();
            match MappedText::open(&path) {
                Ok(_) => String::from("accepted"),
                Err(e) => e.to_string(),
            }
        };
        assert_eq!(message(text.as_bytes()), "accepted");
        // Bad bytes on line 90,001 (in a late chunk) and on line 100,001: the first named.
        let mut bytes = text.clone().into_bytes();
        let (a, b) = (line_start(90_001) + 2, line_start(100_001) + 1);
        bytes[a] = 0xff;
        bytes[b] = 0xfe;
        let m = message(&bytes);
        assert!(m.contains(&format!("byte {a}")), "{m}");
        assert!(m.contains("line 90001"), "{m}");
        // A line over the limit on line 70,001, before the bad bytes: that line is named.
        let long = line_start(70_001);
        let mut with_long = text.as_bytes()[..long].to_vec();
        with_long.extend(std::iter::repeat_n(b'y', MAX_LINE_BYTES + 1));
        with_long.extend(&bytes[long..]);
        let m = message(&with_long);
        assert!(m.contains("line 70001"), "{m}");
        assert!(m.contains(&format!("starts at byte {long}")), "{m}");
    }
}
