//! The coordinator actor: pose batches in, boat plans, recycle requests and assembly progress
//! out, every decision journaled first. Restarted by its supervisor with the same arguments, it
//! resumes from the journal (and repeats the recycle requests of boats still returning).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use flotilla_messages::fleet::{
    diagnosis_topic, planned_topic, plans_topic, poses_topic, progress_topic, recycle_topic,
    AssemblyDiagnosis, AssemblyProgress, BoatPlan, Planned, PoseBatch, Recycle,
};
use flotilla_messages::planner::{
    trajectory_answers_topic, trajectory_requests_topic, TrajectoryAnswer, TrajectoryRequest,
};
use flotilla_model::Pose2;
use flotilla_planning::{Blueprint, Point};
use flotilla_runtime::{Actor, ActorError, Context, Flow, Setup, Wake};
use flotilla_transports::{EncodedPublisher, EncodedSubscriber};

use crate::assembly::{choose_seed, Assembly, SeedChoice, TrajectoryPlanning};
use crate::journal::{Genesis, Seeding};
use crate::machine::MachineConfig;

/// Command-line arguments of the coordinator actor.
#[derive(Debug, Clone, clap::Args)]
pub struct CoordinatorArgs {
    /// The blueprint to assemble.
    #[arg(long)]
    pub blueprint: PathBuf,
    /// The journal (redb file); created if missing, resumed if it exists.
    #[arg(long)]
    pub journal: PathBuf,
    /// Boats in the fleet, ids 0..N; boat 0 starts docked at the seed site unless it is
    /// `fixed`.
    #[arg(long)]
    pub boats: u32,
    /// The seed site: `auto` (least plan height), `fixed` (beside the fixed pieces at one end;
    /// no boat starts docked) or a site id.
    #[arg(long, default_value = "auto")]
    pub seed_site: SeedChoice,
    /// Where the seed site lies in the pool frame (m).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = flotilla_runtime::numbers::pool_coordinate)]
    pub seed_x: f64,
    /// The seed site's y in the pool frame (m), with `seed_x` its x.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = flotilla_runtime::numbers::pool_coordinate)]
    pub seed_y: f64,
    /// Machine and docking parameters (TOML; missing keys take the defaults).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// A boat's home `x,y,heading` (m, m, rad), where it returns when recycled; once per boat
    /// in boat-id order. Needed when there are fewer boats than sites.
    #[arg(long = "home", value_parser = parse_home, allow_hyphen_values = true)]
    pub homes: Vec<Pose2>,
    /// Lock step: act on pool time only (plans and recycle requests repeated from the pose
    /// batches, never from the wall-time timer), so a seed gives the same run.
    #[arg(long)]
    pub lockstep: bool,
    /// Who answers REPLAN's trajectory questions: the `trajectory-planner` actor, over the
    /// planner topics, or the planner called in this process.
    #[arg(long, value_enum, default_value = "actor")]
    pub trajectory_planner: TrajectoryPlanning,
}

fn parse_home(text: &str) -> Result<Pose2, String> {
    let values: Vec<f64> = text
        .split(',')
        .map(|v| v.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("home must be `x,y,heading`, got {text:?}: {e}"))?;
    match values[..] {
        [x, y, heading] if values.iter().all(|v| v.is_finite()) => Ok(Pose2::new(x, y, heading)),
        _ => Err(format!(
            "home must be three finite numbers `x,y,heading`, got {text:?}"
        )),
    }
}

/// The coordinator actor: runs the journaled assembly on the fleet's pose batches and publishes its
/// plans, recycle requests, progress and diagnosis.
pub struct Coordinator {
    assembly: Assembly,
    poses: EncodedSubscriber<PoseBatch>,
    plans: EncodedPublisher<BoatPlan>,
    recycles: EncodedPublisher<Recycle>,
    progress: EncodedPublisher<AssemblyProgress>,
    diagnosis: EncodedPublisher<AssemblyDiagnosis>,
    /// Fleet time of the last diagnosis sent.
    diagnosed_s: f64,
    /// Fleet time of the latest pose batch (0 before the first).
    time_s: f64,
    /// Fleet time of the latest pose batch acted on.
    batch_s: f64,
    repeat: flotilla_runtime::TimerId,
    /// In lock step, the word to the pool on each batch acted on.
    planned: Option<EncodedPublisher<Planned>>,
    /// Fleet time of the last repeat of the plans.
    repeated_s: f64,
    reported: Option<AssemblyProgress>,
    /// With the trajectory planner an actor: its topics and the question last sent.
    planner: Option<PlannerLink>,
    /// In lock step, the batch whose word to the pool waits for the trajectory planner's answer.
    held_batch_s: Option<f64>,
}

