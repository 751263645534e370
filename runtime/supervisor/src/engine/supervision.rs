//! The OTP state machine: what each supervisor stops and starts, and what a child's exit
//! means for it and its siblings.
//!
//! A supervisor works *sequentially* (one stop at a time in reverse start order, then starts
//! in start order, each waiting for the earlier ones) when its strategy is
//! `OneForAll`/`RestForOne` or when it is stopping; a `OneForOne` supervisor handles each child
//! on its own, so one child's backoff never delays another's restart.

use std::time::{Duration, Instant};

use super::{Engine, Startup};
use crate::error::{StartError, TreeFailure};
use crate::event::SupervisorEvent;
use crate::exit::{ExitReason, GiveUp};
use crate::process;
use crate::spec::{RestartType, Strategy};
use crate::tree::{DownState, Kind, NodeId, OutputStream, Phase, Run, StopRequest, Tree, ROOT};

impl Engine {
    /// Steps every supervisor, deepest first, until none can make progress.
    pub(super) fn settle(&mut self) {
        loop {
            let mut progressed = false;
            for index in 0..self.tree.supervisors_bottom_up.len() {
                let id = self.tree.supervisors_bottom_up[index];
                while self.step(id) {
                    progressed = true;
                }
            }
            if !progressed {
                break;
            }
        }
    }

    /// Does the next thing supervisor `id` has to do; false when it has to wait.
    fn step(&mut self, id: NodeId) -> bool {
        let Some(supervisor) = self.tree.supervisor(id) else {
            return false;
        };
        let stopping = match supervisor.phase {
            Phase::Down => return false,
            Phase::Running => false,
            Phase::Stopping(_) => true,
        };
        let sequential = stopping || supervisor.strategy != Strategy::OneForOne;
        let children = supervisor.children.clone();
        if stopping && children.iter().all(|&child| !self.tree.is_up(child)) {
            self.finish_stop(id);
            return true;
        }
        let now = Instant::now();
        let due = |tree: &Tree, child: NodeId| {
            !tree.is_up(child) && tree.nodes[child].start_at.is_some_and(|at| at <= now)
        };
        if sequential {
            if children.iter().any(|&child| self.tree.is_stopping(child)) {
                return false;
            }
            let to_stop = children
                .iter()
                .rev()
                .find(|&&child| self.tree.nodes[child].must_stop && self.tree.is_up(child));
            if let Some(&child) = to_stop {
                self.begin_stop(child);
                return true;
            }
            let next_start = children.iter().find(|&&child| {
                !self.tree.is_up(child) && self.tree.nodes[child].start_at.is_some()
            });
            match next_start {
                Some(&child) if due(&self.tree, child) => {
                    self.start(child);
                    true
                }
                _ => false,
            }
        } else {
            for &child in &children {
                let node = &self.tree.nodes[child];
                if node.must_stop && self.tree.is_up(child) && !self.tree.is_stopping(child) {
                    self.begin_stop(child);
                    return true;
                }
                if due(&self.tree, child) {
                    self.start(child);
                    return true;
                }
            }
            false
        }
    }

    pub(super) fn start(&mut self, id: NodeId) {
        let now = Instant::now();
        let node = &mut self.tree.nodes[id];
        node.start_at = None;
        node.must_stop = false;
        node.starts = node.starts.saturating_add(1);
        match &mut node.kind {
            Kind::Supervisor(supervisor) => {
                supervisor.phase = Phase::Running;
                supervisor.restarts.clear();
                node.started_at = Some(now);
                tracing::debug!(supervisor = %node.name, "starting");
                for child in self.tree.children(id) {
                    let child = &mut self.tree.nodes[child];
                    child.must_stop = false;
                    child.start_at = Some(now);
                }
                // Its children start now, before the siblings that come after it.
                while self.step(id) {}
            }
            Kind::Worker(_) => self.spawn_worker(id),
        }
    }

