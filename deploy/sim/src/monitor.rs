//! The launcher's own view of the run: an iceoryx2 node on the central host that reads the pool's
//! truth (which no actor downstream of the cameras sees), the poses, the plans and the camera
//! frames, and keeps the figures the summary reports.
//!
//! In lock step every figure is repeatable: a repeated round (the pool sends its truth again when
//! a message was lost) is seen once, plans count from when the boats apply them, and the camera
//! frames are taken whole per capture time between the pose batches, as the localizer takes them.
//! The truth digest, a 64-bit FNV-1a hash of every truth frame's boat poses in order, tells two
//! runs apart.
//!
//! The low-pass comparison runs here: a localizer with the paper's low-pass filter ingests the same
//! camera frames as the localizer actor, and both are scored against truth at the times of the
//! actor's pose batches.

use std::collections::{BTreeMap, VecDeque};

use anyhow::Context as _;
use flotilla_boat::delay::PlanDelay;
use flotilla_control::Trajectory;
use flotilla_estimation::{Localizer, LocalizerConfig};
use flotilla_localizer::gather::{Gather, Gathered};
use flotilla_localizer::localizer::rig_calibration;
use flotilla_messages::fleet::{
    camera_topic, diagnosis_topic, plans_topic, poses_topic, progress_topic, pull_out_topic,
    truth_topic, AssemblyDiagnosis, AssemblyProgress, BoatPlan, PoseBatch, PullOut, TruthFrame,
};
use flotilla_messages::stiffness::{
    out_of_plane_topic, stiffness_command_topic, OutOfPlaneFrame, StiffnessCommand,
};
use flotilla_messages::truth::{BoatTruth, PoolEvent};
use flotilla_model::Pose2;
use flotilla_model::{paper_rig, Detection, Frame};
use flotilla_pool_sim::status::{camera_status_topic, pool_status_topic, CameraStatus, PoolStatus};
use flotilla_transports::{Deployment, EncodedPublisher, EncodedSubscriber, LocalNode};

use super::metrics::{min_separation, pose_distance, Collision, Collisions, Rmse, TruthHistory};

/// Sensed paths keep a point every this many metres.
const PATH_STEP_M: f64 = 0.03;
/// A recycled boat is not scored for this long after it was put back (pool seconds).
const RELOCATION_GRACE_S: f64 = 3.0;
/// A one-point plan farther than this from the boat sends it somewhere; it is not tracked.
const RELOCATION_M: f64 = 1.0;
/// Frames or batches queued beyond this in lock step mean some were lost.
const MAX_QUEUED: usize = 64;
const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const FNV_PRIME: u64 = 0x0100_0000_01b3;

/// FNV-1a over the bits of every truth frame's boat poses, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TruthDigest(pub u64);

impl Default for TruthDigest {
    fn default() -> Self {
        Self(FNV_OFFSET)
    }
}

impl TruthDigest {
    pub fn add(&mut self, boats: &[BoatTruth]) {
        for boat in boats {
            for value in [boat.pose.x, boat.pose.y, boat.pose.heading] {
                for byte in value.to_bits().to_le_bytes() {
                    self.0 = (self.0 ^ u64::from(byte)).wrapping_mul(FNV_PRIME);
                }
            }
        }
    }
}

/// What the launcher has seen so far.
#[derive(Debug, Default)]
pub struct Observed {
    /// Pool time of the latest truth frame.
    pub time_s: f64,
    /// Truth frames seen, and the digest of their poses.
    pub truth_frames: u64,
    pub truth_digest: TruthDigest,
    /// The first truth frame at which the scenario's goal was reached: its time, and the digest
    /// of the frames up to it.
    pub completed: Option<(f64, TruthDigest)>,
    /// The pool's latest status.
    pub pool: Option<PoolStatus>,
    /// Detections each camera lost to shadows, by camera.
    pub occluded: BTreeMap<u32, u64>,
    /// Time of the latest pose batch scored.
    pub scored_to_s: f64,
    pub truth: Vec<BoatTruth>,
    /// Passive modules recycled into the structure, by module id.
    pub modules: Vec<Pose2>,
    /// The coordinator's latest progress report and diagnosis, if a coordinator runs.
    pub progress: Option<AssemblyProgress>,
    pub diagnosis: Option<AssemblyDiagnosis>,
    /// Each boat's latest plan.
    pub plans: BTreeMap<u32, Trajectory>,
    pub collisions: usize,
    /// Contacts slower than a collision (see `metrics::Collisions`).
    pub touches: usize,
    pub min_separation_m: Option<f64>,
    pub max_tracking_error_m: f64,
    pub kalman: Rmse,
    pub low_pass: Rmse,
    /// Each boat's sensed (localizer) paths: a new one begins where a recycled boat was put back.
    pub sensed: BTreeMap<u32, Vec<Vec<(f64, f64)>>>,
    /// The collisions, in the order they happened.
    pub collision_log: Vec<Collision>,
    /// The pool's out-of-plane motion and stiffness changes, when it models waves.
    pub stiffness: super::stiffness20::StiffnessTrace,
}

