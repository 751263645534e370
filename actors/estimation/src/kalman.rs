//! A Kalman filter per boat on (x, y, heading) with velocity states.
//!
//! - Model: constant velocity in each of x, y and heading (world frame), driven by white
//!   acceleration noise of spectral density `acceleration_noise` (m^2/s^3) and
//!   `yaw_acceleration_noise` (rad^2/s^3).
//! - Heading is kept in (-pi, pi] and every heading innovation is wrapped, so a boat pointing
//!   west does not flip between +pi and -pi.
//! - Outliers are gated by the Mahalanobis distance of the innovation against the chi-square
//!   quantile for 3 degrees of freedom (99.9 %: 16.27). After `reinitialise_after` rejections in a
//!   row the track is taken as lost and restarted at the next measurement.
//! - Without measurements the filter coasts: predictions carry on and the covariance grows.
//! - Measurements from several cameras are fused by sequential updates. One that arrives up to
//!   `max_lag_s` late (cameras are not synchronised) is applied with the measurement model
//!   predicted back to its capture time, z = H F(-lag) x, rather than dropped.

use flotilla_model::{wrap_angle, Estimate, Pose2, Twist2};
use nalgebra::{Matrix2, Matrix3, SMatrix, SVector};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::estimate::UpdateOutcome;

type Vector6 = SVector<f64, 6>;
type Matrix6 = SMatrix<f64, 6, 6>;
type Matrix3x6 = SMatrix<f64, 3, 6>;

/// The chi-square 99.9 % quantile for 3 degrees of freedom.
pub const CHI2_3DOF_999: f64 = 16.266;

/// The Kalman filter's noise model, outlier gate and track handling.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct KalmanConfig {
    /// Measurement noise of each position coordinate (m) and of the heading (rad).
    pub position_sigma_m: f64,
    /// Measurement noise of the heading (rad).
    pub heading_sigma_rad: f64,
    /// Spectral density of the white acceleration noise in x and y (m^2/s^3).
    pub acceleration_noise: f64,
    /// Spectral density of the white yaw acceleration noise (rad^2/s^3).
    pub yaw_acceleration_noise: f64,
    /// Mahalanobis gate on the innovation: a measurement whose squared distance exceeds it is an
    /// outlier.
    pub gate_chi2: f64,
    /// How late a measurement may arrive and still be fused, predicted back to its capture time
    /// (s).
    pub max_lag_s: f64,
    /// Rejections in a row after which the track is taken as lost and restarted.
    pub reinitialise_after: u32,
    /// Velocity uncertainty of a new track (m/s, rad/s).
    pub initial_velocity_sigma_m_s: f64,
    /// Yaw-rate uncertainty of a new track (rad/s).
    pub initial_yaw_rate_sigma_rad_s: f64,
}

impl Default for KalmanConfig {
    /// Tuned to the cameras (2 cm, 1 degree) and to hulls that accelerate at a few cm/s^2.
    fn default() -> Self {
        Self {
            position_sigma_m: 0.014,
            heading_sigma_rad: 0.02,
            acceleration_noise: 0.0005,
            yaw_acceleration_noise: 0.02,
            gate_chi2: CHI2_3DOF_999,
            max_lag_s: 0.25,
            reinitialise_after: 10,
            initial_velocity_sigma_m_s: 0.3,
            initial_yaw_rate_sigma_rad_s: 0.5,
        }
    }
}

/// A [`KalmanConfig`] parameter that is not finite and positive.
#[derive(Debug, Error, PartialEq)]
#[error("Kalman parameter {name} is {value}, it must be finite and positive")]
pub struct KalmanConfigError {
    /// The parameter at fault.
    pub name: &'static str,
    /// Its value.
    pub value: f64,
}

impl KalmanConfig {
    /// Checks that every parameter is finite and positive.
    pub fn validate(&self) -> Result<(), KalmanConfigError> {
        for (name, value) in [
            ("position_sigma_m", self.position_sigma_m),
            ("heading_sigma_rad", self.heading_sigma_rad),
            ("acceleration_noise", self.acceleration_noise),
            ("yaw_acceleration_noise", self.yaw_acceleration_noise),
            ("gate_chi2", self.gate_chi2),
            ("max_lag_s", self.max_lag_s),
            ("reinitialise_after", f64::from(self.reinitialise_after)),
            (
                "initial_velocity_sigma_m_s",
                self.initial_velocity_sigma_m_s,
            ),
            (
                "initial_yaw_rate_sigma_rad_s",
                self.initial_yaw_rate_sigma_rad_s,
            ),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(KalmanConfigError { name, value });
            }
        }
        Ok(())
    }

    fn measurement_noise(&self) -> Matrix3<f64> {
        let p = self.position_sigma_m.powi(2);
        Matrix3::from_diagonal(&nalgebra::Vector3::new(
            p,
            p,
            self.heading_sigma_rad.powi(2),
        ))
    }
}

