//! The trajectory planner (paper V-B, after Turpin, Michael and Kumar): from free boats, goal
//! points, convex obstacles and a boat radius to assigned, collision-free timed trajectories.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::assignment::{solve_bottleneck, AssignmentError, Costs};
use crate::schedule::{schedule, ScheduleError, ScheduleParams, Trajectory};
use crate::visibility::VisibilityGraph;
use flotilla_model::{distance, ConvexPolygon, Point};

/// Boat size, separation and speed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryParams {
    /// Obstacles are inflated by this, metres.
    pub boat_radius: f64,
    /// Least centre-to-centre distance between boats at every instant, metres.
    pub safety_distance: f64,
    /// Speed limit, metres per second.
    pub speed: f64,
    /// Granularity of departure delays, seconds.
    pub delay_step: f64,
}

impl TrajectoryParams {
    /// The schedule's part of the parameters.
    pub fn schedule(&self) -> ScheduleParams {
        ScheduleParams {
            speed: self.speed,
            safety_distance: self.safety_distance,
            delay_step: self.delay_step,
        }
    }
}

impl Default for TrajectoryParams {
    /// The pool boats: 0.481 m long (radius of the circumscribed circle ~0.26 m), 0.1 m/s.
    fn default() -> Self {
        TrajectoryParams {
            boat_radius: 0.26,
            safety_distance: 0.55,
            speed: 0.1,
            delay_step: 1.0,
        }
    }
}

/// One boat's part of the plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoatTrajectory {
    /// The boat, by index into the boats given.
    pub boat: usize,
    /// The goal it goes to; `None` if there were fewer goals than boats and it stays.
    pub goal: Option<usize>,
    /// Shortest path around the obstacles (corners of the inflated obstacles).
    pub path: Vec<Point>,
    /// Length of the path (m).
    pub length: f64,
    /// The timed trajectory along the path.
    pub trajectory: Trajectory,
}

/// Assigned, scheduled trajectories for every boat.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryPlan {
    /// Every boat's part, by boat.
    pub boats: Vec<BoatTrajectory>,
    /// The longest path (what the assignment minimises).
    pub max_length: f64,
    /// Sum of the squared path lengths (m^2).
    pub sum_of_squared_lengths: f64,
    /// When the last boat arrives, seconds.
    pub makespan: f64,
}

/// Why trajectories could not be planned.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum TrajectoryError {
    /// The boat of this index is inside an inflated obstacle, at this point.
    #[error("boat {0} at ({x:.3}, {y:.3}) is inside an obstacle (inflated by the boat radius)", x = .1.x, y = .1.y)]
    BoatBlocked(usize, Point),
    /// The goal of this index is inside an inflated obstacle, at this point.
    #[error("goal {0} at ({x:.3}, {y:.3}) is inside an obstacle (inflated by the boat radius)", x = .1.x, y = .1.y)]
    GoalBlocked(usize, Point),
    /// The boat radius is not finite or is negative.
    #[error("boat radius must be finite and not negative")]
    BadRadius,
    /// Boats could not be assigned to goals.
    #[error("assignment failed: {0}")]
    Assignment(#[from] AssignmentError),
    /// The assigned paths could not be scheduled.
    #[error("schedule failed: {0}")]
    Schedule(#[from] ScheduleError),
}

/// A stage of [`plan_trajectories_by_stage`], reported as it ends (so a benchmark can time the
/// stages apart without the planner reading a clock).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// The visibility graph: inflated obstacles, corners, pruned edges, corner-to-corner
    /// distances.
    Visibility,
    /// Shortest path lengths from every boat to every goal (the cost matrix).
    Dijkstra,
    /// The bottleneck assignment.
    Assignment,
    /// The assigned boats' paths.
    Paths,
    /// The timed, collision-free schedule.
    Schedule,
}

