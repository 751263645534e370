//! Test harness: real `flotilla up` processes on generated manifests, each in a run directory
//! and iceoryx2 prefix of its own, stopped and cleaned up on drop.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use serde_json::Value;

pub const FLOTILLA: &str = env!("CARGO_BIN_EXE_flotilla");

/// A tree whose actors log often: the listener logs every tick it hears on the telemetry topic.
pub const CHATTY: &str = r#"
[root]
strategy = "one_for_one"
max_restarts = 5
within_s = 30

[[child]]
name = "ticker"
actor = "ticker"
args = ["--period-ms", "10"]
heartbeat_ms = 2000

[[child]]
name = "listener"
actor = "listener"
args = ["--log-every", "1"]
heartbeat_ms = 2000
"#;

/// The `deploy` folder of the checkout under test. Read when the test runs (cargo sets it then):
/// a build shared by several checkouts keeps the path of the one it was compiled in.
pub fn deploy_dir() -> PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .map_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")), PathBuf::from)
}

static NEXT: AtomicU32 = AtomicU32::new(0);

/// One simulated fleet at a time: two at once would not keep up on a 2-core machine.
static ONE_FLEET: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The last 4,000 bytes of `text` (a run's stderr), for assertion messages.
pub fn tail(text: &str) -> &str {
    let start = text.len().saturating_sub(4000);
    let start = (start..text.len())
        .find(|&i| text.is_char_boundary(i))
        .unwrap_or(text.len());
    &text[start..]
}

/// This test's turn to run a fleet, held until the guard drops.
pub fn one_fleet_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    ONE_FLEET
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The structure is complete and the journal shows each of its `sites` filled exactly once.
pub fn assert_assembled_with_each_site_filled_once(summary: &Value, sites: usize) {
    assert_eq!(summary["assembled"], true, "{summary}");
    assert_eq!(summary["filled"], sites, "{summary}");
    let fills = summary["journal_fills_per_site"]
        .as_array()
        .expect("per-site fills from the journal");
    assert!(
        fills.len() == sites && fills.iter().all(|n| n == 1),
        "each site filled exactly once: {summary}"
    );
}

/// What one `flotilla sim ... --json --out <out>` run gave.
pub struct SimRun {
    pub ok: bool,
    /// The exit code; `None` when a signal ended it.
    pub code: Option<i32>,
    /// The JSON summary on the last line of stdout.
    pub summary: Value,
    pub stderr: String,
}

/// Runs `flotilla sim` with `args`, `--json` and `--out out`, one fleet at a time.
pub fn sim(args: &[&str], out: &Path) -> SimRun {
    let _fleet = one_fleet_at_a_time();
    let run = Command::new(FLOTILLA)
        .arg("sim")
        .args(args)
        .arg("--json")
        .arg("--out")
        .arg(out)
        .stdin(Stdio::null())
        .output()
        .expect("flotilla sim runs");
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr).into_owned();
    let summary = stdout
        .lines()
        .last()
        .and_then(|line| serde_json::from_str(line).ok())
        .unwrap_or_else(|| {
            panic!("no JSON summary on the last line\nstdout:\n{stdout}\nstderr:\n{stderr}")
        });
    SimRun {
        ok: run.status.success(),
        code: run.status.code(),
        summary,
        stderr,
    }
}

/// The number at `key` of a JSON summary; panics naming the key and the summary if it is not one.
pub fn number(summary: &Value, key: &str) -> f64 {
    summary[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} is not a number in {summary}"))
}

