//! Traces: a simulation recorded with `flotilla sim --record` holds the trace events of its
//! REPLANs (the boats' hosts' too, bridged to central), and `flotilla trace export --chrome`
//! turns them into a Chrome trace whose arrows lead from the coordinator to the actors that
//! carried the REPLAN on.

mod support;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};

use serde_json::Value;

/// `flotilla trace export --chrome OUT --from FROM`: success, stdout, stderr.
fn export(out: &Path, from: &Path, extra: &[&str]) -> (bool, String, String) {
    let run = Command::new(support::FLOTILLA)
        .args(["trace", "export", "--chrome"])
        .arg(out)
        .arg("--from")
        .arg(from)
        .args(extra)
        .stdin(Stdio::null())
        .output()
        .expect("flotilla trace export runs");
    (
        run.status.success(),
        String::from_utf8_lossy(&run.stdout).into_owned(),
        String::from_utf8_lossy(&run.stderr).into_owned(),
    )
}

/// The REPLAN traces of a Chrome trace whose arrows lead from the coordinator to another actor:
/// trace id to the names of the actors reached.
fn replans_leaving_the_coordinator(chrome: &Value) -> BTreeMap<u64, Vec<String>> {
    let events = chrome["traceEvents"].as_array().expect("traceEvents");
    let thread = |event: &Value| (event["pid"].as_u64(), event["tid"].as_u64());
    let names: BTreeMap<_, String> = events
        .iter()
        .filter(|e| e["ph"] == "M" && e["name"] == "thread_name")
        .map(|e| {
            (
                thread(e),
                e["args"]["name"].as_str().unwrap_or("").to_owned(),
            )
        })
        .collect();
    let name = |event: &Value| names.get(&thread(event)).cloned().unwrap_or_default();
    let replans: Vec<u64> = events
        .iter()
        .filter(|e| e["name"] == "REPLAN begins" && name(e) == "coordinator")
        .filter_map(|e| e["args"]["trace"].as_u64())
        .collect();
    // A flow's start lies on a send slice of the same thread and time, which names the trace.
    let trace_at = |flow: &Value| {
        events
            .iter()
            .find(|e| e["ph"] == "X" && thread(e) == thread(flow) && e["ts"] == flow["ts"])
            .and_then(|e| e["args"]["trace"].as_u64())
    };
    let mut starts = BTreeMap::new();
    for flow in events.iter().filter(|e| e["ph"] == "s") {
        starts.insert(flow["id"].as_u64(), flow);
    }
    let mut reached = BTreeMap::<u64, Vec<String>>::new();
    for end in events.iter().filter(|e| e["ph"] == "f") {
        let Some(start) = starts.get(&end["id"].as_u64()) else {
            continue;
        };
        let Some(trace) = trace_at(start).filter(|t| replans.contains(t)) else {
            continue;
        };
        if name(start) == "coordinator" && name(end) != "coordinator" {
            reached.entry(trace).or_default().push(name(end));
        }
    }
    reached
}

#[test]
fn a_recorded_replan_exports_as_a_chrome_trace_whose_arrows_lead_from_the_coordinator_to_the_planner(
) {
    let out = std::env::temp_dir().join(support::unique("trace-sim-"));
    let recording = out.join("run.mcap");
    let run = support::sim(
        &[
            "--scenario",
            "assembly",
            "--lockstep",
            "--sim-seconds",
            "20",
            "--speed",
            "4",
            "--record",
            &recording.display().to_string(),
        ],
        &out,
    );
    assert!(
        run.ok,
        "sim failed: {}\n{}",
        run.summary,
        support::tail(&run.stderr)
    );
    let chrome = out.join("trace.json");
    let (ok, stdout, stderr) = export(&chrome, &recording, &[]);
    assert!(ok, "export failed:\n{stdout}\n{stderr}");
    let text = std::fs::read_to_string(&chrome).expect("the Chrome trace is written");
    let json: Value = serde_json::from_str(&text).expect("the Chrome trace is JSON");
    assert_eq!(json["displayTimeUnit"], "ms");
    let reached = replans_leaving_the_coordinator(&json);
    assert!(
        reached.values().flatten().any(|actor| actor == "trajectory-planner"
            || actor == "distributor"
            || actor.starts_with("boat")),
        "no REPLAN's arrow leaves the coordinator for a planner, distributor or boat: {reached:?}\n{stdout}"
    );
    // Across hosts: the trace rode the gateway's zenoh attachment to a boat's host, whose trace
    // events central's gateway brought back into the recording.
    let events = json["traceEvents"].as_array().expect("traceEvents");
    let boat_threads: Vec<(Option<u64>, Option<u64>)> = events
        .iter()
        .filter(|e| e["ph"] == "M" && e["name"] == "thread_name")
        .filter(|e| {
            e["args"]["name"]
                .as_str()
                .is_some_and(|n| n.starts_with("boat"))
        })
        .map(|e| (e["pid"].as_u64(), e["tid"].as_u64()))
        .collect();
    let a_boat_read_a_traced_plan = events.iter().any(|e| {
        e["ph"] == "X"
            && e["name"]
                .as_str()
                .is_some_and(|n| n.starts_with("receive flotilla/boat/") && n.ends_with("/plan"))
            && boat_threads.contains(&(e["pid"].as_u64(), e["tid"].as_u64()))
            && e["args"]["trace"]
                .as_u64()
                .is_some_and(|t| reached.contains_key(&t))
    });
    assert!(
        a_boat_read_a_traced_plan,
        "no boat on its own host read a REPLAN's plan: {stdout}"
    );
    // One REPLAN on its own.
    let (&id, _) = reached.iter().next().expect("a REPLAN trace");
    let one = out.join("one.json");
    let (ok, stdout, stderr) = export(&one, &recording, &["--trace", &id.to_string()]);
    assert!(ok, "export of trace {id} failed:\n{stdout}\n{stderr}");
    assert!(stdout.contains(" 1 traces"), "{stdout}");
    // An independent reader: Python's json (when there is a Python).
    if let Ok(python) = Command::new("python3")
        .args([
            "-c",
            "import json, sys; d = json.load(open(sys.argv[1])); print(len(d['traceEvents']))",
        ])
        .arg(&chrome)
        .output()
    {
        assert!(
            python.status.success(),
            "Python's json refuses the trace: {}",
            String::from_utf8_lossy(&python.stderr)
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_missing_or_malformed_recording_is_a_clear_error_not_a_panic() {
    let out = std::env::temp_dir().join(support::unique("trace-bad-"));
    std::fs::create_dir_all(&out).unwrap();
    let chrome = out.join("trace.json");
    let (ok, _, stderr) = export(&chrome, &out.join("missing.mcap"), &[]);
    assert!(!ok && stderr.contains("cannot read"), "{stderr}");
    let garbage = out.join("garbage.mcap");
    std::fs::write(&garbage, b"not an mcap file at all").unwrap();
    let (ok, _, stderr) = export(&chrome, &garbage, &[]);
    assert!(!ok && stderr.contains("not an MCAP recording"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!chrome.exists(), "nothing is written on an error");
    let _ = std::fs::remove_dir_all(&out);
}
