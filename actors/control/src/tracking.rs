//! Trajectory tracking in all three degrees of freedom.
//!
//! PID on the pose error expressed in the body frame (surge, sway, yaw), with velocity
//! feed-forward: the reference velocity enters the derivative term and the hull's drag at that
//! velocity is added to the wrench, so a boat on a straight path at constant speed needs no error
//! to keep moving. The desired body wrench then goes through the thruster allocation.

use flotilla_model::thrusters::NonFiniteWrench;
use flotilla_model::{wrap_angle, HullParams, Pose2, ThrusterLayout, Twist2, Wrench2};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::trajectory::Reference;

/// Gains per body axis: surge, sway, yaw.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackingGains {
    /// Proportional gains (N/m, N/m, N m/rad).
    pub kp: [f64; 3],
    /// Derivative gains (N s/m, N s/m, N m s/rad).
    pub kd: [f64; 3],
    /// Integral gains (N/(m s), N/(m s), N m/(rad s)).
    pub ki: [f64; 3],
    /// Largest wrench the integral term may contribute (N, N, N m).
    pub integral_limit: [f64; 3],
}

impl TrackingGains {
    /// Critically damped second-order error dynamics: 0.8 rad/s in translation and 1.5 rad/s in yaw
    /// on the hull's effective inertia, less the damping its own linear drag already gives; the
    /// integral term at a quarter of that bandwidth.
    pub fn for_hull(hull: &HullParams) -> Self {
        let inertia = hull.effective_inertia();
        let omega = [0.8, 0.8, 1.5];
        let mut gains = Self {
            kp: [0.0; 3],
            kd: [0.0; 3],
            ki: [0.0; 3],
            integral_limit: [0.3, 0.3, 0.05],
        };
        for i in 0..3 {
            gains.kp[i] = inertia[i] * omega[i] * omega[i];
            gains.kd[i] = (2.0 * inertia[i] * omega[i] - hull.linear_drag[i]).max(0.0);
            gains.ki[i] = gains.kp[i] * omega[i] / 4.0;
        }
        gains
    }

    fn is_valid(&self) -> bool {
        [self.kp, self.kd, self.ki, self.integral_limit]
            .iter()
            .flatten()
            .all(|g| g.is_finite() && *g >= 0.0)
    }
}

/// Why a control step could not be computed.
#[derive(Debug, Error, PartialEq)]
pub enum TrackingError {
    /// A gain is not finite or is negative.
    #[error("gains must be finite and not negative")]
    BadGains,
    /// The time step is not finite or is negative (s).
    #[error("time step {0} s must be finite and not negative")]
    BadStep(f64),
    /// The pose, velocity or reference is not finite.
    #[error("pose, velocity or reference is not finite")]
    NonFinite,
    /// The thrust allocation was handed a non-finite wrench.
    #[error(transparent)]
    Allocation(#[from] NonFiniteWrench),
}

/// What the controller asks of the thrusters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Actuation {
    /// Desired body wrench.
    pub wrench: Wrench2,
    /// Jet forces that produce it, or its largest reachable multiple.
    pub thrust_n: [f64; 4],
}

/// A 3-DOF trajectory tracker: PID on the body-frame pose error with drag feed-forward, its wrench
/// allocated to the four jets.
#[derive(Debug, Clone, PartialEq)]
pub struct Tracker {
    gains: TrackingGains,
    hull: HullParams,
    layout: ThrusterLayout,
    integral: [f64; 3],
}

impl Tracker {
    /// A tracker with `gains` for `hull` driving the jets of `layout`; fails if a gain is not
    /// finite or is negative.
    pub fn new(
        gains: TrackingGains,
        hull: HullParams,
        layout: ThrusterLayout,
    ) -> Result<Self, TrackingError> {
        if !gains.is_valid() {
            return Err(TrackingError::BadGains);
        }
        Ok(Self {
            gains,
            hull,
            layout,
            integral: [0.0; 3],
        })
    }

    /// The paper's module with the default gains and jets.
    pub fn for_module() -> Self {
        let hull = HullParams::default();
        Self {
            gains: TrackingGains::for_hull(&hull),
            hull,
            layout: ThrusterLayout::default(),
            integral: [0.0; 3],
        }
    }

    /// The jets the tracker allocates to.
    pub fn layout(&self) -> &ThrusterLayout {
        &self.layout
    }

    /// Forgets the integral (after the thrusters were off).
    pub fn reset(&mut self) {
        self.integral = [0.0; 3];
    }

