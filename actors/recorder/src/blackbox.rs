//! The black box: a host's last seconds of topics kept in memory, written to an MCAP file when
//! one of its supervisors gives up or a restart storm begins, so the moments before a failure
//! are on disk without recording every run in full.
//!
//! It watches the host's tree telemetry among the messages it keeps: an event `gave_up`, or the
//! restarts that make a storm by the one rule the dashboard also uses
//! ([`flotilla_runtime::restart_storm`]).

use std::collections::{BTreeMap, VecDeque};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use flotilla_runtime::restart_storm::{RestartWindow, STORM_WINDOW};
use flotilla_runtime::tree_telemetry::{TreeReport, TREE_TOPIC};
use mcap::records::Metadata;

use crate::output::Output;
use crate::sink::{ChannelSpec, RecordingSink, SinkError, SplitPolicy};

/// Two triggers closer than this make one file: a give-up that stops a tree reports every node.
const MIN_DUMP_GAP: Duration = Duration::from_secs(1);

/// How much the black box keeps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlackBoxPolicy {
    /// The last this-long of messages.
    pub window: Duration,
    /// At most this many bytes of messages; the oldest go first.
    pub max_bytes: usize,
}

struct Kept {
    at: Instant,
    channel: usize,
    log_time: u64,
    publish_time: u64,
    data: Vec<u8>,
}

/// A recorder output that keeps the last [`BlackBoxPolicy::window`] and writes it out when a
/// failure begins; each file is a new one beside the base name.
pub struct BlackBox {
    policy: BlackBoxPolicy,
    base: PathBuf,
    metadata: Vec<Metadata>,
    specs: Vec<ChannelSpec>,
    kept: VecDeque<Kept>,
    bytes: usize,
    tree_channel: Option<usize>,
    restarts: BTreeMap<String, RestartWindow>,
    last_dump: Option<Instant>,
    files: Vec<PathBuf>,
    messages: u64,
}

impl BlackBox {
    /// A black box whose files are `base`, then numbered beside it, each starting with
    /// `metadata` and a record of what triggered it.
    pub fn new(policy: BlackBoxPolicy, base: &Path, metadata: Vec<Metadata>) -> Self {
        Self {
            policy,
            base: base.to_owned(),
            metadata,
            specs: Vec::new(),
            kept: VecDeque::new(),
            bytes: 0,
            tree_channel: None,
            restarts: BTreeMap::new(),
            last_dump: None,
            files: Vec::new(),
            messages: 0,
        }
    }

    /// The files written so far.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    /// Forgets what is older than the window or beyond the byte budget.
    fn trim(&mut self, now: Instant) {
        while let Some(oldest) = self.kept.front() {
            let stale = now.duration_since(oldest.at) > self.policy.window;
            if !stale && self.bytes <= self.policy.max_bytes {
                break;
            }
            self.bytes -= oldest.data.len();
            self.kept.pop_front();
        }
    }

    /// What in a tree report begins a failure worth a file, as a sentence.
    fn trigger(&mut self, data: &[u8], now: Instant) -> Option<String> {
        let report: TreeReport = serde_json::from_slice(data).ok()?;
        let window = self.restarts.entry(report.host.clone()).or_default();
        let storm = window.observe(&report, now);
        let restarts = window.len();
        if let Some(event) = report.event.as_ref().filter(|e| e.kind == "gave_up") {
            let reason = event.reason.as_deref().unwrap_or("no reason given");
            return Some(format!(
                "{} on {} gave up: {reason}",
                event.name, report.host
            ));
        }
        storm.then(|| {
            format!(
                "restart storm on {}: {restarts} restarts in {} s",
                report.host,
                STORM_WINDOW.as_secs()
            )
        })
    }

    /// Writes what is kept into a new file.
    fn dump(&mut self, reason: &str) -> Result<(), SinkError> {
        if self.last_dump.is_some_and(|at| at.elapsed() < MIN_DUMP_GAP) {
            tracing::info!(target: "flotilla::recorder", reason, "black box: written moments ago, not again");
            return Ok(());
        }
        self.last_dump = Some(Instant::now());
        let mut metadata = self.metadata.clone();
        metadata.push(Metadata {
            name: "blackbox".into(),
            metadata: BTreeMap::from([
                ("reason".into(), reason.to_owned()),
                (
                    "window_s".into(),
                    self.policy.window.as_secs_f64().to_string(),
                ),
                ("messages".into(), self.kept.len().to_string()),
            ]),
        });
        let mut sink = RecordingSink::create(&self.base, SplitPolicy::default(), metadata)?;
        let mut channels: BTreeMap<usize, usize> = BTreeMap::new();
        for kept in &self.kept {
            let Some(spec) = self.specs.get(kept.channel) else {
                continue;
            };
            let channel = *channels
                .entry(kept.channel)
                .or_insert_with(|| sink.add_channel(spec.clone()));
            sink.write(channel, kept.log_time, kept.publish_time, &kept.data)?;
        }
        let files = sink.finish()?;
        tracing::warn!(target: "flotilla::recorder", reason, files = ?files, messages = self.kept.len(), "black box written");
        self.files.extend(files);
        Ok(())
    }
}