impl TrajectoryPlan {
    /// The plan from each boat's path, trajectory and goal (by boat).
    pub fn from_parts(
        paths: Vec<Vec<Point>>,
        trajectories: Vec<Trajectory>,
        goals: &[Option<usize>],
    ) -> TrajectoryPlan {
        let mut plan = TrajectoryPlan {
            boats: Vec::with_capacity(paths.len()),
            max_length: 0.0,
            sum_of_squared_lengths: 0.0,
            makespan: 0.0,
        };
        for (boat, (path, trajectory)) in paths.into_iter().zip(trajectories).enumerate() {
            let length: f64 = path.windows(2).map(|w| distance(w[0], w[1])).sum();
            plan.max_length = plan.max_length.max(length);
            plan.sum_of_squared_lengths += length * length;
            plan.makespan = plan.makespan.max(trajectory.arrival());
            plan.boats.push(BoatTrajectory {
                boat,
                goal: goals.get(boat).copied().flatten(),
                path,
                length,
                trajectory,
            });
        }
        plan
    }
}

/// Plans trajectories from `boats` to `goals` among `obstacles`.
pub fn plan_trajectories(
    boats: &[Point],
    goals: &[Point],
    obstacles: &[ConvexPolygon],
    params: TrajectoryParams,
) -> Result<TrajectoryPlan, TrajectoryError> {
    plan_trajectories_by_stage(boats, goals, obstacles, params, |_| {})
}

/// [`plan_trajectories`] to as many of `goals` as can be scheduled, taken in priority order:
/// all of them, else one fewer from the end, and so on (a boat may wait too close to a goal, or
/// two boats may block each other). How many goals the plan serves and the plan; the error of
/// the last try when not even the first goal can be planned (or no plan is possible: no boats or
/// no goals).
pub fn plan_most_goals(
    boats: &[Point],
    goals: &[Point],
    obstacles: &[ConvexPolygon],
    params: TrajectoryParams,
) -> Result<(usize, TrajectoryPlan), MostGoalsError> {
    if boats.is_empty() || goals.is_empty() {
        return Err(MostGoalsError::Nothing);
    }
    let mut last = None;
    for used in (1..=goals.len()).rev() {
        match plan_trajectories(boats, &goals[..used], obstacles, params) {
            Ok(plan) => return Ok((used, plan)),
            Err(error) => last = Some(error),
        }
    }
    Err(last.map_or(MostGoalsError::Nothing, MostGoalsError::NoGoal))
}

/// Why [`plan_most_goals`] planned no goal.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum MostGoalsError {
    /// There were no boats or no goals.
    #[error("nothing to plan: no boats or no goals")]
    Nothing,
    /// Not even the first goal could be planned: the error of that try.
    #[error("not even the first goal can be planned: {0}")]
    NoGoal(TrajectoryError),
}

/// [`plan_trajectories`], calling `stage_done` as each [`Stage`] ends.
pub fn plan_trajectories_by_stage(
    boats: &[Point],
    goals: &[Point],
    obstacles: &[ConvexPolygon],
    params: TrajectoryParams,
    mut stage_done: impl FnMut(Stage),
) -> Result<TrajectoryPlan, TrajectoryError> {
    if !params.boat_radius.is_finite() || params.boat_radius < 0.0 {
        return Err(TrajectoryError::BadRadius);
    }
    let graph = VisibilityGraph::new(obstacles, params.boat_radius);
    if let Some(boat) = boats.iter().position(|&p| !graph.is_free(p)) {
        return Err(TrajectoryError::BoatBlocked(boat, boats[boat]));
    }
    if let Some(goal) = goals.iter().position(|&p| !graph.is_free(p)) {
        return Err(TrajectoryError::GoalBlocked(goal, goals[goal]));
    }
    stage_done(Stage::Visibility);
    let lengths = graph.path_lengths(boats, goals);
    stage_done(Stage::Dijkstra);
    let assignment = solve_bottleneck(Costs {
        values: &lengths,
        rows: boats.len(),
        cols: goals.len(),
    })?;
    stage_done(Stage::Assignment);
    let mut paths = Vec::with_capacity(boats.len());
    for (boat, goal) in assignment.columns.iter().enumerate() {
        let path = match goal {
            Some(goal) => graph
                .shortest_path(boats[boat], goals[*goal])
                .ok_or(AssignmentError::Infeasible)?,
            None => vec![boats[boat]],
        };
        paths.push(path);
    }
    stage_done(Stage::Paths);
    let trajectories = schedule(&paths, params.schedule())?;
    stage_done(Stage::Schedule);
    Ok(TrajectoryPlan::from_parts(
        paths,
        trajectories,
        &assignment.columns,
    ))
}
