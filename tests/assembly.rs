//! The main job end to end: `flotilla sim` with no blueprint assembles the island of six with
//! every boat and planner a supervised process, the boats linked to central over zenoh.
//!
//! Every run here is in lock step: what happens in the pool does not depend on how loaded the
//! machine is, only how long it takes (short of a boat that misses a round for 5 s of wall time,
//! counted in `lockstep_stalls`). `--speed` caps a run at about the pace the debug build
//! keeps anyway, and `--timeout` (wall seconds) is a safety net well above the run's length.

mod support;

use serde_json::Value;

/// `flotilla sim --lockstep` of the default island with `extra` options: whether it exited 0,
/// its summary and stderr.
fn sim(extra: &[&str]) -> (bool, Value, String) {
    let out = std::env::temp_dir().join(support::unique("assembly-"));
    let mut args = vec!["--lockstep", "--speed", "4", "--timeout", "600"];
    args.extend_from_slice(extra);
    let run = support::sim(&args, &out);
    assert!(
        out.join("summary.json").exists() && out.join("paths.svg").exists(),
        "results folder written"
    );
    let _ = std::fs::remove_dir_all(&out);
    (run.ok, run.summary, run.stderr)
}

#[test]
fn default_sim_assembles_the_island_of_six_with_each_site_filled_once() {
    let (ok, summary, stderr) = sim(&[]);
    assert!(ok, "sim failed: {summary}\nstderr:\n{stderr}");
    assert_eq!(summary["sites"], 6, "{summary}");
    support::assert_assembled_with_each_site_filled_once(&summary, 6);
    assert!(
        summary["dock_attempts"].as_u64().is_some_and(|n| n >= 5),
        "{summary}"
    );
    for key in ["dock_failures", "restarts", "sim_seconds", "wall_seconds"] {
        assert!(summary[key].is_number(), "summary has {key}: {summary}");
    }
}

#[test]
fn island_completes_under_chaos_with_every_kind_killed_and_each_site_filled_once() {
    // In lock step the period is pool time: 8 s of it is 2 s of wall time at speed 4, as before,
    // and on a loaded machine the kills no longer come faster than the fleet recovers.
    let (ok, summary, stderr) = sim(&["--chaos", "kill-every=8"]);
    assert!(ok, "sim failed under chaos: {summary}\nstderr:\n{stderr}");
    support::assert_assembled_with_each_site_filled_once(&summary, 6);
    let by_kind = &summary["chaos_kills_by_kind"];
    for kind in [
        "coordinator",
        "localizer",
        "distributor",
        "camera",
        "gateway",
        "boat",
    ] {
        assert!(
            by_kind[kind].as_u64().is_some_and(|n| n >= 1),
            "{kind} was killed at least once: {summary}"
        );
    }
    assert!(
        summary["restarts"].as_u64().is_some_and(|n| n >= 6),
        "{summary}"
    );
}

#[test]
fn island_completes_with_its_planners_killed_every_four_pool_seconds() {
    let (ok, summary, stderr) = sim(&[
        "--chaos",
        "kill-every=4,actors=assembly-planner,trajectory-planner",
    ]);
    assert!(
        ok,
        "sim failed with its planners killed: {summary}\nstderr:\n{stderr}"
    );
    support::assert_assembled_with_each_site_filled_once(&summary, 6);
    let by_kind = &summary["chaos_kills_by_kind"];
    for kind in ["assembly-planner", "trajectory-planner"] {
        assert!(
            by_kind[kind].as_u64().is_some_and(|n| n >= 1),
            "{kind} was killed at least once: {summary}"
        );
    }
}

