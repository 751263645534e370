//! The actor side of liveness: one byte down the pipe the supervisor handed over.

use std::os::fd::RawFd;

/// Beats on the supervisor's heartbeat pipe. Without a supervisor (an actor run by hand) it does
/// nothing.
#[derive(Debug)]
pub struct Heartbeat {
    fd: Option<RawFd>,
}

impl Heartbeat {
    /// Beats on `fd`, made non-blocking so a supervisor that stops reading never blocks the actor;
    /// `None`, or an fd that is not open, gives a heartbeat that does nothing.
    pub fn new(fd: Option<RawFd>) -> Self {
        if let Some(fd) = fd {
            // SAFETY: fcntl on an fd number only reads and sets its flags; a bad fd gives EBADF.
            let flags = unsafe { libc::fcntl(fd, libc::F_GETFL) };
            if flags < 0 {
                tracing::warn!(fd, "heartbeat fd is not open; no heartbeats will be sent");
                return Self { fd: None };
            }
            // A supervisor that stops reading must not block the actor's loop.
            // SAFETY: as above.
            unsafe { libc::fcntl(fd, libc::F_SETFL, flags | libc::O_NONBLOCK) };
        }
        Self { fd }
    }

    /// Writes one beat to the pipe; a full pipe or a gone supervisor is ignored.
    pub fn beat(&self) {
        if let Some(fd) = self.fd {
            let byte = [1u8];
            // SAFETY: writes one byte from a live buffer to an fd we own; errors (EAGAIN when the
            // pipe is full, EPIPE when the supervisor is gone) are harmless for a heartbeat.
            unsafe { libc::write(fd, byte.as_ptr().cast(), 1) };
        }
    }
}
