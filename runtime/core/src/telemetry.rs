//! Every actor's `tracing` output goes two ways: as text lines to stderr, which the supervisor
//! captures into the actor's log file and ring buffer, and as [`LogRecord`]s on the host's
//! telemetry topic for dashboards and recorders.

use std::collections::VecDeque;
use std::fmt::Write as _;
use std::sync::{Arc, Mutex};
use std::time::{SystemTime, UNIX_EPOCH};

use flotilla_clock::{FleetClock, FleetTime};
use flotilla_transports::{
    EncodedPublisher, EncodedTopic, LocalNode, TopicDeclaration, TopicLimits,
};
use serde::{Deserialize, Serialize};
use tracing::field::{Field, Visit};
use tracing_subscriber::layer::{Context as LayerContext, SubscriberExt};
use tracing_subscriber::util::SubscriberInitExt;
use tracing_subscriber::{EnvFilter, Layer};

/// Name of the topic every actor of a host publishes its log records on.
pub const LOG_TOPIC: &str = "flotilla/telemetry/logs";

/// Every actor's log records: many writers into one stream.
pub const LOG_DECLARATION: TopicDeclaration =
    TopicDeclaration::new(LOG_TOPIC, TopicLimits::FAN_IN, 512);

/// Log records waiting for the event loop; beyond this, the oldest are dropped.
const QUEUE_LIMIT: usize = 1024;

/// The telemetry topic every actor of a host publishes its log records on.
pub fn log_topic() -> EncodedTopic<LogRecord> {
    LOG_DECLARATION.encoded()
}

/// One `tracing` event of an actor, as published on the telemetry topic.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogRecord {
    /// The host the actor runs on.
    pub host: String,
    /// The actor's name.
    pub actor: String,
    /// The event's level (`INFO`, `WARN`, ...).
    pub level: String,
    /// The event's target (`flotilla::...`).
    pub target: String,
    /// The message and its fields, `key=value` after the message.
    pub text: String,
    /// Wall-clock time of the event (ns since the Unix epoch).
    pub unix_ns: u64,
    /// Fleet time and its uncertainty bound, once the host's fleet clock is synced.
    pub fleet: Option<FleetTime>,
}

/// Records the tracing layer produced, waiting for the event loop to publish them.
#[derive(Clone, Default)]
pub struct TelemetryQueue {
    records: Arc<Mutex<VecDeque<LogRecord>>>,
}

impl TelemetryQueue {
    fn push(&self, record: LogRecord) {
        let Ok(mut records) = self.records.lock() else {
            return;
        };
        if records.len() == QUEUE_LIMIT {
            records.pop_front();
        }
        records.push_back(record);
    }

    fn take(&self) -> Vec<LogRecord> {
        match self.records.lock() {
            Ok(mut records) => records.drain(..).collect(),
            Err(_) => Vec::new(),
        }
    }
}

/// Installs the process-wide tracing subscriber of an actor (`RUST_LOG` filters, `info` by
/// default). Returns the queue the event loop drains into the telemetry topic.
pub fn install(host: &str, prefix: &str, actor: &str) -> TelemetryQueue {
    let queue = TelemetryQueue::default();
    let clock = FleetClock::open(prefix).ok();
    let layer = TelemetryLayer {
        queue: queue.clone(),
        host: host.to_owned(),
        actor: actor.to_owned(),
        clock,
    };
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    let stderr = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_ansi(false)
        .with_target(false);
    // A second install in one process (tests) keeps the first subscriber; that is fine.
    let _ = tracing_subscriber::registry()
        .with(filter)
        .with(stderr)
        .with(layer)
        .try_init();
    queue
}

struct TelemetryLayer {
    queue: TelemetryQueue,
    host: String,
    actor: String,
    clock: Option<FleetClock>,
}

impl<S: tracing::Subscriber> Layer<S> for TelemetryLayer {
    fn on_event(&self, event: &tracing::Event<'_>, _ctx: LayerContext<'_, S>) {
        let metadata = event.metadata();
        // iceoryx2's and zenoh's own chatter would echo every publish back into the topic.
        if !metadata.target().starts_with("flotilla") {
            return;
        }
        let mut text = TextVisitor::default();
        event.record(&mut text);
        let unix_ns = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        self.queue.push(LogRecord {
            host: self.host.clone(),
            actor: self.actor.clone(),
            level: metadata.level().to_string(),
            target: metadata.target().to_owned(),
            text: text.finish(),
            unix_ns,
            fleet: self.clock.as_ref().and_then(|clock| clock.now().ok()),
        });
    }
}

#[derive(Default)]
struct TextVisitor {
    message: String,
    fields: String,
}

impl TextVisitor {
    fn finish(self) -> String {
        if self.fields.is_empty() {
            self.message
        } else {
            format!("{}{}", self.message, self.fields)
        }
    }
}

impl Visit for TextVisitor {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            let _ = write!(self.message, "{value:?}");
        } else {
            let _ = write!(self.fields, " {}={value:?}", field.name());
        }
    }

    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.message.push_str(value);
        } else {
            let _ = write!(self.fields, " {}={value}", field.name());
        }
    }
}

/// Publishes queued records on the telemetry topic.
pub struct TelemetryForwarder {
    queue: TelemetryQueue,
    publisher: EncodedPublisher<LogRecord>,
}

impl TelemetryForwarder {
    /// A forwarder that publishes `queue`'s records through `node`.
    pub fn open(
        node: &LocalNode,
        queue: TelemetryQueue,
    ) -> Result<Self, flotilla_transports::OpenTopicError> {
        Ok(Self {
            queue,
            publisher: EncodedPublisher::open(node, &log_topic())?,
        })
    }

    /// Publishes every queued record; a failed publish drops the record.
    pub fn flush(&mut self) {
        for record in self.queue.take() {
            // Logging a failed log publish would only queue another record; drop it quietly.
            let _ = self.publisher.send(&record);
        }
    }
}
