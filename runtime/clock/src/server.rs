//! The clock server: answers every probe with its receive and transmit times in fleet time,
//! which is this host's `CLOCK_MONOTONIC`.
//!
//! It owns a dedicated UDP socket rather than a zenoh topic: zenoh batches and queues messages,
//! which adds variable delay between the timestamp and the wire that no estimator can remove.
//! The receive time is the kernel's stamp (see `socket.rs`); the transmit time is read just
//! before `sendto`, the latest point a timestamp can still go inside the datagram.

use std::io;
use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::local_clock::monotonic_ns;
use crate::socket::TimestampedSocket;
use crate::wire::{Message, Reply, MAX_DATAGRAM};

/// How often the server looks at its stop flag while idle.
const STOP_POLL: Duration = Duration::from_millis(50);

/// What the server did, counted over its run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ServerStats {
    /// Probes answered.
    pub probes_answered: u64,
    /// Datagrams that were not a valid probe (counted and dropped).
    pub malformed: u64,
    /// Replies the socket would not send.
    pub send_errors: u64,
}

/// Why the clock server stopped.
#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    /// The socket could not be configured.
    #[error("configuring the clock server socket: {0}")]
    Socket(io::Error),
    /// Receiving on the socket failed.
    #[error("receiving on the clock server socket: {0}")]
    Receive(io::Error),
}

/// Answers probes on `socket` until `stop` is set.
pub fn run_server(socket: UdpSocket, stop: &AtomicBool) -> Result<ServerStats, ServerError> {
    let socket = TimestampedSocket::new(socket).map_err(ServerError::Socket)?;
    let epoch = boot_epoch();
    tracing::info!(addr = ?socket.local_addr().ok(), epoch, "fleet clock server listening");
    let mut stats = ServerStats::default();
    let mut buf = [0u8; 2048];
    let mut out = [0u8; MAX_DATAGRAM];
    while !stop.load(Ordering::Relaxed) {
        if !socket
            .wait_readable(STOP_POLL)
            .map_err(ServerError::Receive)?
        {
            continue;
        }
        loop {
            let received = match socket.recv(&mut buf) {
                Ok(received) => received,
                Err(error) if error.kind() == io::ErrorKind::WouldBlock => break,
                // An ICMP error from an earlier reply, or a signal: not fatal for a server.
                Err(error)
                    if matches!(
                        error.kind(),
                        io::ErrorKind::ConnectionRefused | io::ErrorKind::Interrupted
                    ) =>
                {
                    continue
                }
                Err(error) => return Err(ServerError::Receive(error)),
            };
            let Ok(Message::Probe(probe)) = Message::decode(&buf[..received.len]) else {
                stats.malformed += 1;
                continue;
            };
            let reply = Reply {
                seq: probe.seq,
                receive_ns: received.monotonic_ns,
                transmit_ns: monotonic_ns(),
                epoch,
            };
            let sent = Message::Reply(reply)
                .encode(&mut out)
                .map_err(|error| io::Error::other(error.to_string()))
                .and_then(|datagram| socket.send_to(datagram, received.from));
            match sent {
                Ok(_) => stats.probes_answered += 1,
                Err(error) => {
                    stats.send_errors += 1;
                    tracing::debug!(%error, to = %received.from, "clock reply not sent");
                }
            }
        }
    }
    tracing::info!(?stats, "fleet clock server stopped");
    Ok(stats)
}

/// Fleet time is this boot's monotonic clock, so the boot identifies its time line.
fn boot_epoch() -> u64 {
    let boot_id = std::fs::read("/proc/sys/kernel/random/boot_id").unwrap_or_default();
    // FNV-1a: a stable hash with no dependency.
    boot_id.iter().fold(0xcbf2_9ce4_8422_2325u64, |hash, byte| {
        (hash ^ u64::from(*byte)).wrapping_mul(0x0100_0000_01b3)
    })
}
