//! Trace events (`flotilla/telemetry/trace`) as a Chrome trace (the JSON `chrome://tracing`,
//! Perfetto and speedscope read): one process per host, one thread per actor, a slice per
//! event-loop turn that handled a trace, a thin slice per traced send and receive, and a flow
//! arrow from each send to each of its receives (matched by the header's publishing port and
//! sequence number, which both ends recorded).
//!
//! Times are clock-corrected: an event of a batch that carries the host's fleet-clock offset is
//! placed at its fleet time, else at its host's Unix time. They are in µs from the earliest event
//! (the origin is kept in `otherData`), so the numbers stay small.

use std::collections::{BTreeMap, BTreeSet};

use flotilla_runtime::trace_telemetry::{TraceBatch, TraceRecord};
use serde_json::{json, Value};

/// A thin slice's length (µs): enough for a viewer to draw it and bind arrows to it, short
/// enough to stay inside the turn that holds it.
const THIN_US: f64 = 0.001;

/// What [`chrome_trace`] made.
#[derive(Debug, Clone, PartialEq)]
pub struct ChromeTrace {
    /// The Chrome trace JSON: `{"traceEvents": [...], "displayTimeUnit": "ms", ...}`.
    pub json: Value,
    /// Traces in it.
    pub traces: usize,
    /// Actors (threads) in it.
    pub actors: usize,
    /// Send-to-receive arrows in it.
    pub flows: usize,
    /// Trace events the actors' buffers dropped before publishing (the timeline misses them).
    pub dropped: u64,
}

/// Where and when a message was read: pid, tid, ts (µs).
type Receiver = (usize, usize, f64);

/// One event with where and when it happened.
struct Placed<'a> {
    host: &'a str,
    actor: &'a str,
    /// Clock-corrected ns.
    at_ns: i128,
    end_ns: i128,
    record: &'a TraceRecord,
}

