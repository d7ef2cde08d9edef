//! Atomic output: write to a temporary file beside the target, then rename, so that a
//! failed run never leaves a half-written output file.
//!
//! Targets: `-` is standard output; a symbolic link to a regular file is written through
//! (the file it names is replaced, the link stays); anything else that is not a regular
//! file — a device (even `/dev/null`), a FIFO, a socket, a folder, a dangling link — is
//! refused by name, never replaced.

use crate::error::{Error, Result};
use std::io::{BufWriter, Write};
use std::path::Path;

/// Whether an output path means standard output (`-`).
pub fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// What an existing output target is when it is not a regular file, or None.
fn not_regular(meta: &std::fs::Metadata) -> Option<&'static str> {
    let t = meta.file_type();
    if t.is_file() {
        return None;
    }
    if t.is_dir() {
        return Some("a folder");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_char_device() {
            return Some("a character device");
        }
        if t.is_block_device() {
            return Some("a block device");
        }
        if t.is_fifo() {
            return Some("a FIFO");
        }
        if t.is_socket() {
            return Some("a socket");
        }
    }
    Some("not a regular file")
}

/// The file an output path is to be written at: the path itself, or the regular file a
/// symbolic link names; an error for any other existing target.
pub fn output_target(path: &Path) -> Result<std::path::PathBuf> {
    let refuse = |what: &str| {
        Error::Config(format!(
            "{}: the output is {what}, not a regular file: syncal writes only regular files (give -o - for standard output)",
            path.display()
        ))
    };
    match std::fs::symlink_metadata(path) {
        Err(_) => Ok(path.to_path_buf()),
        Ok(m) if m.file_type().is_symlink() => {
            let real =
                std::fs::canonicalize(path).map_err(|_| refuse("a dangling symbolic link"))?;
            let meta = std::fs::metadata(&real).map_err(|e| Error::io(&real, e))?;
            match not_regular(&meta) {
                Some(what) => Err(refuse(&format!("a symbolic link to {what}"))),
                None => Ok(real),
            }
        }
        Ok(m) => match not_regular(&m) {
            Some(what) => Err(refuse(what)),
            None => Ok(path.to_path_buf()),
        },
    }
}

/// Writes `path` atomically with the bytes produced by `fill` (`-`: standard output; see
/// the module docs for which targets are written).
pub fn write_atomic<F>(path: &Path, fill: F) -> Result<()>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    if is_stdout(path) {
        let out = std::io::stdout();
        let mut w = BufWriter::new(out.lock());
        fill(&mut w).map_err(|e| Error::io(path, e))?;
        return w.flush().map_err(|e| Error::io(path, e));
    }
    let target = output_target(path)?;
    let path = target.as_path();
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let tmp = tempfile::NamedTempFile::new_in(dir).map_err(|e| Error::io(dir, e))?;
    {
        let mut w = BufWriter::new(tmp.as_file());
        fill(&mut w).map_err(|e| Error::io(path, e))?;
        w.flush().map_err(|e| Error::io(path, e))?;
    }
    tmp.as_file().sync_all().map_err(|e| Error::io(path, e))?;
    // A temporary file is private (0600); an output is an ordinary file.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644))
            .map_err(|e| Error::io(path, e))?;
    }
    tmp.persist(path).map_err(|e| Error::io(path, e.error))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_fill_leaves_no_file() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.csv");
        let r = write_atomic(&target, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("boom"))
        });
        assert!(r.is_err());
        assert!(!target.exists());
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            0,
            "temporary file removed"
        );
        write_atomic(&target, |w| w.write_all(b"ok")).unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"ok");
    }
}

/// Writes a result folder all at once: `fill` writes the files into a temporary folder
/// beside `target`, which then takes `target`'s place. A folder never mixes two runs and a
/// failed run leaves `target` as it was. An existing `target` is replaced only if it holds
/// nothing but files named in `ours` (an earlier result); otherwise it is refused, so that
/// no one's files are ever swept away.
pub fn write_dir_atomic(
    target: &Path,
    ours: &[&str],
    fill: impl FnOnce(&Path) -> Result<()>,
) -> Result<()> {
    if is_stdout(target) {
        return Err(Error::Config(
            "-o -: a result folder cannot be standard output; give a folder".into(),
        ));
    }
    let parent = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => Path::new(".").to_path_buf(),
    };
    let exists = target.exists();
    if exists {
        check_replaceable(target, ours)?;
    }
    std::fs::create_dir_all(&parent).map_err(|e| Error::io(&parent, e))?;
    let tmp = tempfile::Builder::new()
        .prefix(".syncal-new-")
        .tempdir_in(&parent)
        .map_err(|e| Error::io(&parent, e))?;
    fill(tmp.path())?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(tmp.path(), std::fs::Permissions::from_mode(0o755))
            .map_err(|e| Error::io(tmp.path(), e))?;
    }
    if !exists {
        let new = tmp.keep();
        return std::fs::rename(&new, target).map_err(|e| {
            let _ = std::fs::remove_dir_all(&new);
            Error::io(target, e)
        });
    }
    // Swap: the old result out, the new one in, the old one removed.
    let old = tempfile::Builder::new()
        .prefix(".syncal-old-")
        .tempdir_in(&parent)
        .map_err(|e| Error::io(&parent, e))?
        .keep();
    std::fs::remove_dir(&old).map_err(|e| Error::io(&old, e))?;
    std::fs::rename(target, &old).map_err(|e| Error::io(target, e))?;
    let new = tmp.keep();
    if let Err(e) = std::fs::rename(&new, target) {
        let _ = std::fs::rename(&old, target);
        let _ = std::fs::remove_dir_all(&new);
        return Err(Error::io(target, e));
    }
    let _ = std::fs::remove_dir_all(&old);
    Ok(())
}

