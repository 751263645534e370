//! The planners' questions and answers (paper VI-A): the coordinator asks the assembly planner
//! for the assembly plan of its blueprint (which sites open once which are filled), and at every
//! REPLAN asks the trajectory planner for collision-free trajectories from the free boats to the
//! open sites' targets. Each planner answers with the request's id.
//!
//! ```text
//! coordinator ──plan requests──▶ assembly planner ──plan answers──▶ coordinator
//! coordinator ──trajectory requests──▶ trajectory planner ──trajectory answers──▶ coordinator
//! ```
//!
//! The planners hold no state: a request carries the whole problem, so a restarted planner
//! answers a request asked again exactly as the one it lost.

use flotilla_transports::EncodedTopic;
use serde::{Deserialize, Serialize};

use crate::topics;

/// A point in the pool frame (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlanePoint {
    /// East (m).
    pub x: f64,
    /// North (m).
    pub y: f64,
}

/// A convex obstacle, vertices counter-clockwise (m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Obstacle {
    /// The vertices, counter-clockwise.
    pub vertices: Vec<PlanePoint>,
}

/// The trajectory planner's limits for one request.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryLimits {
    /// Obstacles are inflated by this (m).
    pub boat_radius_m: f64,
    /// Least centre-to-centre distance between boats at every instant (m).
    pub safety_distance_m: f64,
    /// Speed limit (m/s).
    pub speed_m_s: f64,
    /// Granularity of departure delays (s).
    pub delay_step_s: f64,
}

/// Trajectories wanted from `starts` to as many of `goals` (in priority order: the planner
/// drops goals from the end until it finds a schedule) as can be planned, among `obstacles`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryRequest {
    /// Names the request; the answer carries it back.
    pub id: u64,
    /// Where each boat to plan starts.
    pub starts: Vec<PlanePoint>,
    /// The goals, most wanted first.
    pub goals: Vec<PlanePoint>,
    /// What the boats must keep clear of.
    pub obstacles: Vec<Obstacle>,
    /// The planner's limits.
    pub limits: TrajectoryLimits,
}

/// A waypoint of a planned path: where the boat is `t_s` after the plan's start.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TimedPlanePoint {
    /// Seconds after the plan's start.
    pub t_s: f64,
    /// The position.
    pub point: PlanePoint,
}

/// One boat's part of an answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedPath {
    /// The goal it goes to, by index into the request's goals; `None`: it stays.
    pub goal: Option<u32>,
    /// Its timed path, times from the plan's start.
    pub waypoints: Vec<TimedPlanePoint>,
}

/// The trajectory planner's answer to the request `id`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryAnswer {
    /// The request answered.
    pub id: u64,
    /// How many of the request's goals (the first ones) the plan serves.
    pub goals_used: u32,
    /// Every start's path, in the request's order; empty when no goal could be planned.
    pub paths: Vec<PlannedPath>,
    /// Why the whole list of goals could not be planned (or why the request was refused).
    pub problem: Option<String>,
}

/// Where an assembly starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SeedWish {
    /// The seed whose plan has the least height.
    LeastHeight,
    /// The site of least plan height beside the fixed pieces at one end.
    FixedEnd,
    /// This site.
    Site(u32),
}

/// The assembly plan wanted for `blueprint` (its text) from the seed `seed` names.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanRequest {
    /// Names the request; the answer carries it back.
    pub id: u64,
    /// The blueprint, as its file reads.
    pub blueprint: String,
    /// Where the assembly starts.
    pub seed: SeedWish,
}

/// An assembly plan: a precedence DAG over the blueprint's sites, rooted at the seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AssemblyPlan {
    /// The site filled first.
    pub seed: u32,
    /// Precedences, `[parent, child]`: the child is filled only after the parent.
    pub edges: Vec<[u32; 2]>,
    /// The sites by level (longest chain from the seed).
    pub levels: Vec<Vec<u32>>,
    /// The number of levels minus one.
    pub height: u32,
    /// The sites that may be filled with neighbours on both long sides.
    pub closing: Vec<u32>,
}

/// The assembly planner's answer to the request `id`: the plan, or why there is none.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanAnswer {
    /// The request answered.
    pub id: u64,
    /// The plan, or why the blueprint has none from the seed asked.
    pub plan: Result<AssemblyPlan, String>,
}

/// Requests for an assembly plan (coordinator → assembly planner).
pub fn plan_requests_topic() -> EncodedTopic<PlanRequest> {
    topics::PLAN_REQUESTS.encoded()
}

/// The assembly planner's answers (assembly planner → coordinator).
pub fn plan_answers_topic() -> EncodedTopic<PlanAnswer> {
    topics::PLAN_ANSWERS.encoded()
}

/// Requests for trajectories (coordinator → trajectory planner).
pub fn trajectory_requests_topic() -> EncodedTopic<TrajectoryRequest> {
    topics::TRAJECTORY_REQUESTS.encoded()
}

/// The trajectory planner's answers (trajectory planner → coordinator).
pub fn trajectory_answers_topic() -> EncodedTopic<TrajectoryAnswer> {
    topics::TRAJECTORY_ANSWERS.encoded()
}
