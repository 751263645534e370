//! The main job end to end: `flotilla sim` with no blueprint assembles the island of six with
//! every boat and planner a supervised process, the boats linked to central over zenoh.

mod support;

use std::process::{Command, Stdio};

use serde_json::Value;

/// One fleet at a time: two at once would not keep up on a 2-core machine.
static ONE_FLEET: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn sim(extra: &[&str]) -> (bool, Value, String) {
    let _fleet = ONE_FLEET.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let out = std::env::temp_dir().join(support::unique("assembly-"));
    let run = Command::new(support::FLOTILLA)
        .args(["sim", "--speed", "4", "--timeout", "240", "--json", "--out"])
        .arg(&out)
        .args(extra)
        .stdin(Stdio::null())
        .output()
        .expect("flotilla sim runs");
    let stdout = String::from_utf8_lossy(&run.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&run.stderr).into_owned();
    let summary = stdout.lines().last().and_then(|l| serde_json::from_str(l).ok()).unwrap_or_else(|| {
        panic!("no JSON summary on the last line\nstdout:\n{stdout}\nstderr:\n{stderr}")
    });
    assert!(out.join("summary.json").exists() && out.join("paths.svg").exists(), "results folder written");
    let _ = std::fs::remove_dir_all(&out);
    (run.status.success(), summary, stderr)
}

#[test]
fn default_sim_assembles_the_island_of_six_with_each_site_filled_once() {
    let (ok, summary, stderr) = sim(&[]);
    assert!(ok, "sim failed: {summary}\nstderr:\n{stderr}");
    assert_eq!(summary["assembled"], true, "{summary}");
    assert_eq!(summary["sites"], 6, "{summary}");
    assert_eq!(summary["filled"], 6, "{summary}");
    assert!(summary["dock_attempts"].as_u64().is_some_and(|n| n >= 5), "{summary}");
    let fills = summary["journal_fills_per_site"].as_array().expect("per-site fills from the journal");
    assert!(fills.len() == 6 && fills.iter().all(|n| n == 1), "each site filled exactly once: {summary}");
    for key in ["dock_failures", "restarts", "sim_seconds", "wall_seconds"] {
        assert!(summary[key].is_number(), "summary has {key}: {summary}");
    }
}

#[test]
fn island_completes_under_chaos_with_every_kind_killed_and_each_site_filled_once() {
    let (ok, summary, stderr) = sim(&["--chaos", "kill-every=2"]);
    assert!(ok, "sim failed under chaos: {summary}\nstderr:\n{stderr}");
    assert_eq!(summary["assembled"], true, "{summary}");
    assert_eq!(summary["filled"], 6, "{summary}");
    let fills = summary["journal_fills_per_site"].as_array().expect("per-site fills from the journal");
    assert!(fills.iter().all(|n| n == 1), "each site filled exactly once under chaos: {summary}");
    let by_kind = &summary["chaos_kills_by_kind"];
    for kind in ["coordinator", "localizer", "distributor", "camera", "gateway", "boat"] {
        assert!(by_kind[kind].as_u64().is_some_and(|n| n >= 1), "{kind} was killed at least once: {summary}");
    }
    assert!(summary["restarts"].as_u64().is_some_and(|n| n >= 6), "{summary}");
}
