//! What an actor is: a value that builds its ports once, then handles wake-ups.

use std::fmt::Debug;
use std::time::Duration;

use flotilla_transports::{
    EncodedPublisher, EncodedReceiveError, EncodedSubscriber, EncodedTopic, LocalNode,
    OpenTopicError, Publisher, ReceiveError, Subscriber, Topic, Wakeup, ZeroCopySend,
};
use serde::de::DeserializeOwned;
use serde::Serialize;

use flotilla_clock::{FleetClock, FleetTime, NotSynced};

use crate::environment::ActorEnvironment;

/// An actor's own failure; the process exits non-zero with it and the supervisor decides.
#[derive(Debug, thiserror::Error)]
pub enum ActorError {
    /// A topic could not be opened.
    #[error(transparent)]
    Topic(#[from] OpenTopicError),
    /// A subscribed topic could not be read.
    #[error(transparent)]
    Receive(#[from] ReceiveError),
    /// A subscribed encoded topic could not be read.
    #[error(transparent)]
    ReceiveEncoded(#[from] EncodedReceiveError),
    /// The actor itself failed, for the reason given.
    #[error("{0}")]
    Failed(String),
    /// An operation of the actor failed; `source` says why.
    #[error("{context}")]
    Caused {
        /// What the actor was doing.
        context: String,
        /// The error it met.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync + 'static>,
    },
}

impl ActorError {
    /// An [`ActorError::Failed`] with `reason` as its message.
    pub fn failed(reason: impl std::fmt::Display) -> Self {
        ActorError::Failed(reason.to_string())
    }

    /// An [`ActorError::Caused`]: `context` says what failed, `source` keeps the error's chain.
    pub fn caused(
        context: impl std::fmt::Display,
        source: impl Into<Box<dyn std::error::Error + Send + Sync + 'static>>,
    ) -> Self {
        ActorError::Caused {
            context: context.to_string(),
            source: source.into(),
        }
    }
}

/// `error` and every source under it, as one line: `what failed: why: why that`.
pub fn error_chain(error: &(dyn std::error::Error + 'static)) -> String {
    let mut line = error.to_string();
    let mut source = error.source();
    while let Some(cause) = source {
        line.push_str(": ");
        line.push_str(&cause.to_string());
        source = cause.source();
    }
    line
}

/// Identifies a periodic timer made with [`Setup::every`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TimerId(pub(crate) usize);

/// Why the event loop woke the actor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// One or more subscribed topics have new messages; drain them.
    Messages,
    /// A periodic timer made with [`Setup::every`] is due.
    Timer(TimerId),
}

/// Whether the actor keeps running after a wake-up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Keeps the event loop running.
    Continue,
    /// Ends the process with exit code 0 (a clean stop: not restarted when transient).
    Stop,
}

/// An actor's behaviour: what it does each time its event loop wakes it.
pub trait Actor {
    /// Handles one wake-up: drains the topics or does the timer's work, and says whether to go on.
    fn on_wake(&mut self, ctx: &mut Context<'_>, wake: Wake) -> Result<Flow, ActorError>;

    /// Called once when the loop ends on SIGTERM or after [`Flow::Stop`].
    fn on_stop(&mut self, _ctx: &mut Context<'_>) {}
}

/// What an actor may do while handling a wake-up.
pub struct Context<'a> {
    pub(crate) env: &'a ActorEnvironment,
    pub(crate) node: &'a LocalNode,
    pub(crate) clock: Option<&'a FleetClock>,
}

impl Context<'_> {
    /// Fleet time with its bound, read from the host's clock model in shared memory; an error
    /// says why there is none yet (no clock client, or not synced) rather than guessing.
    pub fn fleet_time(&self) -> Result<FleetTime, NotSynced> {
        match self.clock {
            Some(clock) => clock.now(),
            None => Err(NotSynced::NoModel(std::path::PathBuf::new())),
        }
    }

    /// The actor's identity and wiring, as its supervisor set them.
    pub fn env(&self) -> &ActorEnvironment {
        self.env
    }

    /// The actor's iceoryx2 node, for opening ports while it runs.
    pub fn node(&self) -> &LocalNode {
        self.node
    }
}

/// Builds an actor's ports and timers before its loop starts.
pub struct Setup<'a> {
    pub(crate) env: &'a ActorEnvironment,
    pub(crate) node: &'a LocalNode,
    pub(crate) wakeups: Vec<Wakeup>,
    pub(crate) timers: Vec<Duration>,
}

impl<'a> Setup<'a> {
    /// The actor's identity and wiring, as its supervisor set them.
    pub fn env(&self) -> &ActorEnvironment {
        self.env
    }

    /// The actor's iceoryx2 node, for ports the other methods do not make.
    pub fn node(&self) -> &LocalNode {
        self.node
    }

    /// A publisher on the local zero-copy `topic`.
    pub fn publish<T: Debug + ZeroCopySend + 'static>(
        &self,
        topic: &Topic<T>,
    ) -> Result<Publisher<T>, ActorError> {
        Ok(Publisher::open(self.node, topic)?)
    }

    /// A publisher of postcard-encoded messages on `topic`.
    pub fn publish_encoded<M: Serialize>(
        &self,
        topic: &EncodedTopic<M>,
    ) -> Result<EncodedPublisher<M>, ActorError> {
        Ok(EncodedPublisher::open(self.node, topic)?)
    }

    /// A subscriber whose messages wake this actor.
    pub fn subscribe<T: Debug + ZeroCopySend + 'static>(
        &mut self,
        topic: &Topic<T>,
    ) -> Result<Subscriber<T>, ActorError> {
        let subscriber = Subscriber::open(self.node, topic)?;
        self.wake_on(subscriber.wakeup());
        Ok(subscriber)
    }

    /// A subscriber to the encoded `topic` whose messages wake this actor.
    pub fn subscribe_encoded<M: DeserializeOwned>(
        &mut self,
        topic: &EncodedTopic<M>,
    ) -> Result<EncodedSubscriber<M>, ActorError> {
        let subscriber = EncodedSubscriber::open(self.node, topic)?;
        self.wake_on(subscriber.wakeup());
        Ok(subscriber)
    }

    /// Wakes the actor when `wakeup` fires (for ports opened directly through [`Self::node`]).
    pub fn wake_on(&mut self, wakeup: &Wakeup) {
        self.wakeups.push(wakeup.clone());
    }

    /// A timer that wakes the actor every `period`.
    pub fn every(&mut self, period: Duration) -> TimerId {
        self.timers.push(period);
        TimerId(self.timers.len() - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RunError;

    #[test]
    fn a_caused_error_keeps_its_source_and_the_chain_reads_as_one_line() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "journal.redb is gone");
        let failed = RunError::Build(ActorError::caused("cannot open the journal", io));
        let source = std::error::Error::source(&failed).expect("the actor's error");
        assert!(
            source.source().is_some(),
            "the io error is kept, not flattened"
        );
        assert_eq!(
            error_chain(&failed),
            "actor failed to start: cannot open the journal: journal.redb is gone"
        );
    }
}
