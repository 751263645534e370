//! What every recorder loop shares, whether it reads a host's shared memory or a fleet over
//! zenoh: a channel per topic with its type's JSON schema, each message decoded and written as
//! JSON with its times, and the Foxglove channels derived from it.

use std::collections::BTreeMap;

use serde_json::Value;

use crate::foxglove;
use crate::output::Output;
use crate::registry::TopicType;
use crate::sink::{ChannelSpec, SinkError};
use crate::time::LogClock;

/// Writes decoded topics into an [`Output`].
pub(crate) struct TopicWriter<'a, O> {
    pub(crate) output: &'a mut O,
    clock: LogClock,
    foxglove: bool,
    derived: BTreeMap<String, usize>,
    /// Messages that did not decode as their topic's type.
    pub(crate) malformed: u64,
}

impl<'a, O: Output> TopicWriter<'a, O> {
    /// A writer into `output`, timing messages with `clock`; `foxglove`: derive the Foxglove
    /// channels too.
    pub(crate) fn new(output: &'a mut O, clock: LogClock, foxglove: bool) -> Self {
        Self {
            output,
            clock,
            foxglove,
            derived: BTreeMap::new(),
            malformed: 0,
        }
    }

    /// Declares the channel `channel_topic` of messages of `kind`, with `metadata` beside the
    /// wire note; its index is what [`TopicWriter::write`] takes.
    pub(crate) fn add_topic(
        &mut self,
        channel_topic: &str,
        kind: TopicType,
        mut metadata: BTreeMap<String, String>,
    ) -> usize {
        let schema = (kind.schema)(kind.schema_name).unwrap_or_else(|e| {
            // Recorded all the same, under a schema that admits any message.
            tracing::warn!(target: "flotilla::recorder", topic = %channel_topic, error = %e, "no JSON schema");
            serde_json::json!({ "title": kind.schema_name })
        });
        metadata.insert(
            "flotilla.wire".to_owned(),
            "postcard, recorded as JSON".to_owned(),
        );
        self.output.add_channel(ChannelSpec {
            topic: channel_topic.to_owned(),
            schema_name: kind.schema_name.to_owned(),
            schema: schema.to_string().into_bytes(),
            metadata,
        })
    }

    /// One message of `topic` (postcard bytes of `kind`) on `channel`, and what derives from it.
    pub(crate) fn write(
        &mut self,
        topic: &str,
        kind: TopicType,
        channel: usize,
        bytes: &[u8],
    ) -> Result<(), SinkError> {
        let (log_time, _) = self.clock.now();
        let json = match (kind.to_json)(bytes) {
            Ok(json) => json,
            Err(reason) => {
                self.malformed += 1;
                tracing::warn!(target: "flotilla::recorder", topic, reason, "malformed message skipped");
                return Ok(());
            }
        };
        let publish_time = publish_time(&json).unwrap_or(log_time);
        self.output
            .write(channel, log_time, publish_time, json.to_string().as_bytes())?;
        if self.foxglove {
            for derived in foxglove::derive::derive(topic, bytes, log_time) {
                let channel = self.derived_channel(&derived.topic, derived.schema);
                if let Some(channel) = channel {
                    self.output.write(
                        channel,
                        log_time,
                        publish_time,
                        derived.message.to_string().as_bytes(),
                    )?;
                }
            }
        }
        Ok(())
    }

    fn derived_channel(&mut self, topic: &str, schema_name: &'static str) -> Option<usize> {
        if let Some(&channel) = self.derived.get(topic) {
            return Some(channel);
        }
        let schema = foxglove::schemas::schema(schema_name)?;
        let channel = self.output.add_channel(ChannelSpec {
            topic: topic.to_owned(),
            schema_name: schema_name.to_owned(),
            schema: schema.to_string().into_bytes(),
            metadata: BTreeMap::from([("flotilla.derived".to_owned(), "true".to_owned())]),
        });
        self.derived.insert(topic.to_owned(), channel);
        Some(channel)
    }
}

/// A log record's own time: its fleet time, else its wall time.
fn publish_time(json: &Value) -> Option<u64> {
    json.get("fleet")
        .and_then(|f| f.get("ns"))
        .and_then(Value::as_u64)
        .or_else(|| json.get("unix_ns").and_then(Value::as_u64))
}
