//! No child outlives a crashed supervisor process. In its own test binary: it makes the test
//! process a child subreaper, so that the orphaned child comes back to it to be examined.

mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::*;
use flotilla_supervisor::{Strategy, SupervisorSpec};

const HELPER: &str = "FLOTILLA_SUPERVISOR_TEST_HELPER_DIR";
const TEST: &str = "children_are_killed_when_their_supervisor_process_dies";

#[test]
fn children_are_killed_when_their_supervisor_process_dies() {
    if let Some(dir) = std::env::var_os(HELPER) {
        run_supervisor_until_killed(dir.into());
    }
    let scratch = Scratch::new("orphans");
    // SAFETY: prctl(PR_SET_CHILD_SUBREAPER) only sets a flag on this process.
    assert_eq!(
        unsafe { libc::prctl(libc::PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) },
        0
    );
    let mut supervisor_process = Command::new(std::env::current_exe().expect("test binary"))
        .args([TEST, "--exact", "--nocapture"])
        .env(HELPER, scratch.path())
        .stdout(Stdio::null())
        .spawn()
        .expect("start the supervisor process");
    wait_until("the supervised child wrote its pid", || {
        scratch.read("pid").ends_with('\n')
    });
    let child: libc::pid_t = scratch.read("pid").trim().parse().expect("pid");

    supervisor_process
        .kill()
        .expect("kill the supervisor process");
    supervisor_process
        .wait()
        .expect("reap the supervisor process");

    // The orphan is now ours (we are its subreaper); it must have died of SIGKILL.
    let deadline = Instant::now() + PATIENCE;
    let mut status = 0;
    loop {
        // SAFETY: waitpid on a pid with a valid status pointer.
        let reaped = unsafe { libc::waitpid(child, &mut status, libc::WNOHANG) };
        if reaped == child {
            break;
        }
        assert!(
            reaped == 0,
            "child {child} was never handed to this process"
        );
        if Instant::now() > deadline {
            // SAFETY: the pid is still this process's unreaped child, so it names no stranger.
            unsafe {
                libc::kill(child, libc::SIGKILL);
                libc::waitpid(child, &mut status, 0);
            }
            panic!("child {child} outlived its supervisor");
        }
        std::thread::sleep(10 * MS);
    }
    assert!(
        libc::WIFSIGNALED(status) && libc::WTERMSIG(status) == libc::SIGKILL,
        "wait status {status:#x}"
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
