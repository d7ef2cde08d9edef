//! Typed errors of the library. Only `main` turns them into messages and exit codes.
//!
//! Every error caused by input names the file, the place in it (line, data row or byte
//! offset) and the field, so that one message tells the user what to fix.

use std::fmt;
use std::path::PathBuf;

/// Where in an input file something was found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Position {
    /// The file as a whole.
    File,
    /// A 1-based line of a text file.
    Line(usize),
    /// A 0-based byte offset of a binary file.
    Byte(u64),
}

/// A file and a position in it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    pub file: PathBuf,
    pub position: Position,
}

impl Location {
    pub fn file(file: impl Into<PathBuf>) -> Self {
        Location {
            file: file.into(),
            position: Position::File,
        }
    }
    pub fn line(file: impl Into<PathBuf>, line: usize) -> Self {
        Location {
            file: file.into(),
            position: Position::Line(line),
        }
    }
    pub fn byte(file: impl Into<PathBuf>, offset: u64) -> Self {
        Location {
            file: file.into(),
            position: Position::Byte(offset),
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.position {
            Position::File => write!(f, "{}", self.file.display()),
            Position::Line(n) => write!(f, "{}, line {n}", self.file.display()),
            Position::Byte(b) => write!(f, "{}, byte {b}", self.file.display()),
        }
    }
}

/// Errors of the library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The file could not be opened, read or written.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Bad content at a known place of an input file.
    #[error("{location}: {}{message}", field.as_ref().map(|f| format!("field '{f}': ")).unwrap_or_default())]
    Input {
        location: Location,
        field: Option<String>,
        message: String,
    },
    /// Inconsistent or incomplete options (column map, CLI flags, settings).
    #[error("{0}")]
    Config(String),
    /// The adjustment engine failed (rank defect, numerical failure).
    #[error(transparent)]
    Adjust(#[from] crate::adjust::AdjustError),
}

impl Error {
    /// An input error at a location, naming a field.
    pub fn input(location: Location, field: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Input {
            location,
            field: Some(field.into()),
            message: message.into(),
        }
    }

    /// An input error at a location about no field in particular.
    pub fn input_at(location: Location, message: impl Into<String>) -> Self {
        Error::Input {
            location,
            field: None,
            message: message.into(),
        }
    }

    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

/// A number as a person reads it in a message: plain decimals between 1e-4 and 1e9 in
/// magnitude (and 0, and whole numbers below 1e16), else scientific with ten significant
/// digits — never the 300 digits `{}` gives 1e300.
pub fn shown(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() || (1e-4..1e9).contains(&a) || (v.fract() == 0.0 && a < 1e16) {
        format!("{v}")
    } else {
        let s = format!("{v:.9e}");
        // Trailing zeros of the mantissa add nothing: 1.500000000e300 → 1.5e300.
        match s.split_once('e') {
            Some((m, e)) if m.contains('.') => {
                format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_file_position_and_field() {
        let e = Error::input(Location::line("a.csv", 12), "lat_deg", "not a number: 'x'");
        assert_eq!(
            e.to_string(),
            "a.csv, line 12: field 'lat_deg': not a number: 'x'"
        );
        let e = Error::input_at(Location::byte("b.out", 272), "truncated record");
        assert_eq!(e.to_string(), "b.out, byte 272: truncated record");
    }

    #[test]
    fn numbers_in_messages_are_short() {
        assert_eq!(super::shown(1e300), "1e300");
        assert_eq!(super::shown(-1.5e300), "-1.5e300");
        assert_eq!(super::shown(367.9332), "367.9332");
        assert_eq!(super::shown(1.234e-7), "1.234e-7");
        assert_eq!(super::shown(0.0), "0");
        assert_eq!(super::shown(4294967296.0), "4294967296");
        assert_eq!(super::shown(123456789012.5), "1.23456789e11");
    }
}
