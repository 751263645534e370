//! Restart types and strategies, with real processes and real signals.

mod common;

use std::time::{Duration, Instant};

use common::*;
use flotilla_supervisor::{
    Backoff, ExitReason, NodeState, RestartType, Strategy, SupervisorEvent, SupervisorSpec,
};

const SLEEPER: &str = "exec sleep 30";

#[test]
fn killed_permanent_child_is_restarted_immediately_after_healthy_run() {
    let scratch = Scratch::new("healthy");
    let slow_backoff = Backoff {
        initial: Duration::from_secs(5),
        max: Duration::from_secs(5),
        reset_after: 300 * MS,
    };
    let tree = SupervisorSpec::new("root", Strategy::OneForOne)
        .child(sh("sleeper", SLEEPER).backoff(slow_backoff));
    let handle = start(tree, &scratch);
    let events = handle.events();
    let first = pid(&handle, "sleeper");
    std::thread::sleep(400 * MS); // longer than reset_after: a healthy run

    let killed_at = Instant::now();
    assert_eq!(handle.kill("sleeper"), Ok(first));
    let exit = next_event(&events, "exit of sleeper", |event| {
        is_exit_of(event, "sleeper")
    });
    assert!(
        matches!(&exit, SupervisorEvent::Exited { pid: Some(pid), reason: ExitReason::Signaled(libc::SIGKILL), .. } if *pid == first),
        "{exit:?}"
    );
    let restart = next_event(&events, "restart of sleeper", |event| {
        is_restart_of(event, "sleeper")
    });
    // Far below the 5 s backoff that a repeated failure would have waited.
    assert!(
        killed_at.elapsed() < Duration::from_secs(3),
        "restart took {:?}",
        killed_at.elapsed()
    );
    let SupervisorEvent::Restarted {
        pid: second,
        restarts: count,
        ..
    } = restart
    else {
        unreachable!()
    };
    assert_ne!(second, first);
    assert_eq!(count, 1);
    assert!(!process_exists(first), "the killed process was not reaped");
    assert_eq!(pid(&handle, "sleeper"), second);
    assert_eq!(restarts(&handle, "sleeper"), 1);
    handle.shutdown();
}

#[test]
fn transient_child_is_restarted_only_after_abnormal_exit() {
    let scratch = Scratch::new("transient");
    // Fails on its first run, exits cleanly on its second.
    let fails_once = r#"if [ -e "$DIR/ran" ]; then exit 0; fi; touch "$DIR/ran"; exit 3"#;
    let tree = SupervisorSpec::new("root", Strategy::OneForOne)
        .child(
            sh("flaky", fails_once)
                .restart(RestartType::Transient)
                .env("DIR", scratch.path()),
        )
        .child(sh("killed", SLEEPER).restart(RestartType::Transient));
    let handle = start(tree, &scratch);

    wait_state(&handle, "flaky", NodeState::Exited);
    let flaky = handle.status().node("flaky").cloned().expect("flaky");
    assert_eq!(flaky.restarts, 1);
    assert_eq!(flaky.last_exit_reason, Some(ExitReason::Exited(0)));

    let first = pid(&handle, "killed");
    handle.kill("killed").expect("kill");
    wait_until("the killed transient child runs again", || {
        handle
            .status()
            .node("killed")
            .is_some_and(|node| node.pid.is_some_and(|pid| pid != first))
    });

    std::thread::sleep(200 * MS);
    let status = handle.status();
    assert_eq!(
        status.node("flaky").map(|node| (node.state, node.restarts)),
        Some((NodeState::Exited, 1))
    );
    assert_eq!(status.node("killed").map(|node| node.restarts), Some(1));
    handle.shutdown();
}

#[test]
fn temporary_child_is_never_restarted() {
    let scratch = Scratch::new("temporary");
    let tree = SupervisorSpec::new("root", Strategy::OneForOne)
        .child(sh("crasher", "exit 3").restart(RestartType::Temporary))
        .child(sh("killed", SLEEPER).restart(RestartType::Temporary))
        .child(
            SupervisorSpec::new("group", Strategy::OneForAll)
                .child(sh("bystander", SLEEPER).restart(RestartType::Temporary))
                .child(sh("trigger", SLEEPER)),
        );
    let handle = start(tree, &scratch);
    let events = handle.events();

    wait_state(&handle, "crasher", NodeState::Exited);
    handle.kill("killed").expect("kill");
    wait_state(&handle, "killed", NodeState::Exited);
    // A sibling's failure stops a temporary child but does not bring it back.
    let trigger = pid(&handle, "trigger");
    handle.kill("trigger").expect("kill trigger");
    next_event(&events, "restart of trigger", |event| {
        is_restart_of(event, "trigger")
    });
    assert_ne!(pid(&handle, "trigger"), trigger);

    std::thread::sleep(200 * MS);
    let status = handle.status();
    for (name, state) in [
        ("crasher", NodeState::Exited),
        ("killed", NodeState::Exited),
        ("bystander", NodeState::Stopped),
    ] {
        let node = status.node(name).expect(name);
        assert_eq!(
            (node.state, node.restarts, node.pid),
            (state, 0, None),
            "{name}"
        );
    }
    handle.shutdown();
}

