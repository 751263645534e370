//! One tree per host and per iceoryx2 prefix: `up` takes exclusive `flock`s in the run directory
//! before it starts anything, so a second `up` of a running manifest (or of another manifest with
//! the same prefix) is refused before it can start a duplicate tree. The kernel drops the locks
//! when the process dies, however it dies; the files stay (removing a lock file races).

use std::fs::File;
use std::path::{Path, PathBuf};

use rustix::fs::{FlockOperation, Mode, OFlags};

/// Why the tree's locks could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another tree of this host holds the host lock.
    #[error("a tree for host {host} is already running here (lock {} is held); stop it with `flotilla down --host {host}`", path.display())]
    HostRunning {
        /// The host.
        host: String,
        /// The lock file.
        path: PathBuf,
    },
    /// Another tree uses the same iceoryx2 prefix.
    #[error("iceoryx2 prefix {prefix:?} is in use by another running tree (lock {} is held); prefixes must be unique on a computer", path.display())]
    PrefixInUse {
        /// The prefix.
        prefix: String,
        /// The lock file.
        path: PathBuf,
    },
    /// A lock file could not be opened.
    #[error("cannot open the lock file {}: {source}", path.display())]
    Open {
        /// The lock file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// Held while the tree runs; the locks go with it.
#[derive(Debug)]
pub struct TreeLock {
    _files: [File; 2],
}

impl TreeLock {
    /// Locks `<run_dir>/<host>.lock` and `<run_dir>/prefix.<prefix>.lock` (host names have no
    /// `.`, so the two kinds never share a name).
    pub fn acquire(run_dir: &Path, host: &str, prefix: &str) -> Result<Self, LockError> {
        let host_path = run_dir.join(format!("{host}.lock"));
        let host_file = lock(&host_path)?.ok_or_else(|| LockError::HostRunning {
            host: host.to_owned(),
            path: host_path,
        })?;
        let prefix_path = run_dir.join(format!("prefix.{prefix}.lock"));
        let prefix_file = lock(&prefix_path)?.ok_or_else(|| LockError::PrefixInUse {
            prefix: prefix.to_owned(),
            path: prefix_path,
        })?;
        Ok(Self {
            _files: [host_file, prefix_file],
        })
    }
}

/// The locked file, or `None` if another process holds the lock. Not through links, and not
/// inherited by the actors `up` starts.
fn lock(path: &Path) -> Result<Option<File>, LockError> {
    let open = |source| LockError::Open {
        path: path.to_owned(),
        source,
    };
    let flags = OFlags::RDWR | OFlags::CREATE | OFlags::NOFOLLOW | OFlags::CLOEXEC;
    let file = File::from(
        rustix::fs::open(path, flags, Mode::from_raw_mode(0o600)).map_err(|e| open(e.into()))?,
    );
    match rustix::fs::flock(&file, FlockOperation::NonBlockingLockExclusive) {
        Ok(()) => Ok(Some(file)),
        Err(rustix::io::Errno::WOULDBLOCK) => Ok(None),
        Err(errno) => Err(open(errno.into())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_of_a_host_or_a_prefix_is_refused_until_the_first_is_dropped() {
        let dir = std::env::temp_dir().join(format!("flotilla-lock-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let first = TreeLock::acquire(&dir, "pa", "pa").expect("first");
        assert!(matches!(
            TreeLock::acquire(&dir, "pa", "other"),
            Err(LockError::HostRunning { .. })
        ));
        assert!(matches!(
            TreeLock::acquire(&dir, "pb", "pa"),
            Err(LockError::PrefixInUse { .. })
        ));
        // Neither refused attempt kept a lock of its own.
        drop(first);
        let again = TreeLock::acquire(&dir, "pb", "pa").expect("free again");
        drop(again);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
