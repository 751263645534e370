//! A userspace UDP relay that emulates a link: per-direction delay, uniform jitter, loss, and a
//! partition switch that drops everything.
//!
//! Delay counts from the kernel's receive stamp at the relay, so the relay's own wake-up latency
//! is not added on top; sending late (timer and scheduling latency) can only lengthen a delay,
//! never shorten it, as on a real link. Jitter large enough to reorder datagrams reorders them.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::{self, JoinHandle};
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::local_clock::monotonic_ns;
use crate::socket::{wait_readable_any, TimestampedSocket};
use flotilla_netem::SplitMix64;

/// One direction of a link: each datagram is delayed by `delay_ns ± jitter_ns` (uniform) and lost
/// with probability `loss`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Direction {
    /// Mean one-way delay (ns).
    pub delay_ns: u64,
    /// Half-width of the uniform jitter around the delay (ns).
    pub jitter_ns: u64,
    /// Probability that a datagram is lost, in [0, 1].
    pub loss: f64,
}

/// `up` is client to server, `down` server to client.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinkProfile {
    /// Client to server.
    pub up: Direction,
    /// Server to client.
    pub down: Direction,
}

impl LinkProfile {
    /// The same delay, jitter and loss both ways.
    pub fn symmetric(delay_ns: u64, jitter_ns: u64, loss: f64) -> Self {
        let direction = Direction {
            delay_ns,
            jitter_ns,
            loss,
        };
        Self {
            up: direction,
            down: direction,
        }
    }

    /// A wired LAN: 50 µs each way (0.1 ms round trip), 10 µs jitter, no loss.
    pub fn lan() -> Self {
        Self::symmetric(50_000, 10_000, 0.0)
    }

    /// WiFi-like: 5 ms ± 2 ms each way, 5 % of datagrams lost in each direction.
    pub fn wifi() -> Self {
        Self::symmetric(5_000_000, 2_000_000, 0.05)
    }

    /// 2 ms out, 8 ms back: the asymmetry a two-way exchange cannot see.
    pub fn asymmetric() -> Self {
        Self {
            up: Direction {
                delay_ns: 2_000_000,
                jitter_ns: 0,
                loss: 0.0,
            },
            down: Direction {
                delay_ns: 8_000_000,
                jitter_ns: 0,
                loss: 0.0,
            },
        }
    }
}

/// What the relay forwarded and dropped, per direction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RelayStats {
    /// Datagrams forwarded client to server.
    pub forwarded_up: u64,
    /// Datagrams forwarded server to client.
    pub forwarded_down: u64,
    /// Datagrams dropped client to server.
    pub dropped_up: u64,
    /// Datagrams dropped server to client.
    pub dropped_down: u64,
}

#[derive(Default)]
struct Shared {
    stop: AtomicBool,
    partitioned: AtomicBool,
    forwarded: [AtomicU64; 2],
    dropped: [AtomicU64; 2],
}

/// Forwards client datagrams to the server and replies back to the last client heard from.
/// Stops when dropped.
pub struct Relay {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

const UP: usize = 0;
const DOWN: usize = 1;
/// The relay checks its stop flag at least this often.
const IDLE_POLL: Duration = Duration::from_millis(20);
/// Timer wake-ups come tens of microseconds late on a busy host; the relay sleeps until this
/// long before a release and spins the rest, so the emulated delay is the profile's.
const SPIN_BEFORE_RELEASE_NS: i64 = 200_000;
/// A wake-up on a datagram is slower after a long idle spell (a probe) than a short one (its
/// reply), which would make a link with delays this short asymmetric; such links spin throughout.
const ALWAYS_SPIN_BELOW_NS: u64 = 1_000_000;

impl Relay {
    /// Starts the relay's thread: datagrams on `client_side` go to `server` through `server_side`,
    /// and back, under `profile`, with jitter and loss drawn from `seed`.
    pub fn start(
        client_side: UdpSocket,
        server_side: UdpSocket,
        server: SocketAddr,
        profile: LinkProfile,
        seed: u64,
    ) -> io::Result<Self> {
        let sockets = [
            TimestampedSocket::new(client_side)?,
            TimestampedSocket::new(server_side)?,
        ];
        let shared = Arc::new(Shared::default());
        let worker = Worker {
            sockets,
            server,
            client: None,
            profile,
            rng: SplitMix64::new(seed),
            queue: BinaryHeap::new(),
            next_id: 0,
        };
        let thread_shared = Arc::clone(&shared);
        let thread = thread::Builder::new()
            .name("clock-relay".into())
            .spawn(move || worker.run(&thread_shared))?;
        Ok(Self {
            shared,
            thread: Some(thread),
        })
    }

