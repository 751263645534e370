//! Validation at start, start-up failure, hooks and the serialized status.

mod common;

use std::sync::{Arc, Mutex};
use std::time::Duration;

use common::*;
use flotilla_supervisor::{
    Backoff, ChildHooks, ExitReason, StartError, Strategy, Supervisor, SupervisorOptions,
    SupervisorSpec, WorkerSpec, MAX_DEPTH,
};

#[test]
fn duplicate_child_names_are_rejected() {
    let scratch = Scratch::new("duplicates");
    let nested_duplicate = SupervisorSpec::new("root", Strategy::OneForOne)
        .child(sh("camera", "exit 0"))
        .child(SupervisorSpec::new("inner", Strategy::OneForOne).child(sh("camera", "exit 0")));
    let duplicate_of_root =
        SupervisorSpec::new("root", Strategy::OneForOne).child(sh("root", "exit 0"));
    for tree in [nested_duplicate, duplicate_of_root] {
        let result = Supervisor::start(tree, SupervisorOptions::new(scratch.path()));
        assert!(
            matches!(result, Err(StartError::DuplicateName(_))),
            "{:?}",
            result.err()
        );
    }
}

#[test]
fn names_that_are_not_file_names_and_zero_heartbeats_are_rejected() {
    let scratch = Scratch::new("invalid");
    for name in ["", "..", "a/b"] {
        let tree = SupervisorSpec::new("root", Strategy::OneForOne).child(sh(name, "exit 0"));
        let result = Supervisor::start(tree, SupervisorOptions::new(scratch.path()));
        assert!(
            matches!(result, Err(StartError::InvalidName { .. })),
            "{name:?}: {:?}",
            result.err()
        );
    }
    let tree = SupervisorSpec::new("root", Strategy::OneForOne)
        .child(sh("a", "exit 0").heartbeat(Duration::ZERO));
    let result = Supervisor::start(tree, SupervisorOptions::new(scratch.path()));
    assert!(
        matches!(result, Err(StartError::ZeroHeartbeat(_))),
        "{:?}",
        result.err()
    );
}

#[test]
fn supervisors_nested_deeper_than_the_limit_are_rejected_with_the_limit_in_the_error() {
    let scratch = Scratch::new("too-deep");
    let nest = |depth: usize| {
        (1..depth).rev().fold(
            SupervisorSpec::new("s0", Strategy::OneForOne),
            |inner, level| {
                SupervisorSpec::new(format!("s{level}"), Strategy::OneForOne).child(inner)
            },
        )
    };
    let error = Supervisor::start(nest(MAX_DEPTH + 1), SupervisorOptions::new(scratch.path()))
        .expect_err("too deep");
    assert!(matches!(error, StartError::TooDeep(_)), "{error:?}");
    assert!(
        error.to_string().contains(&MAX_DEPTH.to_string()),
        "{error}"
    );
    let handle = Supervisor::start(nest(MAX_DEPTH), SupervisorOptions::new(scratch.path()))
        .expect("exactly the limit starts");
    handle.shutdown();
}

#[test]
fn durations_that_would_overflow_a_deadline_or_disable_intensity_are_rejected() {
    let scratch = Scratch::new("durations");
    let huge = Duration::from_secs(u64::MAX);
    let trees = [
        SupervisorSpec::new("root", Strategy::OneForOne).intensity(3, Duration::ZERO),
        SupervisorSpec::new("root", Strategy::OneForOne).intensity(3, huge),
        SupervisorSpec::new("root", Strategy::OneForOne).child(sh("a", "exit 0").heartbeat(huge)),
        SupervisorSpec::new("root", Strategy::OneForOne)
            .child(sh("a", "exit 0").shutdown_timeout(huge)),
        SupervisorSpec::new("root", Strategy::OneForOne).child(sh("a", "exit 0").backoff(
            Backoff {
                initial: huge,
                ..Backoff::default()
            },
        )),
    ];
    for tree in trees {
        let result = Supervisor::start(tree, SupervisorOptions::new(scratch.path()));
        assert!(
            matches!(result, Err(StartError::OutOfRange { .. })),
            "{:?}",
            result.err()
        );
    }
}

