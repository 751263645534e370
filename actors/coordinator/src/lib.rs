//! The central computer's coordinator (paper VI-A): the model of boats, dock sites and obstacles
//! ([`state`]), the event-based state machine with REPLAN ([`machine`]), the docking routine
//! ([`docking`]), the durable journal ([`journal`]), an assembly run tying them together
//! ([`assembly`]) and the actor that wires it to the fleet's topics ([`actor`]).
//!
//! Everything but [`actor`] is pure: no processes, no transport.

#![warn(missing_docs)]

pub mod actor;
pub mod assembly;
pub mod docking;
pub mod journal;
pub mod machine;
mod planner_link;
pub mod state;
pub mod trajectories;

pub use actor::{Coordinator, CoordinatorArgs};
pub use assembly::{fixed_locations, site_locations, Assembly, AssemblyError, Planning, SEED_BOAT};
pub use docking::{DockingConfig, Stage};
pub use flotilla_planning::{choose_plan, choose_seed, SeedChoice};
pub use journal::{Genesis, Journal, JournalError, Replay, Seeding};
pub use machine::{Machine, MachineConfig, HOME_TOLERANCE_M};
pub use state::{Approach, BoatState, Change, Holder, Neighbour, SiteState, State};
pub use trajectories::TrajectoryQuery;
