//! Reading a file named on the command line or in a manifest without trusting its size:
//! `/dev/zero`, a FIFO's writer or a huge file must give an error, not exhaust memory.

use std::io::Read;
use std::path::{Path, PathBuf};

/// The default limit for blueprints, manifests and cost files: far beyond any real one.
pub const MAX_INPUT_BYTES: u64 = 64 * 1024 * 1024;

/// Why a bounded read failed.
#[derive(Debug, thiserror::Error)]
pub enum BoundedReadError {
    /// The file could not be opened or read.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// The file read.
        path: PathBuf,
        /// The error the read failed with.
        source: std::io::Error,
    },
    /// More than `limit` bytes arrived.
    #[error("{} is larger than {limit} bytes ({mib} MiB), the most accepted", path.display(), mib = limit / (1024 * 1024))]
    TooLarge {
        /// The file read.
        path: PathBuf,
        /// The most bytes accepted.
        limit: u64,
    },
    /// The file is not UTF-8 text.
    #[error("{} is not UTF-8 text", path.display())]
    NotText {
        /// The file read.
        path: PathBuf,
    },
}

/// The bytes of `path`, or [`BoundedReadError::TooLarge`] once more than `limit` bytes arrive
/// (the file's reported size is not trusted: `/dev/zero` reports none).
pub fn read_bounded(path: &Path, limit: u64) -> Result<Vec<u8>, BoundedReadError> {
    let io = |source| BoundedReadError::Io {
        path: path.to_owned(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let mut bytes = Vec::new();
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > limit {
        return Err(BoundedReadError::TooLarge {
            path: path.to_owned(),
            limit,
        });
    }
    Ok(bytes)
}

/// [`read_bounded`] for text files.
pub fn read_to_string_bounded(path: &Path, limit: u64) -> Result<String, BoundedReadError> {
    String::from_utf8(read_bounded(path, limit)?).map_err(|_| BoundedReadError::NotText {
        path: path.to_owned(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_endless_file_is_cut_at_the_limit_with_an_error_naming_it() {
        let error = read_bounded(Path::new("/dev/zero"), 1024).expect_err("endless");
        assert!(
            matches!(error, BoundedReadError::TooLarge { limit: 1024, .. }),
            "{error:?}"
        );
        assert!(
            error
                .to_string()
                .contains("/dev/zero is larger than 1024 bytes"),
            "{error}"
        );
    }

    #[test]
    fn a_file_at_the_limit_is_read_whole() {
        let path = std::env::temp_dir().join(format!("flotilla-bounded-{}", std::process::id()));
        std::fs::write(&path, [7u8; 100]).expect("write");
        assert_eq!(read_bounded(&path, 100).expect("fits").len(), 100);
        assert!(read_bounded(&path, 99).is_err());
        let _ = std::fs::remove_file(&path);
    }
}
