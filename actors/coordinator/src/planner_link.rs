//! The coordinator's side of one planner's topics: a request sent, and sent again while its
//! answer is overdue (the planner killed, restarting or slow), each wait twice the last.

use std::time::{Duration, Instant};

use flotilla_runtime::{ActorError, Setup};
use flotilla_transports::trace::{self, TraceContext};
use flotilla_transports::{EncodedPublisher, EncodedSubscriber, EncodedTopic};
use serde::de::DeserializeOwned;
use serde::Serialize;

/// A request unanswered this long (wall time) is sent again...
const ASK_AGAIN_AFTER: Duration = Duration::from_millis(500);
/// ...then after twice as long each time, up to this.
const ASK_AGAIN_MAX: Duration = Duration::from_secs(8);

/// Requests out to one planner, its answers in.
pub(crate) struct PlannerLink<Req, Ans> {
    /// The planner, for the logs.
    planner: &'static str,
    requests: EncodedPublisher<Req>,
    /// The planner's answers.
    pub(crate) answers: EncodedSubscriber<Ans>,
    /// The request last sent, when, how long to wait before sending it again, and the trace it
    /// was first sent in (a request sent again belongs to the same trace).
    sent: Option<(u64, Instant, Duration, TraceContext)>,
}

impl<Req: Serialize, Ans: DeserializeOwned> PlannerLink<Req, Ans> {
    /// Publishes on `requests` and subscribes to `answers` of `planner`.
    pub(crate) fn open(
        setup: &mut Setup<'_>,
        planner: &'static str,
        requests: &EncodedTopic<Req>,
        answers: &EncodedTopic<Ans>,
    ) -> Result<Self, ActorError> {
        Ok(Self {
            planner,
            requests: setup.publish_encoded(requests)?,
            answers: setup.subscribe_encoded(answers)?,
            sent: None,
        })
    }

    /// Sends request `id` if it was not sent yet, or again once its answer is overdue.
    pub(crate) fn ask(&mut self, id: u64, request: &Req) {
        let current = trace::current();
        let (wait, traced) = match self.sent {
            Some((sent, at, wait, traced)) if sent == id => {
                if at.elapsed() < wait {
                    return;
                }
                tracing::warn!(target: "flotilla::coordinator", planner = self.planner, id,
                    waited_s = wait.as_secs_f64(), "no answer: asking again");
                ((wait * 2).min(ASK_AGAIN_MAX), traced)
            }
            _ => (ASK_AGAIN_AFTER, current),
        };
        trace::set(traced);
        if let Err(e) = self.requests.send(request) {
            tracing::warn!(target: "flotilla::coordinator", planner = self.planner, id, error = %e, "request not sent");
        }
        trace::set(current);
        self.sent = Some((id, Instant::now(), wait, traced));
    }
}
