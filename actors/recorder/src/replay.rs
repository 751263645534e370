//! Replay: a recording's messages back onto a host's topics, on their recorded timing.
//!
//! Each recorded channel whose topic the registry knows is re-encoded from its JSON to the
//! topic's postcard bytes and published with the topic's declared limits, at the recorded log
//! times scaled by the speed. Replayed messages are marked by their publisher: the node is named
//! `replay<pid>` and the replay announces itself (file, speed, topics) on the host's log topic.
//! Derived Foxglove channels are never replayed, and log records only when `--topics` names
//! them, so a replay does not pass old logs off as new ones.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use flotilla_transports::deployment::{DeploymentError, NodeCreateError};
use flotilla_transports::{
    BytesPublisher, BytesSubscriber, Deployment, EncodedPublisher, LocalNode,
};
use mcap::read::Options;
use serde_json::Value;

use crate::diff::{DiffConfig, DiffReport, Differ};
use crate::glob::TopicGlob;
use crate::registry::{self, TopicType};

/// How often compared topics are read while the replay waits for its next message.
const LISTEN_PERIOD: Duration = Duration::from_millis(10);

/// Largest recording replayed (it is read into memory whole).
pub const MAX_FILE_BYTES: u64 = 4 * 1024 * 1024 * 1024;

/// What to replay and how.
#[derive(Debug, Clone)]
pub struct ReplayConfig {
    /// The recording.
    pub file: PathBuf,
    /// The host to publish into (its iceoryx2 prefix).
    pub prefix: String,
    /// The host's name (for the log record).
    pub host: String,
    /// Recorded seconds per wall second.
    pub speed: f64,
    /// Topics to replay; empty: every recorded topic but the logs.
    pub globs: Vec<TopicGlob>,
    /// Start again from the beginning at the end, until stopped.
    pub looped: bool,
    /// Compare what the host's actors publish with the recording (not with `looped`).
    pub diff: Option<DiffConfig>,
}

/// What a replay sent.
#[derive(Debug, Clone, Default)]
pub struct ReplayStats {
    /// Messages published.
    pub messages: u64,
    /// Messages per topic.
    pub per_topic: BTreeMap<String, u64>,
    /// Passes over the file.
    pub passes: u64,
    /// The file ended early (a killed recorder's): replayed up to there.
    pub truncated: Option<String>,
    /// What `--diff` found.
    pub diff: Option<DiffReport>,
}

