//! The paper's baseline: an ad hoc first-order low-pass filter with outlier rejection (VI-B).
//!
//! Each accepted measurement moves the estimate a fraction 1 - exp(-dt / tau) of the way towards
//! it (heading along the shorter arc). A measurement further than `gate_position_m` or
//! `gate_heading_rad` from the estimate is rejected as an outlier; after `reset_after` rejections in
//! a row the filter restarts at the measurement. Between measurements the estimate holds still: it
//! does not predict, which is what makes it lag a moving boat. Its velocity is the same low-pass of
//! the estimate's finite differences.

use flotilla_model::{wrap_angle, Estimate, Pose2, Twist2};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::estimate::UpdateOutcome;

/// The low-pass filter's time constant, outlier gates and reset count.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LowPassConfig {
    /// Time constant of the first-order low-pass (s).
    pub time_constant_s: f64,
    /// A measurement further than this from the estimate is an outlier (m).
    pub gate_position_m: f64,
    /// A measurement whose heading is further than this from the estimate's is an outlier (rad).
    pub gate_heading_rad: f64,
    /// Rejections in a row after which the filter restarts at the measurement.
    pub reset_after: u32,
    /// Measurement noise it reports as its uncertainty (it keeps no covariance).
    pub position_sigma_m: f64,
    /// Heading noise it reports as its uncertainty (rad).
    pub heading_sigma_rad: f64,
}

impl Default for LowPassConfig {
    fn default() -> Self {
        Self {
            time_constant_s: 0.2,
            gate_position_m: 0.25,
            gate_heading_rad: 0.5,
            reset_after: 10,
            position_sigma_m: 0.014,
            heading_sigma_rad: 0.02,
        }
    }
}

/// A [`LowPassConfig`] parameter that is not finite and positive.
#[derive(Debug, Error, PartialEq)]
#[error("low-pass parameter {name} is {value}, it must be finite and positive")]
pub struct LowPassConfigError {
    /// The parameter at fault.
    pub name: &'static str,
    /// Its value.
    pub value: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct State {
    time_s: f64,
    pose: Pose2,
    velocity: Twist2,
}

/// One boat's low-pass filter.
#[derive(Debug, Clone, PartialEq)]
pub struct LowPassFilter {
    config: LowPassConfig,
    state: Option<State>,
    rejections: u32,
}

impl LowPassFilter {
    /// A filter with no estimate yet; fails if a parameter of `config` is not finite and positive.
    pub fn new(config: LowPassConfig) -> Result<Self, LowPassConfigError> {
        for (name, value) in [
            ("time_constant_s", config.time_constant_s),
            ("gate_position_m", config.gate_position_m),
            ("gate_heading_rad", config.gate_heading_rad),
            ("reset_after", f64::from(config.reset_after)),
            ("position_sigma_m", config.position_sigma_m),
            ("heading_sigma_rad", config.heading_sigma_rad),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(LowPassConfigError { name, value });
            }
        }
        Ok(Self {
            config,
            state: None,
            rejections: 0,
        })
    }

    /// Moves the estimate towards measurement `z` taken at `time_s`, or rejects it as an outlier.
    pub fn update(&mut self, time_s: f64, z: &Pose2) -> UpdateOutcome {
        if !(time_s.is_finite() && z.is_finite()) {
            return UpdateOutcome::Rejected {
                distance: f64::INFINITY,
            };
        }
        let restart = State {
            time_s,
            pose: Pose2::new(z.x, z.y, wrap_angle(z.heading)),
            velocity: Twist2::default(),
        };
        let Some(state) = &mut self.state else {
            self.state = Some(restart);
            return UpdateOutcome::Initialised;
        };
        let offset = ((z.x - state.pose.x).powi(2) + (z.y - state.pose.y).powi(2)).sqrt();
        let turn = wrap_angle(z.heading - state.pose.heading);
        if offset > self.config.gate_position_m || turn.abs() > self.config.gate_heading_rad {
            self.rejections += 1;
            if self.rejections >= self.config.reset_after {
                self.state = Some(restart);
                self.rejections = 0;
                return UpdateOutcome::Initialised;
            }
            return UpdateOutcome::Rejected { distance: offset };
        }
        self.rejections = 0;
        let dt = (time_s - state.time_s).max(0.0);
        let alpha = 1.0 - (-dt / self.config.time_constant_s).exp();
        let pose = Pose2::new(
            state.pose.x + alpha * (z.x - state.pose.x),
            state.pose.y + alpha * (z.y - state.pose.y),
            wrap_angle(state.pose.heading + alpha * turn),
        );
        if dt > 0.0 {
            let raw = Twist2::new(
                (pose.x - state.pose.x) / dt,
                (pose.y - state.pose.y) / dt,
                wrap_angle(pose.heading - state.pose.heading) / dt,
            );
            let v = state.velocity;
            state.velocity = Twist2::new(
                v.x + alpha * (raw.x - v.x),
                v.y + alpha * (raw.y - v.y),
                v.yaw + alpha * (raw.yaw - v.yaw),
            );
        }
        state.pose = pose;
        state.time_s = state.time_s.max(time_s);
        UpdateOutcome::Accepted
    }

    /// The last filtered pose, reported at `time_s` without prediction.
    pub fn estimate_at(&self, time_s: f64) -> Option<Estimate> {
        let state = self.state.as_ref()?;
        Some(Estimate {
            time_s,
            pose: state.pose,
            velocity: state.velocity,
            position_sigma_m: self.config.position_sigma_m,
            heading_sigma_rad: self.config.heading_sigma_rad,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_is_followed_with_the_time_constant_and_a_jump_is_rejected() {
        let mut f = LowPassFilter::new(LowPassConfig::default()).unwrap();
        f.update(0.0, &Pose2::new(0.0, 0.0, 0.0));
        f.update(0.2, &Pose2::new(0.1, 0.0, 0.0));
        let x = f.estimate_at(0.2).unwrap().pose.x;
        assert!((x - 0.1 * (1.0 - (-1.0f64).exp())).abs() < 1e-12, "{x}");
        assert!(matches!(
            f.update(0.24, &Pose2::new(1.0, 0.0, 0.0)),
            UpdateOutcome::Rejected { .. }
        ));
        assert_eq!(f.estimate_at(0.3).unwrap().pose.x, x);
    }

    #[test]
    fn a_zero_time_constant_is_rejected() {
        let config = LowPassConfig {
            time_constant_s: 0.0,
            ..LowPassConfig::default()
        };
        assert!(LowPassFilter::new(config).is_err());
    }
}
