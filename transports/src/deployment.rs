//! A deployment: one host's iceoryx2 namespace, set apart from other hosts on the same machine by
//! its own file prefix.

use std::path::{Path, PathBuf};

use iceoryx2::config::Config;
use iceoryx2::node::NodeState;
use iceoryx2::prelude::Path as IceoryxPath;
use iceoryx2::prelude::{
    ipc, CallbackProgression, FileName, Node, NodeBuilder, NodeName, SemanticString,
};

/// Where every deployment's iceoryx2 management files live (shared memory itself is in /dev/shm).
const ROOT_PATH: &str = "/dev/shm/flotilla-iceoryx2/";

/// Characters a prefix may have: ones iceoryx2 accepts in file names, which the prefix becomes
/// part of, less [`SEPARATOR`].
fn is_prefix_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_' || c == '-'
}

/// Ends the prefix in every file name. No prefix contains it, so the files of prefix `pa` (all
/// named `pa.…`) are never those of `pa_x` (`pa_x.…`): removal by prefix is exact.
const SEPARATOR: char = '.';

/// Whether a file named `file_name` belongs to the deployment with `prefix`.
fn belongs_to(file_name: &str, prefix: &str) -> bool {
    file_name
        .strip_prefix(prefix)
        .is_some_and(|rest| rest.starts_with(SEPARATOR))
}

/// Why a deployment cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum DeploymentError {
    /// The prefix is empty, longer than 32 characters or has a character outside `[A-Za-z0-9_-]`.
    #[error("iceoryx2 prefix {0:?} must be 1 to 32 characters of [A-Za-z0-9_-]")]
    InvalidPrefix(String),
}

/// Why an actor's node cannot be created.
#[derive(Debug, thiserror::Error)]
pub enum NodeCreateError {
    /// The actor's name is not a valid iceoryx2 node name.
    #[error("actor name {0:?} is not a valid iceoryx2 node name")]
    InvalidName(String),
    /// iceoryx2 refused to create the node.
    #[error("cannot create iceoryx2 node {name:?}: {reason}")]
    Iceoryx2 {
        /// The node's name.
        name: String,
        /// What iceoryx2 said.
        reason: String,
    },
}

/// One host's iceoryx2 namespace.
#[derive(Debug, Clone)]
pub struct Deployment {
    prefix: String,
    config: Config,
}

impl Deployment {
    /// The deployment of `prefix`, its iceoryx2 files apart from every other prefix's; fails unless
    /// the prefix is 1 to 32 characters of `[A-Za-z0-9_-]`.
    pub fn new(prefix: &str) -> Result<Self, DeploymentError> {
        if prefix.is_empty() || prefix.len() > 32 || !prefix.chars().all(is_prefix_char) {
            return Err(DeploymentError::InvalidPrefix(prefix.to_owned()));
        }
        let mut config = Config::default();
        // iceoryx2 prepends the prefix to every file it creates; the separator, which no prefix
        // contains, keeps `boat1` from matching `boat10` or `pa` from matching `pa_x`.
        let file_prefix = format!("{prefix}{SEPARATOR}");
        config.global.prefix = FileName::new(file_prefix.as_bytes())
            .map_err(|_| DeploymentError::InvalidPrefix(prefix.to_owned()))?;
        // Node and service management files on tmpfs: iceoryx2 fsyncs them, and on a disk that
        // costs milliseconds of every actor's start (and so of every restart).
        let root = IceoryxPath::new(ROOT_PATH.as_bytes())
            .map_err(|_| DeploymentError::InvalidPrefix(prefix.to_owned()))?;
        config.global.set_root_path(&root);
        Ok(Self {
            prefix: prefix.to_owned(),
            config,
        })
    }

    /// The deployment's iceoryx2 file prefix.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// The iceoryx2 configuration every node of the deployment is made with.
    pub fn iceoryx2_config(&self) -> &Config {
        &self.config
    }

    /// Creates the node an actor owns all its ports through.
    pub fn node(&self, name: &str) -> Result<LocalNode, NodeCreateError> {
        let node_name =
            NodeName::new(name).map_err(|_| NodeCreateError::InvalidName(name.to_owned()))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&self.config)
            // Termination signals belong to the actor's event loop, not to every node.
            .signal_handling_mode(iceoryx2::prelude::SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| NodeCreateError::Iceoryx2 {
                name: name.to_owned(),
                reason: format!("{e:?}"),
            })?;
        Ok(LocalNode {
            node,
            deployment: self.clone(),
        })
    }

    /// Removes what dead nodes (killed actors) left behind: their ports in every service and
    /// their node files, so a replacement does not meet its predecessor's stale ports.
    /// Returns how many dead nodes were cleaned up.
    pub fn cleanup_dead_nodes(&self) -> usize {
        let mut cleaned = 0;
        let listed = Node::<ipc::Service>::list(&self.config, |state| {
            if let NodeState::Dead(view) = state {
                match view.try_remove_stale_resources() {
                    Ok(()) => cleaned += 1,
                    Err(e) => tracing::warn!(error = ?e, "could not clean up a dead iceoryx2 node"),
                }
            }
            CallbackProgression::Continue
        });
        if let Err(e) = listed {
            tracing::warn!(error = ?e, prefix = %self.prefix, "could not list iceoryx2 nodes");
        }
        cleaned
    }

    /// Deletes every file this deployment's iceoryx2 services and nodes created (shared memory
    /// under /dev/shm and management files under the iceoryx2 root). Only for when no actor of
    /// the deployment runs any more: a finished test or `flotilla down`.
    pub fn remove_files(&self) -> std::io::Result<usize> {
        let root = PathBuf::from(self.config.global.root_path().as_str());
        let mut removed = 0;
        for dir in [Path::new("/dev/shm"), root.as_path()] {
            removed += remove_prefixed(dir, &self.prefix)?;
        }
        removed += remove_stale_empty_dirs(&root.join("nodes"))?;
        Ok(removed)
    }
}

