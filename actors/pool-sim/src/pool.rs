//! The pool actor: integrates the world from each boat's latest actuation and publishes the
//! ground truth the cameras observe, either paced by the wall clock or in lock step with the
//! loop (see [`crate::lockstep`]).

use std::time::{Duration, Instant};

use flotilla_messages::fleet::{
    boat_actuation_topic, planned_topic, poses_topic, pull_out_topic, recycle_topic, truth_topic,
    BoatActuation, Planned, PoseBatch, PullOut, Recycle, TruthFrame, RECYCLE_DELAY_S,
    RECYCLE_REACH_M,
};
use flotilla_model::{BoatCommand, ConvexPolygon, Pose2, Rect};
use flotilla_physics::{DisturbanceParams, World, WorldConfig, WorldEvent};
use flotilla_runtime::{Actor, ActorError, Context, Flow, Setup, Wake};
use flotilla_transports::{EncodedPublisher, EncodedSubscriber};

use flotilla_messages::stiffness::{
    out_of_plane_topic, tension_order_topic, OutOfPlaneFrame, TensionOrder,
};

use crate::args::{parse_pose, parse_rect};
use crate::lockstep::{Lockstep, Next};
use crate::out_of_plane::{OutOfPlane, WaveField};
use crate::pacer::Pacer;
use crate::recycle::in_reach;
use crate::status::{pool_status_topic, PoolStatus};
use crate::wire;

/// Largest simulated time one tick may advance: a stalled pool slows the run, it does not jump.
const MAX_TICK_S: f64 = 0.1;
/// How often a lock-step pool looks for rounds to send again or give up on.
const LOCKSTEP_CHECK: Duration = Duration::from_millis(20);

/// Command-line arguments of the pool actor.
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
    /// Simulation seconds per wall second (in lock step, the most).
    #[arg(long, default_value_t = 1.0, value_parser = flotilla_runtime::numbers::speed)]
    pub speed: f64,
    /// Simulation seconds between truth frames (faster than the fastest camera); in lock step,
    /// the step of every round.
    #[arg(long, default_value_t = 0.02, value_parser = flotilla_runtime::numbers::sim_seconds)]
    pub truth_period_s: f64,
    /// Advance only when every boat has answered the last truth frame's poses (deterministic).
    #[arg(long)]
    pub lockstep: bool,
    /// Lock step: every round waits for the coordinator too (its word that it acted on the
    /// round's pose batch), so its plans are issued on the same rounds in every run.
    #[arg(long, requires = "lockstep")]
    pub await_coordinator: bool,
    /// Stop stepping at this simulated time.
    #[arg(long, value_parser = flotilla_runtime::numbers::sim_seconds)]
    pub until_s: Option<f64>,
    /// A boat whose last actuation is older than this (simulation seconds) gets its jets cut,
    /// as a real boat's do when its computer dies.
    #[arg(long, default_value_t = 1.0, value_parser = flotilla_runtime::numbers::sim_seconds)]
    pub actuation_timeout_s: f64,
    /// Still water: no current, gusts or waves.
    #[arg(long)]
    pub calm: bool,
    /// Seed of the pool's random disturbances.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Out-of-plane motion: regular waves of this height (m, crest to trough) heave, roll and
    /// pitch the hulls, docked ones through their connections' stiffness; 0: not modelled.
    #[arg(long, default_value_t = 0.0, value_parser = flotilla_runtime::numbers::wave_height)]
    pub wave_height_m: f64,
    /// The boats start docked wherever they are placed at a docked pose (a raft laid out
    /// assembled), their winches held at `--docked-tension`.
    #[arg(long)]
    pub docked_start: bool,
    /// Tension fraction of the winches of a raft placed docked, until the boats command theirs.
    #[arg(long, default_value_t = 1.0, value_parser = flotilla_runtime::numbers::fraction)]
    pub docked_tension: f64,
    /// Paced running: hold the clock at zero (publishing the truth, so the loop can start) until
    /// every boat has sent an actuation, so an experiment's pool time starts with the fleet up.
    #[arg(long)]
    pub await_boats: bool,
}

/// What a boat of a raft placed docked holds until it is heard from: hooks out, loops held.
fn docked_hold(tension: f64) -> BoatCommand {
    BoatCommand {
        thrust_n: [0.0; 4],
        mechanism: flotilla_model::MechanismCommand {
            hooks: [flotilla_model::HookCommand::Sweep; 2],
            winches: [flotilla_model::WinchCommand::Close { tension }; 2],
        },
    }
}

struct BoatInput {
    actuation: EncodedSubscriber<BoatActuation>,
    command: BoatCommand,
    /// Pool time the last actuation arrived.
    received_s: f64,
}

