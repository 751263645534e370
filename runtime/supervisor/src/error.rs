//! The errors of starting, controlling and running a tree.

use std::io;
use std::path::PathBuf;

use thiserror::Error;

use crate::exit::GiveUp;

#[derive(Debug, Error)]
pub enum StartError {
    #[error("two nodes of the supervision tree are named `{0}`; names must be unique")]
    DuplicateName(String),
    #[error("invalid node name `{name}`: {reason}")]
    InvalidName { name: String, reason: &'static str },
    #[error("worker `{0}` has a zero heartbeat deadline")]
    ZeroHeartbeat(String),
    #[error("supervisor `{0}` is nested more than {max} deep", max = crate::tree::MAX_DEPTH)]
    TooDeep(String),
    #[error("`{node}`: {field} = {value:?} is out of range [{min:?}, {max:?}]")]
    OutOfRange {
        node: String,
        field: &'static str,
        value: std::time::Duration,
        min: std::time::Duration,
        max: std::time::Duration,
    },
    #[error("cannot create the log directory {path}: {source}")]
    LogDir { path: PathBuf, source: io::Error },
    #[error("cannot open the log file {path}: {source}")]
    LogFile { path: PathBuf, source: io::Error },
    #[error("cannot start worker `{child}`: {reason}")]
    Spawn { child: String, reason: String },
    #[error("cannot create the supervisor thread or its wake-up descriptor: {0}")]
    Resources(io::Error),
    #[error("the supervisor thread stopped during start-up")]
    ThreadDied,
}

#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ControlError {
    #[error("no node named `{0}` in the supervision tree")]
    UnknownNode(String),
    #[error("`{0}` is a supervisor, not a worker")]
    NotAWorker(String),
    #[error("worker `{0}` has no running process")]
    NotRunning(String),
    #[error("`{0}` is the root supervisor; stop the tree with shutdown instead")]
    Root(String),
    #[error("the supervisor of `{0}` is stopping")]
    SupervisorStopping(String),
    #[error("the supervision tree has stopped")]
    TreeDown,
    #[error("cannot signal worker `{name}`: {reason}")]
    Signal { name: String, reason: String },
}

/// Why a tree stopped without being asked to.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum TreeFailure {
    #[error("{0}")]
    IntensityExceeded(GiveUp),
    /// A bug in the supervisor; its children were killed by their parent-death signal.
    #[error("the supervisor thread stopped unexpectedly")]
    SupervisorDied,
}
