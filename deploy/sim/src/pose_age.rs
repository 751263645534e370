//! The age of the poses the boats use: the launcher reads each boat's own pose topic on the
//! boat's host (shared memory, whatever network namespace the host's processes are in) and, at
//! every poll (every 10 ms of wall time), takes for each boat the pool time now minus the camera
//! time of the newest pose it has: how stale the boat's view of itself is, sampled in time (a
//! burst of old poses after a stall counts once, as the boat uses only the newest). That is the
//! cameras' period, the localizer, the distributor and the link together, plus up to one poll.

use anyhow::Context as _;
use flotilla_messages::fleet::{boat_pose_topic, BoatPose};
use flotilla_transports::{Deployment, EncodedSubscriber, LocalNode};

/// Ages are kept in buckets of this width (s), up to `BUCKETS` of them (the last is "older").
const BUCKET_S: f64 = 0.005;
const BUCKETS: usize = 2000;

/// Every boat's pose subscription and the ages seen.
pub struct PoseAges {
    // The subscribers before their nodes: ports go before the node they belong to.
    subscribers: Vec<EncodedSubscriber<BoatPose>>,
    /// The newest pose time of each subscriber's boat.
    newest: Vec<Option<f64>>,
    _nodes: Vec<LocalNode>,
    histogram: Vec<u64>,
    count: u64,
}

impl PoseAges {
    /// Subscribes to the pose topic of every boat, on its host: `hosts[k]` runs `boats[k]`.
    pub fn open(hosts: &[(String, Vec<u32>)]) -> anyhow::Result<Self> {
        let mut subscribers = Vec::new();
        let mut nodes = Vec::new();
        for (host, boats) in hosts {
            let node = Deployment::new(host)?
                .node("sim-pose-age")
                .with_context(|| format!("cannot open a node on host {host}"))?;
            for &boat in boats {
                subscribers.push(EncodedSubscriber::open(&node, &boat_pose_topic(boat))?);
            }
            nodes.push(node);
        }
        Ok(Self {
            newest: vec![None; subscribers.len()],
            subscribers,
            _nodes: nodes,
            histogram: vec![0; BUCKETS],
            count: 0,
        })
    }

    /// Takes the poses that arrived and samples every boat's age at pool time `now_s`.
    pub fn poll(&mut self, now_s: f64) {
        for (subscriber, newest) in self.subscribers.iter().zip(&mut self.newest) {
            while let Ok(Some(pose)) = subscriber.next() {
                *newest = Some(newest.map_or(pose.time_s, |t: f64| t.max(pose.time_s)));
            }
            if let Some(time_s) = *newest {
                let age = (now_s - time_s).max(0.0);
                let bucket = ((age / BUCKET_S) as usize).min(BUCKETS - 1);
                self.histogram[bucket] += 1;
                self.count += 1;
            }
        }
    }

    /// The age below which `q` of the poses were (upper edge of its bucket), if any were seen.
    pub fn quantile(&self, q: f64) -> Option<f64> {
        if self.count == 0 {
            return None;
        }
        let rank = ((self.count as f64 * q).ceil() as u64).max(1);
        let mut seen = 0;
        for (bucket, n) in self.histogram.iter().enumerate() {
            seen += n;
            if seen >= rank {
                return Some((bucket + 1) as f64 * BUCKET_S);
            }
        }
        Some(BUCKETS as f64 * BUCKET_S)
    }

    /// Samples taken.
    pub fn count(&self) -> u64 {
        self.count
    }
}