/// What a boat's actuators carry out at pool time `time_s` from the `last` command it sent, at
/// `received_s`: that command while it is fresh, then jets off with the connectors held.
fn applied(last: BoatCommand, received_s: f64, time_s: f64, timeout_s: f64) -> BoatCommand {
    if time_s - received_s <= timeout_s {
        last
    } else {
        last.jets_off()
    }
}

/// The pool actor: integrates the world from the boats' actuations, publishes ground truth and
/// status, and performs recycle and pull-out requests.
pub struct PoolActor {
    world: World,
    pacer: Pacer,
    inputs: Vec<BoatInput>,
    commands: Vec<BoatCommand>,
    recycles: EncodedSubscriber<Recycle>,
    /// Recycle requests not yet due.
    pending_recycles: Vec<Recycle>,
    pull_outs: EncodedSubscriber<PullOut>,
    truth: EncodedPublisher<TruthFrame>,
    status: EncodedPublisher<PoolStatus>,
    events: Vec<WorldEvent>,
    actuation_timeout_s: f64,
    truth_period_s: f64,
    until_s: Option<f64>,
    last_tick: Instant,
    frames: u64,
    lockstep: Option<LockstepPorts>,
    out_of_plane: Option<OutOfPlanePorts>,
    await_boats: bool,
}

/// The out-of-plane model and its topics, when waves are modelled.
struct OutOfPlanePorts {
    model: OutOfPlane,
    frames: EncodedPublisher<OutOfPlaneFrame>,
    orders: EncodedSubscriber<TensionOrder>,
}

/// What only a lock-step pool has: the pose batches it waits on and the frame it may repeat.
struct LockstepPorts {
    protocol: Lockstep,
    /// The coordinator's word on each round it acted on, when the run has one.
    planner: Option<EncodedSubscriber<Planned>>,
    poses: EncodedSubscriber<PoseBatch>,
    last_frame: Option<TruthFrame>,
    stalls: u64,
    /// The speed cap: no step before this.
    due: Instant,
}

impl PoolActor {
    /// Builds the world of `args` and opens the pool's topics; fails on a bad speed, truth period
    /// or start pose.
    pub fn build(setup: &mut Setup<'_>, args: &PoolArgs) -> Result<Self, ActorError> {
        let pacer = Pacer::new(args.speed, MAX_TICK_S)
            .map_err(|e| ActorError::caused("cannot pace the pool", e))?;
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
        .map_err(|e| ActorError::caused("bad world", e))?;
        for pose in &args.boats {
            world
                .add_boat(*pose)
                .map_err(|e| ActorError::caused(format!("boat at {pose:?}"), e))?;
        }
        for pose in &args.anchored {
            world
                .add_anchored(*pose)
                .map_err(|e| ActorError::caused(format!("anchored piece at {pose:?}"), e))?;
        }
        for rect in &args.obstacles {
            let polygon =
                ConvexPolygon::rectangle(rect.max_x - rect.min_x, rect.max_y - rect.min_y)
                    .map_err(|e| ActorError::caused(format!("obstacle {rect:?}"), e))?
                    .transformed(&Pose2::new(
                        (rect.min_x + rect.max_x) / 2.0,
                        (rect.min_y + rect.max_y) / 2.0,
                        0.0,
                    ));
            world.add_obstacle(polygon);
        }
        if !(args.docked_tension.is_finite() && (0.0..=1.0).contains(&args.docked_tension)) {
            return Err(ActorError::failed(format!(
                "--docked-tension {} must be in [0, 1]",
                args.docked_tension
            )));
        }
        let initial = if args.docked_start {
            let docked = world.dock_placed(0.01, args.docked_tension);
            tracing::info!(target: "flotilla::pool", connections = docked, "raft placed docked");
            docked_hold(args.docked_tension)
        } else {
            BoatCommand::default()
        };
        let out_of_plane = if args.wave_height_m > 0.0 {
            let waves = &world.config().disturbances.waves;
            let field = WaveField::new(waves.wavelength_m, args.wave_height_m, waves.direction_rad)
                .map_err(|e| ActorError::caused("--wave-height-m", e))?;
            Some(OutOfPlanePorts {
                model: OutOfPlane::new(field),
                frames: setup.publish_encoded(&out_of_plane_topic())?,
                orders: setup.subscribe_encoded(&tension_order_topic())?,
            })
        } else if args.wave_height_m == 0.0 {
            None
        } else {
            return Err(ActorError::failed(format!(
                "--wave-height-m {} must be 0 or positive",
                args.wave_height_m
            )));
        };
        let mut inputs = Vec::with_capacity(args.boats.len());
        for boat in 0..args.boats.len() as u32 {
            let actuation = setup.subscribe_encoded(&boat_actuation_topic(boat))?;
            inputs.push(BoatInput {
                actuation,
                command: initial,
                received_s: f64::NEG_INFINITY,
            });
        }
        if args.until_s.is_some_and(|t| !t.is_finite()) {
            return Err(ActorError::failed("--until-s must be finite"));
        }
        let lockstep = if args.lockstep {
            // Fine enough for the speed cap to step on time.
            setup.every(LOCKSTEP_CHECK.min(pacer.wall_period(args.truth_period_s) / 4));
            let protocol = Lockstep::new(args.boats.len());
            let (protocol, planner) = if args.await_coordinator {
                let planned = setup.subscribe_encoded(&planned_topic())?;
                (protocol.awaiting_planner(), Some(planned))
            } else {
                (protocol, None)
            };
            Some(LockstepPorts {
                protocol,
                planner,
                poses: setup.subscribe_encoded(&poses_topic())?,
                last_frame: None,
                stalls: 0,
                due: Instant::now(),
            })
        } else {
            setup.every(pacer.wall_period(args.truth_period_s));
            None
        };
        tracing::info!(
            target: "flotilla::pool",
            boats = args.boats.len(),
            anchored = args.anchored.len(),
            obstacles = args.obstacles.len(),
            speed = args.speed,
            lockstep = args.lockstep,
            "pool ready"
        );
        Ok(Self {
            world,
            pacer,
            commands: vec![BoatCommand::default(); inputs.len()],
            inputs,
            recycles: setup.subscribe_encoded(&recycle_topic())?,
            pending_recycles: Vec::new(),
            pull_outs: setup.subscribe_encoded(&pull_out_topic())?,
            truth: setup.publish_encoded(&truth_topic())?,
            status: setup.publish_encoded(&pool_status_topic())?,
            events: Vec::new(),
            actuation_timeout_s: args.actuation_timeout_s,
            truth_period_s: args.truth_period_s,
            until_s: args.until_s,
            last_tick: Instant::now(),
            frames: 0,
            lockstep,
            out_of_plane,
            await_boats: args.await_boats,
        })
    }

