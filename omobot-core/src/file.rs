//! The file I/O of omobot-core: reading a whole input file with a size bound, refusing what is not
//! a regular file (a directory, a FIFO, `/dev/zero`), and writing a whole file so that it only ever
//! appears complete. Every library reads its input files through [`read_bounded`] (or
//! [`read_bounded_text`]), so no input can exhaust memory or block a reader forever, and every
//! refusal states the bound; files that must never be seen half-written go through [`write_whole`].
//!
//! Errors do not name the file: like [`std::io::Error`], a [`FileError`] is wrapped by the caller's
//! error, which says what was being read and where.

use std::io::{Read, Write};
use std::path::Path;

/// The bound of small configuration and side files (YAML, TOML, JSON: the robot's `omobot.yaml`,
/// camera calibrations, LiDAR scans, landmarks, people, run configurations, MLP weights, map
/// YAML), bytes: 4 MiB.
pub const MAX_CONFIG_FILE_BYTES: u64 = 4 << 20;

/// Why a bounded file read failed.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The file could not be inspected, opened or read.
    #[error("cannot open or read the file")]
    Io(#[from] std::io::Error),
    /// The path names something other than a regular file.
    #[error("not a regular file (it is a {kind}); only regular files are read")]
    NotRegular {
        /// What it is: `directory`, `FIFO`, `character device`, `block device`, `socket`, `special file`.
        kind: &'static str,
    },
    /// The file is larger than the bound.
    #[error("the file has {size_bytes} bytes; the bound is {max_bytes} bytes ({})", mebibytes(*max_bytes))]
    TooLarge {
        /// Its size (at least; a file that grows while being read is cut at the bound + 1), bytes.
        size_bytes: u64,
        /// The bound, bytes.
        max_bytes: u64,
    },
    /// The file is not UTF-8 text ([`read_bounded_text`]).
    #[error("the file is not UTF-8 text")]
    NotUtf8(#[source] std::string::FromUtf8Error),
}

impl From<FileError> for std::io::Error {
    /// An [`std::io::Error`] for callers whose error type holds one: an I/O failure as it was, a
    /// refusal as `InvalidInput` / `FileTooLarge` / `InvalidData` carrying the [`FileError`].
    fn from(e: FileError) -> Self {
        let kind = match &e {
            FileError::Io(_) => None,
            FileError::NotRegular { .. } => Some(std::io::ErrorKind::InvalidInput),
            FileError::TooLarge { .. } => Some(std::io::ErrorKind::FileTooLarge),
            FileError::NotUtf8(_) => Some(std::io::ErrorKind::InvalidData),
        };
        match (e, kind) {
            (FileError::Io(io), _) => io,
            (e, Some(kind)) => std::io::Error::new(kind, e),
            (e, None) => std::io::Error::other(e),
        }
    }
}

fn mebibytes(bytes: u64) -> String {
    let mib = bytes as f64 / f64::from(1u32 << 20);
    if bytes.is_multiple_of(1 << 20) { format!("{mib:.0} MiB") } else { format!("{mib:.3} MiB") }
}

fn kind_of(t: std::fs::FileType) -> &'static str {
    if t.is_dir() {
        return "directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "FIFO";
        }
        if t.is_char_device() {
            return "character device";
        }
        if t.is_block_device() {
            return "block device";
        }
        if t.is_socket() {
            return "socket";
        }
    }
    "special file"
}

fn check(meta: &std::fs::Metadata, max_bytes: u64) -> Result<u64, FileError> {
    if !meta.is_file() {
        return Err(FileError::NotRegular { kind: kind_of(meta.file_type()) });
    }
    if meta.len() > max_bytes {
        return Err(FileError::TooLarge { size_bytes: meta.len(), max_bytes });
    }
    Ok(meta.len())
}

/// The size of the regular file at `path` (symbolic links followed), bytes, when it is at most
/// `max_bytes`; for files another library opens by path (the pose model).
///
/// ```
/// use omobot_core::{FileError, regular_file_size};
/// let dir = std::env::temp_dir();
/// assert!(matches!(regular_file_size(&dir, 1 << 20), Err(FileError::NotRegular { kind: "directory" })));
/// ```
pub fn regular_file_size(path: &Path, max_bytes: u64) -> Result<u64, FileError> {
    check(&std::fs::metadata(path)?, max_bytes)
}