#[test]
fn unstartable_child_fails_the_start_and_stops_its_started_siblings() {
    let scratch = Scratch::new("unstartable");
    let recorder = Arc::new(Recorder::default());
    let marker = format!("FLOTILLA_TEST_MARKER={}", scratch.path().display());
    let tree = SupervisorSpec::new("root", Strategy::OneForOne)
        .child(sh("first", "exec sleep 30").env("FLOTILLA_TEST_MARKER", scratch.path()))
        .child(WorkerSpec::new("missing", scratch.file("no-such-program")));
    let options = SupervisorOptions::new(scratch.file("logs")).hooks(recorder.clone());
    let result = Supervisor::start(tree, options);
    let Err(StartError::Spawn { child, reason }) = &result else {
        panic!("{:?}", result.err())
    };
    assert_eq!(child, "missing");
    assert!(reason.contains("no-such-program"), "{reason}");
    let calls = recorder.calls.lock().unwrap().clone();
    let expected = [
        "before first".to_owned(),
        "before missing".to_owned(),
        format!("after missing: could not be started: {reason}"),
        "after first: stopped by the supervisor".to_owned(),
    ];
    assert_eq!(calls, expected);
    assert_eq!(
        children_with_env(&marker),
        Vec::<u32>::new(),
        "the started sibling was left running"
    );
}

/// This process's children (zombies included) with `variable` (`KEY=value`) in their
/// environment.
fn children_with_env(variable: &str) -> Vec<u32> {
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    entries
        .filter_map(|entry| entry.ok()?.file_name().to_str()?.parse::<u32>().ok())
        .filter(|&pid| process_exists(pid))
        .filter(|pid| {
            std::fs::read(format!("/proc/{pid}/environ")).is_ok_and(|environ| {
                environ
                    .split(|&byte| byte == 0)
                    .any(|entry| entry == variable.as_bytes())
            })
        })
        .collect()
}

#[derive(Default)]
struct Recorder {
    calls: Mutex<Vec<String>>,
}

impl ChildHooks for Recorder {
    fn before_start(&self, child: &str) {
        self.calls.lock().unwrap().push(format!("before {child}"));
    }

    fn after_exit(&self, child: &str, exit: &ExitReason) {
        self.calls
            .lock()
            .unwrap()
            .push(format!("after {child}: {exit}"));
    }
}

#[test]
fn hooks_run_before_every_spawn_and_after_every_reap() {
    let scratch = Scratch::new("hooks");
    let recorder = Arc::new(Recorder::default());
    let tree = SupervisorSpec::new("root", Strategy::OneForOne).child(sh("actor", "exec sleep 30"));
    let options = SupervisorOptions::new(scratch.file("logs")).hooks(recorder.clone());
    let handle = Supervisor::start(tree, options).expect("start");
    let events = handle.events();
    let first = pid(&handle, "actor");

    handle.kill("actor").expect("kill");
    next_event(&events, "restart", |event| is_restart_of(event, "actor"));
    handle.shutdown();
    assert!(!process_exists(first));
    assert_eq!(
        *recorder.calls.lock().unwrap(),
        [
            "before actor",
            "after actor: killed by SIGKILL",
            "before actor",
            "after actor: stopped by the supervisor"
        ]
    );
}

#[test]
fn status_serializes_with_names_states_pids_and_restart_types() {
    let scratch = Scratch::new("json");
    let tree =
        SupervisorSpec::new("root", Strategy::OneForOne).child(sh("worker", "exec sleep 30"));
    let handle = start(tree, &scratch);
    let worker_pid = pid(&handle, "worker");
    let json = serde_json::to_value(handle.status()).expect("serialize");
    let worker = &json["nodes"][1];
    assert_eq!(worker["name"], "worker");
    assert_eq!(worker["path"], "root/worker");
    assert_eq!(worker["parent"], "root");
    assert_eq!(worker["kind"], "worker");
    assert_eq!(worker["state"], "running");
    assert_eq!(worker["pid"], worker_pid);
    assert_eq!(worker["restarts"], 0);
    assert_eq!(worker["restart_type"], "permanent");
    assert!(worker["uptime_s"].is_f64());
    handle.kill("worker").expect("kill");
    wait_until("restarted", || restarts(&handle, "worker") == 1);
    let json = serde_json::to_value(handle.status()).expect("serialize");
    assert_eq!(json["nodes"][1]["last_exit"], "killed by SIGKILL");
    assert_eq!(
        json["nodes"][1]["last_exit_reason"],
        serde_json::json!({ "signaled": 9 })
    );
    handle.shutdown();
}
