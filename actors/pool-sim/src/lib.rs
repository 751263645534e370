//! The simulated pool's actors (issue 4): the pool world, which integrates every hull from the
//! boats' actuator commands and publishes ground truth, and the overhead cameras, which turn that
//! truth into noisy frames in their own local frames. Nothing downstream of the cameras sees truth.
//!
//! Both run in pool time (simulation seconds). The pool paces itself against the wall clock at
//! `--speed` simulation seconds per wall second (two runs differ), or with `--lockstep` advances
//! only when the whole loop has answered its last truth frame (a seed gives the same run).

#![warn(missing_docs)]

pub mod args;
pub mod camera;
pub mod lockstep;
pub mod out_of_plane;
pub mod pacer;
pub mod pool;
pub mod recycle;
pub mod status;
pub mod wire;

pub use camera::{CameraActor, CameraArgs};
pub use pool::{PoolActor, PoolArgs};
