//! The supervisor thread's model of the tree: one node per supervisor and worker, built and
//! validated from a [`SupervisorSpec`], and its status snapshot.

use std::collections::HashSet;
use std::fs::File;
use std::path::Path;
use std::time::{Duration, Instant};

use crate::backoff::BackoffState;
use crate::error::StartError;
use crate::exit::{ExitReason, GiveUp};
use crate::intensity::RestartLog;
use crate::logs::{LineSplitter, LogSink};
use crate::process::Process;
use crate::spec::{ChildSpec, RestartType, Strategy, SupervisorSpec, WorkerSpec};
use crate::status::{NodeKind, NodeState, NodeStatus, TreeStatus};

/// Index into [`Tree::nodes`]; nodes are stored in pre-order, so the root is 0.
pub(crate) type NodeId = usize;
pub(crate) const ROOT: NodeId = 0;

pub(crate) struct Tree {
    pub(crate) nodes: Vec<Node>,
    /// Every supervisor after all of its descendants, so settling them in this order sees a
    /// nested supervisor's change before its parent.
    pub(crate) supervisors_bottom_up: Vec<NodeId>,
}

pub(crate) struct Node {
    pub(crate) name: String,
    pub(crate) path: String,
    pub(crate) parent: Option<NodeId>,
    /// The current run must end; set by the supervisor's strategy, its own stop, or an
    /// operator. An exit while set is expected and never counts as a failure.
    pub(crate) must_stop: bool,
    /// When down, start again at this instant (after earlier siblings, in sequential mode).
    pub(crate) start_at: Option<Instant>,
    pub(crate) starts: u32,
    pub(crate) started_at: Option<Instant>,
    pub(crate) last_exit: Option<ExitReason>,
    /// What "down without `start_at`" means.
    pub(crate) down: DownState,
    pub(crate) kind: Kind,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum DownState {
    Stopped,
    Exited,
    Failed,
}

pub(crate) enum Kind {
    Worker(Box<Worker>),
    Supervisor(Supervisor),
}

pub(crate) struct Worker {
    pub(crate) spec: WorkerSpec,
    pub(crate) backoff: BackoffState,
    pub(crate) log: LogSink,
    pub(crate) run: Option<Run>,
}

/// One run of a worker: its process until reaped.
pub(crate) struct Run {
    pub(crate) process: Process,
    pub(crate) stdout: Option<OutputStream>,
    pub(crate) stderr: Option<OutputStream>,
    /// Dropped at EOF, so a closed pipe is not polled forever.
    pub(crate) heartbeat: Option<File>,
    pub(crate) beat_deadline: Option<Instant>,
    pub(crate) beaten: bool,
    pub(crate) stop: Option<StopRequest>,
    /// Set when the supervisor itself sent SIGKILL, to report why.
    pub(crate) kill_reason: Option<ExitReason>,
}

/// SIGTERM was sent; SIGKILL follows at `kill_at`.
pub(crate) struct StopRequest {
    pub(crate) kill_at: Instant,
}

pub(crate) struct OutputStream {
    pub(crate) file: File,
    pub(crate) lines: LineSplitter,
}

impl OutputStream {
    pub(crate) fn new(file: File) -> Self {
        OutputStream {
            file,
            lines: LineSplitter::default(),
        }
    }
}

pub(crate) struct Supervisor {
    pub(crate) strategy: Strategy,
    pub(crate) restarts: RestartLog,
    pub(crate) children: Vec<NodeId>,
    pub(crate) phase: Phase,
}

pub(crate) enum Phase {
    Running,
    /// Stopping its children in reverse start order; `Some` when it gave up.
    Stopping(Option<GiveUp>),
    Down,
}

impl Tree {
    /// Validates `spec` (unique, file-name-safe names; non-zero heartbeats), creates the log
    /// directory and opens every worker's log file.
    pub(crate) fn build(
        spec: SupervisorSpec,
        log_dir: &Path,
        ring_lines: usize,
    ) -> Result<Tree, StartError> {
        validate(&spec)?;
        std::fs::create_dir_all(log_dir).map_err(|source| StartError::LogDir {
            path: log_dir.to_path_buf(),
            source,
        })?;
        let mut tree = Tree {
            nodes: Vec::new(),
            supervisors_bottom_up: Vec::new(),
        };
        tree.add_supervisor(spec, None, log_dir, ring_lines)?;
        tree.supervisors_bottom_up.reverse();
        Ok(tree)
    }

