//! The fleet over an emulated network (`flotilla sim --network netns`): every host in its own
//! network namespace behind the userspace WiFi emulator, real zenoh over it. Needs root, as CI
//! runs; without it every test here fails, saying so.

mod support;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

fn require_root() {
    // SAFETY: geteuid has no preconditions and cannot fail.
    let root = unsafe { libc::geteuid() } == 0;
    assert!(
        root,
        "--network netns creates network namespaces and TUN devices: run the tests as root (CI does)"
    );
}

/// A `flotilla sim` process, killed (with its process group's trees) if the test ends first.
struct Sim {
    child: Option<Child>,
    out: PathBuf,
}

impl Sim {
    fn start(args: &[&str], out: &Path) -> Sim {
        // Progress goes to a file: a pipe nobody reads until the end would fill and stop the run.
        std::fs::create_dir_all(out).expect("results folder");
        let stderr = std::fs::File::create(out.join("stderr.txt")).expect("stderr file");
        let child = Command::new(support::FLOTILLA)
            .arg("sim")
            .args(args)
            .arg("--json")
            .arg("--out")
            .arg(out)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(stderr)
            .spawn()
            .expect("flotilla sim starts");
        Sim {
            child: Some(child),
            out: out.to_owned(),
        }
    }

    fn stderr(&self) -> String {
        std::fs::read_to_string(self.out.join("stderr.txt")).unwrap_or_default()
    }

    fn pid(&self) -> u32 {
        self.child.as_ref().map_or(0, Child::id)
    }

    /// Waits up to `limit` for the run to end: its exit code, summary and stderr.
    fn finish(mut self, limit: Duration) -> (Option<i32>, Value, String) {
        let mut child = self.child.take().expect("running");
        let started = Instant::now();
        while child.try_wait().expect("wait").is_none() {
            if started.elapsed() > limit {
                stop(&mut child);
                panic!(
                    "sim ran longer than {limit:?}; stderr:\n{}",
                    support::tail(&self.stderr())
                );
            }
            std::thread::sleep(Duration::from_millis(200));
        }
        let output = child.wait_with_output().expect("output");
        let stdout = String::from_utf8_lossy(&output.stdout);
        let stderr = self.stderr();
        let summary = stdout
            .lines()
            .last()
            .and_then(|line| serde_json::from_str(line).ok())
            .unwrap_or(Value::Null);
        (output.status.code(), summary, stderr)
    }
}

/// SIGTERM, so the run removes its namespaces and shared memory, then SIGKILL after 30 s.
fn stop(child: &mut Child) {
    // SAFETY: kill with the pid of a child this test spawned and has not reaped.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let asked = Instant::now();
    while asked.elapsed() < Duration::from_secs(30) {
        if !matches!(child.try_wait(), Ok(None)) {
            return;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let _ = child.kill();
    let _ = child.wait();
}

impl Drop for Sim {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            stop(&mut child);
        }
        let _ = std::fs::remove_dir_all(&self.out);
    }
}

/// The names in `dir` that `keep` accepts; none when `dir` cannot be read.
fn names_in(dir: &str, keep: impl Fn(&str) -> bool) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|name| keep(name))
                .collect()
        })
        .unwrap_or_default()
}

/// The network namespaces a sim of process `pid` made that still exist.
fn namespaces_of(pid: u32) -> Vec<String> {
    let stem = format!("flsim{pid}x");
    names_in("/run/netns", |name| name.starts_with(&stem))
}

/// Shared-memory files of the hosts of a sim of process `pid` that still exist.
fn shm_of(pid: u32) -> Vec<String> {
    let stem = format!("sim{pid}");
    names_in("/dev/shm", |name| name.contains(&stem))
}

fn assert_cleaned_up(pid: u32) {
    assert_eq!(
        namespaces_of(pid),
        Vec::<String>::new(),
        "namespaces removed"
    );
    assert_eq!(shm_of(pid), Vec::<String>::new(), "shared memory removed");
}

fn out(stem: &str) -> PathBuf {
    std::env::temp_dir().join(support::unique(stem))
}

