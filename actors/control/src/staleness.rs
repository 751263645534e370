//! What a boat does when its inputs go stale: hold station, then stop its thrusters.
//!
//! Default durations (all configurable):
//!
//! | input          | hold station after | thrusters off after |
//! |----------------|--------------------|---------------------|
//! | pose estimates | 0.5 s              | 2 s                 |
//! | commands       | 1 s                | 10 s                |
//!
//! Poses arrive at the camera rate (20-30 Hz), so half a second is a dozen lost frames; without
//! poses the controller acts on an old estimate, so it gets only two seconds before the jets stop.
//! Commands (trajectories and the distributor's repeats of them) are sparse; with fresh poses a boat
//! can hold station safely for a while, so it waits ten seconds before stopping. Until a pose and a
//! command have both arrived the thrusters are off.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// How long each input may go unheard before the boat holds station, and before its thrusters go
/// off (s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StalenessPolicy {
    /// Age of the last pose estimate after which the boat holds station (s).
    pub pose_hold_after_s: f64,
    /// Age of the last pose estimate after which the thrusters go off (s).
    pub pose_off_after_s: f64,
    /// Age of the last command after which the boat holds station (s).
    pub command_hold_after_s: f64,
    /// Age of the last command after which the thrusters go off (s).
    pub command_off_after_s: f64,
}

impl Default for StalenessPolicy {
    fn default() -> Self {
        Self {
            pose_hold_after_s: 0.5,
            pose_off_after_s: 2.0,
            command_hold_after_s: 1.0,
            command_off_after_s: 10.0,
        }
    }
}

/// Why a [`StalenessPolicy`] is not usable.
#[derive(Debug, Error, PartialEq)]
pub enum PolicyError {
    /// A duration is not finite and positive.
    #[error("staleness duration {name} is {value} s, it must be finite and positive")]
    NotPositive {
        /// The policy field at fault.
        name: &'static str,
        /// Its value (s).
        value: f64,
    },
    /// An input's thrusters-off duration does not come after its hold duration.
    #[error("{input}: holding ({hold} s) must start before the thrusters go off ({off} s)")]
    OffBeforeHold {
        /// The input, `poses` or `commands`.
        input: &'static str,
        /// Its hold duration (s).
        hold: f64,
        /// Its thrusters-off duration (s).
        off: f64,
    },
}

/// What the boat should do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    /// Follow the commanded trajectory.
    Track,
    /// Hold the station the trajectory gave when the inputs went stale.
    Hold,
    /// Thrusters off.
    Off,
}

/// When the boat last heard each input, judged against a [`StalenessPolicy`].
#[derive(Debug, Clone, PartialEq)]
pub struct Staleness {
    policy: StalenessPolicy,
    last_pose_s: Option<f64>,
    last_command_s: Option<f64>,
}

impl Staleness {
    /// Nothing heard yet under `policy`; fails unless every duration is finite and positive and
    /// each input's hold comes before its off.
    pub fn new(policy: StalenessPolicy) -> Result<Self, PolicyError> {
        for (name, value) in [
            ("pose_hold_after_s", policy.pose_hold_after_s),
            ("pose_off_after_s", policy.pose_off_after_s),
            ("command_hold_after_s", policy.command_hold_after_s),
            ("command_off_after_s", policy.command_off_after_s),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(PolicyError::NotPositive { name, value });
            }
        }
        for (input, hold, off) in [
            ("poses", policy.pose_hold_after_s, policy.pose_off_after_s),
            (
                "commands",
                policy.command_hold_after_s,
                policy.command_off_after_s,
            ),
        ] {
            if hold >= off {
                return Err(PolicyError::OffBeforeHold { input, hold, off });
            }
        }
        Ok(Self {
            policy,
            last_pose_s: None,
            last_command_s: None,
        })
    }

    /// The policy the inputs are judged by.
    pub fn policy(&self) -> &StalenessPolicy {
        &self.policy
    }

    /// A pose estimate arrived at `time_s`; an older time than the last is ignored.
    pub fn pose_received(&mut self, time_s: f64) {
        self.last_pose_s = Some(self.last_pose_s.map_or(time_s, |t| t.max(time_s)));
    }

    /// A command arrived at `time_s`; an older time than the last is ignored.
    pub fn command_received(&mut self, time_s: f64) {
        self.last_command_s = Some(self.last_command_s.map_or(time_s, |t| t.max(time_s)));
    }

    /// What the boat should do at `time_s`: off until both inputs have arrived, then by the age of
    /// the staler one.
    pub fn mode_at(&self, time_s: f64) -> Mode {
        let (Some(pose), Some(command)) = (self.last_pose_s, self.last_command_s) else {
            return Mode::Off;
        };
        let (pose_age, command_age) = (time_s - pose, time_s - command);
        let p = &self.policy;
        if pose_age > p.pose_off_after_s || command_age > p.command_off_after_s {
            Mode::Off
        } else if pose_age > p.pose_hold_after_s || command_age > p.command_hold_after_s {
            Mode::Hold
        } else {
            Mode::Track
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stale_poses_hold_after_half_a_second_and_stop_after_two() {
        let mut s = Staleness::new(StalenessPolicy::default()).unwrap();
        assert_eq!(s.mode_at(0.0), Mode::Off);
        s.pose_received(0.0);
        s.command_received(0.0);
        assert_eq!(s.mode_at(0.4), Mode::Track);
        assert_eq!(s.mode_at(0.6), Mode::Hold);
        assert_eq!(s.mode_at(2.1), Mode::Off);
        s.pose_received(2.2);
        assert_eq!(
            s.mode_at(2.3),
            Mode::Hold,
            "the command is 2.3 s old by now"
        );
        s.command_received(2.3);
        assert_eq!(s.mode_at(2.4), Mode::Track);
    }

    #[test]
    fn stale_commands_hold_after_one_second_and_stop_after_ten() {
        let mut s = Staleness::new(StalenessPolicy::default()).unwrap();
        s.command_received(0.0);
        for k in 0..=120 {
            s.pose_received(k as f64 * 0.1);
        }
        assert_eq!(s.mode_at(0.9), Mode::Track);
        assert_eq!(s.mode_at(1.1), Mode::Hold);
        assert_eq!(s.mode_at(9.9), Mode::Hold);
        assert_eq!(s.mode_at(10.1), Mode::Off);
    }

    #[test]
    fn a_policy_that_stops_before_it_holds_is_rejected() {
        let policy = StalenessPolicy {
            pose_off_after_s: 0.2,
            ..StalenessPolicy::default()
        };
        assert!(matches!(
            Staleness::new(policy),
            Err(PolicyError::OffBeforeHold { input: "poses", .. })
        ));
    }
}
