//! Supervision of real actor processes through the CLI: `flotilla up`, `status`, `kill`, `down`.

mod support;

use std::time::{Duration, Instant};

use support::{process_exists, Tree};

const SECS: fn(u64) -> Duration = Duration::from_secs;

const TICKER: &str = "[[child]]\nname = \"ticker\"\nactor = \"ticker\"\nargs = [\"--period-ms\", \"20\"]\nheartbeat_ms = 2000\n";

#[test]
fn killed_actors_come_back_per_their_restart_type() {
    let tree = Tree::up(
        "rtype",
        "[[child]]\nname = \"perm\"\nactor = \"ticker\"\nrestart = \"permanent\"\n\
         [[child]]\nname = \"trans\"\nactor = \"exit-clean\"\nargs = [\"--after-ms\", \"600000\"]\nrestart = \"transient\"\n\
         [[child]]\nname = \"temp\"\nactor = \"exit-clean\"\nargs = [\"--after-ms\", \"600000\"]\nrestart = \"temporary\"\n",
    );
    tree.wait_for(SECS(20), "all three running", |t| {
        ["perm", "trans", "temp"]
            .iter()
            .all(|n| t.actor(n)["state"] == "running")
    });
    let old: Vec<u64> = ["perm", "trans", "temp"]
        .iter()
        .map(|n| tree.kill(n))
        .collect();
    tree.wait_for(SECS(20), "permanent and transient restarted", |t| {
        t.restarts("perm") == 1 && t.restarts("trans") == 1
    });
    assert_ne!(tree.pid("perm"), Some(old[0]));
    assert_ne!(tree.pid("trans"), Some(old[1]));
    let temp = tree.actor("temp");
    assert_eq!(
        temp["restarts"], 0,
        "a temporary child is never restarted: {temp}"
    );
    assert_eq!(temp["pid"], serde_json::Value::Null);
    assert!(
        temp["last_exit"]
            .as_str()
            .unwrap_or_default()
            .contains("SIGKILL"),
        "{temp}"
    );
}

#[test]
fn transient_actor_that_exits_cleanly_is_not_restarted() {
    let tree = Tree::up("clean", "[[child]]\nname = \"done\"\nactor = \"exit-clean\"\nargs = [\"--after-ms\", \"100\"]\nrestart = \"transient\"\n");
    tree.wait_for(SECS(20), "clean exit", |t| {
        t.actor("done")["state"] == "exited"
    });
    std::thread::sleep(Duration::from_millis(500));
    assert_eq!(tree.restarts("done"), 0);
    assert_eq!(tree.actor("done")["last_exit"], "exit code 0");
}

#[test]
fn killed_publisher_is_replaced_and_its_subscriber_sees_the_new_one() {
    let tree = Tree::up("pubkill", &format!("{TICKER}[[child]]\nname = \"listener\"\nactor = \"listener\"\nargs = [\"--log-every\", \"1\"]\n"));
    let first = tree.pid("ticker").expect("ticker runs");
    tree.wait_for(SECS(20), "listener receives ticks", |t| {
        t.log("listener").contains(&format!("pid={first}"))
    });
    let listener_pid = tree.pid("listener");
    tree.kill("ticker");
    tree.wait_for(SECS(20), "replacement ticker", |t| {
        t.pid("ticker").is_some_and(|p| p != first)
    });
    let second = tree.pid("ticker").expect("replacement runs");
    tree.wait_for(SECS(20), "listener receives the replacement's ticks", |t| {
        t.log("listener")
            .contains(&format!("new publisher pid={second}"))
    });
    assert_eq!(
        tree.pid("listener"),
        listener_pid,
        "the subscriber kept running through the publisher's death"
    );
    assert_eq!(tree.restarts("listener"), 0);
}

#[test]
fn hung_actor_is_killed_by_its_heartbeat_deadline_and_restarted() {
    let tree = Tree::up(
        "hang",
        "[[child]]\nname = \"hanger\"\nactor = \"hang-after-init\"\nargs = [\"--after-ms\", \"300\"]\nheartbeat_ms = 500\n",
    );
    tree.wait_for(SECS(30), "heartbeat restart", |t| t.restarts("hanger") >= 1);
    let reason = tree.actor("hanger")["last_exit"]
        .as_str()
        .unwrap_or_default()
        .to_owned();
    assert!(
        reason.contains("heartbeat"),
        "last exit should name the heartbeat: {reason}"
    );
}

