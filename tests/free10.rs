//! Scenario free10 end to end: ten boat hosts and the central host as supervised processes, the
//! whole fleet from the left to the ring on the right with no collision, through the default
//! camera shadow (in lock step); and short runs of four boats: in lock step the same run twice
//! over, free-running a different one.

mod support;

use std::path::Path;
use std::time::{Duration, Instant};

use serde_json::Value;

/// The most the ten-boat run may go. It runs in lock step: free-running, the boats' control lags
/// behind the pool whenever the shared 2-core machine is busy, and boats touch; in lock step the
/// run is the same however busy the machine, only slower.
const SPEED: &str = "3";
const TIMEOUT_S: &str = "150";

#[test]
fn ten_boats_reach_the_ring_without_collision_and_the_results_are_written() {
    let out = std::env::temp_dir().join(support::unique("free10-"));
    let started = Instant::now();
    let run = support::sim(
        &[
            "--scenario",
            "free10",
            "--boats",
            "10",
            "--lockstep",
            "--speed",
            SPEED,
            "--timeout",
            TIMEOUT_S,
        ],
        &out,
    );
    let (stderr, summary) = (&run.stderr, &run.summary);
    assert!(
        started.elapsed() < Duration::from_secs(180),
        "the run overstayed its timeout"
    );
    assert!(run.ok, "sim failed: {summary}\nstderr:\n{stderr}");
    assert_eq!(summary["boats"], 10);
    assert_eq!(summary["reached"], 10, "{summary}");
    assert_eq!(summary["collisions"], 0, "{summary}");
    assert!(
        summary["occluded_detections"]
            .as_u64()
            .is_some_and(|n| n > 0),
        "the default shadow hid nothing: {summary}"
    );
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

/// A short free10 run of four boats, seed 3, to `SIM_SECONDS` of pool time.
fn short_run(out: &Path, extra: &[&str]) -> Value {
    let mut args = vec![
        "--scenario",
        "free10",
        "--boats",
        "4",
        "--seed",
        "3",
        "--sim-seconds",
        SIM_SECONDS,
        "--timeout",
        "60",
    ];
    args.extend_from_slice(extra);
    let run = support::sim(&args, out);
    let summary = run.summary;
    assert!(run.ok, "sim failed: {summary}\nstderr:\n{}", run.stderr);
    let _ = std::fs::remove_dir_all(out);
    summary
}

/// Long enough for the plan (at 1 s), its effect (2 s) and the departures (5 s).
const SIM_SECONDS: &str = "10";

#[test]
fn free10_in_lock_step_is_identical_run_to_run() {
    let out = |k: u32| std::env::temp_dir().join(support::unique(&format!("free10-lockstep{k}-")));
    // Lock step at whatever speed the machine manages (the speed only caps it).
    let lockstep = ["--lockstep", "--speed", "50"];
    let first = short_run(&out(0), &lockstep);
    let second = short_run(&out(1), &lockstep);
    assert_eq!(first["lockstep"], true, "{first}");
    for summary in [&first, &second] {
        assert_eq!(summary["lockstep_stalls"], 0, "{summary}");
        assert_eq!(summary["restarts"], 0, "{summary}");
        assert!(
            summary["sim_seconds"].as_f64().is_some_and(|s| s >= 10.0),
            "the run ends at its time limit: {summary}"
        );
    }
    for key in [
        "truth_digest",
        "truth_frames",
        "sim_seconds",
        "collisions",
        "min_separation_m",
        "max_tracking_error_m",
        "localization_rmse_m",
        "lowpass_rmse_m",
        "localization_samples",
        "plan_end_s",
    ] {
        assert_eq!(first[key], second[key], "{key} differs:\n{first}\n{second}");
    }
    // The digest tells runs apart: a free-running one does not match.
    let free = short_run(&out(2), &["--speed", "3"]);
    assert_eq!(free["lockstep"], false, "{free}");
    assert_ne!(
        first["truth_digest"], free["truth_digest"],
        "{first}\n{free}"
    );
}
