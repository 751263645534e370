//! A point of a boat's planned trajectory: what the coordinator plans and the boat follows.

use serde::{Deserialize, Serialize};

use crate::geometry::Pose2;

/// A pose the boat should have at a time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Waypoint {
    /// When the boat should be there (s).
    pub time_s: f64,
    /// Where the boat should be (world frame).
    pub pose: Pose2,
}
