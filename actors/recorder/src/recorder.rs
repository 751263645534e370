//! The recorder: one host's topics into a recording, until its stop flag is set.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use flotilla_transports::deployment::{DeploymentError, NodeCreateError};
use flotilla_transports::discovery::topic_names;
use flotilla_transports::{BytesSubscriber, Deployment, LocalNode};
use mcap::records::Metadata;

use crate::blackbox::{BlackBox, BlackBoxPolicy};
use crate::glob::TopicGlob;
use crate::output::Output;
use crate::registry::{self, TopicType};
use crate::sink::{RecordingSink, SinkError, SplitPolicy};
use crate::time::{unix_ns, LogClock};
use crate::writer::TopicWriter;

/// How often the host's topics are listed again for new ones (a listing reads every service's
/// static configuration: about a third of a busy recorder's CPU at once a second) ...
const DISCOVERY_PERIOD: Duration = Duration::from_secs(5);
/// ... and, while the host's actors start, more often, so their first messages are recorded.
const EARLY_DISCOVERY_PERIOD: Duration = Duration::from_millis(250);
const EARLY: Duration = Duration::from_secs(10);
/// Messages taken from one topic per pass, so one busy topic cannot starve the others.
const BURST: usize = 256;

/// Which of a host's topics a recorder reads, and how.
#[derive(Debug, Clone)]
pub struct Source {
    /// The host's name (metadata only).
    pub host: String,
    /// The host's iceoryx2 prefix.
    pub prefix: String,
    /// Topics to read; a topic is read when any glob matches it and the registry knows its
    /// type.
    pub globs: Vec<TopicGlob>,
    /// Also write the Foxglove channels derived from the poses, plans and logs.
    pub foxglove: bool,
    /// How long to sleep when no topic had a message.
    pub poll: Duration,
    /// Read the fleet's bridged topics over zenoh instead of the host's shared memory.
    pub connect: Option<Remote>,
}

/// A fleet reached over zenoh: every topic the hosts' gateways bridge out.
#[derive(Debug, Clone)]
pub struct Remote {
    /// The router's endpoint (`tcp/10.0.0.1:7447`).
    pub endpoint: String,
    /// The fleet's TLS files, when its links are secured.
    pub tls: Option<flotilla_transports::remote::LinkTls>,
}