impl Observed {
    fn add_plan(&mut self, plan: BoatPlan) {
        match Trajectory::new(plan.trajectory) {
            Ok(trajectory) => {
                self.plans.insert(plan.boat, trajectory);
            }
            Err(e) => tracing::warn!(boat = plan.boat, error = %e, "unusable plan"),
        }
    }

    /// The pool has reached the run's simulated time limit (`flotilla sim --sim-seconds`) and,
    /// in lock step, the last frame's pose batch has been scored (so every run scores as many).
    pub fn pool_ended(&self) -> bool {
        let Some(pool) = self.pool else {
            return false;
        };
        self.truth_frames > 0
            && pool.until_s.is_some_and(|until| self.time_s >= until)
            && (!pool.lockstep || self.scored_to_s >= self.time_s)
    }

    /// Detections the cameras lost to shadows.
    pub fn occluded_detections(&self) -> u64 {
        self.occluded.values().sum()
    }

    /// The truth digest up to the first frame the goal was reached at (a lock-step run ends
    /// some rounds after it, as the launcher's polls fall), else over every frame; hex.
    pub fn truth_digest_hex(&self) -> String {
        format!(
            "{:016x}",
            self.completed.map_or(self.truth_digest, |(_, d)| d).0
        )
    }

    /// The pool ran in lock step.
    pub fn lockstep(&self) -> bool {
        self.pool.is_some_and(|p| p.lockstep)
    }

    /// Rounds the lock-step pool stepped a silent boat with its jets off.
    pub fn lockstep_stalls(&self) -> u64 {
        self.pool.map_or(0, |p| p.stalls)
    }
}

/// Where a lock-step monitor is: the capture time the low-pass filter took last, the time of the
/// last batch scored and of the last queued.
#[derive(Debug)]
struct LockstepOrder {
    ingested_s: f64,
    scored_s: f64,
    queued_batch_s: f64,
}

