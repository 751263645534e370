//! Operator commands from the handles: status, kill, restart, stop, logs, subscriptions.

use std::sync::mpsc::TryRecvError;
use std::time::Instant;

use super::{Command, Engine};
use crate::error::ControlError;
use crate::tree::{DownState, Phase, Worker, ROOT};

impl Engine {
    pub(super) fn handle_commands(&mut self) {
        // Reset before draining: a command sent after the drain wakes the next poll.
        self.waker.reset();
        loop {
            match self.commands.try_recv() {
                Ok(command) => self.handle(command),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    self.stop_supervisor(ROOT, None);
                    break;
                }
            }
        }
    }

    fn handle(&mut self, command: Command) {
        match command {
            Command::Status(reply) => {
                let _ = reply.send(self.tree.status(Instant::now()));
            }
            Command::Kill(name, reply) => {
                let _ = reply.send(self.kill(&name));
            }
            Command::Restart(name, reply) => {
                let _ = reply.send(self.stop_by_operator(&name, true));
            }
            Command::Stop(name, reply) => {
                let _ = reply.send(self.stop_by_operator(&name, false));
            }
            Command::LogTail(name, lines, reply) => {
                let _ = reply.send(
                    self.worker_by_name(&name)
                        .map(|worker| worker.log.tail(lines)),
                );
            }
            Command::FollowLogs(name, backlog, reply) => {
                let _ = reply.send(
                    self.worker_by_name(&name)
                        .map(|worker| worker.log.follow(backlog)),
                );
            }
            Command::Subscribe(subscriber) => self.subscribers.push(subscriber),
            Command::Shutdown => self.stop_supervisor(ROOT, None),
        }
    }

    fn kill(&mut self, name: &str) -> Result<u32, ControlError> {
        let worker = self.worker_by_name(name)?;
        let run = worker
            .run
            .as_ref()
            .ok_or_else(|| ControlError::NotRunning(name.to_owned()))?;
        let pid = run.process.pid();
        run.process
            .signal(rustix::process::Signal::KILL)
            .map_err(|error| ControlError::Signal {
                name: name.to_owned(),
                reason: error.to_string(),
            })?;
        tracing::warn!(child = %name, pid, "killed by an operator");
        Ok(pid)
    }

    /// An operator's stop of node `name`, followed by a start when `start_again`; neither
    /// counts toward the supervisor's intensity.
    fn stop_by_operator(&mut self, name: &str, start_again: bool) -> Result<(), ControlError> {
        let id = self
            .tree
            .find(name)
            .ok_or_else(|| ControlError::UnknownNode(name.to_owned()))?;
        let parent = self.tree.nodes[id]
            .parent
            .ok_or_else(|| ControlError::Root(name.to_owned()))?;
        if !self
            .tree
            .supervisor(parent)
            .is_some_and(|supervisor| matches!(supervisor.phase, Phase::Running))
        {
            return Err(ControlError::SupervisorStopping(name.to_owned()));
        }
        let up = self.tree.is_up(id);
        let node = &mut self.tree.nodes[id];
        node.start_at = start_again.then(Instant::now);
        if up {
            node.must_stop = true;
        } else if !start_again {
            node.down = DownState::Stopped;
        }
        let action = if start_again { "restart" } else { "stop" };
        tracing::info!(node = %name, "{action} by an operator");
        Ok(())
    }

    fn worker_by_name(&mut self, name: &str) -> Result<&mut Worker, ControlError> {
        let id = self
            .tree
            .find(name)
            .ok_or_else(|| ControlError::UnknownNode(name.to_owned()))?;
        self.worker_mut(id)
            .ok_or_else(|| ControlError::NotAWorker(name.to_owned()))
    }
}
