//! The launcher's own view of the run: an iceoryx2 node on the central host that reads the pool's
//! truth (which no actor downstream of the cameras sees), the poses, the plans and the camera
//! frames, and keeps the figures the summary reports.
//!
//! The low-pass comparison runs here: a localizer with the paper's low-pass filter ingests the same
//! camera frames as the localizer actor, and both are scored against truth at the times of the
//! actor's pose batches.

use std::collections::BTreeMap;

use anyhow::Context as _;
use flotilla_control::Trajectory;
use flotilla_estimation::{Localizer, LocalizerConfig};
use flotilla_localizer::localizer::rig_calibration;
use flotilla_messages::fleet::{
    camera_topic, plans_topic, poses_topic, truth_topic, BoatPlan, PoseBatch, TruthFrame,
};
use flotilla_physics::camera::{paper_rig, Frame};
use flotilla_physics::GroundTruth;
use flotilla_transports::{Deployment, EncodedSubscriber, LocalNode};

use super::metrics::{distance, min_separation, Collisions, Rmse, TruthHistory};

/// Sensed paths keep a point every this many metres.
const PATH_STEP_M: f64 = 0.03;

/// What the launcher has seen so far.
#[derive(Debug, Default)]
pub struct Observed {
    /// Pool time of the latest truth frame.
    pub time_s: f64,
    pub truth: Vec<GroundTruth>,
    /// Each boat's latest plan.
    pub plans: BTreeMap<u32, Trajectory>,
    pub collisions: usize,
    pub min_separation_m: Option<f64>,
    pub max_tracking_error_m: f64,
    pub kalman: Rmse,
    pub low_pass: Rmse,
    /// Each boat's sensed (localizer) path.
    pub sensed: BTreeMap<u32, Vec<(f64, f64)>>,
}

pub struct Monitor {
    truth: EncodedSubscriber<TruthFrame>,
    poses: EncodedSubscriber<PoseBatch>,
    plans: EncodedSubscriber<BoatPlan>,
    cameras: Vec<EncodedSubscriber<Frame>>,
    low_pass: Localizer,
    history: TruthHistory,
    collisions: Collisions,
    pub observed: Observed,
    // Dropped last: the ports above belong to it.
    _node: LocalNode,
}

impl Monitor {
    /// Opens the launcher's ports on `deployment` (before the trees start, so no plan is missed).
    pub fn open(deployment: &Deployment) -> anyhow::Result<Self> {
        let node = deployment
            .node("sim-monitor")
            .context("cannot create the launcher's iceoryx2 node")?;
        let cameras = paper_rig(false)
            .iter()
            .map(|p| EncodedSubscriber::open(&node, &camera_topic(p.id)))
            .collect::<Result<_, _>>()?;
        Ok(Self {
            truth: EncodedSubscriber::open(&node, &truth_topic())?,
            poses: EncodedSubscriber::open(&node, &poses_topic())?,
            plans: EncodedSubscriber::open(&node, &plans_topic())?,
            cameras,
            low_pass: Localizer::new(rig_calibration(), LocalizerConfig::low_pass())?,
            history: TruthHistory::new(2.0),
            collisions: Collisions::default(),
            observed: Observed::default(),
            _node: node,
        })
    }

    /// Takes everything that arrived since the last poll.
    pub fn poll(&mut self) {
        while let Some(frame) = take(&self.truth) {
            self.on_truth(frame);
        }
        while let Some(plan) = take(&self.plans) {
            match Trajectory::new(plan.trajectory) {
                Ok(trajectory) => {
                    self.observed.plans.insert(plan.boat, trajectory);
                }
                Err(e) => tracing::warn!(boat = plan.boat, error = %e, "unusable plan"),
            }
        }
        // Frames before poses: the frames a batch was made from arrived before it.
        for camera in &self.cameras {
            while let Some(frame) = take(camera) {
                for detection in &frame.detections {
                    // A detection the low-pass filter cannot use is one the actor drops too.
                    let _ = self.low_pass.ingest(detection);
                }
            }
        }
        while let Some(batch) = take(&self.poses) {
            self.on_poses(&batch);
        }
    }

    fn on_truth(&mut self, frame: TruthFrame) {
        let observed = &mut self.observed;
        observed.time_s = frame.time_s;
        self.collisions.observe(&frame.events);
        observed.collisions = self.collisions.count();
        if let Some(least) = min_separation(&frame.boats) {
            observed.min_separation_m =
                Some(observed.min_separation_m.map_or(least, |m| m.min(least)));
        }
        for truth in &frame.boats {
            if let Some(plan) = observed.plans.get(&truth.boat) {
                let reference = plan.sample(frame.time_s).pose;
                let error = distance(&truth.pose, (reference.x, reference.y));
                observed.max_tracking_error_m = observed.max_tracking_error_m.max(error);
            }
        }
        observed.truth = frame.boats.clone();
        self.history.push(frame.time_s, frame.boats);
    }

    fn on_poses(&mut self, batch: &PoseBatch) {
        for pose in &batch.poses {
            let estimate = &pose.estimate.pose;
            let Some(truth) = self.history.position_at(pose.boat, batch.time_s) else {
                continue;
            };
            self.observed.kalman.add(distance(estimate, truth));
            if let Some(low_pass) = self.low_pass.pose_at(pose.boat, batch.time_s) {
                self.observed
                    .low_pass
                    .add(distance(&low_pass.estimate.pose, truth));
            }
            let path = self.observed.sensed.entry(pose.boat).or_default();
            if path
                .last()
                .is_none_or(|&last| distance(estimate, last) >= PATH_STEP_M)
            {
                path.push((estimate.x, estimate.y));
            }
        }
    }
}

fn take<M: serde::de::DeserializeOwned>(subscriber: &EncodedSubscriber<M>) -> Option<M> {
    subscriber.next().unwrap_or_else(|e| {
        tracing::warn!(topic = subscriber.topic(), error = %e, "cannot receive");
        None
    })
}