/// A node's directory is named by its id, not by the prefix, and killed actors leave it behind
/// empty. One older than this cannot be a live node's still being filled, whatever its deployment.
const STALE_NODE_DIR: std::time::Duration = std::time::Duration::from_secs(60);

fn remove_stale_empty_dirs(dir: &Path) -> std::io::Result<usize> {
    let Some(entries) = entries_if_any(dir)? else {
        return Ok(0);
    };
    let mut removed = 0;
    for entry in entries {
        let entry = entry?;
        let stale = entry
            .metadata()
            .and_then(|m| m.modified())
            .is_ok_and(|t| t.elapsed().is_ok_and(|age| age > STALE_NODE_DIR));
        // `remove_dir` refuses a directory that is not empty: a live node's is left alone.
        if stale && entry.file_type()?.is_dir() && std::fs::remove_dir(entry.path()).is_ok() {
            removed += 1;
        }
    }
    Ok(removed)
}

/// The entries of `dir`, or none if it does not exist.
fn entries_if_any(dir: &Path) -> std::io::Result<Option<std::fs::ReadDir>> {
    match std::fs::read_dir(dir) {
        Ok(entries) => Ok(Some(entries)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e),
    }
}

fn remove_prefixed(dir: &Path, prefix: &str) -> std::io::Result<usize> {
    let Some(entries) = entries_if_any(dir)? else {
        return Ok(0);
    };
    let mut removed = 0;
    for entry in entries {
        let entry = entry?;
        let path = entry.path();
        let file_type = entry.file_type()?;
        if file_type.is_dir() {
            removed += remove_prefixed(&path, prefix)?;
        } else if belongs_to(&entry.file_name().to_string_lossy(), prefix) {
            match std::fs::remove_file(&path) {
                Ok(()) => removed += 1,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(e),
            }
        }
    }
    Ok(removed)
}

/// An actor's iceoryx2 node within its deployment.
pub struct LocalNode {
    node: Node<ipc::Service>,
    deployment: Deployment,
}

impl LocalNode {
    /// The underlying iceoryx2 node.
    pub fn iceoryx2(&self) -> &Node<ipc::Service> {
        &self.node
    }

    /// The deployment the node belongs to.
    pub fn deployment(&self) -> &Deployment {
        &self.deployment
    }
}

impl std::fmt::Debug for LocalNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LocalNode")
            .field("name", &self.node.name().as_str())
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use std::time::{Duration, SystemTime};

    use super::*;

    #[test]
    fn a_file_belongs_only_to_the_prefix_before_its_separator() {
        assert!(belongs_to("pa.abc123.data", "pa"));
        assert!(!belongs_to("pa_x.abc123.data", "pa"));
        assert!(!belongs_to("pa-x.abc123.data", "pa"));
        assert!(!belongs_to("boat10.abc", "boat1"));
        assert!(!belongs_to("pa", "pa"));
        assert!(belongs_to("pa_x.abc", "pa_x"));
    }

    #[test]
    fn a_prefix_cannot_contain_the_separator() {
        assert!(Deployment::new(&format!("pa{SEPARATOR}x")).is_err());
    }

    #[test]
    fn only_old_empty_node_directories_are_removed() {
        let nodes =
            std::env::temp_dir().join(format!("flotilla-nodes-test-{}", std::process::id()));
        let dir = |name: &str, age_s: u64, with_file: bool| {
            let path = nodes.join(name);
            std::fs::create_dir_all(&path).unwrap();
            if with_file {
                std::fs::write(path.join("x_node"), b"").unwrap();
            }
            let then = SystemTime::now() - Duration::from_secs(age_s);
            std::fs::File::open(&path)
                .unwrap()
                .set_modified(then)
                .unwrap();
            path
        };
        let dead = dir("1", 120, false);
        let young = dir("2", 0, false);
        let live = dir("3", 120, true);
        assert_eq!(remove_stale_empty_dirs(&nodes).unwrap(), 1);
        assert!(!dead.exists() && young.exists() && live.exists());
        std::fs::remove_dir_all(&nodes).unwrap();
        assert_eq!(
            remove_stale_empty_dirs(&nodes).unwrap(),
            0,
            "a missing directory is no error"
        );
    }
}
