//! Test support shared by this crate's tests and `flotilla bench clock`: hosts as network
//! namespaces, and a link emulator between them (this kernel has no `netem`).

mod hosts;
mod link_emulator;
mod rig;

pub use flotilla_netem::{is_root, NetNs, NetNsError, SplitMix64};
pub use hosts::{EmulatedHosts, CLIENT_FACING_RELAY};
pub use link_emulator::{Direction, LinkProfile, Relay, RelayStats};
pub use rig::{ClockRig, Reading, RigError};