    fn finished(&self) -> bool {
        self.until_s
            .is_some_and(|until| self.world.time_s() >= until)
    }

    fn take_actuations(&mut self) -> Result<(), ActorError> {
        let now = self.world.time_s();
        for (boat, input) in self.inputs.iter_mut().enumerate() {
            while let Some(actuation) = input.actuation.next()? {
                if actuation.boat as usize != boat {
                    tracing::warn!(target: "flotilla::pool", boat, from = actuation.boat, "actuation on another boat's topic dropped");
                } else if let Some(lockstep) = self.lockstep.as_mut() {
                    // A boat greets with an unstamped actuation; its stamped ones answer rounds.
                    lockstep.protocol.greet(actuation.boat);
                    if actuation.time_s.is_finite() {
                        lockstep.protocol.answer(
                            actuation.boat,
                            actuation.time_s,
                            actuation.command,
                        );
                    }
                } else {
                    input.command = actuation.command;
                    input.received_s = now;
                }
            }
        }
        Ok(())
    }

    /// Takes out of the structure what the operator's hand asks for.
    fn take_pull_outs(&mut self) -> Result<(), ActorError> {
        while let Some(request) = self.pull_outs.next()? {
            let (at, to) = (request.at, request.to);
            match self.world.pull_out(at.x, at.y, RECYCLE_REACH_M, to) {
                Ok(body) => {
                    tracing::info!(target: "flotilla::pool", ?body, x = at.x, y = at.y, time_s = self.world.time_s(), "pulled out of the structure")
                }
                Err(e) => {
                    tracing::warn!(target: "flotilla::pool", error = %e, "pull-out failed")
                }
            }
        }
        Ok(())
    }

