//! The main job end to end: `flotilla sim` with no blueprint assembles the island of six with
//! every boat and planner a supervised process, the boats linked to central over zenoh.

mod support;

use serde_json::Value;

fn sim(extra: &[&str]) -> (bool, Value, String) {
    let out = std::env::temp_dir().join(support::unique("assembly-"));
    let mut args = vec!["--speed", "4", "--timeout", "240"];
    args.extend_from_slice(extra);
    let run = support::sim(&args, &out);
    assert!(out.join("summary.json").exists() && out.join("paths.svg").exists(), "results folder written");
    let _ = std::fs::remove_dir_all(&out);
    (run.ok, run.summary, run.stderr)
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

#[test]
fn bridge_of_33_spans_its_ramps_in_recycled_phases_with_each_site_filled_once() {
    let blueprint = concat!(env!("CARGO_MANIFEST_DIR"), "/blueprints/bridge33.txt");
    let out = std::env::temp_dir().join(support::unique("bridge-"));
    // About 1,600 s of pool time, some 300 to 400 s of wall time at speed 6.
    let run = support::sim(&["--blueprint", blueprint, "--speed", "6", "--timeout", "1200"], &out);
    let _ = std::fs::remove_dir_all(&out);
    let summary = &run.summary;
    assert!(run.ok, "bridge failed: {summary}\nstderr tail:\n{}", tail(&run.stderr));
    assert_eq!(summary["assembled"], true, "{summary}");
    assert_eq!(summary["sites"], 33, "{summary}");
    assert_eq!(summary["filled"], 33, "{summary}");
    assert_eq!(summary["boats"], 6, "six motile boats at a time: {summary}");
    let fills = summary["journal_fills_per_site"].as_array().expect("per-site fills from the journal");
    assert!(fills.len() == 33 && fills.iter().all(|n| n == 1), "each site filled exactly once: {summary}");
    // Phase after phase, docked boats go home and passive modules take their sites.
    assert!(summary["recycled"].as_u64().is_some_and(|n| n >= 27), "boats recycled in phases: {summary}");
}

fn tail(text: &str) -> &str {
    let start = text.len().saturating_sub(4000);
    let start = (start..text.len()).find(|&i| text.is_char_boundary(i)).unwrap_or(text.len());
    &text[start..]
}
