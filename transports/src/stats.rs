//! Topic statistics measured at the source: every port counts what it sends or reads (messages,
//! bytes, sequence gaps) and, on the reading side, the publish-to-read latency in a small
//! log-linear histogram. Counting is a few relaxed atomic adds per message and no allocation; the
//! runtime reads the counters once a second ([`snapshot_ports`]) and publishes them on telemetry.
//!
//! Every sample carries a [`MessageHeader`] (iceoryx2 user header): the publishing port's random
//! id, its sequence number and the wall-clock time of the send. A reader sees a gap in one
//! publisher's sequence as dropped messages (a full subscriber buffer overwrote them).

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, Weak};
use std::time::{SystemTime, UNIX_EPOCH};

use iceoryx2::prelude::ZeroCopySend;

/// The header every Flotilla sample carries, written by the publishing port.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
pub struct MessageHeader {
    /// Random id of the publishing port (a restarted publisher is a new one).
    pub publisher: u64,
    /// Sequence number per publishing port, from 1.
    pub seq: u64,
    /// Wall-clock time of the send, ns since the Unix epoch.
    pub sent_unix_ns: u64,
    /// The trace the message belongs to (0: none), see [`crate::trace`].
    pub trace: u64,
    /// Messages the trace crossed up to and including this one (0 when untraced).
    pub trace_hops: u32,
    /// Zero; keeps the header free of padding.
    pub reserved: u32,
}

/// Whether a port publishes or reads its topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PortRole {
    /// A publisher.
    Publish,
    /// A subscriber.
    Subscribe,
}

/// Buckets of the latency histogram: values below [`LINEAR`] µs exactly, then 8 per power of two.
pub const BUCKETS: usize = 256;
const LINEAR: u64 = 16;
const SUB_BITS: u32 = 3;

/// The histogram bucket of a latency of `us` microseconds.
pub fn bucket_of(us: u64) -> usize {
    if us < LINEAR {
        return us as usize;
    }
    let exponent = 63 - us.leading_zeros(); // >= 4
    let sub = (us >> (exponent - SUB_BITS)) & ((1 << SUB_BITS) - 1);
    let index = LINEAR as usize + ((exponent - 4) as usize) * (1 << SUB_BITS) + sub as usize;
    index.min(BUCKETS - 1)
}

/// The largest latency (µs) that falls in `bucket` (what a percentile reports: an upper bound).
pub fn bucket_upper_us(bucket: usize) -> u64 {
    if bucket < LINEAR as usize {
        return bucket as u64;
    }
    let rest = bucket - LINEAR as usize;
    let exponent = (rest >> SUB_BITS) as u32 + 4;
    let sub = (rest & ((1 << SUB_BITS) - 1)) as u64;
    if exponent >= 63 {
        return u64::MAX;
    }
    let base = 1u64 << exponent;
    let step = base >> SUB_BITS;
    base + (sub + 1) * step - 1
}

/// The `q` quantile (0..=1) of a histogram's counts, as the upper bound of its bucket.
pub fn quantile_us(counts: &[u64], q: f64) -> Option<u64> {
    let total: u64 = counts.iter().sum();
    if total == 0 {
        return None;
    }
    let rank = ((q.clamp(0.0, 1.0) * total as f64).ceil() as u64).max(1);
    let mut seen = 0;
    for (bucket, count) in counts.iter().enumerate() {
        seen += count;
        if seen >= rank {
            return Some(bucket_upper_us(bucket));
        }
    }
    None
}

/// One port's counters, shared with the registry the runtime reads.
#[derive(Debug)]
pub struct PortStats {
    topic: String,
    role: PortRole,
    messages: AtomicU64,
    bytes: AtomicU64,
    drops: AtomicU64,
    latency: Box<[AtomicU64]>,
}

impl PortStats {
    fn new(topic: &str, role: PortRole) -> Self {
        Self {
            topic: topic.to_owned(),
            role,
            messages: AtomicU64::new(0),
            bytes: AtomicU64::new(0),
            drops: AtomicU64::new(0),
            latency: (0..BUCKETS).map(|_| AtomicU64::new(0)).collect(),
        }
    }
}

/// What [`snapshot_ports`] reads of one port: counters since it opened, and the latency counts
/// since the previous snapshot (the histogram is emptied as it is read).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PortSnapshot {
    /// The topic's name.
    pub topic: String,
    /// Publisher or subscriber.
    pub role: PortRole,
    /// Messages sent or read since the port opened.
    pub messages: u64,
    /// Payload bytes sent or read since the port opened.
    pub bytes: u64,
    /// Messages a reader never saw (sequence gaps) since the port opened.
    pub drops: u64,
    /// Publish-to-read latency counts per bucket since the previous snapshot (readers only).
    pub latency: Vec<u64>,
}

