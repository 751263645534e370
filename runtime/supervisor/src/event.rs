//! Notifications of what happens in the tree, for counting restarts and driving displays.

use serde::Serialize;

use crate::exit::{ExitReason, GiveUp};

#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SupervisorEvent {
    /// A worker's first process was spawned.
    Started { name: String, pid: u32 },
    /// A worker was spawned again; `restarts` is its new restart count.
    Restarted {
        name: String,
        pid: u32,
        restarts: u32,
    },
    /// A worker's process was reaped, or its spawn failed (then `pid` is `None`).
    Exited {
        name: String,
        pid: Option<u32>,
        reason: ExitReason,
    },
    /// A supervisor exceeded its restart intensity and is stopping its children.
    GaveUp(GiveUp),
}
