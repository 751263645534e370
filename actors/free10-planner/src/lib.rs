//! Scenario free10's planner (`flotilla actor free10-planner`): from the sensed starts, every
//! boat's trajectory to its goal on the ring around the virtual obstacle ([`layout`]), planned
//! with the trajectory planner and repeated so the plans stay fresh ([`planner`]).

#![warn(missing_docs)]

pub mod layout;
pub mod planner;

// The CLI checks its numbers as the actors do (`crate::numbers::...` in the value parsers).
use flotilla_runtime::numbers;

pub use layout::{max_boats, Layout, LayoutError, MAX_RING, VIRTUAL_OBSTACLE};
pub use planner::{plan_fleet, Planner, PlannerArgs};