    /// Performs the recycle requests whose boat is still where the request saw it: as they
    /// come, or in lock step [`RECYCLE_DELAY_S`] after they were issued, in the order issued.
    fn take_recycles(&mut self) -> Result<(), ActorError> {
        while let Some(request) = self.recycles.next()? {
            self.pending_recycles.push(request);
        }
        let now = self.world.time_s();
        let delay = if self.lockstep.is_some() {
            RECYCLE_DELAY_S
        } else {
            f64::NEG_INFINITY
        };
        self.pending_recycles
            .sort_by(|a, b| a.issued_s.total_cmp(&b.issued_s).then(a.boat.cmp(&b.boat)));
        let due = self
            .pending_recycles
            .partition_point(|r| r.issued_s + delay <= now);
        let requests: Vec<Recycle> = self.pending_recycles.drain(..due).collect();
        for request in requests {
            let Some(hull) = self.world.boat(request.boat).map(|b| b.pose) else {
                tracing::warn!(target: "flotilla::pool", boat = request.boat, "recycle of an unknown boat ignored");
                continue;
            };
            if !in_reach(&hull, &request) {
                continue;
            }
            match self.world.recycle(request.boat, request.to) {
                Ok(module) => {
                    tracing::info!(target: "flotilla::pool", boat = request.boat, module, time_s = self.world.time_s(), "recycled")
                }
                Err(e) => {
                    tracing::warn!(target: "flotilla::pool", boat = request.boat, error = %e, "recycle failed")
                }
            }
        }
        Ok(())
    }

    /// Paced running: advances by the wall time since the last tick times the speed.
    fn tick(&mut self) -> Result<(), ActorError> {
        let now = Instant::now();
        let wall = now.duration_since(self.last_tick);
        self.last_tick = now;
        if self.finished() {
            return Ok(());
        }
        if self.await_boats {
            if self.inputs.iter().any(|i| !i.received_s.is_finite()) {
                self.publish();
                return Ok(());
            }
            self.await_boats = false;
            tracing::info!(target: "flotilla::pool", "every boat is up: the clock starts");
            // The wait is not simulated time.
            return Ok(());
        }
        let dt = self.pacer.advance(wall.max(Duration::from_micros(1)));
        self.advance(dt)?;
        self.publish();
        Ok(())
    }

    /// Steps the world by `dt` from each boat's command (jets off once its actuation is stale,
    /// connectors held).
    fn advance(&mut self, dt: f64) -> Result<(), ActorError> {
        let time = self.world.time_s();
        for (command, input) in self.commands.iter_mut().zip(&self.inputs) {
            *command = applied(
                input.command,
                input.received_s,
                time,
                self.actuation_timeout_s,
            );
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
                    .map_err(|e| ActorError::caused("step failed", e))?;
                self.events.extend(events);
            }
        }
        Ok(())
    }

    /// Publishes the world's truth and the pool's status.
    fn publish(&mut self) {
        let frame = TruthFrame {
            time_s: self.world.time_s(),
            boats: self
                .world
                .ground_truth()
                .into_iter()
                .map(wire::boat_truth)
                .collect(),
            events: self.events.drain(..).map(wire::pool_event).collect(),
            modules: self.world.modules(),
        };
        match self.truth.send(&frame) {
            Ok(()) => self.frames += 1,
            Err(e) => tracing::warn!(target: "flotilla::pool", error = %e, "truth frame not sent"),
        }
        let status = PoolStatus {
            time_s: frame.time_s,
            lockstep: self.lockstep.is_some(),
            stalls: self.lockstep.as_ref().map_or(0, |l| l.stalls),
            until_s: self.until_s,
        };
        if let Err(e) = self.status.send(&status) {
            tracing::warn!(target: "flotilla::pool", error = %e, "status not sent");
        }
        if let Some(ports) = self.out_of_plane.as_mut() {
            match ports.model.frame(&self.world) {
                Ok(frame) => {
                    if let Err(e) = ports.frames.send(&frame) {
                        tracing::warn!(target: "flotilla::pool", error = %e, "out-of-plane frame not sent");
                    }
                }
                Err(e) => {
                    tracing::warn!(target: "flotilla::pool", error = %e, "out-of-plane motion not solved")
                }
            }
        }
        if self.frames % 500 == 1 {
            tracing::info!(target: "flotilla::pool", time_s = frame.time_s, speed = self.pacer.speed(), stalls = status.stalls, "stepping");
        }
        if let Some(lockstep) = self.lockstep.as_mut() {
            lockstep.protocol.begin(frame.time_s, Instant::now());
            lockstep.last_frame = Some(frame);
        }
    }

    /// Lock-step running: takes the round's pose batches and decides whether to step.
    fn lockstep(&mut self) -> Result<(), ActorError> {
        let ended = self.finished();
        let Some(lockstep) = self.lockstep.as_mut() else {
            return Ok(());
        };
        if let Some(planner) = &lockstep.planner {
            while let Some(planned) = planner.next()? {
                lockstep.protocol.planned(planned.time_s);
            }
        }
        while let Some(batch) = lockstep.poses.next()? {
            lockstep
                .protocol
                .batch(batch.time_s, batch.poses.iter().map(|p| p.boat));
        }
        let now = Instant::now();
        let next = lockstep.protocol.next(now);
        match next {
            Next::Wait => {}
            Next::Start => {
                tracing::info!(target: "flotilla::pool", "every boat is up: lock step begins");
                self.publish();
            }
            Next::Resend => {
                lockstep.protocol.resent(now);
                if let Some(frame) = &lockstep.last_frame {
                    if let Err(e) = self.truth.send(frame) {
                        tracing::warn!(target: "flotilla::pool", error = %e, "truth frame not sent again");
                    }
                }
            }
            Next::Step { stalled } => {
                if ended || now < lockstep.due {
                    return Ok(());
                }
                // On schedule, catching up at most one period after a slow round.
                let period = self.pacer.wall_period(self.truth_period_s);
                let behind = now.checked_sub(period).unwrap_or(now);
                lockstep.due = lockstep.due.checked_add(period).unwrap_or(now).max(behind);
                let time = lockstep.protocol.time_s().unwrap_or(f64::NEG_INFINITY);
                if stalled {
                    lockstep.stalls += 1;
                    let missing = lockstep.protocol.missing();
                    let planner_missing = lockstep.protocol.planner_missing();
                    tracing::warn!(target: "flotilla::pool", time_s = time, ?missing, planner_missing, "the round was not answered: stepped without it (missing boats' jets off); the run is no longer deterministic");
                    for boat in missing {
                        if let Some(input) = self.inputs.get_mut(boat as usize) {
                            input.command = input.command.jets_off();
                        }
                    }
                }
                for (input, answer) in self.inputs.iter_mut().zip(lockstep.protocol.answers()) {
                    if let Some(command) = answer {
                        input.command = *command;
                        input.received_s = time;
                    }
                }
                self.advance(self.truth_period_s)?;
                self.publish();
            }
        }
        Ok(())
    }
}

