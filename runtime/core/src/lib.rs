//! The Flotilla actor runtime.
//!
//! Every actor is its own OS process: [`run`] builds the actor's ports, then blocks in an
//! iceoryx2 WaitSet until a subscribed topic wakes it, a timer fires or SIGTERM asks it to stop.
//! The loop beats a heartbeat to the supervisor on every turn, so a hung actor is noticed, and
//! forwards the actor's `tracing` output to the host's telemetry topic.

#![warn(missing_docs)]

pub mod actor;
pub mod answering;
pub mod blocking;
pub mod bounded_read;
pub mod environment;
pub mod event_loop;
pub mod heartbeat;
pub mod launch;
pub mod manifest;
pub mod manifest_file;
pub mod numbers;
pub mod restart_storm;
pub mod telemetry;
pub mod topic_stats;
pub mod trace_telemetry;
pub mod tree_telemetry;
pub mod worker;

pub use actor::{error_chain, Actor, ActorError, Context, Flow, Setup, TimerId, Wake};
pub use answering::Answering;
pub use environment::ActorEnvironment;
pub use event_loop::{run, RunError, Stopped};
pub use worker::{Worker, WorkerGone};
