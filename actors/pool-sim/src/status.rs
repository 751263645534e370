//! What the simulated pool reports about itself beside the truth: the launcher reads it to end a
//! time-limited run and to say whether a lock-step run stayed deterministic, and how much the
//! cameras' shadows hid.

use flotilla_transports::{EncodedTopic, TopicLimits};
use serde::{Deserialize, Serialize};

const STATUS_LEN: usize = 256;

/// The pool's state after each truth frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoolStatus {
    /// Simulation time of the truth frame (s).
    pub time_s: f64,
    /// Whether the pool runs in lock step.
    pub lockstep: bool,
    /// Lock-step rounds stepped without every boat's answer (each one loses determinism).
    pub stalls: u64,
    /// The pool stops stepping at this simulated time.
    pub until_s: Option<f64>,
}

/// The pool's status after each truth frame (pool → the simulation's monitor).
pub fn pool_status_topic() -> EncodedTopic<PoolStatus> {
    EncodedTopic::new("flotilla/pool/status", TopicLimits::STATE, STATUS_LEN)
}

/// Detections one camera lost to occlusions so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct CameraStatus {
    /// The camera reporting.
    pub camera: u32,
    /// Detections lost to occlusions so far.
    pub occluded: u64,
}

/// Camera `camera`'s occlusion count (camera → the simulation's monitor).
pub fn camera_status_topic(camera: u32) -> EncodedTopic<CameraStatus> {
    EncodedTopic::new(
        format!("flotilla/camera/{camera}/status"),
        TopicLimits::STATE,
        STATUS_LEN,
    )
}
