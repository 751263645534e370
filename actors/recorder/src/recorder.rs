//! The recorder: one host's topics into a recording, until its stop flag is set.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use flotilla_transports::deployment::{DeploymentError, NodeCreateError};
use flotilla_transports::discovery::topic_names;
use flotilla_transports::{BytesSubscriber, Deployment, LocalNode};
use mcap::records::Metadata;
use serde_json::Value;

use crate::foxglove;
use crate::glob::TopicGlob;
use crate::registry::{self, TopicType};
use crate::sink::{ChannelSpec, RecordingSink, SinkError, SplitPolicy};
use crate::time::{unix_ns, LogClock};

/// How often the host's topics are listed again for new ones ...
const DISCOVERY_PERIOD: Duration = Duration::from_secs(1);
/// ... and, while the host's actors start, more often, so their first messages are recorded.
const EARLY_DISCOVERY_PERIOD: Duration = Duration::from_millis(100);
const EARLY: Duration = Duration::from_secs(10);
/// Messages taken from one topic per pass, so one busy topic cannot starve the others.
const BURST: usize = 256;

/// What to record and where.
#[derive(Debug, Clone)]
pub struct RecorderConfig {
    /// The host's name (metadata only).
    pub host: String,
    /// The host's iceoryx2 prefix.
    pub prefix: String,
    /// Topics to record; a topic is recorded when any glob matches it and the registry knows
    /// its type.
    pub globs: Vec<TopicGlob>,
    /// The recording's first file.
    pub out: PathBuf,
    /// When to move on to the next file.
    pub split: SplitPolicy,
    /// Also write the Foxglove channels derived from the poses, plans and logs.
    pub foxglove: bool,
    /// Launch manifests to keep in the recording's metadata.
    pub manifests: Vec<PathBuf>,
    /// The binary's version, for the metadata.
    pub version: String,
    /// How long to sleep when no topic had a message.
    pub poll: Duration,
}

/// What a recording took.
#[derive(Debug, Clone, Default)]
pub struct RecordStats {
    /// Messages written (recorded and derived).
    pub messages: u64,
    /// Messages that did not decode as their topic's type (skipped).
    pub malformed: u64,
    /// Topics recorded.
    pub topics: Vec<String>,
    /// The recording's files, in order.
    pub files: Vec<PathBuf>,
}

