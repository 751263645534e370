//! Overhead cameras (paper VI-B): each sees part of the workspace and reports every fiducial it
//! detects in its own local frame, with noise, dropouts, outliers and occlusions.
//!
//! A camera's extrinsic calibration is the pose of its local frame in the world. The localizer is
//! given `calibration`; the camera really sits at `calibration` composed with `calibration_error`,
//! so a non-zero error makes the world positions of one camera disagree with its neighbours' (the
//! paper's jumps at the camera boundaries at x = -3 m and 0 m, see `paper_rig`).

use std::f64::consts::PI;

use nalgebra::Vector2;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::noise::{standard_normal, stream, streams};
use crate::world::GroundTruth;
use flotilla_model::camera::{CameraParams, Detection, Frame, FIDUCIAL_SIDE_M};
use flotilla_model::geometry::{wrap_angle, Pose2, Rect};

/// Measurement imperfections shared by the cameras.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraNoise {
    /// Standard deviation of each position coordinate (m): 1.4 cm per axis is about 2 cm in the plane.
    pub position_sigma_m: f64,
    /// Standard deviation of the heading (rad).
    pub heading_sigma_rad: f64,
    /// Chance that a visible fiducial is missed in one frame.
    pub dropout_probability: f64,
    /// Chance that a detection is wild: off by up to `outlier_range_m` per axis, any heading.
    pub outlier_probability: f64,
    /// How far off a wild detection may be, per axis (m).
    pub outlier_range_m: f64,
    /// Standard deviation of the time between frames around the nominal period (s).
    pub frame_jitter_s: f64,
}

impl Default for CameraNoise {
    fn default() -> Self {
        Self {
            position_sigma_m: 0.014,
            heading_sigma_rad: 0.02,
            dropout_probability: 0.05,
            outlier_probability: 0.01,
            outlier_range_m: 0.5,
            frame_jitter_s: 0.002,
        }
    }
}

/// A region in which no camera sees a fiducial for a while (the quadrotor's shadow).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Occlusion {
    /// The world rectangle no camera sees into.
    pub region: Rect,
    /// Pool time the occlusion begins (s).
    pub start_s: f64,
    /// Pool time it ends (s).
    pub end_s: f64,
}

/// Why a camera cannot be made.
#[derive(Debug, Error, PartialEq)]
pub enum CameraError {
    /// The frame rate is not finite and positive.
    #[error("camera {camera}: rate {rate} Hz must be finite and positive")]
    BadRate {
        /// The camera.
        camera: u32,
        /// Its rate (Hz).
        rate: f64,
    },
    /// The coverage rectangle is empty or not finite.
    #[error("camera {camera}: coverage rectangle is empty or not finite")]
    BadCoverage {
        /// The camera.
        camera: u32,
    },
    /// The calibration, its error or the clock offset is not finite.
    #[error("camera {camera}: calibration, error or clock offset is not finite")]
    NonFinite {
        /// The camera.
        camera: u32,
    },
    /// A noise parameter is out of its range.
    #[error("camera noise parameter {name} is {value}: {expected}")]
    BadNoise {
        /// The parameter at fault.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The range it must lie in.
        expected: &'static str,
    },
}

/// One simulated camera.
#[derive(Debug, Clone)]
pub struct Camera {
    params: CameraParams,
    noise: CameraNoise,
    occlusions: Vec<Occlusion>,
    rng: ChaCha8Rng,
    next_frame_s: f64,
}

impl Camera {
    /// A camera with `params`, `noise` and `occlusions`, its noise drawn from `seed`; fails on
    /// parameters out of range.
    pub fn new(
        params: CameraParams,
        noise: CameraNoise,
        occlusions: Vec<Occlusion>,
        seed: u64,
    ) -> Result<Self, CameraError> {
        let camera = params.id;
        if !(params.rate_hz.is_finite() && params.rate_hz > 0.0) {
            return Err(CameraError::BadRate {
                camera,
                rate: params.rate_hz,
            });
        }
        if !params.coverage.is_valid() {
            return Err(CameraError::BadCoverage { camera });
        }
        if !(params.calibration.is_finite()
            && params.calibration_error.is_finite()
            && params.clock_offset_s.is_finite())
        {
            return Err(CameraError::NonFinite { camera });
        }
        validate_noise(&noise)?;
        let mut rng = stream(seed, streams::CAMERA_BASE + u64::from(camera));
        // Cameras are not synchronised: each starts at a random point of its period.
        let next_frame_s = rng.gen::<f64>() / params.rate_hz;
        Ok(Self {
            params,
            noise,
            occlusions,
            rng,
            next_frame_s,
        })
    }

