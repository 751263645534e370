//! The assembly planner actor: every plan request in, its answer out, planned (the best seed
//! search: seconds for a large blueprint) on a thread of its own so the event loop keeps its
//! heartbeat.

use std::time::Instant;

use flotilla_messages::planner::{
    plan_answers_topic, plan_requests_topic, PlanAnswer, PlanRequest,
};
use flotilla_runtime::{Actor, ActorError, Answering, Context, Flow, Setup, Wake};

use crate::answer::answer;

/// `flotilla actor assembly-planner`'s options: none, the requests carry the blueprint.
#[derive(Debug, Clone, clap::Args)]
pub struct AssemblyPlannerArgs {}

/// Answers every plan request on the requests topic, in order, with the request's id.
pub struct AssemblyPlanner {
    answering: Answering<PlanRequest, PlanAnswer>,
}

impl AssemblyPlanner {
    /// The planner on its topics: requests in, answers out.
    pub fn build(setup: &mut Setup<'_>, _args: &AssemblyPlannerArgs) -> Result<Self, ActorError> {
        let answering = Answering::open(
            setup,
            &plan_requests_topic(),
            &plan_answers_topic(),
            "assembly-planning",
            |request: PlanRequest| {
                let started = Instant::now();
                let answer = answer(&request);
                let ms = started.elapsed().as_secs_f64() * 1e3;
                match &answer.plan {
                    Ok(plan) => {
                        tracing::info!(target: "flotilla::assembly_planner", id = answer.id,
                        seed = plan.seed, height = plan.height, ms, "answered")
                    }
                    Err(problem) => tracing::warn!(target: "flotilla::assembly_planner",
                        id = answer.id, problem, ms, "answered: no plan"),
                }
                answer
            },
        )?;
        Ok(Self { answering })
    }
}

impl Actor for AssemblyPlanner {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, _wake: Wake) -> Result<Flow, ActorError> {
        self.answering.serve()?;
        Ok(Flow::Continue)
    }
}
