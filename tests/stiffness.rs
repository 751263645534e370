//! Active stiffness end to end (paper VIII-4): scenario stiffness20 short, 20 boats placed docked
//! in the pool's 1 m waves, the stiffness actor commanded from soft to the paper's 2 kN m/rad
//! halfway; and `flotilla stiffness set` refusing what it cannot do before it reaches a fleet.

mod support;

use std::process::Command;
use std::time::{Duration, Instant};

use support::number;

#[test]
fn stiffening_the_docked_raft_cuts_relative_motion_and_roll_and_the_change_takes_under_a_second() {
    let out = std::env::temp_dir().join(support::unique("stiffness20-"));
    let started = Instant::now();
    // Half speed and ten boats a host: 20 boats and their gateways share two cores, and the
    // change time is pool time, which a lagging pool stretches.
    let run = support::sim(
        &[
            "--scenario",
            "stiffness20",
            "--sim-seconds",
            "16",
            "--speed",
            "0.5",
            "--boats-per-host",
            "10",
            "--timeout",
            "240",
        ],
        &out,
    );
    let summary = &run.summary;
    assert!(run.ok, "sim failed: {summary}\nstderr:\n{}", run.stderr);
    assert!(started.elapsed() < Duration::from_secs(280));
    assert_eq!(summary["docked_joints"], 27, "{summary}");
    let (low, high) = (
        number(summary, "relative_motion_low_m"),
        number(summary, "relative_motion_high_m"),
    );
    assert!(
        low > 3.0 * high,
        "relative motion {low} m soft, {high} m stiff"
    );
    assert!(
        number(summary, "roll_low_rad") > number(summary, "roll_high_rad"),
        "{summary}"
    );
    let change = number(summary, "stiffness_change_s");
    assert!(
        change > 0.0 && change < 1.0,
        "the change took {change} s of pool time: {summary}"
    );
    assert!(out.join("stiffness.svg").exists());
}

#[test]
fn stiffness_set_refuses_out_of_range_and_malformed_maps_without_a_fleet() {
    let set = |args: &[&str]| {
        Command::new(support::FLOTILLA)
            .args(["stiffness", "set"])
            .args(args)
            .output()
            .expect("flotilla runs")
    };
    let too_stiff = set(&["--uniform", "50000"]);
    assert!(!too_stiff.status.success());
    let stderr = String::from_utf8_lossy(&too_stiff.stderr);
    assert!(stderr.contains("outside the connector's range"), "{stderr}");
    let map = std::env::temp_dir().join(support::unique("bad-map-"));
    std::fs::write(&map, "uniform = \"stiff\"\n").unwrap();
    let malformed = set(&["--map", map.to_str().unwrap()]);
    assert!(!malformed.status.success());
    assert!(!String::from_utf8_lossy(&malformed.stderr).contains("panicked"));
    assert!(!set(&[]).status.success(), "a map is required");
    let _ = std::fs::remove_file(&map);
}

#[test]
fn stiffness_set_on_a_running_tree_reaches_its_stiffness_actor_through_the_control_plane() {
    let tree = support::Tree::up(
        "stiffset",
        "[[child]]\nname = \"stiffness\"\nactor = \"stiffness\"\nargs = [\"--boats\", \"4\"]\n",
    );
    tree.wait_for(
        Duration::from_secs(20),
        "the stiffness actor running",
        |t| t.actor("stiffness")["state"] == "running",
    );
    let (ok, stdout, stderr) = tree.cli(&["stiffness", "set", "--uniform", "1500"]);
    assert!(ok, "stiffness set fails: {stderr}");
    assert!(stdout.contains("stiffness map sent"), "{stdout}");
    // No pool runs in this tree: the actor holds the map for the pool's first frame, and says so.
    tree.wait_for(Duration::from_secs(10), "the map in the actor's log", |t| {
        t.log("stiffness")
            .lines()
            .any(|l| l.contains("held until the pool's first frame") && l.contains("1500"))
    });
    let (ok, _, stderr) = tree.cli(&["stiffness", "set", "--uniform", "-3"]);
    assert!(!ok, "a negative stiffness is refused");
    assert!(stderr.contains("not negative"), "{stderr}");
    assert_eq!(tree.restarts("stiffness"), 0);
}
