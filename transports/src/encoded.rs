//! Variable-size messages: postcard bytes in a shared-memory `[u8]` slice.

use std::marker::PhantomData;
use std::mem::MaybeUninit;

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher as RawPublisher;
use iceoryx2::port::subscriber::Subscriber as RawSubscriber;
use iceoryx2::prelude::{ipc, AllocationStrategy};
use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::deployment::LocalNode;
use crate::publisher::{open_pubsub, open_wakeup, OpenTopicError, SendError};
use crate::stats::{MessageHeader, ReceiveStats, SendStats};
use crate::subscriber::{listener, ReceiveError, Wakeup};
use crate::topic::EncodedTopic;

/// A received sample with the Flotilla header.
type RawSample<P> = iceoryx2::sample::Sample<ipc::Service, P, MessageHeader>;
/// A loaned byte message, before and after its bytes are written.
type RawSampleMutUninit =
    iceoryx2::sample_mut_uninit::SampleMutUninit<ipc::Service, [MaybeUninit<u8>], MessageHeader>;
type RawSampleMut = iceoryx2::sample_mut::SampleMut<ipc::Service, [u8], MessageHeader>;

/// Publishes postcard-encoded `M`.
pub struct EncodedPublisher<M> {
    bytes: BytesPublisher,
    buffer: Vec<u8>,
    _message: PhantomData<fn(M)>,
}

impl<M: Serialize> EncodedPublisher<M> {
    /// Opens a publisher on `topic`, its first segment sized for the topic's initial message
    /// length.
    pub fn open(node: &LocalNode, topic: &EncodedTopic<M>) -> Result<Self, OpenTopicError> {
        let bytes =
            BytesPublisher::open(node, topic.name(), topic.limits(), topic.initial_max_len())?;
        Ok(Self {
            bytes,
            buffer: Vec::with_capacity(topic.initial_max_len()),
            _message: PhantomData,
        })
    }

    /// Encodes `message` and sends it, waking the topic's subscribers.
    pub fn send(&mut self, message: &M) -> Result<(), SendError<()>> {
        self.buffer.clear();
        let encoded =
            postcard::to_extend(message, std::mem::take(&mut self.buffer)).map_err(|e| {
                SendError::Delivery {
                    topic: self.bytes.topic.clone(),
                    reason: format!("cannot encode: {e}"),
                }
            })?;
        let sent = self.bytes.send(&encoded);
        self.buffer = encoded;
        sent
    }
}

/// Publishes raw bytes (already encoded), for the gateway that forwards what it does not decode.
pub struct BytesPublisher {
    topic: String,
    port: RawPublisher<ipc::Service, [u8], MessageHeader>,
    wakeup: Notifier<ipc::Service>,
    stats: SendStats,
}

impl BytesPublisher {
    /// Opens a publisher of byte messages on topic `name`, its first segment sized for
    /// `initial_max_len` bytes (larger messages reallocate).
    pub fn open(
        node: &LocalNode,
        name: &str,
        limits: crate::TopicLimits,
        initial_max_len: usize,
    ) -> Result<Self, OpenTopicError> {
        let port = open_pubsub!(node, name, limits, [u8])?
            .publisher_builder()
            .initial_max_slice_len(initial_max_len.max(1))
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| OpenTopicError::new(name, "publisher", e))?;
        let wakeup = open_wakeup(node, name, limits)?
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

    /// Sends `bytes` as one message, waking the topic's subscribers.
    pub fn send(&self, bytes: &[u8]) -> Result<(), SendError<()>> {
        let sample = self.loan(bytes.len())?.write_from_slice(bytes);
        self.deliver(sample)
    }

    /// Sends a message of `len` bytes that `fill` writes in place: it is loaned zeroed in shared
    /// memory and never copied, so a producer (a camera's image) writes it once, where the
    /// subscribers read it.
    pub fn send_with(&self, len: usize, fill: impl FnOnce(&mut [u8])) -> Result<(), SendError<()>> {
        let mut sample = self.loan(len)?.write_from_fn(|_| 0);
        fill(sample.payload_mut());
        self.deliver(sample)
    }

    fn loan(&self, len: usize) -> Result<RawSampleMutUninit, SendError<()>> {
        self.port
            .loan_slice_uninit(len)
            .map_err(|e| SendError::Loan {
                message: (),
                topic: self.topic.clone(),
                reason: format!("{e:?}"),
            })
    }

