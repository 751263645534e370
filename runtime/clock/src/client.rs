//! The clock client: probes the server at a fixed rate, feeds the estimator and publishes the
//! steered model to shared memory for every actor on the host.

use std::io;
use std::net::{Ipv4Addr, Ipv6Addr, SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::estimator::{steer, Estimator, EstimatorConfig, Sample, Verdict};
use crate::local_clock::{monotonic_ns, LocalClock};
use crate::shm::{ClockPublisher, ShmError};
use crate::socket::TimestampedSocket;
use crate::wire::{Message, Probe, Reply, MAX_DATAGRAM};

/// The client looks at its stop flag at least this often.
const STOP_POLL: Duration = Duration::from_millis(50);
/// A reply later than this is given up for lost, however low the probe rate.
const MAX_REPLY_WAIT_NS: i64 = 1_000_000_000;
/// Without a good sample for this long the client logs that it is holding over.
const HOLDOVER_NOTICE_NS: i64 = 2_000_000_000;

/// What the clock client probes, where it publishes, and how it estimates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClientConfig {
    /// The clock server (or whatever relays to it).
    pub server: SocketAddr,
    /// The deployment prefix naming the shared model, `/dev/shm/flotilla_<prefix>_clock`.
    pub prefix: String,
    /// Probes sent per second (Hz).
    #[serde(default = "default_rate_hz")]
    pub rate_hz: f64,
    /// The host's local clock (plain `CLOCK_MONOTONIC`, or a synthetic skew in tests).
    #[serde(default)]
    pub local_clock: LocalClock,
    /// Window, rejection and slew tuning (`window`, `max_slew_ppm`, ...), flattened into this config.
    #[serde(flatten)]
    pub estimator: EstimatorConfig,
}

fn default_rate_hz() -> f64 {
    20.0
}

impl ClientConfig {
    /// Probes `server` at the default rate and publishes under `prefix`, with the monotonic local
    /// clock and the default estimator.
    pub fn new(server: SocketAddr, prefix: impl Into<String>) -> Self {
        Self {
            server,
            prefix: prefix.into(),
            rate_hz: default_rate_hz(),
            local_clock: LocalClock::monotonic(),
            estimator: EstimatorConfig::default(),
        }
    }
}

/// What the client did, counted over its run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ClientStats {
    /// Probes sent.
    pub probes_sent: u64,
    /// Probes the socket would not send.
    pub send_errors: u64,
    /// Probes whose reply never came in time.
    pub lost: u64,
    /// Samples the estimator accepted.
    pub accepted: u64,
    /// Samples rejected for a round trip far above the window's minimum.
    pub delayed: u64,
    /// Samples rejected for a leg below its fitted floor.
    pub asymmetric: u64,
    /// Times persistent asymmetric samples restarted the estimator's window.
    pub restarts: u64,
    /// Samples with impossible timestamps.
    pub invalid: u64,
    /// Replies to an earlier probe, or from another address.
    pub stale: u64,
    /// Datagrams that were not a valid clock message.
    pub malformed: u64,
    /// Times the server's time line changed (it rebooted) and the client started over.
    pub epoch_changes: u64,
}

/// Why the clock client could not run.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// The configuration is not usable, for the reason given.
    #[error("invalid clock client config: {0}")]
    InvalidConfig(String),
    /// The client's UDP socket could not be made or used.
    #[error("clock client socket: {0}")]
    Socket(io::Error),
    /// The clock model could not be published to shared memory.
    #[error(transparent)]
    Publish(#[from] ShmError),
}

