//! The local hardening reproductions, each run against the real binary: every one now gets a
//! clear error or refusal, never a panic.

mod support;

use std::io::{Read, Write};
use std::os::unix::fs::PermissionsExt;
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use support::{unique, Tree, FLOTILLA};

const SECS: fn(u64) -> Duration = Duration::from_secs;

const TICKER: &str = "[[child]]\nname = \"ticker\"\nactor = \"ticker\"\nargs = [\"--period-ms\", \"20\"]\nheartbeat_ms = 2000\n";

fn scratch(stem: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(unique(stem));
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn flotilla(args: &[&str], run_dir: &Path) -> Output {
    Command::new(FLOTILLA)
        .args(args)
        .env("FLOTILLA_RUN_DIR", run_dir)
        .output()
        .expect("flotilla runs")
}

/// Asserts `out` failed with `needle` in its stderr and did not panic.
fn refused(out: &Output, needle: &str) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        !out.status.success(),
        "expected a refusal containing {needle:?}; stderr:\n{stderr}"
    );
    assert!(stderr.contains(needle), "expected {needle:?} in:\n{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    stderr
}

fn write_manifest(dir: &Path, host: &str, body: &str) -> PathBuf {
    let path = dir.join(format!("{host}.toml"));
    std::fs::write(
        &path,
        format!("host = \"{host}\"\nprefix = \"{host}\"\n{body}"),
    )
    .expect("manifest");
    path
}

#[test]
fn a_second_up_of_a_running_manifest_is_refused_before_it_starts_anything() {
    let tree = Tree::up("twice", TICKER);
    let pid = tree.pid("ticker").expect("ticker runs");
    let started = Instant::now();
    let out = Command::new(FLOTILLA)
        .arg("up")
        .arg(&tree.manifest)
        .env("FLOTILLA_RUN_DIR", &tree.dir)
        .output()
        .expect("runs");
    let stderr = refused(&out, "already running");
    assert!(
        !String::from_utf8_lossy(&out.stdout).contains("up:"),
        "no tree was reported started: {stderr}"
    );
    assert!(
        started.elapsed() < SECS(10),
        "refused at once, not after a start"
    );
    // The first tree is untouched: same ticker, no restart, and its socket still answers.
    assert_eq!(tree.pid("ticker"), Some(pid));
    assert_eq!(tree.restarts("ticker"), 0);
    tree.wait_for(SECS(20), "the first tree's ticker logs", |t| {
        t.log("ticker").lines().count() > 0
    });
}

