//! The supervisor thread: one `poll(2)` loop over every child's pidfd and pipes plus a
//! command wake-up. After each wake-up every supervisor, nested ones included, is settled
//! ([`supervision`]) until nothing is left to do.

mod control;
mod supervision;

use std::io::{self, Read};
use std::os::fd::AsFd;
use std::os::unix::process::ExitStatusExt;
use std::panic::{self, AssertUnwindSafe};
use std::sync::mpsc::{Receiver, Sender};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::error::{ControlError, StartError, TreeFailure};
use crate::event::SupervisorEvent;
use crate::exit::ExitReason;
use crate::hooks::ChildHooks;
use crate::status::TreeStatus;
use crate::sys::{self, Waker};
use crate::tree::{Kind, NodeId, OutputStream, Phase, Tree, Worker, ROOT};

/// Requests from handles, each with the channel its answer goes back on.
pub(crate) enum Command {
    Status(Sender<TreeStatus>),
    Kill(String, Sender<Result<u32, ControlError>>),
    Restart(String, Sender<Result<(), ControlError>>),
    Stop(String, Sender<Result<(), ControlError>>),
    LogTail(String, usize, Sender<Result<Vec<String>, ControlError>>),
    FollowLogs(
        String,
        usize,
        Sender<Result<Receiver<String>, ControlError>>,
    ),
    Subscribe(Sender<SupervisorEvent>),
    Shutdown,
}

/// What the thread leaves behind when the whole tree is down.
pub(crate) struct Finished {
    pub(crate) status: TreeStatus,
    pub(crate) outcome: Result<(), TreeFailure>,
}

enum Startup {
    InProgress,
    Failed(StartError),
    Done,
}

#[derive(Clone, Copy)]
enum Source {
    Commands,
    Stdout(NodeId),
    Stderr(NodeId),
    Heartbeat(NodeId),
    Exit(NodeId),
}

/// Reads per wake-up and stream, so one chatty child cannot starve the others.
const READS_PER_WAKE: usize = 16;
/// Reads after a child exited: everything it wrote before dying.
const READS_AT_EXIT: usize = 1024;

pub(crate) struct Engine {
    tree: Tree,
    commands: Receiver<Command>,
    waker: Arc<Waker>,
    hooks: Arc<dyn ChildHooks>,
    subscribers: Vec<Sender<SupervisorEvent>>,
    outcome: Option<Result<(), TreeFailure>>,
    startup: Startup,
}

impl Engine {
    pub(crate) fn new(
        tree: Tree,
        commands: Receiver<Command>,
        waker: Arc<Waker>,
        hooks: Arc<dyn ChildHooks>,
    ) -> Self {
        Engine {
            tree,
            commands,
            waker,
            hooks,
            subscribers: Vec::new(),
            outcome: None,
            startup: Startup::InProgress,
        }
    }

    /// Starts the tree and answers on `ready`: `Ok` once every child was spawned, or the first
    /// spawn error after everything started so far was stopped again. Then supervises until
    /// the tree is down.
    pub(crate) fn run(mut self, ready: Sender<Result<(), StartError>>) -> Finished {
        self.start(ROOT);
        self.settle();
        // After a failed start, the answer waits until everything started is reaped again.
        let ready = match self.startup {
            Startup::InProgress => {
                self.startup = Startup::Done;
                let _ = ready.send(Ok(()));
                None
            }
            _ => Some(ready),
        };
        while !self.tree_down() {
            if let Err(error) = self.wait_and_dispatch() {
                // poll fails only for lack of memory or descriptors; all one can do is retry.
                tracing::error!(%error, "supervisor cannot poll its children");
                std::thread::sleep(Duration::from_millis(100));
            }
            self.settle();
        }
        if let (Some(ready), Startup::Failed(error)) =
            (ready, std::mem::replace(&mut self.startup, Startup::Done))
        {
            let _ = ready.send(Err(error));
        }
        Finished {
            status: self.tree.status(Instant::now()),
            outcome: self.outcome.take().unwrap_or(Ok(())),
        }
    }

