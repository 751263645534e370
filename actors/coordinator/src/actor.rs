//! The coordinator actor: pose batches in, boat plans, recycle requests and assembly progress
//! out, every decision journaled first. Restarted by its supervisor with the same arguments, it
//! resumes from the journal (and repeats the recycle requests of boats still returning).

use std::path::PathBuf;
use std::time::Duration;

use flotilla_assembly_planner::{from_wire, seed_wish};
use flotilla_messages::fleet::{
    diagnosis_topic, planned_topic, plans_topic, poses_topic, progress_topic, recycle_topic,
    AssemblyDiagnosis, AssemblyProgress, BoatPlan, Planned, PoseBatch, Recycle,
};
use flotilla_messages::planner::{
    plan_answers_topic, plan_requests_topic, trajectory_answers_topic, trajectory_requests_topic,
    PlanAnswer, PlanRequest, TrajectoryAnswer, TrajectoryRequest,
};
use flotilla_model::Pose2;
use flotilla_planning::{choose_plan, Blueprint, Plan, Point, SeedChoice};
use flotilla_runtime::{Actor, ActorError, Context, Flow, Setup, Wake};
use flotilla_transports::trace;
use flotilla_transports::{EncodedPublisher, EncodedSubscriber};

use crate::assembly::{Assembly, Planning};
use crate::journal::{Genesis, Journal, JournalError, Replay, Seeding};
use crate::machine::MachineConfig;
use crate::planner_link::PlannerLink;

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
    pub trajectory_planner: Planning,
    /// Who plans the assembly (a new journal only; a resumed one holds its plan): the
    /// `assembly-planner` actor, over the planner topics, or the planner called in this process.
    #[arg(long, value_enum, default_value = "actor")]
    pub assembly_planner: Planning,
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
    /// The assembly, once it has its plan.
    assembly: Option<Assembly>,
    /// Until then, the plan asked of the assembly planner.
    unplanned: Option<Unplanned>,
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
    trajectory_planner: Option<PlannerLink<TrajectoryRequest, TrajectoryAnswer>>,
    /// In lock step, the batch whose word to the pool waits for the trajectory planner's answer.
    held_batch_s: Option<f64>,
}

/// A new assembly waiting for the assembly planner's plan.
struct Unplanned {
    journal: Journal,
    replay: Replay,
    args: CoordinatorArgs,
    config: MachineConfig,
    /// The plan asked for (the blueprint's text in it).
    request: PlanRequest,
    link: PlannerLink<PlanRequest, PlanAnswer>,
    /// The latest pose batch, acted on once the plan is there.
    batch: Option<PoseBatch>,
}

/// Boats' commands go stale after a second of fleet time without one, so plans are repeated
/// every `REPEAT_S` of fleet time (the pose batches' clock: a simulation faster than real time
/// needs them faster in wall time), and every `REPEAT_PERIOD` of wall time when no poses come.
const REPEAT_S: f64 = 0.4;
const REPEAT_PERIOD: Duration = Duration::from_millis(500);
/// Fleet seconds between diagnoses.
const DIAGNOSE_EVERY_S: f64 = 1.0;

/// What `args` assemble, with `plan`.
fn genesis(args: &CoordinatorArgs, blueprint: &str, plan: Plan) -> Genesis {
    Genesis {
        blueprint: blueprint.to_owned(),
        plan,
        seed_location: Point::new(args.seed_x, args.seed_y),
        boats: args.boats,
        seeding: match args.seed_site {
            SeedChoice::Fixed => Seeding::FixedEnd,
            SeedChoice::Auto | SeedChoice::Site(_) => Seeding::SeedBoat,
        },
        homes: args.homes.clone(),
    }
}

/// What a coordinator cannot start without.
fn read(args: &CoordinatorArgs) -> Result<(String, MachineConfig, Blueprint), ActorError> {
    let text = std::fs::read_to_string(&args.blueprint).map_err(|e| {
        ActorError::caused(
            format!("cannot read blueprint {}", args.blueprint.display()),
            e,
        )
    })?;
    let config = match &args.config {
        None => MachineConfig::default(),
        Some(path) => {
            let raw = std::fs::read_to_string(path).map_err(|e| {
                ActorError::caused(format!("cannot read config {}", path.display()), e)
            })?;
            toml::from_str(&raw)
                .map_err(|e| ActorError::caused(format!("config {}", path.display()), e))?
        }
    };
    let blueprint = Blueprint::parse(&text)
        .map_err(|e| ActorError::caused(format!("blueprint {}", args.blueprint.display()), e))?;
    Ok((text, config, blueprint))
}