#[derive(Debug, Clone, PartialEq)]
struct Track {
    time_s: f64,
    state: Vector6,
    covariance: Matrix6,
}

/// One boat's filter.
#[derive(Debug, Clone, PartialEq)]
pub struct KalmanFilter {
    config: KalmanConfig,
    track: Option<Track>,
    rejections: u32,
}

fn transition(dt: f64) -> Matrix6 {
    let mut f = Matrix6::identity();
    for i in 0..3 {
        f[(i, i + 3)] = dt;
    }
    f
}

fn process_noise(config: &KalmanConfig, dt: f64) -> Matrix6 {
    let mut q = Matrix6::zeros();
    let densities = [
        config.acceleration_noise,
        config.acceleration_noise,
        config.yaw_acceleration_noise,
    ];
    for (i, density) in densities.into_iter().enumerate() {
        q[(i, i)] = density * dt.powi(3) / 3.0;
        q[(i, i + 3)] = density * dt.powi(2) / 2.0;
        q[(i + 3, i)] = density * dt.powi(2) / 2.0;
        q[(i + 3, i + 3)] = density * dt;
    }
    q
}

impl KalmanFilter {
    /// A filter with no track yet; fails if `config` is not valid.
    pub fn new(config: KalmanConfig) -> Result<Self, KalmanConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            track: None,
            rejections: 0,
        })
    }

    fn initialise(&mut self, time_s: f64, z: &Pose2) {
        let mut covariance = Matrix6::zeros();
        let c = &self.config;
        let v = c.initial_velocity_sigma_m_s.powi(2);
        let diagonal = [
            c.position_sigma_m.powi(2),
            c.position_sigma_m.powi(2),
            c.heading_sigma_rad.powi(2),
            v,
            v,
            c.initial_yaw_rate_sigma_rad_s.powi(2),
        ];
        for (i, d) in diagonal.into_iter().enumerate() {
            covariance[(i, i)] = d;
        }
        self.track = Some(Track {
            time_s,
            state: Vector6::new(z.x, z.y, wrap_angle(z.heading), 0.0, 0.0, 0.0),
            covariance,
        });
        self.rejections = 0;
    }

    /// Whether the filter has a track.
    pub fn is_tracking(&self) -> bool {
        self.track.is_some()
    }

    /// Fuses one world-frame measurement captured at `time_s`.
    pub fn update(&mut self, time_s: f64, z: &Pose2) -> UpdateOutcome {
        if !(time_s.is_finite() && z.is_finite()) {
            return UpdateOutcome::Rejected {
                distance: f64::INFINITY,
            };
        }
        let Some(track) = &mut self.track else {
            self.initialise(time_s, z);
            return UpdateOutcome::Initialised;
        };
        let lag = track.time_s - time_s;
        if lag > self.config.max_lag_s {
            return UpdateOutcome::TooOld;
        }
        if lag < 0.0 {
            let dt = -lag;
            let f = transition(dt);
            let q = process_noise(&self.config, dt);
            track.state = f * track.state;
            track.state[2] = wrap_angle(track.state[2]);
            track.covariance = f * track.covariance * f.transpose() + q;
            track.time_s = time_s;
        }
        let back = lag.max(0.0);
        let mut h = Matrix3x6::zeros();
        for i in 0..3 {
            h[(i, i)] = 1.0;
            h[(i, i + 3)] = -back;
        }
        let predicted = h * track.state;
        let innovation = nalgebra::Vector3::new(
            z.x - predicted[0],
            z.y - predicted[1],
            wrap_angle(z.heading - predicted[2]),
        );
        let r = self.config.measurement_noise();
        let s = h * track.covariance * h.transpose() + r;
        let Some(s_inverse) = s.try_inverse() else {
            return UpdateOutcome::Rejected {
                distance: f64::INFINITY,
            };
        };
        let distance = (innovation.transpose() * s_inverse * innovation)[(0, 0)];
        if distance > self.config.gate_chi2 {
            self.rejections += 1;
            if self.rejections >= self.config.reinitialise_after {
                self.initialise(time_s, z);
                return UpdateOutcome::Initialised;
            }
            return UpdateOutcome::Rejected { distance };
        }
        let gain = track.covariance * h.transpose() * s_inverse;
        track.state += gain * innovation;
        track.state[2] = wrap_angle(track.state[2]);
        // Joseph form: keeps the covariance symmetric and positive.
        let keep = Matrix6::identity() - gain * h;
        track.covariance = keep * track.covariance * keep.transpose() + gain * r * gain.transpose();
        self.rejections = 0;
        UpdateOutcome::Accepted
    }

    /// The belief at `time_s`: predicted forward (coasting, with grown covariance) or back.
    pub fn estimate_at(&self, time_s: f64) -> Option<Estimate> {
        let track = self.track.as_ref()?;
        let dt = time_s - track.time_s;
        let f = transition(dt);
        let state = f * track.state;
        let mut covariance = f * track.covariance * f.transpose();
        if dt > 0.0 {
            covariance += process_noise(&self.config, dt);
        }
        let position: Matrix2<f64> = covariance.fixed_view::<2, 2>(0, 0).into_owned();
        Some(Estimate {
            time_s,
            pose: Pose2::new(state[0], state[1], wrap_angle(state[2])),
            velocity: Twist2::new(state[3], state[4], state[5]),
            position_sigma_m: largest_eigenvalue(&position).max(0.0).sqrt(),
            heading_sigma_rad: covariance[(2, 2)].max(0.0).sqrt(),
        })
    }
}

