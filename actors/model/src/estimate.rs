//! What a localizer believes about a boat: the estimate a filter keeps, and the world pose the
//! localizer publishes for each boat.

use serde::{Deserialize, Serialize};

use crate::geometry::{Pose2, Twist2};

/// A filter's belief about one boat at one time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// The time the estimate is for (s).
    pub time_s: f64,
    /// The estimated pose (world frame).
    pub pose: Pose2,
    /// World-frame velocity.
    pub velocity: Twist2,
    /// One standard deviation of the position (the larger principal axis, m) and of the heading.
    pub position_sigma_m: f64,
    /// One standard deviation of the heading (rad).
    pub heading_sigma_rad: f64,
}

/// One boat's pose as the localizer publishes it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WorldPose {
    /// The boat.
    pub boat: u32,
    /// Its filter's estimate, predicted to the time asked.
    pub estimate: Estimate,
    /// Capture time of the last accepted measurement.
    pub last_update_s: f64,
    /// No accepted measurement for `coasting_after_s`: the pose is a prediction.
    pub coasting: bool,
}
