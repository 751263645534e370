//! The boat actor: its own pose and plan topics in, a control step at its control rate.
//!
//! In lock step it steps once per pose instead, on the pose's time, and stamps its actuation with
//! that time; a repeated pose gets the same actuation again. Plans then take effect a fixed
//! simulated delay after their issue ([`crate::delay`]). Until its first pose it greets the pool,
//! which starts the run only once every boat is up.

use std::time::{Duration, Instant};

use flotilla_control::{Mode, StalenessPolicy};
use flotilla_messages::fleet::{boat_plan_topic, boat_pose_topic, BoatPlan, BoatPose};
use flotilla_messages::stiffness::{boat_tension_topic, TensionSetPoint};
use flotilla_runtime::{Actor, ActorError, Context, Flow, Setup, Wake};
use flotilla_transports::EncodedSubscriber;

use crate::clock::FleetTime;
use crate::delay::PlanDelay;
use crate::hardware::SimHardware;
use crate::helm::{Helm, CONNECTORS_DOCKED};

/// Wall time between a lock-step boat's greetings before its first pose.
const GREET_EVERY: Duration = Duration::from_millis(250);

/// Command-line arguments of the boat actor.
#[derive(Debug, Clone, clap::Args)]
pub struct BoatArgs {
    /// The boat's id: which per-boat pose and plan topics it reads and which actuation topic it
    /// drives.
    #[arg(long)]
    pub id: u32,
    /// Control steps per fleet second.
    #[arg(long, default_value_t = 20.0, value_parser = flotilla_runtime::numbers::rate_hz)]
    pub control_hz: f64,
    /// Fleet seconds per local second (the simulation's speed; 1 on a real boat).
    #[arg(long, default_value_t = 1.0, value_parser = flotilla_runtime::numbers::speed)]
    pub speed: f64,
    /// Step once per pose, on its time (lock-step simulation).
    #[arg(long)]
    pub lockstep: bool,
    /// Laid out docked in a raft: hooks out and loops held from the start, not at rest.
    #[arg(long)]
    pub docked: bool,
}

/// A lock-step boat's state: where it is in the rounds and the plans not yet due.
struct Lockstep {
    last_step_s: Option<f64>,
    plans: PlanDelay,
}

/// The boat actor: takes its own poses and plans, steps the helm at the control rate (or once per
/// pose in lock step) and drives the simulated hardware.
pub struct BoatActor {
    id: u32,
    helm: Helm<SimHardware>,
    clock: FleetTime,
    poses: EncodedSubscriber<BoatPose>,
    plans: EncodedSubscriber<BoatPlan>,
    tensions: EncodedSubscriber<TensionSetPoint>,
    mode: Mode,
    lockstep: Option<Lockstep>,
    /// Laid out docked: greets the pool until its first pose, so a pool awaiting the fleet
    /// knows it is up (a pose sent before the boat was can be lost across the link).
    greet_until_posed: Option<Instant>,
}

impl BoatActor {
    /// Opens the boat's topics and hardware and schedules its control steps; fails if `control_hz`
    /// times `speed` is not a usable rate.
    pub fn build(setup: &mut Setup<'_>, args: &BoatArgs) -> Result<Self, ActorError> {
        let rate = args.control_hz * args.speed;
        // The control period must be a Duration: a rate of 1e-300 Hz is positive but is not.
        let period = Some(1.0 / rate)
            .filter(|_| rate.is_finite() && rate > 0.0)
            .and_then(|period_s| Duration::try_from_secs_f64(period_s).ok())
            .ok_or_else(|| {
                ActorError::failed(format!(
                    "--control-hz {} times --speed {} is not a usable control rate (positive, finite, a period under 2^64 s)",
                    args.control_hz, args.speed
                ))
            })?;
        let hardware = SimHardware::open(setup, args.id)?;
        let mut helm = Helm::new(args.id, hardware, StalenessPolicy::default())
            .map_err(|e| ActorError::caused("cannot make the helm", e))?;
        if args.docked {
            helm = helm.with_mechanism(CONNECTORS_DOCKED);
        }
        let lockstep = if args.lockstep {
            setup.every(GREET_EVERY);
            Some(Lockstep {
                last_step_s: None,
                plans: PlanDelay::new(),
            })
        } else {
            setup.every(period);
            None
        };
        Ok(Self {
            id: args.id,
            helm,
            clock: FleetTime::new(args.speed),
            poses: setup.subscribe_encoded(&boat_pose_topic(args.id))?,
            plans: setup.subscribe_encoded(&boat_plan_topic(args.id))?,
            tensions: setup.subscribe_encoded(&boat_tension_topic(args.id))?,
            mode: Mode::Off,
            lockstep,
            greet_until_posed: (args.docked && !args.lockstep).then(Instant::now),
        })
    }

