//! Every actor's topic statistics, published once a second on its host's telemetry
//! (`flotilla/telemetry/stats`): per topic it publishes or reads, the messages, bytes and drops
//! since its port opened, the rate over the last few seconds and the publish-to-read latency
//! (p50, p99) of the last second, stamped in wall-clock and fleet time. The counting itself is in
//! `flotilla_transports::stats`; this only reads it.

use std::collections::{BTreeMap, VecDeque};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use flotilla_clock::{FleetClock, FleetTime};
use flotilla_transports::stats::{quantile_us, snapshot_ports, PortRole, BUCKETS};
use flotilla_transports::{
    EncodedPublisher, EncodedTopic, LocalNode, OpenTopicError, TopicDeclaration, TopicLimits,
};
use serde::{Deserialize, Serialize};

/// Name of the topic every actor of a host publishes its statistics on.
pub const STATS_TOPIC: &str = "flotilla/telemetry/stats";

/// Every actor's topic statistics: many writers into one stream.
pub const STATS_DECLARATION: TopicDeclaration =
    TopicDeclaration::new(STATS_TOPIC, TopicLimits::FAN_IN, 2048);

/// How often an actor publishes its statistics.
pub const STATS_PERIOD: Duration = Duration::from_secs(1);

/// Reports the rate is averaged over (seconds, at one report a second).
const RATE_WINDOW: usize = 5;

/// The telemetry topic of actors' topic statistics.
pub fn stats_topic() -> EncodedTopic<StatsReport> {
    STATS_DECLARATION.encoded()
}

/// Whether an actor publishes or reads a topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// The actor publishes on the topic.
    Publish,
    /// The actor reads the topic.
    Subscribe,
}

/// One topic as one actor sees it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopicStat {
    /// The topic's name.
    pub topic: String,
    /// Whether the actor publishes or reads it.
    pub direction: Direction,
    /// Messages since the actor's ports on it opened.
    pub messages: u64,
    /// Payload bytes since then.
    pub bytes: u64,
    /// Messages lost before the actor read them (sequence gaps), since then.
    pub drops: u64,
    /// Messages a second over the last few seconds.
    pub rate_hz: f64,
    /// Payload bytes a second over the same window.
    pub bytes_per_s: f64,
    /// Median publish-to-read latency over the last report period (µs, readers only).
    pub p50_latency_us: Option<u64>,
    /// 99th percentile of the same (µs).
    pub p99_latency_us: Option<u64>,
}

/// One actor's statistics report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StatsReport {
    /// The host the actor runs on.
    pub host: String,
    /// The actor's name.
    pub actor: String,
    /// Its process id.
    pub pid: u32,
    /// Wall-clock time of the report (ns since the Unix epoch).
    pub unix_ns: u64,
    /// Fleet time of the report, once the host's clock is synced.
    pub fleet: Option<FleetTime>,
    /// The topics it publishes or reads.
    pub topics: Vec<TopicStat>,
}

type Key = (String, PortRole);

/// Reads the process's port counters and publishes a [`StatsReport`] each period.
pub struct StatsReporter {
    host: String,
    actor: String,
    publisher: EncodedPublisher<StatsReport>,
    clock: Option<FleetClock>,
    /// Recent (time, messages, bytes) per topic and direction, for the rate.
    history: BTreeMap<Key, VecDeque<(Instant, u64, u64)>>,
}

impl StatsReporter {
    /// A reporter for the actor `actor` of `host`, publishing through `node`.
    pub fn open(
        node: &LocalNode,
        host: &str,
        actor: &str,
        prefix: &str,
    ) -> Result<Self, OpenTopicError> {
        Ok(Self {
            host: host.to_owned(),
            actor: actor.to_owned(),
            publisher: EncodedPublisher::open(node, &stats_topic())?,
            clock: FleetClock::open(prefix).ok(),
            history: BTreeMap::new(),
        })
    }

    /// Reads the counters and publishes one report; a failed publish is dropped quietly (the
    /// next one carries the same cumulative counters).
    pub fn report(&mut self) {
        let report = self.collect(Instant::now());
        let _ = self.publisher.send(&report);
    }

    fn collect(&mut self, now: Instant) -> StatsReport {
        // Ports of one topic and direction in this process count together.
        let mut merged: BTreeMap<Key, (u64, u64, u64, Vec<u64>)> = BTreeMap::new();
        for port in snapshot_ports() {
            let entry = merged
                .entry((port.topic, port.role))
                .or_insert_with(|| (0, 0, 0, vec![0; BUCKETS]));
            entry.0 += port.messages;
            entry.1 += port.bytes;
            entry.2 += port.drops;
            for (sum, count) in entry.3.iter_mut().zip(&port.latency) {
                *sum += count;
            }
        }
        self.history.retain(|key, _| merged.contains_key(key));
        let mut topics = Vec::with_capacity(merged.len());
        for (key, (messages, bytes, drops, latency)) in merged {
            let history = self.history.entry(key.clone()).or_default();
            history.push_back((now, messages, bytes));
            while history.len() > RATE_WINDOW + 1 {
                history.pop_front();
            }
            let (rate_hz, bytes_per_s) = match history.front() {
                Some(&(then, m0, b0)) if now > then => {
                    let dt = (now - then).as_secs_f64();
                    (
                        messages.saturating_sub(m0) as f64 / dt,
                        bytes.saturating_sub(b0) as f64 / dt,
                    )
                }
                _ => (0.0, 0.0),
            };
            let (topic, role) = key;
            topics.push(TopicStat {
                topic,
                direction: match role {
                    PortRole::Publish => Direction::Publish,
                    PortRole::Subscribe => Direction::Subscribe,
                },
                messages,
                bytes,
                drops,
                rate_hz,
                bytes_per_s,
                p50_latency_us: quantile_us(&latency, 0.5),
                p99_latency_us: quantile_us(&latency, 0.99),
            });
        }
        StatsReport {
            host: self.host.clone(),
            actor: self.actor.clone(),
            pid: std::process::id(),
            unix_ns: SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos() as u64),
            fleet: self.clock.as_ref().and_then(|clock| clock.now().ok()),
            topics,
        }
    }
}
