//! Emulated networks in userspace, for a kernel without `netem`.
//!
//! Hosts are network namespaces ([`NetNs`]); each gets a TUN device, and a [`Hub`] thread in
//! this process forwards IP packets between the devices by destination address, through a
//! per-host, per-direction [`Channel`] (delay, jitter, Gilbert-Elliott bursty loss, rate limit,
//! delay spikes) and a cut switch per direction (partitions, one-way partitions). Packets are
//! real, so TCP (zenoh) and UDP (the fleet clock) see the loss and delay unchanged. [`Network`]
//! puts it together and removes everything on drop.

#![warn(missing_docs)]

mod channel;
mod hub;
mod impairment;
mod netns;
mod network;
mod rng;
mod tun;

pub use channel::{Channel, Fate};
pub use hub::{Hub, Leg, LegStats, Way, WayStats};
pub use impairment::{GilbertElliott, Impairment, LinkProfile, PROFILE_NAMES};
pub use netns::{ip, is_root, sweep_stale, NetNs, NetNsError};
pub use network::{address, HostSpec, Network, NetworkError, INTERFACE, MAX_HOSTS};
pub use rng::SplitMix64;
pub use tun::Tun;
