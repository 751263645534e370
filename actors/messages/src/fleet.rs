//! The simulated pool's and the fleet's data flow:
//!
//! ```text
//! pool ──truth──▶ cameras ──frames──▶ localizer ──poses──▶ distributor ──boat/N/pose──▶ boat N
//! coordinator ──plans──▶ distributor ──boat/N/plan──▶ boat N ──boat/N/actuation──▶ pool
//! ```
//!
//! Times are simulation seconds (`time_s`), the pool's clock: in the pool the pool's time is the
//! fleet time base.

use flotilla_model::{BoatCommand, Frame, Pose2, Waypoint, WorldPose};
use flotilla_transports::EncodedTopic;
use serde::{Deserialize, Serialize};

use crate::topics;
use crate::truth::{BoatTruth, PoolEvent};

/// Ground truth of every hull, for the cameras only (pool host).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthFrame {
    /// Simulation time of the frame (s).
    pub time_s: f64,
    /// The true state of every boat's hull.
    pub boats: Vec<BoatTruth>,
    /// What happened during the steps since the previous frame (docks, contacts).
    pub events: Vec<PoolEvent>,
    /// Passive modules (recycled into the structure), by module id. They carry no fiducial the
    /// localizer tracks; the launcher judges the structure with them.
    pub modules: Vec<Pose2>,
}

/// The pool's ground truth (pool → cameras).
pub fn truth_topic() -> EncodedTopic<TruthFrame> {
    topics::TRUTH.encoded()
}

/// One camera's detections, in the camera's own frame.
pub fn camera_topic(camera: u32) -> EncodedTopic<Frame> {
    topics::CAMERA_FRAME.encoded_for(camera)
}

/// Every boat's estimated world pose, at the camera rate (localizer → distributor, coordinator).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseBatch {
    /// Simulation time of the camera frames the poses come from (s).
    pub time_s: f64,
    /// Every boat's estimated world pose.
    pub poses: Vec<WorldPose>,
}

/// Every boat's estimated world pose (localizer → distributor, coordinator).
pub fn poses_topic() -> EncodedTopic<PoseBatch> {
    topics::POSES.encoded()
}

/// What one boat is to do: follow `trajectory` (one waypoint = hold station) with its docking
/// mechanism set as `mechanism`. A newer `seq` replaces an older plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoatPlan {
    /// The boat the plan is for.
    pub boat: u32,
    /// Sequence number of the plan: a newer plan has a greater one.
    pub seq: u64,
    /// Fleet time at which the coordinator issued the plan (s).
    pub issued_s: f64,
    /// The trajectory to follow, in time order; a single waypoint holds station there.
    pub trajectory: Vec<Waypoint>,
    /// How to set the boat's hooks and winches while it follows the trajectory.
    pub mechanism: flotilla_model::MechanismCommand,
}

/// Every plan the coordinator issues (coordinator → distributor).
pub fn plans_topic() -> EncodedTopic<BoatPlan> {
    topics::PLANS.encoded()
}

/// One boat's own estimated pose (distributor → that boat, across the link).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoatPose {
    /// Simulation time of the camera frames the pose comes from (s).
    pub time_s: f64,
    /// The boat's estimated world pose.
    pub pose: WorldPose,
}

/// One boat's own estimated pose (distributor → that boat, across the link).
pub fn boat_pose_topic(boat: u32) -> EncodedTopic<BoatPose> {
    topics::BOAT_POSE.encoded_for(boat)
}

/// One boat's plan (distributor → that boat, across the link).
pub fn boat_plan_topic(boat: u32) -> EncodedTopic<BoatPlan> {
    topics::BOAT_PLAN.encoded_for(boat)
}

/// A boat's thrusters, hooks and winches (boat → pool through its hardware interface).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoatActuation {
    /// The boat that sends it.
    pub boat: u32,
    /// Fleet time of the control step that produced it (s).
    pub time_s: f64,
    /// The jets' thrusts and the docking mechanism's setting.
    pub command: BoatCommand,
}

/// One boat's actuation (that boat → pool).
pub fn boat_actuation_topic(boat: u32) -> EncodedTopic<BoatActuation> {
    topics::BOAT_ACTUATION.encoded_for(boat)
}

/// The operator's hands in the paper's bridge experiment (VIII-3): docked motile boat `boat`,
/// floating at `at`, is replaced there by a passive module that keeps its connections, and the
/// boat itself is put back at `to` with its connectors released (coordinator → pool).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Recycle {
    /// The docked motile boat to replace.
    pub boat: u32,
    /// Fleet time of the request: in lock step the pool performs it [`RECYCLE_DELAY_S`] later,
    /// whenever it arrived.
    pub issued_s: f64,
    /// Where the boat floats, docked: the passive module takes this pose.
    pub at: Pose2,
    /// Where the boat is put back, free of the structure.
    pub to: Pose2,
}

/// Pool seconds from a recycle request to its effect in lock step: longer than any delivery
/// takes in rounds, so the run does not depend on how fast it came.
pub const RECYCLE_DELAY_S: f64 = 1.0;

/// The pool swaps a boat only while it floats within this distance of the request's `at`, so a
/// request repeated until the swap is seen does it once.
pub const RECYCLE_REACH_M: f64 = 0.1;

/// Recycle requests (coordinator → pool).
pub fn recycle_topic() -> EncodedTopic<Recycle> {
    topics::RECYCLE.encoded()
}

