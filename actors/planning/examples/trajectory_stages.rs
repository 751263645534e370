//! Times the stages of the 1,000-boat trajectory plan, fast and reference (for profiling with
//! `perf record`; `flotilla bench plan` is the benchmark).

use std::time::Instant;

use flotilla_planning::{generate, plan_trajectories_by_stage, reference, TrajectoryParams};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let fleet = generate::crossing_fleet(1000, 0x7a11)?;
    let params = TrajectoryParams::default();
    let only_fast = std::env::args().any(|a| a == "--fast");
    for round in 0..2 {
        for fast in [true, false] {
            if !fast && (only_fast || round > 0) {
                continue;
            }
            let mut last = Instant::now();
            let mut stages = Vec::new();
            let mut done = |stage| {
                stages.push((stage, last.elapsed()));
                last = Instant::now();
            };
            let plan = if fast {
                plan_trajectories_by_stage(
                    &fleet.boats,
                    &fleet.goals,
                    &fleet.obstacles,
                    params,
                    &mut done,
                )?
            } else {
                reference::plan_trajectories_by_stage(
                    &fleet.boats,
                    &fleet.goals,
                    &fleet.obstacles,
                    params,
                    &mut done,
                )?
            };
            eprintln!(
                "{} {:?}; max {:.6} sumsq {:.6} makespan {:.0}",
                if fast { "fast" } else { "reference" },
                stages,
                plan.max_length,
                plan.sum_of_squared_lengths,
                plan.makespan
            );
        }
    }
    Ok(())
}