/// The island over `link`, with `extra` options: its summary once it has assembled, each site
/// filled once, its traffic through the emulated links, and nothing left behind.
fn island_over(link: &str, extra: &[&str], limit_s: u64) -> Value {
    let limit = limit_s.to_string();
    let mut args = vec!["--network", "netns", "--link", link, "--timeout", &limit];
    args.extend_from_slice(extra);
    let sim = Sim::start(&args, &out("net-island-"));
    let pid = sim.pid();
    let (code, summary, stderr) = sim.finish(Duration::from_secs(limit_s + 60));
    assert_eq!(code, Some(0), "{summary}\n{}", support::tail(&stderr));
    support::assert_assembled_with_each_site_filled_once(&summary, 6);
    assert_eq!(summary["network"], "netns", "{summary}");
    assert_eq!(summary["link"], link, "{summary}");
    // The boats' traffic crossed the emulated links and lost some of it there.
    let stats = summary["link_stats"].as_array().expect("link_stats");
    assert_eq!(stats.len(), 7, "central and six boat hosts: {summary}");
    for boat in &stats[1..] {
        assert!(boat["up"]["bytes"].as_u64().unwrap_or(0) > 10_000, "{boat}");
        assert!(
            boat["down"]["bytes"].as_u64().unwrap_or(0) > 10_000,
            "{boat}"
        );
    }
    assert!(summary["pose_age_p99_s"].is_number(), "{summary}");
    assert_cleaned_up(pid);
    summary
}

#[test]
fn the_island_of_six_assembles_over_emulated_wifi() {
    require_root();
    let _turn = support::one_fleet_at_a_time();
    // Free running, as a 2-core machine's load changes little here; lock step below.
    let summary = island_over("wifi", &["--speed", "4"], 240);
    for boat in &summary["link_stats"].as_array().expect("link_stats")[1..] {
        assert!(
            boat["up"]["lost"].as_u64().unwrap_or(0) > 0,
            "lost some: {boat}"
        );
    }
}

/// In lock step every round waits for TCP to recover what the link lost (a lone lost segment
/// costs Linux 200 ms by default, 20 ms as the hosts are tuned), so the island takes some 135 s
/// of pool time at about x0.5 here, 4.5 minutes of wall time:
/// `cargo test -p flotilla --test network -- --ignored`.
#[test]
#[ignore = "lock step over wifi takes about 4.5 minutes in debug: run with -- --ignored"]
fn the_island_of_six_assembles_over_emulated_wifi_in_lock_step() {
    require_root();
    let _turn = support::one_fleet_at_a_time();
    let summary = island_over("wifi", &["--lockstep", "--speed", "8"], 900);
    assert_eq!(summary["repeatable"], true, "{summary}");
}

#[test]
fn a_boat_partitioned_mid_assembly_stops_its_jets_rejoins_and_the_island_completes() {
    require_root();
    let _turn = support::one_fleet_at_a_time();
    let out = out("net-partition-");
    // Boat 5 docks last (near 150 s of pool time); from about 25 s it follows its plans, so at
    // 40 s it is on its way or waiting for its site.
    let sim = Sim::start(
        &[
            "--network",
            "netns",
            "--link",
            "lan",
            "--fault",
            "partition=boat:5@40+15",
            "--speed",
            "4",
            "--timeout",
            "420",
        ],
        &out,
    );
    let pid = sim.pid();
    let boat_log = out
        .join("logs")
        .join(format!("sim{pid}b5"))
        .join("boat.log");
    let mut log = String::new();
    let limit = Duration::from_secs(480);
    let started = Instant::now();
    // The boat's log is read before the run's results are removed.
    let (code, summary, stderr) = {
        let mut sim = sim;
        let child = sim.child.as_mut().expect("running");
        while child.try_wait().expect("wait").is_none() && started.elapsed() < limit {
            std::thread::sleep(Duration::from_millis(500));
            if let Ok(text) = std::fs::read_to_string(&boat_log) {
                log = text;
            }
        }
        sim.finish(Duration::from_secs(5))
    };
    assert_eq!(code, Some(0), "{summary}\n{}", support::tail(&stderr));
    support::assert_assembled_with_each_site_filled_once(&summary, 6);
    let fault = &summary["faults"][0];
    assert_eq!(fault["kind"], "partition", "{summary}");
    let began = fault["began_s"].as_f64().expect("it began");
    let ended = fault["ended_s"].as_f64().expect("it ended");
    assert!((ended - began - 15.0).abs() < 1.0, "{fault}");
    // While it heard nothing, the boat went from tracking to holding to jets off, as the
    // staleness rules say (poses: hold after 0.5 s, off after 2 s).
    let mode_at = |to: &str| {
        log.lines()
            .filter(|l| l.contains(" mode ") && l.contains(&format!("to={to}")))
            .filter_map(|l| {
                l.split("time_s=")
                    .nth(1)?
                    .split(' ')
                    .next()?
                    .parse::<f64>()
                    .ok()
            })
            .filter(|t| (began..ended + 1.0).contains(t))
            .collect::<Vec<f64>>()
    };
    let (held, off) = (mode_at("Hold"), mode_at("Off"));
    assert!(
        !held.is_empty() && !off.is_empty() && held[0] < off[0],
        "boat 5 held station, then stopped its jets while partitioned:\n{}",
        support::tail(&log)
    );
    // Poses stale for 2 s turn the jets off (the boat's time runs on between poses).
    assert!(off[0] - began < 4.0, "{off:?} after {began}");
    let cut = &summary["link_stats"][6]["down"]["cut"];
    assert!(cut.as_u64().unwrap_or(0) > 0, "{summary}");
    assert_cleaned_up(pid);
}

