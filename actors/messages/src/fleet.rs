//! The simulated pool's and the fleet's data flow:
//!
//! ```text
//! pool ──truth──▶ cameras ──frames──▶ localizer ──poses──▶ distributor ──boat/N/pose──▶ boat N
//! coordinator ──plans──▶ distributor ──boat/N/plan──▶ boat N ──boat/N/actuation──▶ pool
//! ```
//!
//! Times are simulation seconds (`time_s`), the pool's clock: in the pool the pool's time is the
//! fleet time base.

use flotilla_control::trajectory::Waypoint;
use flotilla_estimation::localizer::WorldPose;
use flotilla_physics::camera::Frame;
use flotilla_physics::world::{BoatCommand, GroundTruth, WorldEvent};
use flotilla_physics::Pose2;
use flotilla_transports::{EncodedTopic, TopicLimits};
use serde::{Deserialize, Serialize};

/// Room for a 40-boat message before the publisher reallocates.
const FLEET_MESSAGE_LEN: usize = 16 * 1024;
const BOAT_MESSAGE_LEN: usize = 1024;

/// Ground truth of every hull, for the cameras only (pool host).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthFrame {
    pub time_s: f64,
    pub boats: Vec<GroundTruth>,
    /// What happened during the steps since the previous frame (docks, contacts).
    pub events: Vec<WorldEvent>,
    /// Passive modules (recycled into the structure), by module id. They carry no fiducial the
    /// localizer tracks; the launcher judges the structure with them.
    pub modules: Vec<Pose2>,
}

pub fn truth_topic() -> EncodedTopic<TruthFrame> {
    EncodedTopic::new("flotilla/pool/truth", TopicLimits::STATE, FLEET_MESSAGE_LEN)
}

/// One camera's detections, in the camera's own frame.
pub fn camera_topic(camera: u32) -> EncodedTopic<Frame> {
    EncodedTopic::new(format!("flotilla/camera/{camera}/frame"), TopicLimits::STATE, FLEET_MESSAGE_LEN)
}

/// Every boat's estimated world pose, at the camera rate (localizer → distributor, coordinator).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseBatch {
    pub time_s: f64,
    pub poses: Vec<WorldPose>,
}

pub fn poses_topic() -> EncodedTopic<PoseBatch> {
    EncodedTopic::new("flotilla/fleet/poses", TopicLimits::STATE, FLEET_MESSAGE_LEN)
}

/// What one boat is to do: follow `trajectory` (one waypoint = hold station) with its docking
/// mechanism set as `mechanism`. A newer `seq` replaces an older plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoatPlan {
    pub boat: u32,
    pub seq: u64,
    pub issued_s: f64,
    pub trajectory: Vec<Waypoint>,
    pub mechanism: flotilla_physics::docking::MechanismCommand,
}

/// Every plan the coordinator issues (coordinator → distributor).
pub fn plans_topic() -> EncodedTopic<BoatPlan> {
    // The coordinator sends every boat's plan at once: a state buffer would drop all but the
    // last 16 of them.
    EncodedTopic::new("flotilla/fleet/plans", TopicLimits::COMMANDS, FLEET_MESSAGE_LEN)
}

/// One boat's own estimated pose (distributor → that boat, across the link).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoatPose {
    pub time_s: f64,
    pub pose: WorldPose,
}

pub fn boat_pose_topic(boat: u32) -> EncodedTopic<BoatPose> {
    EncodedTopic::new(format!("flotilla/boat/{boat}/pose"), TopicLimits::STATE, BOAT_MESSAGE_LEN)
}

/// One boat's plan (distributor → that boat, across the link).
pub fn boat_plan_topic(boat: u32) -> EncodedTopic<BoatPlan> {
    EncodedTopic::new(format!("flotilla/boat/{boat}/plan"), TopicLimits::STATE, BOAT_MESSAGE_LEN)
}

/// A boat's thrusters, hooks and winches (boat → pool through its hardware interface).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoatActuation {
    pub boat: u32,
    pub time_s: f64,
    pub command: BoatCommand,
}

pub fn boat_actuation_topic(boat: u32) -> EncodedTopic<BoatActuation> {
    EncodedTopic::new(format!("flotilla/boat/{boat}/actuation"), TopicLimits::STATE, BOAT_MESSAGE_LEN)
}

/// The operator's hands in the paper's bridge experiment (VIII-3): docked motile boat `boat`,
/// floating at `at`, is replaced there by a passive module that keeps its connections, and the
/// boat itself is put back at `to` with its connectors released (coordinator → pool).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Recycle {
    pub boat: u32,
    pub at: Pose2,
    pub to: Pose2,
}

/// The pool swaps a boat only while it floats within this distance of the request's `at`, so a
/// request repeated until the swap is seen does it once.
pub const RECYCLE_REACH_M: f64 = 0.1;

pub fn recycle_topic() -> EncodedTopic<Recycle> {
    EncodedTopic::new("flotilla/pool/recycle", TopicLimits::FAN_IN, BOAT_MESSAGE_LEN)
}

/// How far the assembly has come (coordinator → launcher, dashboard). `done` once every site is
/// filled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct AssemblyProgress {
    pub sites: u32,
    pub filled: u32,
    pub dock_attempts: u64,
    pub dock_failures: u64,
    pub done: bool,
}

pub fn progress_topic() -> EncodedTopic<AssemblyProgress> {
    EncodedTopic::new("flotilla/fleet/progress", TopicLimits::STATE, BOAT_MESSAGE_LEN)
}
