//! A fleet clock deployment on emulated hosts: the server in one namespace, a client with a
//! skewed local clock in another, the link emulator between them, and a reader that compares
//! the client's fleet time with the truth.

use std::net::{SocketAddr, UdpSocket};
use std::process;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

use super::hosts::{EmulatedHosts, CLIENT_FACING_RELAY, SERVER_ADDR};
use super::link_emulator::{LinkProfile, Relay};
use crate::client::{run_client, ClientConfig, ClientStats};
use crate::local_clock::{monotonic_ns, LocalClock};
use crate::server::{run_server, ServerStats};
use crate::shm::{ClockPublisher, FleetClock, NotSynced, ShmError};
use flotilla_netem::NetNsError;

const SERVER_PORT: u16 = 12123;
const RELAY_PORT: u16 = 12124;

static NEXT_RIG: AtomicU32 = AtomicU32::new(0);
/// A read of the fleet clock takes well under a microsecond; one taking longer was preempted.
const TIGHT_READ_NS: i64 = 5_000;
const MAX_READ_RETRIES: usize = 100;

/// Why a clock rig could not be started.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    /// The emulated hosts could not be made.
    #[error(transparent)]
    Hosts(#[from] NetNsError),
    /// The client's clock model could not be opened.
    #[error(transparent)]
    Model(#[from] ShmError),
    /// A clock thread could not be started.
    #[error("starting a clock thread: {0}")]
    Thread(#[from] std::io::Error),
}

/// One reading of the client's fleet clock against the truth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reading {
    /// The fleet time read.
    pub fleet_ns: i64,
    /// Fleet time minus the truth. The truth is the server's monotonic clock, which is this
    /// process's too: every namespace shares the kernel's clock.
    pub error_ns: i64,
    /// The bound the fleet clock gave with the reading (ns).
    pub bound_ns: u64,
    /// Half the time the read took: the truth is known only to within this.
    pub read_uncertainty_ns: i64,
}

impl Reading {
    /// Whether the error lies within the bound, allowing for the read's own uncertainty.
    pub fn inside_bound(&self) -> bool {
        self.error_ns.unsigned_abs() <= self.bound_ns + self.read_uncertainty_ns.unsigned_abs()
    }
}

type Handle<T> = JoinHandle<Result<Result<T, String>, NetNsError>>;

fn join<T>(handle: Option<Handle<T>>) -> Result<T, String> {
    let handle = handle.ok_or("already stopped")?;
    handle
        .join()
        .map_err(|_| "clock thread panicked".to_string())?
        .map_err(|e| e.to_string())?
}

/// A running fleet clock deployment on emulated hosts: server, relay and a client, and a reader of
/// the client's fleet clock.
pub struct ClockRig {
    // Threads first: they stop before the namespaces they run in are deleted.
    stop: Arc<AtomicBool>,
    server: Option<Handle<ServerStats>>,
    client: Option<Handle<ClientStats>>,
    relay: Relay,
    clock: FleetClock,
    prefix: String,
    hosts: EmulatedHosts,
}

impl ClockRig {
    /// Starts server, relay and a client probing at `rate_hz` whose local clock is `local_clock`.
    pub fn start(
        profile: LinkProfile,
        seed: u64,
        rate_hz: f64,
        local_clock: LocalClock,
    ) -> Result<Self, RigError> {
        let hosts = EmulatedHosts::create()?;
        let relay = hosts.relay(RELAY_PORT, SERVER_PORT, profile, seed)?;
        let prefix = format!(
            "rig{}n{}",
            process::id(),
            NEXT_RIG.fetch_add(1, Ordering::Relaxed)
        );
        let clock = FleetClock::open(&prefix)?;
        let stop = Arc::new(AtomicBool::new(false));
        let server_stop = Arc::clone(&stop);
        let server = hosts.server.spawn("clock-server", move || {
            let socket = UdpSocket::bind((SERVER_ADDR, SERVER_PORT)).map_err(|e| e.to_string())?;
            run_server(socket, &server_stop).map_err(|e| e.to_string())
        })?;
        let mut config = ClientConfig::new(
            SocketAddr::from((CLIENT_FACING_RELAY, RELAY_PORT)),
            prefix.clone(),
        );
        config.rate_hz = rate_hz;
        config.local_clock = local_clock;
        let client_stop = Arc::clone(&stop);
        let client = hosts.client.spawn("clock-client", move || {
            run_client(config, &client_stop).map_err(|e| e.to_string())
        })?;
        Ok(Self {
            stop,
            server: Some(server),
            client: Some(client),
            relay,
            clock,
            prefix,
            hosts,
        })
    }

    /// The emulated hosts.
    pub fn hosts(&self) -> &EmulatedHosts {
        &self.hosts
    }

    /// The link emulator between client and server.
    pub fn relay(&self) -> &Relay {
        &self.relay
    }

    /// The client's fleet clock, as an actor on its host reads it.
    pub fn clock(&self) -> &FleetClock {
        &self.clock
    }

    /// Reads the fleet clock between two readings of the truth, retrying a read that was
    /// preempted (the truth would be known only to within half the preemption).
    pub fn read(&self) -> Result<Reading, NotSynced> {
        let mut reading = self.read_once()?;
        for _ in 0..MAX_READ_RETRIES {
            if reading.read_uncertainty_ns <= TIGHT_READ_NS {
                break;
            }
            reading = self.read_once()?;
        }
        Ok(reading)
    }

    fn read_once(&self) -> Result<Reading, NotSynced> {
        let before = monotonic_ns();
        let time = self.clock.now()?;
        let after = monotonic_ns();
        Ok(Reading {
            fleet_ns: time.ns,
            error_ns: time.ns - (before + (after - before) / 2),
            bound_ns: time.bound_ns,
            read_uncertainty_ns: (after - before + 1) / 2,
        })
    }

    /// Stops the client and server and returns their statistics.
    pub fn stop(mut self) -> (Result<ClientStats, String>, Result<ServerStats, String>) {
        self.stop.store(true, Ordering::Relaxed);
        (join(self.client.take()), join(self.server.take()))
    }
}

impl Drop for ClockRig {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        // Errors were the caller's to collect with `stop`; here only the threads must end.
        let _ = join(self.client.take());
        let _ = join(self.server.take());
        if let Err(error) = ClockPublisher::remove(&self.prefix) {
            tracing::warn!(%error, "could not remove the rig's clock model");
        }
    }
}