/// An existing folder may be replaced only when it holds nothing but our files.
fn check_replaceable(target: &Path, ours: &[&str]) -> Result<()> {
    if !target.is_dir() {
        return Err(Error::Config(format!(
            "{}: the output must be a folder; this is a file",
            target.display()
        )));
    }
    let mut foreign = Vec::new();
    for e in std::fs::read_dir(target).map_err(|e| Error::io(target, e))? {
        let e = e.map_err(|e| Error::io(target, e))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if !ours.contains(&name.as_str()) || !e.path().is_file() {
            foreign.push(name);
        }
    }
    if foreign.is_empty() {
        return Ok(());
    }
    foreign.sort();
    let shown: Vec<&str> = foreign.iter().take(5).map(|s| s.as_str()).collect();
    let earlier = if ours.is_empty() {
        ""
    } else {
        ", or the folder of an earlier run of this command (nothing but its files)"
    };
    Err(Error::Config(format!(
        "{}: the output folder holds other files or folders ({}{}); it is replaced as a whole, so give an empty or new folder{earlier}",
        target.display(),
        shown.join(", "),
        if foreign.len() > 5 { ", …" } else { "" }
    )))
}

#[cfg(test)]
mod dir_tests {
    use super::*;

    #[test]
    fn a_result_folder_is_replaced_whole_or_not_at_all() {
        let d = tempfile::tempdir().unwrap();
        let target = d.path().join("out");
        let ours = ["a.txt", "b.txt"];
        write_dir_atomic(&target, &ours, |dir| {
            std::fs::write(dir.join("a.txt"), "1").map_err(|e| Error::io(dir, e))?;
            std::fs::write(dir.join("b.txt"), "1").map_err(|e| Error::io(dir, e))
        })
        .unwrap();
        // A failing second run leaves the first result untouched.
        let r = write_dir_atomic(&target, &ours, |dir| {
            std::fs::write(dir.join("a.txt"), "2").map_err(|e| Error::io(dir, e))?;
            Err(Error::Config("disk full".into()))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read_to_string(target.join("a.txt")).unwrap(), "1");
        assert_eq!(std::fs::read_to_string(target.join("b.txt")).unwrap(), "1");
        // A run that writes fewer files leaves no stale file behind.
        write_dir_atomic(&target, &ours, |dir| {
            std::fs::write(dir.join("a.txt"), "3").map_err(|e| Error::io(dir, e))
        })
        .unwrap();
        assert_eq!(std::fs::read_to_string(target.join("a.txt")).unwrap(), "3");
        assert!(!target.join("b.txt").exists());
        // Nothing but the result folder is left in the parent.
        let names: Vec<_> = std::fs::read_dir(d.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("out")]);
        // A folder with someone else's files is refused and kept.
        std::fs::write(target.join("notes.doc"), "mine").unwrap();
        let e = write_dir_atomic(&target, &ours, |_| Ok(()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("notes.doc"), "{e}");
        assert!(target.join("notes.doc").exists());
    }
}

/// The absolute, resolved form of a path that may not exist yet (its parent resolved).
fn resolved(p: &Path) -> std::path::PathBuf {
    if let Ok(c) = p.canonicalize() {
        return c;
    }
    let parent = match p.parent() {
        Some(x) if !x.as_os_str().is_empty() => x,
        _ => Path::new("."),
    };
    match (parent.canonicalize(), p.file_name()) {
        (Ok(dir), Some(name)) => dir.join(name),
        _ => p.to_path_buf(),
    }
}

/// Refuses an output that would overwrite an input: a file output that is one of the
/// inputs, or a result folder that holds one (it is replaced as a whole). `inputs` are
/// (what, path) pairs, `what` naming the input for the message.
pub fn refuse_output_over_inputs(
    output: &Path,
    is_folder: bool,
    inputs: &[(String, std::path::PathBuf)],
) -> Result<()> {
    if is_stdout(output) {
        return Ok(());
    }
    let out = resolved(output);
    for (what, p) in inputs {
        let inp = resolved(p);
        let hit = if is_folder {
            inp.starts_with(&out)
        } else {
            inp == out
        };
        if hit {
            return Err(Error::Config(format!(
                "the output {} would overwrite the input {} ({what}): choose another output",
                output.display(),
                p.display()
            )));
        }
    }
    Ok(())
}
