//! The trajectory planner (`flotilla actor trajectory-planner`): the coordinator's REPLAN asks it
//! for trajectories from the free boats to the open sites ([`answer`], pure), and it answers
//! each request with the request's id ([`actor`]). It holds no state, so a restarted planner
//! answers a request asked again as the one it lost.

#![warn(missing_docs)]

pub mod actor;
pub mod answer;

pub use actor::{TrajectoryPlanner, TrajectoryPlannerArgs};
pub use answer::{answer, RequestError};
