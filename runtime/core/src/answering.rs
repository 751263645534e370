//! An actor that answers requests: requests off one topic handed to a [`Worker`] thread, each
//! answer published on another as soon as it is ready, in request order.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use flotilla_transports::trace::{self, TraceContext};

use flotilla_transports::{EncodedPublisher, EncodedSubscriber, EncodedTopic};
use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::{ActorError, Setup, Worker, WorkerGone};

/// How often the event loop looks for answers the worker has finished...
const POLL: Duration = Duration::from_millis(5);
/// ...after waiting this long, on the wake that brought requests, for a quick one (most plans
/// take a millisecond): it goes out at once, not at the next poll. A wait this short keeps the
/// heartbeat.
const QUICK: Duration = Duration::from_millis(20);

/// The requests topic, the answers topic and the thread between them.
pub struct Answering<Req, Ans> {
    requests: EncodedSubscriber<Req>,
    answers: EncodedPublisher<Ans>,
    worker: Worker<Req, Ans>,
    /// The trace of each request handed over and not yet answered, in order: an answer goes out
    /// on a later turn, or off the worker's thread, and must still carry its request's trace.
    traces: VecDeque<TraceContext>,
}

impl<Req, Ans> Answering<Req, Ans>
where
    Req: DeserializeOwned + Send + std::fmt::Debug + 'static,
    Ans: Serialize + Send + 'static,
{
    /// Subscribes to `requests`, publishes on `answers` and starts thread `name` running
    /// `work` on every request; the actor's loop polls the thread every few milliseconds.
    pub fn open(
        setup: &mut Setup<'_>,
        requests: &EncodedTopic<Req>,
        answers: &EncodedTopic<Ans>,
        name: &str,
        work: impl FnMut(Req) -> Ans + Send + 'static,
    ) -> Result<Self, ActorError> {
        let worker = Worker::spawn(name, work)
            .map_err(|e| ActorError::caused(format!("cannot start thread {name}"), e))?;
        setup.every(POLL);
        Ok(Self {
            requests: setup.subscribe_encoded(requests)?,
            answers: setup.publish_encoded(answers)?,
            worker,
            traces: VecDeque::new(),
        })
    }

    /// Hands every waiting request to the thread and publishes every answer it has finished
    /// (one not sent is logged: the asker asks again when no answer comes). Call on every wake.
    pub fn serve(&mut self) -> Result<(), ActorError> {
        let before = trace::current();
        let mut until = Instant::now();
        loop {
            // Each request's own trace (or none), not one read before it.
            trace::clear();
            let Some(request) = self.requests.next()? else {
                break;
            };
            self.worker
                .submit(request)
                .map_err(|_| ActorError::caused("cannot hand the request over", WorkerGone(())))?;
            self.traces.push_back(trace::current());
            until = Instant::now() + QUICK;
        }
        while let Some(answer) = self
            .worker
            .take_within(until.saturating_duration_since(Instant::now()))
            .map_err(|e| ActorError::caused("the answering thread failed", e))?
        {
            trace::set(self.traces.pop_front().unwrap_or_default());
            if let Err(e) = self.answers.send(&answer) {
                tracing::warn!(target: "flotilla::runtime", topic = self.requests.topic(), error = %e, "answer not sent");
            }
        }
        trace::set(before);
        Ok(())
    }
}