#[test]
fn sigterm_ignoring_actor_is_killed_after_its_shutdown_timeout() {
    let mut tree = Tree::up(
        "stubborn",
        "[[child]]\nname = \"stubborn\"\nactor = \"ignore-sigterm\"\nshutdown_ms = 1500\n",
    );
    tree.wait_for(SECS(20), "stubborn running", |t| {
        t.actor("stubborn")["state"] == "running"
    });
    let pid = tree.pid("stubborn").expect("pid");
    std::thread::sleep(Duration::from_millis(300));
    let start = Instant::now();
    let (ok, _, stderr) = tree.cli(&["down"]);
    assert!(ok, "down: {stderr}");
    assert_eq!(
        tree.wait_exit(SECS(20)),
        Some(0),
        "up exits cleanly after down"
    );
    let took = start.elapsed();
    assert!(
        took >= Duration::from_millis(1400),
        "SIGKILL came only after the 1.5 s timeout (took {took:?})"
    );
    assert!(!process_exists(pid), "the stubborn actor is gone");
}

#[test]
fn crash_loop_beyond_restart_intensity_stops_the_tree_and_fails_up() {
    let mut tree = Tree::up(
        "intensity",
        "[root]\nmax_restarts = 2\nwithin_s = 30\n\
         [[child]]\nname = \"looper\"\nactor = \"crash-loop\"\nargs = [\"--after-ms\", \"50\"]\nbackoff = { initial_ms = 10, max_ms = 50, reset_after_ms = 10000 }\n",
    );
    let code = tree.wait_exit(SECS(30));
    assert_eq!(
        code,
        Some(1),
        "up fails when the root gives up; stderr:\n{}",
        tree.up_stderr()
    );
    assert!(
        tree.up_stderr().contains("looper"),
        "the failure names the child: {}",
        tree.up_stderr()
    );
}

#[test]
fn nested_supervisor_failure_escalates_and_one_for_all_restarts_siblings() {
    let tree = Tree::up(
        "nested",
        &format!(
            "[root]\nstrategy = \"one_for_all\"\nmax_restarts = 5\nwithin_s = 60\n{TICKER}\
             [[child]]\nname = \"inner\"\nsupervisor = {{ max_restarts = 1, within_s = 60 }}\n\
             [[child]]\nname = \"looper\"\nparent = \"inner\"\nactor = \"crash-loop\"\nargs = [\"--after-ms\", \"100\"]\nbackoff = {{ initial_ms = 10, max_ms = 20, reset_after_ms = 60000 }}\n"
        ),
    );
    let first = tree.pid("ticker");
    // The inner supervisor gives up after its second restart, fails to the root, and the root's
    // one_for_all strategy restarts the ticker beside it.
    tree.wait_for(SECS(30), "ticker restarted by the escalation", |t| {
        t.restarts("ticker") >= 1
    });
    assert_ne!(tree.pid("ticker"), first);
}

