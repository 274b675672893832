//! Bounded reads of files named by a user or by a file: regular files only, never more than a
//! limit, never blocking on a FIFO, never aborting on allocation.
//!
//! Used for the scene file, its external buffers and images, and `tree lookup`'s states file.
//!
//! The order of checks, and why:
//!
//! 1. `metadata` (following symlinks): anything but a regular file (a directory, a character or
//!    block device such as `/dev/zero`, a FIFO, a socket) is refused by its kind, and a file
//!    larger than the limit by its size, before it is opened.
//! 2. The file is opened with `O_NONBLOCK` (on unix), so a FIFO swapped in between the check and
//!    the open cannot block the open; the handle's own metadata is checked again.
//! 3. At most `limit + 1` bytes are read (`Read::take`), so a file that grows while it is read
//!    is caught; the buffer grows with `try_reserve`, so a failed allocation is an error.

use std::fs::{File, Metadata};
use std::io::{self, Read};
use std::path::Path;

/// Why a file was not read. The messages do not name the file: the caller's message does.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The operating system refused (missing, no permission, …).
    #[error("{0}")]
    Io(io::Error),
    /// Not a regular file.
    #[error("it is {0}, not a regular file (only regular files are read)")]
    NotRegular(&'static str),
    /// More bytes than the limit.
    #[error("{}", too_large(*size, *limit))]
    TooLarge {
        /// The size `metadata` gave; `None` when the file grew past the limit while read.
        size: Option<u64>,
        /// The limit in bytes.
        limit: u64,
    },
    /// The bytes did not fit in memory.
    #[error("cannot allocate {0} bytes to hold its contents")]
    Alloc(u64),
}

impl FileError {
    /// Whether this is the operating system's "no such file".
    pub fn is_not_found(&self) -> bool {
        matches!(self, FileError::Io(e) if e.kind() == io::ErrorKind::NotFound)
    }
}

fn too_large(size: Option<u64>, limit: u64) -> String {
    match size {
        Some(size) => format!("it holds {size} bytes, more than the limit of {limit} bytes"),
        None => format!("it grew past the limit of {limit} bytes while being read"),
    }
}

/// What to do with bytes past the limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Excess {
    /// A file longer than the limit is a [`FileError::TooLarge`].
    Refuse,
    /// Only the first `limit` bytes are read; the rest is never looked at (a buffer's bytes
    /// past its `byteLength`).
    Ignore,
}

/// Reads a regular file of at most `limit` bytes (see the module docs for the checks).
pub fn read_regular_file(path: &Path, limit: u64) -> Result<Vec<u8>, FileError> {
    read_bounded(path, limit, Excess::Refuse)
}

/// [`read_regular_file`], or with [`Excess::Ignore`] the file's first `limit` bytes.
pub(super) fn read_bounded(path: &Path, limit: u64, excess: Excess) -> Result<Vec<u8>, FileError> {
    let metadata = std::fs::metadata(path).map_err(FileError::Io)?;
    check(&metadata, limit, excess)?;
    let file = open_nonblocking(path).map_err(FileError::Io)?;
    let metadata = file.metadata().map_err(FileError::Io)?;
    check(&metadata, limit, excess)?;
    let expected = metadata.len().min(limit);
    let mut bytes: Vec<u8> = Vec::new();
    reserve(&mut bytes, expected)?;
    let cap = match excess {
        Excess::Refuse => limit.saturating_add(1),
        Excess::Ignore => limit,
    };
    let mut reader = file.take(cap);
    let mut chunk = vec![0u8; 64 * 1024];
    loop {
        let n = match reader.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(FileError::Io(e)),
        };
        reserve(&mut bytes, n as u64)?;
        bytes.extend_from_slice(&chunk[..n]);
    }
    if bytes.len() as u64 > limit {
        return Err(FileError::TooLarge { size: None, limit });
    }
    Ok(bytes)
}

/// Makes room for `more` bytes, or says it cannot.
fn reserve(bytes: &mut Vec<u8>, more: u64) -> Result<(), FileError> {
    let total = (bytes.len() as u64).saturating_add(more);
    usize::try_from(more)
        .ok()
        .and_then(|more| bytes.try_reserve(more).ok())
        .ok_or(FileError::Alloc(total))
}

/// Refuses anything but a regular file, and (with [`Excess::Refuse`]) one over the limit.
fn check(metadata: &Metadata, limit: u64, excess: Excess) -> Result<(), FileError> {
    if !metadata.is_file() {
        return Err(FileError::NotRegular(kind(metadata)));
    }
    if excess == Excess::Refuse && metadata.len() > limit {
        return Err(FileError::TooLarge {
            size: Some(metadata.len()),
            limit,
        });
    }
    Ok(())
}

/// The kind of a file that is not regular, for messages.
fn kind(metadata: &Metadata) -> &'static str {
    let ty = metadata.file_type();
    if ty.is_dir() {
        return "a directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ty.is_char_device() {
            return "a character device";
        }
        if ty.is_block_device() {
            return "a block device";
        }
        if ty.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if ty.is_socket() {
            return "a socket";
        }
    }
    "a special file"
}

/// Opens for reading; on unix with `O_NONBLOCK`, so that opening a FIFO cannot block.
fn open_nonblocking(path: &Path) -> io::Result<File> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    options.open(path)
}