/// The coordinator's side of the trajectory planner's topics.
struct PlannerLink {
    requests: EncodedPublisher<TrajectoryRequest>,
    answers: EncodedSubscriber<TrajectoryAnswer>,
    /// The question last sent, when, and how long to wait before asking it again.
    sent: Option<(u64, Instant, Duration)>,
}

impl PlannerLink {
    /// Sends `request` if it was not sent yet, or again once its answer is overdue (the planner
    /// was killed or is slow), each wait twice the last, up to `ASK_AGAIN_MAX`.
    fn ask(&mut self, request: &TrajectoryRequest) {
        let wait = match self.sent {
            Some((id, at, wait)) if id == request.id => {
                if at.elapsed() < wait {
                    return;
                }
                tracing::warn!(target: "flotilla::coordinator", id, waited_s = wait.as_secs_f64(), "no answer from the trajectory planner: asking again");
                (wait * 2).min(ASK_AGAIN_MAX)
            }
            _ => ASK_AGAIN_AFTER,
        };
        if let Err(e) = self.requests.send(request) {
            tracing::warn!(target: "flotilla::coordinator", id = request.id, error = %e, "trajectory request not sent");
        }
        self.sent = Some((request.id, Instant::now(), wait));
    }
}

/// A trajectory question unanswered this long (wall time) is asked again...
const ASK_AGAIN_AFTER: Duration = Duration::from_millis(500);
/// ...then after twice as long each time, up to this.
const ASK_AGAIN_MAX: Duration = Duration::from_secs(8);

/// Boats' commands go stale after a second of fleet time without one, so plans are repeated
/// every `REPEAT_S` of fleet time (the pose batches' clock: a simulation faster than real time
/// needs them faster in wall time), and every `REPEAT_PERIOD` of wall time when no poses come.
const REPEAT_S: f64 = 0.4;
const REPEAT_PERIOD: Duration = Duration::from_millis(500);
/// Fleet seconds between diagnoses.
const DIAGNOSE_EVERY_S: f64 = 1.0;