    fn add_supervisor(
        &mut self,
        spec: SupervisorSpec,
        parent: Option<NodeId>,
        log_dir: &Path,
        ring_lines: usize,
    ) -> Result<NodeId, StartError> {
        let id = self.push(
            spec.name,
            parent,
            Kind::Supervisor(Supervisor {
                strategy: spec.strategy,
                restarts: RestartLog::new(spec.intensity),
                children: Vec::new(),
                phase: Phase::Down,
            }),
        );
        self.supervisors_bottom_up.push(id);
        for child in spec.children {
            let child_id = match child {
                ChildSpec::Worker(worker) => {
                    let path = LogSink::path(log_dir, &worker.name);
                    let log = LogSink::open(path.clone(), ring_lines)
                        .map_err(|source| StartError::LogFile { path, source })?;
                    let name = worker.name.clone();
                    self.push(
                        name,
                        Some(id),
                        Kind::Worker(Box::new(Worker {
                            spec: worker,
                            backoff: BackoffState::default(),
                            log,
                            run: None,
                        })),
                    )
                }
                ChildSpec::Supervisor(supervisor) => {
                    self.add_supervisor(supervisor, Some(id), log_dir, ring_lines)?
                }
            };
            if let Kind::Supervisor(supervisor) = &mut self.nodes[id].kind {
                supervisor.children.push(child_id);
            }
        }
        Ok(id)
    }

    fn push(&mut self, name: String, parent: Option<NodeId>, kind: Kind) -> NodeId {
        let path = match parent {
            Some(parent) => format!("{}/{name}", self.nodes[parent].path),
            None => name.clone(),
        };
        self.nodes.push(Node {
            name,
            path,
            parent,
            must_stop: false,
            start_at: None,
            starts: 0,
            started_at: None,
            last_exit: None,
            down: DownState::Stopped,
            kind,
        });
        self.nodes.len() - 1
    }

    pub(crate) fn find(&self, name: &str) -> Option<NodeId> {
        self.nodes.iter().position(|node| node.name == name)
    }

    pub(crate) fn supervisor(&self, id: NodeId) -> Option<&Supervisor> {
        match &self.nodes[id].kind {
            Kind::Supervisor(supervisor) => Some(supervisor),
            Kind::Worker(_) => None,
        }
    }

    pub(crate) fn supervisor_mut(&mut self, id: NodeId) -> Option<&mut Supervisor> {
        match &mut self.nodes[id].kind {
            Kind::Supervisor(supervisor) => Some(supervisor),
            Kind::Worker(_) => None,
        }
    }

    pub(crate) fn children(&self, id: NodeId) -> Vec<NodeId> {
        self.supervisor(id)
            .map(|supervisor| supervisor.children.clone())
            .unwrap_or_default()
    }

    /// A worker with a process, or a supervisor that has not finished stopping.
    pub(crate) fn is_up(&self, id: NodeId) -> bool {
        match &self.nodes[id].kind {
            Kind::Worker(worker) => worker.run.is_some(),
            Kind::Supervisor(supervisor) => !matches!(supervisor.phase, Phase::Down),
        }
    }

    pub(crate) fn is_stopping(&self, id: NodeId) -> bool {
        match &self.nodes[id].kind {
            Kind::Worker(worker) => worker.run.as_ref().is_some_and(|run| run.stop.is_some()),
            Kind::Supervisor(supervisor) => matches!(supervisor.phase, Phase::Stopping(_)),
        }
    }