#[test]
fn backoff_delays_grow_with_repeated_failures() {
    let tree = Tree::up(
        "backoff",
        "[root]\nmax_restarts = 100\nwithin_s = 60\n\
         [[child]]\nname = \"looper\"\nactor = \"crash-loop\"\nargs = [\"--after-ms\", \"1\"]\nbackoff = { initial_ms = 100, max_ms = 1600, reset_after_ms = 60000 }\n",
    );
    let mut seen = Vec::new();
    let start = Instant::now();
    while seen.len() < 6 && start.elapsed() < SECS(40) {
        let restarts = tree.restarts("looper");
        if seen.last().map(|(r, _)| *r) != Some(restarts) {
            seen.push((restarts, start.elapsed()));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(seen.len() >= 6, "restarts seen: {seen:?}");
    let gaps: Vec<Duration> = seen.windows(2).map(|w| w[1].1 - w[0].1).collect();
    // Delays 0, 100, 200, 400, 800 ms (plus process start-up): the later gaps must be longer.
    assert!(gaps[gaps.len() - 1] > gaps[0] * 2, "gaps grow: {gaps:?}");
    assert!(
        gaps[gaps.len() - 1] >= Duration::from_millis(700),
        "the backoff reached hundreds of ms: {gaps:?}"
    );
}

#[test]
fn down_racing_a_restart_leaves_no_orphan_process() {
    let mut tree = Tree::up(
        "race",
        "[root]\nmax_restarts = 1000\nwithin_s = 60\n\
         [[child]]\nname = \"looper\"\nactor = \"crash-loop\"\nargs = [\"--after-ms\", \"5\"]\nbackoff = { initial_ms = 1, max_ms = 5, reset_after_ms = 60000 }\n\
         [[child]]\nname = \"ticker\"\nactor = \"ticker\"\n",
    );
    let mut pids = Vec::new();
    let start = Instant::now();
    while start.elapsed() < Duration::from_millis(1500) {
        pids.extend(tree.pid("looper"));
        pids.extend(tree.pid("ticker"));
    }
    let (ok, _, stderr) = tree.cli(&["down"]);
    assert!(ok, "down: {stderr}");
    assert_eq!(tree.wait_exit(SECS(20)), Some(0));
    pids.sort();
    pids.dedup();
    assert!(
        pids.len() > 2,
        "the looper restarted while we watched: {pids:?}"
    );
    let alive: Vec<_> = pids.iter().filter(|p| process_exists(**p)).collect();
    assert!(alive.is_empty(), "orphans after down: {alive:?}");
}

#[test]
fn malformed_manifest_error_names_file_line_and_field() {
    let dir = std::env::temp_dir().join(support::unique("badmanifest"));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    std::fs::write(
        &path,
        "host = \"h\"\n[[child]]\nname = \"a\"\nactor = \"ticker\"\nrestart = \"sometimes\"\n",
    )
    .unwrap();
    let out = std::process::Command::new(support::FLOTILLA)
        .arg("up")
        .arg(&path)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("bad.toml:5: toml:"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    std::fs::write(
        &path,
        "host = \"h\"\n[[child]]\nname = \"a\"\nactor = \"warp-drive\"\n",
    )
    .unwrap();
    let out = std::process::Command::new(support::FLOTILLA)
        .arg("up")
        .arg(&path)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("unknown actor kind \"warp-drive\""),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn shipped_manifests_are_valid() {
    let deploy = support::deploy_dir();
    for name in ["demo.toml", "central.toml", "boat.toml", "camera.toml"] {
        let out = std::process::Command::new(support::FLOTILLA)
            .args(["up", "--check"])
            .arg(deploy.join(name))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn demo_tree_children_are_restarted_after_kill_per_their_restart_type() {
    let demo = std::fs::read_to_string(support::deploy_dir().join("demo.toml")).unwrap();
    let body: String = demo
        .lines()
        .filter(|l| !l.starts_with("host") && !l.starts_with("prefix"))
        .collect::<Vec<_>>()
        .join("\n");
    let tree = Tree::up("demo", &body);
    tree.wait_for(SECS(20), "demo running", |t| {
        ["ticker", "listener", "crasher", "stubborn", "oneshot"]
            .iter()
            .all(|n| t.actor(n)["state"] == "running")
    });
    for name in ["ticker", "listener", "stubborn", "crasher"] {
        let before = tree.restarts(name);
        tree.kill(name);
        tree.wait_for(SECS(20), &format!("{name} restarted"), |t| {
            t.restarts(name) > before && t.actor(name)["state"] == "running"
        });
    }
    tree.kill("oneshot");
    std::thread::sleep(Duration::from_millis(500));
    assert_eq!(tree.restarts("oneshot"), 0, "temporary: never restarted");
    tree.wait_for(SECS(20), "finisher's clean exit", |t| {
        t.actor("finisher")["state"] == "exited"
    });
    std::thread::sleep(Duration::from_millis(500));
    assert_eq!(
        tree.restarts("finisher"),
        0,
        "transient with a clean exit stays down"
    );
}
