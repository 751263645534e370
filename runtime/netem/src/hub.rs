//! The hub: one thread that reads IP packets from every host's TUN device and writes each into
//! the TUN of the host it is addressed to, through the sender's `up` channel and the receiver's
//! `down` channel. Every host is one leg of a star, as boats are around a WiFi access point.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};
use std::io;
use std::net::Ipv4Addr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

use rustix::event::{poll, PollFd, PollFlags, Timespec};
use serde::Serialize;

use crate::channel::{Channel, Fate};
use crate::impairment::LinkProfile;
use crate::tun::Tun;

/// A direction of a host's leg.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Way {
    /// Packets the host sends.
    Up,
    /// Packets the host receives.
    Down,
}

impl Way {
    fn index(self) -> usize {
        match self {
            Way::Up => 0,
            Way::Down => 1,
        }
    }
}

/// One host on the hub: its TUN device, its address and its link.
pub struct Leg {
    /// The host's TUN device (opened in its namespace).
    pub tun: Tun,
    /// The host's address on that device.
    pub addr: Ipv4Addr,
    /// What its link does to packets.
    pub profile: LinkProfile,
}

/// Counters of one direction of a leg.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct WayStats {
    /// Packets that crossed.
    pub packets: u64,
    /// Bytes (IP packets, headers included) that crossed.
    pub bytes: u64,
    /// Packets the loss model took.
    pub lost: u64,
    /// Packets dropped because the direction was cut (a partition).
    pub cut: u64,
    /// Packets dropped because the rate limiter's queue was full.
    pub overflow: u64,
}

/// Counters of one leg.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct LegStats {
    /// What the host sent.
    pub up: WayStats,
    /// What the host received.
    pub down: WayStats,
}

#[derive(Default)]
struct Counters {
    packets: AtomicU64,
    bytes: AtomicU64,
    lost: AtomicU64,
    cut: AtomicU64,
    overflow: AtomicU64,
}

impl Counters {
    fn load(&self) -> WayStats {
        let l = |c: &AtomicU64| c.load(Ordering::Relaxed);
        WayStats {
            packets: l(&self.packets),
            bytes: l(&self.bytes),
            lost: l(&self.lost),
            cut: l(&self.cut),
            overflow: l(&self.overflow),
        }
    }

    fn add(counter: &AtomicU64, n: u64) {
        counter.fetch_add(n, Ordering::Relaxed);
    }
}

#[derive(Default)]
struct LegShared {
    cut: [AtomicBool; 2],
    counters: [Counters; 2],
}

struct Shared {
    stop: AtomicBool,
    legs: Vec<LegShared>,
}

/// The running hub; stops its thread when dropped.
pub struct Hub {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

/// The hub checks its stop flag at least this often.
const IDLE_POLL: Duration = Duration::from_millis(20);
/// Packets read from one device before the others get their turn.
const BATCH: usize = 256;
/// Larger than any MTU a TUN device is given here.
const BUFFER: usize = 65_536;

impl Hub {
    /// Starts forwarding between `legs`, each channel's randomness drawn from `seed`.
    pub fn start(legs: Vec<Leg>, seed: u64) -> io::Result<Self> {
        let shared = Arc::new(Shared {
            stop: AtomicBool::new(false),
            legs: legs.iter().map(|_| LegShared::default()).collect(),
        });
        let mut channels = Vec::with_capacity(legs.len());
        let mut by_addr = HashMap::new();
        let mut tuns = Vec::with_capacity(legs.len());
        for (i, leg) in legs.into_iter().enumerate() {
            let stream = seed ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
            channels.push([
                Channel::new(leg.profile.up, stream),
                Channel::new(leg.profile.down, stream.rotate_left(32) ^ 1),
            ]);
            by_addr.insert(leg.addr, i);
            tuns.push(leg.tun);
        }
        let worker = Worker {
            tuns,
            by_addr,
            channels,
            queue: BinaryHeap::new(),
            next_id: 0,
            epoch: Instant::now(),
        };
        let thread_shared = Arc::clone(&shared);
        let thread = thread::Builder::new()
            .name("netem-hub".into())
            .spawn(move || worker.run(&thread_shared))?;
        Ok(Self {
            shared,
            thread: Some(thread),
        })
    }

    /// Cuts (or restores) one direction of host `leg`'s link: while cut it drops every packet.
    /// An unknown leg is ignored.
    pub fn set_cut(&self, leg: usize, way: Way, cut: bool) {
        if let Some(leg) = self.shared.legs.get(leg) {
            leg.cut[way.index()].store(cut, Ordering::Relaxed);
        }
    }