    fn tree_down(&self) -> bool {
        !self.tree.is_up(ROOT)
    }

    fn wait_and_dispatch(&mut self) -> io::Result<()> {
        let now = Instant::now();
        let timeout = self
            .next_deadline(now)
            .map(|deadline| deadline.saturating_duration_since(now));
        let mut fds = vec![sys::pollfd(self.waker.as_fd())];
        let mut sources = vec![Source::Commands];
        for (id, node) in self.tree.nodes.iter().enumerate() {
            let Kind::Worker(worker) = &node.kind else {
                continue;
            };
            let Some(run) = &worker.run else { continue };
            // The exit comes last, so output written before it is read first.
            let watched = [
                run.stdout
                    .as_ref()
                    .map(|out| (out.file.as_fd(), Source::Stdout(id))),
                run.stderr
                    .as_ref()
                    .map(|err| (err.file.as_fd(), Source::Stderr(id))),
                run.heartbeat
                    .as_ref()
                    .map(|beat| (beat.as_fd(), Source::Heartbeat(id))),
                Some((run.process.exit_fd(), Source::Exit(id))),
            ];
            for (fd, source) in watched.into_iter().flatten() {
                fds.push(sys::pollfd(fd));
                sources.push(source);
            }
        }
        sys::poll(&mut fds, timeout)?;
        let ready: Vec<Source> = fds
            .iter()
            .zip(sources)
            .filter(|(fd, _)| !fd.revents().is_empty())
            .map(|(_, source)| source)
            .collect();
        for source in ready {
            match source {
                Source::Commands => self.handle_commands(),
                Source::Stdout(id) => self.read_output(id, false),
                Source::Stderr(id) => self.read_output(id, true),
                Source::Heartbeat(id) => self.read_heartbeat(id),
                Source::Exit(id) => self.reap(id),
            }
        }
        self.fire_timers(Instant::now());
        Ok(())
    }

    /// The nearest kill deadline, heartbeat deadline or delayed start.
    fn next_deadline(&self, now: Instant) -> Option<Instant> {
        self.tree
            .nodes
            .iter()
            .filter_map(|node| match &node.kind {
                Kind::Worker(worker) => match &worker.run {
                    Some(run) if run.kill_reason.is_some() => None,
                    Some(run) => match &run.stop {
                        Some(stop) => Some(stop.kill_at),
                        None => run.beat_deadline,
                    },
                    None => node.start_at.filter(|&at| at > now),
                },
                Kind::Supervisor(supervisor) => match supervisor.phase {
                    Phase::Down => node.start_at.filter(|&at| at > now),
                    _ => None,
                },
            })
            .min()
    }

    fn fire_timers(&mut self, now: Instant) {
        for node in &mut self.tree.nodes {
            let Kind::Worker(worker) = &mut node.kind else {
                continue;
            };
            let Some(run) = &mut worker.run else { continue };
            if run.kill_reason.is_some() {
                continue;
            }
            let reason = match &run.stop {
                Some(stop) if stop.kill_at <= now => ExitReason::KilledAfterShutdownTimeout,
                None if run.beat_deadline.is_some_and(|deadline| deadline <= now) => {
                    ExitReason::HeartbeatTimeout
                }
                _ => continue,
            };
            tracing::warn!(child = %node.name, pid = run.process.pid(), "{reason}");
            if let Err(error) = run.process.signal(rustix::process::Signal::KILL) {
                tracing::warn!(child = %node.name, %error, "cannot send SIGKILL");
            }
            run.kill_reason = Some(reason);
        }
    }

    // ---- child I/O and exits --------------------------------------------------------------

    fn read_output(&mut self, id: NodeId, stderr: bool) {
        let Some(worker) = self.worker_mut(id) else {
            return;
        };
        let Worker { log, run, .. } = worker;
        let Some(run) = run else { return };
        let stream = if stderr {
            &mut run.stderr
        } else {
            &mut run.stdout
        };
        let Some(output) = stream else { return };
        let mut lines = Vec::new();
        if !drain(output, &mut lines, READS_PER_WAKE) {
            *stream = None;
        }
        log.write(lines);
    }

