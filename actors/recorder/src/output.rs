//! Where a recorder's messages go: an MCAP recording ([`crate::sink::RecordingSink`]) or a live
//! Foxglove server ([`crate::live::LiveServer`]). The recorder's loop is the same for both.

use crate::sink::{ChannelSpec, SinkError};

/// A destination for the channels and messages a recorder reads off a host.
pub trait Output {
    /// Declares a channel; the index it returns names the channel in [`Output::write`].
    fn add_channel(&mut self, spec: ChannelSpec) -> usize;

    /// One message, JSON-encoded, on a declared channel; times in ns on the recording's base.
    fn write(
        &mut self,
        channel: usize,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> Result<(), SinkError>;

    /// Called every pass of the loop, so the output can flush or split on its own schedule.
    fn tick(&mut self) -> Result<(), SinkError>;

    /// Messages written so far.
    fn messages(&self) -> u64;
}
