//! Plain-text table helpers shared by the readers: delimiter detection, field
//! splitting, and iteration over data lines with their 1-based line numbers (comment
//! and blank lines skipped, CRLF accepted).

use crate::error::{Error, Location, Result};
use std::path::Path;

/// Reads a text file; bytes that are not UTF-8 are an error at their byte offset.
pub fn read_to_string(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    String::from_utf8(bytes).map_err(|e| {
        Error::input_at(
            Location::byte(path, e.utf8_error().valid_up_to() as u64),
            "the file is not valid UTF-8 text",
        )
    })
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