    /// Stamps the written message (so its latency counts from here, not from before the
    /// producer's write) and sends it.
    fn deliver(&self, mut sample: RawSampleMut) -> Result<(), SendError<()>> {
        let header = self.stats.next_header();
        *sample.user_header_mut() = header;
        let len = sample.payload().len();
        sample.send().map_err(|e| SendError::Delivery {
            topic: self.topic.clone(),
            reason: format!("{e:?}"),
        })?;
        self.stats.sent(&header, len);
        if let Err(e) = self.wakeup.notify() {
            tracing::debug!(topic = %self.topic, error = ?e, "wake-up notification failed");
        }
        Ok(())
    }

    /// The topic's name.
    pub fn topic(&self) -> &str {
        &self.topic
    }
}

/// Why an encoded message could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum EncodedReceiveError {
    /// The port itself failed.
    #[error(transparent)]
    Receive(#[from] ReceiveError),
    /// A message did not decode as the topic's type.
    #[error("malformed message on topic {topic:?}: {reason}")]
    Malformed {
        /// The topic's name.
        topic: String,
        /// Why it did not decode.
        reason: String,
    },
}

/// Subscribes to postcard-encoded `M`.
pub struct EncodedSubscriber<M> {
    bytes: BytesSubscriber,
    _message: PhantomData<fn() -> M>,
}

impl<M: DeserializeOwned> EncodedSubscriber<M> {
    /// Opens a subscriber to `topic`.
    pub fn open(node: &LocalNode, topic: &EncodedTopic<M>) -> Result<Self, OpenTopicError> {
        Ok(Self {
            bytes: BytesSubscriber::open(node, topic.name(), topic.limits())?,
            _message: PhantomData,
        })
    }

    /// The next message, if one is waiting. A malformed one is reported, and the next call moves on.
    pub fn try_recv(&self) -> Result<Option<M>, EncodedReceiveError> {
        let topic = &self.bytes.topic;
        match self.bytes.receive()? {
            None => Ok(None),
            Some(sample) => postcard::from_bytes(sample.payload())
                .map(Some)
                .map_err(|e| EncodedReceiveError::Malformed {
                    topic: topic.clone(),
                    reason: e.to_string(),
                }),
        }
    }

    /// The next well-formed message, if one is waiting. A malformed one is logged and skipped, so
    /// a bad publisher cannot stall its readers; only a failure of the port itself is an error.
    pub fn next(&self) -> Result<Option<M>, ReceiveError> {
        loop {
            match self.try_recv() {
                Ok(message) => return Ok(message),
                Err(EncodedReceiveError::Receive(e)) => return Err(e),
                Err(e @ EncodedReceiveError::Malformed { .. }) => {
                    tracing::warn!(target: "flotilla::transports", error = %e, "malformed message dropped");
                }
            }
        }
    }

    /// What an event loop blocks on until a message arrives.
    pub fn wakeup(&self) -> &Wakeup {
        &self.bytes.wakeup
    }

    /// The topic's name.
    pub fn topic(&self) -> &str {
        &self.bytes.topic
    }
}

/// Subscribes to raw bytes, for the gateway.
pub struct BytesSubscriber {
    topic: String,
    port: RawSubscriber<ipc::Service, [u8], MessageHeader>,
    wakeup: Wakeup,
    stats: ReceiveStats,
}

impl BytesSubscriber {
    /// Opens a subscriber to the byte messages of topic `name`.
    pub fn open(
        node: &LocalNode,
        name: &str,
        limits: crate::TopicLimits,
    ) -> Result<Self, OpenTopicError> {
        let port = open_pubsub!(node, name, limits, [u8])?
            .subscriber_builder()
            .create()
            .map_err(|e| OpenTopicError::new(name, "subscriber", e))?;
        Ok(Self {
            topic: name.to_owned(),
            port,
            wakeup: listener(node, name, limits)?,
            stats: ReceiveStats::open(name),
        })
    }

    /// The next sample, counted in the port's statistics.
    fn receive(&self) -> Result<Option<RawSample<[u8]>>, ReceiveError> {
        let sample = self.port.receive().map_err(|e| ReceiveError {
            topic: self.topic.clone(),
            reason: format!("{e:?}"),
        })?;
        if let Some(sample) = &sample {
            self.stats
                .received(sample.user_header(), sample.payload().len());
        }
        Ok(sample)
    }

    /// Hands the next waiting message's bytes to `take`, straight from shared memory.
    pub fn try_recv_with<R>(
        &self,
        take: impl FnOnce(&[u8]) -> R,
    ) -> Result<Option<R>, ReceiveError> {
        let sample = self.receive()?;
        Ok(sample.map(|sample| take(sample.payload())))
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