/// The whole regular file at `path`, at most `max_bytes` long. Directories, FIFOs, devices and
/// sockets are refused before they are opened (a FIFO would block, `/dev/zero` never ends); the
/// read itself stops one byte past the bound, so a file that grows meanwhile is refused too.
///
/// ```
/// use omobot_core::{FileError, read_bounded};
/// let path = std::env::temp_dir().join(format!("omobot-read-bounded-{}.txt", std::process::id()));
/// std::fs::write(&path, b"0123456789").unwrap();
/// assert_eq!(read_bounded(&path, 10).unwrap(), b"0123456789");
/// let e = read_bounded(&path, 4).unwrap_err();
/// assert!(matches!(e, FileError::TooLarge { size_bytes: 10, max_bytes: 4 }));
/// assert!(e.to_string().contains("the bound is 4 bytes"));
/// # std::fs::remove_file(&path).unwrap();
/// ```
pub fn read_bounded(path: &Path, max_bytes: u64) -> Result<Vec<u8>, FileError> {
    regular_file_size(path, max_bytes)?;
    let file = std::fs::File::open(path)?;
    // The file may have been replaced between the two looks: check what was opened.
    let size = check(&file.metadata()?, max_bytes)?;
    let mut bytes = Vec::with_capacity(usize::try_from(size).unwrap_or(0));
    file.take(max_bytes.saturating_add(1)).read_to_end(&mut bytes)?;
    let read = bytes.len() as u64;
    if read > max_bytes {
        return Err(FileError::TooLarge { size_bytes: read, max_bytes });
    }
    Ok(bytes)
}

/// [`read_bounded`] as UTF-8 text.
pub fn read_bounded_text(path: &Path, max_bytes: u64) -> Result<String, FileError> {
    String::from_utf8(read_bounded(path, max_bytes)?).map_err(FileError::NotUtf8)
}

/// Writes `bytes` as the file `path` so that the file only ever appears whole: written and synced
/// under a hidden temporary name in the same folder (`.NAME.PID.tmp`), then renamed over `path`
/// (an older file stays until then), and the folder synced. A failed write leaves no temporary
/// file behind.
pub fn write_whole(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let name = path.file_name().ok_or_else(|| std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file name"))?;
    let tmp = path.with_file_name(format!(".{}.{}.tmp", name.to_string_lossy(), std::process::id()));
    let written = std::fs::File::create(&tmp).and_then(|mut f| {
        f.write_all(bytes)?;
        f.sync_all()
    });
    if let Err(e) = written.and_then(|()| std::fs::rename(&tmp, path)) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty())
        && let Ok(dir) = std::fs::File::open(parent)
    {
        let _ = dir.sync_all();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_regular_files_within_the_bound() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        std::fs::write(&p, "héllo").unwrap();
        assert_eq!(read_bounded_text(&p, 6).unwrap(), "héllo");
        assert!(matches!(read_bounded(&p, 5), Err(FileError::TooLarge { size_bytes: 6, max_bytes: 5 })));
        std::fs::write(&p, [0xff, 0xfe]).unwrap();
        assert!(matches!(read_bounded_text(&p, 6), Err(FileError::NotUtf8(_))));
        std::fs::write(&p, "").unwrap();
        assert!(read_bounded(&p, 0).unwrap().is_empty());
    }

    #[test]
    fn missing_files_keep_the_io_cause() {
        let e = read_bounded(Path::new("/nonexistent/omobot/x.yaml"), 10).unwrap_err();
        assert!(matches!(&e, FileError::Io(io) if io.kind() == std::io::ErrorKind::NotFound));
        assert!(std::error::Error::source(&e).is_some());
        let io: std::io::Error = e.into();
        assert_eq!(io.kind(), std::io::ErrorKind::NotFound);
    }

    #[test]
    fn directories_are_refused() {
        let e = read_bounded(&std::env::temp_dir(), 1 << 20).unwrap_err();
        assert!(matches!(e, FileError::NotRegular { kind: "directory" }), "{e}");
    }

    #[cfg(unix)]
    #[test]
    fn dev_zero_is_refused_not_read_forever() {
        // Regression (#13): a map YAML whose `image:` pointed at /dev/zero was read until the
        // process was killed for memory.
        let e = read_bounded(Path::new("/dev/zero"), 1 << 20).unwrap_err();
        assert!(matches!(e, FileError::NotRegular { kind: "character device" }), "{e}");
        let io: std::io::Error = e.into();
        assert_eq!(io.kind(), std::io::ErrorKind::InvalidInput);
        assert!(io.to_string().contains("character device"), "{io}");
    }

    #[test]
    fn the_bound_is_stated_in_mebibytes() {
        let e = FileError::TooLarge { size_bytes: 5 << 20, max_bytes: MAX_CONFIG_FILE_BYTES };
        assert_eq!(e.to_string(), "the file has 5242880 bytes; the bound is 4194304 bytes (4 MiB)");
    }

    #[cfg(unix)]
    #[test]
    fn fifos_are_refused_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success());
        if !made {
            return; // no mkfifo on this machine
        }
        assert!(matches!(read_bounded(&fifo, 1 << 20), Err(FileError::NotRegular { kind: "FIFO" })));
    }

    #[test]
    fn a_whole_write_replaces_the_file_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.json");
        write_whole(&path, b"old").unwrap();
        write_whole(&path, b"new").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        assert!(write_whole(&dir.path().join("missing/a.json"), b"x").is_err());
        let names: Vec<String> =
            std::fs::read_dir(dir.path()).unwrap().flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect();
        assert_eq!(names, vec!["a.json".to_string()]);
    }
}
