//! Feeds the dashboard from a host's telemetry over its iceoryx2 deployment: the supervisor's
//! tree reports, every actor's statistics and log records, the clock model in shared memory and,
//! on the central host of a simulation, the pool's truth and the localizer's poses. One thread per
//! host (iceoryx2 ports stay on the thread that made them), polling a few dozen times a second.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use flotilla_messages::fleet::{poses_topic, truth_topic, PoseBatch, TruthFrame};
use flotilla_runtime::telemetry::{log_topic, LogRecord};
use flotilla_runtime::topic_stats::{stats_topic, StatsReport};
use flotilla_runtime::tree_telemetry::{tree_topic, TreeReport};
use flotilla_transports::{Deployment, EncodedReceiveError, EncodedSubscriber};
use serde::de::DeserializeOwned;

use super::model::{ClockView, Fleet, MapPose};

/// How often a collector reads its topics.
const POLL: Duration = Duration::from_millis(20);
/// How often it reads the host's clock model.
const CLOCK_EVERY: Duration = Duration::from_secs(1);
/// Messages taken from one topic per poll at most, so a flood cannot starve the others.
const MAX_PER_POLL: usize = 512;

/// What a collector reads besides the telemetry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Telemetry only.
    Host,
    /// Telemetry, the pool's truth and the sensed poses (a simulation's central host).
    Central,
}

/// A running collector; stops and joins on drop.
pub struct Collector {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

/// Why a host's telemetry cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum CollectError {
    /// The host's iceoryx2 deployment cannot be opened.
    #[error("cannot open the host's deployment")]
    Deployment(#[from] flotilla_transports::deployment::DeploymentError),
    /// No iceoryx2 node for the dashboard.
    #[error("cannot open an iceoryx2 node")]
    Node(#[from] flotilla_transports::deployment::NodeCreateError),
    /// A telemetry or simulation topic cannot be opened.
    #[error("cannot open a topic")]
    Topic(#[from] flotilla_transports::OpenTopicError),
    /// The reading thread could not be started.
    #[error("cannot start the collector's thread")]
    Thread(#[source] std::io::Error),
}

impl Collector {
    /// Starts reading the telemetry of `host` (iceoryx2 prefix `prefix`) into `fleet`.
    pub fn start(
        fleet: Arc<Mutex<Fleet>>,
        host: &str,
        prefix: &str,
        role: Role,
    ) -> Result<Self, CollectError> {
        let deployment = Deployment::new(prefix)?;
        let stop = Arc::new(AtomicBool::new(false));
        let host = host.to_owned();
        let thread = {
            let stop = stop.clone();
            std::thread::Builder::new()
                .name(format!("dash-{host}"))
                .spawn(move || {
                    if let Err(e) = collect(&fleet, &deployment, &host, role, &stop) {
                        let error = flotilla_runtime::error_chain(&e);
                        tracing::warn!(host, %error, "dashboard cannot read the host's telemetry");
                    }
                })
                .map_err(CollectError::Thread)?
        };
        Ok(Self {
            stop,
            thread: Some(thread),
        })
    }
}

impl Drop for Collector {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

fn collect(
    fleet: &Mutex<Fleet>,
    deployment: &Deployment,
    host: &str,
    role: Role,
    stop: &AtomicBool,
) -> Result<(), CollectError> {
    let node = deployment.node(&format!("dashboard-{}", std::process::id()))?;
    let trees = EncodedSubscriber::open(&node, &tree_topic())?;
    let stats = EncodedSubscriber::open(&node, &stats_topic())?;
    let logs = EncodedSubscriber::open(&node, &log_topic())?;
    let sim = match role {
        Role::Central => Some((
            EncodedSubscriber::open(&node, &truth_topic())?,
            EncodedSubscriber::open(&node, &poses_topic())?,
        )),
        Role::Host => None,
    };
    let clock = flotilla_clock::FleetClock::open(deployment.prefix()).ok();
    let mut last_clock = Instant::now() - CLOCK_EVERY;
    while !stop.load(Ordering::Relaxed) {
        let tree_reports: Vec<TreeReport> = drain(&trees);
        let stat_reports: Vec<StatsReport> = drain(&stats);
        let records: Vec<LogRecord> = drain(&logs);
        let (truth, poses) = match &sim {
            Some((truth, poses)) => (latest::<TruthFrame>(truth), latest::<PoseBatch>(poses)),
            None => (None, None),
        };
        let clock_view = (last_clock.elapsed() >= CLOCK_EVERY).then(|| {
            last_clock = Instant::now();
            clock
                .as_ref()
                .and_then(|c| c.status().ok())
                .map(|s| ClockView {
                    synced: s.synced,
                    offset_ns: s.offset_ns,
                    drift_ppm: s.drift_ppm,
                    bound_ns: s.bound_ns,
                })
        });
        if let Ok(mut fleet) = fleet.lock() {
            for report in tree_reports {
                fleet.tree(report);
            }
            for report in stat_reports {
                fleet.stats(report);
            }
            for record in records {
                fleet.log(record);
            }
            if let Some(frame) = truth {
                fleet.truth(
                    frame.time_s,
                    frame.boats.iter().map(|b| (b.boat, pose(&b.pose))),
                );
                fleet.modules(frame.modules.iter().map(pose).collect());
            }
            if let Some(batch) = poses {
                fleet.sensed(batch.poses.iter().map(|p| (p.boat, pose(&p.estimate.pose))));
            }
            if let Some(view) = clock_view {
                fleet.clock(host, view);
            }
            let malformed = MALFORMED.swap(0, Ordering::Relaxed);
            for _ in 0..malformed {
                fleet.malformed();
            }
        }
        std::thread::sleep(POLL);
    }
    Ok(())
}

/// Malformed messages seen by this process's collectors since the last poll.
static MALFORMED: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

fn pose(p: &flotilla_model::Pose2) -> MapPose {
    MapPose {
        x: p.x,
        y: p.y,
        heading: p.heading,
    }
}

/// Every waiting message (up to a bound); a malformed one is counted and skipped.
fn drain<M: DeserializeOwned>(subscriber: &EncodedSubscriber<M>) -> Vec<M> {
    let mut messages = Vec::new();
    while messages.len() < MAX_PER_POLL {
        match subscriber.try_recv() {
            Ok(Some(message)) => messages.push(message),
            Ok(None) => break,
            Err(EncodedReceiveError::Malformed { .. }) => {
                MALFORMED.fetch_add(1, Ordering::Relaxed);
            }
            Err(EncodedReceiveError::Receive(e)) => {
                tracing::debug!(error = %e, "telemetry receive failed");
                break;
            }
        }
    }
    messages
}

/// The newest waiting message, older ones skipped.
fn latest<M: DeserializeOwned>(subscriber: &EncodedSubscriber<M>) -> Option<M> {
    drain(subscriber).pop()
}