/// What to record and where.
#[derive(Debug, Clone)]
pub struct RecorderConfig {
    /// The host and topics recorded.
    pub source: Source,
    /// The recording's first file.
    pub out: PathBuf,
    /// When to move on to the next file.
    pub split: SplitPolicy,
    /// Launch manifests to keep in the recording's metadata.
    pub manifests: Vec<PathBuf>,
    /// The binary's version, for the metadata.
    pub version: String,
    /// Keep only the last seconds in memory, and write them out when a failure begins (the
    /// black box), instead of recording everything.
    pub blackbox: Option<BlackBoxPolicy>,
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

/// What [`pump`] read off a host.
#[derive(Debug, Clone, Default)]
pub struct PumpStats {
    /// Messages written (read and derived).
    pub messages: u64,
    /// Messages that did not decode as their topic's type (skipped).
    pub malformed: u64,
    /// Topics read.
    pub topics: Vec<String>,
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
    /// The fleet's router could not be reached.
    #[error("cannot reach {endpoint}")]
    Unreachable {
        /// The endpoint dialled.
        endpoint: String,
        /// Why the session did not open.
        #[source]
        source: flotilla_transports::remote::OpenSessionError,
    },
    /// The fleet's bridged topics could not be subscribed to.
    #[error(transparent)]
    Remote(#[from] flotilla_transports::remote::RemoteError),
}

struct Recorded {
    subscriber: BytesSubscriber,
    kind: TopicType,
    channel: usize,
}

struct Recorder<'a, O> {
    source: &'a Source,
    node: LocalNode,
    writer: TopicWriter<'a, O>,
    topics: BTreeMap<String, Recorded>,
    refused: BTreeSet<String>,
}

/// Records until `stop` is set, then closes the recording with its summary.
pub fn record(config: &RecorderConfig, stop: &AtomicBool) -> Result<RecordStats, RecordError> {
    let clock = LogClock::open(&config.source.prefix);
    let metadata = metadata(config, &clock);
    let (pumped, files) = match config.blackbox {
        Some(policy) => {
            let mut blackbox = BlackBox::new(policy, &config.out, metadata);
            let pumped = pump(&config.source, &mut blackbox, stop)?;
            (pumped, blackbox.files().to_vec())
        }
        None => {
            let mut sink = RecordingSink::create(&config.out, config.split, metadata)?;
            let pumped = pump(&config.source, &mut sink, stop)?;
            (pumped, sink.finish()?)
        }
    };
    Ok(RecordStats {
        messages: pumped.messages,
        malformed: pumped.malformed,
        topics: pumped.topics,
        files,
    })
}

/// Reads `source`'s topics into `output` until `stop` is set: new topics are found as the
/// host's actors open them, every message is decoded with its topic's type and written as JSON.
pub fn pump<O: Output>(
    source: &Source,
    output: &mut O,
    stop: &AtomicBool,
) -> Result<PumpStats, RecordError> {
    let writer = TopicWriter::new(output, LogClock::open(&source.prefix), source.foxglove);
    if let Some(remote) = &source.connect {
        return crate::remote::pump_remote(source, remote, writer, stop);
    }
    let deployment = Deployment::new(&source.prefix)?;
    let node = deployment.node(&format!("recorder{}", std::process::id()))?;
    let mut recorder = Recorder {
        source,
        node,
        writer,
        topics: BTreeMap::new(),
        refused: BTreeSet::new(),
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
        let more = recorder.drain()?;
        recorder.writer.output.tick()?;
        // Sleeping after every pass that emptied the topics, not only after an idle one, takes
        // messages in batches: a steady trickle would otherwise keep the loop spinning.
        if !more {
            std::thread::sleep(source.poll);
        }
    }
    // What arrived before the stop is still written.
    recorder.drain()?;
    Ok(PumpStats {
        messages: recorder.writer.output.messages(),
        malformed: recorder.writer.malformed,
        topics: recorder.topics.keys().cloned().collect(),
    })
}

impl<O: Output> Recorder<'_, O> {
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
            if !self.source.globs.iter().any(|g| g.matches(&name)) {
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
            let channel = self.writer.add_topic(&name, kind, BTreeMap::new());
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

    /// Writes what every topic has, at most [`BURST`] each; true when a topic had more.
    fn drain(&mut self) -> Result<bool, RecordError> {
        let Self { topics, writer, .. } = self;
        let mut more = false;
        for (name, topic) in topics.iter() {
            let mut taken = 0;
            while taken < BURST {
                let Some(bytes) = topic.subscriber.try_recv_with(|b| b.to_vec())? else {
                    break;
                };
                taken += 1;
                writer.write(name, topic.kind, topic.channel, &bytes)?;
            }
            more |= taken == BURST;
        }
        Ok(more)
    }
}

fn metadata(config: &RecorderConfig, clock: &LogClock) -> Vec<Metadata> {
    let (_, base) = clock.now();
    let source = &config.source;
    let globs: Vec<&str> = source.globs.iter().map(TopicGlob::as_str).collect();
    let mut records = vec![
        Metadata {
            name: "flotilla".into(),
            metadata: BTreeMap::from([
                ("version".into(), config.version.clone()),
                ("host".into(), source.host.clone()),
                ("prefix".into(), source.prefix.clone()),
                ("topics".into(), globs.join(" ")),
                ("log_time_base".into(), base.name().into()),
                ("started_unix_ns".into(), unix_ns().to_string()),
            ]),
        },
        Metadata {
            name: "clock".into(),
            metadata: BTreeMap::from([
                ("host".into(), source.host.clone()),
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
