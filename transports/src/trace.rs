//! Trace ids that travel in message headers.
//!
//! Each thread has a *current trace* (0: none). A publisher stamps it, with its hop count, into
//! the [`MessageHeader`](crate::stats::MessageHeader) of every message it sends; a subscriber that
//! reads a message with a nonzero trace makes that trace current, so whatever the handler sends
//! next carries it on, through every actor, without an actor knowing. The runtime's event loop
//! clears it before each wake-up, so a trace does not leak into unrelated work.
//!
//! A trace dies after [`MAX_HOPS`] messages: a receiver still records the message, but does not
//! take the trace on. Without a limit, a trace that reached the pool would go round the loop
//! pool → cameras → localizer → coordinator → boats → pool for ever.
//!
//! Every send and receive of a traced message is recorded as a [`TraceEvent`] in a bounded,
//! process-wide buffer (the oldest dropped and counted) that the runtime drains once per turn
//! ([`drain`]). An untraced message costs one branch: no event, no allocation, no lock.

use std::cell::Cell;
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

/// How many messages a trace crosses before receivers stop taking it on.
pub const MAX_HOPS: u32 = 8;

/// Events waiting for the runtime; beyond this the oldest are dropped.
pub const BUFFER_LIMIT: usize = 4096;

/// A thread's current trace: its id and how many messages it has crossed to get here.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TraceContext {
    /// The trace id (0: no trace).
    pub id: u64,
    /// Messages crossed since the trace began (0 where it began).
    pub hops: u32,
}

thread_local! {
    static CURRENT: Cell<TraceContext> = const { Cell::new(TraceContext { id: 0, hops: 0 }) };
    /// The last nonzero trace this thread began or took on since [`take_touched`].
    static TOUCHED: Cell<u64> = const { Cell::new(0) };
}

/// The current trace of this thread (id 0: none).
pub fn current() -> TraceContext {
    CURRENT.with(Cell::get)
}

/// Makes `context` this thread's current trace (id 0 clears it).
pub fn set(context: TraceContext) {
    CURRENT.with(|current| current.set(context));
    if context.id != 0 {
        TOUCHED.with(|touched| touched.set(context.id));
    }
}

/// Clears this thread's current trace.
pub fn clear() {
    CURRENT.with(|current| current.set(TraceContext::default()));
}

/// Begins a new trace on this thread: a random nonzero id, made current and returned. The
/// beginning is recorded as an event of its own.
pub fn begin(label: &str) -> u64 {
    let id = new_id();
    set(TraceContext { id, hops: 0 });
    record(TraceEvent {
        trace: id,
        kind: TraceEventKind::Begin,
        topic: label.to_owned(),
        publisher: 0,
        seq: 0,
        unix_ns: unix_ns(),
        end_unix_ns: 0,
    });
    id
}

/// Begins a new trace (see [`begin`]) for as long as the guard lives; the trace current before
/// comes back when it drops, so only what is sent within the scope carries the new trace.
#[must_use = "the trace ends when the guard drops"]
pub fn scope(label: &str) -> TraceScope {
    let previous = current();
    let id = begin(label);
    TraceScope { previous, id }
}

/// A trace begun by [`scope`]; dropping it restores the trace current before.
#[derive(Debug)]
pub struct TraceScope {
    previous: TraceContext,
    id: u64,
}

impl TraceScope {
    /// The trace's id.
    pub fn id(&self) -> u64 {
        self.id
    }
}

impl Drop for TraceScope {
    fn drop(&mut self) {
        CURRENT.with(|current| current.set(self.previous));
    }
}

/// The last nonzero trace this thread began or took on since the previous call, and forgets it
/// (the event loop asks after each wake-up whether the wake handled a traced message).
pub fn take_touched() -> u64 {
    TOUCHED.with(|touched| touched.replace(0))
}

/// What a [`TraceEvent`] records.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TraceEventKind {
    /// A trace began here ([`begin`]); `topic` is its label.
    Begin,
    /// A traced message was sent.
    Send,
    /// A traced message was read.
    Receive,
    /// An event-loop turn that handled the trace, from `unix_ns` to `end_unix_ns`; `topic` is the
    /// wake's kind.
    Turn,
}

/// One traced send, receive, beginning or handler turn.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TraceEvent {
    /// The trace id.
    pub trace: u64,
    /// What happened.
    pub kind: TraceEventKind,
    /// The message's topic (a beginning's label, a turn's wake).
    pub topic: String,
    /// The publishing port's id from the header (0 for a beginning or a turn).
    pub publisher: u64,
    /// The message's sequence number from the header (0 for a beginning or a turn).
    pub seq: u64,
    /// When it happened (a turn: when it began), ns since the Unix epoch, by this host's clock.
    pub unix_ns: u64,
    /// When a turn ended (0 for the other kinds).
    pub end_unix_ns: u64,
}

struct Buffer {
    events: VecDeque<TraceEvent>,
    dropped: u64,
}

static BUFFER: Mutex<Buffer> = Mutex::new(Buffer {
    events: VecDeque::new(),
    dropped: 0,
});
/// Events ever recorded: lets [`drain`] skip the lock when nothing was.
static RECORDED: AtomicU64 = AtomicU64::new(0);