    /// Tension set points take effect as they come, in lock step too: the stiffness actor acts
    /// on commands from outside the loop.
    fn take_tensions(&mut self) -> Result<(), ActorError> {
        while let Some(set) = self.tensions.next()? {
            if set.boat == self.id {
                self.helm.tension(set.seq, set.winches);
            }
        }
        Ok(())
    }

    fn take_inputs(&mut self) -> Result<(), ActorError> {
        let now = Instant::now();
        while let Some(pose) = self.poses.next()? {
            self.clock.stamp(pose.time_s, now);
            let time = self.clock.at(now).unwrap_or(pose.time_s);
            self.helm.pose(time, &pose);
        }
        while let Some(plan) = self.plans.next()? {
            self.clock.stamp(plan.issued_s, now);
            let time = self.clock.at(now).unwrap_or(plan.issued_s);
            self.helm.plan(time, &plan);
        }
        Ok(())
    }

    fn step(&mut self, now_s: f64) {
        match self.helm.step(now_s) {
            Ok(output) => {
                if output.mode != self.mode {
                    tracing::info!(target: "flotilla::boat", boat = self.id, time_s = now_s, from = ?self.mode, to = ?output.mode, "mode");
                    self.mode = output.mode;
                }
            }
            // The controller or the link failing once is not a reason to die; the pool cuts the
            // jets of a boat that stops sending.
            Err(e) => {
                tracing::warn!(target: "flotilla::boat", boat = self.id, error = %e, "control step failed")
            }
        }
    }

    fn lockstep(&mut self, wake: Wake) -> Result<(), ActorError> {
        let Some(lockstep) = self.lockstep.as_mut() else {
            return Ok(());
        };
        while let Some(plan) = self.plans.next()? {
            let late = lockstep.plans.late();
            lockstep.plans.push(plan);
            if lockstep.plans.late() > late {
                tracing::warn!(target: "flotilla::boat", boat = self.id, late = lockstep.plans.late(), "plan arrived after it was due; the run is no longer deterministic");
            }
        }
        if matches!(wake, Wake::Timer(_)) && lockstep.last_step_s.is_none() {
            if let Err(e) = self.helm.greet() {
                tracing::warn!(target: "flotilla::boat", boat = self.id, error = %e, "greeting not sent");
            }
        }
        while let Some(pose) = self.poses.next()? {
            let Some(lockstep) = self.lockstep.as_mut() else {
                break;
            };
            let time = pose.time_s;
            match lockstep.last_step_s {
                Some(last) if time == last => {
                    if let Err(e) = self.helm.drive_again() {
                        tracing::warn!(target: "flotilla::boat", boat = self.id, error = %e, "actuation not sent again");
                    }
                    continue;
                }
                Some(last) if time < last => continue,
                _ => {}
            }
            lockstep.last_step_s = Some(time);
            for plan in lockstep.plans.due(time) {
                self.helm.plan(time, &plan);
            }
            self.helm.pose(time, &pose);
            self.step(time);
        }
        Ok(())
    }
}

impl Actor for BoatActor {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, wake: Wake) -> Result<Flow, ActorError> {
        self.take_tensions()?;
        if self.lockstep.is_some() {
            self.lockstep(wake)?;
            return Ok(Flow::Continue);
        }
        self.take_inputs()?;
        let Wake::Timer(_) = wake else {
            return Ok(Flow::Continue);
        };
        // Until the first stamp the boat has no time, hence no inputs: its jets stay off.
        let Some(now) = self.clock.at(Instant::now()) else {
            if let Some(last) = self.greet_until_posed {
                if last.elapsed() >= GREET_EVERY {
                    self.greet_until_posed = Some(Instant::now());
                    if let Err(e) = self.helm.greet() {
                        tracing::warn!(target: "flotilla::boat", boat = self.id, error = %e, "greeting not sent");
                    }
                }
            }
            return Ok(Flow::Continue);
        };
        self.step(now);
        Ok(Flow::Continue)
    }
}
