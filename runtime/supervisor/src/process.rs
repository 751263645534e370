//! Spawning a worker's OS process and signalling and reaping it safely.

use std::fs::File;
use std::io;
use std::os::fd::{AsFd, AsRawFd, BorrowedFd, OwnedFd, RawFd};
use std::os::unix::process::CommandExt;
use std::process::{Child, Command, ExitStatus, Stdio};

use rustix::io::Errno;
use rustix::process::Signal;

use crate::spec::WorkerSpec;
use crate::sys;

/// The environment variable naming the inherited descriptor a child writes heartbeats to.
pub const HEARTBEAT_FD_ENV: &str = "FLOTILLA_HEARTBEAT_FD";

/// The descriptor number a child finds its heartbeat pipe at. Fixed and single-digit, so
/// that even `dash` can write to it (`printf x >&$FLOTILLA_HEARTBEAT_FD`).
const HEARTBEAT_FD: RawFd = 3;

/// A live (or exited but unreaped) child. Its pid cannot be reused before [`try_reap`]
/// succeeds, and signals go through its pidfd, so no signal can reach a stranger.
///
/// [`try_reap`]: Process::try_reap
#[derive(Debug)]
pub(crate) struct Process {
    child: Child,
    pidfd: OwnedFd,
}

/// A spawned child with the read ends of its pipes, all non-blocking.
#[derive(Debug)]
pub(crate) struct Spawned {
    pub(crate) process: Process,
    pub(crate) stdout: File,
    pub(crate) stderr: File,
    pub(crate) heartbeat: Option<File>,
}

impl Process {
    pub(crate) fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Readable once the process has exited.
    pub(crate) fn exit_fd(&self) -> BorrowedFd<'_> {
        self.pidfd.as_fd()
    }

    pub(crate) fn signal(&self, signal: Signal) -> io::Result<()> {
        sys::pidfd_send_signal(self.pidfd.as_fd(), signal)
    }

    /// The exit status if the process has exited; reaps it.
    pub(crate) fn try_reap(&mut self) -> io::Result<Option<ExitStatus>> {
        self.child.try_wait()
    }
}

/// Starts `spec`'s program with stdin from `/dev/null`, stdout and stderr piped, a parent-death
/// signal of SIGKILL and, if it has a heartbeat deadline, the write end of a heartbeat pipe.
///
/// Must be called on the thread that will reap the child: the parent-death signal fires when
/// the spawning *thread* exits.
pub(crate) fn spawn(spec: &WorkerSpec) -> io::Result<Spawned> {
    let heartbeat = match spec.heartbeat {
        Some(_) => {
            let (read, write) = sys::pipe()?;
            let write = if write.as_raw_fd() < 3 {
                sys::dup_above_stdio(write.as_fd())?
            } else {
                write
            };
            Some((read, write))
        }
        None => None,
    };
    let mut command = Command::new(&spec.program);
    command
        .args(&spec.args)
        .envs(spec.env.iter().map(|(key, value)| (key, value)))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    match heartbeat {
        Some(_) => command.env(HEARTBEAT_FD_ENV, HEARTBEAT_FD.to_string()),
        None => command.env_remove(HEARTBEAT_FD_ENV),
    };
    // A process group of its own: a terminal's Ctrl-C or a signal to the launcher's group
    // reaches the supervisor only, which stops its children in order instead of seeing them
    // all exit at once (and restarting them).
    command.process_group(0);
    let parent = std::process::id();
    // The hook owns the write end, so the forked child sees it open; `command` is dropped right
    // after the spawn, which closes the parent's copy.
    let (heartbeat, heartbeat_write) = match heartbeat {
        Some((read, write)) => (Some(read), Some(write)),
        None => (None, None),
    };
    // SAFETY: `prepare_child` makes only async-signal-safe calls.
    unsafe {
        command.pre_exec(move || prepare_child(parent, heartbeat_write.as_ref().map(AsFd::as_fd)))
    };

    let spawned = command.spawn();
    // Only the child may hold the write end, so the pipe reports EOF when it is gone.
    drop(command);
    let mut child = spawned?;
    match adopt(&mut child, heartbeat) {
        Ok((pidfd, stdout, stderr, heartbeat)) => Ok(Spawned {
            process: Process { child, pidfd },
            stdout,
            stderr,
            heartbeat,
        }),
        Err(error) => {
            // Without its descriptors the child cannot be supervised; it must not linger.
            let _ = child.kill();
            let _ = child.wait();
            Err(error)
        }
    }
}

type Adopted = (OwnedFd, File, File, Option<File>);

fn adopt(child: &mut Child, heartbeat: Option<OwnedFd>) -> io::Result<Adopted> {
    let pidfd = sys::pidfd_open(child.id())?;
    let stdout = OwnedFd::from(
        child
            .stdout
            .take()
            .ok_or_else(|| io::Error::other("stdout was not piped"))?,
    );
    let stderr = OwnedFd::from(
        child
            .stderr
            .take()
            .ok_or_else(|| io::Error::other("stderr was not piped"))?,
    );
    for fd in [Some(&stdout), Some(&stderr), heartbeat.as_ref()]
        .into_iter()
        .flatten()
    {
        sys::set_nonblocking(fd.as_fd())?;
    }
    Ok((
        pidfd,
        File::from(stdout),
        File::from(stderr),
        heartbeat.map(File::from),
    ))
}

/// Runs in the forked child before `exec`.
fn prepare_child(parent: u32, heartbeat: Option<BorrowedFd<'_>>) -> io::Result<()> {
    rustix::process::set_parent_process_death_signal(Some(Signal::KILL))?;
    // The supervisor may have died between fork and prctl; then no signal will ever come.
    let ppid = rustix::process::getppid().map(|pid| pid.as_raw_nonzero().get());
    if ppid.and_then(|pid| u32::try_from(pid).ok()) != Some(parent) {
        return Err(io::Error::from(Errno::SRCH));
    }
    // Whatever the child inherited at HEARTBEAT_FD is replaced. It cannot be std's
    // exec-error pipe: that pipe is created after the heartbeat pipe, which took the lowest
    // free descriptors.
    match heartbeat {
        Some(fd) if fd.as_raw_fd() == HEARTBEAT_FD => sys::inherit_on_exec(fd),
        Some(fd) => sys::dup2(fd, HEARTBEAT_FD),
        None => Ok(()),
    }
}