static REGISTRY: Mutex<Vec<Weak<PortStats>>> = Mutex::new(Vec::new());

fn register(topic: &str, role: PortRole) -> Arc<PortStats> {
    let stats = Arc::new(PortStats::new(topic, role));
    if let Ok(mut ports) = REGISTRY.lock() {
        ports.retain(|port| port.strong_count() > 0);
        ports.push(Arc::downgrade(&stats));
    }
    stats
}

/// Every open port of this process, read now; a closed port is forgotten.
pub fn snapshot_ports() -> Vec<PortSnapshot> {
    let Ok(mut ports) = REGISTRY.lock() else {
        return Vec::new();
    };
    ports.retain(|port| port.strong_count() > 0);
    ports
        .iter()
        .filter_map(Weak::upgrade)
        .map(|port| PortSnapshot {
            topic: port.topic.clone(),
            role: port.role,
            messages: port.messages.load(Ordering::Relaxed),
            bytes: port.bytes.load(Ordering::Relaxed),
            drops: port.drops.load(Ordering::Relaxed),
            latency: port
                .latency
                .iter()
                .map(|count| count.swap(0, Ordering::Relaxed))
                .collect(),
        })
        .collect()
}

fn unix_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// A random id per publishing port, from the process id, the time and a per-process counter.
pub(crate) fn publisher_id() -> u64 {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let mut x = unix_ns()
        ^ (u64::from(std::process::id()) << 32)
        ^ NEXT
            .fetch_add(1, Ordering::Relaxed)
            .wrapping_mul(0x9e37_79b9_7f4a_7c15);
    // splitmix64 finaliser: spreads the bits so two ids never look alike.
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// The sending side's counters and the header it stamps.
#[derive(Debug)]
pub(crate) struct SendStats {
    stats: Arc<PortStats>,
    publisher: u64,
    seq: std::cell::Cell<u64>,
}

impl SendStats {
    pub(crate) fn open(topic: &str) -> Self {
        Self {
            stats: register(topic, PortRole::Publish),
            publisher: publisher_id(),
            seq: std::cell::Cell::new(0),
        }
    }

    /// The header of the next message (its sequence number is taken even if the send fails, so
    /// a failed send reads as a drop downstream).
    pub(crate) fn next_header(&self) -> MessageHeader {
        let seq = self.seq.get() + 1;
        self.seq.set(seq);
        let (trace, trace_hops) = crate::trace::outgoing();
        MessageHeader {
            publisher: self.publisher,
            seq,
            sent_unix_ns: unix_ns(),
            trace,
            trace_hops,
            reserved: 0,
        }
    }

    /// Counts a message sent with `header`; a traced one is also recorded as a trace event.
    pub(crate) fn sent(&self, header: &MessageHeader, bytes: usize) {
        self.stats.messages.fetch_add(1, Ordering::Relaxed);
        self.stats.bytes.fetch_add(bytes as u64, Ordering::Relaxed);
        if header.trace != 0 {
            crate::trace::sent(
                &self.stats.topic,
                header.trace,
                header.publisher,
                header.seq,
                header.sent_unix_ns,
            );
        }
    }
}

/// Publishers a reader tracks sequence numbers of; beyond this the oldest is forgotten.
const TRACKED_PUBLISHERS: usize = 256;

/// The reading side's counters and each publisher's last sequence number.
#[derive(Debug)]
pub(crate) struct ReceiveStats {
    stats: Arc<PortStats>,
    last_seq: std::cell::RefCell<Vec<(u64, u64)>>,
}

impl ReceiveStats {
    pub(crate) fn open(topic: &str) -> Self {
        Self {
            stats: register(topic, PortRole::Subscribe),
            last_seq: std::cell::RefCell::new(Vec::new()),
        }
    }

    pub(crate) fn received(&self, header: &MessageHeader, bytes: usize) {
        let stats = &self.stats;
        if header.trace != 0 {
            crate::trace::received(
                &stats.topic,
                header.trace,
                header.trace_hops,
                header.publisher,
                header.seq,
            );
        }
        stats.messages.fetch_add(1, Ordering::Relaxed);
        stats.bytes.fetch_add(bytes as u64, Ordering::Relaxed);
        if header.seq == 0 {
            // A sample without a Flotilla header (a foreign publisher): nothing more to learn.
            return;
        }
        let latency_us = unix_ns().saturating_sub(header.sent_unix_ns) / 1000;
        stats.latency[bucket_of(latency_us)].fetch_add(1, Ordering::Relaxed);
        let mut last_seq = self.last_seq.borrow_mut();
        match last_seq.iter_mut().find(|(id, _)| *id == header.publisher) {
            Some((_, last)) => {
                if header.seq > *last + 1 {
                    stats
                        .drops
                        .fetch_add(header.seq - *last - 1, Ordering::Relaxed);
                }
                *last = (*last).max(header.seq);
            }
            None => {
                if last_seq.len() == TRACKED_PUBLISHERS {
                    last_seq.remove(0);
                }
                // A publisher first seen mid-stream: what it sent before we subscribed is no drop.
                last_seq.push((header.publisher, header.seq));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_latency_falls_in_a_bucket_whose_upper_bound_is_at_least_it_and_within_an_eighth() {
        for us in (0..5000).chain([65_535, 1 << 20, 123_456_789]) {
            let upper = bucket_upper_us(bucket_of(us));
            assert!(upper >= us, "{us} -> {upper}");
            assert!(upper - us <= us / 8 + 1, "{us} -> {upper}");
        }
        assert_eq!(bucket_of(u64::MAX), BUCKETS - 1);
    }

    #[test]
    fn quantiles_read_the_histogram_by_rank() {
        let mut counts = vec![0u64; BUCKETS];
        counts[bucket_of(10)] = 98;
        counts[bucket_of(1000)] = 2;
        assert_eq!(quantile_us(&counts, 0.5), Some(10));
        assert!(quantile_us(&counts, 0.99).is_some_and(|us| us >= 1000));
        assert_eq!(quantile_us(&[0; 4], 0.5), None);
    }

    /// The cost of counting, per message sent and read (header, counters, histogram, gap
    /// check): `cargo test --release -p flotilla-transports counting_cost -- --ignored --nocapture`.
    #[test]
    #[ignore = "a measurement, not a check"]
    fn counting_cost_per_message() {
        let send = SendStats::open("bench/send");
        let receive = ReceiveStats::open("bench/receive");
        let n = 2_000_000u64;
        let start = std::time::Instant::now();
        for _ in 0..n {
            let header = std::hint::black_box(send.next_header());
            send.sent(&header, 64);
            receive.received(&header, 64);
        }
        let per_message = start.elapsed().as_nanos() as f64 / n as f64;
        let start = std::time::Instant::now();
        for _ in 0..n {
            std::hint::black_box(unix_ns());
        }
        let clock = start.elapsed().as_nanos() as f64 / n as f64;
        println!("counting: {per_message:.1} ns per message sent and read ({clock:.1} ns of it per clock read, two reads)");
        // A traced message also records an event at each end (the buffer drained as it fills).
        let traced = 200_000u64;
        let _trace = crate::trace::scope("bench");
        let start = std::time::Instant::now();
        for i in 0..traced {
            let header = std::hint::black_box(send.next_header());
            send.sent(&header, 64);
            receive.received(&header, 64);
            if i % 1024 == 0 {
                std::hint::black_box(crate::trace::drain());
            }
        }
        let per_traced = start.elapsed().as_nanos() as f64 / traced as f64;
        println!("traced: {per_traced:.1} ns per message sent and read, both events recorded");
    }

    #[test]
    fn a_gap_in_one_publishers_sequence_counts_as_drops_and_a_new_publisher_does_not() {
        let receive = ReceiveStats::open("test/gaps");
        let header = |publisher, seq| MessageHeader {
            publisher,
            seq,
            sent_unix_ns: unix_ns(),
            ..MessageHeader::default()
        };
        receive.received(&header(1, 5), 8);
        receive.received(&header(1, 6), 8);
        receive.received(&header(1, 9), 8);
        receive.received(&header(2, 40), 8);
        assert_eq!(receive.stats.drops.load(Ordering::Relaxed), 2);
        assert_eq!(receive.stats.messages.load(Ordering::Relaxed), 4);
        assert_eq!(receive.stats.bytes.load(Ordering::Relaxed), 32);
        let snapshot = snapshot_ports()
            .into_iter()
            .find(|port| port.topic == "test/gaps")
            .map(|port| port.latency.iter().sum::<u64>());
        assert_eq!(snapshot, Some(4));
    }
}