/// Probes `config.server` until `stop` is set, publishing the model under `config.prefix`.
pub fn run_client(config: ClientConfig, stop: &AtomicBool) -> Result<ClientStats, ClientError> {
    validate(&config)?;
    let publisher = ClockPublisher::create(&config.prefix, config.local_clock)?;
    let bind: SocketAddr = match config.server {
        SocketAddr::V4(_) => (Ipv4Addr::UNSPECIFIED, 0).into(),
        SocketAddr::V6(_) => (Ipv6Addr::UNSPECIFIED, 0).into(),
    };
    let socket = UdpSocket::bind(bind)
        .and_then(TimestampedSocket::new)
        .map_err(ClientError::Socket)?;
    if !socket.enable_transmit_stamps() {
        tracing::warn!("no kernel transmit timestamps; probe send times are taken before sendto");
    }
    tracing::info!(server = %config.server, model = %publisher.path().display(), inherited = publisher.inherited(), "fleet clock client started");
    let mut client = Client {
        local_clock: config.local_clock,
        server: config.server,
        estimator: Estimator::new(config.estimator.clone()),
        publisher,
        socket,
        stats: ClientStats::default(),
        epoch: None,
        published_once: false,
        last_good_ns: monotonic_ns(),
        holding_over: false,
        transmit_stamp: None,
    };
    let period_ns = (1e9 / config.rate_hz) as i64;
    let mut next_probe = monotonic_ns();
    let mut seq = 0u64;
    while !stop.load(Ordering::Relaxed) {
        let now = monotonic_ns();
        if now < next_probe {
            client.drain_until(
                now + (next_probe - now).min(STOP_POLL.as_nanos() as i64),
                None,
            );
            continue;
        }
        // Skip probes missed while the host was too busy rather than firing them in a burst.
        next_probe = (next_probe + period_ns).max(now);
        seq += 1;
        client.exchange(seq, now + period_ns.min(MAX_REPLY_WAIT_NS), stop);
    }
    tracing::info!(stats = ?client.stats, "fleet clock client stopped");
    Ok(client.stats)
}

fn validate(config: &ClientConfig) -> Result<(), ClientError> {
    let invalid = |reason: &str| Err(ClientError::InvalidConfig(reason.to_string()));
    let estimator = &config.estimator;
    if !(config.rate_hz > 0.0 && config.rate_hz <= 1000.0) {
        return invalid("rate_hz must be in (0, 1000]");
    }
    if estimator.window < estimator.min_samples || estimator.min_samples < 2 {
        return invalid(
            "window must hold at least min_samples samples, and min_samples be at least 2",
        );
    }
    let positive = [
        ("window_span_s", estimator.window_span_s),
        ("max_drift_ppm", estimator.max_drift_ppm),
        ("delay_reject_factor", estimator.delay_reject_factor),
        ("max_slew_ppm", estimator.max_slew_ppm),
        ("slew_time_s", estimator.slew_time_s),
    ];
    if let Some((name, _)) = positive
        .iter()
        .find(|(_, value)| !(value.is_finite() && *value > 0.0))
    {
        return Err(ClientError::InvalidConfig(format!(
            "{name} must be a positive number"
        )));
    }
    let non_negative = [
        ("asymmetry_tolerance_ns", estimator.asymmetry_tolerance_ns),
        ("wander_ns_per_s2", estimator.wander_ns_per_s2),
        ("step_threshold_ns", estimator.step_threshold_ns),
    ];
    if let Some((name, _)) = non_negative
        .iter()
        .find(|(_, value)| !(value.is_finite() && *value >= 0.0))
    {
        return Err(ClientError::InvalidConfig(format!(
            "{name} must be a non-negative number"
        )));
    }
    if !config.local_clock.drift_ppm().is_finite() {
        return invalid("local clock drift must be finite");
    }
    Ok(())
}

struct Client {
    local_clock: LocalClock,
    server: SocketAddr,
    estimator: Estimator,
    publisher: ClockPublisher,
    socket: TimestampedSocket,
    stats: ClientStats,
    epoch: Option<u64>,
    published_once: bool,
    last_good_ns: i64,
    holding_over: bool,
    /// The kernel's transmit time of the outstanding probe, monotonic.
    transmit_stamp: Option<i64>,
}