    /// Every leg's counters so far, in the order the legs were given.
    pub fn stats(&self) -> Vec<LegStats> {
        self.shared
            .legs
            .iter()
            .map(|leg| LegStats {
                up: leg.counters[0].load(),
                down: leg.counters[1].load(),
            })
            .collect()
    }
}

impl Drop for Hub {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// (release time, arrival order, destination leg, packet): earliest first.
type Queued = (i64, u64, usize, Vec<u8>);

struct Worker {
    tuns: Vec<Tun>,
    by_addr: HashMap<Ipv4Addr, usize>,
    /// Per leg: `[up, down]`.
    channels: Vec<[Channel; 2]>,
    queue: BinaryHeap<Reverse<Queued>>,
    next_id: u64,
    epoch: Instant,
}

impl Worker {
    fn now(&self) -> i64 {
        i64::try_from(self.epoch.elapsed().as_nanos()).unwrap_or(i64::MAX)
    }

    fn run(mut self, shared: &Shared) {
        let mut buf = vec![0u8; BUFFER];
        while !shared.stop.load(Ordering::Relaxed) {
            let now = self.now();
            self.release_due(now, shared);
            let timeout = match self.queue.peek() {
                Some(Reverse((release, ..))) => {
                    Duration::from_nanos((release - now).max(0) as u64).min(IDLE_POLL)
                }
                None => IDLE_POLL,
            };
            let readable = match self.wait(timeout) {
                Ok(readable) => readable,
                Err(error) => {
                    tracing::warn!(%error, "network hub stopped");
                    return;
                }
            };
            for (leg, ready) in readable.into_iter().enumerate() {
                if ready {
                    self.receive(leg, &mut buf, shared);
                }
            }
        }
    }

    fn wait(&self, timeout: Duration) -> io::Result<Vec<bool>> {
        let mut fds: Vec<PollFd<'_>> = self
            .tuns
            .iter()
            .map(|tun| PollFd::new(tun, PollFlags::IN))
            .collect();
        let timeout = Timespec {
            tv_sec: timeout.as_secs() as _,
            tv_nsec: timeout.subsec_nanos() as _,
        };
        match poll(&mut fds, Some(&timeout)) {
            Ok(_) | Err(rustix::io::Errno::INTR) => {}
            Err(errno) => return Err(errno.into()),
        }
        Ok(fds
            .iter()
            .map(|fd| fd.revents().contains(PollFlags::IN))
            .collect())
    }

    fn release_due(&mut self, now: i64, shared: &Shared) {
        while let Some(Reverse((release, ..))) = self.queue.peek() {
            if *release > now {
                break;
            }
            let Some(Reverse((_, _, to, packet))) = self.queue.pop() else {
                break;
            };
            let counters = &shared.legs[to].counters[Way::Down.index()];
            match self.tuns[to].send(&packet) {
                Ok(_) => {
                    Counters::add(&counters.packets, 1);
                    Counters::add(&counters.bytes, packet.len() as u64);
                }
                // The receiving stack is full or gone: as good as lost on the air.
                Err(_) => Counters::add(&counters.overflow, 1),
            }
        }
    }

    fn receive(&mut self, from: usize, buf: &mut [u8], shared: &Shared) {
        for _ in 0..BATCH {
            let len = match self.tuns[from].recv(buf) {
                Ok(len) => len,
                Err(error) if error.kind() == io::ErrorKind::WouldBlock => return,
                Err(error) if error.kind() == io::ErrorKind::Interrupted => continue,
                Err(error) => {
                    tracing::debug!(%error, leg = from, "reading a TUN device");
                    return;
                }
            };
            let packet = &buf[..len];
            // IPv4 only (the namespaces' own IPv6 chatter has nowhere to go).
            if len < 20 || packet[0] >> 4 != 4 {
                continue;
            }
            let dst = Ipv4Addr::new(packet[16], packet[17], packet[18], packet[19]);
            let Some(&to) = self.by_addr.get(&dst) else {
                continue;
            };
            let now = self.now();
            let Some(sent) = self.cross(from, Way::Up, now, len, shared) else {
                continue;
            };
            let up = &shared.legs[from].counters[Way::Up.index()];
            Counters::add(&up.packets, 1);
            Counters::add(&up.bytes, len as u64);
            let Some(release) = self.cross(to, Way::Down, sent, len, shared) else {
                continue;
            };
            self.next_id += 1;
            self.queue
                .push(Reverse((release, self.next_id, to, packet.to_vec())));
        }
    }

    /// Through one direction of a leg: when the packet leaves it, or `None` if it was dropped.
    fn cross(&mut self, leg: usize, way: Way, at: i64, len: usize, shared: &Shared) -> Option<i64> {
        let state = &shared.legs[leg];
        let counters = &state.counters[way.index()];
        if state.cut[way.index()].load(Ordering::Relaxed) {
            Counters::add(&counters.cut, 1);
            return None;
        }
        match self.channels[leg][way.index()].offer(at, len) {
            Fate::Deliver(at) => Some(at),
            Fate::Lost => {
                Counters::add(&counters.lost, 1);
                None
            }
            Fate::Overflow => {
                Counters::add(&counters.overflow, 1);
                None
            }
        }
    }
}
