//! The assembly planner (`flotilla actor assembly-planner`): the coordinator asks it for its
//! blueprint's assembly plan ([`answer`], pure: the best seed search included, the slow part
//! for a large blueprint), and it answers each request with the request's id ([`actor`]). It
//! holds no state, so a restarted planner answers a request asked again as the one it lost.

#![warn(missing_docs)]

pub mod actor;
pub mod answer;

pub use actor::{AssemblyPlanner, AssemblyPlannerArgs};
pub use answer::{answer, from_wire, seed_wish, to_wire};
