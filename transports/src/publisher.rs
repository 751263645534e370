//! Publishing fixed-size payloads by loan.

use std::fmt::Debug;

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher as RawPublisher;
use iceoryx2::prelude::{ipc, ZeroCopySend};

use crate::deployment::LocalNode;
use crate::stats::{MessageHeader, SendStats};
use crate::topic::{Topic, TopicLimits};

/// Why a topic's ports could not be opened.
#[derive(Debug, thiserror::Error)]
#[error("cannot open topic {topic:?} ({what}): {reason}")]
pub struct OpenTopicError {
    /// The topic's name.
    pub topic: String,
    /// What could not be opened (the service, the publisher, the subscriber, ...).
    pub what: &'static str,
    /// What iceoryx2 said.
    pub reason: String,
}

impl OpenTopicError {
    pub(crate) fn new(topic: &str, what: &'static str, reason: impl Debug) -> Self {
        Self {
            topic: topic.to_owned(),
            what,
            reason: format!("{reason:?}"),
        }
    }
}

/// Why a message was not sent. Where the message is still the caller's, it is handed back.
#[derive(Debug, thiserror::Error)]
pub enum SendError<T> {
    /// No shared-memory sample could be loaned (all in use); the message was not touched.
    #[error("no sample to loan on topic {topic:?}: {reason}")]
    Loan {
        /// The message, handed back.
        message: T,
        /// The topic's name.
        topic: String,
        /// What iceoryx2 said.
        reason: String,
    },
    /// The sample was written but iceoryx2 refused to deliver it.
    #[error("could not deliver on topic {topic:?}: {reason}")]
    Delivery {
        /// The topic's name.
        topic: String,
        /// What iceoryx2 said.
        reason: String,
    },
}

impl<T> SendError<T> {
    /// The message, when it never left the caller.
    pub fn into_message(self) -> Option<T> {
        match self {
            SendError::Loan { message, .. } => Some(message),
            SendError::Delivery { .. } => None,
        }
    }
}

pub(crate) type EventFactory = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;

/// Opens (or creates) a topic's publish-subscribe service with the declared limits. A macro
/// because iceoryx2's builder is implemented separately for sized payloads and slices.
macro_rules! open_pubsub {
    ($node:expr, $name:expr, $limits:expr, $payload:ty) => {{
        let name: &str = $name;
        let limits: $crate::TopicLimits = $limits;
        match name.try_into() {
            Err(e) => Err($crate::publisher::OpenTopicError::new(
                name,
                "service name",
                e,
            )),
            Ok(service_name) => $node
                .iceoryx2()
                .service_builder(&service_name)
                .publish_subscribe::<$payload>()
                .user_header::<$crate::stats::MessageHeader>()
                .max_publishers(limits.max_publishers)
                .max_subscribers(limits.max_subscribers)
                .subscriber_max_buffer_size(limits.subscriber_buffer)
                .history_size(limits.history)
                .max_nodes(limits.max_nodes)
                .enable_safe_overflow(true)
                .open_or_create()
                .map_err(|e| {
                    $crate::publisher::OpenTopicError::new(name, "publish-subscribe service", e)
                }),
        }
    }};
}
pub(crate) use open_pubsub;

/// Opens (or creates) the event service that wakes a topic's subscribers.
pub(crate) fn open_wakeup(
    node: &LocalNode,
    name: &str,
    limits: TopicLimits,
) -> Result<EventFactory, OpenTopicError> {
    let service_name = name
        .try_into()
        .map_err(|e| OpenTopicError::new(name, "service name", e))?;
    node.iceoryx2()
        .service_builder(&service_name)
        .event()
        .max_notifiers(limits.max_publishers)
        .max_listeners(limits.max_subscribers)
        .max_nodes(limits.max_nodes)
        .open_or_create()
        .map_err(|e| OpenTopicError::new(name, "wake-up event service", e))
}

/// Publishes `T` on one topic; every send wakes the topic's subscribers.
pub struct Publisher<T: Debug + ZeroCopySend + 'static> {
    topic: String,
    port: RawPublisher<ipc::Service, T, MessageHeader>,
    wakeup: Notifier<ipc::Service>,
    stats: SendStats,
}

impl<T: Debug + ZeroCopySend + 'static> Publisher<T> {
    /// Opens a publisher on `topic`.
    pub fn open(node: &LocalNode, topic: &Topic<T>) -> Result<Self, OpenTopicError> {
        let name = topic.name();
        let port = open_pubsub!(node, name, topic.limits(), T)?
            .publisher_builder()
            .create()
            .map_err(|e| OpenTopicError::new(name, "publisher", e))?;
        let wakeup = open_wakeup(node, name, topic.limits())?
            .notifier_builder()
            .create()
            .map_err(|e| OpenTopicError::new(name, "notifier", e))?;
        Ok(Self {
            topic: name.to_owned(),
            port,
            wakeup,
            stats: SendStats::open(name),
        })
    }

    /// Writes `message` straight into a loaned shared-memory sample and sends it.
    pub fn send(&self, message: T) -> Result<(), SendError<T>> {
        let mut sample = match self.port.loan_uninit() {
            Ok(sample) => sample,
            Err(e) => {
                return Err(SendError::Loan {
                    message,
                    topic: self.topic.clone(),
                    reason: format!("{e:?}"),
                })
            }
        };
        let header = self.stats.next_header();
        *sample.user_header_mut() = header;
        sample
            .write_payload(message)
            .send()
            .map_err(|e| self.delivery_error(e))?;
        self.stats.sent(&header, std::mem::size_of::<T>());
        self.wake();
        Ok(())
    }

    /// Lets the caller build the payload in place in shared memory (no copy of large payloads).
    pub fn send_with(&self, fill: impl FnOnce(&mut T)) -> Result<(), SendError<()>>
    where
        T: Default,
    {
        let mut sample = self.port.loan_uninit().map_err(|e| SendError::Loan {
            message: (),
            topic: self.topic.clone(),
            reason: format!("{e:?}"),
        })?;
        let header = self.stats.next_header();
        *sample.user_header_mut() = header;
        let mut sample = sample.write_payload(T::default());
        fill(sample.payload_mut());
        sample.send().map_err(|e| self.delivery_error(e))?;
        self.stats.sent(&header, std::mem::size_of::<T>());
        self.wake();
        Ok(())
    }

    fn wake(&self) {
        if let Err(e) = self.wakeup.notify() {
            tracing::debug!(topic = %self.topic, error = ?e, "wake-up notification failed");
        }
    }

    fn delivery_error<M>(&self, reason: impl Debug) -> SendError<M> {
        SendError::Delivery {
            topic: self.topic.clone(),
            reason: format!("{reason:?}"),
        }
    }

    /// The topic's name.
    pub fn topic(&self) -> &str {
        &self.topic
    }
}
