//! A host's supervision tree on its telemetry (`flotilla/telemetry/tree`): every node's state,
//! pid, restarts, uptime and last exit, published once a second and at once after every start,
//! exit, restart or give-up (the event rides along), so a viewer sees a restart within
//! milliseconds without asking the control plane.

use std::sync::mpsc::RecvTimeoutError;
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use flotilla_clock::{FleetClock, FleetTime};
use flotilla_supervisor::{NodeKind, SupervisorEvent, SupervisorHandle, TreeStatus};
use flotilla_transports::{
    Deployment, EncodedPublisher, EncodedTopic, TopicDeclaration, TopicLimits,
};
use serde::{Deserialize, Serialize};

/// Name of the topic a host's supervisor publishes its tree on.
pub const TREE_TOPIC: &str = "flotilla/telemetry/tree";

/// Every supervisor's tree reports: many writers into one stream.
pub const TREE_DECLARATION: TopicDeclaration =
    TopicDeclaration::new(TREE_TOPIC, TopicLimits::FAN_IN, 8192);

/// How often the tree is published when nothing happens.
pub const TREE_PERIOD: Duration = Duration::from_secs(1);

/// The telemetry topic of a host's supervision tree.
pub fn tree_topic() -> EncodedTopic<TreeReport> {
    TREE_DECLARATION.encoded()
}

/// One node of the tree (a supervisor or an actor).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TreeNode {
    /// The node's name.
    pub name: String,
    /// Names from the root down, joined by `/`.
    pub path: String,
    /// Whether it supervises further children.
    pub supervisor: bool,
    /// `starting`, `running`, `backoff`, `stopping`, `stopped`, `exited` or `failed`.
    pub state: String,
    /// Its process id while it has one.
    pub pid: Option<u32>,
    /// How often it was started again.
    pub restarts: u32,
    /// Seconds since its current run started.
    pub uptime_s: Option<f64>,
    /// Why its last process ended, as a sentence.
    pub last_exit: Option<String>,
}

/// What just happened in the tree.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TreeEvent {
    /// `started`, `restarted`, `exited` or `gave_up`.
    pub kind: String,
    /// The node it happened to.
    pub name: String,
    /// Its process id, when it has one.
    pub pid: Option<u32>,
    /// Why it exited or gave up.
    pub reason: Option<String>,
}

/// A host's tree, as its supervisor publishes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TreeReport {
    /// The host.
    pub host: String,
    /// Its iceoryx2 prefix.
    pub prefix: String,
    /// Wall-clock time of the report (ns since the Unix epoch).
    pub unix_ns: u64,
    /// Fleet time of the report, once the host's clock is synced.
    pub fleet: Option<FleetTime>,
    /// Every node in pre-order.
    pub nodes: Vec<TreeNode>,
    /// The event that prompted this report; `None` for a periodic one.
    pub event: Option<TreeEvent>,
}

/// The supervisor's telemetry thread; it ends when the tree is down.
pub struct TreeTelemetry {
    thread: Option<JoinHandle<()>>,
}

impl TreeTelemetry {
    /// Publishes `tree`'s state on `deployment`'s telemetry as host `host`. A host without a
    /// usable telemetry topic logs why and runs on without it.
    pub fn spawn(tree: &SupervisorHandle, deployment: &Deployment, host: &str) -> Self {
        let tree = tree.clone();
        let events = tree.events();
        let deployment = deployment.clone();
        let host = host.to_owned();
        let thread = std::thread::Builder::new()
            .name("tree-telemetry".into())
            .spawn(move || {
                let node = match deployment.node(&format!("{host}-supervisor")) {
                    Ok(node) => node,
                    Err(e) => {
                        tracing::warn!(target: "flotilla::runtime", error = %e, "no tree telemetry");
                        return;
                    }
                };
                let mut publisher = match EncodedPublisher::open(&node, &tree_topic()) {
                    Ok(publisher) => publisher,
                    Err(e) => {
                        tracing::warn!(target: "flotilla::runtime", error = %e, "no tree telemetry");
                        return;
                    }
                };
                let clock = FleetClock::open(deployment.prefix()).ok();
                let mut next = Instant::now();
                loop {
                    let wait = next.saturating_duration_since(Instant::now());
                    let event = match events.recv_timeout(wait) {
                        Ok(event) => Some(event),
                        Err(RecvTimeoutError::Timeout) => {
                            next = Instant::now() + TREE_PERIOD;
                            None
                        }
                        Err(RecvTimeoutError::Disconnected) => return,
                    };
                    let report = TreeReport {
                        host: host.clone(),
                        prefix: deployment.prefix().to_owned(),
                        unix_ns: SystemTime::now()
                            .duration_since(UNIX_EPOCH)
                            .map_or(0, |d| d.as_nanos() as u64),
                        fleet: clock.as_ref().and_then(|clock| clock.now().ok()),
                        nodes: nodes(&tree.status()),
                        event: event.map(tree_event),
                    };
                    // A lost report is replaced by the next one within a second.
                    let _ = publisher.send(&report);
                }
            });
        match thread {
            Ok(thread) => Self {
                thread: Some(thread),
            },
            Err(e) => {
                tracing::warn!(target: "flotilla::runtime", error = %e, "no tree telemetry thread");
                Self { thread: None }
            }
        }
    }

    /// Waits for the thread, which ends once the tree is down.
    pub fn join(mut self) {
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

fn nodes(status: &TreeStatus) -> Vec<TreeNode> {
    status
        .nodes
        .iter()
        .map(|node| TreeNode {
            name: node.name.clone(),
            path: node.path.clone(),
            supervisor: node.kind == NodeKind::Supervisor,
            state: serde_json::to_value(node.state)
                .ok()
                .and_then(|v| v.as_str().map(str::to_owned))
                .unwrap_or_default(),
            pid: node.pid,
            restarts: node.restarts,
            uptime_s: node.uptime.map(|d| d.as_secs_f64()),
            last_exit: node.last_exit.clone(),
        })
        .collect()
}

fn tree_event(event: SupervisorEvent) -> TreeEvent {
    match event {
        SupervisorEvent::Started { name, pid } => TreeEvent {
            kind: "started".into(),
            name,
            pid: Some(pid),
            reason: None,
        },
        SupervisorEvent::Restarted { name, pid, .. } => TreeEvent {
            kind: "restarted".into(),
            name,
            pid: Some(pid),
            reason: None,
        },
        SupervisorEvent::Exited { name, pid, reason } => TreeEvent {
            kind: "exited".into(),
            name,
            pid,
            reason: Some(reason.to_string()),
        },
        SupervisorEvent::GaveUp(give_up) => TreeEvent {
            kind: "gave_up".into(),
            name: give_up.supervisor.clone(),
            pid: None,
            reason: Some(give_up.to_string()),
        },
    }
}
