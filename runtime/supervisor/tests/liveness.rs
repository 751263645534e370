//! Heartbeat deadlines, graceful and forced stops, and the no-orphan guarantee.

mod common;

use std::collections::BTreeSet;
use std::time::{Duration, Instant};

use common::*;
use flotilla_supervisor::{
    ExitReason, NodeState, RestartType, Strategy, SupervisorEvent, SupervisorSpec,
};

const BEATING: &str = r#"while :; do printf x >&"$FLOTILLA_HEARTBEAT_FD"; sleep 0.05; done"#;

#[test]
fn hung_child_is_killed_by_heartbeat_deadline_and_restarted() {
    let scratch = Scratch::new("heartbeat");
    // Beats for about a quarter second, then hangs.
    let hangs = r#"i=0; while [ $i -lt 5 ]; do printf x >&"$FLOTILLA_HEARTBEAT_FD"; sleep 0.05; i=$((i + 1)); done; exec sleep 30"#;
    let deadline = 400 * MS;
    let tree = SupervisorSpec::new("root", Strategy::OneForOne)
        .intensity(10, Duration::from_secs(30))
        .child(sh("healthy", BEATING).heartbeat(deadline))
        .child(sh("hangs", hangs).heartbeat(deadline));
    let handle = start(tree, &scratch);
    let events = handle.events();
    let started = Instant::now();
    let hung = pid(&handle, "hangs");

    let exit = next_event(&events, "heartbeat kill", |event| {
        is_exit_of(event, "hangs")
    });
    assert!(
        matches!(&exit, SupervisorEvent::Exited { pid: Some(pid), reason: ExitReason::HeartbeatTimeout, .. } if *pid == hung),
        "{exit:?}"
    );
    // 5 beats 50 ms apart, then the full deadline.
    assert!(
        started.elapsed() >= deadline,
        "killed after only {:?}",
        started.elapsed()
    );
    next_event(&events, "restart after the heartbeat kill", |event| {
        is_restart_of(event, "hangs")
    });
    assert!(!process_exists(hung));

    std::thread::sleep(deadline * 2);
    let healthy = handle.status().node("healthy").cloned().expect("healthy");
    assert_eq!(
        (healthy.state, healthy.restarts),
        (NodeState::Running, 0),
        "a beating child is left alone"
    );
    handle.shutdown();
}

#[test]
fn sigterm_ignoring_child_is_killed_after_shutdown_timeout() {
    let scratch = Scratch::new("stubborn");
    let timeout = 500 * MS;
    let stubborn = "trap '' TERM; echo ready; while :; do sleep 0.05; done";
    let tree = SupervisorSpec::new("root", Strategy::OneForOne)
        .child(sh("polite", "exec sleep 30"))
        .child(sh("stubborn", stubborn).shutdown_timeout(timeout));
    let handle = start(tree, &scratch);
    let events = handle.events();
    wait_until("the trap is set", || {
        handle
            .log_tail("stubborn", 1)
            .is_ok_and(|lines| lines == ["ready"])
    });
    let stubborn_pid = pid(&handle, "stubborn");

    let asked = Instant::now();
    handle.shutdown();
    let took = asked.elapsed();
    assert!(took >= timeout, "shutdown returned after {took:?}");
    assert!(
        took < timeout + Duration::from_secs(5),
        "shutdown took {took:?}"
    );
    assert!(!process_exists(stubborn_pid));

    let reasons: Vec<(String, ExitReason)> = events
        .iter()
        .filter_map(|event| match event {
            SupervisorEvent::Exited { name, reason, .. } => Some((name, reason)),
            _ => None,
        })
        .collect();
    assert_eq!(
        reasons,
        [
            (
                "stubborn".to_owned(),
                ExitReason::KilledAfterShutdownTimeout
            ),
            ("polite".to_owned(), ExitReason::Shutdown)
        ]
    );
}

#[test]
fn shutdown_stops_children_in_reverse_start_order() {
    let scratch = Scratch::new("order");
    let child = |name: &str| {
        let script = format!(
            r#"trap 'echo {name} >> "$DIR/order"; exit 0' TERM; echo ready; while :; do sleep 0.05; done"#
        );
        sh(name, &script).env("DIR", scratch.path())
    };
    let tree = SupervisorSpec::new("root", Strategy::OneForOne)
        .child(child("a"))
        .child(
            SupervisorSpec::new("inner", Strategy::RestForOne)
                .child(child("b"))
                .child(child("c")),
        )
        .child(child("d"));
    let handle = start(tree, &scratch);
    for name in ["a", "b", "c", "d"] {
        wait_until(&format!("{name} is ready"), || {
            handle
                .log_tail(name, 1)
                .is_ok_and(|lines| lines == ["ready"])
        });
    }
    handle.shutdown();
    assert_eq!(
        scratch.read("order").lines().collect::<Vec<_>>(),
        ["d", "c", "b", "a"]
    );
    assert_eq!(handle.wait(), Ok(()));
    assert!(handle
        .status()
        .nodes
        .iter()
        .all(|node| node.state == NodeState::Stopped && node.pid.is_none()));
}

