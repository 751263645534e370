//! Actors that need nothing of the boat system: the demo tree's ticker and listener, and the
//! fault-injection kit (actors that crash, hang, ignore SIGTERM, crash-loop or exit cleanly on
//! purpose) that the supervision tests and `deploy/demo.toml` use.

#![warn(missing_docs)]

pub mod faults;
pub mod listener;
pub mod ticker;

/// CLOCK_MONOTONIC in ns: comparable between processes on one machine.
pub fn monotonic_ns() -> u64 {
    let ts = rustix::time::clock_gettime(rustix::time::ClockId::Monotonic);
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}
