//! Typed topics for Flotilla actors.
//!
//! On one host a topic is an iceoryx2 publish-subscribe service plus an event service of the same
//! name, so a subscriber can block in a WaitSet until a publisher wakes it. Fixed-size
//! `#[repr(C)]` payloads travel by loan (zero copy); variable-size ones as postcard bytes in a
//! `[u8]` slice. Across hosts, [`remote`] carries postcard bytes over zenoh. This crate knows no
//! boat, camera or planner.

#![warn(missing_docs)]

pub mod access;
pub mod declaration;
pub mod deployment;
pub mod discovery;
pub mod encoded;
pub mod link_class;
pub mod publisher;
pub mod remote;
pub mod stats;
pub mod subscriber;
pub mod topic;
pub mod trace;

pub use declaration::{declaration_of, TopicDeclaration};
pub use deployment::{Deployment, LocalNode};
pub use encoded::{
    BytesPublisher, BytesSubscriber, EncodedPublisher, EncodedReceiveError, EncodedSubscriber,
};
pub use link_class::LinkClass;
pub use publisher::{OpenTopicError, Publisher, SendError};
pub use subscriber::{ReceiveError, Subscriber, Wakeup};
pub use topic::{EncodedTopic, Topic, TopicLimits};

pub use iceoryx2;
/// Re-exported so payload crates derive `ZeroCopySend` against the same iceoryx2 as the topics.
pub use iceoryx2::prelude::ZeroCopySend;