/// The bridge of 33 in lock step at speed 6 at most with `extra` options; its summary, once it
/// has assembled.
fn bridge(extra: &[&str]) -> Value {
    let blueprint = support::deploy_dir().join("blueprints/bridge33.txt");
    let blueprint = blueprint.to_str().expect("the checkout's path is UTF-8");
    let out = std::env::temp_dir().join(support::unique("bridge-"));
    let mut args = vec![
        "--blueprint",
        blueprint,
        "--lockstep",
        "--speed",
        "6",
        "--timeout",
        "2400",
    ];
    args.extend_from_slice(extra);
    let run = support::sim(&args, &out);
    let _ = std::fs::remove_dir_all(&out);
    let summary = run.summary;
    assert!(
        run.ok,
        "bridge failed: {summary}\nstderr tail:\n{}",
        support::tail(&run.stderr)
    );
    assert_eq!(summary["sites"], 33, "{summary}");
    support::assert_assembled_with_each_site_filled_once(&summary, 33);
    summary
}

/// About 1,400 s of pool time. The debug build runs it at about x1.5 in lock step here (936 s
/// of wall time), too long for every CI run, so it runs on demand with the motile bridge; the
/// island in phases above covers recycling in CI, and the coordinator's closed loops the bridge.
#[test]
#[ignore = "about 16 minutes in a debug build: run with --release -- --ignored"]
fn bridge_of_33_spans_its_ramps_in_recycled_phases_with_each_site_filled_once() {
    let summary = bridge(&[]);
    assert_eq!(summary["boats"], 6, "six motile boats at a time: {summary}");
    // Phase after phase, docked boats go home and passive modules take their sites.
    assert!(
        summary["recycled"].as_u64().is_some_and(|n| n >= 27),
        "boats recycled in phases: {summary}"
    );
}

/// A debug build of 33 boat trees keeps well under `--speed 6` here: in lock step that no longer
/// changes the run, but makes it long, so this one runs on demand, optimised:
/// `cargo test --release -p flotilla --test assembly -- --ignored`.
#[test]
#[ignore = "33 boat trees need a release build: run with --release -- --ignored"]
fn bridge_of_33_with_every_module_motile_spans_its_ramps_with_each_site_filled_once() {
    // About 1,250 s of pool time, with 33 boat trees on three boat hosts.
    let summary = bridge(&["--boats", "33", "--boats-per-host", "11"]);
    assert_eq!(summary["boats"], 33, "{summary}");
    assert_eq!(summary["recycled"], 0, "nothing to recycle: {summary}");
}

/// `flotilla sim --lockstep` of the blueprint `name` under deploy/blueprints with `extra`
/// options: whether it exited 0, its exit code, summary and stderr.
fn lockstep(name: &str, extra: &[&str]) -> (Option<i32>, Value, String) {
    let blueprint = support::deploy_dir().join("blueprints").join(name);
    let blueprint = blueprint.to_str().expect("the checkout's path is UTF-8");
    let out = std::env::temp_dir().join(support::unique("lockstep-"));
    let mut args = vec![
        "--blueprint",
        blueprint,
        "--lockstep",
        "--speed",
        "8",
        "--timeout",
        "900",
    ];
    args.extend_from_slice(extra);
    let run = support::sim(&args, &out);
    let _ = std::fs::remove_dir_all(&out);
    (run.code, run.summary, run.stderr)
}

#[test]
fn an_island_larger_than_its_boats_assembles_in_phases_its_seed_boat_holding_it() {
    let (code, summary, stderr) = lockstep("island17.txt", &["--boats", "6"]);
    assert_eq!(
        code,
        Some(0),
        "sim failed: {summary}\nstderr tail:\n{}",
        support::tail(&stderr)
    );
    assert_eq!(summary["sites"], 17, "{summary}");
    support::assert_assembled_with_each_site_filled_once(&summary, 17);
    // Five boats go home each phase; the seed boat stays to hold the island on station.
    assert!(
        summary["recycled"].as_u64().is_some_and(|n| n >= 10),
        "{summary}"
    );
    assert_eq!(summary["coordinator_filled"], 17, "{summary}");
    assert_eq!(summary["sites_differ"], serde_json::json!([]), "{summary}");
}

