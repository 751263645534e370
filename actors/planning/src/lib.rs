//! Flotilla planning: the two algorithms of the paper's section V as pure functions.
//!
//! - Assembly planning (V-A): parse a brick-pattern [`Blueprint`], build the assembly [`Plan`]
//!   (a precedence DAG rooted at a seed, valid for every fill order consistent with it) with
//!   [`plan()`], pick the seed of minimum height with [`best_seed()`], and check any plan with
//!   [`check`].
//! - Trajectory planning (V-B): from free boats, goal points, convex obstacles and a boat radius,
//!   [`plan_trajectories`] builds a visibility graph, assigns boats to goals minimising the
//!   longest path (ties: least sum of squares), and schedules collision-free timed trajectories.
//!   The assignment solvers are public on their own ([`solve_sum`], [`solve_bottleneck`]).
//!
//! No I/O beyond parsing the text it is given; no runtime or transport dependencies.

#![warn(missing_docs)]

pub mod assignment;
pub mod best_seed;
pub mod blueprint;
mod disassembly;
mod eccentricity;
pub mod generate;
mod levels;
pub mod plan;
#[doc(hidden)]
pub mod reference;
mod rules;
pub mod schedule;
pub mod seed_choice;
pub mod trajectory;
pub mod validity;
pub mod visibility;

pub use assignment::{solve_bottleneck, solve_sum, Assignment, AssignmentError, Costs};
pub use best_seed::{best_seed, best_seed_with, BestSeed, BestSeedOptions, DEFAULT_MAX_SEEDS};
pub use blueprint::{Blueprint, Cell, ModuleSize, ParseError, Place, Position, SiteId};
pub use disassembly::SearchLimits;
/// The geometry the plans speak, shared with the boats and the pool.
pub use flotilla_model::{distance, ConvexPolygon, Point, PolygonError};
pub use plan::{plan, DeadEnd, HopelessReason, Method, Plan, PlanError, Planner, StuckReason};
pub use schedule::{
    min_separation, schedule, ScheduleError, ScheduleParams, TimedPoint, Trajectory,
};
pub use seed_choice::{choose_plan, choose_seed, SeedChoice, SeedChoiceError};
pub use trajectory::{
    plan_most_goals, plan_trajectories, plan_trajectories_by_stage, BoatTrajectory, MostGoalsError,
    Stage, TrajectoryError, TrajectoryParams, TrajectoryPlan,
};
pub use validity::{check, Violation};
pub use visibility::VisibilityGraph;
