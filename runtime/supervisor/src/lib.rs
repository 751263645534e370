//! Erlang/OTP-style supervision trees of OS processes.
//!
//! A tree is a [`SupervisorSpec`]: a supervisor with a [`Strategy`], a restart [`Intensity`]
//! and children in start order, each a worker (an OS process, [`WorkerSpec`]) or a nested
//! supervisor. [`Supervisor::start`] runs the tree on one supervisor thread and returns a
//! [`SupervisorHandle`] to watch and control it.
//!
//! ```no_run
//! use std::time::Duration;
//! use flotilla_supervisor::{
//!     RestartType, Strategy, Supervisor, SupervisorOptions, SupervisorSpec, WorkerSpec,
//! };
//!
//! let tree = SupervisorSpec::new("host", Strategy::OneForOne)
//!     .intensity(5, Duration::from_secs(10))
//!     .child(
//!         WorkerSpec::new("ticker", "/usr/bin/flotilla")
//!             .args(["actor", "ticker"])
//!             .heartbeat(Duration::from_secs(1)),
//!     )
//!     .child(WorkerSpec::new("once", "/bin/true").restart(RestartType::Transient));
//! let handle = Supervisor::start(tree, SupervisorOptions::new("/var/log/flotilla"))?;
//! handle.kill("ticker")?; // comes back at once: its first failure after a healthy run
//! handle.shutdown();
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Semantics
//!
//! * **Restart types** ([`RestartType`]): permanent children are always restarted, transient
//!   ones only after an abnormal exit ([`ExitReason::is_abnormal`]), temporary ones never.
//! * **Strategies** ([`Strategy`]): when a child is to be restarted, `OneForAll` also restarts
//!   every running sibling and `RestForOne` the siblings started after it. Those siblings are
//!   stopped gracefully one at a time in reverse start order, then everything is started again
//!   in start order, each start waiting for the earlier ones (including the failed child's
//!   backoff delay). Temporary siblings are stopped but not restarted; siblings that were
//!   already down stay down.
//! * **Intensity** ([`Intensity`]): every failure-driven restart counts (one per failure,
//!   however many siblings it restarts). More than `max_restarts` within `within` and the
//!   supervisor gives up: it stops all its children in reverse start order and fails to its
//!   parent, which handles it as a failed permanent child (restarted at once, counted in the
//!   parent's intensity). When the root gives up, the tree stops and
//!   [`SupervisorHandle::wait`] returns [`TreeFailure::IntensityExceeded`]. Operator
//!   restarts ([`SupervisorHandle::restart`]) and stops never count.
//! * **Backoff** ([`Backoff`]): the first restart after a healthy run is immediate; repeated
//!   early failures wait `initial`, `2·initial`, … up to `max`.
//! * **Shutdown**: SIGTERM, then SIGKILL after the child's `shutdown_timeout`. Stopping a
//!   supervisor (shutdown, strategy, operator) stops its children one after another in reverse
//!   start order, each fully reaped before the next is asked.
//! * **Heartbeat**: a worker with a `heartbeat` deadline inherits the write end of a pipe as
//!   descriptor 3, a number also given in `FLOTILLA_HEARTBEAT_FD` ([`HEARTBEAT_FD_ENV`]), and
//!   must write a byte to it at least once per deadline, the first deadline counting from its
//!   spawn. A
//!   missed deadline kills it with SIGKILL and counts as an abnormal exit
//!   ([`ExitReason::HeartbeatTimeout`]).
//! * **Output**: stdout and stderr lines are appended to `<log_dir>/<name>.log` and the last
//!   [`SupervisorOptions::ring_lines`] are kept in memory ([`SupervisorHandle::log_tail`],
//!   [`SupervisorHandle::follow_logs`]).
//! * **No orphans**: every child gets `PR_SET_PDEATHSIG(SIGKILL)` (it dies with the supervisor
//!   thread), signals go through pidfds (never to a reaped, reusable pid), and after
//!   [`SupervisorHandle::shutdown`] returns every process the tree started is reaped, pending
//!   restarts included. Do not reap this process's children elsewhere (`waitpid(-1)`).
//!
//! The supervisor thread blocks in `poll(2)` on every child's pidfd and pipes and an eventfd for
//! commands, with a timeout at the nearest deadline: idle trees cost no CPU. Linux ≥ 5.3 only.

#![warn(missing_docs)]

mod backoff;
mod engine;
mod error;
mod event;
mod exit;
mod handle;
mod hooks;
mod intensity;
mod logs;
mod process;
mod serde_secs;
mod spec;
mod status;
mod sys;
mod tree;

pub use error::{ControlError, StartError, TreeFailure};
pub use event::SupervisorEvent;
pub use exit::{ExitReason, GiveUp};
pub use handle::{Supervisor, SupervisorHandle, SupervisorOptions};
pub use hooks::{ChildHooks, NoHooks};
pub use logs::FOLLOW_QUEUE_LINES;
pub use process::HEARTBEAT_FD_ENV;
pub use spec::{Backoff, ChildSpec, Intensity, RestartType, Strategy, SupervisorSpec, WorkerSpec};
pub use status::{NodeKind, NodeState, NodeStatus, TreeStatus};
pub use tree::{MAX_DEPTH, MAX_DURATION};
