//! Starting a tree and controlling it from any thread.

use std::fmt;
use std::path::PathBuf;
use std::sync::mpsc::{self, Receiver, Sender};
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

use crate::engine::{Command, Engine, Finished};
use crate::error::{ControlError, StartError, TreeFailure};
use crate::event::SupervisorEvent;
use crate::hooks::{ChildHooks, NoHooks};
use crate::spec::SupervisorSpec;
use crate::status::TreeStatus;
use crate::sys::Waker;
use crate::tree::Tree;

/// Where output goes and what to call around each child.
#[derive(Clone)]
pub struct SupervisorOptions {
    /// Each worker's output is appended to `<log_dir>/<name>.log`; created if missing.
    pub log_dir: PathBuf,
    /// Lines of output kept in memory per worker for [`SupervisorHandle::log_tail`].
    pub ring_lines: usize,
    /// What to call around each worker's start and exit.
    pub hooks: Arc<dyn ChildHooks>,
}

impl SupervisorOptions {
    /// 1000 lines per worker in memory, no hooks.
    pub fn new(log_dir: impl Into<PathBuf>) -> Self {
        SupervisorOptions {
            log_dir: log_dir.into(),
            ring_lines: 1000,
            hooks: Arc::new(NoHooks),
        }
    }

    /// Keeps `lines` lines of output in memory per worker.
    pub fn ring_lines(mut self, lines: usize) -> Self {
        self.ring_lines = lines;
        self
    }

    /// Calls `hooks` around each worker's start and exit.
    pub fn hooks(mut self, hooks: Arc<dyn ChildHooks>) -> Self {
        self.hooks = hooks;
        self
    }
}

impl fmt::Debug for SupervisorOptions {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SupervisorOptions")
            .field("log_dir", &self.log_dir)
            .field("ring_lines", &self.ring_lines)
            .finish_non_exhaustive()
    }
}

/// Starts supervision trees.
pub struct Supervisor;

impl Supervisor {
    /// Validates `spec`, starts every child in start order on a new supervisor thread and
    /// returns once all of them were spawned.
    ///
    /// If a child cannot be spawned, the children already started are stopped again and the
    /// spawn error is returned, as an OTP supervisor fails to start when a child does.
    /// Children that spawn but exit at once are handled as failures by the running tree.
    pub fn start(
        spec: SupervisorSpec,
        options: SupervisorOptions,
    ) -> Result<SupervisorHandle, StartError> {
        let thread_name = format!("supervisor {}", spec.name);
        let tree = Tree::build(spec, &options.log_dir, options.ring_lines)?;
        let waker = Arc::new(Waker::new().map_err(StartError::Resources)?);
        let (commands, command_receiver) = mpsc::channel();
        let (ready, ready_receiver) = mpsc::channel();
        let shared = Arc::new(Shared::default());
        let engine = Engine::new(tree, command_receiver, Arc::clone(&waker), options.hooks);
        let thread_shared = Arc::clone(&shared);
        let thread = thread::Builder::new()
            .name(thread_name)
            .spawn(move || {
                let finished =
                    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| engine.run(ready)));
                thread_shared.finish(finished.unwrap_or_else(|_| Finished {
                    status: TreeStatus { nodes: Vec::new() },
                    outcome: Err(TreeFailure::SupervisorDied),
                }));
            })
            .map_err(StartError::Resources)?;
        let started = ready_receiver.recv();
        let handle = SupervisorHandle {
            inner: Arc::new(Inner {
                commands,
                waker,
                shared,
                thread: Some(thread),
            }),
        };
        match started {
            Ok(Ok(())) => Ok(handle),
            Ok(Err(error)) => Err(error),
            Err(_) => Err(StartError::ThreadDied),
        }
    }
}

/// Controls a running tree. Cheap to clone; every clone talks to the same supervisor thread.
///
/// Dropping the last clone shuts the tree down and blocks until every child is reaped, like
/// [`shutdown`](Self::shutdown).
#[derive(Clone)]
pub struct SupervisorHandle {
    inner: Arc<Inner>,
}

impl fmt::Debug for SupervisorHandle {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SupervisorHandle").finish_non_exhaustive()
    }
}

struct Inner {
    commands: Sender<Command>,
    waker: Arc<Waker>,
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

impl Drop for Inner {
    fn drop(&mut self) {
        let _ = self.commands.send(Command::Shutdown);
        self.waker.wake();
        if let Some(thread) = self.thread.take() {
            // A hook holding the last handle must not make the thread wait for itself.
            if thread.thread().id() != thread::current().id() {
                let _ = thread.join();
            }
        }
    }
}

impl SupervisorHandle {
    /// Every node's state; the final state once the tree is down.
    pub fn status(&self) -> TreeStatus {
        self.request(Command::Status)
            .unwrap_or_else(|| self.inner.shared.wait().status.clone())
    }

