//! The demo tree's ticks: what the ticker publishes and the listener and fault actors consume.

use flotilla_transports::{EncodedTopic, Topic, TopicLimits, ZeroCopySend};
use serde::{Deserialize, Serialize};

/// A fixed-size tick, sent by loan on one host.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
pub struct Tick {
    pub seq: u64,
    /// CLOCK_MONOTONIC at send, in ns (the latency benchmark reads it on the same machine).
    pub sent_ns: u64,
    pub publisher_pid: u32,
    pub _pad: u32,
}

pub fn tick_topic() -> Topic<Tick> {
    Topic::new("flotilla/demo/tick", TopicLimits::STATE)
}

/// The same tick as a postcard-encoded message, for topics that cross hosts.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TickReport {
    pub host: String,
    pub seq: u64,
    pub publisher_pid: u32,
}

pub fn tick_report_topic(name: &str) -> EncodedTopic<TickReport> {
    EncodedTopic::new(name, TopicLimits::STATE, 64)
}