/// About 750 s of pool time with six boats: some 15 minutes of a debug build, so on demand:
/// `cargo test --release -p flotilla --test assembly -- --ignored`.
#[test]
#[ignore = "about 15 minutes in a debug build: run with --release -- --ignored"]
fn an_l_shaped_pier_hanging_from_one_ramp_assembles_in_phases_its_outermost_boats_holding_it() {
    // Without boats left docked at its far end, its passive arm swung up to 17 cm about the ramp
    // and docking at the leg failed for good.
    let (code, summary, stderr) = lockstep("pier-l.txt", &[]);
    assert_eq!(
        code,
        Some(0),
        "sim failed: {summary}\nstderr tail:\n{}",
        support::tail(&stderr)
    );
    assert_eq!(summary["boats"], 6, "{summary}");
    support::assert_assembled_with_each_site_filled_once(&summary, 18);
    assert_eq!(summary["sites_differ"], serde_json::json!([]), "{summary}");
}

#[test]
fn a_module_pulled_out_of_the_finished_island_is_seen_lost_and_refilled() {
    // Site 5 is the island's last row: pulling its boat home opens it again.
    let (code, summary, stderr) = lockstep("island6.txt", &["--pull", "5@5"]);
    assert_eq!(
        code,
        Some(0),
        "sim failed: {summary}\nstderr tail:\n{}",
        support::tail(&stderr)
    );
    assert_eq!(summary["assembled"], true, "{summary}");
    assert_eq!(summary["pulled_out"], 1, "{summary}");
    assert!(
        summary["sites_lost"].as_u64().is_some_and(|n| n >= 1),
        "the loss was seen: {summary}"
    );
    assert!(
        summary["refills"].as_u64().is_some_and(|n| n >= 1),
        "and the site refilled: {summary}"
    );
    assert_eq!(summary["journal_fills_per_site"][5], 2, "{summary}");
}

#[test]
fn a_run_that_cannot_progress_exits_2_and_says_why_each_open_site_waits() {
    // A shadow over the whole pool for good: the cameras see nothing, so no boat is ever free.
    let out = std::env::temp_dir().join(support::unique("stalled-"));
    let args = [
        "--occlusion=0,0,20,10,0,100000",
        "--stall-after",
        "20",
        "--lockstep",
        "--speed",
        "4",
        "--timeout",
        "300",
    ];
    let run = support::sim(&args, &out);
    let _ = std::fs::remove_dir_all(&out);
    assert_eq!(
        run.code,
        Some(2),
        "{}\n{}",
        run.summary,
        support::tail(&run.stderr)
    );
    assert_eq!(run.summary["stalled"], true, "{}", run.summary);
    let diagnosis = run.summary["diagnosis"].as_array().expect("a diagnosis");
    assert!(!diagnosis.is_empty(), "{}", run.summary);
    assert!(
        run.stderr.contains("stalled: no site filled"),
        "{}",
        support::tail(&run.stderr)
    );
    assert!(
        diagnosis
            .iter()
            .any(|line| line.as_str().is_some_and(|l| l.contains("no free boat"))),
        "each open site says why: {}",
        run.summary
    );
}

/// The two runs go at once, so each runs on a loaded machine and at its own pace: in lock step
/// neither the load nor the other run changes a bit of what happens in the pool.
#[test]
fn two_lock_step_runs_of_a_seed_give_the_same_truth_digest() {
    let runs: Vec<Value> = std::thread::scope(|scope| {
        let runs: Vec<_> = (0..2)
            .map(|_| scope.spawn(|| lockstep("island6.txt", &["--seed", "3"])))
            .collect();
        runs.into_iter()
            .map(|run| {
                let (code, summary, stderr) = run.join().expect("a run's thread panicked");
                assert_eq!(
                    code,
                    Some(0),
                    "sim failed: {summary}\nstderr tail:\n{}",
                    support::tail(&stderr)
                );
                assert_eq!(summary["repeatable"], true, "{summary}");
                summary
            })
            .collect()
    });
    assert_eq!(
        runs[0]["truth_digest"], runs[1]["truth_digest"],
        "{}\n{}",
        runs[0], runs[1]
    );
    assert_eq!(runs[0]["completed_at_s"], runs[1]["completed_at_s"]);
}