    /// One control step of `dt` seconds from the estimated pose and world velocity.
    pub fn update(
        &mut self,
        dt: f64,
        pose: &Pose2,
        velocity: &Twist2,
        reference: &Reference,
    ) -> Result<Actuation, TrackingError> {
        if !(dt.is_finite() && dt >= 0.0) {
            return Err(TrackingError::BadStep(dt));
        }
        if !(pose.is_finite()
            && velocity.is_finite()
            && reference.pose.is_finite()
            && reference.velocity.is_finite())
        {
            return Err(TrackingError::NonFinite);
        }
        let error_world = reference.pose.position() - pose.position();
        let error = pose.unrotate(error_world);
        let errors = [
            error.x,
            error.y,
            wrap_angle(reference.pose.heading - pose.heading),
        ];
        let v_ref = pose.unrotate(reference.velocity.linear());
        let v = pose.unrotate(velocity.linear());
        let rates = [
            v_ref.x - v.x,
            v_ref.y - v.y,
            reference.velocity.yaw - velocity.yaw,
        ];
        let feed_forward = self
            .hull
            .drag(Twist2::new(v_ref.x, v_ref.y, reference.velocity.yaw));
        let feed_forward = [feed_forward.x, feed_forward.y, feed_forward.yaw];
        let g = &self.gains;
        let mut wrench = [0.0; 3];
        for i in 0..3 {
            if g.ki[i] > 0.0 {
                let bound = g.integral_limit[i] / g.ki[i];
                self.integral[i] = (self.integral[i] + errors[i] * dt).clamp(-bound, bound);
            }
            wrench[i] = g.kp[i] * errors[i]
                + g.kd[i] * rates[i]
                + g.ki[i] * self.integral[i]
                + feed_forward[i];
        }
        let wrench = Wrench2::new(wrench[0], wrench[1], wrench[2]);
        let thrust_n = self.layout.allocate(&wrench)?;
        Ok(Actuation { wrench, thrust_n })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_error_ahead_and_to_port_pushes_forward_and_sideways() {
        let mut tracker = Tracker::for_module();
        let pose = Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        // The reference lies north (ahead, for a boat facing north) and west (to port).
        let reference = Reference {
            pose: Pose2::new(-0.05, 0.1, std::f64::consts::FRAC_PI_2),
            velocity: Twist2::default(),
        };
        let a = tracker
            .update(0.01, &pose, &Twist2::default(), &reference)
            .unwrap();
        assert!(
            a.wrench.x > 0.0 && a.wrench.y > 0.0 && a.wrench.yaw.abs() < 1e-9,
            "{:?}",
            a.wrench
        );
        let produced = tracker.layout().wrench(&a.thrust_n);
        assert!((produced.x - a.wrench.x).abs() < 1e-9 && (produced.y - a.wrench.y).abs() < 1e-9);
    }

    #[test]
    fn on_the_reference_at_speed_only_the_drag_feed_forward_remains() {
        let mut tracker = Tracker::for_module();
        let v = Twist2::new(0.1, 0.0, 0.0);
        let reference = Reference {
            pose: Pose2::default(),
            velocity: v,
        };
        let a = tracker
            .update(0.01, &Pose2::default(), &v, &reference)
            .unwrap();
        let drag = HullParams::default().drag(v);
        assert!((a.wrench.x - drag.x).abs() < 1e-12 && a.wrench.y.abs() < 1e-12);
    }

    #[test]
    fn the_integral_term_is_bounded() {
        let mut tracker = Tracker::for_module();
        let reference = Reference {
            pose: Pose2::new(0.05, 0.0, 0.0),
            velocity: Twist2::default(),
        };
        let mut last = 0.0;
        for _ in 0..100_000 {
            last = tracker
                .update(0.01, &Pose2::default(), &Twist2::default(), &reference)
                .unwrap()
                .wrench
                .x;
        }
        let gains = TrackingGains::for_hull(&HullParams::default());
        assert!((last - (gains.kp[0] * 0.05 + gains.integral_limit[0])).abs() < 1e-9);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let mut tracker = Tracker::for_module();
        let r = Reference::default();
        let nan = Pose2::new(f64::NAN, 0.0, 0.0);
        assert_eq!(
            tracker.update(0.01, &nan, &Twist2::default(), &r),
            Err(TrackingError::NonFinite)
        );
        assert_eq!(
            tracker.update(-1.0, &Pose2::default(), &Twist2::default(), &r),
            Err(TrackingError::BadStep(-1.0))
        );
        let mut gains = TrackingGains::for_hull(&HullParams::default());
        gains.kp[0] = -1.0;
        assert_eq!(
            Tracker::new(gains, HullParams::default(), ThrusterLayout::default()),
            Err(TrackingError::BadGains)
        );
    }
}