pub struct Monitor {
    truth: EncodedSubscriber<TruthFrame>,
    poses: EncodedSubscriber<PoseBatch>,
    plans: EncodedSubscriber<BoatPlan>,
    progress: EncodedSubscriber<AssemblyProgress>,
    diagnosis: EncodedSubscriber<AssemblyDiagnosis>,
    pool: EncodedSubscriber<PoolStatus>,
    pull_outs: EncodedPublisher<PullOut>,
    out_of_plane: EncodedSubscriber<OutOfPlaneFrame>,
    stiffness: EncodedPublisher<StiffnessCommand>,
    cameras: Vec<EncodedSubscriber<Frame>>,
    camera_status: Vec<EncodedSubscriber<CameraStatus>>,
    /// Lock step: plans not yet applied, frames and batches waiting for their turn.
    plan_delay: PlanDelay,
    gather: Gather,
    frame_sets: VecDeque<(f64, Vec<Frame>)>,
    batches: VecDeque<PoseBatch>,
    order: LockstepOrder,
    low_pass: Localizer,
    history: TruthHistory,
    collisions: Collisions,
    /// Recycled boats and the pool time until which they are not scored.
    relocated_until: BTreeMap<u32, f64>,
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
        let camera_status = paper_rig(false)
            .iter()
            .map(|p| EncodedSubscriber::open(&node, &camera_status_topic(p.id)))
            .collect::<Result<_, _>>()?;
        Ok(Self {
            truth: EncodedSubscriber::open(&node, &truth_topic())?,
            poses: EncodedSubscriber::open(&node, &poses_topic())?,
            plans: EncodedSubscriber::open(&node, &plans_topic())?,
            progress: EncodedSubscriber::open(&node, &progress_topic())?,
            diagnosis: EncodedSubscriber::open(&node, &diagnosis_topic())?,
            pool: EncodedSubscriber::open(&node, &pool_status_topic())?,
            pull_outs: EncodedPublisher::open(&node, &pull_out_topic())?,
            out_of_plane: EncodedSubscriber::open(&node, &out_of_plane_topic())?,
            stiffness: EncodedPublisher::open(&node, &stiffness_command_topic())?,
            cameras,
            camera_status,
            plan_delay: PlanDelay::new(),
            gather: Gather::new(paper_rig(false).iter().map(|p| p.id).collect()),
            frame_sets: VecDeque::new(),
            batches: VecDeque::new(),
            order: LockstepOrder {
                ingested_s: f64::NEG_INFINITY,
                scored_s: f64::NEG_INFINITY,
                queued_batch_s: f64::NEG_INFINITY,
            },
            low_pass: Localizer::new(rig_calibration(), LocalizerConfig::low_pass())?,
            history: TruthHistory::new(2.0),
            collisions: Collisions::default(),
            relocated_until: BTreeMap::new(),
            observed: Observed::default(),
            _node: node,
        })
    }

    /// Asks the pool to take a module out of the structure (`--pull`).
    pub fn pull_out(&mut self, request: &PullOut) {
        match self.pull_outs.send(request) {
            Ok(()) => tracing::info!(x = request.at.x, y = request.at.y, "pull-out requested"),
            Err(e) => tracing::warn!(error = ?e, "pull-out request not sent"),
        }
    }

    /// Commands a stiffness map, as `flotilla stiffness set` does through the control plane.
    pub fn command_stiffness(&mut self, command: &StiffnessCommand) {
        match self.stiffness.send(command) {
            Ok(()) => {
                self.observed
                    .stiffness
                    .commanded(self.observed.time_s, command);
                tracing::info!(time_s = self.observed.time_s, uniform = ?command.uniform, "stiffness commanded")
            }
            Err(e) => tracing::warn!(error = ?e, "stiffness command not sent"),
        }
    }

    /// Takes everything that arrived since the last poll.
    pub fn poll(&mut self, complete: &dyn Fn(&Observed) -> bool) {
        while let Some(frame) = take(&self.out_of_plane) {
            self.observed.stiffness.frame(&frame);
        }
        // The pool's status first: it says whether the run is in lock step.
        while let Some(status) = take(&self.pool) {
            self.observed.pool = Some(status);
        }
        let lockstep = self.observed.pool.map(|p| p.lockstep);
        for camera in &self.camera_status {
            while let Some(status) = take(camera) {
                self.observed
                    .occluded
                    .insert(status.camera, status.occluded);
            }
        }
        // Plans before truth: in lock step a plan counts from the time the boats apply it.
        while let Some(plan) = take(&self.plans) {
            if lockstep == Some(true) {
                self.plan_delay.push(plan);
            } else {
                self.observed.add_plan(plan);
            }
        }
        while let Some(frame) = take(&self.truth) {
            let repeat = self.observed.truth_frames > 0 && frame.time_s <= self.observed.time_s;
            if !repeat {
                for plan in self.plan_delay.due(frame.time_s) {
                    self.observed.add_plan(plan);
                }
                self.on_truth(frame);
                if self.observed.completed.is_none() && complete(&self.observed) {
                    self.observed.completed =
                        Some((self.observed.time_s, self.observed.truth_digest));
                }
            }
        }
        while let Some(progress) = take(&self.progress) {
            self.observed.progress = Some(progress);
        }
        while let Some(diagnosis) = take(&self.diagnosis) {
            self.observed.diagnosis = Some(diagnosis);
        }
        match lockstep {
            // Frames and batches wait for the pool to say how to take them.
            None => {}
            Some(false) => {
                // Frames before poses: the frames a batch was made from arrived before it.
                for camera in &self.cameras {
                    while let Some(frame) = take(camera) {
                        ingest(&mut self.low_pass, &frame.detections);
                    }
                }
                while let Some(batch) = take(&self.poses) {
                    self.on_poses(&batch);
                }
            }
            Some(true) => self.poll_in_lockstep(),
        }
    }

    /// Lock step: the low-pass filter takes each capture time's frames whole, in camera order,
    /// and each batch is scored after the frames of its time and before any later ones, as the
    /// localizer actor does, however late this poll comes.
    fn poll_in_lockstep(&mut self) {
        for camera in &self.cameras {
            while let Some(frame) = take(camera) {
                if let Gathered::Complete { time_s, frames } = self.gather.push(frame) {
                    self.frame_sets.push_back((time_s, frames));
                }
            }
        }
        while let Some(batch) = take(&self.poses) {
            if self.order.queued_batch_s < batch.time_s {
                self.order.queued_batch_s = batch.time_s;
                self.batches.push_back(batch);
            }
        }
        let lost = self.batches.len() > MAX_QUEUED || self.frame_sets.len() > MAX_QUEUED;
        if lost {
            tracing::warn!("frames or pose batches missing: scoring out of lock-step order");
        }
        loop {
            let scorable = self.batches.front().is_some_and(|b| {
                lost || (b.time_s <= self.order.ingested_s && b.time_s <= self.observed.time_s)
            });
            if scorable {
                if let Some(batch) = self.batches.pop_front() {
                    self.order.scored_s = batch.time_s;
                    self.on_poses(&batch);
                }
                continue;
            }
            let ingestible = lost || self.order.ingested_s <= self.order.scored_s;
            match self.frame_sets.pop_front().filter(|_| ingestible) {
                Some((time_s, frames)) => {
                    self.order.ingested_s = time_s;
                    for frame in &frames {
                        ingest(&mut self.low_pass, &frame.detections);
                    }
                }
                None => break,
            }
        }
    }

    fn on_truth(&mut self, frame: TruthFrame) {
        let observed = &mut self.observed;
        observed.time_s = frame.time_s;
        observed.truth_frames += 1;
        observed.truth_digest.add(&frame.boats);
        self.collisions.observe(frame.time_s, &frame.events);
        observed.collisions = self.collisions.count();
        observed.collision_log = self.collisions.log();
        for event in &frame.events {
            if let PoolEvent::Recycled { boat, .. } = *event {
                // Put back by hand: its estimate lags until the localizer takes it up again.
                self.relocated_until
                    .insert(boat, frame.time_s + RELOCATION_GRACE_S);
                observed.sensed.entry(boat).or_default().push(Vec::new());
            }
        }
        observed.touches = self.collisions.touches();
        if let Some(least) = min_separation(&frame.boats) {
            observed.min_separation_m =
                Some(observed.min_separation_m.map_or(least, |m| m.min(least)));
        }
        for truth in &frame.boats {
            if let Some(plan) = observed.plans.get(&truth.boat) {
                let reference = plan.sample(frame.time_s).pose;
                let error = pose_distance(&truth.pose, (reference.x, reference.y));
                // A far station point is somewhere to go (a recycled boat's home), not a
                // trajectory to track.
                let relocation = plan.waypoints().len() == 1 && error > RELOCATION_M;
                if !relocation {
                    observed.max_tracking_error_m = observed.max_tracking_error_m.max(error);
                }
            }
        }
        observed.truth = frame.boats.clone();
        observed.modules = frame.modules;
        self.history.push(frame.time_s, frame.boats);
    }

    fn on_poses(&mut self, batch: &PoseBatch) {
        self.observed.scored_to_s = batch.time_s;
        for pose in &batch.poses {
            if self
                .relocated_until
                .get(&pose.boat)
                .is_some_and(|&until| batch.time_s < until)
            {
                continue;
            }
            let estimate = &pose.estimate.pose;
            let Some(truth) = self.history.position_at(pose.boat, batch.time_s) else {
                continue;
            };
            self.observed.kalman.add(pose_distance(estimate, truth));
            if let Some(low_pass) = self.low_pass.pose_at(pose.boat, batch.time_s) {
                self.observed
                    .low_pass
                    .add(pose_distance(&low_pass.estimate.pose, truth));
            }
            let paths = self.observed.sensed.entry(pose.boat).or_default();
            if paths.is_empty() {
                paths.push(Vec::new());
            }
            let Some(path) = paths.last_mut() else {
                continue;
            };
            if path
                .last()
                .is_none_or(|&last| pose_distance(estimate, last) >= PATH_STEP_M)
            {
                path.push((estimate.x, estimate.y));
            }
        }
    }
}

