//! The code a real boat runs (paper IV-A, VI): trajectories, 3-DOF trajectory tracking with thrust
//! allocation, and the policy for stale inputs. No processes, no I/O: the boat actor wraps `Pilot`.

#![warn(missing_docs)]

pub mod pilot;
pub mod staleness;
pub mod tracking;
pub mod trajectory;

pub use pilot::{Pilot, PilotOutput};
pub use staleness::{Mode, Staleness, StalenessPolicy};
pub use tracking::{Actuation, Tracker, TrackingGains};
pub use trajectory::{Reference, Trajectory};
