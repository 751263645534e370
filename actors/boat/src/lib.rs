//! The boat actor (issue 4): the code a real boat runs. It takes its own pose estimates and plans
//! from its per-boat topics, runs the `Pilot` (3-DOF trajectory tracking, hold then stop when its
//! inputs go stale: see `flotilla_control::staleness` for the durations) and drives its jets,
//! hooks and winches through a [`HardwareInterface`]; in simulation that interface publishes the
//! commands to the pool.

#![warn(missing_docs)]

pub mod boat;
pub mod clock;
pub mod delay;
pub mod hardware;
pub mod helm;

pub use boat::{BoatActor, BoatArgs};
pub use clock::FleetTime;
pub use hardware::{HardwareError, HardwareInterface, SimHardware};
pub use helm::Helm;
