//! Notifications of what happens in the tree, for counting restarts and driving displays.

use serde::Serialize;

use crate::exit::{ExitReason, GiveUp};

/// What happened in the tree, as a supervisor reports it (serialised for the event log).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SupervisorEvent {
    /// A worker's first process was spawned.
    Started {
        /// The worker's name.
        name: String,
        /// Its process id.
        pid: u32,
    },
    /// A worker was spawned again; `restarts` is its new restart count.
    Restarted {
        /// The worker's name.
        name: String,
        /// Its new process id.
        pid: u32,
        /// How often it was started again after its first start.
        restarts: u32,
    },
    /// A worker's process was reaped, or its spawn failed (then `pid` is `None`).
    Exited {
        /// The worker's name.
        name: String,
        /// The process id; `None` when the spawn failed.
        pid: Option<u32>,
        /// Why the process ended.
        reason: ExitReason,
    },
    /// A supervisor exceeded its restart intensity and is stopping its children.
    GaveUp(GiveUp),
}
