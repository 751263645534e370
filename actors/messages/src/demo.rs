//! The demo tree's ticks: what the ticker publishes and the listener and fault actors consume.

use flotilla_transports::{EncodedTopic, Topic, TopicLimits, ZeroCopySend};
use serde::{Deserialize, Serialize};

/// A fixed-size tick, sent by loan on one host.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
pub struct Tick {
    /// Sequence number of the tick, counting from 1 per ticker process.
    pub seq: u64,
    /// CLOCK_MONOTONIC at send, in ns (the latency benchmark reads it on the same machine).
    pub sent_ns: u64,
    /// Process id of the ticker that sent it, so a listener sees a restart.
    pub publisher_pid: u32,
    /// Padding that keeps the layout free of implicit gaps (always 0).
    pub _pad: u32,
}

/// The demo tick topic on this host (ticker → listener, fault actors).
pub fn tick_topic() -> Topic<Tick> {
    Topic::new("flotilla/demo/tick", TopicLimits::STATE)
}

/// The same tick as a postcard-encoded message, for topics that cross hosts.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TickReport {
    /// Host name of the ticker that sent it.
    pub host: String,
    /// Sequence number of the tick, counting from 1 per ticker process.
    pub seq: u64,
    /// Process id of the ticker that sent it.
    pub publisher_pid: u32,
}

/// An encoded tick report topic of the given name, for bridging across hosts.
pub fn tick_report_topic(name: &str) -> EncodedTopic<TickReport> {
    EncodedTopic::new(name, TopicLimits::STATE, 64)
}
