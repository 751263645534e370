//! A snapshot of the tree for `status` displays and scripts.

use std::time::Duration;

use serde::Serialize;

use crate::exit::ExitReason;
use crate::spec::RestartType;

/// Every node of the tree in pre-order: a supervisor, then its children in start order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TreeStatus {
    /// The nodes, a supervisor before its children.
    pub nodes: Vec<NodeStatus>,
}

impl TreeStatus {
    /// The node named `name`, if there is one.
    pub fn node(&self, name: &str) -> Option<&NodeStatus> {
        self.nodes.iter().find(|node| node.name == name)
    }

    /// The workers, in pre-order.
    pub fn workers(&self) -> impl Iterator<Item = &NodeStatus> {
        self.nodes
            .iter()
            .filter(|node| node.kind == NodeKind::Worker)
    }
}

/// One node's state, as [`SupervisorHandle::status`](crate::SupervisorHandle::status) reports it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NodeStatus {
    /// The node's name.
    pub name: String,
    /// Names from the root down to this node, joined by `/`.
    pub path: String,
    /// The supervising node; `None` for the root.
    pub parent: Option<String>,
    /// Worker or supervisor.
    pub kind: NodeKind,
    /// Where it is in its life cycle.
    pub state: NodeState,
    /// Set while a worker's process exists (until it is reaped).
    pub pid: Option<u32>,
    /// How often the node was started again after its first start: by its own failure, a
    /// sibling's failure under `OneForAll`/`RestForOne`, its supervisor's restart or an
    /// operator's `restart`.
    pub restarts: u32,
    /// Always `Permanent` for supervisors.
    pub restart_type: RestartType,
    /// Time since the current run started; `None` while not running.
    #[serde(
        rename = "uptime_s",
        serialize_with = "crate::serde_secs::serialize_option"
    )]
    pub uptime: Option<Duration>,
    /// `last_exit_reason` as a sentence.
    pub last_exit: Option<String>,
    /// Why its last process ended; `None` before it ended once.
    pub last_exit_reason: Option<ExitReason>,
}

/// Whether a node is a worker or a supervisor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NodeKind {
    /// An OS process.
    Worker,
    /// A supervisor of further children.
    Supervisor,
}

/// Where a node is in its life cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NodeState {
    /// Waiting for earlier siblings to start, or (for a worker with a heartbeat deadline)
    /// spawned but not yet beating.
    Starting,
    /// Started and, for a worker with a heartbeat deadline, beating.
    Running,
    /// Waiting for its backoff delay before a restart.
    Backoff,
    /// Asked to stop (SIGTERM sent, or a supervisor stopping its children).
    Stopping,
    /// Stopped by the supervisor or an operator; an operator `restart` brings it back.
    Stopped,
    /// Ended on its own and is not restarted (temporary, or transient with a clean exit).
    Exited,
    /// A supervisor that gave up, or the child that made it give up.
    Failed,
}