#[test]
fn shutdown_racing_a_restart_leaves_no_orphan_process() {
    let scratch = Scratch::new("race");
    // Shut down at different moments of restarts in flight: right after a kill (the exit not
    // yet reaped), during a one-for-all group's sibling stop, during backoff, mid-spawn.
    for (round, pause) in [0, 1, 3, 10, 30, 60].into_iter().enumerate() {
        let tree = SupervisorSpec::new("root", Strategy::OneForOne)
            .intensity(1000, Duration::from_secs(60))
            .child(sh("looping", "exit 3"))
            .child(
                SupervisorSpec::new("group", Strategy::OneForAll)
                    .intensity(1000, Duration::from_secs(60))
                    .child(sh("first", "exec sleep 30"))
                    .child(sh(
                        "slow-to-stop",
                        "trap 'sleep 0.1; exit 0' TERM; while :; do sleep 0.02; done",
                    ))
                    .child(sh("last", "exec sleep 30")),
            )
            .child(sh("victim", "exec sleep 30").restart(RestartType::Transient));
        let handle = start(tree, &scratch);
        let events = handle.events();
        let initial: Vec<u32> = handle
            .status()
            .nodes
            .iter()
            .filter_map(|node| node.pid)
            .collect();
        std::thread::sleep(50 * MS);
        let _ = handle.kill("last");
        let _ = handle.kill("victim");
        std::thread::sleep(pause * MS);
        handle.shutdown();

        // Pids spawned before the subscription are known from the first status only.
        let mut spawned = BTreeSet::new();
        let mut reaped = BTreeSet::new();
        for event in events.iter() {
            match event {
                SupervisorEvent::Started { pid, .. } | SupervisorEvent::Restarted { pid, .. } => {
                    spawned.insert(pid);
                }
                SupervisorEvent::Exited { pid: Some(pid), .. } => {
                    reaped.insert(pid);
                }
                _ => {}
            }
        }
        assert!(
            spawned.is_subset(&reaped),
            "round {round}: spawned {spawned:?}, reaped {reaped:?}"
        );
        let alive: Vec<u32> = initial
            .iter()
            .chain(&spawned)
            .copied()
            .filter(|&pid| process_exists(pid))
            .collect();
        assert!(
            alive.is_empty(),
            "round {round} ({pause} ms): processes left behind: {alive:?}"
        );
        assert!(
            handle.status().nodes.iter().all(|node| node.pid.is_none()),
            "round {round}"
        );
    }
}

#[test]
fn idle_tree_blocks_in_poll_instead_of_spinning() {
    let scratch = Scratch::new("idle");
    let tree = SupervisorSpec::new("idle", Strategy::OneForOne)
        .child(sh("sleeper", "exec sleep 30"))
        .child(sh("beating", BEATING).heartbeat(Duration::from_secs(1)))
        .child(
            sh("backing-off", "exit 3").backoff(flotilla_supervisor::Backoff {
                initial: Duration::from_secs(5),
                max: Duration::from_secs(5),
                reset_after: Duration::from_secs(60),
            }),
        );
    let handle = start(tree, &scratch);
    wait_state(&handle, "backing-off", NodeState::Backoff);
    let ticks = || supervisor_thread_cpu_ticks("supervisor idle");
    let before = ticks();
    std::thread::sleep(Duration::from_secs(1));
    let used = ticks() - before;
    // A spinning loop burns up to 100 ticks a second (over 15 even on a loaded machine);
    // waking for 20 heartbeats a second costs well under one.
    assert!(
        used <= 2,
        "the idle supervisor thread used {used} clock ticks in one second"
    );
    handle.shutdown();
}

/// User plus system time, in clock ticks, of this process's thread named `name`.
fn supervisor_thread_cpu_ticks(name: &str) -> u64 {
    let tasks = std::fs::read_dir("/proc/self/task").expect("task list");
    for task in tasks.flatten() {
        let path = task.path();
        if std::fs::read_to_string(path.join("comm")).is_ok_and(|comm| comm.trim_end() == name) {
            let stat = std::fs::read_to_string(path.join("stat")).expect("thread stat");
            let fields: Vec<&str> = stat
                .rsplit_once(')')
                .expect("comm field")
                .1
                .split_whitespace()
                .collect();
            // utime and stime are fields 14 and 15 of stat(5); `fields` starts at field 3.
            return fields[11].parse::<u64>().expect("utime")
                + fields[12].parse::<u64>().expect("stime");
        }
    }
    panic!("no thread named {name}");
}