impl Coordinator {
    /// Reads the blueprint and configuration and opens the journal: resumes the assembly it
    /// holds, or begins one with the assembly planner's plan (asked for, or planned here).
    pub fn build(setup: &mut Setup<'_>, args: &CoordinatorArgs) -> Result<Self, ActorError> {
        let (text, config, blueprint) = read(args)?;
        let (journal, replay) = Journal::open(&args.journal)
            .map_err(|e| ActorError::caused("cannot open the journal", e))?;
        let plan = match (&replay.genesis, args.assembly_planner) {
            (Some(held), _) => {
                if let SeedChoice::Site(site) = args.seed_site {
                    if held.seed() != site {
                        return Err(ActorError::caused(
                            "cannot resume the journal",
                            JournalError::Mismatch {
                                path: args.journal.clone(),
                                what: "the seed site",
                            },
                        ));
                    }
                }
                Some(held.plan.clone())
            }
            (None, Planning::InProcess) => Some(
                choose_plan(&blueprint, args.seed_site)
                    .map_err(|e| ActorError::caused("cannot plan the assembly", e))?,
            ),
            (None, Planning::Actor) => None,
        };
        let (assembly, unplanned) = match plan {
            Some(plan) => {
                let assembly = Assembly::with_journal(
                    journal,
                    replay,
                    genesis(args, &text, plan),
                    config,
                    args.trajectory_planner,
                )
                .map_err(|e| ActorError::caused("cannot open the assembly", e))?;
                (Some(assembly), None)
            }
            None => {
                let unplanned = Unplanned {
                    journal,
                    replay,
                    args: args.clone(),
                    config,
                    request: PlanRequest {
                        id: 1,
                        blueprint: text.clone(),
                        seed: seed_wish(args.seed_site),
                    },
                    link: PlannerLink::open(
                        setup,
                        "assembly",
                        &plan_requests_topic(),
                        &plan_answers_topic(),
                    )?,
                    batch: None,
                };
                (None, Some(unplanned))
            }
        };
        if let Some(assembly) = &assembly {
            Self::ready(assembly, &args.journal);
        }
        let repeat = setup.every(REPEAT_PERIOD);
        let mut coordinator = Coordinator {
            assembly,
            unplanned,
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
            trajectory_planner: match args.trajectory_planner {
                Planning::Actor => Some(PlannerLink::open(
                    setup,
                    "trajectory",
                    &trajectory_requests_topic(),
                    &trajectory_answers_topic(),
                )?),
                Planning::InProcess => None,
            },
            held_batch_s: None,
        };
        coordinator.ask_for_the_plan();
        Ok(coordinator)
    }

    fn ready(assembly: &Assembly, journal: &std::path::Path) {
        let progress = assembly.progress();
        tracing::info!(
            target: "flotilla::coordinator",
            seed = assembly.seed().index(),
            sites = progress.sites,
            filled = progress.filled,
            journal = %journal.display(),
            "coordinator ready"
        );
    }

    /// Sends the plan request while no plan is there, again while its answer is overdue.
    fn ask_for_the_plan(&mut self) {
        if let Some(unplanned) = &mut self.unplanned {
            unplanned.link.ask(unplanned.request.id, &unplanned.request);
        }
    }

