//! Shared messages.
