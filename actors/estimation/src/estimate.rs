//! What a pose filter reports, and what it did with a measurement.

use flotilla_physics::{Pose2, Twist2};
use serde::{Deserialize, Serialize};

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

/// What a filter did with one measurement.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum UpdateOutcome {
    /// The first measurement (or one after the track was lost) started the track.
    Initialised,
    /// The measurement was fused into the track.
    Accepted,
    /// Gated out as an outlier; `distance` is its gating statistic.
    Rejected {
        /// The gating statistic of the rejected measurement.
        distance: f64,
    },
    /// Older than the filter accepts.
    TooOld,
}
