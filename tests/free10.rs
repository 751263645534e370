//! Scenario free10 end to end: ten boat hosts and the central host as supervised processes, the
//! whole fleet from the left to the ring on the right with no collision.

mod support;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

/// Fast enough for the test's time budget, slow enough for this 2-core machine to keep up.
const SPEED: &str = "3";
const TIMEOUT_S: &str = "150";

#[test]
fn ten_boats_reach_the_ring_without_collision_and_the_results_are_written() {
    let out = std::env::temp_dir().join(support::unique("free10-"));
    let started = Instant::now();
    let run = Command::new(support::FLOTILLA)
        .args([
            "sim",
            "--scenario",
            "free10",
            "--boats",
            "10",
            "--speed",
            SPEED,
            "--timeout",
            TIMEOUT_S,
            "--json",
            "--out",
        ])
        .arg(&out)
        .stdin(Stdio::null())
        .output()
        .expect("flotilla sim runs");
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    let summary: Value = stdout
        .lines()
        .last()
        .and_then(|line| serde_json::from_str(line).ok())
        .unwrap_or_else(|| {
            panic!("no JSON summary on the last line\nstdout:\n{stdout}\nstderr:\n{stderr}")
        });
    assert!(
        started.elapsed() < Duration::from_secs(180),
        "the run overstayed its timeout"
    );
    assert!(
        run.status.success(),
        "sim failed: {summary}\nstderr:\n{stderr}"
    );
    assert_eq!(summary["boats"], 10);
    assert_eq!(summary["reached"], 10, "{summary}");
    assert_eq!(summary["collisions"], 0, "{summary}");
    assert!(
        summary["min_separation_m"]
            .as_f64()
            .is_some_and(|d| d > 0.3),
        "{summary}"
    );
    for key in [
        "localization_rmse_m",
        "lowpass_rmse_m",
        "max_tracking_error_m",
        "sim_seconds",
        "wall_seconds",
    ] {
        assert!(
            summary[key].as_f64().is_some_and(f64::is_finite),
            "{key} missing: {summary}"
        );
    }
    for file in [
        "summary.json",
        "paths.svg",
        "manifests/central.toml",
        "manifests/boat-9.toml",
    ] {
        assert!(
            out.join(file).is_file(),
            "{file} not written in {}",
            out.display()
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}
