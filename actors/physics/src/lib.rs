//! Pure models of the simulated pool (paper sections IV, VI-B, VII-A): the module's hull, its four
//! water jets and their allocation, disturbances, the hook-and-loop docking mechanism, the world
//! that integrates them all, and the overhead cameras that observe it.
//!
//! No processes, no I/O: the pool, boat and camera actors wrap these types.

#![warn(missing_docs)]

mod broad_phase;
pub mod camera;
pub mod disturbance;
pub mod docking;
pub mod geometry;
pub mod hull;
mod noise;
pub mod thrusters;
pub mod world;

pub use camera::{
    paper_rig, Camera, CameraNoise, CameraParams, Detection, Fiducial, Frame, Occlusion,
};
pub use disturbance::{DisturbanceParams, Disturbances};
pub use docking::{
    DockingModel, DockingParams, HookCommand, HookDrive, HookState, Mechanism, MechanismCommand,
    WinchCommand, WinchState,
};
pub use geometry::{wrap_angle, ConvexPolygon, Pose2, Rect, Twist2, Wrench2};
pub use hull::{HullParams, HullState};
/// The planar vector type of the public API.
pub use nalgebra::Vector2;
pub use thrusters::ThrusterLayout;
pub use world::{
    BoatCommand, BodyId, GroundTruth, PullError, RecycleError, World, WorldConfig, WorldEvent,
};
