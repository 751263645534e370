//! Trace events on a host's telemetry (`flotilla/telemetry/trace`): every send and receive of a
//! message that carries a trace id, every trace begun and every event-loop turn that handled a
//! trace, as `flotilla_transports::trace` recorded them, published by the event loop once per
//! turn in batches. A recorder captures them; `flotilla trace export` turns a recording into a
//! timeline.

use flotilla_clock::FleetClock;
use flotilla_transports::trace::{self, TraceEvent, TraceEventKind};
use flotilla_transports::{
    EncodedPublisher, EncodedTopic, LocalNode, OpenTopicError, TopicDeclaration, TopicLimits,
};
use serde::{Deserialize, Serialize};

/// Name of the topic every actor of a host publishes its trace events on.
pub const TRACE_TOPIC: &str = "flotilla/telemetry/trace";

/// Every actor's trace events: many writers into one stream.
pub const TRACE_DECLARATION: TopicDeclaration =
    TopicDeclaration::new(TRACE_TOPIC, TopicLimits::FAN_IN, 4096);

/// Events per published batch at most (a turn with more publishes several).
const BATCH_LIMIT: usize = 128;

/// The telemetry topic of actors' trace events.
pub fn trace_topic() -> EncodedTopic<TraceBatch> {
    TRACE_DECLARATION.encoded()
}

/// One traced send, receive, beginning or turn of an actor, as published.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TraceRecord {
    /// The trace id (below 2^53, so JSON readers read it exactly).
    pub trace: u64,
    /// `begin`, `send`, `receive` or `turn`.
    pub kind: String,
    /// The message's topic (a beginning's label, a turn's wake: `messages`, `timer N`).
    pub topic: String,
    /// The publishing port's id from the message's header (0 for a beginning or a turn).
    pub publisher: u64,
    /// The message's sequence number from its header (0 for a beginning or a turn).
    pub seq: u64,
    /// When it happened (a turn: when it began), ns since the Unix epoch by the host's clock.
    pub unix_ns: u64,
    /// When a turn ended (0 for the other kinds).
    pub end_unix_ns: u64,
}

impl From<TraceEvent> for TraceRecord {
    fn from(event: TraceEvent) -> Self {
        let kind = match event.kind {
            TraceEventKind::Begin => "begin",
            TraceEventKind::Send => "send",
            TraceEventKind::Receive => "receive",
            TraceEventKind::Turn => "turn",
        };
        Self {
            trace: event.trace,
            kind: kind.to_owned(),
            topic: event.topic,
            publisher: event.publisher,
            seq: event.seq,
            unix_ns: event.unix_ns,
            end_unix_ns: event.end_unix_ns,
        }
    }
}

/// An actor's trace events of one turn.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TraceBatch {
    /// The host the actor runs on.
    pub host: String,
    /// The actor's name.
    pub actor: String,
    /// Fleet time minus the host's Unix time (ns) when the batch was made, once the host's fleet
    /// clock is synced: an event's fleet time is its `unix_ns` plus this.
    pub fleet_offset_ns: Option<i64>,
    /// Events the actor's buffer dropped (full) since its previous batch.
    pub dropped: u64,
    /// The events, in the order they were recorded.
    pub events: Vec<TraceRecord>,
}

/// Publishes the trace events an actor recorded.
pub struct TraceForwarder {
    host: String,
    actor: String,
    publisher: EncodedPublisher<TraceBatch>,
}

impl TraceForwarder {
    /// A forwarder for actor `actor` of `host`, publishing through `node`.
    pub fn open(node: &LocalNode, host: &str, actor: &str) -> Result<Self, OpenTopicError> {
        Ok(Self {
            host: host.to_owned(),
            actor: actor.to_owned(),
            publisher: EncodedPublisher::open(node, &trace_topic())?,
        })
    }

    /// Publishes what was recorded since the previous flush (nothing, without taking a lock, when
    /// nothing was). A failed publish drops the batch.
    pub fn flush(&mut self, clock: Option<&FleetClock>) {
        let (events, dropped) = trace::drain();
        if events.is_empty() && dropped == 0 {
            return;
        }
        // Published untraced: a batch is no part of the traces it reports.
        let current = trace::current();
        trace::clear();
        let fleet_offset_ns = clock.and_then(|clock| clock.now().ok()).map(|fleet| {
            let unix = i64::try_from(trace::unix_ns()).unwrap_or(i64::MAX);
            fleet.ns.saturating_sub(unix)
        });
        let mut events = events.into_iter().map(TraceRecord::from).peekable();
        let mut dropped = Some(dropped);
        while events.peek().is_some() || dropped.is_some() {
            let batch = TraceBatch {
                host: self.host.clone(),
                actor: self.actor.clone(),
                fleet_offset_ns,
                dropped: dropped.take().unwrap_or(0),
                events: events.by_ref().take(BATCH_LIMIT).collect(),
            };
            if let Err(e) = self.publisher.send(&batch) {
                tracing::debug!(target: "flotilla::runtime", error = %e, "trace batch not sent");
            }
        }
        trace::set(current);
    }
}
