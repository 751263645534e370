//! What a supervision tree is made of: supervisors, workers and their policies.

use std::ffi::OsString;
use std::path::PathBuf;
use std::time::Duration;

use serde::{Deserialize, Serialize};

/// When a child that stopped on its own is started again (OTP's `restart` flag).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RestartType {
    /// Always restarted, whatever the exit.
    Permanent,
    /// Restarted only after an abnormal exit: a non-zero exit code, any signal, a missed
    /// heartbeat deadline or a failed spawn. Exit code 0 leaves it stopped.
    Transient,
    /// Never restarted, not even when a sibling's failure makes `OneForAll` or `RestForOne`
    /// stop it.
    Temporary,
}

/// Which children a supervisor restarts when one of them fails.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Strategy {
    /// Only the failed child.
    OneForOne,
    /// Every child: the running siblings are stopped (reverse start order) and all are
    /// started again in start order.
    OneForAll,
    /// The failed child and the children started after it.
    RestForOne,
}

/// Restart intensity: more than `max_restarts` restarts within `within` make the supervisor
/// give up, stop all its children and fail to its parent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Intensity {
    pub max_restarts: u32,
    pub within: Duration,
}

impl Default for Intensity {
    /// Three restarts within five seconds.
    fn default() -> Self {
        Intensity {
            max_restarts: 3,
            within: Duration::from_secs(5),
        }
    }
}

/// Per-child exponential backoff of restarts after repeated failures.
///
/// As in OTP, the first restart after a healthy run is immediate. A child is *healthy* once it
/// has run for `reset_after` since its last start. Each further failure before that doubles the
/// delay, so the delays of consecutive early failures are
/// `0, initial, 2·initial, 4·initial, …`, each capped at `max`. A failed spawn counts as a
/// failure after zero run time. Restarts made by a strategy (a sibling failed) or by an
/// operator are not delayed and leave the count alone.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Backoff {
    pub initial: Duration,
    pub max: Duration,
    pub reset_after: Duration,
}

impl Default for Backoff {
    /// 100 ms doubling up to 5 s; healthy after 10 s of running.
    fn default() -> Self {
        Backoff {
            initial: Duration::from_millis(100),
            max: Duration::from_secs(5),
            reset_after: Duration::from_secs(10),
        }
    }
}

/// An OS process the supervisor starts, watches and restarts.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WorkerSpec {
    /// Unique in the whole tree; also the log file's name (`<log_dir>/<name>.log`).
    pub name: String,
    pub program: PathBuf,
    pub args: Vec<OsString>,
    /// Added to the supervisor's own environment.
    pub env: Vec<(OsString, OsString)>,
    pub restart: RestartType,
    /// Time between SIGTERM and SIGKILL when the child is stopped. Zero kills at once.
    pub shutdown_timeout: Duration,
    /// Liveness deadline: the child must write a byte to the file descriptor named by
    /// `FLOTILLA_HEARTBEAT_FD` at least this often, or it is killed and handled as failed.
    /// The first deadline counts from the spawn, so start-up gets the same allowance.
    pub heartbeat: Option<Duration>,
    pub backoff: Backoff,
}

impl WorkerSpec {
    /// A permanent worker without heartbeat, with a 5 s shutdown timeout and the default
    /// backoff.
    pub fn new(name: impl Into<String>, program: impl Into<PathBuf>) -> Self {
        WorkerSpec {
            name: name.into(),
            program: program.into(),
            args: Vec::new(),
            env: Vec::new(),
            restart: RestartType::Permanent,
            shutdown_timeout: Duration::from_secs(5),
            heartbeat: None,
            backoff: Backoff::default(),
        }
    }

    pub fn args<I, S>(mut self, args: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: Into<OsString>,
    {
        self.args.extend(args.into_iter().map(Into::into));
        self
    }

    pub fn env(mut self, key: impl Into<OsString>, value: impl Into<OsString>) -> Self {
        self.env.push((key.into(), value.into()));
        self
    }

    pub fn restart(mut self, restart: RestartType) -> Self {
        self.restart = restart;
        self
    }

    pub fn shutdown_timeout(mut self, timeout: Duration) -> Self {
        self.shutdown_timeout = timeout;
        self
    }

    pub fn heartbeat(mut self, deadline: Duration) -> Self {
        self.heartbeat = Some(deadline);
        self
    }

    pub fn backoff(mut self, backoff: Backoff) -> Self {
        self.backoff = backoff;
        self
    }
}

/// A supervisor: the root of a tree, or a nested supervisor inside its parent's process.
///
/// A nested supervisor is a permanent child of its parent: it is restarted whenever it fails
/// (its intensity was exceeded), immediately and without backoff.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SupervisorSpec {
    /// Unique in the whole tree.
    pub name: String,
    pub strategy: Strategy,
    pub intensity: Intensity,
    /// In start order.
    pub children: Vec<ChildSpec>,
}

impl SupervisorSpec {
    /// A supervisor with the default intensity and no children yet.
    pub fn new(name: impl Into<String>, strategy: Strategy) -> Self {
        SupervisorSpec {
            name: name.into(),
            strategy,
            intensity: Intensity::default(),
            children: Vec::new(),
        }
    }

    pub fn intensity(mut self, max_restarts: u32, within: Duration) -> Self {
        self.intensity = Intensity {
            max_restarts,
            within,
        };
        self
    }

    /// Appends a child; children start in the order they are added.
    pub fn child(mut self, child: impl Into<ChildSpec>) -> Self {
        self.children.push(child.into());
        self
    }
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ChildSpec {
    Worker(WorkerSpec),
    Supervisor(SupervisorSpec),
}

impl ChildSpec {
    pub fn name(&self) -> &str {
        match self {
            ChildSpec::Worker(worker) => &worker.name,
            ChildSpec::Supervisor(supervisor) => &supervisor.name,
        }
    }
}

impl From<WorkerSpec> for ChildSpec {
    fn from(worker: WorkerSpec) -> Self {
        ChildSpec::Worker(worker)
    }
}

impl From<SupervisorSpec> for ChildSpec {
    fn from(supervisor: SupervisorSpec) -> Self {
        ChildSpec::Supervisor(supervisor)
    }
}