/// Why a replay failed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The file could not be read.
    #[error("cannot read {file}: {source}")]
    Read {
        /// The file.
        file: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The file is too large to replay.
    #[error("{file} is {bytes} bytes, over the {MAX_FILE_BYTES}-byte limit for replay")]
    TooLarge {
        /// The file.
        file: PathBuf,
        /// Its size.
        bytes: u64,
    },
    /// The file is not an MCAP recording, or is corrupt before its first message.
    #[error("{file} is not a readable MCAP recording: {reason}")]
    NotMcap {
        /// The file.
        file: PathBuf,
        /// What the reader said.
        reason: String,
    },
    /// A recorded message does not fit its topic's type.
    #[error("{file}: message {sequence} on {topic} does not fit its type: {reason}")]
    BadMessage {
        /// The file.
        file: PathBuf,
        /// The topic.
        topic: String,
        /// Its sequence number.
        sequence: u32,
        /// Why.
        reason: String,
    },
    /// The host's deployment could not be opened.
    #[error(transparent)]
    Deployment(#[from] DeploymentError),
    /// The replay's node could not be made.
    #[error(transparent)]
    Node(#[from] NodeCreateError),
    /// A topic could not be opened.
    #[error(transparent)]
    Topic(#[from] flotilla_transports::OpenTopicError),
    /// `--diff` names a topic that is also replayed: the replay would compare with itself.
    #[error("{topic} is both replayed and compared: narrow --topics or --diff")]
    DiffOverlap {
        /// The topic.
        topic: String,
    },
    /// `--diff` and `--loop` were both asked for.
    #[error("--diff compares one pass: it does not go with --loop")]
    DiffLooped,
    /// Receiving a compared topic failed.
    #[error(transparent)]
    Receive(#[from] flotilla_transports::ReceiveError),
}

/// Replays `config.file` into its host until the end (or, looping, until `stop`).
pub fn replay(config: &ReplayConfig, stop: &AtomicBool) -> Result<ReplayStats, ReplayError> {
    let file = &config.file;
    let bytes = read(config)?;
    // Fail on a file that is not MCAP before anything is opened or published.
    match MessageStream(&bytes, file)?.next() {
        None => return Ok(ReplayStats::default()),
        Some(Err(e)) => {
            return Err(ReplayError::NotMcap {
                file: file.clone(),
                reason: e.to_string(),
            })
        }
        Some(Ok(_)) => {}
    }
    let mut differ = match &config.diff {
        Some(_) if config.looped => return Err(ReplayError::DiffLooped),
        Some(diff) => Some(recorded_side(&bytes, config, diff.clone())?),
        None => None,
    };
    let deployment = Deployment::new(&config.prefix)?;
    let node = deployment.node(&format!("replay{}", std::process::id()))?;
    // Subscribed before the first replayed message, so the first answers are heard.
    let mut listeners = match &differ {
        Some(differ) => listen(&node, differ)?,
        None => Vec::new(),
    };
    announce(&node, config);
    let mut publishers: BTreeMap<String, Option<(BytesPublisher, TopicType)>> = BTreeMap::new();
    let mut stats = ReplayStats::default();
    loop {
        stats.passes += 1;
        let mut start: Option<(u64, Instant)> = None;
        for message in MessageStream(&bytes, file)? {
            if stop.load(Ordering::Relaxed) {
                return Ok(finish(stats, differ));
            }
            let message = match message {
                Ok(message) => message,
                Err(e) => {
                    if stats.messages == 0 && stats.passes == 1 {
                        return Err(ReplayError::NotMcap {
                            file: file.clone(),
                            reason: e.to_string(),
                        });
                    }
                    tracing::warn!(target: "flotilla::replay", file = %file.display(), error = %e, "recording ends early: replayed up to there");
                    stats.truncated = Some(e.to_string());
                    break;
                }
            };
            let topic = &message.channel.topic;
            let entry = match publishers.get(topic) {
                Some(entry) => entry,
                None => {
                    let opened = open(&node, config, topic)?;
                    publishers.entry(topic.clone()).or_insert(opened)
                }
            };
            let Some((publisher, kind)) = entry else {
                continue;
            };
            let json: Value =
                serde_json::from_slice(&message.data).map_err(|e| ReplayError::BadMessage {
                    file: file.clone(),
                    topic: topic.clone(),
                    sequence: message.sequence,
                    reason: e.to_string(),
                })?;
            let encoded = (kind.from_json)(&json).map_err(|reason| ReplayError::BadMessage {
                file: file.clone(),
                topic: topic.clone(),
                sequence: message.sequence,
                reason,
            })?;
            let (t0, w0) = *start.get_or_insert((message.log_time, Instant::now()));
            let due = Duration::from_nanos(message.log_time.saturating_sub(t0))
                .div_f64(config.speed.max(1e-6));
            while w0.elapsed() < due {
                if stop.load(Ordering::Relaxed) {
                    return Ok(finish(stats, differ));
                }
                hear(&mut listeners, differ.as_mut(), w0, config.speed)?;
                std::thread::sleep(due.saturating_sub(w0.elapsed()).min(LISTEN_PERIOD));
            }
            if let Err(e) = publisher.send(&encoded) {
                tracing::warn!(target: "flotilla::replay", topic = %topic, error = %e, "not delivered");
                continue;
            }
            stats.messages += 1;
            *stats.per_topic.entry(topic.clone()).or_insert(0) += 1;
        }
        if let (Some(d), Some((_, w0))) = (differ.as_mut(), start) {
            // The actors' answers to the last messages are still on their way.
            let end = Instant::now() + Duration::from_secs_f64(d.grace_s().clamp(0.0, 600.0));
            while Instant::now() < end && !stop.load(Ordering::Relaxed) {
                hear(&mut listeners, Some(&mut *d), w0, config.speed)?;
                std::thread::sleep(LISTEN_PERIOD);
            }
        }
        if !config.looped || stop.load(Ordering::Relaxed) || stats.messages == 0 {
            return Ok(finish(stats, differ));
        }
    }
}

/// The stats with the diff's report.
fn finish(stats: ReplayStats, differ: Option<Differ>) -> ReplayStats {
    ReplayStats {
        diff: differ.map(|d| d.report().clone()),
        ..stats
    }
}

/// The recorded messages of the compared topics; refuses a compared topic that is replayed.
fn recorded_side(
    bytes: &[u8],
    config: &ReplayConfig,
    diff: DiffConfig,
) -> Result<Differ, ReplayError> {
    let mut differ = Differ::new(diff);
    let mut replay_started = false;
    for message in MessageStream(bytes, &config.file)? {
        // A truncated file was reported by the first check; compare up to where it ends.
        let Ok(message) = message else { break };
        let topic = &message.channel.topic;
        let replayed = registry::lookup(topic).is_some() && replays(config, topic);
        if replayed && differ.compares(topic) {
            return Err(ReplayError::DiffOverlap {
                topic: topic.clone(),
            });
        }
        replay_started |= replayed;
        if differ.compares(topic) && registry::lookup(topic).is_some() {
            if let Ok(json) = serde_json::from_slice::<Value>(&message.data) {
                differ.recorded(topic, json, replay_started);
            }
        }
    }
    differ.seal();
    Ok(differ)
}

/// A subscriber on each compared topic.
fn listen(node: &LocalNode, differ: &Differ) -> Result<Vec<Listener>, ReplayError> {
    let mut listeners = Vec::new();
    for topic in differ.topics() {
        let Some(kind) = registry::lookup(topic) else {
            continue;
        };
        let (limits, _) = (kind.declared)();
        let subscriber = BytesSubscriber::open(node, topic, limits)?;
        listeners.push(Listener {
            topic: topic.to_owned(),
            subscriber,
            kind,
        });
    }
    Ok(listeners)
}

/// Takes what the compared topics have and hands it to the diff.
fn hear(
    listeners: &mut [Listener],
    differ: Option<&mut Differ>,
    w0: Instant,
    speed: f64,
) -> Result<(), ReplayError> {
    let Some(differ) = differ else {
        return Ok(());
    };
    for listener in listeners {
        while let Some(bytes) = listener.subscriber.try_recv_with(|b| b.to_vec())? {
            match (listener.kind.to_json)(&bytes) {
                Ok(json) => differ.live(&listener.topic, &json, w0.elapsed().as_secs_f64() * speed),
                Err(reason) => {
                    tracing::warn!(target: "flotilla::replay", topic = %listener.topic, reason, "a live message does not decode")
                }
            }
        }
    }
    Ok(())
}

struct Listener {
    topic: String,
    subscriber: BytesSubscriber,
    kind: TopicType,
}

#[allow(non_snake_case)]
fn MessageStream<'a>(
    bytes: &'a [u8],
    file: &std::path::Path,
) -> Result<mcap::MessageStream<'a>, ReplayError> {
    mcap::MessageStream::new_with_options(
        bytes,
        Options::IgnoreEndMagic | Options::ValidateChunkCrcs,
    )
    .map_err(|e| ReplayError::NotMcap {
        file: file.to_owned(),
        reason: e.to_string(),
    })
}

fn read(config: &ReplayConfig) -> Result<Vec<u8>, ReplayError> {
    let file = &config.file;
    let io = |source| ReplayError::Read {
        file: file.clone(),
        source,
    };
    let bytes = std::fs::metadata(file).map_err(io)?.len();
    if bytes > MAX_FILE_BYTES {
        return Err(ReplayError::TooLarge {
            file: file.clone(),
            bytes,
        });
    }
    std::fs::read(file).map_err(io)
}

/// The publisher of a recorded topic, or `None` for one not to replay.
fn open(
    node: &LocalNode,
    config: &ReplayConfig,
    topic: &str,
) -> Result<Option<(BytesPublisher, TopicType)>, ReplayError> {
    let Some(kind) = registry::lookup(topic).filter(|_| replays(config, topic)) else {
        return Ok(None);
    };
    let (limits, len) = (kind.declared)();
    let publisher = BytesPublisher::open(node, topic, limits, len)?;
    tracing::info!(target: "flotilla::replay", topic, "replaying topic");
    Ok(Some((publisher, kind)))
}

/// Whether `topic` is one the replay publishes: the ones `--topics` names, or every one but the
/// telemetry.
fn replays(config: &ReplayConfig, topic: &str) -> bool {
    if config.globs.is_empty() {
        !topic.starts_with("flotilla/telemetry/")
    } else {
        config.globs.iter().any(|g| g.matches(topic))
    }
}

/// Says on the host's log topic that what follows is a replay.
fn announce(node: &LocalNode, config: &ReplayConfig) {
    let record = flotilla_runtime::telemetry::LogRecord {
        host: config.host.clone(),
        actor: format!("replay{}", std::process::id()),
        level: "INFO".into(),
        target: "flotilla::replay".into(),
        text: format!(
            "replaying file={} speed={} loop={}",
            config.file.display(),
            config.speed,
            config.looped
        ),
        unix_ns: crate::time::unix_ns(),
        fleet: None,
    };
    match EncodedPublisher::open(node, &flotilla_runtime::telemetry::log_topic()) {
        Ok(mut publisher) => {
            if let Err(e) = publisher.send(&record) {
                tracing::warn!(target: "flotilla::replay", error = %e, "replay not announced");
            }
        }
        Err(e) => tracing::warn!(target: "flotilla::replay", error = %e, "replay not announced"),
    }
}