#[test]
fn one_for_all_restarts_every_sibling() {
    let scratch = Scratch::new("one-for-all");
    let tree = SupervisorSpec::new("root", Strategy::OneForAll)
        .child(sh("a", SLEEPER))
        .child(sh("b", SLEEPER))
        .child(sh("c", SLEEPER));
    let handle = start(tree, &scratch);
    let events = handle.events();
    let before: Vec<u32> = ["a", "b", "c"].map(|name| pid(&handle, name)).to_vec();

    handle.kill("b").expect("kill");
    let mut log = Vec::new();
    while log
        .iter()
        .filter(|event| matches!(event, SupervisorEvent::Restarted { .. }))
        .count()
        < 3
    {
        log.push(next_event(&events, "restarts of a, b and c", |_| true));
    }
    let summary: Vec<String> = log
        .iter()
        .map(|event| match event {
            SupervisorEvent::Exited { name, reason, .. } => format!("exit {name} {reason}"),
            SupervisorEvent::Restarted { name, .. } => format!("start {name}"),
            other => format!("{other:?}"),
        })
        .collect();
    assert_eq!(
        summary,
        [
            "exit b killed by SIGKILL",
            "exit c stopped by the supervisor",
            "exit a stopped by the supervisor",
            "start a",
            "start b",
            "start c"
        ],
        "siblings stop in reverse start order, then all start in start order"
    );
    let after: Vec<u32> = ["a", "b", "c"].map(|name| pid(&handle, name)).to_vec();
    for (old, new) in before.iter().zip(&after) {
        assert_ne!(old, new);
        assert!(!process_exists(*old));
    }
    assert_eq!(
        ["a", "b", "c"].map(|name| restarts(&handle, name)),
        [1, 1, 1]
    );
    handle.shutdown();
}

#[test]
fn rest_for_one_restarts_only_later_siblings() {
    let scratch = Scratch::new("rest-for-one");
    let tree = SupervisorSpec::new("root", Strategy::RestForOne)
        .child(sh("a", SLEEPER))
        .child(sh("b", SLEEPER))
        .child(sh("c", SLEEPER));
    let handle = start(tree, &scratch);
    let events = handle.events();
    let [a, b, c] = ["a", "b", "c"].map(|name| pid(&handle, name));

    handle.kill("b").expect("kill");
    next_event(&events, "exit of c", |event| is_exit_of(event, "c"));
    next_event(&events, "restart of b", |event| is_restart_of(event, "b"));
    next_event(&events, "restart of c", |event| is_restart_of(event, "c"));

    assert_eq!(pid(&handle, "a"), a, "an earlier sibling keeps running");
    assert_ne!(pid(&handle, "b"), b);
    assert_ne!(pid(&handle, "c"), c);
    assert_eq!(
        ["a", "b", "c"].map(|name| restarts(&handle, name)),
        [0, 1, 1]
    );
    handle.shutdown();
}

#[test]
fn operator_restart_counts_but_is_not_a_failure() {
    let scratch = Scratch::new("operator");
    // Intensity 0: any failure-driven restart would make the root give up.
    let tree = SupervisorSpec::new("root", Strategy::OneForOne)
        .intensity(0, Duration::from_secs(10))
        .child(sh("worker", SLEEPER));
    let handle = start(tree, &scratch);
    let events = handle.events();
    let first = pid(&handle, "worker");

    for round in 1..=3 {
        handle.restart("worker").expect("restart");
        let exit = next_event(&events, "exit of worker", |event| {
            is_exit_of(event, "worker")
        });
        assert!(
            matches!(
                exit,
                SupervisorEvent::Exited {
                    reason: ExitReason::Shutdown,
                    ..
                }
            ),
            "{exit:?}"
        );
        next_event(&events, "restart of worker", |event| {
            is_restart_of(event, "worker")
        });
        assert_eq!(restarts(&handle, "worker"), round);
    }
    assert_ne!(pid(&handle, "worker"), first);

    handle.stop_child("worker").expect("stop");
    wait_state(&handle, "worker", NodeState::Stopped);
    handle.restart("worker").expect("start again");
    wait_state(&handle, "worker", NodeState::Running);
    assert_eq!(handle.wait_timeout(100 * MS), None, "the tree is still up");
    handle.shutdown();
    assert_eq!(handle.wait(), Ok(()));
}
