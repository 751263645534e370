//! Time-parameterised piecewise-linear paths: waypoints with times, sampled for pose and velocity.
//!
//! Before the first waypoint the reference is the first pose, after the last the last pose, both
//! at rest; in between, position and heading (along the shorter arc) are interpolated linearly and
//! the velocity is the segment's. Station keeping is a trajectory of one waypoint.

use flotilla_model::{wrap_angle, Pose2, Twist2, Waypoint};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Where the boat should be and how fast it should move (world frame).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Reference {
    /// The pose to steer to.
    pub pose: Pose2,
    /// The velocity to move at.
    pub velocity: Twist2,
}

/// Why waypoints do not make a trajectory.
#[derive(Debug, Error, PartialEq)]
pub enum TrajectoryError {
    /// There are no waypoints.
    #[error("a trajectory needs at least one waypoint")]
    Empty,
    /// The waypoint of this index has a time or pose that is not finite.
    #[error("waypoint {0} is not finite")]
    NonFinite(usize),
    /// The waypoint of this index is not later than the one before it.
    #[error("waypoint {0} is not later than the one before it")]
    NotIncreasing(usize),
    /// A straight line's speed is not finite and positive (m/s).
    #[error("speed {0} m/s must be finite and positive")]
    BadSpeed(f64),
}

/// A time-parameterised piecewise-linear path of at least one waypoint, in strictly increasing
/// time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Vec<Waypoint>", into = "Vec<Waypoint>")]
pub struct Trajectory {
    waypoints: Vec<Waypoint>,
}

impl TryFrom<Vec<Waypoint>> for Trajectory {
    type Error = TrajectoryError;
    fn try_from(waypoints: Vec<Waypoint>) -> Result<Self, TrajectoryError> {
        Self::new(waypoints)
    }
}

impl From<Trajectory> for Vec<Waypoint> {
    fn from(trajectory: Trajectory) -> Self {
        trajectory.waypoints
    }
}

impl Trajectory {
    /// The trajectory through `waypoints`; fails if there are none, one is not finite or their
    /// times do not increase.
    pub fn new(waypoints: Vec<Waypoint>) -> Result<Self, TrajectoryError> {
        if waypoints.is_empty() {
            return Err(TrajectoryError::Empty);
        }
        for (i, w) in waypoints.iter().enumerate() {
            if !(w.time_s.is_finite() && w.pose.is_finite()) {
                return Err(TrajectoryError::NonFinite(i));
            }
            if i > 0 && w.time_s <= waypoints[i - 1].time_s {
                return Err(TrajectoryError::NotIncreasing(i));
            }
        }
        Ok(Self { waypoints })
    }

    /// Hold `pose`.
    pub fn station(pose: Pose2) -> Result<Self, TrajectoryError> {
        Self::new(vec![Waypoint { time_s: 0.0, pose }])
    }

    /// From `from` to `to` in a straight line at `speed`, leaving at `start_s`, keeping `to`'s heading.
    pub fn straight(
        from: Pose2,
        to: Pose2,
        start_s: f64,
        speed: f64,
    ) -> Result<Self, TrajectoryError> {
        if !(speed.is_finite() && speed > 0.0) {
            return Err(TrajectoryError::BadSpeed(speed));
        }
        let length = ((to.x - from.x).powi(2) + (to.y - from.y).powi(2)).sqrt();
        let start = Waypoint {
            time_s: start_s,
            pose: Pose2::new(from.x, from.y, to.heading),
        };
        if length == 0.0 {
            return Self::new(vec![start]);
        }
        Self::new(vec![
            start,
            Waypoint {
                time_s: start_s + length / speed,
                pose: to,
            },
        ])
    }

    /// The waypoints, in time order.
    pub fn waypoints(&self) -> &[Waypoint] {
        &self.waypoints
    }

    /// The time of the last waypoint (s).
    pub fn end_time_s(&self) -> f64 {
        self.last().time_s
    }

    /// The pose of the last waypoint, held after it.
    pub fn final_pose(&self) -> Pose2 {
        self.last().pose
    }

