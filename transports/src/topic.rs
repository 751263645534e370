//! Topic declarations: a name, a payload type and the service limits every port agrees on.

use std::marker::PhantomData;

/// Limits of a topic's iceoryx2 service. Every publisher and subscriber of a topic opens it with the
/// same declaration, so the service is created with these and not iceoryx2's defaults (which allow
/// only two publishers).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicLimits {
    /// Publishers the topic admits at once.
    pub max_publishers: usize,
    /// Subscribers the topic admits at once.
    pub max_subscribers: usize,
    /// Samples a subscriber can hold before the oldest is overwritten.
    pub subscriber_buffer: usize,
    /// Samples a late-joining subscriber receives on connect.
    pub history: usize,
    /// Nodes that may hold ports of the topic at once.
    pub max_nodes: usize,
}

impl TopicLimits {
    /// One stream of state (poses, ticks): a few writers, many readers, a short buffer.
    pub const STATE: TopicLimits = TopicLimits {
        max_publishers: 4,
        max_subscribers: 32,
        subscriber_buffer: 16,
        history: 1,
        max_nodes: 64,
    };

    /// Commands for a whole fleet through one stream (a plan per boat in each round): every one
    /// counts, so a subscriber buffers a round of a few hundred boats.
    pub const COMMANDS: TopicLimits = TopicLimits {
        max_publishers: 4,
        max_subscribers: 4,
        subscriber_buffer: 256,
        history: 0,
        max_nodes: 64,
    };

    /// Many writers into one stream (telemetry, logs): every actor of a host publishes.
    pub const FAN_IN: TopicLimits = TopicLimits {
        max_publishers: 128,
        max_subscribers: 8,
        subscriber_buffer: 256,
        history: 0,
        max_nodes: 160,
    };
}

impl TopicLimits {
    /// Whether the two are the same limits (`==`, usable in constants).
    pub const fn same_as(&self, other: &TopicLimits) -> bool {
        self.max_publishers == other.max_publishers
            && self.max_subscribers == other.max_subscribers
            && self.subscriber_buffer == other.subscriber_buffer
            && self.history == other.history
            && self.max_nodes == other.max_nodes
    }

    /// The named limit sets, as manifests name them.
    pub const NAMED: [(&'static str, TopicLimits); 3] = [
        ("state", TopicLimits::STATE),
        ("commands", TopicLimits::COMMANDS),
        ("fan_in", TopicLimits::FAN_IN),
    ];

    /// The limits a manifest names `name`.
    pub fn named(name: &str) -> Option<TopicLimits> {
        Self::NAMED
            .iter()
            .find(|(n, _)| *n == name)
            .map(|&(_, l)| l)
    }

    /// The name of these limits, if they are one of the named sets.
    pub fn name(&self) -> Option<&'static str> {
        Self::NAMED.iter().find(|(_, l)| l == self).map(|&(n, _)| n)
    }
}

impl Default for TopicLimits {
    fn default() -> Self {
        Self::STATE
    }
}

/// A topic of fixed-size `#[repr(C)]` payloads, sent by loan.
#[derive(Debug)]
pub struct Topic<T> {
    name: String,
    limits: TopicLimits,
    _payload: PhantomData<fn() -> T>,
}

impl<T> Topic<T> {
    /// A topic named `name` with `limits`.
    pub fn new(name: impl Into<String>, limits: TopicLimits) -> Self {
        Self {
            name: name.into(),
            limits,
            _payload: PhantomData,
        }
    }

    /// The topic's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The limits its service is opened with.
    pub fn limits(&self) -> TopicLimits {
        self.limits
    }
}

impl<T> Clone for Topic<T> {
    fn clone(&self) -> Self {
        Self::new(self.name.clone(), self.limits)
    }
}

/// A topic of variable-size messages, postcard-encoded into a `[u8]` slice.
#[derive(Debug)]
pub struct EncodedTopic<M> {
    name: String,
    limits: TopicLimits,
    /// Largest encoded message the publisher sizes its first segment for; larger ones reallocate.
    initial_max_len: usize,
    _message: PhantomData<fn() -> M>,
}

impl<M> EncodedTopic<M> {
    /// A topic named `name` with `limits`, whose publishers size their first segment for
    /// `initial_max_len` bytes.
    pub fn new(name: impl Into<String>, limits: TopicLimits, initial_max_len: usize) -> Self {
        Self {
            name: name.into(),
            limits,
            initial_max_len,
            _message: PhantomData,
        }
    }

    /// The topic's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The limits its service is opened with.
    pub fn limits(&self) -> TopicLimits {
        self.limits
    }

    /// Largest encoded message (bytes) the publisher sizes its first segment for; larger ones
    /// reallocate.
    pub fn initial_max_len(&self) -> usize {
        self.initial_max_len
    }
}

impl<M> Clone for EncodedTopic<M> {
    fn clone(&self) -> Self {
        Self::new(self.name.clone(), self.limits, self.initial_max_len)
    }
}
