//! A fleet read over zenoh: every topic the hosts' gateways bridge out arrives as a gateway
//! frame under `flotilla/from/<host>/<topic>`, and is written on a channel of that name (the
//! same topic from two hosts is two channels), its host and topic in the channel's metadata.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use flotilla_gateway::frame::{origin_of, wire_key, wire_pattern, Frame};
use flotilla_transports::remote::{LinkConfig, RemoteSession};

use crate::output::Output;
use crate::recorder::{PumpStats, RecordError, Remote, Source};
use crate::registry::{self, TopicType};
use crate::writer::TopicWriter;

/// How long to wait for the router before giving up.
const OPEN_TIMEOUT: Duration = Duration::from_secs(5);
/// Frames taken per pass before the output's tick.
const BURST: usize = 1024;

/// Reads every bridged topic of the fleet behind `remote` into `writer` until `stop` is set.
pub(crate) fn pump_remote<O: Output>(
    source: &Source,
    remote: &Remote,
    mut writer: TopicWriter<'_, O>,
    stop: &AtomicBool,
) -> Result<PumpStats, RecordError> {
    let link = LinkConfig::client(vec![remote.endpoint.clone()], remote.tls.clone());
    let session = RemoteSession::open_within(&link, OPEN_TIMEOUT).map_err(|source| {
        RecordError::Unreachable {
            endpoint: remote.endpoint.clone(),
            source,
        }
    })?;
    let subscriber = session.subscriber(&wire_pattern("**"))?;
    tracing::info!(target: "flotilla::recorder", endpoint = %remote.endpoint, "reading the fleet's bridged topics");
    let mut channels: BTreeMap<String, (TopicType, usize)> = BTreeMap::new();
    let mut refused: BTreeSet<String> = BTreeSet::new();
    while !stop.load(Ordering::Relaxed) {
        let mut taken = 0;
        while taken < BURST {
            let Some((key, bytes)) = subscriber.try_recv()? else {
                break;
            };
            taken += 1;
            take(
                source,
                &mut writer,
                &mut channels,
                &mut refused,
                &key,
                &bytes,
            )?;
        }
        writer.output.tick()?;
        // As the local loop: sleep after every pass that emptied the queue.
        if taken < BURST {
            std::thread::sleep(source.poll);
        }
    }
    Ok(PumpStats {
        messages: writer.output.messages(),
        malformed: writer.malformed,
        topics: channels.into_keys().collect(),
    })
}

/// One frame: its channel found or declared, its payload written.
fn take<O: Output>(
    source: &Source,
    writer: &mut TopicWriter<'_, O>,
    channels: &mut BTreeMap<String, (TopicType, usize)>,
    refused: &mut BTreeSet<String>,
    key: &str,
    bytes: &[u8],
) -> Result<(), RecordError> {
    let Some((origin, topic)) = split_key(key) else {
        return Ok(());
    };
    // A frame that does not decode, or claims another origin than its key, is not the fleet's.
    let frame = match Frame::decode(bytes) {
        Ok(frame) if frame.origin_host == origin => frame,
        _ => {
            writer.malformed += 1;
            return Ok(());
        }
    };
    let (kind, channel) = match channels.get(key) {
        Some(&found) => found,
        None => {
            if refused.contains(key) {
                return Ok(());
            }
            let known = registry::lookup(topic);
            let chosen = source.globs.iter().any(|g| g.matches(topic));
            let Some(kind) = known.filter(|_| chosen) else {
                if known.is_none() {
                    tracing::info!(target: "flotilla::recorder", topic = %key, "no known type: not recorded");
                }
                refused.insert(key.to_owned());
                return Ok(());
            };
            let metadata = BTreeMap::from([
                ("flotilla.host".to_owned(), origin.to_owned()),
                ("flotilla.topic".to_owned(), topic.to_owned()),
            ]);
            let channel = writer.add_topic(key, kind, metadata);
            tracing::info!(target: "flotilla::recorder", topic = %key, schema = kind.schema_name, "recording topic");
            channels.insert(key.to_owned(), (kind, channel));
            (kind, channel)
        }
    };
    writer.write(topic, kind, channel, &frame.payload)?;
    Ok(())
}

/// A wire key's origin host and local topic.
fn split_key(key: &str) -> Option<(&str, &str)> {
    let origin = origin_of(key)?;
    let topic = key.strip_prefix(&wire_key(origin, ""))?;
    Some((origin, topic))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wire_key_names_its_host_and_topic() {
        assert_eq!(
            split_key("flotilla/from/boat-3/flotilla/telemetry/logs"),
            Some(("boat-3", "flotilla/telemetry/logs"))
        );
        assert_eq!(
            split_key("flotilla/from/from/from/x"),
            Some(("from", "from/x"))
        );
        assert_eq!(split_key("flotilla/elsewhere/x"), None);
    }
}