    fn read_heartbeat(&mut self, id: NodeId) {
        let Some(worker) = self.worker_mut(id) else {
            return;
        };
        let deadline = worker.spec.heartbeat;
        let Some(run) = &mut worker.run else { return };
        let Some(pipe) = &mut run.heartbeat else {
            return;
        };
        let mut buffer = [0u8; 64];
        let mut beat = false;
        let mut open = true;
        for _ in 0..READS_PER_WAKE {
            match pipe.read(&mut buffer) {
                Ok(0) => {
                    open = false;
                    break;
                }
                Ok(_) => beat = true,
                Err(error) if error.kind() == io::ErrorKind::WouldBlock => break,
                Err(error) if error.kind() == io::ErrorKind::Interrupted => {}
                Err(_) => {
                    open = false;
                    break;
                }
            }
        }
        if !open {
            // A child that closed its heartbeat pipe beats no more; the deadline will tell.
            run.heartbeat = None;
        }
        if beat {
            run.beaten = true;
            run.beat_deadline = deadline.map(|deadline| Instant::now() + deadline);
        }
    }

    fn reap(&mut self, id: NodeId) {
        let name = self.tree.nodes[id].name.clone();
        let Some(worker) = self.worker_mut(id) else {
            return;
        };
        let Some(run) = &mut worker.run else { return };
        let status = match run.process.try_reap() {
            Ok(Some(status)) => Ok(status),
            Ok(None) => return,
            Err(error) => Err(error),
        };
        let Some(mut run) = worker.run.take() else {
            return;
        };
        let mut lines = Vec::new();
        for output in [run.stdout.as_mut(), run.stderr.as_mut()]
            .into_iter()
            .flatten()
        {
            drain(output, &mut lines, READS_AT_EXIT);
            output.lines.finish(&mut lines);
        }
        worker.log.write(lines);
        let reason = match (run.kill_reason.take(), &run.stop, status) {
            (Some(reason), _, _) => reason,
            (None, Some(_), _) => ExitReason::Shutdown,
            (None, None, Ok(status)) => match (status.code(), status.signal()) {
                (Some(code), _) => ExitReason::Exited(code),
                (None, Some(signal)) => ExitReason::Signaled(signal),
                (None, None) => ExitReason::Lost(format!("unexpected wait status {status}")),
            },
            (None, None, Err(error)) => {
                // Someone else reaped it: a bug in the embedding process.
                tracing::error!(child = %name, %error, "cannot collect the exit status");
                ExitReason::Lost(error.to_string())
            }
        };
        let pid = run.process.pid();
        self.handle_down(id, reason, Some(pid));
    }

    fn worker_mut(&mut self, id: NodeId) -> Option<&mut Worker> {
        match &mut self.tree.nodes[id].kind {
            Kind::Worker(worker) => Some(worker),
            Kind::Supervisor(_) => None,
        }
    }

    fn emit(&mut self, event: SupervisorEvent) {
        self.subscribers
            .retain(|subscriber| subscriber.send(event.clone()).is_ok());
    }

    fn call_hook(&self, call: impl FnOnce(&dyn ChildHooks)) {
        if panic::catch_unwind(AssertUnwindSafe(|| call(&*self.hooks))).is_err() {
            tracing::error!("a supervisor hook panicked; carrying on");
        }
    }
}

/// Reads what is available (at most `reads` chunks) into `lines`; false at end of stream.
fn drain(output: &mut OutputStream, lines: &mut Vec<String>, reads: usize) -> bool {
    let mut buffer = [0u8; 8192];
    for _ in 0..reads {
        match output.file.read(&mut buffer) {
            Ok(0) => {
                output.lines.finish(lines);
                return false;
            }
            Ok(count) => output.lines.feed(&buffer[..count], lines),
            Err(error) if error.kind() == io::ErrorKind::WouldBlock => return true,
            Err(error) if error.kind() == io::ErrorKind::Interrupted => {}
            Err(error) => {
                tracing::warn!(%error, "cannot read child output");
                output.lines.finish(lines);
                return false;
            }
        }
    }
    true
}
