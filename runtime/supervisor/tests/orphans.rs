//! No child outlives a crashed supervisor process. In its own test binary: it makes the test
//! process a child subreaper, so that the orphaned child comes back to it to be examined.

mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::*;
use flotilla_supervisor::{Strategy, SupervisorSpec};
use rustix::process::{kill_process, waitpid, Pid, Signal, WaitOptions};

const HELPER: &str = "FLOTILLA_SUPERVISOR_TEST_HELPER_DIR";
const TEST: &str = "children_are_killed_when_their_supervisor_process_dies";

#[test]
fn children_are_killed_when_their_supervisor_process_dies() {
    if let Some(dir) = std::env::var_os(HELPER) {
        run_supervisor_until_killed(dir.into());
    }
    let scratch = Scratch::new("orphans");
    rustix::process::set_child_subreaper(Some(rustix::process::getpid()))
        .expect("become a child subreaper");
    let mut supervisor_process = Command::new(std::env::current_exe().expect("test binary"))
        .args([TEST, "--exact", "--nocapture"])
        .env(HELPER, scratch.path())
        .stdout(Stdio::null())
        .spawn()
        .expect("start the supervisor process");
    wait_until("the supervised child wrote its pid", || {
        scratch.read("pid").ends_with('\n')
    });
    let child: i32 = scratch.read("pid").trim().parse().expect("pid");
    let child = Pid::from_raw(child).expect("a child's pid is not 0");

    supervisor_process
        .kill()
        .expect("kill the supervisor process");
    supervisor_process
        .wait()
        .expect("reap the supervisor process");

    // The orphan is now ours (we are its subreaper); it must have died of SIGKILL.
    let deadline = Instant::now() + PATIENCE;
    let status = loop {
        match waitpid(Some(child), WaitOptions::NOHANG) {
            Ok(Some((_, status))) => break status,
            Ok(None) => {}
            Err(error) => panic!("child {child} was never handed to this process: {error}"),
        }
        if Instant::now() > deadline {
            // The pid is still this process's unreaped child, so it names no stranger.
            let _ = kill_process(child, Signal::KILL);
            let _ = waitpid(Some(child), WaitOptions::empty());
            panic!("child {child} outlived its supervisor");
        }
        std::thread::sleep(10 * MS);
    };
    assert_eq!(
        status.terminating_signal(),
        Some(Signal::KILL.as_raw()),
        "wait status {:#x}",
        status.as_raw()
    );
}

/// The helper side: a tree whose child records its pid, kept up until this process is killed.
fn run_supervisor_until_killed(dir: std::path::PathBuf) -> ! {
    let scratch_log = dir.join("logs");
    let tree = SupervisorSpec::new("root", Strategy::OneForOne).child(
        sh(
            "sleeper",
            r#"echo $$ > "$DIR/pid.tmp" && mv "$DIR/pid.tmp" "$DIR/pid"; exec sleep 30"#,
        )
        .env("DIR", &dir),
    );
    let _handle = flotilla_supervisor::Supervisor::start(
        tree,
        flotilla_supervisor::SupervisorOptions::new(scratch_log),
    )
    .expect("start tree");
    loop {
        std::thread::sleep(Duration::from_secs(60));
    }
}