/// A name unique to this test process and call, usable as host, prefix and file name.
pub fn unique(stem: &str) -> String {
    format!(
        "{stem}{}x{}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    )
}

/// A TCP port on loopback that nothing listens on right now.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

pub struct Tree {
    pub host: String,
    pub dir: PathBuf,
    pub manifest: PathBuf,
    up: Option<Child>,
}

impl Tree {
    /// Starts `flotilla up` on `body` (a manifest without `host` and `prefix`, which it adds).
    pub fn up(stem: &str, body: &str) -> Tree {
        Self::up_as(unique(stem), body)
    }

    /// [`Tree::up`] for a host of exactly this name (and prefix).
    pub fn up_named(host: &str, body: &str) -> Tree {
        Self::up_as(host.to_owned(), body)
    }

    /// Starts `flotilla up` on `body` as host `host` (which must be unique to the test run).
    pub fn up_as(host: String, body: &str) -> Tree {
        let dir = std::env::temp_dir().join(format!("flotilla-test-{host}"));
        std::fs::create_dir_all(&dir).expect("test dir");
        let manifest = dir.join(format!("{host}.toml"));
        std::fs::write(
            &manifest,
            format!("host = \"{host}\"\nprefix = \"{host}\"\n{body}"),
        )
        .expect("manifest");
        let up = Command::new(FLOTILLA)
            .arg("up")
            .arg(&manifest)
            .env("FLOTILLA_RUN_DIR", &dir)
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(dir.join("up.stderr")).expect("stderr file"))
            .spawn()
            .expect("flotilla up starts");
        let tree = Tree {
            host,
            dir,
            manifest,
            up: Some(up),
        };
        let socket = tree.dir.join(format!("{}.sock", tree.host));
        tree.wait_for(Duration::from_secs(20), "control socket", |t| {
            socket.exists() && t.try_status().is_some()
        });
        tree
    }

    /// Runs a CLI command against this tree and returns (success, stdout, stderr).
    pub fn cli(&self, args: &[&str]) -> (bool, String, String) {
        let out = Command::new(FLOTILLA)
            .args(args)
            .arg("--host")
            .arg(&self.host)
            .env("FLOTILLA_RUN_DIR", &self.dir)
            .output()
            .expect("flotilla runs");
        (
            out.status.success(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    }

    pub fn try_status(&self) -> Option<Value> {
        let (ok, stdout, _) = self.cli(&["status", "--json"]);
        ok.then(|| serde_json::from_str(stdout.trim()).ok())
            .flatten()
    }

    pub fn status(&self) -> Value {
        self.try_status().expect("status answers")
    }

    pub fn actor(&self, name: &str) -> Value {
        let status = self.status();
        status["actors"]
            .as_array()
            .and_then(|a| a.iter().find(|n| n["name"] == name).cloned())
            .unwrap_or(Value::Null)
    }

    pub fn pid(&self, name: &str) -> Option<u64> {
        self.actor(name)["pid"].as_u64()
    }

    pub fn restarts(&self, name: &str) -> u64 {
        self.actor(name)["restarts"].as_u64().unwrap_or(0)
    }

    pub fn kill(&self, name: &str) -> u64 {
        let (ok, stdout, stderr) = self.cli(&["kill", name]);
        assert!(ok, "kill {name}: {stderr}");
        stdout
            .split("pid ")
            .nth(1)
            .and_then(|s| s.split(')').next())
            .and_then(|p| p.parse().ok())
            .expect("kill prints the pid")
    }

    pub fn log(&self, actor: &str) -> String {
        std::fs::read_to_string(
            self.dir
                .join(&self.host)
                .join("logs")
                .join(format!("{actor}.log")),
        )
        .unwrap_or_default()
    }

    /// Polls `condition` every 50 ms until it holds; panics naming `what` after `timeout`.
    pub fn wait_for(
        &self,
        timeout: Duration,
        what: &str,
        mut condition: impl FnMut(&Tree) -> bool,
    ) {
        let start = Instant::now();
        while !condition(self) {
            assert!(
                start.elapsed() < timeout,
                "timed out after {timeout:?} waiting for {what}; up stderr:\n{}",
                self.up_stderr()
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    pub fn up_stderr(&self) -> String {
        std::fs::read_to_string(self.dir.join("up.stderr")).unwrap_or_default()
    }

    /// Waits for `flotilla up` to exit on its own and returns its exit code.
    pub fn wait_exit(&mut self, timeout: Duration) -> Option<i32> {
        let up = self.up.as_mut()?;
        let start = Instant::now();
        loop {
            if let Ok(Some(status)) = up.try_wait() {
                self.up = None;
                return status.code();
            }
            if start.elapsed() > timeout {
                return None;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for Tree {
    fn drop(&mut self) {
        if let Some(mut up) = self.up.take() {
            // The child is ours and not reaped yet, so its pid names no stranger.
            terminate(&up);
            let start = Instant::now();
            while up.try_wait().ok().flatten().is_none() {
                if start.elapsed() > Duration::from_secs(15) {
                    let _ = up.kill();
                    let _ = up.wait();
                    break;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
        }
        if let Ok(deployment) = flotilla_transports::Deployment::new(&self.host) {
            let _ = deployment.remove_files();
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Sends SIGTERM to `child`, which the caller spawned and has not reaped; errors (it is gone
/// already) are ignored, as `kill(2)`'s were.
/// A child process of the test's own, SIGKILLed and reaped when dropped unreaped, so a failed
/// assertion leaves nothing running.
pub struct KillOnDrop(pub Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        if let Ok(None) = self.0.try_wait() {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

pub fn terminate(child: &Child) {
    let pid = i32::try_from(child.id())
        .ok()
        .and_then(rustix::process::Pid::from_raw);
    if let Some(pid) = pid {
        let _ = rustix::process::kill_process(pid, rustix::process::Signal::TERM);
    }
}

/// Whether a process with this pid exists (and is not a zombie of ours).
pub fn process_exists(pid: u64) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => !stat
            .split(") ")
            .nth(1)
            .is_some_and(|rest| rest.starts_with('Z')),
        Err(_) => false,
    }
}

pub fn path_exists(path: &Path) -> bool {
    path.exists()
}
