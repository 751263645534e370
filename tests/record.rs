//! Recording: what `flotilla sim --record` and `flotilla record` write is read back by an
//! independent reader (the Python `mcap` package, every message validated against its channel's
//! JSON schema with `jsonschema`, the Foxglove schemas against Foxglove's published ones), and a
//! recorder killed with SIGKILL leaves a file that reader recovers to its last chunk.

mod support;

use std::collections::BTreeMap;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

/// The Python side of the check and Foxglove's published schemas, beside this file.
fn fixtures() -> PathBuf {
    support::deploy_dir().join("../tests/record")
}

/// `read_mcap.py MODE FILE <foxglove schemas>`: its JSON report.
fn read_back(mode: &str, file: &Path) -> Value {
    let out = Command::new("python3")
        .arg(fixtures().join("read_mcap.py"))
        .arg(mode)
        .arg(file)
        .arg(fixtures().join("foxglove"))
        .output()
        .expect("python3 runs (the tests need `pip install mcap jsonschema`, see .ci/run)");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "the Python reader failed on {}:\n{stdout}\n{}",
        file.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(stdout.trim()).unwrap_or_else(|e| panic!("{e}: {stdout}"))
}

fn count(report: &Value, topic: &str) -> u64 {
    report["topics"][topic].as_u64().unwrap_or(0)
}

#[test]
fn a_simulation_recording_is_read_back_by_the_python_reader_every_message_matching_its_schema() {
    let out = std::env::temp_dir().join(support::unique("record-sim-"));
    let file = out.join("run.mcap");
    let file_arg = file.display().to_string();
    let run = support::sim(
        &[
            "--scenario",
            "station",
            "--boats",
            "2",
            "--lockstep",
            "--sim-seconds",
            "5",
            "--speed",
            "2",
            "--record",
            &file_arg,
        ],
        &out,
    );
    assert!(run.ok, "sim failed: {}\n{}", run.summary, run.stderr);
    let report = read_back("complete", &file);
    assert_eq!(report["errors"], serde_json::json!([]), "{report}");
    assert_eq!(report["summary"], true, "{report}");
    assert_eq!(
        report["compressions"],
        serde_json::json!(["zstd"]),
        "{report}"
    );
    // The recorded topics, each in its own channel with its type's schema.
    for topic in [
        "flotilla/pool/truth",
        "flotilla/camera/0/frame",
        "flotilla/fleet/poses",
        "flotilla/boat/0/actuation",
        "flotilla/telemetry/logs",
    ] {
        assert!(count(&report, topic) > 0, "{topic} not recorded: {report}");
    }
    assert_eq!(
        report["schemas"]["flotilla/fleet/poses"],
        "flotilla.PoseBatch"
    );
    // The Foxglove channels, in the published schemas.
    for topic in ["/foxglove/scene", "/tf", "/foxglove/log"] {
        assert!(count(&report, topic) > 0, "{topic} not derived: {report}");
    }
    assert_eq!(
        report["foxglove_mismatches"],
        serde_json::json!([]),
        "{report}"
    );
    let checked = report["foxglove_checked"].as_array().map_or(0, Vec::len);
    assert!(checked >= 3, "Foxglove schemas checked: {report}");
    // Metadata: the binary's version, the clock model, the run's manifests.
    let metadata = &report["metadata"];
    assert_eq!(metadata["flotilla"]["version"], env!("CARGO_PKG_VERSION"));
    assert!(metadata["clock"]["model"].is_string(), "{metadata}");
    assert!(
        metadata["manifest:central.toml"]["toml"]
            .as_str()
            .is_some_and(|t| t.contains("actor = \"recorder\"")),
        "{metadata}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

fn file_len(path: &Path) -> u64 {
    std::fs::metadata(path).map_or(0, |m| m.len())
}

#[test]
fn recorder_killed_with_sigkill_leaves_a_recoverable_file() {
    let tree = support::Tree::up("rec", support::CHATTY);
    let file = tree.dir.join("killed.mcap");
    let mut recorder = Command::new(support::FLOTILLA)
        .args([
            "record",
            "--host",
            &tree.host,
            "--topics",
            "flotilla/telemetry/**",
            "-o",
        ])
        .arg(&file)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("flotilla record starts");
    // Several chunks on disk (one a second at least), then SIGKILL mid-chunk.
    let start = Instant::now();
    let mut grown = 0;
    while start.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(250));
        let len = file_len(&file);
        if len > 0 && start.elapsed() > Duration::from_secs(4) && len > grown && grown > 0 {
            break;
        }
        grown = grown.max(len);
    }
    recorder.kill().expect("SIGKILL the recorder");
    let _ = recorder.wait();
    assert!(file_len(&file) > 0, "nothing written");
    let report = read_back("recover", &file);
    assert_eq!(report["errors"], serde_json::json!([]), "{report}");
    assert!(
        report["truncated"].is_string(),
        "a killed file has no footer: {report}"
    );
    let logs = count(&report, "flotilla/telemetry/logs");
    assert!(logs >= 20, "too few log records recovered: {report}");
    assert!(count(&report, "/foxglove/log") > 0, "{report}");
    assert!(report["metadata"]["flotilla"].is_object(), "{report}");
}