/// Buffers `event` for the runtime to publish (the oldest is dropped when the buffer is full).
pub fn record(event: TraceEvent) {
    let Ok(mut buffer) = BUFFER.lock() else {
        return;
    };
    if buffer.events.len() >= BUFFER_LIMIT {
        buffer.events.pop_front();
        buffer.dropped += 1;
    }
    buffer.events.push_back(event);
    RECORDED.fetch_add(1, Ordering::Relaxed);
}

/// Records an event-loop turn of trace `trace` from `begin_unix_ns` to now.
pub fn record_turn(trace: u64, wake: &str, begin_unix_ns: u64) {
    record(TraceEvent {
        trace,
        kind: TraceEventKind::Turn,
        topic: wake.to_owned(),
        publisher: 0,
        seq: 0,
        unix_ns: begin_unix_ns,
        end_unix_ns: unix_ns(),
    });
}

/// The events buffered since the previous call, and how many were dropped since then.
pub fn drain() -> (Vec<TraceEvent>, u64) {
    static DRAINED: AtomicU64 = AtomicU64::new(0);
    // No lock on the turns of an actor that saw no trace.
    let recorded = RECORDED.load(Ordering::Relaxed);
    if recorded == DRAINED.load(Ordering::Relaxed) {
        return (Vec::new(), 0);
    }
    DRAINED.store(recorded, Ordering::Relaxed);
    match BUFFER.lock() {
        Ok(mut buffer) => {
            let dropped = std::mem::take(&mut buffer.dropped);
            (buffer.events.drain(..).collect(), dropped)
        }
        Err(_) => (Vec::new(), 0),
    }
}

/// The header fields of a message sent now: the current trace, one hop further (0, 0 if none).
#[inline]
pub(crate) fn outgoing() -> (u64, u32) {
    let context = current();
    if context.id == 0 {
        (0, 0)
    } else {
        (context.id, context.hops.saturating_add(1))
    }
}

/// A traced message was sent on `topic` (called only for a nonzero trace).
#[cold]
pub(crate) fn sent(topic: &str, trace: u64, publisher: u64, seq: u64, unix_ns: u64) {
    record(TraceEvent {
        trace,
        kind: TraceEventKind::Send,
        topic: topic.to_owned(),
        publisher,
        seq,
        unix_ns,
        end_unix_ns: 0,
    });
}

/// Set once in a process that only watches (a recorder, a dashboard, the CLI).
static OBSERVER: AtomicBool = AtomicBool::new(false);

/// Makes this process an observer: the traced messages it reads are neither recorded nor taken
/// on. A recorder or dashboard reads every topic, and is no part of the traces it watches; its
/// events would only fill its buffer (nothing drains it outside an actor's event loop).
pub fn observe_only() {
    OBSERVER.store(true, Ordering::Relaxed);
}

/// A traced message was read on `topic` (called only for a nonzero trace): it is recorded, and
/// its trace becomes current unless it has crossed [`MAX_HOPS`] messages.
#[cold]
pub(crate) fn received(topic: &str, trace: u64, hops: u32, publisher: u64, seq: u64) {
    if OBSERVER.load(Ordering::Relaxed) {
        return;
    }
    record(TraceEvent {
        trace,
        kind: TraceEventKind::Receive,
        topic: topic.to_owned(),
        publisher,
        seq,
        unix_ns: unix_ns(),
        end_unix_ns: 0,
    });
    if hops < MAX_HOPS {
        set(TraceContext { id: trace, hops });
    }
}

/// Now, ns since the Unix epoch.
pub fn unix_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// A random nonzero id (splitmix64 of the time, the process and a counter: unique enough that
/// two traces of one fleet never share one).
fn new_id() -> u64 {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let mut x = unix_ns()
        ^ (u64::from(std::process::id()) << 32)
        ^ NEXT
            .fetch_add(1, Ordering::Relaxed)
            .wrapping_add(1)
            .wrapping_mul(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^= x >> 31;
    // Keep ids within 2^53 so JSON readers (the Chrome trace viewer's JavaScript) read them exactly.
    (x & ((1 << 53) - 1)).max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scope_begins_a_new_trace_and_restores_the_one_before() {
        clear();
        {
            let scope = scope("test");
            assert_ne!(scope.id(), 0);
            assert_eq!(current().id, scope.id());
            assert_eq!(take_touched(), scope.id());
        }
        assert_eq!(current(), TraceContext::default());
        assert_eq!(take_touched(), 0);
    }

    #[test]
    fn a_trace_past_its_hop_limit_is_recorded_but_not_taken_on() {
        clear();
        received("test/hops", 77, MAX_HOPS, 1, 1);
        assert_eq!(current().id, 0);
        received("test/hops", 78, MAX_HOPS - 1, 1, 2);
        assert_eq!(current().id, 78);
        assert_eq!(outgoing(), (78, MAX_HOPS));
        clear();
        assert_eq!(outgoing(), (0, 0));
    }

    #[test]
    fn ids_are_nonzero_and_differ() {
        let a = new_id();
        let b = new_id();
        assert!(a != 0 && b != 0 && a != b);
        assert!(a < 1 << 53);
    }
}