    /// Begins the assembly once the assembly planner's answer is there; then acts on the
    /// latest pose batch, which waited for it.
    fn take_the_plan(&mut self) -> Result<(), ActorError> {
        let Some(unplanned) = &mut self.unplanned else {
            return Ok(());
        };
        let mut answer = None;
        while let Some(next) = unplanned.link.answers.next()? {
            if next.id == unplanned.request.id {
                answer = Some(next);
            }
        }
        while let Some(batch) = self.poses.next()? {
            unplanned.batch = Some(batch);
        }
        let Some(answer) = answer else {
            return Ok(());
        };
        let plan = answer.plan.map_err(|problem| {
            ActorError::failed(format!("the assembly planner has no plan: {problem}"))
        })?;
        let Some(unplanned) = self.unplanned.take() else {
            return Ok(());
        };
        let genesis = genesis(
            &unplanned.args,
            &unplanned.request.blueprint,
            from_wire(&plan),
        );
        let journal_path = unplanned.journal.path().to_owned();
        let assembly = Assembly::with_journal(
            unplanned.journal,
            unplanned.replay,
            genesis,
            unplanned.config,
            unplanned.args.trajectory_planner,
        )
        .map_err(|e| ActorError::caused("cannot begin the assembly with the planner's plan", e))?;
        Self::ready(&assembly, &journal_path);
        self.assembly = Some(assembly);
        if let Some(batch) = unplanned.batch {
            self.act_on(batch)?;
        }
        Ok(())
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
        let Some(assembly) = &self.assembly else {
            return;
        };
        let now = self.time_s;
        for plan in assembly.current_plans() {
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
        let Some(assembly) = &self.assembly else {
            return;
        };
        for request in assembly.recycles(self.time_s) {
            if let Err(e) = self.recycles.send(&request) {
                tracing::warn!(target: "flotilla::coordinator", boat = request.boat, error = ?e, "recycle request not sent");
            }
        }
    }

    /// Sends the trajectory question that waits, if it is new or its answer is overdue.
    fn ask(&mut self) {
        let request = self.assembly.as_ref().and_then(Assembly::asked);
        if let (Some(planner), Some(request)) = (&mut self.trajectory_planner, request) {
            planner.ask(request.id, &request);
        }
    }

    /// Acts on the trajectory planner's answers.
    fn take_answers(&mut self) -> Result<(), ActorError> {
        let (Some(planner), Some(assembly)) = (&mut self.trajectory_planner, &mut self.assembly)
        else {
            return Ok(());
        };
        let mut plans = Vec::new();
        while let Some(answer) = planner.answers.next()? {
            if let Some(problem) = &answer.problem {
                tracing::debug!(target: "flotilla::coordinator", id = answer.id, problem, "trajectory answer");
            }
            plans.extend(
                assembly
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
        let waiting = self.assembly.as_ref().and_then(Assembly::asked).is_some();
        if !waiting {
            if let Some(time_s) = self.held_batch_s.take() {
                self.acted_on(time_s);
            }
        }
    }

    /// One pose batch: the plans the assembly gives on it, sent.
    fn act_on(&mut self, batch: PoseBatch) -> Result<(), ActorError> {
        // The pool sends a round again when an answer went missing: the batch was acted on
        // (unless its word waits for the trajectory planner).
        if self.planned.is_some() && batch.time_s <= self.batch_s {
            if self.held_batch_s.is_none() {
                self.acted_on(batch.time_s);
            }
            return Ok(());
        }
        self.batch_s = batch.time_s;
        self.time_s = batch.time_s;
        if batch.time_s - self.repeated_s >= REPEAT_S {
            self.repeated_s = batch.time_s;
            self.repeat_plans();
        }
        let Some(assembly) = &mut self.assembly else {
            return Ok(());
        };
        let poses = batch.poses.iter().map(|p| (p.boat, p.estimate.pose));
        let asked_before = assembly.asked().map(|question| question.id);
        // A journal that cannot be written is fatal: acting on an unrecorded decision could
        // fill a site twice after a restart.
        let plans = assembly
            .update(batch.time_s, poses)
            .map_err(|e| ActorError::caused("cannot act on the poses", e))?;
        let asked = assembly.asked().map(|question| question.id);
        let waiting = asked.is_some();
        // A REPLAN shows as plans issued or a new trajectory question: what it sends from here
        // (plans, the question, the word to the pool) is one new trace, and the planner, the
        // distributor and the boats carry it on in the messages' headers.
        let replanned = !plans.is_empty() || (waiting && asked != asked_before);
        let _trace = replanned.then(|| trace::scope("REPLAN"));
        if !plans.is_empty() {
            self.send_recycles();
        }
        for plan in &plans {
            Self::send(&mut self.plans, plan);
        }
        self.ask();
        if self.planned.is_some() && waiting {
            self.held_batch_s = Some(batch.time_s);
        } else {
            self.acted_on(batch.time_s);
        }
        Ok(())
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
        let Some(assembly) = &self.assembly else {
            return;
        };
        if self.time_s - self.diagnosed_s < DIAGNOSE_EVERY_S {
            return;
        }
        self.diagnosed_s = self.time_s;
        if let Err(e) = self.diagnosis.send(&assembly.diagnosis(self.time_s)) {
            tracing::warn!(target: "flotilla::coordinator", error = ?e, "diagnosis not sent");
        }
    }

    fn report(&mut self, always: bool) {
        let Some(assembly) = &self.assembly else {
            return;
        };
        let progress = assembly.progress();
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
        if self.assembly.is_none() {
            self.take_the_plan()?;
            self.ask_for_the_plan();
            if self.assembly.is_none() {
                return Ok(Flow::Continue);
            }
        }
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
            self.act_on(batch)?;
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