#[test]
fn a_recording_splits_into_numbered_files_by_duration() {
    let tree = support::Tree::up("recsplit", support::CHATTY);
    let file = tree.dir.join("split.mcap");
    let status = Command::new(support::FLOTILLA)
        .args([
            "record",
            "--host",
            &tree.host,
            "--topics",
            "flotilla/telemetry/logs",
        ])
        .args(["--split-duration", "1", "--duration", "3.5", "-o"])
        .arg(&file)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .expect("flotilla record runs");
    assert!(status.success());
    let second = tree.dir.join("split.1.mcap");
    assert!(second.exists(), "no second file beside {}", file.display());
    for part in [&file, &second] {
        let report = read_back("complete", part);
        assert_eq!(report["errors"], serde_json::json!([]), "{report}");
        assert!(report["metadata"]["flotilla"].is_object(), "{report}");
    }
}

#[test]
fn bad_arguments_are_refused_with_their_range() {
    let out = Command::new(support::FLOTILLA)
        .args([
            "record",
            "--host",
            "nohost",
            "--split-size",
            "0",
            "-o",
            "/tmp/x.mcap",
        ])
        .output()
        .expect("flotilla record runs");
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("outside (0,"), "{stderr}");
}

/// A tree with only a lock-step localizer: it fuses each capture time once all four cameras'
/// frames are in, as in a lock-step simulation.
const LOCALIZER: &str = r#"
[root]
strategy = "one_for_one"
max_restarts = 5
within_s = 30

[[child]]
name = "localizer"
actor = "localizer"
args = ["--lockstep"]
heartbeat_ms = 5000
"#;

/// Every message of `topic` in a finished recording.
fn dump(file: &Path, topic: &str) -> Vec<Value> {
    let out = Command::new("python3")
        .arg(fixtures().join("read_mcap.py"))
        .args([OsStr::new("dump"), file.as_os_str(), OsStr::new(topic)])
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("a JSON list")
}

/// Boat positions by pose-batch time (ms, so times compare exactly).
fn positions(batches: &[Value]) -> BTreeMap<i64, BTreeMap<u64, (f64, f64)>> {
    batches
        .iter()
        .filter_map(|b| {
            let t = (b["time_s"].as_f64()? * 1000.0).round() as i64;
            let poses = b["poses"]
                .as_array()?
                .iter()
                .filter_map(|p| {
                    let pose = &p["estimate"]["pose"];
                    Some((
                        p["boat"].as_u64()?,
                        (pose["x"].as_f64()?, pose["y"].as_f64()?),
                    ))
                })
                .collect();
            Some((t, poses))
        })
        .collect()
}

