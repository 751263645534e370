//! What a pose filter did with a measurement.

use serde::{Deserialize, Serialize};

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