    /// Sends SIGKILL to worker `name` (fault injection); the tree reacts as to any crash.
    /// Returns the killed pid.
    pub fn kill(&self, name: &str) -> Result<u32, ControlError> {
        self.request(|reply| Command::Kill(name.to_owned(), reply))
            .unwrap_or(Err(ControlError::TreeDown))
    }

    /// Stops node `name` gracefully (SIGTERM, then SIGKILL after its timeout; a supervisor
    /// stops its children) and starts it again at once. Starts it if it was down, skipping
    /// any backoff delay. Counts in its `restarts` but not toward its supervisor's intensity.
    /// Returns once the restart is scheduled.
    pub fn restart(&self, name: &str) -> Result<(), ControlError> {
        self.request(|reply| Command::Restart(name.to_owned(), reply))
            .unwrap_or(Err(ControlError::TreeDown))
    }

    /// Stops node `name` gracefully and leaves it stopped until [`restart`](Self::restart).
    /// Returns once the stop is scheduled.
    pub fn stop_child(&self, name: &str) -> Result<(), ControlError> {
        self.request(|reply| Command::Stop(name.to_owned(), reply))
            .unwrap_or(Err(ControlError::TreeDown))
    }

    /// The last `lines` lines worker `name` wrote to stdout or stderr, oldest first.
    pub fn log_tail(&self, name: &str, lines: usize) -> Result<Vec<String>, ControlError> {
        self.request(|reply| Command::LogTail(name.to_owned(), lines, reply))
            .unwrap_or(Err(ControlError::TreeDown))
    }

    /// The last `backlog` lines of worker `name`, then every new line as it is written (across
    /// restarts), with no line lost or repeated in between. Ends when the tree is down.
    pub fn follow_logs(
        &self,
        name: &str,
        backlog: usize,
    ) -> Result<Receiver<String>, ControlError> {
        self.request(|reply| Command::FollowLogs(name.to_owned(), backlog, reply))
            .unwrap_or(Err(ControlError::TreeDown))
    }

    /// Events from now on; the receiver ends when the tree is down.
    pub fn events(&self) -> Receiver<SupervisorEvent> {
        let (subscriber, events) = mpsc::channel();
        if self
            .inner
            .commands
            .send(Command::Subscribe(subscriber))
            .is_ok()
        {
            self.inner.waker.wake();
        }
        events
    }

    /// Stops the whole tree, children in reverse start order (each with SIGTERM, then SIGKILL
    /// after its timeout), and blocks until every process it started is reaped. Cancels
    /// pending restarts. Does nothing more if the tree is already down.
    pub fn shutdown(&self) {
        if self.inner.commands.send(Command::Shutdown).is_ok() {
            self.inner.waker.wake();
        }
        self.inner.shared.wait();
    }

    /// Blocks until the tree is down: `Ok` after [`shutdown`](Self::shutdown), the failure
    /// when the root supervisor gave up.
    pub fn wait(&self) -> Result<(), TreeFailure> {
        self.inner.shared.wait().outcome.clone()
    }

    /// [`wait`](Self::wait) for at most `timeout`; `None` if the tree is still up.
    pub fn wait_timeout(&self, timeout: Duration) -> Option<Result<(), TreeFailure>> {
        self.inner
            .shared
            .wait_until(Instant::now() + timeout)
            .map(|finished| finished.outcome.clone())
    }

    /// Sends a command and waits for its answer; `None` once the supervisor thread is gone.
    fn request<T>(&self, command: impl FnOnce(Sender<T>) -> Command) -> Option<T> {
        let (reply, answer) = mpsc::channel();
        self.inner.commands.send(command(reply)).ok()?;
        self.inner.waker.wake();
        answer.recv().ok()
    }
}

/// The end state, published by the supervisor thread when it stops.
#[derive(Default)]
struct Shared {
    finished: Mutex<Option<Arc<Finished>>>,
    done: Condvar,
}

impl Shared {
    fn finish(&self, finished: Finished) {
        *self.finished.lock().unwrap_or_else(PoisonError::into_inner) = Some(Arc::new(finished));
        self.done.notify_all();
    }

    fn wait(&self) -> Arc<Finished> {
        let mut finished = self.finished.lock().unwrap_or_else(PoisonError::into_inner);
        loop {
            if let Some(finished) = &*finished {
                return Arc::clone(finished);
            }
            finished = self
                .done
                .wait(finished)
                .unwrap_or_else(PoisonError::into_inner);
        }
    }

    fn wait_until(&self, deadline: Instant) -> Option<Arc<Finished>> {
        let mut finished = self.finished.lock().unwrap_or_else(PoisonError::into_inner);
        loop {
            if let Some(finished) = &*finished {
                return Some(Arc::clone(finished));
            }
            let left = deadline.checked_duration_since(Instant::now())?;
            finished = self
                .done
                .wait_timeout(finished, left)
                .unwrap_or_else(PoisonError::into_inner)
                .0;
        }
    }
}