fn largest_eigenvalue(m: &Matrix2<f64>) -> f64 {
    let (a, b, d) = (m[(0, 0)], (m[(0, 1)] + m[(1, 0)]) / 2.0, m[(1, 1)]);
    let mean = (a + d) / 2.0;
    mean + (((a - d) / 2.0).powi(2) + b * b).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn filter() -> KalmanFilter {
        KalmanFilter::new(KalmanConfig::default()).unwrap()
    }

    #[test]
    fn a_wild_measurement_is_gated_out_and_a_good_one_accepted() {
        let mut f = filter();
        assert_eq!(
            f.update(0.0, &Pose2::new(1.0, 1.0, 0.0)),
            UpdateOutcome::Initialised
        );
        for k in 1..20 {
            assert_eq!(
                f.update(k as f64 * 0.04, &Pose2::new(1.0, 1.0, 0.0)),
                UpdateOutcome::Accepted
            );
        }
        assert!(matches!(
            f.update(0.8, &Pose2::new(1.4, 1.0, 0.0)),
            UpdateOutcome::Rejected { .. }
        ));
        assert_eq!(
            f.update(0.84, &Pose2::new(1.005, 1.0, 0.0)),
            UpdateOutcome::Accepted
        );
    }

    #[test]
    fn coasting_grows_the_covariance_and_extrapolates_the_velocity() {
        let mut f = filter();
        for k in 0..50 {
            let t = k as f64 * 0.04;
            f.update(t, &Pose2::new(0.1 * t, 0.0, 0.0));
        }
        let now = f.estimate_at(1.96).unwrap();
        let later = f.estimate_at(3.96).unwrap();
        assert!(later.position_sigma_m > 3.0 * now.position_sigma_m);
        assert!(
            (later.pose.x - 0.396).abs() < 0.03,
            "coasted to {}",
            later.pose.x
        );
        assert!((now.velocity.x - 0.1).abs() < 0.02);
    }

    #[test]
    fn heading_near_pi_stays_near_pi_across_the_wrap() {
        let mut f = filter();
        for k in 0..100 {
            let heading = if k % 2 == 0 {
                std::f64::consts::PI - 0.01
            } else {
                -std::f64::consts::PI + 0.01
            };
            assert_ne!(
                f.update(k as f64 * 0.04, &Pose2::new(0.0, 0.0, heading)),
                UpdateOutcome::TooOld
            );
        }
        let e = f.estimate_at(4.0).unwrap();
        assert!(
            e.pose.heading.abs() > std::f64::consts::PI - 0.02,
            "heading {}",
            e.pose.heading
        );
        assert!(e.velocity.yaw.abs() < 0.1);
    }

    #[test]
    fn a_slightly_late_measurement_is_fused_and_a_very_late_one_refused() {
        let mut f = filter();
        for k in 0..20 {
            f.update(k as f64 * 0.04, &Pose2::new(0.0, 0.0, 0.0));
        }
        let before = f.estimate_at(0.76).unwrap().position_sigma_m;
        assert_eq!(
            f.update(0.74, &Pose2::new(0.0, 0.0, 0.0)),
            UpdateOutcome::Accepted
        );
        assert!(f.estimate_at(0.76).unwrap().position_sigma_m < before);
        assert_eq!(
            f.update(0.2, &Pose2::new(0.0, 0.0, 0.0)),
            UpdateOutcome::TooOld
        );
    }

    #[test]
    fn a_track_that_jumped_for_good_is_restarted() {
        let mut f = filter();
        for k in 0..20 {
            f.update(k as f64 * 0.04, &Pose2::new(0.0, 0.0, 0.0));
        }
        let mut outcomes = Vec::new();
        for k in 20..40 {
            outcomes.push(f.update(k as f64 * 0.04, &Pose2::new(2.0, 0.0, 0.0)));
        }
        assert!(outcomes.contains(&UpdateOutcome::Initialised));
        assert!((f.estimate_at(1.6).unwrap().pose.x - 2.0).abs() < 0.05);
    }

    #[test]
    fn invalid_parameters_are_rejected() {
        let config = KalmanConfig {
            gate_chi2: -1.0,
            ..KalmanConfig::default()
        };
        assert_eq!(
            KalmanFilter::new(config),
            Err(KalmanConfigError {
                name: "gate_chi2",
                value: -1.0
            })
        );
    }
}
