//! Restart intensity, escalation through nested supervisors, and backoff.

mod common;

use std::time::Duration;

use common::*;
use flotilla_supervisor::{
    Backoff, ExitReason, NodeState, Strategy, SupervisorEvent, SupervisorSpec, TreeFailure,
};

#[test]
fn intensity_exceeded_in_nested_supervisor_escalates_to_parent() {
    let scratch = Scratch::new("escalate");
    // Fails on its first two runs (late enough for the test to subscribe), then stays up.
    let fails_twice = r#"n=$(cat "$DIR/runs" 2>/dev/null || echo 0); echo $((n + 1)) > "$DIR/runs"; [ "$n" -ge 2 ] && exec sleep 30; sleep 0.2; exit 3"#;
    let tree = SupervisorSpec::new("root", Strategy::OneForOne)
        .intensity(5, Duration::from_secs(30))
        .child(sh("steady", "exec sleep 30"))
        .child(
            SupervisorSpec::new("inner", Strategy::OneForOne)
                .intensity(1, Duration::from_secs(30))
                .child(sh("peer", "exec sleep 30"))
                .child(sh("crashy", fails_twice).env("DIR", scratch.path())),
        );
    let handle = start(tree, &scratch);
    let events = handle.events();
    let steady = pid(&handle, "steady");
    // `peer` may already have been restarted by the time we look; its pids come from events.
    let give_up = next_event(&events, "inner gives up", |event| {
        matches!(event, SupervisorEvent::GaveUp(_))
    });
    let SupervisorEvent::GaveUp(give_up) = give_up else {
        unreachable!()
    };
    assert_eq!(
        (
            give_up.supervisor.as_str(),
            give_up.child.as_str(),
            give_up.restarts
        ),
        ("inner", "crashy", 2)
    );
    let peer_stop = next_event(&events, "peer stopped", |event| is_exit_of(event, "peer"));
    assert!(
        matches!(
            peer_stop,
            SupervisorEvent::Exited {
                reason: ExitReason::Shutdown,
                ..
            }
        ),
        "{peer_stop:?}"
    );
    next_event(&events, "peer started by the restarted inner", |event| {
        is_restart_of(event, "peer")
    });
    wait_until("crashy's third run is up", || {
        scratch.read("runs").trim() == "3"
    });

    let status = handle.status();
    let inner = status.node("inner").expect("inner");
    assert_eq!((inner.state, inner.restarts), (NodeState::Running, 1));
    assert!(
        matches!(
            inner.last_exit_reason,
            Some(ExitReason::IntensityExceeded(_))
        ),
        "{inner:?}"
    );
    assert_eq!(
        status.node("steady").and_then(|node| node.pid),
        Some(steady),
        "the parent's other child is untouched"
    );
    assert_eq!(
        status.node("root").map(|node| node.state),
        Some(NodeState::Running)
    );
    assert_eq!(
        status.node("crashy").map(|node| node.state),
        Some(NodeState::Running)
    );
    handle.shutdown();
}

#[test]
fn root_intensity_exceeded_stops_tree_and_wait_fails() {
    let scratch = Scratch::new("root-gives-up");
    let tree = SupervisorSpec::new("root", Strategy::OneForOne)
        .intensity(2, Duration::from_secs(30))
        .child(sh("bystander", "exec sleep 30"))
        .child(sh("crashy", "exit 3"));
    let handle = start(tree, &scratch);
    let bystander = pid(&handle, "bystander");

    let outcome = handle.wait_timeout(PATIENCE).expect("the tree gives up");
    let Err(TreeFailure::IntensityExceeded(give_up)) = &outcome else {
        panic!("{outcome:?}")
    };
    assert_eq!(
        (
            give_up.supervisor.as_str(),
            give_up.child.as_str(),
            give_up.restarts
        ),
        ("root", "crashy", 3)
    );
    assert!(give_up.elapsed <= give_up.within);
    let message = outcome.unwrap_err().to_string();
    assert!(
        message.contains("`crashy`") && message.contains("3 restarts"),
        "{message}"
    );

    assert!(
        !process_exists(bystander),
        "the bystander was not stopped and reaped"
    );
    let status = handle.status();
    let states: Vec<_> = status
        .nodes
        .iter()
        .map(|node| (node.name.as_str(), node.state))
        .collect();
    assert_eq!(
        states,
        [
            ("root", NodeState::Failed),
            ("bystander", NodeState::Stopped),
            ("crashy", NodeState::Failed)
        ]
    );
    assert_eq!(
        handle.kill("bystander"),
        Err(flotilla_supervisor::ControlError::TreeDown)
    );
}

#[test]
fn backoff_doubles_with_repeated_failures_and_is_capped() {
    let scratch = Scratch::new("backoff");
    let backoff = Backoff {
        initial: 200 * MS,
        max: 800 * MS,
        reset_after: Duration::from_secs(30),
    };
    // Each run appends its start time (ns) and fails at once.
    let crash = r#"date +%s%N >> "$DIR/starts"; exit 3"#;
    let tree = SupervisorSpec::new("root", Strategy::OneForOne)
        .intensity(20, Duration::from_secs(60))
        .child(
            sh("crashy", crash)
                .env("DIR", scratch.path())
                .backoff(backoff),
        );
    let handle = start(tree, &scratch);

    wait_until("six runs", || scratch.read("starts").lines().count() >= 6);
    handle.shutdown();
    let starts: Vec<u128> = scratch
        .read("starts")
        .lines()
        .map(|line| line.trim().parse().expect("ns"))
        .collect();
    let gaps: Vec<Duration> = starts
        .windows(2)
        .map(|pair| Duration::from_nanos((pair[1] - pair[0]) as u64))
        .take(5)
        .collect();
    // Delays 0, 200, 400, 800, 800 ms; each gap adds one short run and one spawn.
    assert!(gaps[0] < 200 * MS, "first restart is immediate: {gaps:?}");
    for (gap, least) in gaps.iter().zip([0, 200, 400, 800, 800]).skip(1) {
        assert!(
            *gap >= least * MS,
            "gap {gap:?} shorter than {least} ms: {gaps:?}"
        );
    }
    assert!(
        gaps[4] < 1600 * MS,
        "the delay stays capped at 800 ms: {gaps:?}"
    );
}