    fn spawn_worker(&mut self, id: NodeId) {
        let name = self.tree.nodes[id].name.clone();
        self.call_hook(|hooks| hooks.before_start(&name));
        let node = &mut self.tree.nodes[id];
        let Kind::Worker(worker) = &mut node.kind else {
            return;
        };
        match process::spawn(&worker.spec) {
            Ok(spawned) => {
                let now = Instant::now();
                let pid = spawned.process.pid();
                worker.run = Some(Run {
                    process: spawned.process,
                    stdout: Some(OutputStream::new(spawned.stdout)),
                    stderr: Some(OutputStream::new(spawned.stderr)),
                    heartbeat: spawned.heartbeat,
                    beat_deadline: worker.spec.heartbeat.map(|deadline| now + deadline),
                    beaten: false,
                    stop: None,
                    kill_reason: None,
                });
                node.started_at = Some(now);
                let restarts = node.starts.saturating_sub(1);
                tracing::info!(child = %name, pid, restarts, "started");
                self.emit(if restarts == 0 {
                    SupervisorEvent::Started { name, pid }
                } else {
                    SupervisorEvent::Restarted {
                        name,
                        pid,
                        restarts,
                    }
                });
            }
            Err(error) => {
                let reason =
                    ExitReason::SpawnFailed(format!("{}: {error}", worker.spec.program.display()));
                self.handle_down(id, reason, None);
            }
        }
    }

    /// SIGTERM to a worker (SIGKILL follows from `fire_timers`), or a supervisor's stop of
    /// all its children.
    fn begin_stop(&mut self, id: NodeId) {
        let node = &mut self.tree.nodes[id];
        match &mut node.kind {
            Kind::Worker(worker) => {
                let Some(run) = &mut worker.run else { return };
                if run.stop.is_some() {
                    return;
                }
                run.stop = Some(StopRequest {
                    kill_at: Instant::now() + worker.spec.shutdown_timeout,
                });
                tracing::info!(child = %node.name, pid = run.process.pid(), "stopping");
                if let Err(error) = run.process.signal(rustix::process::Signal::TERM) {
                    tracing::debug!(child = %node.name, %error, "cannot send SIGTERM");
                }
            }
            Kind::Supervisor(_) => self.stop_supervisor(id, None),
        }
    }

    /// Puts supervisor `id` into its stopping phase: no more starts, every child stopped in
    /// reverse start order. `failure` records that it gave up.
    pub(super) fn stop_supervisor(&mut self, id: NodeId, failure: Option<GiveUp>) {
        let children = self.tree.children(id);
        let Some(supervisor) = self.tree.supervisor_mut(id) else {
            return;
        };
        match &mut supervisor.phase {
            Phase::Down => return,
            Phase::Stopping(existing) => {
                if existing.is_none() {
                    *existing = failure;
                }
            }
            Phase::Running => supervisor.phase = Phase::Stopping(failure),
        }
        for child in children {
            let up = self.tree.is_up(child);
            let node = &mut self.tree.nodes[child];
            node.must_stop = up;
            if node.start_at.take().is_some() && !up {
                node.down = DownState::Stopped;
            }
        }
    }

    /// All children of stopping supervisor `id` are down: it is down too.
    fn finish_stop(&mut self, id: NodeId) {
        let Some(supervisor) = self.tree.supervisor_mut(id) else {
            return;
        };
        let Phase::Stopping(failure) = std::mem::replace(&mut supervisor.phase, Phase::Down) else {
            return;
        };
        let node = &mut self.tree.nodes[id];
        tracing::debug!(supervisor = %node.name, "stopped");
        if id == ROOT {
            node.started_at = None;
            node.down = if failure.is_some() {
                DownState::Failed
            } else {
                DownState::Stopped
            };
            self.outcome = Some(failure.map_or(Ok(()), |give_up| {
                Err(TreeFailure::IntensityExceeded(give_up))
            }));
        } else {
            let reason = failure.map_or(ExitReason::Shutdown, ExitReason::IntensityExceeded);
            self.handle_down(id, reason, None);
        }
    }