    /// While partitioned the relay drops every datagram, in both directions.
    pub fn set_partitioned(&self, partitioned: bool) {
        self.shared
            .partitioned
            .store(partitioned, Ordering::Relaxed);
    }

    /// What the relay forwarded and dropped so far.
    pub fn stats(&self) -> RelayStats {
        let load = |counter: &AtomicU64| counter.load(Ordering::Relaxed);
        RelayStats {
            forwarded_up: load(&self.shared.forwarded[UP]),
            forwarded_down: load(&self.shared.forwarded[DOWN]),
            dropped_up: load(&self.shared.dropped[UP]),
            dropped_down: load(&self.shared.dropped[DOWN]),
        }
    }
}

impl Drop for Relay {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// (release time, arrival order, direction, datagram): the heap releases the earliest first.
type Queued = (i64, u64, usize, Vec<u8>);

struct Worker {
    /// `sockets[UP]` receives from the client, `sockets[DOWN]` from the server.
    sockets: [TimestampedSocket; 2],
    server: SocketAddr,
    client: Option<SocketAddr>,
    profile: LinkProfile,
    rng: SplitMix64,
    queue: BinaryHeap<Reverse<Queued>>,
    next_id: u64,
}

impl Worker {
    fn run(mut self, shared: &Shared) {
        // Ask for hrtimer wake-ups without the default 50 µs of slack (1 ns: 0 would mean
        // "the default").
        let _ = rustix::thread::set_current_timer_slack(std::num::NonZeroU64::new(1));
        let shortest = |d: Direction| d.delay_ns.saturating_sub(d.jitter_ns);
        let always_spin =
            shortest(self.profile.up).min(shortest(self.profile.down)) < ALWAYS_SPIN_BELOW_NS;
        let mut buf = [0u8; 2048];
        while !shared.stop.load(Ordering::Relaxed) {
            let now = monotonic_ns();
            while let Some(Reverse((release, _, _, _))) = self.queue.peek() {
                if *release > now {
                    break;
                }
                let Some(Reverse((_, _, direction, datagram))) = self.queue.pop() else {
                    break;
                };
                self.forward(direction, &datagram, shared);
            }
            let timeout = match self.queue.peek() {
                _ if always_spin => Duration::ZERO,
                Some(Reverse((release, _, _, _))) if release - now <= SPIN_BEFORE_RELEASE_NS => {
                    Duration::ZERO
                }
                Some(Reverse((release, _, _, _))) => {
                    Duration::from_nanos((release - now - SPIN_BEFORE_RELEASE_NS) as u64)
                        .min(IDLE_POLL)
                }
                None => IDLE_POLL,
            };
            let readable =
                match wait_readable_any(&[&self.sockets[UP], &self.sockets[DOWN]], timeout) {
                    Ok(readable) => readable,
                    Err(error) => {
                        tracing::warn!(%error, "link emulator stopped");
                        return;
                    }
                };
            for direction in [UP, DOWN] {
                if readable[direction] {
                    self.receive_all(direction, &mut buf, shared);
                }
            }
        }
    }

    fn receive_all(&mut self, direction: usize, buf: &mut [u8], shared: &Shared) {
        while let Ok(received) = self.sockets[direction].recv(buf) {
            if direction == UP {
                self.client = Some(received.from);
            }
            let link = if direction == UP {
                self.profile.up
            } else {
                self.profile.down
            };
            if shared.partitioned.load(Ordering::Relaxed) || self.rng.next_f64() < link.loss {
                shared.dropped[direction].fetch_add(1, Ordering::Relaxed);
                continue;
            }
            let jitter = (self.rng.next_f64() * 2.0 - 1.0) * link.jitter_ns as f64;
            let delay = (link.delay_ns as f64 + jitter).max(0.0) as i64;
            self.next_id += 1;
            self.queue.push(Reverse((
                received.monotonic_ns + delay,
                self.next_id,
                direction,
                buf[..received.len].to_vec(),
            )));
        }
    }

    fn forward(&self, direction: usize, datagram: &[u8], shared: &Shared) {
        let (socket, to) = if direction == UP {
            (&self.sockets[DOWN], Some(self.server))
        } else {
            (&self.sockets[UP], self.client)
        };
        let Some(to) = to else { return };
        match socket.send_to(datagram, to) {
            Ok(_) => shared.forwarded[direction].fetch_add(1, Ordering::Relaxed),
            Err(_) => shared.dropped[direction].fetch_add(1, Ordering::Relaxed),
        };
    }
}