/// An operator's hand, as a fault to recover from: the boat or passive module floating within
/// [`RECYCLE_REACH_M`] of `at` is taken out of the structure; a module leaves the pool, a boat
/// is put at `to` (launcher → pool).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PullOut {
    /// Where the boat or module to take out floats.
    pub at: Pose2,
    /// Where a boat taken out is put back (a module leaves the pool instead).
    pub to: Pose2,
}

/// Pull-out faults (launcher → pool).
pub fn pull_out_topic() -> EncodedTopic<PullOut> {
    topics::PULL_OUT.encoded()
}

/// The coordinator has acted on the pose batch of `time_s`: its plans and recycle requests for
/// that round are sent (coordinator → lock-step pool). A lock-step pool steps past a round only
/// then, so the plans of a round never depend on how fast the coordinator ran.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Planned {
    /// Simulation time of the pose batch the coordinator has acted on (s).
    pub time_s: f64,
}

/// The coordinator's word that a round is acted on (coordinator → lock-step pool).
pub fn planned_topic() -> EncodedTopic<Planned> {
    topics::PLANNED.encoded()
}

/// How far the assembly has come (coordinator → launcher, dashboard). `done` once every site is
/// filled.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct AssemblyProgress {
    /// Dock sites in the blueprint.
    pub sites: u32,
    /// Sites the coordinator holds filled.
    pub filled: u32,
    /// Docking attempts judged so far.
    pub dock_attempts: u64,
    /// Docking attempts judged failed so far.
    pub dock_failures: u64,
    /// Filled sites found empty in the world since, and fills of such sites.
    pub sites_lost: u64,
    /// Sites filled again after being found empty.
    pub refills: u64,
    /// Every site is filled: the assembly is complete.
    pub done: bool,
}

/// The assembly's progress (coordinator → launcher, dashboard).
pub fn progress_topic() -> EncodedTopic<AssemblyProgress> {
    topics::PROGRESS.encoded()
}

/// Why an open site has no module yet, as the coordinator sees it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum SiteWait {
    /// Boat `boat` is docking there: its `attempt`, in `stage` for `for_s` seconds.
    Docking {
        /// The boat that docks.
        boat: u32,
        /// Which attempt at this site it is (0 is the first).
        attempt: u32,
        /// The docking routine's current stage, as its debug name.
        stage: String,
        /// Time spent in that stage so far (s).
        for_s: f64,
    },
    /// Boat `boat` is on its way, `distance_m` from the site's target point.
    OnItsWay {
        /// The boat sent to the site.
        boat: u32,
        /// Its distance from the site's target point (m).
        distance_m: f64,
    },
    /// No boat is free: the others are docked, returning home or not seen by the cameras.
    NoFreeBoat {
        /// Boats docked in the structure.
        docked: u32,
        /// Boats returning home.
        returning: u32,
        /// Boats the cameras do not see.
        unseen: u32,
    },
    /// The site's target point lies inside the structure's clearance, or in water no boat can
    /// reach from open water: no boat can be sent.
    TargetBlocked {
        /// World x of the target point (m).
        x: f64,
        /// World y of the target point (m).
        y: f64,
    },
    /// Its target is within the safety distance of open site `site`'s, which goes first.
    TargetCrowded {
        /// The open site whose target point is too near.
        site: u32,
    },
    /// `free` boats are free, but REPLAN sent none here: held back by the safety subset, or
    /// no collision-free schedule was found.
    NotPlanned {
        /// Boats free to be sent.
        free: u32,
    },
}

impl std::fmt::Display for SiteWait {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SiteWait::Docking {
                boat,
                attempt,
                stage,
                for_s,
            } => write!(
                f,
                "boat {boat} docking (attempt {attempt}, {stage} for {for_s:.0} s)"
            ),
            SiteWait::OnItsWay { boat, distance_m } => {
                write!(
                    f,
                    "boat {boat} on its way, {distance_m:.2} m from the target point"
                )
            }
            SiteWait::NoFreeBoat {
                docked,
                returning,
                unseen,
            } => write!(
                f,
                "no free boat ({docked} docked, {returning} returning home, {unseen} not seen)"
            ),
            SiteWait::TargetBlocked { x, y } => write!(
                f,
                "target point ({x:.2}, {y:.2}) is inside the structure's clearance or cut off from open water: no path"
            ),
            SiteWait::TargetCrowded { site } => write!(
                f,
                "target point within the safety distance of open site {site}'s, which goes first"
            ),
            SiteWait::NotPlanned { free } => write!(
                f,
                "{free} free boats, none sent: held by the safety subset or no schedule found"
            ),
        }
    }
}

/// One open site and why it waits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OpenSite {
    /// The open site.
    pub site: u32,
    /// Why it has no module yet.
    pub wait: SiteWait,
}

/// The coordinator's account of the assembly, for a run that stops making progress to say why
/// (coordinator → launcher, dashboard).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AssemblyDiagnosis {
    /// Fleet time of the account (s).
    pub time_s: f64,
    /// The sites the coordinator holds filled.
    pub filled: Vec<u32>,
    /// Every open (active) site.
    pub open: Vec<OpenSite>,
    /// Sites whose predecessors are all filled but that cannot open: `(site, other)`, the
    /// docking lane of one crosses the other's, which is open.
    pub lanes_crossed: Vec<(u32, u32)>,
    /// Filled sites whose module is sensed off its site by more than the in-place tolerance:
    /// `(site, metres off)`. The assembly is not complete while any is.
    pub displaced: Vec<(u32, f64)>,
}

/// The coordinator's account of the assembly (coordinator → launcher, dashboard).
pub fn diagnosis_topic() -> EncodedTopic<AssemblyDiagnosis> {
    topics::DIAGNOSIS.encoded()
}