#[test]
fn replayed_camera_frames_give_a_localizer_the_recorded_poses_within_noise_and_diff_finds_where_they_part(
) {
    let out = std::env::temp_dir().join(support::unique("record-replay-"));
    let original = out.join("original.mcap");
    let run = support::sim(
        &[
            "--scenario",
            "station",
            "--boats",
            "2",
            "--lockstep",
            "--sim-seconds",
            "5",
            "--speed",
            "2",
            "--record",
            &original.display().to_string(),
        ],
        &out,
    );
    assert!(run.ok, "sim failed: {}\n{}", run.summary, run.stderr);
    let tree = support::Tree::up("replay", LOCALIZER);
    let replayed = tree.dir.join("replayed.mcap");
    let mut recorder = support::KillOnDrop(
        Command::new(support::FLOTILLA)
            .args([
                "record",
                "--host",
                &tree.host,
                "--topics",
                "flotilla/fleet/poses",
                "-o",
            ])
            .arg(&replayed)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("flotilla record starts"),
    );
    std::thread::sleep(Duration::from_secs(1));
    let replay = Command::new(support::FLOTILLA)
        .args(["replay"])
        .arg(&original)
        .args([
            "--host",
            &tree.host,
            "--topics",
            "flotilla/camera/*/frame",
            "--speed",
            "2",
            "--diff",
            "flotilla/fleet/poses",
            "--diff-after",
            "1",
            // Noise: a frame the loaded machine makes it miss moves a pose by centimetres.
            "--tolerance",
            "0.1",
            // The positions only: on a loaded machine the live localizer misses a frame here
            // and there, so its heading (up to 2 degrees), velocity, last update, coasting
            // and sigmas part from the original's while its positions stay within centimetres.
            "--diff-ignore",
            "heading",
            "velocity",
            "last_update_s",
            "coasting",
            "position_sigma_m",
            "heading_sigma_rad",
        ])
        .output()
        .expect("flotilla replay runs");
    assert!(
        replay.status.success(),
        "{}",
        String::from_utf8_lossy(&replay.stderr)
    );
    // `--diff` itself: the live localizer's poses against the recorded ones, by their time.
    let diff: Value = serde_json::from_slice(&replay.stdout).expect("a JSON diff report");
    assert!(diff["first_divergence"].is_null(), "{diff}");
    let diffed = diff["compared"]["flotilla/fleet/poses"]
        .as_u64()
        .unwrap_or(0);
    // A debug localizer under load answers fewer frames than the original's: at least ten.
    assert!(diffed >= 10, "--diff compared {diffed}: {diff}");
    std::thread::sleep(Duration::from_millis(1500));
    // The child is ours and not reaped yet, so its pid names no stranger.
    support::terminate(&recorder.0);
    assert!(recorder.0.wait().expect("recorder exits").success());

    let recorded = positions(&dump(&original, "flotilla/fleet/poses"));
    let again = positions(&dump(&replayed, "flotilla/fleet/poses"));
    assert!(
        again.len() >= 20,
        "too few replayed batches: {}",
        again.len()
    );
    // The replayed filter starts from the recording's first frames: compare once it has settled.
    let first = again.keys().next().copied().unwrap_or(0);
    let mut compared = 0;
    let mut worst: f64 = 0.0;
    for (t, poses) in again.range(first + 1000..) {
        let Some(before) = recorded.get(t) else {
            continue;
        };
        for (boat, (x, y)) in poses {
            if let Some((x0, y0)) = before.get(boat) {
                worst = worst.max((x - x0).hypot(y - y0));
                compared += 1;
            }
        }
    }
    assert!(compared >= 20, "only {compared} poses compared");
    assert!(worst < 0.03, "replayed poses differ by up to {worst} m");
    eprintln!("{compared} poses compared, worst difference {worst:.6} m; --diff: {diff}");

    // A fresh localizer, compared from its first frame and to the bit: it diverges, and says
    // where.
    let fresh = support::Tree::up("replaydiff", LOCALIZER);
    let strict = Command::new(support::FLOTILLA)
        .arg("replay")
        .arg(&original)
        .args(["--host", &fresh.host, "--topics", "flotilla/camera/*/frame"])
        .args([
            "--speed",
            "2",
            "--diff",
            "flotilla/fleet/poses",
            "--tolerance",
            "0",
        ])
        .output()
        .expect("flotilla replay runs");
    let stderr = String::from_utf8_lossy(&strict.stderr);
    assert_eq!(strict.status.code(), Some(1), "{stderr}");
    let diff: Value = serde_json::from_slice(&strict.stdout).expect("a JSON diff report");
    assert_eq!(
        diff["first_divergence"]["topic"], "flotilla/fleet/poses",
        "{diff}"
    );
    assert!(
        stderr.contains("first divergence: flotilla/fleet/poses at time_s="),
        "{stderr}"
    );

    // A topic both replayed and compared is refused before anything is published.
    let overlap = Command::new(support::FLOTILLA)
        .arg("replay")
        .arg(&original)
        .args(["--host", &fresh.host, "--diff", "flotilla/fleet/poses"])
        .output()
        .expect("flotilla replay runs");
    let stderr = String::from_utf8_lossy(&overlap.stderr);
    assert_eq!(overlap.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("both replayed and compared"), "{stderr}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_corrupt_recording_is_refused_by_replay_with_a_clear_error() {
    let dir = std::env::temp_dir().join(support::unique("record-corrupt-"));
    std::fs::create_dir_all(&dir).expect("test dir");
    let garbage = dir.join("garbage.mcap");
    std::fs::write(&garbage, b"\x89MCAP0\r\nthis is not a recording at all").expect("file");
    for file in [garbage, dir.join("missing.mcap")] {
        let out = Command::new(support::FLOTILLA)
            .arg("replay")
            .arg(&file)
            .args(["--host", "nohost"])
            .output()
            .expect("flotilla replay runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{stderr}");
        assert!(stderr.starts_with("error: "), "{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    // Refused before anything was opened on the host.
    let left: Vec<_> = std::fs::read_dir("/dev/shm")
        .map(|d| d.filter_map(Result::ok).map(|e| e.file_name()).collect())
        .unwrap_or_default();
    assert!(
        !left
            .iter()
            .any(|n| n.to_string_lossy().starts_with("nohost.")),
        "replay opened the host's shared memory"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_restart_storm_makes_the_black_box_write_the_seconds_before_it() {
    let dir = std::env::temp_dir().join(support::unique("blackbox-"));
    std::fs::create_dir_all(&dir).expect("a folder for the black box");
    let file = dir.join("bb.mcap");
    let manifest = format!(
        "{}\n[[child]]\nname = \"blackbox\"\nactor = \"recorder\"\n\
         args = [\"--blackbox\", \"4\", \"--out\", \"{}\"]\nheartbeat_ms = 2000\n",
        support::CHATTY,
        file.display()
    );
    let tree = support::Tree::up("bbox", &manifest);
    // Long enough for the black box to hold more than its window.
    std::thread::sleep(Duration::from_secs(6));
    assert!(!file.exists(), "written before any failure");
    for restarts in 1..=3 {
        tree.kill("ticker");
        tree.wait_for(Duration::from_secs(20), "the ticker restarted", |t| {
            t.restarts("ticker") >= restarts && t.actor("ticker")["state"] == "running"
        });
    }
    tree.wait_for(Duration::from_secs(20), "the black box's file", |_| {
        file_len(&file) > 0
    });
    // Written in one go: let the write finish before reading.
    std::thread::sleep(Duration::from_millis(500));
    let report = read_back("complete", &file);
    assert_eq!(report["errors"], serde_json::json!([]), "{report}");
    assert_eq!(report["summary"], true, "{report}");
    for topic in ["flotilla/telemetry/tree", "flotilla/telemetry/logs"] {
        assert!(count(&report, topic) > 0, "{topic} not kept: {report}");
    }
    let reason = report["metadata"]["blackbox"]["reason"]
        .as_str()
        .unwrap_or_default();
    assert!(reason.starts_with("restart storm on"), "{report}");
    // The last four seconds, not the whole run (log times are the recorder's, so exact).
    let span = report["log_time_span_s"].as_f64().unwrap_or(f64::NAN);
    assert!(span <= 4.5, "kept {span} s: {report}");
    assert_eq!(tree.restarts("blackbox"), 0, "the black box itself failed");
    drop(tree);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn record_connect_reads_a_fleets_bridged_topics_one_channel_per_host() {
    let port = support::free_port();
    let router = support::Tree::up(
        "reccentral",
        &format!(
            "[link]\nrole = \"router\"\nlisten = [\"tcp/127.0.0.1:{port}\"]\n\
             [[child]]\nname = \"gateway\"\nactor = \"gateway\"\n"
        ),
    );
    let boat = support::Tree::up(
        "recboat",
        &format!(
            "[link]\nrole = \"client\"\nconnect = [\"tcp/127.0.0.1:{port}\"]\n{}\n\
             [[child]]\nname = \"gateway\"\nactor = \"gateway\"\n\
             [[bridge]]\ntopic = \"flotilla/telemetry/logs\"\ndirection = \"out\"\n",
            support::CHATTY
        ),
    );
    let file = boat.dir.join("fleet.mcap");
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let out = Command::new(support::FLOTILLA)
        .args(["record", "--connect", &endpoint, "--duration", "4", "-o"])
        .arg(&file)
        .stdin(Stdio::null())
        .output()
        .expect("flotilla record runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let report = read_back("complete", &file);
    assert_eq!(report["errors"], serde_json::json!([]), "{report}");
    let channel = format!("flotilla/from/{}/flotilla/telemetry/logs", boat.host);
    assert!(
        count(&report, &channel) > 0,
        "{channel} not recorded: {report}"
    );
    assert_eq!(
        report["schemas"][&channel], "flotilla.LogRecord",
        "{report}"
    );
    assert!(count(&report, "/foxglove/log") > 0, "{report}");
    drop(boat);
    drop(router);
}
