//! Camera-local to world: each camera's extrinsic calibration is its local frame's pose in the world.

use std::collections::BTreeMap;

use flotilla_model::Detection;
use flotilla_model::Pose2;
use thiserror::Error;

/// Why a calibration cannot be made or used.
#[derive(Debug, Error, PartialEq)]
pub enum CalibrationError {
    /// The camera of this id is calibrated twice.
    #[error("camera {0} is calibrated twice")]
    Duplicate(u32),
    /// The camera of this id has a pose that is not finite.
    #[error("camera {0} has a non-finite calibration")]
    NonFinite(u32),
    /// A detection names a camera of this id that has no calibration.
    #[error("no calibration for camera {0}")]
    UnknownCamera(u32),
}

/// The extrinsic calibration of every camera.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Calibration {
    cameras: BTreeMap<u32, Pose2>,
}

impl Calibration {
    /// A calibration from each camera's id and its pose in the world frame; fails on a camera given
    /// twice or a pose that is not finite.
    pub fn new(cameras: impl IntoIterator<Item = (u32, Pose2)>) -> Result<Self, CalibrationError> {
        let mut map = BTreeMap::new();
        for (camera, pose) in cameras {
            if !pose.is_finite() {
                return Err(CalibrationError::NonFinite(camera));
            }
            if map.insert(camera, pose).is_some() {
                return Err(CalibrationError::Duplicate(camera));
            }
        }
        Ok(Self { cameras: map })
    }

    /// The world pose of camera `camera`, if it is calibrated.
    pub fn camera(&self, camera: u32) -> Option<&Pose2> {
        self.cameras.get(&camera)
    }

    /// The detection's pose in the world frame.
    pub fn to_world(&self, detection: &Detection) -> Result<Pose2, CalibrationError> {
        let extrinsic = self
            .cameras
            .get(&detection.camera)
            .ok_or(CalibrationError::UnknownCamera(detection.camera))?;
        Ok(extrinsic.compose(&detection.pose))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_local_detection_maps_through_its_cameras_pose() {
        let calibration =
            Calibration::new([(2, Pose2::new(1.5, 0.0, std::f64::consts::PI))]).unwrap();
        let detection = Detection {
            camera: 2,
            boat: 0,
            capture_time_s: 0.0,
            pose: Pose2::new(0.5, 0.25, 0.1),
        };
        let world = calibration.to_world(&detection).unwrap();
        assert!((world.x - 1.0).abs() < 1e-12 && (world.y + 0.25).abs() < 1e-12);
        assert!(
            (world.heading - flotilla_model::wrap_angle(std::f64::consts::PI + 0.1)).abs() < 1e-12
        );
        let unknown = Detection {
            camera: 7,
            ..detection
        };
        assert_eq!(
            calibration.to_world(&unknown),
            Err(CalibrationError::UnknownCamera(7))
        );
    }

    #[test]
    fn duplicate_and_non_finite_calibrations_are_rejected() {
        let p = Pose2::default();
        assert_eq!(
            Calibration::new([(1, p), (1, p)]),
            Err(CalibrationError::Duplicate(1))
        );
        assert_eq!(
            Calibration::new([(3, Pose2::new(f64::NAN, 0.0, 0.0))]),
            Err(CalibrationError::NonFinite(3))
        );
    }
}
