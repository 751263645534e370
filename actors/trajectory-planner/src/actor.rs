//! The trajectory planner actor: every request in, its answer out.

use flotilla_messages::planner::{
    trajectory_answers_topic, trajectory_requests_topic, TrajectoryAnswer, TrajectoryRequest,
};
use flotilla_runtime::{Actor, ActorError, Context, Flow, Setup, Wake};
use flotilla_transports::{EncodedPublisher, EncodedSubscriber};

use crate::answer::answer;

/// `flotilla actor trajectory-planner`'s options: none, the requests carry the whole problem.
#[derive(Debug, Clone, clap::Args)]
pub struct TrajectoryPlannerArgs {}

/// Answers every trajectory request on the requests topic, in order, with the request's id.
pub struct TrajectoryPlanner {
    requests: EncodedSubscriber<TrajectoryRequest>,
    answers: EncodedPublisher<TrajectoryAnswer>,
}

impl TrajectoryPlanner {
    /// The planner on its topics: requests in, answers out.
    pub fn build(setup: &mut Setup<'_>, _args: &TrajectoryPlannerArgs) -> Result<Self, ActorError> {
        Ok(Self {
            requests: setup.subscribe_encoded(&trajectory_requests_topic())?,
            answers: setup.publish_encoded(&trajectory_answers_topic())?,
        })
    }
}

impl Actor for TrajectoryPlanner {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, _wake: Wake) -> Result<Flow, ActorError> {
        while let Some(request) = self.requests.next()? {
            let started = std::time::Instant::now();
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
            if let Err(e) = self.answers.send(&answer) {
                // The coordinator asks again when no answer comes.
                tracing::warn!(target: "flotilla::trajectory_planner", id = answer.id, error = %e, "answer not sent");
            }
        }
        Ok(Flow::Continue)
    }
}