impl Actor for PoolActor {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, wake: Wake) -> Result<Flow, ActorError> {
        self.take_actuations()?;
        self.take_recycles()?;
        self.take_pull_outs()?;
        if let Some(ports) = self.out_of_plane.as_mut() {
            while let Some(order) = ports.orders.next()? {
                ports.model.order(order);
            }
        }
        if self.lockstep.is_some() {
            self.lockstep()?;
        } else if let Wake::Timer(_) = wake {
            self.tick()?;
        }
        Ok(Flow::Continue)
    }
}

#[cfg(test)]
mod tests {
    use clap::Parser as _;
    use flotilla_model::{MechanismCommand, WinchCommand};

    use super::*;

    #[derive(clap::Parser)]
    struct Cli {
        #[command(flatten)]
        pool: PoolArgs,
    }

    #[test]
    fn numbers_a_manifest_gives_the_pool_are_refused_out_of_range_with_the_range() {
        for (flag, value, range) in [
            ("--speed", "1e9", "[0.01, 100]"),
            ("--speed", "nan", "[0.01, 100]"),
            ("--truth-period-s", "0", "[0.001, 604800]"),
            ("--until-s", "inf", "[0.001, 604800]"),
            ("--actuation-timeout-s", "-1", "[0.001, 604800]"),
            ("--wave-height-m", "1e300", "[0, 30]"),
            ("--docked-tension", "2", "[0, 1]"),
        ] {
            let error = Cli::try_parse_from(["pool".to_owned(), format!("{flag}={value}")])
                .err()
                .unwrap_or_else(|| panic!("{flag} {value} is accepted"));
            assert!(error.to_string().contains(range), "{flag} {value}: {error}");
        }
        let fine =
            Cli::try_parse_from(["pool", "--speed", "8", "--wave-height-m", "0.02"]).unwrap();
        assert_eq!((fine.pool.speed, fine.pool.wave_height_m), (8.0, 0.02));
    }

    #[test]
    fn a_boat_gone_quiet_has_its_jets_cut_and_its_connectors_held() {
        let loops_in = MechanismCommand {
            winches: [WinchCommand::Close { tension: 1.0 }; 2],
            ..MechanismCommand::default()
        };
        let last = BoatCommand {
            thrust_n: [0.5; 4],
            mechanism: loops_in,
        };
        assert_eq!(applied(last, 10.0, 10.1, 0.25), last);
        let quiet = applied(last, 10.0, 10.5, 0.25);
        assert_eq!(quiet.thrust_n, [0.0; 4]);
        assert_eq!(quiet.mechanism, loops_in);
        // A boat never heard from has nothing to hold.
        let never = applied(BoatCommand::default(), f64::NEG_INFINITY, 0.0, 0.25);
        assert_eq!(never, BoatCommand::default());
    }
}
