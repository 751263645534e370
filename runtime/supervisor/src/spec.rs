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
    /// Restarts allowed within the window; one more makes the supervisor give up.
    pub max_restarts: u32,
    /// The window restarts are counted in.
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
    /// Delay of the second restart in a row of early failures, doubled for each further one.
    pub initial: Duration,
    /// The longest delay.
    pub max: Duration,
    /// Run time after which the child counts as healthy and the delays start over.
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
    /// The program to run.
    pub program: PathBuf,
    /// Its arguments.
    pub args: Vec<OsString>,
    /// Added to the supervisor's own environment.
    pub env: Vec<(OsString, OsString)>,
    /// When it is started again after it stopped on its own.
    pub restart: RestartType,
    /// Time between SIGTERM and SIGKILL when the child is stopped. Zero kills at once.
    pub shutdown_timeout: Duration,
    /// Liveness deadline: the child must write a byte to the file descriptor named by
    /// `FLOTILLA_HEARTBEAT_FD` at least this often, or it is killed and handled as failed.
    /// The first deadline counts from the spawn, so start-up gets the same allowance.
    pub heartbeat: Option<Duration>,
    /// How its restarts after repeated early failures are delayed.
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

    /// Appends `args` to the program's arguments.
    pub fn args<I, S>(mut self, args: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: Into<OsString>,
    {
        self.args.extend(args.into_iter().map(Into::into));
        self
    }

    /// Adds `key=value` to the child's environment.
    pub fn env(mut self, key: impl Into<OsString>, value: impl Into<OsString>) -> Self {
        self.env.push((key.into(), value.into()));
        self
    }

    /// Sets when the worker is started again after it stopped on its own.
    pub fn restart(mut self, restart: RestartType) -> Self {
        self.restart = restart;
        self
    }

    /// Sets the time between SIGTERM and SIGKILL when the worker is stopped.
    pub fn shutdown_timeout(mut self, timeout: Duration) -> Self {
        self.shutdown_timeout = timeout;
        self
    }

    /// Kills and restarts the worker when it does not beat within `deadline`.
    pub fn heartbeat(mut self, deadline: Duration) -> Self {
        self.heartbeat = Some(deadline);
        self
    }

    /// Sets how the worker's restarts after repeated early failures are delayed.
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
    /// Which children it restarts when one fails.
    pub strategy: Strategy,
    /// How many restarts it allows within a window before it gives up.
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

    /// Allows `max_restarts` restarts within `within` before the supervisor gives up.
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

/// A node of the tree below a supervisor.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ChildSpec {
    /// A worker: one OS process.
    Worker(WorkerSpec),
    /// A supervisor of further children.
    Supervisor(SupervisorSpec),
}

impl ChildSpec {
    /// The child's name, unique in the tree.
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
