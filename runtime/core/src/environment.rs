//! What a supervisor tells the actor processes it starts, through environment variables.

use std::time::Duration;

/// Variable names shared by the supervisor side (which sets them) and the actor side.
pub mod vars {
    /// Holds the actor's name in its supervision tree.
    pub const ACTOR_NAME: &str = "FLOTILLA_ACTOR";
    /// Holds the name of the host the actor runs on.
    pub const HOST: &str = "FLOTILLA_HOST";
    /// Holds the host's iceoryx2 file prefix.
    pub const PREFIX: &str = "FLOTILLA_PREFIX";
    /// Holds the number of the fd the actor beats on (the write end of the supervisor's heartbeat
    /// pipe).
    pub const HEARTBEAT_FD: &str = "FLOTILLA_HEARTBEAT_FD";
    /// Holds how often the actor beats (ms).
    pub const HEARTBEAT_INTERVAL_MS: &str = "FLOTILLA_HEARTBEAT_INTERVAL_MS";
}

/// Default beat period when a supervisor set a heartbeat fd but no period.
const DEFAULT_HEARTBEAT_INTERVAL: Duration = Duration::from_millis(100);

/// The identity and wiring of one actor process.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ActorEnvironment {
    /// The actor's name in its supervision tree (its kind when started by hand).
    pub actor_name: String,
    /// The name of the host the actor runs on.
    pub host: String,
    /// The host's iceoryx2 file prefix, which every node of the host shares.
    pub prefix: String,
    /// The write end of the supervisor's heartbeat pipe; `None` without a supervisor or with
    /// heartbeats off.
    pub heartbeat_fd: Option<i32>,
    /// How often the actor beats on the heartbeat pipe.
    pub heartbeat_interval: Duration,
}

impl ActorEnvironment {
    /// Reads the environment a supervisor set; an actor started by hand gets names from its kind,
    /// the host name `local` and the prefix `flotilla`.
    pub fn from_process(kind: &str) -> Self {
        let var = |name: &str| std::env::var(name).ok().filter(|v| !v.is_empty());
        let heartbeat_interval = var(vars::HEARTBEAT_INTERVAL_MS)
            .and_then(|v| v.parse::<u64>().ok())
            .map(Duration::from_millis)
            .unwrap_or(DEFAULT_HEARTBEAT_INTERVAL);
        Self {
            actor_name: var(vars::ACTOR_NAME).unwrap_or_else(|| kind.to_owned()),
            host: var(vars::HOST).unwrap_or_else(|| "local".to_owned()),
            prefix: var(vars::PREFIX).unwrap_or_else(|| "flotilla".to_owned()),
            heartbeat_fd: var(vars::HEARTBEAT_FD).and_then(|v| v.parse().ok()),
            heartbeat_interval,
        }
    }
}
