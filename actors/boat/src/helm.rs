//! The boat's decisions: poses and plans in, actuator commands out through its hardware.

use flotilla_control::staleness::PolicyError;
use flotilla_control::tracking::TrackingError;
use flotilla_control::{Pilot, PilotOutput, Staleness, StalenessPolicy, Tracker, Trajectory};
use flotilla_messages::fleet::{BoatPlan, BoatPose};
use flotilla_model::{BoatCommand, HookCommand, MechanismCommand, WinchCommand};

use crate::hardware::{HardwareError, HardwareInterface};

/// Why a control step failed.
#[derive(Debug, thiserror::Error)]
pub enum HelmError {
    /// The trajectory tracker could not compute the jets' thrusts.
    #[error("controller failed: {0}")]
    Tracking(#[from] TrackingError),
    /// The hardware did not take the command.
    #[error(transparent)]
    Hardware(#[from] HardwareError),
}

/// The connectors of a boat (new, or restarted) that has no plan yet: hooks in, loops drawn in
/// and held. Out, a loop would be caught by any hook it lies over, a ramp's always-out one
/// included, and the boat held there; a docked boat's caught loops stay tensioned.
const CONNECTORS_AT_REST: MechanismCommand = MechanismCommand {
    hooks: [HookCommand::Retract; 2],
    winches: [WinchCommand::Close { tension: 1.0 }; 2],
};

/// The connectors of a boat laid out docked in a raft: hooks out holding their loops, loops held.
pub const CONNECTORS_DOCKED: MechanismCommand = MechanismCommand {
    hooks: [HookCommand::Sweep; 2],
    winches: [WinchCommand::Close { tension: 1.0 }; 2],
};

/// A boat's pilot and its hardware: takes its poses and plans, and at every step drives the jets
/// and the docking mechanism.
pub struct Helm<H> {
    boat: u32,
    pilot: Pilot,
    mechanism: MechanismCommand,
    plan_seq: Option<u64>,
    /// The latest tension set point per winch and its `seq`: it replaces the tension of every
    /// closed winch the plans command (active stiffness).
    tension: Option<(u64, [f64; 2])>,
    /// The last command driven and its time, to drive again when a round repeats.
    last_driven: Option<(f64, BoatCommand)>,
    hardware: H,
}

impl<H: HardwareInterface> Helm<H> {
    /// Boat `boat` with the module's tracker, going stale after `policy`.
    pub fn new(boat: u32, hardware: H, policy: StalenessPolicy) -> Result<Self, PolicyError> {
        let pilot = Pilot::new(Tracker::for_module(), Staleness::new(policy)?);
        Ok(Self {
            boat,
            pilot,
            mechanism: CONNECTORS_AT_REST,
            plan_seq: None,
            tension: None,
            last_driven: None,
            hardware,
        })
    }

    /// The hardware the helm drives.
    pub fn hardware(&self) -> &H {
        &self.hardware
    }

    /// Its own pose, received at fleet time `now_s`; poses of other boats are ignored.
    pub fn pose(&mut self, now_s: f64, pose: &BoatPose) {
        if pose.pose.boat == self.boat {
            let estimate = pose.pose.estimate;
            self.pilot.pose(now_s, estimate.pose, estimate.velocity);
        }
    }

    /// A plan received at `now_s`: a newer `seq` replaces the trajectory, the same one keeps it
    /// fresh, an older one is ignored.
    pub fn plan(&mut self, now_s: f64, plan: &BoatPlan) {
        if plan.boat != self.boat {
            return;
        }
        match self.plan_seq {
            Some(seq) if plan.seq == seq => return self.pilot.command_heartbeat(now_s),
            Some(seq) if plan.seq < seq => return,
            _ => {}
        }
        match Trajectory::new(plan.trajectory.clone()) {
            Ok(trajectory) => {
                self.pilot.command(now_s, trajectory);
                self.mechanism = plan.mechanism;
                self.plan_seq = Some(plan.seq);
            }
            Err(e) => {
                tracing::warn!(target: "flotilla::boat", boat = self.boat, seq = plan.seq, error = %e, "plan rejected")
            }
        }
    }

    /// Starts with `mechanism` instead of the connectors at rest (a boat laid out docked).
    pub fn with_mechanism(mut self, mechanism: MechanismCommand) -> Self {
        self.mechanism = mechanism;
        self
    }

    /// A tension set point: a newer `seq` replaces the one held; values are clamped to [0, 1]
    /// (a non-finite one is ignored).
    pub fn tension(&mut self, seq: u64, winches: [f64; 2]) {
        if self.tension.is_some_and(|(held, _)| seq <= held) {
            return;
        }
        if winches.iter().any(|t| !t.is_finite()) {
            tracing::warn!(target: "flotilla::boat", boat = self.boat, seq, "tension set point not finite: ignored");
            return;
        }
        self.tension = Some((seq, winches.map(|t| t.clamp(0.0, 1.0))));
    }

    /// The mechanism command with the held tension set point on every closed winch.
    fn mechanism(&self) -> MechanismCommand {
        let mut mechanism = self.mechanism;
        if let Some((_, set)) = self.tension {
            for (winch, tension) in mechanism.winches.iter_mut().zip(set) {
                if let WinchCommand::Close { .. } = winch {
                    *winch = WinchCommand::Close { tension };
                }
            }
        }
        mechanism
    }

    /// One control step at fleet time `now_s`: decides the jets and drives the hardware.
    pub fn step(&mut self, now_s: f64) -> Result<PilotOutput, HelmError> {
        let output = self.pilot.step(now_s)?;
        let command = BoatCommand {
            thrust_n: output.thrust_n,
            mechanism: self.mechanism(),
        };
        self.hardware.drive(now_s, &command)?;
        self.last_driven = Some((now_s, command));
        Ok(output)
    }

    /// Drives the last step's command again, with its time (a repeated lock-step round).
    pub fn drive_again(&mut self) -> Result<(), HardwareError> {
        match self.last_driven {
            Some((time_s, command)) => self.hardware.drive(time_s, &command),
            None => Ok(()),
        }
    }

    /// Tells the actuators' other end the boat is up: jets off, with no time.
    pub fn greet(&mut self) -> Result<(), HardwareError> {
        let command = BoatCommand {
            thrust_n: [0.0; 4],
            mechanism: self.mechanism(),
        };
        self.hardware.drive(f64::NEG_INFINITY, &command)
    }
}

#[cfg(test)]
mod tests {
    use flotilla_control::Mode;
    use flotilla_model::{Estimate, Waypoint, WorldPose};
    use flotilla_model::{Pose2, Twist2};

    use super::*;

    /// Records what the boat asked of its actuators.
    #[derive(Default)]
    struct RecordingHardware {
        driven: Vec<(f64, BoatCommand)>,
    }

    impl HardwareInterface for RecordingHardware {
        fn drive(&mut self, time_s: f64, command: &BoatCommand) -> Result<(), HardwareError> {
            self.driven.push((time_s, *command));
            Ok(())
        }
    }

    fn pose_of(boat: u32, x: f64, time_s: f64) -> BoatPose {
        let estimate = Estimate {
            time_s,
            pose: Pose2::new(x, 0.0, 0.0),
            velocity: Twist2::default(),
            position_sigma_m: 0.01,
            heading_sigma_rad: 0.01,
        };
        BoatPose {
            time_s,
            pose: WorldPose {
                boat,
                estimate,
                last_update_s: time_s,
                coasting: false,
            },
        }
    }

    fn plan_to(boat: u32, seq: u64, x: f64) -> BoatPlan {
        let mechanism = MechanismCommand {
            hooks: [HookCommand::Sweep; 2],
            ..MechanismCommand::default()
        };
        BoatPlan {
            boat,
            seq,
            issued_s: 0.0,
            trajectory: vec![
                Waypoint {
                    time_s: 0.0,
                    pose: Pose2::new(0.0, 0.0, 0.0),
                },
                Waypoint {
                    time_s: 10.0,
                    pose: Pose2::new(x, 0.0, 0.0),
                },
            ],
            mechanism,
        }
    }

    fn helm() -> Helm<RecordingHardware> {
        Helm::new(3, RecordingHardware::default(), StalenessPolicy::default()).unwrap()
    }

    #[test]
    fn a_boat_with_a_plan_and_a_pose_drives_its_jets_towards_the_plan_and_sets_its_hooks() {
        let mut helm = helm();
        helm.plan(0.0, &plan_to(3, 1, 1.0));
        helm.pose(1.0, &pose_of(3, 0.0, 1.0));
        let output = helm.step(1.0).unwrap();
        assert_eq!(output.mode, Mode::Track);
        let (time, command) = helm.hardware().driven[0];
        assert_eq!(time, 1.0);
        // Behind the reference (0.1 m ahead): the jets push forwards, the hooks sweep as planned.
        assert!(command.thrust_n.iter().sum::<f64>() > 0.0, "{command:?}");
        assert_eq!(command.mechanism.hooks, [HookCommand::Sweep; 2]);
    }

    #[test]
    fn a_boat_without_a_plan_keeps_its_hooks_in_and_its_loops_drawn_in() {
        let mut helm = helm();
        helm.greet().unwrap();
        helm.pose(0.0, &pose_of(3, 0.0, 0.0));
        helm.step(0.0).unwrap();
        for (_, command) in &helm.hardware().driven {
            assert_eq!(command.mechanism.hooks, [HookCommand::Retract; 2]);
            assert!(
                command
                    .mechanism
                    .winches
                    .iter()
                    .all(|w| matches!(w, WinchCommand::Close { .. })),
                "a loop paid out before the first plan: {command:?}"
            );
        }
    }

    #[test]
    fn a_tension_set_point_is_held_and_put_on_every_closed_winch_until_a_newer_one() {
        let mut helm = helm().with_mechanism(CONNECTORS_DOCKED);
        helm.tension(2, [0.25, 0.5]);
        helm.tension(1, [1.0, 1.0]);
        helm.tension(3, [f64::NAN, 0.0]);
        helm.pose(0.0, &pose_of(3, 0.0, 0.0));
        helm.step(0.0).unwrap();
        let (_, command) = helm.hardware().driven[0];
        assert_eq!(command.mechanism.hooks, [HookCommand::Sweep; 2]);
        assert_eq!(
            command.mechanism.winches,
            [
                WinchCommand::Close { tension: 0.25 },
                WinchCommand::Close { tension: 0.5 }
            ]
        );
        // A plan that pays a loop out keeps it out; the closed one takes the set point.
        let mut plan = plan_to(3, 1, 1.0);
        plan.mechanism.winches = [WinchCommand::Extend, WinchCommand::Close { tension: 1.0 }];
        helm.plan(0.0, &plan);
        helm.tension(4, [2.0, -1.0]);
        helm.step(0.1).unwrap();
        let (_, command) = helm.hardware().driven[1];
        assert_eq!(
            command.mechanism.winches,
            [WinchCommand::Extend, WinchCommand::Close { tension: 0.0 }]
        );
    }

    #[test]
    fn without_a_plan_or_with_stale_poses_the_jets_are_off() {
        let mut helm = helm();
        helm.pose(0.0, &pose_of(3, 0.0, 0.0));
        assert_eq!(helm.step(0.0).unwrap().thrust_n, [0.0; 4]);
        helm.plan(0.0, &plan_to(3, 1, 1.0));
        let policy = StalenessPolicy::default();
        let later = policy.pose_off_after_s + 0.5;
        helm.plan(later, &plan_to(3, 1, 1.0));
        let output = helm.step(later).unwrap();
        assert_eq!((output.mode, output.thrust_n), (Mode::Off, [0.0; 4]));
        assert_eq!(
            helm.hardware().driven.len(),
            2,
            "every step drives the hardware, off or not"
        );
    }

    #[test]
    fn driving_again_repeats_the_last_step_and_its_time() {
        let mut helm = helm();
        helm.drive_again().unwrap();
        assert!(helm.hardware().driven.is_empty(), "nothing to repeat yet");
        helm.plan(0.0, &plan_to(3, 1, 1.0));
        helm.pose(1.0, &pose_of(3, 0.0, 1.0));
        helm.step(1.0).unwrap();
        helm.drive_again().unwrap();
        let driven = &helm.hardware().driven;
        assert_eq!(driven.len(), 2);
        assert_eq!(driven[0], driven[1]);
    }

    #[test]
    fn other_boats_inputs_and_older_plans_are_ignored() {
        let mut helm = helm();
        helm.plan(0.0, &plan_to(4, 1, 1.0));
        helm.pose(0.0, &pose_of(4, 0.0, 0.0));
        assert_eq!(helm.step(0.0).unwrap().mode, Mode::Off);
        helm.plan(0.0, &plan_to(3, 2, 1.0));
        helm.plan(0.0, &plan_to(3, 1, -1.0));
        helm.pose(5.0, &pose_of(3, 0.5, 5.0));
        let output = helm.step(5.0).unwrap();
        let reference = output.reference.unwrap();
        assert!(
            (reference.pose.x - 0.5).abs() < 1e-9,
            "still the plan of seq 2: {reference:?}"
        );
    }
}