impl Client {
    /// Sends probe `seq` and waits until `deadline` (monotonic) for its reply.
    fn exchange(&mut self, seq: u64, deadline: i64, stop: &AtomicBool) {
        let mut out = [0u8; MAX_DATAGRAM];
        let Ok(datagram) = Message::Probe(Probe { seq }).encode(&mut out) else {
            return;
        };
        // Stamps of earlier probes must not be taken for this one's.
        let _ = self.socket.transmit_stamp();
        let sent_after = self.local_clock.now_ns();
        if let Err(error) = self.socket.send_to(datagram, self.server) {
            // Unreachable networks are what a partition looks like from here: hold over.
            self.stats.send_errors += 1;
            tracing::trace!(%error, "clock probe not sent");
            self.note_holdover();
            return;
        }
        self.stats.probes_sent += 1;
        self.transmit_stamp = self.socket.transmit_stamp();
        while !stop.load(Ordering::Relaxed) {
            let now = monotonic_ns();
            if now >= deadline {
                break;
            }
            if let Some((reply, t4)) = self.drain_until(
                now + (deadline - now).min(STOP_POLL.as_nanos() as i64),
                Some(seq),
            ) {
                // The kernel's stamp is when the probe entered the device; no stamp, or an
                // implausible one, leaves the time read before the send.
                let t1 = self
                    .transmit_stamp
                    .map(|stamp| self.local_clock.from_monotonic(stamp))
                    .filter(|&stamped| stamped >= sent_after && stamped <= t4)
                    .unwrap_or(sent_after);
                let sample = Sample {
                    t1_ns: t1,
                    t2_ns: reply.receive_ns,
                    t3_ns: reply.transmit_ns,
                    t4_ns: t4,
                };
                self.take(sample, reply.epoch);
                return;
            }
        }
        self.stats.lost += 1;
        self.note_holdover();
    }

    /// Reads datagrams until `deadline`; returns the reply to `wanted` with its local receive time.
    fn drain_until(&mut self, deadline: i64, wanted: Option<u64>) -> Option<(Reply, i64)> {
        let wait = Duration::from_nanos((deadline - monotonic_ns()).max(0) as u64);
        match self.socket.wait_readable(wait) {
            Ok(true) => {
                if let Some(stamp) = self.socket.transmit_stamp() {
                    self.transmit_stamp = Some(stamp);
                }
            }
            Ok(false) => return None,
            Err(error) => {
                tracing::warn!(%error, "waiting for clock replies");
                return None;
            }
        }
        let mut buf = [0u8; 2048];
        loop {
            let received = match self.socket.recv(&mut buf) {
                Ok(received) => received,
                // Nothing more to read, or an error (an ICMP report, a signal): wait again.
                Err(_) => return None,
            };
            match Message::decode(&buf[..received.len]) {
                Ok(Message::Reply(reply))
                    if Some(reply.seq) == wanted && received.from == self.server =>
                {
                    return Some((
                        reply,
                        self.local_clock.from_monotonic(received.monotonic_ns),
                    ));
                }
                Ok(_) => self.stats.stale += 1,
                Err(_) => self.stats.malformed += 1,
            }
        }
    }

    fn take(&mut self, sample: Sample, epoch: u64) {
        let mut step = !self.published_once;
        if self.epoch.is_some_and(|known| known != epoch) {
            tracing::warn!("clock server's time line changed (it rebooted): starting over");
            self.estimator.reset();
            self.stats.epoch_changes += 1;
            step = true;
        }
        self.epoch = Some(epoch);
        match self.estimator.add(sample) {
            Verdict::Accepted => self.stats.accepted += 1,
            Verdict::Restarted => {
                self.stats.restarts += 1;
                tracing::warn!("clock path asymmetry changed: estimator restarted");
            }
            Verdict::Delayed => {
                self.stats.delayed += 1;
                return;
            }
            Verdict::Asymmetric => {
                self.stats.asymmetric += 1;
                return;
            }
            Verdict::Invalid => {
                self.stats.invalid += 1;
                return;
            }
        }
        let Some(estimate) = self.estimator.estimate().copied() else {
            return;
        };
        let inherited = self.publisher.inherited();
        let config = self.estimator.config().clone();
        let model = self.publisher.publish_with(|previous, now| {
            // A restarted client continues the model it inherited unless that is far off.
            let far = (estimate.fleet_at(now).0 - previous.fleet_time(now).ns).unsigned_abs()
                as f64
                > config.step_threshold_ns;
            steer(
                previous,
                &estimate,
                now,
                step && (!inherited || far),
                &config,
            )
        });
        if !self.published_once {
            tracing::info!(
                bound_ns = model.bound_ns,
                drift_ppm = model.drift_ppm(),
                "fleet clock synchronised"
            );
        }
        self.published_once = true;
        self.last_good_ns = monotonic_ns();
        if self.holding_over {
            tracing::info!("fleet clock server reachable again");
            self.holding_over = false;
        }
    }

    fn note_holdover(&mut self) {
        if !self.holding_over
            && self.published_once
            && monotonic_ns() - self.last_good_ns > HOLDOVER_NOTICE_NS
        {
            tracing::warn!("no clock samples for 2 s: holding over on the last drift estimate");
            self.holding_over = true;
        }
    }
}
