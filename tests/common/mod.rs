//! Helpers the binary-level tests of hostile inputs share (`tests/hostile.rs`,
//! `tests/hostile_readers.rs`).

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the built `syncal` with `args`.
pub fn syncal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_syncal"))
        .args(args)
        .output()
        .unwrap()
}

pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

pub fn fixture(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(p)
}

/// Exit 2 with one `error:` line (no panic, no abort) whose text contains every `want`.
pub fn refused(o: &Output, want: &[&str]) -> String {
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(
        o.status.code(),
        Some(2),
        "status {:?}, stderr: {err}",
        o.status
    );
    assert!(
        !err.contains("panicked") && !err.contains("overflowed"),
        "{err}"
    );
    assert_eq!(err.matches("error:").count(), 1, "{err}");
    for w in want {
        assert!(err.contains(w), "'{w}' not in: {err}");
    }
    err
}
