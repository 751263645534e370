//! Fleet time for Flotilla.
//!
//! The central computer runs [`run_server`], which answers probes with its `CLOCK_MONOTONIC`; that
//! clock *is* fleet time. Every other host runs [`run_client`], which estimates the offset and drift
//! of its own local clock against the server ([`Estimator`]) and publishes the result as a
//! [`ClockModel`] in shared memory ([`ClockPublisher`]). Every actor on the host reads it with
//! [`FleetClock::now`], which costs two clock reads and a seqlock, no IPC. The OS clock is never
//! touched. See `README.md` for the choices made and why.

#![warn(missing_docs)]

mod client;
mod estimator;
mod local_clock;
mod model;
mod server;
mod shm;
mod socket;
pub mod testing;
mod wire;

pub use client::{run_client, ClientConfig, ClientError, ClientStats};
pub use estimator::{Estimate, Estimator, EstimatorConfig, Sample, Verdict};
pub use local_clock::{monotonic_ns, LocalClock};
pub use model::{ClockModel, FleetTime};
pub use server::{run_server, ServerError, ServerStats};
pub use shm::{
    model_path, published_prefixes, ClockPublisher, ClockStatus, FleetClock, NotSynced, ShmError,
};
pub use wire::{Message, Probe, Reply, WireError};
