//! What a boat, the algorithms and the simulator share (paper IV, VI): planar poses and convex
//! polygons, the hull and its four water jets, the docking connector's commands, what a boat's
//! actuators are told, what the overhead cameras report, the localizer's estimates and a planned
//! trajectory's waypoints.
//!
//! No processes, no I/O, no simulation: a real boat links this crate and nothing of the pool's.

#![warn(missing_docs)]

pub mod camera;
pub mod command;
pub mod connector;
pub mod estimate;
pub mod geometry;
pub mod hull;
pub mod id;
pub mod polygon;
pub mod thrusters;
pub mod trajectory;

pub use camera::{paper_rig, CameraParams, Detection, Fiducial, Frame, FIDUCIAL_SIDE_M};
pub use command::BoatCommand;
pub use connector::{HookCommand, HookState, MechanismCommand, WinchCommand, WinchState};
pub use estimate::{Estimate, WorldPose};
pub use geometry::{distance, wrap_angle, Point, Pose2, Rect, Twist2, Wrench2};
pub use hull::{HullParams, HullParamsError, HullState};
pub use id::BoatId;
/// The planar vector type of the public API.
pub use nalgebra::Vector2;
pub use polygon::{ConvexPolygon, PolygonError};
pub use thrusters::{Jet, LayoutError, NonFiniteWrench, ThrusterLayout};
pub use trajectory::Waypoint;
