//! Reading an input file whole, bounded in size, with an error that names the path.
//!
//! The drive cycles (crate `hev-physics`) and the controller's tables (crate `hev-tables`)
//! come from files a user names, so each failure to read one is its own error: no such file,
//! a directory, a device or pipe (which could block or never end), a file too large to be
//! what it claims, or a refusal of the operating system.
//!
//! ```
//! use hev_files::{FileError, read_bounded};
//! let error = read_bounded("no/such/file.csv".as_ref(), "cycle CSV file", 1024).unwrap_err();
//! assert!(matches!(error, FileError::NotFound { .. }));
//! assert_eq!(error.to_string(), "no/such/file.csv: no such file");
//! ```

#![deny(missing_docs)]

use std::path::Path;

/// Why a file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The path does not exist.
    #[error("{file}: no such file")]
    NotFound {
        /// The path.
        file: String,
    },
    /// The path is a directory.
    #[error("{file}: is a directory, not a {what}")]
    IsDirectory {
        /// The path.
        file: String,
        /// What the file should have been, e.g. `table file`.
        what: &'static str,
    },
    /// The path is a device, socket or pipe.
    #[error("{file}: not a regular file")]
    NotRegularFile {
        /// The path.
        file: String,
    },
    /// The file is larger than any file of its kind can be.
    #[error("{file}: {bytes} bytes is too large for a {what} (limit {limit} bytes)")]
    TooLarge {
        /// The path.
        file: String,
        /// What the file should have been.
        what: &'static str,
        /// File size, bytes.
        bytes: u64,
        /// Limit, bytes.
        limit: u64,
    },
    /// The operating system refused to read the file.
    #[error("{file}: cannot read: {io}")]
    Read {
        /// The path.
        file: String,
        /// The underlying error.
        #[source]
        io: std::io::Error,
    },
}

/// The bytes of the regular file at `path`, at most `limit_bytes` of them; `what` names the
/// kind of file in the errors (`"cycle CSV file"`).
pub fn read_bounded(
    path: &Path,
    what: &'static str,
    limit_bytes: u64,
) -> Result<Vec<u8>, FileError> {
    let file = || path.display().to_string();
    let read_error = |io: std::io::Error| match io.kind() {
        std::io::ErrorKind::NotFound => FileError::NotFound { file: file() },
        _ => FileError::Read { file: file(), io },
    };
    let metadata = std::fs::metadata(path).map_err(read_error)?;
    if metadata.is_dir() {
        return Err(FileError::IsDirectory { file: file(), what });
    }
    if !metadata.is_file() {
        return Err(FileError::NotRegularFile { file: file() });
    }
    if metadata.len() > limit_bytes {
        return Err(FileError::TooLarge {
            file: file(),
            what,
            bytes: metadata.len(),
            limit: limit_bytes,
        });
    }
    std::fs::read(path).map_err(|io| FileError::Read { file: file(), io })
}