impl Output for BlackBox {
    fn add_channel(&mut self, spec: ChannelSpec) -> usize {
        if spec.topic == TREE_TOPIC {
            self.tree_channel = Some(self.specs.len());
        }
        self.specs.push(spec);
        self.specs.len() - 1
    }

    fn write(
        &mut self,
        channel: usize,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> Result<(), SinkError> {
        let now = Instant::now();
        self.kept.push_back(Kept {
            at: now,
            channel,
            log_time,
            publish_time,
            data: data.to_vec(),
        });
        self.bytes += data.len();
        self.messages += 1;
        self.trim(now);
        if self.tree_channel == Some(channel) {
            if let Some(reason) = self.trigger(data, now) {
                self.dump(&reason)?;
            }
        }
        Ok(())
    }

    fn tick(&mut self) -> Result<(), SinkError> {
        self.trim(Instant::now());
        Ok(())
    }

    fn messages(&self) -> u64 {
        self.messages
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use flotilla_runtime::tree_telemetry::{TreeEvent, TreeNode};

    /// A host's tree of one actor restarted `restarts` times, with an event of `kind`.
    fn tree_report_json(restarts: u32, kind: Option<&str>) -> Vec<u8> {
        let report = TreeReport {
            host: "h".into(),
            prefix: "h".into(),
            unix_ns: 0,
            fleet: None,
            nodes: vec![TreeNode {
                name: "ticker".into(),
                path: "root/ticker".into(),
                supervisor: false,
                state: "running".into(),
                pid: Some(1),
                restarts,
                uptime_s: None,
                last_exit: None,
            }],
            event: kind.map(|kind| TreeEvent {
                kind: kind.into(),
                name: "root".into(),
                pid: None,
                reason: Some("too many restarts".into()),
            }),
        };
        serde_json::to_vec(&report).unwrap()
    }

    fn spec(topic: &str) -> ChannelSpec {
        ChannelSpec {
            topic: topic.into(),
            schema_name: "x".into(),
            schema: b"{}".to_vec(),
            metadata: BTreeMap::new(),
        }
    }

    fn policy(window_s: u64, max_bytes: usize) -> BlackBoxPolicy {
        BlackBoxPolicy {
            window: Duration::from_secs(window_s),
            max_bytes,
        }
    }

    fn dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("blackbox-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn nothing_is_written_while_the_tree_is_healthy() {
        let dir = dir("healthy");
        let mut bb = BlackBox::new(policy(5, 1 << 20), &dir.join("bb.mcap"), Vec::new());
        let logs = bb.add_channel(spec("flotilla/telemetry/logs"));
        let tree = bb.add_channel(spec(TREE_TOPIC));
        for restarts in [0, 1, 2] {
            bb.write(logs, 1, 1, b"{}").unwrap();
            bb.write(tree, 1, 1, &tree_report_json(restarts, None))
                .unwrap();
        }
        assert!(bb.files().is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_third_restart_writes_what_was_kept_into_a_file() {
        let dir = dir("storm");
        let mut bb = BlackBox::new(policy(5, 1 << 20), &dir.join("bb.mcap"), Vec::new());
        let logs = bb.add_channel(spec("flotilla/telemetry/logs"));
        let tree = bb.add_channel(spec(TREE_TOPIC));
        for restarts in 0..=3 {
            bb.write(logs, 1, 1, b"{\"text\":\"hi\"}").unwrap();
            bb.write(tree, 1, 1, &tree_report_json(restarts, None))
                .unwrap();
        }
        assert_eq!(bb.files(), [dir.join("bb.mcap")]);
        let bytes = std::fs::read(dir.join("bb.mcap")).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        assert_eq!(summary.stats.unwrap().message_count, 8);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_give_up_writes_a_file_and_a_second_trigger_at_once_does_not() {
        let dir = dir("gaveup");
        let mut bb = BlackBox::new(policy(5, 1 << 20), &dir.join("bb.mcap"), Vec::new());
        let tree = bb.add_channel(spec(TREE_TOPIC));
        bb.write(tree, 1, 1, &tree_report_json(0, Some("gave_up")))
            .unwrap();
        bb.write(tree, 1, 1, &tree_report_json(0, Some("gave_up")))
            .unwrap();
        assert_eq!(bb.files().len(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_byte_budget_drops_the_oldest_messages() {
        let mut bb = BlackBox::new(
            policy(60, 10),
            Path::new("/nonexistent/bb.mcap"),
            Vec::new(),
        );
        let logs = bb.add_channel(spec("flotilla/telemetry/logs"));
        for _ in 0..5 {
            bb.write(logs, 1, 1, b"0123").unwrap();
        }
        assert_eq!(bb.kept.len(), 2);
        assert_eq!(bb.bytes, 8);
    }
}
