//! Requests and replies of the control plane.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "request", rename_all = "snake_case")]
pub enum Request {
    Status,
    /// The last `lines` lines of an actor's log.
    Logs { actor: String, lines: usize },
    /// The last `lines` lines, then every new line until the client hangs up (local socket only).
    Follow { actor: String, lines: usize },
    /// SIGKILL, for fault injection.
    Kill { actor: String },
    Restart { actor: String },
    Down,
    /// The host's fleet-clock model.
    Clock,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reply", rename_all = "snake_case")]
pub enum Reply {
    Status { host: String, status: serde_json::Value },
    Lines { lines: Vec<String> },
    Killed { actor: String, pid: u32 },
    Clock { host: String, clock: serde_json::Value },
    Done,
    Error { message: String },
}
