//! Captured output: the log file, the in-memory tail and followers.

mod common;

use std::time::Duration;

use common::*;
use flotilla_supervisor::{Strategy, Supervisor, SupervisorOptions, SupervisorSpec};

#[test]
fn log_lines_reach_file_and_ring_buffer() {
    let scratch = Scratch::new("logs");
    let chatty = "for word in one two three four five; do echo $word; done; echo to-stderr >&2; exec sleep 30";
    let tree = SupervisorSpec::new("root", Strategy::OneForOne).child(sh("chatty", chatty));
    let options = SupervisorOptions::new(scratch.file("logs")).ring_lines(4);
    let handle = Supervisor::start(tree, options).expect("start");

    wait_until("stderr is captured", || {
        handle
            .log_tail("chatty", 10)
            .is_ok_and(|lines| lines.last().map(String::as_str) == Some("to-stderr"))
    });
    let run = ["one", "two", "three", "four", "five", "to-stderr"];
    assert_eq!(
        handle.log_tail("chatty", 10),
        Ok(run[2..].iter().map(|line| line.to_string()).collect())
    );
    assert_eq!(
        handle.log_tail("chatty", 1),
        Ok(vec!["to-stderr".to_owned()])
    );
    let file = scratch.file("logs").join("chatty.log");
    assert_eq!(
        std::fs::read_to_string(&file)
            .expect("log file")
            .lines()
            .collect::<Vec<_>>(),
        run
    );

    // A follower gets the backlog, then the replacement's output; the file keeps appending.
    let follower = handle.follow_logs("chatty", 1).expect("follow");
    handle.restart("chatty").expect("restart");
    let followed: Vec<String> = (0..7)
        .map(|_| follower.recv_timeout(PATIENCE).expect("followed line"))
        .collect();
    assert_eq!(
        followed,
        ["to-stderr"]
            .iter()
            .chain(&run)
            .copied()
            .collect::<Vec<_>>()
    );
    wait_until("the second run is in the file", || {
        std::fs::read_to_string(&file).is_ok_and(|text| text.lines().count() == 2 * run.len())
    });

    handle.shutdown();
    assert!(
        follower.recv_timeout(Duration::from_secs(1)).is_err(),
        "following ends with the tree"
    );
}

#[test]
fn logs_of_unknown_or_supervisor_nodes_are_errors() {
    use flotilla_supervisor::ControlError;
    let scratch = Scratch::new("log-errors");
    let tree =
        SupervisorSpec::new("root", Strategy::OneForOne).child(sh("worker", "exec sleep 30"));
    let handle = start(tree, &scratch);
    assert_eq!(
        handle.log_tail("nobody", 5),
        Err(ControlError::UnknownNode("nobody".into()))
    );
    assert_eq!(
        handle.log_tail("root", 5),
        Err(ControlError::NotAWorker("root".into()))
    );
    assert_eq!(
        handle.kill("root"),
        Err(ControlError::NotAWorker("root".into()))
    );
    assert_eq!(
        handle.restart("root"),
        Err(ControlError::Root("root".into()))
    );
    handle.shutdown();
}
