//! The per-fleet piece the localizer actor calls: detections in, world poses out.
//!
//! `ingest` transforms each detection to the world frame with its camera's calibration and fuses
//! it into that boat's filter (sequentially, so overlapping cameras both count). `poses_at(t)`
//! reports every boat seen within `forget_after_s`, predicted to `t`, flagged as coasting when its
//! last accepted measurement is older than `coasting_after_s`.

use std::collections::BTreeMap;

use flotilla_model::{Detection, WorldPose};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::calibration::{Calibration, CalibrationError};
use crate::estimate::UpdateOutcome;
use crate::kalman::{KalmanConfig, KalmanConfigError, KalmanFilter};
use crate::lowpass::{LowPassConfig, LowPassConfigError, LowPassFilter};

/// Which filter runs per boat.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum FilterConfig {
    /// The Kalman filter with these settings.
    Kalman(KalmanConfig),
    /// The paper's low-pass filter with these settings.
    LowPass(LowPassConfig),
}

/// The localizer's settings: the filter per boat and when a track coasts and is forgotten.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LocalizerConfig {
    /// Which filter runs per boat.
    pub filter: FilterConfig,
    /// Age of the last accepted measurement after which a pose is flagged as coasting (s).
    pub coasting_after_s: f64,
    /// Age of the last accepted measurement after which a boat is no longer reported (s).
    pub forget_after_s: f64,
}

impl Default for LocalizerConfig {
    fn default() -> Self {
        Self {
            filter: FilterConfig::Kalman(KalmanConfig::default()),
            coasting_after_s: 0.15,
            forget_after_s: 10.0,
        }
    }
}

impl LocalizerConfig {
    /// The default settings with the paper's low-pass filter instead of the Kalman filter.
    pub fn low_pass() -> Self {
        Self {
            filter: FilterConfig::LowPass(LowPassConfig::default()),
            ..Self::default()
        }
    }
}

/// Why a localizer cannot be made.
#[derive(Debug, Error, PartialEq)]
pub enum LocalizerError {
    /// The Kalman filter's settings are not valid.
    #[error(transparent)]
    Kalman(#[from] KalmanConfigError),
    /// The low-pass filter's settings are not valid.
    #[error(transparent)]
    LowPass(#[from] LowPassConfigError),
    /// A localizer duration is not finite and positive.
    #[error("localizer parameter {name} is {value}, it must be finite and positive")]
    NotPositive {
        /// The parameter at fault.
        name: &'static str,
        /// Its value (s).
        value: f64,
    },
}

/// Why a detection could not be fused.
#[derive(Debug, Error, PartialEq)]
pub enum IngestError {
    /// The detection's camera has no calibration.
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
    /// The detection's pose or capture time is not finite.
    #[error("detection of boat {boat} by camera {camera} is not finite")]
    NonFinite {
        /// The camera that made it.
        camera: u32,
        /// The boat it is of.
        boat: u32,
    },
}

/// Counts of what happened to the detections.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct LocalizerStats {
    /// Detections that started (or restarted) a track.
    pub initialised: u64,
    /// Detections fused into a track.
    pub accepted: u64,
    /// Detections gated out as outliers.
    pub rejected: u64,
    /// Detections older than the filter accepts.
    pub too_old: u64,
}

#[derive(Debug, Clone)]
enum Filter {
    // Boxed: its covariance makes it ten times the size of the low-pass filter.
    Kalman(Box<KalmanFilter>),
    LowPass(LowPassFilter),
}

#[derive(Debug, Clone)]
struct Track {
    filter: Filter,
    last_update_s: f64,
}

/// Every boat's track from every camera's detections: world poses from camera-local ones, one
/// filter per boat.
#[derive(Debug, Clone)]
pub struct Localizer {
    calibration: Calibration,
    config: LocalizerConfig,
    /// A fresh filter, validated once, cloned for every new boat.
    blank: Filter,
    tracks: BTreeMap<u32, Track>,
    stats: LocalizerStats,
}

impl Localizer {
    /// A localizer with no tracks yet; fails if `config` is not valid.
    pub fn new(calibration: Calibration, config: LocalizerConfig) -> Result<Self, LocalizerError> {
        let blank = match config.filter {
            FilterConfig::Kalman(k) => Filter::Kalman(Box::new(KalmanFilter::new(k)?)),
            FilterConfig::LowPass(l) => Filter::LowPass(LowPassFilter::new(l)?),
        };
        for (name, value) in [
            ("coasting_after_s", config.coasting_after_s),
            ("forget_after_s", config.forget_after_s),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(LocalizerError::NotPositive { name, value });
            }
        }
        Ok(Self {
            calibration,
            config,
            blank,
            tracks: BTreeMap::new(),
            stats: LocalizerStats::default(),
        })
    }

    /// What happened to the detections so far.
    pub fn stats(&self) -> LocalizerStats {
        self.stats
    }

    /// Fuses one detection into its boat's track.
    pub fn ingest(&mut self, detection: &Detection) -> Result<UpdateOutcome, IngestError> {
        if !(detection.pose.is_finite() && detection.capture_time_s.is_finite()) {
            return Err(IngestError::NonFinite {
                camera: detection.camera,
                boat: detection.boat,
            });
        }
        let world = self.calibration.to_world(detection)?;
        let time = detection.capture_time_s;
        let blank = &self.blank;
        let track = self.tracks.entry(detection.boat).or_insert_with(|| Track {
            filter: blank.clone(),
            last_update_s: time,
        });
        let outcome = match &mut track.filter {
            Filter::Kalman(f) => f.update(time, &world),
            Filter::LowPass(f) => f.update(time, &world),
        };
        match outcome {
            UpdateOutcome::Initialised => {
                track.last_update_s = time;
                self.stats.initialised += 1;
            }
            UpdateOutcome::Accepted => {
                track.last_update_s = track.last_update_s.max(time);
                self.stats.accepted += 1;
            }
            UpdateOutcome::Rejected { .. } => self.stats.rejected += 1,
            UpdateOutcome::TooOld => self.stats.too_old += 1,
        }
        Ok(outcome)
    }

    /// One boat's pose at `time_s`, if it was seen within `forget_after_s`.
    pub fn pose_at(&self, boat: u32, time_s: f64) -> Option<WorldPose> {
        let track = self.tracks.get(&boat)?;
        let age = time_s - track.last_update_s;
        if age > self.config.forget_after_s {
            return None;
        }
        let estimate = match &track.filter {
            Filter::Kalman(f) => f.estimate_at(time_s),
            Filter::LowPass(f) => f.estimate_at(time_s),
        }?;
        Some(WorldPose {
            boat,
            estimate,
            last_update_s: track.last_update_s,
            coasting: age > self.config.coasting_after_s,
        })
    }

    /// Every boat seen within `forget_after_s`, by boat id, at `time_s`.
    pub fn poses_at(&self, time_s: f64) -> Vec<WorldPose> {
        self.tracks
            .keys()
            .filter_map(|&boat| self.pose_at(boat, time_s))
            .collect()
    }
}
