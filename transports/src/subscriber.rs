//! Receiving fixed-size payloads straight out of shared memory.

use std::fmt::Debug;
use std::rc::Rc;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::subscriber::Subscriber as RawSubscriber;
use iceoryx2::prelude::{ipc, ZeroCopySend};
use iceoryx2::sample::Sample;

use crate::deployment::LocalNode;
use crate::publisher::{open_pubsub, open_wakeup, OpenTopicError};
use crate::stats::{MessageHeader, ReceiveStats};
use crate::topic::Topic;

/// A port failed while receiving.
#[derive(Debug, thiserror::Error)]
#[error("could not receive on topic {topic:?}: {reason}")]
pub struct ReceiveError {
    /// The topic's name.
    pub topic: String,
    /// What iceoryx2 said.
    pub reason: String,
}

/// The wake-up side of a topic: an event loop blocks on it until a publisher sends.
pub type Wakeup = Rc<Listener<ipc::Service>>;

/// Subscribes to `T` on one topic. Samples borrow shared memory; nothing is copied.
pub struct Subscriber<T: Debug + ZeroCopySend + 'static> {
    topic: String,
    port: RawSubscriber<ipc::Service, T, MessageHeader>,
    wakeup: Wakeup,
    stats: ReceiveStats,
}

impl<T: Debug + ZeroCopySend + 'static> Subscriber<T> {
    /// Opens a subscriber to `topic`.
    pub fn open(node: &LocalNode, topic: &Topic<T>) -> Result<Self, OpenTopicError> {
        let name = topic.name();
        let port = open_pubsub!(node, name, topic.limits(), T)?
            .subscriber_builder()
            .create()
            .map_err(|e| OpenTopicError::new(name, "subscriber", e))?;
        let wakeup = listener(node, topic.name(), topic.limits())?;
        Ok(Self {
            topic: name.to_owned(),
            port,
            wakeup,
            stats: ReceiveStats::open(name),
        })
    }

    /// The next sample, if one is waiting.
    pub fn try_recv(&self) -> Result<Option<Sample<ipc::Service, T, MessageHeader>>, ReceiveError> {
        let sample = self.port.receive().map_err(|e| ReceiveError {
            topic: self.topic.clone(),
            reason: format!("{e:?}"),
        })?;
        if let Some(sample) = &sample {
            self.stats
                .received(sample.user_header(), std::mem::size_of::<T>());
        }
        Ok(sample)
    }

    /// The newest waiting sample, dropping older ones (for state streams such as poses).
    pub fn latest(&self) -> Result<Option<Sample<ipc::Service, T, MessageHeader>>, ReceiveError> {
        let mut newest = None;
        while let Some(sample) = self.try_recv()? {
            newest = Some(sample);
        }
        Ok(newest)
    }

    /// What an event loop blocks on until a message arrives.
    pub fn wakeup(&self) -> &Wakeup {
        &self.wakeup
    }

    /// The topic's name.
    pub fn topic(&self) -> &str {
        &self.topic
    }
}

pub(crate) fn listener(
    node: &LocalNode,
    name: &str,
    limits: crate::TopicLimits,
) -> Result<Wakeup, OpenTopicError> {
    let listener = open_wakeup(node, name, limits)?
        .listener_builder()
        .create()
        .map_err(|e| OpenTopicError::new(name, "listener", e))?;
    Ok(Rc::new(listener))
}