/// Why a recording stopped other than by its stop flag.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The host's deployment could not be opened.
    #[error(transparent)]
    Deployment(#[from] DeploymentError),
    /// The recorder's node could not be made.
    #[error(transparent)]
    Node(#[from] NodeCreateError),
    /// A file could not be written.
    #[error(transparent)]
    Sink(#[from] SinkError),
    /// A topic failed while receiving.
    #[error(transparent)]
    Receive(#[from] flotilla_transports::ReceiveError),
}

struct Recorded {
    subscriber: BytesSubscriber,
    kind: TopicType,
    channel: usize,
}

struct Recorder<'a> {
    config: &'a RecorderConfig,
    node: LocalNode,
    clock: LogClock,
    sink: RecordingSink,
    topics: BTreeMap<String, Recorded>,
    refused: BTreeSet<String>,
    derived: BTreeMap<String, usize>,
    malformed: u64,
}

/// Records until `stop` is set, then closes the recording with its summary.
pub fn record(config: &RecorderConfig, stop: &AtomicBool) -> Result<RecordStats, RecordError> {
    let deployment = Deployment::new(&config.prefix)?;
    let node = deployment.node(&format!("recorder{}", std::process::id()))?;
    let clock = LogClock::open(&config.prefix);
    let sink = RecordingSink::create(&config.out, config.split, metadata(config, &clock))?;
    let mut recorder = Recorder {
        config,
        node,
        clock,
        sink,
        topics: BTreeMap::new(),
        refused: BTreeSet::new(),
        derived: BTreeMap::new(),
        malformed: 0,
    };
    let mut discovered: Option<Instant> = None;
    let started = Instant::now();
    while !stop.load(Ordering::Relaxed) {
        let period = if started.elapsed() < EARLY {
            EARLY_DISCOVERY_PERIOD
        } else {
            DISCOVERY_PERIOD
        };
        if discovered.is_none_or(|at| at.elapsed() >= period) {
            discovered = Some(Instant::now());
            recorder.discover(&deployment)?;
        }
        let taken = recorder.drain()?;
        recorder.sink.tick()?;
        if taken == 0 {
            std::thread::sleep(config.poll);
        }
    }
    // What arrived before the stop is still recorded.
    recorder.drain()?;
    let stats = RecordStats {
        messages: recorder.sink.messages(),
        malformed: recorder.malformed,
        topics: recorder.topics.keys().cloned().collect(),
        files: Vec::new(),
    };
    let files = recorder.sink.finish()?;
    Ok(RecordStats { files, ..stats })
}

impl Recorder<'_> {
    fn discover(&mut self, deployment: &Deployment) -> Result<(), RecordError> {
        let names = match topic_names(deployment) {
            Ok(names) => names,
            Err(e) => {
                tracing::warn!(target: "flotilla::recorder", error = %e, "cannot list topics");
                return Ok(());
            }
        };
        for name in names {
            if self.topics.contains_key(&name) || self.refused.contains(&name) {
                continue;
            }
            if !self.config.globs.iter().any(|g| g.matches(&name)) {
                continue;
            }
            let Some(kind) = registry::lookup(&name) else {
                tracing::info!(target: "flotilla::recorder", topic = %name, "no known type: not recorded");
                self.refused.insert(name);
                continue;
            };
            let (limits, _) = (kind.declared)();
            let subscriber = match BytesSubscriber::open(&self.node, &name, limits) {
                Ok(subscriber) => subscriber,
                Err(e) => {
                    tracing::warn!(target: "flotilla::recorder", topic = %name, error = %e, "cannot subscribe: not recorded");
                    self.refused.insert(name);
                    continue;
                }
            };
            let schema = (kind.schema)(kind.schema_name).unwrap_or_else(|e| {
                // Recorded all the same, under a schema that admits any message.
                tracing::warn!(target: "flotilla::recorder", topic = %name, error = %e, "no JSON schema");
                serde_json::json!({ "title": kind.schema_name })
            });
            let channel = self.sink.add_channel(ChannelSpec {
                topic: name.clone(),
                schema_name: kind.schema_name.to_owned(),
                schema: schema.to_string().into_bytes(),
                metadata: BTreeMap::from([(
                    "flotilla.wire".to_owned(),
                    "postcard, recorded as JSON".to_owned(),
                )]),
            });
            tracing::info!(target: "flotilla::recorder", topic = %name, schema = kind.schema_name, "recording topic");
            self.topics.insert(
                name,
                Recorded {
                    subscriber,
                    kind,
                    channel,
                },
            );
        }
        Ok(())
    }

    fn drain(&mut self) -> Result<usize, RecordError> {
        let mut taken = 0;
        let names: Vec<String> = self.topics.keys().cloned().collect();
        for name in names {
            for _ in 0..BURST {
                let Some(topic) = self.topics.get(&name) else {
                    break;
                };
                let Some(bytes) = topic.subscriber.try_recv_with(|b| b.to_vec())? else {
                    break;
                };
                let (kind, channel) = (topic.kind, topic.channel);
                taken += 1;
                self.write(&name, kind, channel, &bytes)?;
            }
        }
        Ok(taken)
    }

    fn write(
        &mut self,
        topic: &str,
        kind: TopicType,
        channel: usize,
        bytes: &[u8],
    ) -> Result<(), RecordError> {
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
        self.sink
            .write(channel, log_time, publish_time, json.to_string().as_bytes())?;
        if self.config.foxglove {
            for derived in foxglove::derive::derive(topic, bytes, log_time) {
                let channel = self.derived_channel(&derived.topic, derived.schema);
                if let Some(channel) = channel {
                    self.sink.write(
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
        let channel = self.sink.add_channel(ChannelSpec {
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

fn metadata(config: &RecorderConfig, clock: &LogClock) -> Vec<Metadata> {
    let (_, base) = clock.now();
    let globs: Vec<&str> = config.globs.iter().map(TopicGlob::as_str).collect();
    let mut records = vec![
        Metadata {
            name: "flotilla".into(),
            metadata: BTreeMap::from([
                ("version".into(), config.version.clone()),
                ("host".into(), config.host.clone()),
                ("prefix".into(), config.prefix.clone()),
                ("topics".into(), globs.join(" ")),
                ("log_time_base".into(), base.name().into()),
                ("started_unix_ns".into(), unix_ns().to_string()),
            ]),
        },
        Metadata {
            name: "clock".into(),
            metadata: BTreeMap::from([
                ("host".into(), config.host.clone()),
                ("model".into(), clock.describe()),
            ]),
        },
    ];
    for path in &config.manifests {
        records.push(manifest(path));
    }
    records
}

fn manifest(path: &Path) -> Metadata {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| format!("unreadable: {e}"));
    let name = path
        .file_name()
        .map_or_else(|| "manifest".into(), |n| n.to_string_lossy().into_owned());
    Metadata {
        name: format!("manifest:{name}"),
        metadata: BTreeMap::from([
            ("path".into(), path.display().to_string()),
            ("toml".into(), text),
        ]),
    }
}
