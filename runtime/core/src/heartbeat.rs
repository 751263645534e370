//! The actor side of liveness: one byte down the pipe the supervisor handed over.

use std::os::fd::{BorrowedFd, RawFd};

use rustix::fs::OFlags;

/// Beats on the supervisor's heartbeat pipe. Without a supervisor (an actor run by hand) it does
/// nothing.
#[derive(Debug)]
pub struct Heartbeat {
    fd: Option<BorrowedFd<'static>>,
}

impl Heartbeat {
    /// Beats on `fd`, made non-blocking so a supervisor that stops reading never blocks the actor;
    /// `None`, or an fd that is not open, gives a heartbeat that does nothing.
    pub fn new(fd: Option<RawFd>) -> Self {
        let Some(raw) = fd else {
            return Self { fd: None };
        };
        let not_open = || {
            tracing::warn!(
                fd = raw,
                "heartbeat fd is not open; no heartbeats will be sent"
            );
            Self { fd: None }
        };
        if raw < 0 {
            return not_open();
        }
        // The number comes from the environment, so no safe API can vouch for it.
        // SAFETY: `raw` is not -1. The supervisor hands the write end over open for the life of
        // the process, and nothing in the actor owns or closes it, so a 'static borrow holds. A
        // number that is not open is used only for the F_GETFL below, which fails with EBADF.
        let borrowed = unsafe { BorrowedFd::borrow_raw(raw) };
        let Ok(flags) = rustix::fs::fcntl_getfl(borrowed) else {
            return not_open();
        };
        // A supervisor that stops reading must not block the actor's loop.
        let _ = rustix::fs::fcntl_setfl(borrowed, flags | OFlags::NONBLOCK);
        Self { fd: Some(borrowed) }
    }

    /// Writes one beat to the pipe; a full pipe or a gone supervisor is ignored.
    pub fn beat(&self) {
        if let Some(fd) = self.fd {
            // Errors (EAGAIN when the pipe is full, EPIPE when the supervisor is gone) are
            // harmless for a heartbeat.
            let _ = rustix::io::write(fd, &[1u8]);
        }
    }
}