    fn last(&self) -> &Waypoint {
        // `new` guarantees at least one waypoint.
        &self.waypoints[self.waypoints.len() - 1]
    }

    /// The reference at `time_s`.
    pub fn sample(&self, time_s: f64) -> Reference {
        let first = self.waypoints[0];
        if time_s <= first.time_s || self.waypoints.len() == 1 {
            let pose = if time_s <= first.time_s {
                first.pose
            } else {
                self.final_pose()
            };
            return Reference {
                pose,
                velocity: Twist2::default(),
            };
        }
        let next = self.waypoints.partition_point(|w| w.time_s <= time_s);
        if next >= self.waypoints.len() {
            return Reference {
                pose: self.final_pose(),
                velocity: Twist2::default(),
            };
        }
        let (a, b) = (self.waypoints[next - 1], self.waypoints[next]);
        let span = b.time_s - a.time_s;
        let s = (time_s - a.time_s) / span;
        let turn = wrap_angle(b.pose.heading - a.pose.heading);
        Reference {
            pose: Pose2::new(
                a.pose.x + s * (b.pose.x - a.pose.x),
                a.pose.y + s * (b.pose.y - a.pose.y),
                wrap_angle(a.pose.heading + s * turn),
            ),
            velocity: Twist2::new(
                (b.pose.x - a.pose.x) / span,
                (b.pose.y - a.pose.y) / span,
                turn / span,
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sampling_interpolates_positions_headings_and_gives_segment_velocities() {
        let t = Trajectory::new(vec![
            Waypoint {
                time_s: 1.0,
                pose: Pose2::new(0.0, 0.0, 3.0),
            },
            Waypoint {
                time_s: 3.0,
                pose: Pose2::new(1.0, 0.5, -3.0),
            },
        ])
        .unwrap();
        let mid = t.sample(2.0);
        assert!((mid.pose.x - 0.5).abs() < 1e-12 && (mid.pose.y - 0.25).abs() < 1e-12);
        // From 3 rad to -3 rad the short way goes through pi.
        assert!(mid.pose.heading.abs() > 3.1, "{}", mid.pose.heading);
        assert!((mid.velocity.x - 0.5).abs() < 1e-12 && mid.velocity.yaw > 0.0);
        assert_eq!(t.sample(0.0).velocity, Twist2::default());
        assert_eq!(t.sample(5.0).pose, Pose2::new(1.0, 0.5, -3.0));
    }

    #[test]
    fn a_station_is_held_at_every_time() {
        let s = Trajectory::station(Pose2::new(1.0, 2.0, 0.5)).unwrap();
        for t in [-5.0, 0.0, 100.0] {
            assert_eq!(s.sample(t).pose, Pose2::new(1.0, 2.0, 0.5));
        }
    }

    #[test]
    fn a_straight_path_at_a_speed_takes_length_over_speed() {
        let t = Trajectory::straight(
            Pose2::new(-1.0, 0.0, 0.0),
            Pose2::new(1.0, 0.0, 0.0),
            2.0,
            0.1,
        )
        .unwrap();
        assert!((t.end_time_s() - 22.0).abs() < 1e-12);
        assert!((t.sample(12.0).velocity.x - 0.1).abs() < 1e-12);
    }

    #[test]
    fn malformed_trajectories_are_rejected_also_when_deserialised() {
        assert_eq!(Trajectory::new(vec![]), Err(TrajectoryError::Empty));
        let w = |t: f64| Waypoint {
            time_s: t,
            pose: Pose2::default(),
        };
        assert_eq!(
            Trajectory::new(vec![w(1.0), w(1.0)]),
            Err(TrajectoryError::NotIncreasing(1))
        );
        assert_eq!(
            Trajectory::new(vec![w(f64::NAN)]),
            Err(TrajectoryError::NonFinite(0))
        );
        let json = r#"[{"time_s":2.0,"pose":{"x":0,"y":0,"heading":0}},{"time_s":1.0,"pose":{"x":0,"y":0,"heading":0}}]"#;
        assert!(serde_json::from_str::<Trajectory>(json).is_err());
    }
}