impl Coordinator {
    /// Reads the blueprint and configuration, chooses the seed site and opens (or resumes) the
    /// journaled assembly and the fleet's topics.
    pub fn build(setup: &mut Setup<'_>, args: &CoordinatorArgs) -> Result<Self, ActorError> {
        let text = std::fs::read_to_string(&args.blueprint).map_err(|e| {
            ActorError::failed(format!(
                "cannot read blueprint {}: {e}",
                args.blueprint.display()
            ))
        })?;
        let config = match &args.config {
            None => MachineConfig::default(),
            Some(path) => {
                let raw = std::fs::read_to_string(path).map_err(|e| {
                    ActorError::failed(format!("cannot read config {}: {e}", path.display()))
                })?;
                toml::from_str(&raw)
                    .map_err(|e| ActorError::failed(format!("config {}: {e}", path.display())))?
            }
        };
        let blueprint = Blueprint::parse(&text).map_err(|e| {
            ActorError::failed(format!("blueprint {}: {e}", args.blueprint.display()))
        })?;
        let seed = choose_seed(&blueprint, args.seed_site)
            .map_err(|e| ActorError::caused("cannot choose the seed site", e))?;
        let genesis = Genesis {
            blueprint: text,
            seed,
            seed_location: Point::new(args.seed_x, args.seed_y),
            boats: args.boats,
            seeding: match args.seed_site {
                SeedChoice::Fixed => Seeding::FixedEnd,
                SeedChoice::Auto | SeedChoice::Site(_) => Seeding::SeedBoat,
            },
            homes: args.homes.clone(),
        };
        let assembly = Assembly::open(&args.journal, genesis, config, args.trajectory_planner)
            .map_err(|e| ActorError::caused("cannot open the journal", e))?;
        let progress = assembly.progress();
        tracing::info!(
            target: "flotilla::coordinator",
            seed,
            sites = progress.sites,
            filled = progress.filled,
            journal = %args.journal.display(),
            "coordinator ready"
        );
        let repeat = setup.every(REPEAT_PERIOD);
        Ok(Coordinator {
            assembly,
            poses: setup.subscribe_encoded(&poses_topic())?,
            plans: setup.publish_encoded(&plans_topic())?,
            recycles: setup.publish_encoded(&recycle_topic())?,
            progress: setup.publish_encoded(&progress_topic())?,
            diagnosis: setup.publish_encoded(&diagnosis_topic())?,
            diagnosed_s: f64::NEG_INFINITY,
            time_s: 0.0,
            batch_s: f64::NEG_INFINITY,
            repeat,
            planned: if args.lockstep {
                Some(setup.publish_encoded(&planned_topic())?)
            } else {
                None
            },
            repeated_s: f64::NEG_INFINITY,
            reported: None,
            planner: match args.trajectory_planner {
                TrajectoryPlanning::Actor => Some(PlannerLink {
                    requests: setup.publish_encoded(&trajectory_requests_topic())?,
                    answers: setup.subscribe_encoded(&trajectory_answers_topic())?,
                    sent: None,
                }),
                TrajectoryPlanning::InProcess => None,
            },
            held_batch_s: None,
        })
    }

    /// Sends the trajectory question that waits, if it is new or its answer is overdue.
    fn ask(&mut self) {
        if let (Some(planner), Some(request)) = (&mut self.planner, self.assembly.asked()) {
            planner.ask(&request);
        }
    }

    /// Acts on the trajectory planner's answers.
    fn take_answers(&mut self) -> Result<(), ActorError> {
        let Some(planner) = &mut self.planner else {
            return Ok(());
        };
        let mut plans = Vec::new();
        while let Some(answer) = planner.answers.next()? {
            if let Some(problem) = &answer.problem {
                tracing::debug!(target: "flotilla::coordinator", id = answer.id, problem, "trajectory answer");
            }
            plans.extend(
                self.assembly
                    .answer(&answer, self.time_s)
                    .map_err(|e| ActorError::caused("cannot act on the trajectory answer", e))?,
            );
        }
        if !plans.is_empty() {
            self.send_recycles();
        }
        for plan in &plans {
            Self::send(&mut self.plans, plan);
        }
        Ok(())
    }

    /// In lock step, the pool hears that a batch was acted on once no trajectory question
    /// waits: the plans its answer gives belong to that batch's round.
    fn release_held_batch(&mut self) {
        if self.assembly.asked().is_none() {
            if let Some(time_s) = self.held_batch_s.take() {
                self.acted_on(time_s);
            }
        }
    }

    fn send(plans: &mut EncodedPublisher<BoatPlan>, plan: &BoatPlan) {
        if let Err(e) = plans.send(plan) {
            tracing::warn!(target: "flotilla::coordinator", boat = plan.boat, error = ?e, "plan not sent");
        }
    }

    /// Every held plan and pending recycle request again, to keep the boats' commands fresh.
    /// A repeat is stamped with the time it is sent: in lock step a boat takes it (a heartbeat
    /// of the plan it holds) a fixed time after that, not whenever a copy stamped long ago
    /// happens to arrive.
    fn repeat_plans(&mut self) {
        self.send_recycles();
        let now = self.time_s;
        for plan in self.assembly.current_plans() {
            let repeat = BoatPlan {
                issued_s: plan.issued_s.max(now),
                ..plan.clone()
            };
            Self::send(&mut self.plans, &repeat);
        }
    }