    /// The camera's parameters.
    pub fn params(&self) -> &CameraParams {
        &self.params
    }

    /// Where the camera's local frame really is in the world.
    pub fn true_pose(&self) -> Pose2 {
        self.params
            .calibration
            .compose(&self.params.calibration_error)
    }

    fn visible(&self, time_s: f64, position: Vector2<f64>) -> bool {
        let c = &self.params.coverage;
        let half = FIDUCIAL_SIDE_M / 2.0;
        let in_view = position.x >= c.min_x + half
            && position.x <= c.max_x - half
            && position.y >= c.min_y + half
            && position.y <= c.max_y - half;
        in_view
            && !self.occlusions.iter().any(|o| {
                time_s >= o.start_s && time_s < o.end_s && o.region.contains(position.x, position.y)
            })
    }

    /// A frame of the boats at `truth` if one is due at pool time `time_s`, else `None`.
    ///
    /// Call it at every world step; the capture time is that step's time in the host's clock.
    pub fn observe(&mut self, time_s: f64, truth: &[GroundTruth]) -> Option<Frame> {
        if time_s < self.next_frame_s {
            return None;
        }
        let period = 1.0 / self.params.rate_hz;
        let jitter = (standard_normal(&mut self.rng) * self.noise.frame_jitter_s)
            .clamp(-period / 2.0, period / 2.0);
        self.next_frame_s = (self.next_frame_s + period + jitter).max(time_s + period / 2.0);
        let capture_time_s = time_s + self.params.clock_offset_s;
        let camera_pose = self.true_pose();
        let mut detections = Vec::new();
        for boat in truth {
            if !self.visible(time_s, boat.pose.position())
                || self.rng.gen_bool(self.noise.dropout_probability)
            {
                continue;
            }
            let exact = boat.pose.relative_to(&camera_pose);
            let pose = if self.rng.gen_bool(self.noise.outlier_probability) {
                let r = self.noise.outlier_range_m;
                Pose2::new(
                    exact.x + self.rng.gen_range(-r..=r),
                    exact.y + self.rng.gen_range(-r..=r),
                    self.rng.gen_range(-PI..PI),
                )
            } else {
                let n = &self.noise;
                Pose2::new(
                    exact.x + n.position_sigma_m * standard_normal(&mut self.rng),
                    exact.y + n.position_sigma_m * standard_normal(&mut self.rng),
                    wrap_angle(
                        exact.heading + n.heading_sigma_rad * standard_normal(&mut self.rng),
                    ),
                )
            };
            detections.push(Detection {
                camera: self.params.id,
                boat: boat.boat,
                capture_time_s,
                pose,
            });
        }
        Some(Frame {
            camera: self.params.id,
            capture_time_s,
            detections,
        })
    }
}

