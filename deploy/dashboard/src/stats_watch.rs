//! What `flotilla topic` and `flotilla top` read: the actors' own statistics reports on a local
//! host's telemetry (`flotilla/telemetry/stats`), never the topics' payloads.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use anyhow::{bail, Context as _};
use flotilla_runtime::topic_stats::{stats_topic, Direction, StatsReport, TopicStat};
use flotilla_transports::{Deployment, EncodedSubscriber, LocalNode};

/// Which local host's telemetry to read.
#[derive(Debug, Clone, clap::Args)]
pub struct HostChoice {
    /// The host (a tree running on this computer); without it, the one tree running here.
    #[arg(long)]
    pub host: Option<String>,
    /// Read the iceoryx2 deployment with this prefix directly, without asking a tree.
    #[arg(long, conflicts_with = "host")]
    pub prefix: Option<String>,
}

impl HostChoice {
    /// `(host, prefix)` of the chosen tree.
    pub fn resolve(&self) -> anyhow::Result<(String, String)> {
        if let Some(prefix) = &self.prefix {
            return Ok((prefix.clone(), prefix.clone()));
        }
        if let Some(host) = &self.host {
            let prefix = crate::discover::prefix_of(host).with_context(|| {
                format!("host {host} has no tree answering on this computer (is `flotilla up` running?)")
            })?;
            return Ok((host.clone(), prefix));
        }
        let mut trees = crate::discover::local_trees();
        match trees.len() {
            0 => bail!("no tree is running on this computer (start one with `flotilla up MANIFEST`, or give --prefix)"),
            1 => Ok(trees.remove(0)),
            _ => bail!(
                "several trees are running here ({}); choose one with --host",
                trees.iter().map(|(h, _)| h.as_str()).collect::<Vec<_>>().join(", ")
            ),
        }
    }
}

/// The latest statistics report of every actor of one host.
pub struct StatsWatch {
    subscriber: EncodedSubscriber<StatsReport>,
    /// Latest report per actor.
    pub latest: BTreeMap<String, StatsReport>,
    _node: LocalNode,
}

impl StatsWatch {
    /// Subscribes to the statistics of the deployment `prefix`.
    pub fn open(prefix: &str) -> anyhow::Result<Self> {
        let deployment = Deployment::new(prefix)?;
        let node = deployment
            .node(&format!("stats-watch-{}", std::process::id()))
            .context("cannot create an iceoryx2 node")?;
        Ok(Self {
            subscriber: EncodedSubscriber::open(&node, &stats_topic())?,
            latest: BTreeMap::new(),
            _node: node,
        })
    }

    /// Takes every waiting report; returns how many came.
    pub fn poll(&mut self) -> usize {
        let mut taken = 0;
        loop {
            match self.subscriber.next() {
                Ok(Some(report)) => {
                    taken += 1;
                    self.latest.insert(report.actor.clone(), report);
                }
                Ok(None) => return taken,
                Err(e) => {
                    tracing::debug!(error = %e, "statistics receive failed");
                    return taken;
                }
            }
        }
    }

    /// Reads for `period` (polling every 20 ms).
    pub fn gather(&mut self, period: Duration) {
        let until = Instant::now() + period;
        while Instant::now() < until {
            self.poll();
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Every (actor, stat) of `topic`.
    pub fn topic<'a>(&'a self, topic: &'a str) -> impl Iterator<Item = (&'a str, &'a TopicStat)> {
        self.latest.iter().flat_map(move |(actor, report)| {
            report
                .topics
                .iter()
                .filter(move |stat| stat.topic == topic)
                .map(move |stat| (actor.as_str(), stat))
        })
    }

    /// The topic's rate and bandwidth as its publishers measure them (its readers' when no
    /// publisher reports): `(rate_hz, bytes_per_s, publishers)`.
    pub fn rate(&self, topic: &str) -> Option<(f64, f64, usize)> {
        let publishers: Vec<&TopicStat> = self
            .topic(topic)
            .filter(|(_, s)| s.direction == Direction::Publish)
            .map(|(_, s)| s)
            .collect();
        if !publishers.is_empty() {
            return Some((
                publishers.iter().map(|s| s.rate_hz).sum(),
                publishers.iter().map(|s| s.bytes_per_s).sum(),
                publishers.len(),
            ));
        }
        self.topic(topic)
            .map(|(_, s)| (s.rate_hz, s.bytes_per_s, 0))
            .reduce(|a, b| if b.0 > a.0 { b } else { a })
    }
}
