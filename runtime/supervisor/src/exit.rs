//! Why a child stopped.

use std::fmt;
use std::time::Duration;

use serde::Serialize;

/// How a child's last run ended.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ExitReason {
    /// The process exited on its own with this code.
    Exited(i32),
    /// The process was killed by this signal, not by the supervisor's shutdown.
    Signaled(i32),
    /// No heartbeat arrived within the deadline; the supervisor killed it with SIGKILL.
    HeartbeatTimeout,
    /// It was asked to stop with SIGTERM and did not exit within its shutdown timeout.
    KilledAfterShutdownTimeout,
    /// It was asked to stop with SIGTERM (or its supervisor was stopped) and did.
    Shutdown,
    /// The program could not be started.
    SpawnFailed(String),
    /// The exit status could not be collected (another part of the process reaped the
    /// child); treated as abnormal.
    Lost(String),
    /// A nested supervisor gave up after too many restarts of one of its children.
    IntensityExceeded(GiveUp),
}

impl ExitReason {
    /// Whether a transient child is restarted after this exit: anything but exit code 0 or a
    /// requested stop.
    pub fn is_abnormal(&self) -> bool {
        !matches!(
            self,
            ExitReason::Exited(0) | ExitReason::Shutdown | ExitReason::KilledAfterShutdownTimeout
        )
    }
}

impl fmt::Display for ExitReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ExitReason::Exited(code) => write!(f, "exit code {code}"),
            ExitReason::Signaled(signal) => write!(f, "killed by {}", SignalName(*signal)),
            ExitReason::HeartbeatTimeout => {
                f.write_str("killed by SIGKILL after a missed heartbeat deadline")
            }
            ExitReason::KilledAfterShutdownTimeout => {
                f.write_str("killed by SIGKILL after ignoring SIGTERM for its shutdown timeout")
            }
            ExitReason::Shutdown => f.write_str("stopped by the supervisor"),
            ExitReason::SpawnFailed(error) => write!(f, "could not be started: {error}"),
            ExitReason::Lost(error) => write!(f, "exit status lost: {error}"),
            ExitReason::IntensityExceeded(give_up) => give_up.fmt(f),
        }
    }
}

/// A supervisor's decision to stop trying: one of its children needed more restarts within
/// the intensity window than allowed.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct GiveUp {
    /// The supervisor that gave up.
    pub supervisor: String,
    /// The child whose failure exceeded the limit.
    pub child: String,
    /// Restarts counted in the window, including the refused one.
    pub restarts: u32,
    /// From the oldest counted restart to the refused one.
    #[serde(rename = "elapsed_s", serialize_with = "crate::serde_secs::serialize")]
    pub elapsed: Duration,
    /// The supervisor's limit on restarts within the window.
    pub max_restarts: u32,
    /// The supervisor's intensity window.
    #[serde(rename = "within_s", serialize_with = "crate::serde_secs::serialize")]
    pub within: Duration,
}

impl fmt::Display for GiveUp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "supervisor `{}` gave up: child `{}` needed {} restarts in {:.2} s, more than the {} allowed in {:.2} s",
            self.supervisor,
            self.child,
            self.restarts,
            self.elapsed.as_secs_f64(),
            self.max_restarts,
            self.within.as_secs_f64()
        )
    }
}

/// Prints `SIGKILL` for 9, `signal 42` for numbers without a well-known name.
struct SignalName(i32);

impl fmt::Display for SignalName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = match self.0 {
            libc::SIGHUP => "SIGHUP",
            libc::SIGINT => "SIGINT",
            libc::SIGQUIT => "SIGQUIT",
            libc::SIGILL => "SIGILL",
            libc::SIGTRAP => "SIGTRAP",
            libc::SIGABRT => "SIGABRT",
            libc::SIGBUS => "SIGBUS",
            libc::SIGFPE => "SIGFPE",
            libc::SIGKILL => "SIGKILL",
            libc::SIGUSR1 => "SIGUSR1",
            libc::SIGSEGV => "SIGSEGV",
            libc::SIGUSR2 => "SIGUSR2",
            libc::SIGPIPE => "SIGPIPE",
            libc::SIGALRM => "SIGALRM",
            libc::SIGTERM => "SIGTERM",
            libc::SIGXCPU => "SIGXCPU",
            libc::SIGSYS => "SIGSYS",
            other => return write!(f, "signal {other}"),
        };
        f.write_str(name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reasons_read_as_plain_sentences() {
        assert_eq!(ExitReason::Exited(3).to_string(), "exit code 3");
        assert_eq!(
            ExitReason::Signaled(libc::SIGKILL).to_string(),
            "killed by SIGKILL"
        );
        assert_eq!(ExitReason::Signaled(42).to_string(), "killed by signal 42");
    }

    #[test]
    fn only_clean_exits_and_requested_stops_are_normal() {
        assert!(!ExitReason::Exited(0).is_abnormal());
        assert!(!ExitReason::Shutdown.is_abnormal());
        assert!(ExitReason::Exited(1).is_abnormal());
        assert!(ExitReason::Signaled(libc::SIGTERM).is_abnormal());
        assert!(ExitReason::HeartbeatTimeout.is_abnormal());
        assert!(ExitReason::SpawnFailed("no such file".into()).is_abnormal());
    }
}
