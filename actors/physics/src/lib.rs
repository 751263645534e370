//! The simulated pool (paper sections IV, VI-B, VII-A): disturbances, the hook-and-loop docking
//! mechanism's physics, the world that integrates hulls, jets and connectors, and the simulated
//! overhead cameras that observe it. What a real boat shares with it (geometry, the hull, the jets,
//! commands, detections) lives in `flotilla-model`.
//!
//! No processes, no I/O: the pool and camera actors wrap these types.

#![warn(missing_docs)]

mod broad_phase;
pub mod camera;
pub mod disturbance;
pub mod docking;
mod noise;
pub mod world;

pub use camera::{Camera, CameraError, CameraNoise, Occlusion};
pub use disturbance::{DisturbanceParams, Disturbances};
pub use docking::{DockingModel, DockingParams, HookDrive, Mechanism};
pub use world::{BodyId, GroundTruth, PullError, RecycleError, World, WorldConfig, WorldEvent};
