//! Typed topics.
