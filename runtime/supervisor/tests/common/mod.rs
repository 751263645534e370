//! Helpers shared by the supervisor's integration tests: shell children, scratch directories,
//! bounded waits and process probes.
#![allow(dead_code)] // each test binary uses a different subset

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use flotilla_supervisor::{
    Backoff, NodeState, Supervisor, SupervisorEvent, SupervisorHandle, SupervisorOptions,
    SupervisorSpec, WorkerSpec,
};

pub const MS: Duration = Duration::from_millis(1);
/// The longest any condition in these tests may take on a loaded machine.
pub const PATIENCE: Duration = Duration::from_secs(10);

/// A worker running `script` with `/bin/sh -c`, stopping within 1 s, backing off briefly.
pub fn sh(name: &str, script: &str) -> WorkerSpec {
    WorkerSpec::new(name, "/bin/sh")
        .args(["-c", script])
        .shutdown_timeout(Duration::from_secs(1))
        .backoff(Backoff {
            initial: 20 * MS,
            max: 100 * MS,
            reset_after: Duration::from_secs(10),
        })
}

/// A directory removed when dropped.
pub struct Scratch(PathBuf);

impl Scratch {
    pub fn new(test: &str) -> Scratch {
        static COUNTER: AtomicU32 = AtomicU32::new(0);
        let unique = COUNTER.fetch_add(1, Ordering::Relaxed);
        let path = std::env::temp_dir().join(format!(
            "flotilla-supervisor-{test}-{}-{unique}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir_all(&path).expect("create scratch dir");
        Scratch(path)
    }

    pub fn path(&self) -> &Path {
        &self.0
    }

    pub fn file(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    pub fn read(&self, name: &str) -> String {
        std::fs::read_to_string(self.file(name)).unwrap_or_default()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

pub fn start(spec: SupervisorSpec, scratch: &Scratch) -> SupervisorHandle {
    Supervisor::start(spec, SupervisorOptions::new(scratch.file("logs"))).expect("start tree")
}

/// Polls `condition` until it holds; panics with `what` after [`PATIENCE`].
pub fn wait_until(what: &str, mut condition: impl FnMut() -> bool) {
    let deadline = Instant::now() + PATIENCE;
    while !condition() {
        assert!(Instant::now() < deadline, "timed out waiting until {what}");
        std::thread::sleep(10 * MS);
    }
}

pub fn wait_state(handle: &SupervisorHandle, name: &str, state: NodeState) {
    wait_until(&format!("`{name}` is {state:?}"), || {
        handle
            .status()
            .node(name)
            .is_some_and(|node| node.state == state)
    });
}

pub fn pid(handle: &SupervisorHandle, name: &str) -> u32 {
    handle
        .status()
        .node(name)
        .and_then(|node| node.pid)
        .unwrap_or_else(|| panic!("`{name}` has no pid"))
}

pub fn restarts(handle: &SupervisorHandle, name: &str) -> u32 {
    handle.status().node(name).map_or(0, |node| node.restarts)
}

/// The next event matching `wanted`, skipping others; panics after [`PATIENCE`].
pub fn next_event(
    events: &Receiver<SupervisorEvent>,
    what: &str,
    wanted: impl Fn(&SupervisorEvent) -> bool,
) -> SupervisorEvent {
    let deadline = Instant::now() + PATIENCE;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match events.recv_timeout(left) {
            Ok(event) if wanted(&event) => return event,
            Ok(_) => {}
            Err(error) => panic!("no event {what}: {error}"),
        }
    }
}

/// Whether this test process has a child with this pid, zombies (not yet reaped) included.
/// Checking the parent keeps an unrelated process that reused the pid from counting.
pub fn process_exists(pid: u32) -> bool {
    let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
        return false;
    };
    // After the `(comm)` field: state, then the parent's pid.
    let after_comm = stat.rsplit_once(')').map_or("", |(_, rest)| rest);
    after_comm.split_whitespace().nth(1) == Some(std::process::id().to_string().as_str())
}

pub fn is_restart_of(event: &SupervisorEvent, child: &str) -> bool {
    matches!(event, SupervisorEvent::Restarted { name, .. } if name == child)
}

pub fn is_exit_of(event: &SupervisorEvent, child: &str) -> bool {
    matches!(event, SupervisorEvent::Exited { name, .. } if name == child)
}