    /// Node `id` (a reaped or unspawnable worker, or a stopped nested supervisor) is down:
    /// decide, as its supervisor, what happens next.
    pub(super) fn handle_down(&mut self, id: NodeId, reason: ExitReason, pid: Option<u32>) {
        let now = Instant::now();
        let node = &mut self.tree.nodes[id];
        let uptime = node.started_at.take().map_or(Duration::ZERO, |started| {
            now.saturating_duration_since(started)
        });
        node.last_exit = Some(reason.clone());
        let expected = std::mem::take(&mut node.must_stop);
        let name = node.name.clone();
        let parent = node.parent;
        let restart_type = match &node.kind {
            Kind::Worker(worker) => worker.spec.restart,
            Kind::Supervisor(_) => RestartType::Permanent,
        };
        if let Kind::Worker(_) = node.kind {
            if expected {
                tracing::info!(child = %name, pid, "exited: {reason}");
            } else {
                tracing::warn!(child = %name, pid, "exited: {reason}");
            }
            self.call_hook(|hooks| hooks.after_exit(&name, &reason));
            self.emit(SupervisorEvent::Exited {
                name: name.clone(),
                pid,
                reason: reason.clone(),
            });
        }

        if let (Startup::InProgress, ExitReason::SpawnFailed(error)) = (&self.startup, &reason) {
            let error = error.clone();
            self.abort_start(id, name, error);
            return;
        }

        let node = &mut self.tree.nodes[id];
        if expected {
            if node.start_at.is_none() {
                node.down = DownState::Stopped;
            }
            return;
        }
        let restart = match restart_type {
            RestartType::Permanent => true,
            RestartType::Transient => reason.is_abnormal(),
            RestartType::Temporary => false,
        };
        if !restart {
            node.down = DownState::Exited;
            return;
        }
        if let Some(parent) = parent {
            self.restart_after_failure(id, parent, name, uptime, now);
        }
    }

    /// As in OTP, a tree whose child cannot be spawned does not start at all: everything
    /// started so far is stopped again.
    fn abort_start(&mut self, id: NodeId, name: String, error: String) {
        self.startup = Startup::Failed(StartError::Spawn {
            child: name,
            reason: error,
        });
        self.tree.nodes[id].down = DownState::Failed;
        for node in &mut self.tree.nodes {
            node.start_at = None;
        }
        self.stop_supervisor(ROOT, None);
    }

    /// Counts the failure of child `id` against `parent`'s intensity, then schedules its
    /// restart after its backoff delay and the strategy's stop and restart of its siblings,
    /// or makes `parent` give up.
    fn restart_after_failure(
        &mut self,
        id: NodeId,
        parent: NodeId,
        name: String,
        uptime: Duration,
        now: Instant,
    ) {
        let Some(supervisor) = self.tree.supervisor_mut(parent) else {
            return;
        };
        if !matches!(supervisor.phase, Phase::Running) {
            self.tree.nodes[id].down = DownState::Stopped;
            return;
        }
        if let Err(exceeded) = supervisor.restarts.record(now) {
            let limit = supervisor.restarts.limit();
            let give_up = GiveUp {
                supervisor: self.tree.nodes[parent].name.clone(),
                child: name,
                restarts: exceeded.restarts,
                elapsed: exceeded.elapsed,
                max_restarts: limit.max_restarts,
                within: limit.within,
            };
            self.tree.nodes[id].down = DownState::Failed;
            tracing::error!("{give_up}");
            self.emit(SupervisorEvent::GaveUp(give_up.clone()));
            self.stop_supervisor(parent, Some(give_up));
            return;
        }
        let strategy = supervisor.strategy;
        let siblings = supervisor.children.clone();
        let node = &mut self.tree.nodes[id];
        let delay = match &mut node.kind {
            Kind::Worker(worker) => worker.backoff.on_failure(&worker.spec.backoff, uptime),
            Kind::Supervisor(_) => Duration::ZERO,
        };
        node.start_at = Some(now + delay);
        tracing::info!(child = %name, delay_ms = delay.as_millis(), "restarting");

        let position = siblings
            .iter()
            .position(|&sibling| sibling == id)
            .unwrap_or(0);
        let affected: &[NodeId] = match strategy {
            Strategy::OneForOne => &[],
            Strategy::OneForAll => &siblings,
            Strategy::RestForOne => &siblings[position..],
        };
        for &sibling in affected {
            if sibling == id || !self.tree.is_up(sibling) || self.tree.nodes[sibling].must_stop {
                continue;
            }
            let temporary = match &self.tree.nodes[sibling].kind {
                Kind::Worker(worker) => worker.spec.restart == RestartType::Temporary,
                Kind::Supervisor(_) => false,
            };
            let node = &mut self.tree.nodes[sibling];
            node.must_stop = true;
            node.start_at = (!temporary).then_some(now);
        }
    }
}
