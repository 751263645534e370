//! The run directory: where control sockets, lock files and (by default) actor logs live. It must
//! be a real directory (not a symbolic link) that this user owns and nobody else may write, or
//! another user could plant a socket, a lock or a link to a file for `up` to append logs to.

use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};

use rustix::fs::Mode;

/// Why the run directory cannot be used.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum RunDirError {
    /// The directory could not be created or read.
    #[error("cannot create the run directory {}: {reason}", path.display())]
    Create {
        /// The run directory.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The run directory is a symbolic link (someone else could point it anywhere).
    #[error("the run directory {} is a symbolic link; set FLOTILLA_RUN_DIR to a real directory", path.display())]
    Symlink {
        /// The run directory.
        path: PathBuf,
    },
    /// The run directory is a file.
    #[error("the run directory {} is not a directory", path.display())]
    NotADirectory {
        /// The run directory.
        path: PathBuf,
    },
    /// Another user owns the run directory.
    #[error("the run directory {} belongs to uid {owner}, not to this user (uid {me}); remove it or set FLOTILLA_RUN_DIR", path.display())]
    NotOwned {
        /// The run directory.
        path: PathBuf,
        /// Its owner's uid.
        owner: u32,
        /// This process's uid.
        me: u32,
    },
    /// Group or others may write to the run directory.
    #[error("the run directory {} has mode {mode:03o}: others may write to it; `chmod go-w` it or set FLOTILLA_RUN_DIR", path.display())]
    Writable {
        /// The run directory.
        path: PathBuf,
        /// Its permission bits.
        mode: u32,
    },
}

/// What [`check`] needs to know of a directory entry, as `lstat` reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Entry {
    /// The entry is a symbolic link.
    pub is_symlink: bool,
    /// The entry is a directory.
    pub is_dir: bool,
    /// The owner's uid.
    pub owner: u32,
    /// The permission bits.
    pub mode: u32,
}

/// The policy: a real directory, owned by `me`, writable by nobody else.
pub fn check(path: &Path, entry: Entry, me: u32) -> Result<(), RunDirError> {
    let path = path.to_owned();
    if entry.is_symlink {
        return Err(RunDirError::Symlink { path });
    }
    if !entry.is_dir {
        return Err(RunDirError::NotADirectory { path });
    }
    if entry.owner != me {
        return Err(RunDirError::NotOwned {
            path,
            owner: entry.owner,
            me,
        });
    }
    if entry.mode & 0o022 != 0 {
        return Err(RunDirError::Writable {
            path,
            mode: entry.mode & 0o777,
        });
    }
    Ok(())
}

/// Checks `dir` (not following a link at its last component).
pub fn verify(dir: &Path) -> Result<(), RunDirError> {
    let meta = std::fs::symlink_metadata(dir).map_err(|e| RunDirError::Create {
        path: dir.to_owned(),
        reason: e.to_string(),
    })?;
    let entry = Entry {
        is_symlink: meta.file_type().is_symlink(),
        is_dir: meta.is_dir(),
        owner: meta.uid(),
        mode: meta.permissions().mode(),
    };
    check(dir, entry, rustix::process::geteuid().as_raw())
}

/// Creates `dir` (mode 0700) if it is missing, then [`verify`]s it.
pub fn ensure(dir: &Path) -> Result<(), RunDirError> {
    let create = |reason: String| RunDirError::Create {
        path: dir.to_owned(),
        reason,
    };
    if std::fs::symlink_metadata(dir).is_err() {
        if let Some(parent) = dir.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).map_err(|e| create(e.to_string()))?;
        }
        match rustix::fs::mkdir(dir, Mode::from_raw_mode(0o700)) {
            Ok(()) | Err(rustix::io::Errno::EXIST) => {}
            Err(errno) => return Err(create(std::io::Error::from(errno).to_string())),
        }
    }
    verify(dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    const ME: u32 = 1000;

    fn dir(owner: u32, mode: u32) -> Entry {
        Entry {
            is_symlink: false,
            is_dir: true,
            owner,
            mode: 0o040000 | mode,
        }
    }

    #[test]
    fn a_private_directory_of_ones_own_is_accepted() {
        assert_eq!(check(Path::new("/run/x"), dir(ME, 0o700), ME), Ok(()));
        assert_eq!(check(Path::new("/run/x"), dir(ME, 0o755), ME), Ok(()));
    }

    #[test]
    fn another_users_directory_a_world_writable_one_a_link_or_a_file_are_refused() {
        let path = Path::new("/tmp/flotilla");
        assert!(matches!(
            check(path, dir(0, 0o700), ME),
            Err(RunDirError::NotOwned { owner: 0, .. })
        ));
        assert!(matches!(
            check(path, dir(ME, 0o777), ME),
            Err(RunDirError::Writable { mode: 0o777, .. })
        ));
        assert!(matches!(
            check(path, dir(ME, 0o720), ME),
            Err(RunDirError::Writable { .. })
        ));
        let link = Entry {
            is_symlink: true,
            is_dir: false,
            owner: ME,
            mode: 0o777,
        };
        assert!(matches!(
            check(path, link, ME),
            Err(RunDirError::Symlink { .. })
        ));
        let file = Entry {
            is_symlink: false,
            is_dir: false,
            owner: ME,
            mode: 0o600,
        };
        assert!(matches!(
            check(path, file, ME),
            Err(RunDirError::NotADirectory { .. })
        ));
    }

    #[test]
    fn a_missing_run_directory_is_created_private_and_a_symlinked_one_refused() {
        let base = std::env::temp_dir().join(format!("flotilla-rundir-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        let run = base.join("run");
        ensure(&run).expect("created");
        let mode = std::fs::metadata(&run)
            .expect("exists")
            .permissions()
            .mode()
            & 0o777;
        assert_eq!(mode & 0o077, 0, "mode {mode:o}");
        let link = base.join("link");
        std::os::unix::fs::symlink(&run, &link).expect("link");
        assert!(matches!(ensure(&link), Err(RunDirError::Symlink { .. })));
        std::fs::set_permissions(&run, std::fs::Permissions::from_mode(0o777)).expect("chmod");
        assert!(matches!(ensure(&run), Err(RunDirError::Writable { .. })));
        let _ = std::fs::remove_dir_all(&base);
    }
}
