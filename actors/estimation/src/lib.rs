//! Pure localization (paper VI-B): camera-local detections to world poses.
//!
//! `calibration` maps each camera's local frame to the world, `kalman` is the per-boat filter the
//! paper proposed as future work, `lowpass` the ad hoc filter it used, and `localizer` the piece the
//! localizer actor calls. No processes, no I/O.

#![warn(missing_docs)]

pub mod calibration;
pub mod estimate;
pub mod kalman;
pub mod localizer;
pub mod lowpass;

pub use calibration::{Calibration, CalibrationError};
pub use estimate::UpdateOutcome;
pub use kalman::{KalmanConfig, KalmanFilter};
pub use localizer::{FilterConfig, Localizer, LocalizerConfig, LocalizerStats};
pub use lowpass::{LowPassConfig, LowPassFilter};
