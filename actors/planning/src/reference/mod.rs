//! The trajectory planner as it was before the fast path: the benchmark's baseline, measured in
//! the same run, and what the tests compare the fast path with on random fleets. Not for use:
//! [`crate::plan_trajectories`] gives the same assignment cost and a valid plan, faster.

mod assignment;
mod schedule;
mod visibility;

pub use assignment::solve_bottleneck;
pub use schedule::schedule;
pub use visibility::DenseVisibilityGraph;

use crate::assignment::{AssignmentError, Costs};
use crate::trajectory::{Stage, TrajectoryError, TrajectoryParams, TrajectoryPlan};
use flotilla_model::{ConvexPolygon, Point};

/// [`crate::plan_trajectories_by_stage`] as it was: the same checks and result, the old
/// algorithms.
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
    let graph = DenseVisibilityGraph::new(obstacles, params.boat_radius);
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