/// The Chrome trace of `batches`, only trace `only` if given.
pub fn chrome_trace(batches: &[TraceBatch], only: Option<u64>) -> ChromeTrace {
    let mut placed = Vec::new();
    let mut dropped = 0;
    for batch in batches {
        dropped += batch.dropped;
        let offset = i128::from(batch.fleet_offset_ns.unwrap_or(0));
        for record in &batch.events {
            if only.is_some_and(|id| id != record.trace) {
                continue;
            }
            let at_ns = i128::from(record.unix_ns) + offset;
            let end_ns = i128::from(record.end_unix_ns.max(record.unix_ns)) + offset;
            placed.push(Placed {
                host: &batch.host,
                actor: &batch.actor,
                at_ns,
                end_ns,
                record,
            });
        }
    }
    let origin_ns = placed.iter().map(|p| p.at_ns).min().unwrap_or(0);
    let us = |ns: i128| (ns - origin_ns) as f64 / 1000.0;

    // Ids: hosts and actors in name order, so the same recording gives the same file.
    let hosts: BTreeSet<&str> = placed.iter().map(|p| p.host).collect();
    let pid = |host: &str| hosts.iter().position(|h| *h == host).unwrap_or(0) + 1;
    let threads: BTreeSet<(&str, &str)> = placed.iter().map(|p| (p.host, p.actor)).collect();
    let tid = |host: &str, actor: &str| {
        threads
            .iter()
            .position(|t| *t == (host, actor))
            .unwrap_or(0)
            + 1
    };

    let mut metadata = Vec::new();
    for host in &hosts {
        metadata.push(
            json!({"ph": "M", "name": "process_name", "pid": pid(host), "tid": 0,
            "args": {"name": host}}),
        );
    }
    for (host, actor) in &threads {
        metadata.push(json!({"ph": "M", "name": "thread_name", "pid": pid(host),
            "tid": tid(host, actor), "args": {"name": actor}}));
    }

    // Each send's receivers, by (publishing port, sequence number).
    let mut receivers: BTreeMap<(u64, u64), Vec<Receiver>> = BTreeMap::new();
    for p in placed.iter().filter(|p| p.record.kind == "receive") {
        receivers
            .entry((p.record.publisher, p.record.seq))
            .or_default()
            .push((pid(p.host), tid(p.host, p.actor), us(p.at_ns)));
    }

    let mut events: Vec<(f64, Value)> = Vec::new();
    let mut flows = 0;
    for p in &placed {
        let record = p.record;
        let (pid, tid, ts) = (pid(p.host), tid(p.host, p.actor), us(p.at_ns));
        let args = json!({"trace": record.trace, "topic": record.topic});
        match record.kind.as_str() {
            "turn" => events.push((
                ts,
                json!({"ph": "X", "cat": "turn",
                "name": format!("turn ({})", record.topic), "pid": pid, "tid": tid, "ts": ts,
                "dur": us(p.end_ns) - ts, "args": args}),
            )),
            "begin" => events.push((
                ts,
                json!({"ph": "i", "s": "t", "cat": "trace",
                "name": format!("{} begins", record.topic), "pid": pid, "tid": tid, "ts": ts,
                "args": args}),
            )),
            "send" | "receive" => {
                let send = record.kind == "send";
                let name = format!("{} {}", if send { "send" } else { "receive" }, record.topic);
                events.push((
                    ts,
                    json!({"ph": "X", "cat": "message", "name": name, "pid": pid,
                    "tid": tid, "ts": ts, "dur": THIN_US, "args": args}),
                ));
                if !send {
                    continue;
                }
                let key = (record.publisher, record.seq);
                for &(to_pid, to_tid, to_ts) in receivers.get(&key).into_iter().flatten() {
                    // One arrow per receiver: a flow id names one send and one receive.
                    let id = flow_id(record.publisher, record.seq, to_pid, to_tid);
                    let flow = |ph: &str, pid, tid, ts| {
                        json!({"ph": ph, "cat": "message", "name": record.topic, "id": id,
                            "pid": pid, "tid": tid, "ts": ts, "bp": "e"})
                    };
                    events.push((ts, flow("s", pid, tid, ts)));
                    events.push((to_ts, flow("f", to_pid, to_tid, to_ts)));
                    flows += 1;
                }
            }
            _ => {}
        }
    }
    // In time order, so every thread's events are too.
    events.sort_by(|a, b| a.0.total_cmp(&b.0));
    let traces = placed
        .iter()
        .map(|p| p.record.trace)
        .collect::<BTreeSet<_>>()
        .len();
    let mut trace_events = metadata;
    trace_events.extend(events.into_iter().map(|(_, event)| event));
    ChromeTrace {
        json: json!({
            "traceEvents": trace_events,
            "displayTimeUnit": "ms",
            "otherData": {"origin_ns": origin_ns.to_string(), "dropped": dropped},
        }),
        traces,
        actors: threads.len(),
        flows,
        dropped,
    }
}

