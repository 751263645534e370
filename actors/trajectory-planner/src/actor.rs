//! The trajectory planner actor: every request in, its answer out, planned on a thread of its
//! own so a large request does not stall the event loop and its heartbeat.

use std::time::Instant;

use flotilla_messages::planner::{
    trajectory_answers_topic, trajectory_requests_topic, TrajectoryAnswer, TrajectoryRequest,
};
use flotilla_runtime::{Actor, ActorError, Answering, Context, Flow, Setup, Wake};

use crate::answer::answer;

/// `flotilla actor trajectory-planner`'s options: none, the requests carry the whole problem.
#[derive(Debug, Clone, clap::Args)]
pub struct TrajectoryPlannerArgs {}

/// Answers every trajectory request on the requests topic, in order, with the request's id.
pub struct TrajectoryPlanner {
    answering: Answering<TrajectoryRequest, TrajectoryAnswer>,
}

impl TrajectoryPlanner {
    /// The planner on its topics: requests in, answers out.
    pub fn build(setup: &mut Setup<'_>, _args: &TrajectoryPlannerArgs) -> Result<Self, ActorError> {
        let answering = Answering::open(
            setup,
            &trajectory_requests_topic(),
            &trajectory_answers_topic(),
            "trajectory-planning",
            |request: TrajectoryRequest| {
                let started = Instant::now();
                let answer = answer(&request);
                tracing::info!(
                    target: "flotilla::trajectory_planner",
                    id = answer.id,
                    starts = request.starts.len(),
                    goals = request.goals.len(),
                    obstacles = request.obstacles.len(),
                    goals_used = answer.goals_used,
                    problem = answer.problem.as_deref().unwrap_or(""),
                    ms = started.elapsed().as_secs_f64() * 1e3,
                    "answered"
                );
                answer
            },
        )?;
        Ok(Self { answering })
    }
}

impl Actor for TrajectoryPlanner {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, _wake: Wake) -> Result<Flow, ActorError> {
        self.answering.serve()?;
        Ok(Flow::Continue)
    }
}