fn validate_noise(noise: &CameraNoise) -> Result<(), CameraError> {
    for (name, value) in [
        ("dropout_probability", noise.dropout_probability),
        ("outlier_probability", noise.outlier_probability),
    ] {
        if !(0.0..=1.0).contains(&value) {
            return Err(CameraError::BadNoise {
                name,
                value,
                expected: "a probability in [0, 1]",
            });
        }
    }
    for (name, value) in [
        ("position_sigma_m", noise.position_sigma_m),
        ("heading_sigma_rad", noise.heading_sigma_rad),
        ("outlier_range_m", noise.outlier_range_m),
        ("frame_jitter_s", noise.frame_jitter_s),
    ] {
        if !(value.is_finite() && value >= 0.0) {
            return Err(CameraError::BadNoise {
                name,
                value,
                expected: "finite and not negative",
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use flotilla_model::geometry::Twist2;
    use flotilla_model::paper_rig;

    fn truth_at(x: f64, y: f64) -> Vec<GroundTruth> {
        vec![GroundTruth {
            boat: 3,
            time_s: 0.0,
            pose: Pose2::new(x, y, 0.4),
            velocity: Twist2::default(),
        }]
    }

    fn run(camera: &mut Camera, truth: &[GroundTruth], seconds: f64) -> Vec<Frame> {
        (0..(seconds * 100.0) as usize)
            .filter_map(|k| camera.observe(k as f64 * 0.01, truth))
            .collect()
    }

    #[test]
    fn detections_in_the_local_frame_map_back_to_the_truth_through_the_calibration() {
        let params = paper_rig(false)[1];
        let noise = CameraNoise {
            outlier_probability: 0.0,
            dropout_probability: 0.0,
            ..CameraNoise::default()
        };
        let mut camera = Camera::new(params, noise, vec![], 5).unwrap();
        let truth = truth_at(-1.5, 0.6);
        let frames = run(&mut camera, &truth, 10.0);
        let rate = frames.len() as f64 / 10.0;
        assert!((rate - 25.0).abs() < 1.5, "frame rate {rate}");
        let world: Vec<Pose2> = frames
            .iter()
            .flat_map(|f| &f.detections)
            .map(|d| params.calibration.compose(&d.pose))
            .collect();
        let n = world.len() as f64;
        let mean_x = world.iter().map(|p| p.x).sum::<f64>() / n;
        let rms = (world
            .iter()
            .map(|p| (p.x + 1.5).powi(2) + (p.y - 0.6).powi(2))
            .sum::<f64>()
            / n)
            .sqrt();
        assert!((mean_x + 1.5).abs() < 0.003, "mean {mean_x}");
        assert!(
            rms > 0.015 && rms < 0.025,
            "noise {rms} m, about 2 cm expected"
        );
        // The local frame is turned by the camera's heading: local and world coordinates differ.
        assert!((frames[0].detections[0].pose.x - (-1.5)).abs() > 0.3);
    }

    #[test]
    fn a_calibration_error_shifts_world_positions_by_the_error() {
        let params = paper_rig(true)[1];
        let noise = CameraNoise {
            position_sigma_m: 0.0,
            heading_sigma_rad: 0.0,
            outlier_probability: 0.0,
            dropout_probability: 0.0,
            ..CameraNoise::default()
        };
        let mut camera = Camera::new(params, noise, vec![], 5).unwrap();
        let frames = run(&mut camera, &truth_at(-1.5, 0.0), 0.5);
        let d = frames[0].detections[0];
        let believed = params.calibration.compose(&d.pose);
        let offset = ((believed.x + 1.5).powi(2) + believed.y.powi(2)).sqrt();
        assert!(offset > 0.03 && offset < 0.07, "offset {offset}");
    }

    #[test]
    fn occlusion_dropouts_outliers_and_coverage_remove_or_corrupt_detections() {
        let params = paper_rig(false)[2];
        let occlusion = Occlusion {
            region: Rect::centred(1.0, 0.0, 1.0, 1.0),
            start_s: 2.0,
            end_s: 4.0,
        };
        let mut camera = Camera::new(params, CameraNoise::default(), vec![occlusion], 9).unwrap();
        let truth = truth_at(1.0, 0.0);
        let frames = run(&mut camera, &truth, 20.0);
        let seen = |f: &&Frame| !f.detections.is_empty();
        let shadowed = frames
            .iter()
            .filter(|f| f.capture_time_s >= 2.0 && f.capture_time_s < 4.0);
        assert_eq!(shadowed.filter(seen).count(), 0);
        let open: Vec<&Frame> = frames.iter().filter(|f| f.capture_time_s >= 4.0).collect();
        let missed =
            open.iter().filter(|f| f.detections.is_empty()).count() as f64 / open.len() as f64;
        assert!(missed > 0.01 && missed < 0.1, "dropout rate {missed}");
        let wild = open
            .iter()
            .flat_map(|f| &f.detections)
            .filter(|d| {
                let p = params.calibration.compose(&d.pose);
                (p.x - 1.0).abs() > 0.1 || p.y.abs() > 0.1
            })
            .count();
        assert!(wild >= 1, "some outliers expected in 16 s at 28 Hz");
        let mut far = Camera::new(params, CameraNoise::default(), vec![], 9).unwrap();
        assert!(run(&mut far, &truth_at(-3.0, 0.0), 1.0)
            .iter()
            .all(|f| f.detections.is_empty()));
    }

    #[test]
    fn the_same_seed_gives_the_same_frames() {
        let params = paper_rig(false)[0];
        let mut a = Camera::new(params, CameraNoise::default(), vec![], 1).unwrap();
        let mut b = Camera::new(params, CameraNoise::default(), vec![], 1).unwrap();
        let truth = truth_at(-4.0, 0.3);
        assert_eq!(run(&mut a, &truth, 3.0), run(&mut b, &truth, 3.0));
    }

    #[test]
    fn bad_camera_parameters_are_rejected() {
        let mut params = paper_rig(false)[0];
        params.rate_hz = 0.0;
        assert!(matches!(
            Camera::new(params, CameraNoise::default(), vec![], 1),
            Err(CameraError::BadRate { camera: 0, .. })
        ));
        let noise = CameraNoise {
            dropout_probability: 1.5,
            ..CameraNoise::default()
        };
        assert!(matches!(
            Camera::new(paper_rig(false)[0], noise, vec![], 1),
            Err(CameraError::BadNoise { .. })
        ));
    }
}