    pub(crate) fn status(&self, now: Instant) -> TreeStatus {
        let nodes = self
            .nodes
            .iter()
            .map(|node| {
                let (kind, restart_type, pid) = match &node.kind {
                    Kind::Worker(worker) => (
                        NodeKind::Worker,
                        worker.spec.restart,
                        worker.run.as_ref().map(|run| run.process.pid()),
                    ),
                    Kind::Supervisor(_) => (NodeKind::Supervisor, RestartType::Permanent, None),
                };
                NodeStatus {
                    name: node.name.clone(),
                    path: node.path.clone(),
                    parent: node.parent.map(|parent| self.nodes[parent].name.clone()),
                    kind,
                    state: node_state(node, now),
                    pid,
                    restarts: node.starts.saturating_sub(1),
                    restart_type,
                    uptime: node
                        .started_at
                        .map(|started| now.saturating_duration_since(started)),
                    last_exit: node.last_exit.as_ref().map(ToString::to_string),
                    last_exit_reason: node.last_exit.clone(),
                }
            })
            .collect();
        TreeStatus { nodes }
    }
}

fn node_state(node: &Node, now: Instant) -> NodeState {
    let up = match &node.kind {
        Kind::Worker(worker) => worker.run.as_ref().map(|run| {
            if run.stop.is_some() {
                NodeState::Stopping
            } else if worker.spec.heartbeat.is_some() && !run.beaten {
                NodeState::Starting
            } else {
                NodeState::Running
            }
        }),
        Kind::Supervisor(supervisor) => match supervisor.phase {
            Phase::Running => Some(NodeState::Running),
            Phase::Stopping(_) => Some(NodeState::Stopping),
            Phase::Down => None,
        },
    };
    up.unwrap_or(match node.start_at {
        Some(at) if at > now => NodeState::Backoff,
        Some(_) => NodeState::Starting,
        None => match node.down {
            DownState::Stopped => NodeState::Stopped,
            DownState::Exited => NodeState::Exited,
            DownState::Failed => NodeState::Failed,
        },
    })
}

/// Supervisors nested deeper than this are refused: the tree is built and stopped recursively,
/// and no real deployment needs more.
pub const MAX_DEPTH: usize = 32;

/// The longest duration a spec may carry: deadlines are `Instant::now() + duration`, which
/// panics on overflow, and a month is longer than any sane timeout.
pub const MAX_DURATION: Duration = Duration::from_secs(30 * 24 * 3600);

fn validate(root: &SupervisorSpec) -> Result<(), StartError> {
    let mut seen = HashSet::new();
    let mut check_name = |name: &str| -> Result<(), StartError> {
        let invalid = |reason| StartError::InvalidName {
            name: name.to_owned(),
            reason,
        };
        if name.is_empty() {
            return Err(invalid("names must not be empty"));
        }
        if name == "." || name == ".." || name.contains(['/', '\0']) {
            return Err(invalid("names are file names: no `/`, NUL, `.` or `..`"));
        }
        if !seen.insert(name.to_owned()) {
            return Err(StartError::DuplicateName(name.to_owned()));
        }
        Ok(())
    };
    let mut pending = vec![(root, 1)];
    check_name(&root.name)?;
    while let Some((supervisor, depth)) = pending.pop() {
        if depth > MAX_DEPTH {
            return Err(StartError::TooDeep(supervisor.name.clone()));
        }
        let within = supervisor.intensity.within;
        check_duration(
            &supervisor.name,
            "intensity.within",
            within,
            Duration::from_millis(1),
        )?;
        for child in &supervisor.children {
            check_name(child.name())?;
            match child {
                ChildSpec::Worker(worker) => {
                    if worker.heartbeat.is_some_and(|deadline| deadline.is_zero()) {
                        return Err(StartError::ZeroHeartbeat(worker.name.clone()));
                    }
                    let name = &worker.name;
                    if let Some(deadline) = worker.heartbeat {
                        check_duration(name, "heartbeat", deadline, Duration::ZERO)?;
                    }
                    check_duration(
                        name,
                        "shutdown_timeout",
                        worker.shutdown_timeout,
                        Duration::ZERO,
                    )?;
                    check_duration(
                        name,
                        "backoff.initial",
                        worker.backoff.initial,
                        Duration::ZERO,
                    )?;
                    check_duration(name, "backoff.max", worker.backoff.max, Duration::ZERO)?;
                    check_duration(
                        name,
                        "backoff.reset_after",
                        worker.backoff.reset_after,
                        Duration::ZERO,
                    )?;
                }
                ChildSpec::Supervisor(nested) => pending.push((nested, depth + 1)),
            }
        }
    }
    Ok(())
}

fn check_duration(
    node: &str,
    field: &'static str,
    value: Duration,
    min: Duration,
) -> Result<(), StartError> {
    if value < min || value > MAX_DURATION {
        return Err(StartError::OutOfRange {
            node: node.to_owned(),
            field,
            value,
            min,
            max: MAX_DURATION,
        });
    }
    Ok(())
}