/// A flow id for the arrow from send (`publisher`, `seq`) to the receiver thread (`pid`, `tid`),
/// below 2^53 so the viewers' JavaScript reads it exactly.
fn flow_id(publisher: u64, seq: u64, pid: usize, tid: usize) -> u64 {
    let mut x = publisher
        ^ seq.wrapping_mul(0x9e37_79b9_7f4a_7c15)
        ^ ((pid as u64) << 48)
        ^ ((tid as u64) << 32).rotate_left(7);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    (x ^ (x >> 31)) & ((1 << 53) - 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(trace: u64, kind: &str, topic: &str, port: u64, seq: u64, ns: u64) -> TraceRecord {
        TraceRecord {
            trace,
            kind: kind.into(),
            topic: topic.into(),
            publisher: port,
            seq,
            unix_ns: ns,
            end_unix_ns: 0,
        }
    }

    fn turn(trace: u64, from: u64, to: u64) -> TraceRecord {
        TraceRecord {
            end_unix_ns: to,
            ..record(trace, "turn", "messages", 0, 0, from)
        }
    }

    fn batch(host: &str, actor: &str, offset: Option<i64>, events: Vec<TraceRecord>) -> TraceBatch {
        TraceBatch {
            host: host.into(),
            actor: actor.into(),
            fleet_offset_ns: offset,
            dropped: 0,
            events,
        }
    }

    /// A REPLAN: the coordinator sends a plan (port 5, seq 1) that two boats read, the second
    /// on another host whose Unix clock is 1 s ahead (its fleet offset puts it right).
    fn replan() -> Vec<TraceBatch> {
        vec![
            batch(
                "central",
                "coordinator",
                Some(0),
                vec![
                    turn(9, 1_000, 5_000),
                    record(9, "begin", "REPLAN", 0, 0, 1_500),
                    record(9, "send", "flotilla/fleet/plans", 5, 1, 2_000),
                ],
            ),
            batch(
                "central",
                "boat-0",
                Some(0),
                vec![
                    turn(9, 10_000, 20_000),
                    record(9, "receive", "flotilla/fleet/plans", 5, 1, 11_000),
                ],
            ),
            batch(
                "boat-1",
                "boat-1",
                Some(-1_000_000_000),
                vec![
                    turn(9, 8_000 + 1_000_000_000, 9_000 + 1_000_000_000),
                    record(
                        9,
                        "receive",
                        "flotilla/fleet/plans",
                        5,
                        1,
                        8_500 + 1_000_000_000,
                    ),
                ],
            ),
            batch(
                "central",
                "pool",
                None,
                vec![record(4, "receive", "flotilla/fleet/planned", 7, 3, 30_000)],
            ),
        ]
    }

    fn events(trace: &ChromeTrace) -> &Vec<Value> {
        trace.json["traceEvents"].as_array().unwrap()
    }

    #[test]
    fn each_send_is_joined_by_a_flow_to_each_of_its_receives() {
        let trace = chrome_trace(&replan(), None);
        assert_eq!(trace.flows, 2);
        let flows: Vec<&Value> = events(&trace)
            .iter()
            .filter(|e| e["ph"] == "s" || e["ph"] == "f")
            .collect();
        assert_eq!(flows.len(), 4);
        let mut ids = BTreeMap::<u64, Vec<&str>>::new();
        for flow in &flows {
            ids.entry(flow["id"].as_u64().unwrap())
                .or_default()
                .push(flow["ph"].as_str().unwrap());
        }
        assert_eq!(ids.len(), 2, "one id per send and receiver: {ids:?}");
        for phases in ids.values() {
            assert_eq!(phases, &["s", "f"]);
        }
        for flow in flows.iter().filter(|e| e["ph"] == "f") {
            assert_eq!(flow["bp"], "e");
        }
    }

    #[test]
    fn there_is_one_thread_name_per_actor_and_one_process_per_host() {
        let trace = chrome_trace(&replan(), None);
        let names = |kind: &str| {
            events(&trace)
                .iter()
                .filter(|e| e["ph"] == "M" && e["name"] == kind)
                .map(|e| e["args"]["name"].as_str().unwrap().to_owned())
                .collect::<Vec<_>>()
        };
        assert_eq!(names("process_name"), ["boat-1", "central"]);
        let mut threads = names("thread_name");
        threads.sort();
        assert_eq!(threads, ["boat-0", "boat-1", "coordinator", "pool"]);
        assert_eq!(trace.actors, 4);
        assert_eq!(trace.traces, 2);
    }

    #[test]
    fn timestamps_are_fleet_time_and_monotone_on_every_thread() {
        let trace = chrome_trace(&replan(), None);
        let mut last = BTreeMap::<(u64, u64), f64>::new();
        for event in events(&trace).iter().filter(|e| e["ph"] != "M") {
            let thread = (
                event["pid"].as_u64().unwrap(),
                event["tid"].as_u64().unwrap(),
            );
            let ts = event["ts"].as_f64().unwrap();
            let before = last.insert(thread, ts).unwrap_or(f64::MIN);
            assert!(ts >= before, "{event} goes back on its thread");
        }
        // The far boat's receive lands at 8.5 µs of fleet time, after the 2 µs send, though its
        // host's clock read a second later.
        let receive = events(&trace)
            .iter()
            .find(|e| e["ph"] == "f" && e["ts"].as_f64() == Some(7.5))
            .is_some();
        assert!(receive, "{}", trace.json);
        let turn = events(&trace)
            .iter()
            .find(|e| e["ph"] == "X" && e["cat"] == "turn")
            .unwrap();
        assert_eq!(
            (turn["ts"].as_f64(), turn["dur"].as_f64()),
            (Some(0.0), Some(4.0))
        );
    }

    #[test]
    fn one_trace_can_be_picked_and_an_empty_input_gives_an_empty_trace() {
        let trace = chrome_trace(&replan(), Some(4));
        assert_eq!((trace.traces, trace.actors, trace.flows), (1, 1, 0));
        let empty = chrome_trace(&[], None);
        assert_eq!(empty.json["traceEvents"], json!([]));
        assert_eq!(empty.json["displayTimeUnit"], "ms");
    }
}
