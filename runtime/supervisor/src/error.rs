//! The errors of starting, controlling and running a tree.

use std::io;
use std::path::PathBuf;

use thiserror::Error;

use crate::exit::GiveUp;

/// Why a supervision tree could not be started.
#[derive(Debug, Error)]
pub enum StartError {
    /// Two nodes of the tree share this name.
    #[error("two nodes of the supervision tree are named `{0}`; names must be unique")]
    DuplicateName(String),
    /// A node's name cannot be used.
    #[error("invalid node name `{name}`: {reason}")]
    InvalidName {
        /// The name.
        name: String,
        /// Why it cannot be used.
        reason: &'static str,
    },
    /// The worker of this name has a zero heartbeat deadline.
    #[error("worker `{0}` has a zero heartbeat deadline")]
    ZeroHeartbeat(String),
    /// The supervisor of this name is nested deeper than the tree allows.
    #[error("supervisor `{0}` is nested more than {max} deep", max = crate::tree::MAX_DEPTH)]
    TooDeep(String),
    /// A node's duration setting is outside its range.
    #[error("`{node}`: {field} = {value:?} is out of range [{min:?}, {max:?}]")]
    OutOfRange {
        /// The node's name.
        node: String,
        /// The setting.
        field: &'static str,
        /// Its value.
        value: std::time::Duration,
        /// The least it may be.
        min: std::time::Duration,
        /// The most it may be.
        max: std::time::Duration,
    },
    /// The log directory could not be created.
    #[error("cannot create the log directory {path}: {source}")]
    LogDir {
        /// The directory.
        path: PathBuf,
        /// Why it could not be created.
        source: io::Error,
    },
    /// A worker's log file could not be opened.
    #[error("cannot open the log file {path}: {source}")]
    LogFile {
        /// The file.
        path: PathBuf,
        /// Why it could not be opened.
        source: io::Error,
    },
    /// A worker's first process could not be spawned.
    #[error("cannot start worker `{child}`: {reason}")]
    Spawn {
        /// The worker's name.
        child: String,
        /// Why it could not be spawned.
        reason: String,
    },
    /// The supervisor thread or its wake-up descriptor could not be created.
    #[error("cannot create the supervisor thread or its wake-up descriptor: {0}")]
    Resources(io::Error),
    /// The supervisor thread stopped before the tree had started.
    #[error("the supervisor thread stopped during start-up")]
    ThreadDied,
}

/// Why an operator's command on a running tree was refused.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ControlError {
    /// No node of the tree has this name.
    #[error("no node named `{0}` in the supervision tree")]
    UnknownNode(String),
    /// The node of this name is a supervisor, and the command is for workers.
    #[error("`{0}` is a supervisor, not a worker")]
    NotAWorker(String),
    /// The worker of this name has no running process.
    #[error("worker `{0}` has no running process")]
    NotRunning(String),
    /// The node of this name is the root supervisor, which only a shutdown stops.
    #[error("`{0}` is the root supervisor; stop the tree with shutdown instead")]
    Root(String),
    /// The supervisor of the node of this name is stopping.
    #[error("the supervisor of `{0}` is stopping")]
    SupervisorStopping(String),
    /// The tree has stopped: no command can be carried out.
    #[error("the supervision tree has stopped")]
    TreeDown,
    /// The worker's process could not be signalled.
    #[error("cannot signal worker `{name}`: {reason}")]
    Signal {
        /// The worker's name.
        name: String,
        /// Why the signal failed.
        reason: String,
    },
}

/// Why a tree stopped without being asked to.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum TreeFailure {
    /// The root supervisor exceeded its restart intensity and gave up.
    #[error("{0}")]
    IntensityExceeded(GiveUp),
    /// A bug in the supervisor; its children were killed by their parent-death signal.
    #[error("the supervisor thread stopped unexpectedly")]
    SupervisorDied,
}
