//! The boat's control loop in one piece: trajectory, tracker and staleness policy together.
//!
//! The boat actor feeds it poses and commands as they arrive and asks it for thrust at its
//! control rate. When the inputs go stale it freezes the reference at the pose the trajectory gave
//! at that moment and station-keeps there; when they are staler still it stops the thrusters.

use flotilla_model::{Pose2, Twist2};
use serde::{Deserialize, Serialize};

use crate::staleness::{Mode, Staleness};
use crate::tracking::{Actuation, Tracker, TrackingError};
use crate::trajectory::{Reference, Trajectory};

/// What the pilot decided in one step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PilotOutput {
    /// The mode the step ran in.
    pub mode: Mode,
    /// The reference the tracker steered to; `None` when off.
    pub reference: Option<Reference>,
    /// Jet forces (N); all zero when off.
    pub thrust_n: [f64; 4],
}

/// A boat's pilot: follows the commanded trajectory from its pose estimates, holds station when an
/// input goes stale and stops the jets when it stays stale.
#[derive(Debug, Clone, PartialEq)]
pub struct Pilot {
    tracker: Tracker,
    staleness: Staleness,
    trajectory: Option<Trajectory>,
    station: Option<Pose2>,
    estimate: Option<(Pose2, Twist2)>,
    last_step_s: Option<f64>,
}

impl Pilot {
    /// A pilot with no command and no pose yet (off until both arrive).
    pub fn new(tracker: Tracker, staleness: Staleness) -> Self {
        Self {
            tracker,
            staleness,
            trajectory: None,
            station: None,
            estimate: None,
            last_step_s: None,
        }
    }

    /// A new trajectory (or station) to follow, received at `time_s`.
    pub fn command(&mut self, time_s: f64, trajectory: Trajectory) {
        self.trajectory = Some(trajectory);
        self.staleness.command_received(time_s);
    }

    /// A repeat of the current command: keeps it fresh.
    pub fn command_heartbeat(&mut self, time_s: f64) {
        self.staleness.command_received(time_s);
    }

    /// The boat's latest pose estimate (world frame), received at `time_s`.
    pub fn pose(&mut self, time_s: f64, pose: Pose2, velocity: Twist2) {
        self.estimate = Some((pose, velocity));
        self.staleness.pose_received(time_s);
    }

    /// The mode the staleness policy gives at `time_s`.
    pub fn mode_at(&self, time_s: f64) -> Mode {
        self.staleness.mode_at(time_s)
    }

    /// The thrust for time `time_s`.
    pub fn step(&mut self, time_s: f64) -> Result<PilotOutput, TrackingError> {
        let dt = self.last_step_s.map_or(0.0, |t| (time_s - t).max(0.0));
        self.last_step_s = Some(time_s);
        let mode = self.staleness.mode_at(time_s);
        let (Some(trajectory), Some((pose, velocity)), false) =
            (&self.trajectory, self.estimate, mode == Mode::Off)
        else {
            self.tracker.reset();
            self.station = None;
            return Ok(PilotOutput {
                mode: Mode::Off,
                reference: None,
                thrust_n: [0.0; 4],
            });
        };
        let reference = match mode {
            Mode::Hold => {
                let station = *self.station.get_or_insert(trajectory.sample(time_s).pose);
                Reference {
                    pose: station,
                    velocity: Twist2::default(),
                }
            }
            _ => {
                self.station = None;
                trajectory.sample(time_s)
            }
        };
        let Actuation { thrust_n, .. } = self.tracker.update(dt, &pose, &velocity, &reference)?;
        Ok(PilotOutput {
            mode,
            reference: Some(reference),
            thrust_n,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::staleness::StalenessPolicy;

    #[test]
    fn stale_poses_freeze_the_reference_then_stop_the_jets() {
        let mut pilot = Pilot::new(
            Tracker::for_module(),
            Staleness::new(StalenessPolicy::default()).unwrap(),
        );
        let path =
            Trajectory::straight(Pose2::default(), Pose2::new(2.0, 0.0, 0.0), 0.0, 0.1).unwrap();
        pilot.command(0.0, path);
        pilot.pose(0.0, Pose2::default(), Twist2::default());
        assert_eq!(pilot.step(0.0).unwrap().mode, Mode::Track);
        let held = pilot.step(0.6).unwrap();
        assert_eq!(held.mode, Mode::Hold);
        let later = pilot.step(1.5).unwrap();
        assert_eq!(
            later.reference, held.reference,
            "the station stays where holding began"
        );
        let off = pilot.step(2.5).unwrap();
        assert_eq!((off.mode, off.thrust_n), (Mode::Off, [0.0; 4]));
    }
}
