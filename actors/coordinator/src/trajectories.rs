//! REPLAN's question to the trajectory planner, journaled while it waits for an answer: the
//! free boats, the goals they may be sent to and the obstacles around them, with what the
//! machine needs to turn the answer into plans.

use flotilla_messages::planner::TrajectoryRequest;
use flotilla_model::BoatId;
use flotilla_planning::{ConvexPolygon, Point, SiteId, TrajectoryParams};
use flotilla_trajectory_planner::answer::{limits, plane_point, wire_obstacle};
use serde::{Deserialize, Serialize};

/// A boat by id, and where it is.
pub type BoatAt = (BoatId, Point);

/// One REPLAN's trajectory question, as journaled.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryQuery {
    /// The request's id, which the answer carries back.
    pub id: u64,
    /// Every free boat outside the structure's clearance, where it was when asked.
    pub free: Vec<BoatAt>,
    /// The boats the planner moves, in the request's order (spaced, in free water).
    pub planned: Vec<BoatAt>,
    /// Boats that were to move but start inside a held boat's clearance: they back off.
    pub blocked: Vec<BoatAt>,
    /// The open sites' targets, most wanted first.
    pub goals: Vec<(SiteId, Point)>,
    /// The structure, and the free boats that stay.
    pub obstacles: Vec<ConvexPolygon>,
    /// The planner's parameters.
    pub params: TrajectoryParams,
}

impl TrajectoryQuery {
    /// The question as the trajectory planner reads it.
    pub fn request(&self) -> TrajectoryRequest {
        TrajectoryRequest {
            id: self.id,
            starts: self.planned.iter().map(|b| plane_point(b.1)).collect(),
            goals: self.goals.iter().map(|g| plane_point(g.1)).collect(),
            obstacles: self.obstacles.iter().map(wire_obstacle).collect(),
            limits: limits(self.params),
        }
    }
}