#[test]
fn non_finite_or_negative_within_s_is_refused_by_check_and_by_up() {
    let dir = scratch("within");
    for within in ["inf", "nan", "-10", "0"] {
        let manifest = write_manifest(
            &dir,
            "within",
            &format!("[root]\nwithin_s = {within}\n{TICKER}"),
        );
        for args in [vec!["up", "--check"], vec!["up"]] {
            let mut args: Vec<&str> = args;
            let path = manifest.to_string_lossy().into_owned();
            args.push(&path);
            refused(&flotilla(&args, &dir), "within_s");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bridge_naming_other_limits_than_its_topics_declaration_is_refused_by_check_and_by_up() {
    let dir = scratch("limits");
    // The fleet's plans are declared with command limits; a gateway opening them as state
    // would fail against every other process at run time. Left out, the declared ones are used.
    let manifest = write_manifest(
        &dir,
        "limits",
        &format!("{TICKER}[[bridge]]\ntopic = \"flotilla/fleet/plans\"\ndirection = \"out\"\nlimits = \"state\"\n"),
    );
    for args in [vec!["up", "--check"], vec!["up"]] {
        let mut args: Vec<&str> = args;
        let path = manifest.to_string_lossy().into_owned();
        args.push(&path);
        let stderr = refused(&flotilla(&args, &dir), "bridge.limits");
        assert!(stderr.contains("\"commands\""), "{stderr}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn thousands_of_nested_supervisors_are_an_error_naming_the_limit() {
    let dir = scratch("nested");
    let mut body = String::new();
    for level in 1..5_000 {
        let parent = if level == 1 {
            "root".to_owned()
        } else {
            format!("s{}", level - 1)
        };
        body.push_str(&format!(
            "[[child]]\nname = \"s{level}\"\nparent = \"{parent}\"\nsupervisor = {{}}\n"
        ));
    }
    let manifest = write_manifest(&dir, "nested", &body);
    let out = flotilla(&["up", "--check", &manifest.to_string_lossy()], &dir);
    refused(&out, "at most 32 levels");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sim_numbers_that_used_to_panic_or_livelock_are_refused_with_their_range() {
    let dir = scratch("simnumbers");
    for (args, range) in [
        (vec!["--chaos", "kill-every=1e300"], "[0.01, 86400]"),
        (vec!["--chaos", "kill-every=1e-300"], "[0.01, 86400]"),
        (vec!["--timeout", "1e300"], "[0.001, 604800]"),
        (vec!["--timeout", "inf"], "[0.001, 604800]"),
        (vec!["--speed", "1e9"], "[0.01, 100]"),
        (vec!["--speed", "nan"], "[0.01, 100]"),
        (vec!["--sim-seconds=-1"], "[0.001, 604800]"),
    ] {
        let out_dir = dir.join("out");
        let mut all = vec!["sim"];
        all.extend(&args);
        all.extend(["--out", out_dir.to_str().expect("utf-8")]);
        let out = flotilla(&all, &dir);
        refused(&out, range);
        assert!(
            !out_dir.join("manifests").exists(),
            "{args:?}: refused before any fleet started"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bench_ipc_payload_sizes_outside_their_range_are_refused_before_anything_is_measured() {
    let dir = scratch("ipcpayload");
    for (args, needle) in [
        (
            vec!["--payload", "64,4"],
            "a payload must be 16 to 67108864 bytes",
        ),
        (
            vec!["--payload", "99999999999"],
            "a payload must be 16 to 67108864 bytes",
        ),
        (vec!["--payload", "many"], "invalid value"),
        (vec!["--busy-wait"], "--payload"),
    ] {
        let mut all = vec!["bench", "ipc"];
        all.extend(&args);
        let out = flotilla(&all, &dir);
        let stderr = refused(&out, needle);
        assert!(
            out.stdout.is_empty(),
            "{args:?}: nothing measured, yet it printed {:?} ({stderr})",
            String::from_utf8_lossy(&out.stdout)
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn plan_and_assign_of_an_endless_file_stop_at_the_size_limit() {
    let dir = scratch("endless");
    refused(&flotilla(&["plan", "/dev/zero"], &dir), "larger than");
    refused(
        &flotilla(
            &[
                "assign",
                "--costs",
                "/dev/zero",
                "--n",
                "2",
                "--objective",
                "sum",
            ],
            &dir,
        ),
        "larger than",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_cost_file_with_nan_is_refused_naming_the_cell() {
    let dir = scratch("nancost");
    let costs = dir.join("costs.bin");
    let values = [1.0f64, f64::NAN, 3.0, 4.0];
    std::fs::write(
        &costs,
        values
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect::<Vec<u8>>(),
    )
    .expect("costs");
    let out = flotilla(
        &[
            "assign",
            "--costs",
            &costs.to_string_lossy(),
            "--n",
            "2",
            "--objective",
            "sum",
        ],
        &dir,
    );
    refused(&out, "row 0, column 1");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_planted_symlink_for_an_actor_log_is_refused_and_its_target_untouched() {
    let dir = scratch("loglink");
    let host = unique("loglink");
    let logs = dir.join(&host).join("logs");
    std::fs::create_dir_all(&logs).expect("logs dir");
    let victim = dir.join("victim");
    std::fs::write(&victim, "precious\n").expect("victim");
    std::os::unix::fs::symlink(&victim, logs.join("ticker.log")).expect("planted link");
    let manifest = write_manifest(&dir, &host, TICKER);
    refused(
        &flotilla(&["up", &manifest.to_string_lossy()], &dir),
        "symbolic link",
    );
    assert_eq!(
        std::fs::read_to_string(&victim).expect("victim"),
        "precious\n"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The part about a directory that is not ours needs root (to give a directory to another
/// user): without root the test fails, saying so, rather than passing without it.
#[test]
fn a_run_directory_others_may_write_or_that_is_a_link_or_not_ours_is_refused() {
    let base = scratch("rundir");
    let manifest = write_manifest(&base, &unique("rundir"), TICKER);
    let manifest = manifest.to_string_lossy().into_owned();
    let open = base.join("open");
    std::fs::create_dir(&open).expect("dir");
    std::fs::set_permissions(&open, std::fs::Permissions::from_mode(0o777)).expect("chmod");
    refused(&flotilla(&["up", &manifest], &open), "others may write");
    let link = base.join("link");
    let real = base.join("real");
    std::fs::create_dir(&real).expect("dir");
    std::os::unix::fs::symlink(&real, &link).expect("link");
    refused(&flotilla(&["up", &manifest], &link), "symbolic link");
    if !rustix::process::geteuid().is_root() {
        let _ = std::fs::remove_dir_all(&base);
        panic!("needs root: chown of a run directory to another user (run the tests as root, as CI does)");
    }
    let theirs = base.join("theirs");
    std::fs::create_dir(&theirs).expect("dir");
    std::os::unix::fs::chown(&theirs, Some(4242), Some(4242)).expect("chown");
    refused(
        &flotilla(&["up", &manifest], &theirs),
        "belongs to uid 4242",
    );
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn the_control_socket_is_0600_under_umask_000() {
    let dir = scratch("umask");
    let host = unique("umask");
    let manifest = write_manifest(&dir, &host, TICKER);
    let script = format!("umask 000; exec {FLOTILLA} up {}", manifest.display());
    let mut up = Command::new("sh")
        .arg("-c")
        .arg(script)
        .env("FLOTILLA_RUN_DIR", &dir)
        .spawn()
        .expect("up");
    let socket = dir.join(format!("{host}.sock"));
    let start = Instant::now();
    while UnixStream::connect(&socket).is_err() {
        assert!(start.elapsed() < SECS(20), "no control socket");
        std::thread::sleep(Duration::from_millis(50));
    }
    let mode = std::fs::symlink_metadata(&socket)
        .expect("socket")
        .permissions()
        .mode()
        & 0o777;
    let down = flotilla(&["down", "--host", &host], &dir);
    let _ = up.wait();
    assert_eq!(mode, 0o600, "socket mode {mode:o}");
    assert!(
        down.status.success(),
        "{}",
        String::from_utf8_lossy(&down.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn socket(tree: &Tree) -> PathBuf {
    tree.dir.join(format!("{}.sock", tree.host))
}

/// Everything the server sends until it closes the connection.
fn read_all(stream: &mut UnixStream) -> String {
    stream.set_read_timeout(Some(SECS(30))).expect("timeout");
    let mut text = String::new();
    let _ = stream.read_to_string(&mut text);
    text
}

#[test]
fn an_overlong_request_line_gets_an_error_and_the_connection_closed() {
    let tree = Tree::up("longline", TICKER);
    let mut stream = UnixStream::connect(socket(&tree)).expect("connect");
    // Written from another thread: the server stops reading at the limit.
    let mut writer = stream.try_clone().expect("clone");
    let feeder = std::thread::spawn(move || {
        let chunk = vec![b'x'; 64 * 1024];
        for _ in 0..16 {
            if writer.write_all(&chunk).is_err() {
                break;
            }
        }
    });
    let reply = read_all(&mut stream);
    assert!(reply.contains("request longer than 65536 bytes"), "{reply}");
    drop(stream);
    let _ = feeder.join();
    assert!(tree.try_status().is_some(), "the server still answers");
}

#[test]
fn idle_connections_time_out_and_excess_ones_are_refused_not_threaded() {
    let tree = Tree::up("connections", TICKER);
    let idle: Vec<UnixStream> = (0..32)
        .map(|_| UnixStream::connect(socket(&tree)).expect("connect"))
        .collect();
    // Let the accept loop admit all of them before the one too many.
    std::thread::sleep(Duration::from_millis(300));
    let mut excess = UnixStream::connect(socket(&tree)).expect("connect");
    let reply = read_all(&mut excess);
    assert!(
        reply.contains("too many control connections (at most 32)"),
        "{reply}"
    );
    // The idle ones are told off after the request timeout and closed.
    let mut first = idle.into_iter().next().expect("one");
    let reply = read_all(&mut first);
    assert!(reply.contains("no complete request within 5 s"), "{reply}");
    tree.wait_for(SECS(20), "the server answers again", |t| {
        t.try_status().is_some()
    });
}

#[test]
fn down_of_a_host_leaves_the_iceoryx2_files_of_a_host_whose_prefix_it_begins() {
    let short = format!("pa{}", std::process::id());
    let body = format!("{TICKER}[[child]]\nname = \"listener\"\nactor = \"listener\"\nargs = [\"--log-every\", \"1\"]\n");
    let long = Tree::up_named(&format!("{short}_x"), &body);
    let mut victim = Tree::up_named(&short, &body);
    long.wait_for(SECS(20), "listener receives", |t| {
        t.log("listener").contains("new publisher")
    });
    let (ok, _, stderr) = victim.cli(&["down"]);
    assert!(ok, "{stderr}");
    assert_eq!(victim.wait_exit(SECS(20)), Some(0));
    let before = long.log("listener").matches("new publisher").count();
    let (ok, _, stderr) = long.cli(&["restart", "listener"]);
    assert!(ok, "{stderr}");
    long.wait_for(
        SECS(20),
        "the restarted listener receives the running ticker",
        |t| t.log("listener").matches("new publisher").count() > before,
    );
}

#[test]
fn a_logs_follower_that_never_reads_is_disconnected_not_buffered() {
    let tree = Tree::up(
        "follower",
        "[[child]]\nname = \"ticker\"\nactor = \"ticker\"\nargs = [\"--period-ms\", \"1\"]\n\
         [[child]]\nname = \"listener\"\nactor = \"listener\"\nargs = [\"--log-every\", \"1\"]\n",
    );
    tree.wait_for(SECS(20), "the listener logs ticks", |t| {
        t.log("listener").lines().count() > 100
    });
    let mut stalled = UnixStream::connect(socket(&tree)).expect("connect");
    stalled
        .write_all(b"{\"request\":\"follow\",\"actor\":\"listener\",\"lines\":0}\n")
        .expect("request");
    // Thousands of lines arrive meanwhile: more than the socket and the follower's queue hold.
    std::thread::sleep(SECS(9));
    stalled.set_read_timeout(Some(SECS(20))).expect("timeout");
    let mut taken = Vec::new();
    let ended = stalled.read_to_end(&mut taken);
    assert!(
        ended.is_ok(),
        "the server closed the stalled follower's connection: {ended:?}"
    );
    assert!(
        taken.len() < 8 * 1024 * 1024,
        "what was held for it is bounded: {} bytes",
        taken.len()
    );
    assert!(tree.try_status().is_some(), "the tree still answers");
}
