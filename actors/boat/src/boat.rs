//! The boat actor: its own pose and plan topics in, a control step at its control rate.

use std::time::{Duration, Instant};

use flotilla_control::{Mode, StalenessPolicy};
use flotilla_messages::fleet::{boat_plan_topic, boat_pose_topic, BoatPlan, BoatPose};
use flotilla_runtime::{Actor, ActorError, Context, Flow, Setup, Wake};
use flotilla_transports::EncodedSubscriber;

use crate::clock::FleetTime;
use crate::hardware::SimHardware;
use crate::helm::Helm;

#[derive(Debug, Clone, clap::Args)]
pub struct BoatArgs {
    #[arg(long)]
    pub id: u32,
    /// Control steps per fleet second.
    #[arg(long, default_value_t = 20.0)]
    pub control_hz: f64,
    /// Fleet seconds per local second (the simulation's speed; 1 on a real boat).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
}

pub struct BoatActor {
    id: u32,
    helm: Helm<SimHardware>,
    clock: FleetTime,
    poses: EncodedSubscriber<BoatPose>,
    plans: EncodedSubscriber<BoatPlan>,
    mode: Mode,
}

impl BoatActor {
    pub fn build(setup: &mut Setup<'_>, args: &BoatArgs) -> Result<Self, ActorError> {
        let rate = args.control_hz * args.speed;
        if !(rate.is_finite() && rate > 0.0) {
            return Err(ActorError::failed(format!(
                "--control-hz {} and --speed {} must be positive",
                args.control_hz, args.speed
            )));
        }
        let hardware = SimHardware::open(setup, args.id)?;
        let helm =
            Helm::new(args.id, hardware, StalenessPolicy::default()).map_err(ActorError::failed)?;
        setup.every(Duration::from_secs_f64(1.0 / rate));
        Ok(Self {
            id: args.id,
            helm,
            clock: FleetTime::new(args.speed),
            poses: setup.subscribe_encoded(&boat_pose_topic(args.id))?,
            plans: setup.subscribe_encoded(&boat_plan_topic(args.id))?,
            mode: Mode::Off,
        })
    }

    fn take_inputs(&mut self) -> Result<(), ActorError> {
        let now = Instant::now();
        while let Some(pose) = self.poses.next().map_err(ActorError::failed)? {
            self.clock.stamp(pose.time_s, now);
            let time = self.clock.at(now).unwrap_or(pose.time_s);
            self.helm.pose(time, &pose);
        }
        while let Some(plan) = self.plans.next().map_err(ActorError::failed)? {
            self.clock.stamp(plan.issued_s, now);
            let time = self.clock.at(now).unwrap_or(plan.issued_s);
            self.helm.plan(time, &plan);
        }
        Ok(())
    }
}

impl Actor for BoatActor {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, wake: Wake) -> Result<Flow, ActorError> {
        self.take_inputs()?;
        let Wake::Timer(_) = wake else {
            return Ok(Flow::Continue);
        };
        // Until the first stamp the boat has no time, hence no inputs: its jets stay off.
        let Some(now) = self.clock.at(Instant::now()) else {
            return Ok(Flow::Continue);
        };
        match self.helm.step(now) {
            Ok(output) => {
                if output.mode != self.mode {
                    tracing::info!(target: "flotilla::boat", boat = self.id, time_s = now, from = ?self.mode, to = ?output.mode, "mode");
                    self.mode = output.mode;
                }
            }
            // The controller or the link failing once is not a reason to die; the pool cuts the
            // jets of a boat that stops sending.
            Err(e) => {
                tracing::warn!(target: "flotilla::boat", boat = self.id, error = %e, "control step failed")
            }
        }
        Ok(Flow::Continue)
    }
}
