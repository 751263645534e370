//! The time base of a recording: the host's fleet clock once it is synced, else the wall clock.

use std::cell::Cell;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use flotilla_clock::FleetClock;

/// Which clock a time was read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeBase {
    /// The host's fleet clock model (synced).
    Fleet,
    /// The wall clock (`CLOCK_REALTIME`): the host has no synced fleet clock.
    Unix,
}

impl TimeBase {
    /// The name written into a recording's metadata.
    pub fn name(self) -> &'static str {
        match self {
            TimeBase::Fleet => "fleet",
            TimeBase::Unix => "unix",
        }
    }
}

/// How long the recorder goes on the wall clock after the host's fleet clock had no model: it
/// asks for the time once per message, and looking for the model each time costs a system call.
const RETRY: Duration = Duration::from_millis(250);

/// Reads log times for a recorder on one host.
pub struct LogClock {
    fleet: Option<FleetClock>,
    /// No fleet time until then.
    retry_at: Cell<Option<Instant>>,
}

impl LogClock {
    /// A clock for the host of iceoryx2 prefix `prefix`.
    pub fn open(prefix: &str) -> Self {
        Self {
            fleet: FleetClock::open(prefix).ok(),
            retry_at: Cell::new(None),
        }
    }

    /// Now, in ns since the Unix epoch on the base it was read from.
    pub fn now(&self) -> (u64, TimeBase) {
        let waiting = self.retry_at.get().is_some_and(|at| Instant::now() < at);
        if let (Some(clock), false) = (&self.fleet, waiting) {
            match clock.now().map(|time| u64::try_from(time.ns)) {
                Ok(Ok(ns)) => return (ns, TimeBase::Fleet),
                _ => self.retry_at.set(Some(Instant::now() + RETRY)),
            }
        }
        (unix_ns(), TimeBase::Unix)
    }

    /// The host's clock model as JSON text, for a recording's metadata.
    pub fn describe(&self) -> String {
        match self.fleet.as_ref().map(|clock| clock.status()) {
            Some(Ok(status)) => serde_json::to_string(&status)
                .unwrap_or_else(|e| format!("unprintable clock status: {e}")),
            Some(Err(e)) => format!("not synced: {e}"),
            None => "no clock model".to_owned(),
        }
    }
}

/// Wall-clock ns since the Unix epoch (0 before it).
pub fn unix_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}