#[test]
fn a_one_way_partition_and_a_killed_router_are_survived() {
    require_root();
    let _turn = support::one_fleet_at_a_time();
    let sim = Sim::start(
        &[
            "--network",
            "netns",
            "--link",
            "lan",
            "--fault",
            "oneway=boat:2@40+10",
            "--fault",
            "kill-router@70",
            "--speed",
            "4",
            "--timeout",
            "240",
        ],
        &out("net-oneway-"),
    );
    let pid = sim.pid();
    let (code, summary, stderr) = sim.finish(Duration::from_secs(300));
    assert_eq!(code, Some(0), "{summary}\n{}", support::tail(&stderr));
    support::assert_assembled_with_each_site_filled_once(&summary, 6);
    let (oneway, kill) = (&summary["faults"][0], &summary["faults"][1]);
    assert_eq!(oneway["kind"], "oneway", "{summary}");
    assert!(oneway["ended_s"].is_number(), "{oneway}");
    // Only what boat 2's host sent was cut.
    let boat2 = &summary["link_stats"][3];
    assert!(boat2["up"]["cut"].as_u64().unwrap_or(0) > 0, "{boat2}");
    assert_eq!(boat2["down"]["cut"], 0, "{boat2}");
    assert_eq!(kill["kind"], "kill-router", "{summary}");
    let (began, ended) = (
        kill["began_wall_s"].as_f64().expect("the kill began"),
        kill["ended_wall_s"].as_f64().expect("the router came back"),
    );
    assert!(
        ended - began < 15.0,
        "restarted within {} s: {kill}",
        ended - began
    );
    assert_eq!(summary["restarts_by_actor"]["gateway"], 1, "{summary}");
    assert_cleaned_up(pid);
}

#[test]
fn an_interrupted_run_removes_its_namespaces() {
    require_root();
    let _turn = support::one_fleet_at_a_time();
    let sim = Sim::start(
        &["--network", "netns", "--boats", "2", "--timeout", "60"],
        &out("net-interrupt-"),
    );
    let pid = sim.pid();
    let started = Instant::now();
    while namespaces_of(pid).len() < 3 {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "namespaces made"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    std::thread::sleep(Duration::from_secs(3));
    // SAFETY: kill with a pid this test spawned and has not reaped.
    unsafe { libc::kill(pid as i32, libc::SIGINT) };
    let (code, _, stderr) = sim.finish(Duration::from_secs(60));
    assert_ne!(
        code,
        Some(0),
        "an interrupted run did not complete\n{}",
        support::tail(&stderr)
    );
    assert_cleaned_up(pid);
}

#[test]
fn bad_network_options_are_refused_before_anything_starts() {
    for (args, expected) in [
        (&["--link", "wifi"][..], "needs --network netns"),
        (
            &["--network", "netns", "--link", "wfi"][..],
            "unknown link profile",
        ),
        (
            &["--fault", "partition=boat:1@5+5"][..],
            "need --network netns",
        ),
        (
            &["--fault", "partition=boat:1@5"][..],
            "expected partition=HOST",
        ),
        (
            &["--network", "netns", "--fault", "partition=boat:9@5+5"][..],
            "the run has boats 0 to 5",
        ),
    ] {
        let dir = out("net-bad-");
        let output = Command::new(support::FLOTILLA)
            .arg("sim")
            .args(args)
            .arg("--out")
            .arg(&dir)
            .output()
            .expect("flotilla runs");
        let _ = std::fs::remove_dir_all(&dir);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!output.status.success(), "{args:?} refused");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
    }
}
