//! A file's bytes for the readers: memory-mapped when the file is settled, read into memory
//! when another process may still be writing it.
//!
//! A mapping stays tied to the file: if another process truncates the file while it is
//! mapped, touching a page past the new end is a SIGBUS that ends the process — an open
//! MCAP recording, a log still being copied, a CSV a logger appends to. So a file is
//! mapped only when it looks settled: a regular file whose last modification is at least
//! [`SETTLED_S`] old, and whose size is the same after mapping as before. Anything else —
//! a file modified moments ago (or, by a clock error, in the future), one that changed
//! while it was opened, a pipe or a device — is read with ordinary reads, which see
//! whatever bytes are there at that moment and never fault: a recording in progress reads
//! as a file that ends early (the MCAP reader then warns, or refuses with `--strict`).
//! A settled file that another process truncates while syncal reads it is the one case
//! left; inputs are not to be truncated while they are read.

use crate::error::{Error, Result};
use std::io::{Read, Seek};
use std::path::Path;

/// A file modified less than this long ago may still be being written: it is read, not
/// mapped.
pub const SETTLED_S: f64 = 2.0;

/// A file's bytes: none, mapped read-only, or read into memory.
pub enum FileBytes {
    Empty,
    Mapped(memmap2::Mmap),
    Read(Vec<u8>),
}

impl std::ops::Deref for FileBytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            FileBytes::Empty => &[],
            FileBytes::Mapped(m) => m,
            FileBytes::Read(v) => v,
        }
    }
}

impl FileBytes {
    /// Whether the bytes are mapped (the file looked settled).
    pub fn is_mapped(&self) -> bool {
        matches!(self, FileBytes::Mapped(_))
    }
}

/// Whether a file, by its metadata, has been left alone long enough to be mapped.
fn settled(meta: &std::fs::Metadata) -> bool {
    if !meta.is_file() {
        return false;
    }
    match meta.modified().map(|m| m.elapsed()) {
        Ok(Ok(age)) => age.as_secs_f64() >= SETTLED_S,
        // No modification time, or one in the future: not known to be settled.
        _ => false,
    }
}

/// The bytes of an open file (mapped or read, see the module docs).
pub fn file_bytes(file: &std::fs::File, path: &Path) -> Result<FileBytes> {
    let meta = file.metadata().map_err(|e| Error::io(path, e))?;
    if meta.is_file() && meta.len() == 0 {
        return Ok(FileBytes::Empty);
    }
    if settled(&meta) {
        // SAFETY: read-only and private; the file is regular and was left alone for
        // SETTLED_S, and its size is checked again below (see the module docs for the
        // one case left: a settled file truncated while it is read).
        let map = unsafe { memmap2::Mmap::map(file) }.map_err(|e| Error::io(path, e))?;
        let again = file.metadata().map_err(|e| Error::io(path, e))?;
        if again.len() == meta.len() && again.modified().ok() == meta.modified().ok() {
            return Ok(FileBytes::Mapped(map));
        }
    }
    let mut bytes = Vec::new();
    let mut reader = file;
    if meta.is_file() {
        // From the start, whatever a caller read before (a magic-byte check).
        reader
            .seek(std::io::SeekFrom::Start(0))
            .map_err(|e| Error::io(path, e))?;
    }
    reader
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    Ok(if bytes.is_empty() {
        FileBytes::Empty
    } else {
        FileBytes::Read(bytes)
    })
}

/// Opens a file and gives its bytes ([`file_bytes`]).
pub fn open_bytes(path: &Path) -> Result<FileBytes> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    file_bytes(&file, path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;
    use std::time::{Duration, SystemTime};

    #[test]
    fn a_settled_file_is_mapped_and_a_fresh_one_read() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("log.csv");
        std::fs::write(&p, b"a,b\n1,2\n").unwrap();
        // Just written: read.
        let b = open_bytes(&p).unwrap();
        assert!(!b.is_mapped());
        assert_eq!(&*b, b"a,b\n1,2\n");
        // Left alone for a minute: mapped, the same bytes.
        let f = std::fs::File::options().write(true).open(&p).unwrap();
        f.set_modified(SystemTime::now() - Duration::from_secs(60))
            .unwrap();
        let b = open_bytes(&p).unwrap();
        assert!(b.is_mapped());
        assert_eq!(&*b, b"a,b\n1,2\n");
        // A modification time in the future (a clock off): read.
        f.set_modified(SystemTime::now() + Duration::from_secs(3600))
            .unwrap();
        assert!(!open_bytes(&p).unwrap().is_mapped());
        // Empty.
        std::fs::write(&p, b"").unwrap();
        assert!(open_bytes(&p).unwrap().is_empty());
    }

    #[test]
    fn a_file_that_shrinks_after_it_was_read_leaves_the_read_bytes_valid() {
        // A recording the writer rewinds and truncates: bytes read before stay valid
        // (a mapping of the fresh file would fault past the new end).
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("rec.mcap");
        let mut f = std::fs::File::create(&p).unwrap();
        f.write_all(&vec![7u8; 1 << 20]).unwrap();
        let b = open_bytes(&p).unwrap();
        assert!(!b.is_mapped());
        f.set_len(10).unwrap();
        f.seek(std::io::SeekFrom::Start(0)).unwrap();
        // Every byte of the earlier read is still there.
        assert_eq!(b.len(), 1 << 20);
        assert!(b.iter().all(|&x| x == 7));
    }
}
