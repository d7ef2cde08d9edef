//! The `syncal` command line. Only this file turns errors into messages and exit codes:
//! - 0 success;
//! - 1 `qa`: a check failed;
//! - 2 the run failed (bad input, bad options, I/O); `qa --json` also gets the message as
//!   one JSON object on stdout;
//! - 3 `adjust`: the adjustment did not converge (its outputs are written, for diagnosis;
//!   `qa` fails such a result unless `require_converged = false`).

use clap::Parser;
use std::process::ExitCode;

mod cli;

/// The message of an error and of each cause whose text the message does not already carry
/// (an I/O error's OS text is part of the message and is not repeated).
fn message(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut src = e.source();
    while let Some(s) = src {
        let cause = s.to_string();
        if !text.contains(&cause) {
            text += &format!("\n  caused by: {cause}");
        }
        src = s.source();
    }
    text
}

/// Keeps freed memory in the process's heap for the next allocation (glibc on Linux).
///
/// A large adjustment allocates and frees buffers of tens to hundreds of MB many times: the
/// Schur complement's values and the factor every iteration, the selected inverse, the
/// reliability pass's per-observation columns. glibc serves each request above its mmap
/// threshold (at most 32 MB) from a fresh `mmap` and gives it back with `munmap` when freed,
/// so each reuse faults every page in again. At 10,000 images that was ≈ 300 k minor faults
/// of 1.0 M per run, at 2.5–7 µs each on a virtual machine. With `mmap` off for allocations
/// and trimming off, a freed buffer's pages (already faulted) serve the next request: 0.7 M
/// faults instead of 1.0 M. The price is a little more peak memory, as freed pieces of the
/// heap do not always fit the next request (2.64 → 2.78 GB at 10,000 images); a
/// command-line run keeps its memory until it exits either way.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn keep_freed_memory() {
    // SAFETY: `mallopt` only sets two of glibc's allocation parameters; it is called first
    // thing in `main`, before any other thread exists. Its result is not needed: if glibc
    // refused, allocation works as before, only with more page faults.
    unsafe {
        libc::mallopt(libc::M_MMAP_MAX, 0);
        libc::mallopt(libc::M_TRIM_THRESHOLD, libc::c_int::MAX);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn keep_freed_memory() {}

fn main() -> ExitCode {
    keep_freed_memory();
    let args = cli::Cli::parse();
    // `qa --json` answers a pipeline in JSON even when the run fails.
    let json_errors = matches!(&args.command, cli::Command::Qa(a) if a.json);
    match cli::run(args) {
        Ok(code) => code,
        // stdout closed by the reader (`| head`): nothing more to say, and no one to say it to.
        Err(syncal::error::Error::Io { path, source })
            if path.as_os_str() == cli::STDOUT
                && source.kind() == std::io::ErrorKind::BrokenPipe =>
        {
            ExitCode::from(2)
        }
        Err(e) => {
            let text = message(&e);
            eprintln!("error: {text}");
            if json_errors {
                let v = syncal::report::qa::error_json(&text);
                // Nothing more can be done if stdout is closed too.
                let _ = cli::print(&format!("{v}\n"));
            }
            ExitCode::from(2)
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_cause_already_in_the_message_is_not_repeated() {
        let os = std::io::Error::from(std::io::ErrorKind::NotFound);
        let e = syncal::error::Error::io("a.csv", os);
        let m = super::message(&e);
        assert_eq!(m.matches("not found").count(), 1, "{m}");
        assert!(!m.contains("caused by"), "{m}");
    }
}
