//! Message types shared by several actors, and the topics they travel on.
//!
//! iceoryx2 matches a service's payload by type name and layout, so every actor that opens a
//! topic must use the one definition here. Topics that cross hosts are encoded (postcard) topics
//! with [`TopicLimits::STATE`](flotilla_transports::TopicLimits::STATE) limits, which is what the
//! gateway opens them with.

#![warn(missing_docs)]

pub mod demo;
pub mod fleet;
pub mod planner;
pub mod stiffness;
pub mod topics;
pub mod truth;
