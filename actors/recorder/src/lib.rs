//! Recording and replay of a host's topics.
//!
//! A recorder subscribes to the encoded (postcard) topics of one host's iceoryx2 deployment whose
//! names match its globs, decodes each message with the topic's type from [`registry`], and writes
//! it JSON-encoded into a zstd-chunked MCAP file ([`sink`]): one channel per topic with a JSON
//! schema derived from the type's serde shape ([`schema`]), plus channels in Foxglove's
//! well-known schemas derived from the poses, plans and logs ([`foxglove`]). Chunks are closed
//! and flushed every second or megabyte, so a recorder killed at any instant leaves a file
//! readable up to its last chunk. [`live`] serves the same channels to Foxglove over its
//! WebSocket protocol, and [`replay`] reads a recording back onto a host's topics.

#![warn(missing_docs)]

pub mod blackbox;
pub mod cli;
pub mod diff;
pub mod foxglove;
pub mod glob;
pub mod live;
pub mod output;
pub mod recorder;
pub mod registry;
mod remote;
pub mod replay;
pub mod schema;
pub mod sink;
pub mod time;
mod writer;

pub use blackbox::{BlackBox, BlackBoxPolicy};
pub use diff::{DiffConfig, DiffReport, Divergence};
pub use glob::TopicGlob;
pub use live::{serve, LiveConfig, LiveError, LiveServer};
pub use output::Output;
pub use recorder::{
    pump, record, PumpStats, RecordError, RecordStats, RecorderConfig, Remote, Source,
};
pub use replay::{replay, ReplayConfig, ReplayError, ReplayStats};
pub use sink::{SinkError, SplitPolicy};
