//! The pool actor: integrates the world at a fixed step from each boat's latest actuation and
//! publishes the ground truth the cameras observe.

use std::time::{Duration, Instant};

use flotilla_messages::fleet::{boat_actuation_topic, truth_topic, BoatActuation, TruthFrame};
use flotilla_physics::{
    BoatCommand, ConvexPolygon, DisturbanceParams, Pose2, Rect, World, WorldConfig, WorldEvent,
};
use flotilla_runtime::{Actor, ActorError, Context, Flow, Setup, Wake};
use flotilla_transports::{EncodedPublisher, EncodedSubscriber};

use crate::args::{parse_pose, parse_rect};
use crate::pacer::Pacer;

/// Largest simulated time one tick may advance: a stalled pool slows the run, it does not jump.
const MAX_TICK_S: f64 = 0.1;

#[derive(Debug, Clone, clap::Args)]
pub struct PoolArgs {
    /// A boat's start pose `x,y,heading` (m, m, rad); repeat per boat, boat ids in order from 0.
    #[arg(long = "boat", value_parser = parse_pose, allow_hyphen_values = true)]
    pub boats: Vec<Pose2>,
    /// A land-anchored module-sized piece `x,y,heading`; repeat per piece.
    #[arg(long = "anchored", value_parser = parse_pose, allow_hyphen_values = true)]
    pub anchored: Vec<Pose2>,
    /// A fixed obstacle `centre_x,centre_y,width,height`; repeat per obstacle.
    #[arg(long = "obstacle", value_parser = parse_rect, allow_hyphen_values = true)]
    pub obstacles: Vec<Rect>,
    /// Simulation seconds per wall second.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Simulation seconds between truth frames (faster than the fastest camera).
    #[arg(long, default_value_t = 0.02)]
    pub truth_period_s: f64,
    /// A boat whose last actuation is older than this (simulation seconds) gets its jets cut,
    /// as a real boat's do when its computer dies.
    #[arg(long, default_value_t = 1.0)]
    pub actuation_timeout_s: f64,
    /// Still water: no current, gusts or waves.
    #[arg(long)]
    pub calm: bool,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

struct BoatInput {
    actuation: EncodedSubscriber<BoatActuation>,
    command: BoatCommand,
    /// Pool time the last actuation arrived.
    received_s: f64,
}

pub struct PoolActor {
    world: World,
    pacer: Pacer,
    inputs: Vec<BoatInput>,
    commands: Vec<BoatCommand>,
    truth: EncodedPublisher<TruthFrame>,
    events: Vec<WorldEvent>,
    actuation_timeout_s: f64,
    last_tick: Instant,
    frames: u64,
}

impl PoolActor {
    pub fn build(setup: &mut Setup<'_>, args: &PoolArgs) -> Result<Self, ActorError> {
        let pacer = Pacer::new(args.speed, MAX_TICK_S).map_err(ActorError::failed)?;
        if !(args.truth_period_s.is_finite() && args.truth_period_s > 0.0) {
            return Err(ActorError::failed(format!(
                "--truth-period-s {} must be positive",
                args.truth_period_s
            )));
        }
        let disturbances = if args.calm {
            DisturbanceParams::calm()
        } else {
            DisturbanceParams::pool()
        };
        let mut world = World::new(WorldConfig {
            disturbances,
            seed: args.seed,
            ..WorldConfig::default()
        })
        .map_err(|e| ActorError::failed(format!("bad world: {e}")))?;
        for pose in &args.boats {
            world
                .add_boat(*pose)
                .map_err(|e| ActorError::failed(format!("boat at {pose:?}: {e}")))?;
        }
        for pose in &args.anchored {
            world
                .add_anchored(*pose)
                .map_err(|e| ActorError::failed(format!("anchored piece at {pose:?}: {e}")))?;
        }
        for rect in &args.obstacles {
            let polygon =
                ConvexPolygon::rectangle(rect.max_x - rect.min_x, rect.max_y - rect.min_y)
                    .map_err(|e| ActorError::failed(format!("obstacle {rect:?}: {e}")))?
                    .transformed(&Pose2::new(
                        (rect.min_x + rect.max_x) / 2.0,
                        (rect.min_y + rect.max_y) / 2.0,
                        0.0,
                    ));
            world.add_obstacle(polygon);
        }
        let mut inputs = Vec::with_capacity(args.boats.len());
        for boat in 0..args.boats.len() as u32 {
            let actuation = setup.subscribe_encoded(&boat_actuation_topic(boat))?;
            inputs.push(BoatInput {
                actuation,
                command: BoatCommand::default(),
                received_s: f64::NEG_INFINITY,
            });
        }
        setup.every(pacer.wall_period(args.truth_period_s));
        tracing::info!(
            target: "flotilla::pool",
            boats = args.boats.len(),
            anchored = args.anchored.len(),
            obstacles = args.obstacles.len(),
            speed = args.speed,
            "pool ready"
        );
        Ok(Self {
            world,
            pacer,
            commands: vec![BoatCommand::default(); inputs.len()],
            inputs,
            truth: setup.publish_encoded(&truth_topic())?,
            events: Vec::new(),
            actuation_timeout_s: args.actuation_timeout_s,
            last_tick: Instant::now(),
            frames: 0,
        })
    }

    fn take_actuations(&mut self) -> Result<(), ActorError> {
        let now = self.world.time_s();
        for (boat, input) in self.inputs.iter_mut().enumerate() {
            while let Some(actuation) = input.actuation.next().map_err(ActorError::failed)? {
                if actuation.boat as usize == boat {
                    input.command = actuation.command;
                    input.received_s = now;
                } else {
                    tracing::warn!(target: "flotilla::pool", boat, from = actuation.boat, "actuation on another boat's topic dropped");
                }
            }
        }
        Ok(())
    }

    fn tick(&mut self) -> Result<(), ActorError> {
        let now = Instant::now();
        let wall = now.duration_since(self.last_tick);
        self.last_tick = now;
        let dt = self.pacer.advance(wall.max(Duration::from_micros(1)));
        let time = self.world.time_s();
        for (command, input) in self.commands.iter_mut().zip(&self.inputs) {
            *command = if time - input.received_s <= self.actuation_timeout_s {
                input.command
            } else {
                BoatCommand::default()
            };
        }
        match self.world.step(dt, &self.commands) {
            Ok(events) => self.events.extend(events),
            // A bad command is the boat's fault, not the pool's: cut that boat's jets and go on.
            Err(e) => {
                tracing::warn!(target: "flotilla::pool", error = %e, "step rejected; stepping with every jet off");
                self.commands.fill(BoatCommand::default());
                let events = self
                    .world
                    .step(dt, &self.commands)
                    .map_err(|e| ActorError::failed(format!("step failed: {e}")))?;
                self.events.extend(events);
            }
        }
        let frame = TruthFrame {
            time_s: self.world.time_s(),
            boats: self.world.ground_truth(),
            events: std::mem::take(&mut self.events),
            modules: Vec::new(),
        };
        match self.truth.send(&frame) {
            Ok(()) => self.frames += 1,
            Err(e) => tracing::warn!(target: "flotilla::pool", error = %e, "truth frame not sent"),
        }
        if self.frames % 500 == 1 {
            tracing::info!(target: "flotilla::pool", time_s = frame.time_s, speed = self.pacer.speed(), "stepping");
        }
        Ok(())
    }
}

impl Actor for PoolActor {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, wake: Wake) -> Result<Flow, ActorError> {
        self.take_actuations()?;
        if let Wake::Timer(_) = wake {
            self.tick()?;
        }
        Ok(Flow::Continue)
    }
}