fn ingest(low_pass: &mut Localizer, detections: &[Detection]) {
    for detection in detections {
        // A detection the low-pass filter cannot use is one the actor drops too.
        let _ = low_pass.ingest(detection);
    }
}

fn take<M: serde::de::DeserializeOwned>(subscriber: &EncodedSubscriber<M>) -> Option<M> {
    subscriber.next().unwrap_or_else(|e| {
        tracing::warn!(topic = subscriber.topic(), error = %e, "cannot receive");
        None
    })
}

#[cfg(test)]
mod tests {
    use flotilla_model::Twist2;

    use super::*;

    fn boat_at(boat: u32, x: f64) -> BoatTruth {
        BoatTruth {
            boat,
            time_s: 0.0,
            pose: Pose2::new(x, 0.0, 0.0),
            velocity: Twist2::default(),
        }
    }

    #[test]
    fn the_digest_changes_with_any_bit_of_any_pose_and_with_their_order() {
        let digest = |boats: &[BoatTruth]| {
            let mut digest = TruthDigest::default();
            digest.add(boats);
            digest
        };
        let frame = [boat_at(0, 1.0), boat_at(1, 2.0)];
        assert_eq!(digest(&frame), digest(&frame));
        let nudged = [
            boat_at(0, 1.0),
            boat_at(1, f64::from_bits(2.0f64.to_bits() + 1)),
        ];
        assert_ne!(digest(&frame), digest(&nudged));
        assert_ne!(digest(&frame), digest(&[frame[1], frame[0]]));
    }
}