    /// Recycle requests go out before the plans that send the boats home, so the pool swaps a
    /// boat while it still lies at its site.
    fn send_recycles(&mut self) {
        for request in self.assembly.recycles(self.time_s) {
            if let Err(e) = self.recycles.send(&request) {
                tracing::warn!(target: "flotilla::coordinator", boat = request.boat, error = ?e, "recycle request not sent");
            }
        }
    }

    /// Tells a lock-step pool that the plans of the batch of `time_s` are out.
    fn acted_on(&mut self, time_s: f64) {
        if let Some(planned) = &mut self.planned {
            if let Err(e) = planned.send(&Planned { time_s }) {
                tracing::warn!(target: "flotilla::coordinator", error = ?e, "word to the pool not sent");
            }
        }
    }

    /// Why the open sites wait, once a second of fleet time.
    fn diagnose(&mut self) {
        if self.time_s - self.diagnosed_s < DIAGNOSE_EVERY_S {
            return;
        }
        self.diagnosed_s = self.time_s;
        if let Err(e) = self.diagnosis.send(&self.assembly.diagnosis(self.time_s)) {
            tracing::warn!(target: "flotilla::coordinator", error = ?e, "diagnosis not sent");
        }
    }

    fn report(&mut self, always: bool) {
        let progress = self.assembly.progress();
        if always || self.reported != Some(progress) {
            if self.reported.is_none_or(|r| r.filled != progress.filled) {
                tracing::info!(target: "flotilla::coordinator", filled = progress.filled, sites = progress.sites,
                    attempts = progress.dock_attempts, failures = progress.dock_failures, "progress");
            }
            if let Err(e) = self.progress.send(&progress) {
                tracing::warn!(target: "flotilla::coordinator", error = ?e, "progress not sent");
            }
            if self.reported != Some(progress) {
                // The launcher compares the filled sites with the pool's: keep them current.
                self.diagnosed_s = f64::NEG_INFINITY;
            }
            self.reported = Some(progress);
        }
    }
}

impl Actor for Coordinator {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, wake: Wake) -> Result<Flow, ActorError> {
        if wake == Wake::Timer(self.repeat) {
            // In lock step the pose batches come every round and pace the repeats; a repeat in
            // wall time would reach the boats at a time the run does not determine.
            if self.planned.is_none() {
                self.repeat_plans();
            }
            self.ask();
            self.report(true);
            self.diagnose();
            return Ok(Flow::Continue);
        }
        self.take_answers()?;
        while let Some(batch) = self.poses.next()? {
            // The pool sends a round again when an answer went missing: the batch was acted on
            // (unless its word waits for the trajectory planner).
            if self.planned.is_some() && batch.time_s <= self.batch_s {
                if self.held_batch_s.is_none() {
                    self.acted_on(batch.time_s);
                }
                continue;
            }
            self.batch_s = batch.time_s;
            self.time_s = batch.time_s;
            if batch.time_s - self.repeated_s >= REPEAT_S {
                self.repeated_s = batch.time_s;
                self.repeat_plans();
            }
            let poses = batch.poses.iter().map(|p| (p.boat, p.estimate.pose));
            // A journal that cannot be written is fatal: acting on an unrecorded decision could
            // fill a site twice after a restart.
            let plans = self
                .assembly
                .update(batch.time_s, poses)
                .map_err(|e| ActorError::caused("cannot act on the poses", e))?;
            if !plans.is_empty() {
                self.send_recycles();
            }
            for plan in &plans {
                Self::send(&mut self.plans, plan);
            }
            self.ask();
            if self.planned.is_some() && self.assembly.asked().is_some() {
                self.held_batch_s = Some(batch.time_s);
            } else {
                self.acted_on(batch.time_s);
            }
        }
        self.take_answers()?;
        self.ask();
        self.release_held_batch();
        self.report(false);
        self.diagnose();
        Ok(Flow::Continue)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_home_is_three_finite_comma_separated_numbers() {
        assert_eq!(parse_home("-5.8,-1.2,0"), Ok(Pose2::new(-5.8, -1.2, 0.0)));
        for bad in ["1,2", "1,2,3,4", "1,x,3", "1,2,inf", ""] {
            assert!(parse_home(bad).is_err(), "{bad:?} was accepted");
        }
    }
}
