//! `flotilla bench plan [--json] [--trajectory-only]`: the trajectory plan for 1,000 boats, its
//! stages timed apart, beside the reference implementation (the previous algorithms) in the same
//! run; then assembly plan and best-seed times for brick rectangles of
//! 1,000, 10,000 and 14,500 sites, beside the paper's figure; then blueprints with holes
//! (enclosed basins) against their targets, with the disassembly search alone beside the default
//! planner.
//!
//! The rectangles are 100 modules wide (rows alternately shifted by half a module) of 10, 100
//! and 145 rows: a pool-scale 48 m wide platform, or at full scale a 610 m wide deployment of one
//! container ship's 14,500 modules. The blueprints with holes are a 60 x 36 rectangle with six
//! 4 x 6 basins (2,016 sites) and random 120-module shapes with two small enclosed basins.

use std::io::Write;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use flotilla_planning::{
    best_seed, best_seed_with, generate, plan_trajectories_by_stage, reference, BestSeedOptions,
    Blueprint, Method, Planner, SiteId, Stage, TrajectoryParams, TrajectoryPlan, DEFAULT_MAX_SEEDS,
};
use serde_json::json;

#[derive(clap::Args)]
pub struct Args {
    /// Print one JSON object as the last line.
    #[arg(long)]
    json: bool,
    /// Only the trajectory plan (skip the assembly plans and best seeds).
    #[arg(long)]
    trajectory_only: bool,
}

const WIDTH: usize = 100;
const ROWS: [usize; 3] = [10, 100, 145];
/// The paper: plan of 10,000 sites in 0.61 s on a 2.53 GHz CPU.
const PAPER_PLAN_10000_MS: f64 = 610.0;
const PLAN_REPEATS: usize = 5;

pub fn run(args: Args, out: &mut dyn Write) -> anyhow::Result<ExitCode> {
    let trajectory = trajectory(out)?;
    if args.trajectory_only {
        if args.json {
            writeln!(out, "{}", json!({ "trajectory": trajectory }))?;
        }
        return Ok(ExitCode::SUCCESS);
    }
    writeln!(out)?;
    let mut cases = Vec::new();
    writeln!(
        out,
        "{:>7} {:>10} {:>14} {:>7} {:>10} {:>8} {:>7}",
        "sites", "plan ms", "best seed ms", "height", "ecc bound", "seeds", "proven"
    )?;
    for rows in ROWS {
        let blueprint =
            Blueprint::parse(&generate::rectangle(rows, WIDTH)).context("generated blueprint")?;
        let sites = blueprint.sites().len();
        let planner = Planner::new(&blueprint);
        let centre = (rows / 2) * WIDTH + WIDTH / 2;
        let mut times = Vec::new();
        for _ in 0..PLAN_REPEATS {
            let started = Instant::now();
            planner
                .plan(SiteId(centre))
                .context("plan of the centre seed")?;
            times.push(started.elapsed().as_secs_f64() * 1e3);
        }
        times.sort_by(f64::total_cmp);
        let plan_ms = times[times.len() / 2];
        let started = Instant::now();
        let best = best_seed(&blueprint).context("best seed")?;
        let best_seed_ms = started.elapsed().as_secs_f64() * 1e3;
        writeln!(
            out,
            "{sites:>7} {plan_ms:>10.2} {best_seed_ms:>14.1} {:>7} {:>10} {:>8} {:>7}",
            best.plan.height, best.eccentricity_bound, best.seeds_planned, best.proven_best
        )?;
        cases.push(json!({
            "sites": sites,
            "plan_ms": plan_ms,
            "best_seed_ms": best_seed_ms,
            "height": best.plan.height,
            "eccentricity_bound": best.eccentricity_bound,
            "seed_eccentricity": best.eccentricity,
            "seeds_planned": best.seeds_planned,
            "proven_best": best.proven_best,
        }));
    }
    writeln!(out,
        "plan: median of {PLAN_REPEATS} from the middle site; best seed: at most {DEFAULT_MAX_SEEDS} seeds in increasing \
         eccentricity (proven: the eccentricity bound ruled out every other seed)"
    )?;
    if let Some(case) = cases.iter().find(|c| c["sites"] == 10_000) {
        let ours = case["plan_ms"].as_f64().unwrap_or(f64::NAN);
        writeln!(out,
            "paper: plan of 10,000 sites in {PAPER_PLAN_10000_MS} ms (2.53 GHz); here {ours:.2} ms, {:.0}x faster",
            PAPER_PLAN_10000_MS / ours
        )?;
    }
    let holes = holes(out)?;
    if args.json {
        writeln!(
            out,
            "{}",
            json!({"trajectory": trajectory, "cases": cases, "holes": holes, "paper_plan_10000_ms": PAPER_PLAN_10000_MS})
        )?;
    }
    Ok(ExitCode::SUCCESS)
}

const TRAJECTORY_BOATS: usize = 1000;
const TRAJECTORY_REPEATS: usize = 5;
/// Issue 20: a 1,000-boat trajectory plan in under half a second.
const TARGET_TRAJECTORY_MS: f64 = 500.0;
const STAGES: [(Stage, &str); 5] = [
    (Stage::Visibility, "visibility graph"),
    (Stage::Dijkstra, "dijkstra (cost matrix)"),
    (Stage::Assignment, "assignment"),
    (Stage::Paths, "paths"),
    (Stage::Schedule, "schedule"),
];

/// One timed run: wall ms per stage, total wall ms, the thread's CPU ms, the plan.
struct Run {
    stages: Vec<f64>,
    total_ms: f64,
    cpu_ms: f64,
    plan: TrajectoryPlan,
}

/// The 1,000-boat trajectory plan (`generate::crossing_fleet`: boats in the west of a 120 m x
/// 60 m pool, goals in the east, four pillars between), the fast planner (median of
/// [`TRAJECTORY_REPEATS`] by total) beside `flotilla_planning::reference` (the previous
/// algorithms: every visible corner pair, a dense Dijkstra per boat and again per path,
/// cold-start Jonker-Volgenant, a schedule re-checking every pair with allocations) on the same
/// instance. Fails if the two disagree on the assignment's cost.
fn trajectory(out: &mut dyn Write) -> anyhow::Result<serde_json::Value> {
    let fleet = generate::crossing_fleet(TRAJECTORY_BOATS, 0x7a11).context("benchmark fleet")?;
    let params = TrajectoryParams::default();
    let timed = |fast: bool| -> anyhow::Result<Run> {
        let mut stages = Vec::new();
        let cpu = thread_cpu_ms();
        let started = Instant::now();
        let mut last = started;
        let mut done = |_: Stage| {
            let now = Instant::now();
            stages.push((now - last).as_secs_f64() * 1e3);
            last = now;
        };
        let plan = if fast {
            plan_trajectories_by_stage(
                &fleet.boats,
                &fleet.goals,
                &fleet.obstacles,
                params,
                &mut done,
            )
        } else {
            reference::plan_trajectories_by_stage(
                &fleet.boats,
                &fleet.goals,
                &fleet.obstacles,
                params,
                &mut done,
            )
        }
        .context("trajectory plan")?;
        let total_ms = started.elapsed().as_secs_f64() * 1e3;
        Ok(Run {
            stages,
            total_ms,
            cpu_ms: thread_cpu_ms() - cpu,
            plan,
        })
    };
    let mut runs = (0..TRAJECTORY_REPEATS)
        .map(|_| timed(true))
        .collect::<anyhow::Result<Vec<_>>>()?;
    runs.sort_by(|a, b| a.total_ms.total_cmp(&b.total_ms));
    let fast = runs.swap_remove(runs.len() / 2);
    let baseline = timed(false)?;
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0);
    if !same(fast.plan.max_length, baseline.plan.max_length)
        || !same(
            fast.plan.sum_of_squared_lengths,
            baseline.plan.sum_of_squared_lengths,
        )
    {
        anyhow::bail!(
            "the fast planner's assignment (longest {}, sum of squares {}) differs from the reference's ({}, {})",
            fast.plan.max_length,
            fast.plan.sum_of_squared_lengths,
            baseline.plan.max_length,
            baseline.plan.sum_of_squared_lengths
        );
    }
    writeln!(out, "trajectory plan for {TRAJECTORY_BOATS} boats (wall ms; fast: median of {TRAJECTORY_REPEATS}; baseline: the reference implementation, flotilla_planning::reference, once):")?;
    writeln!(
        out,
        "{:<24} {:>10} {:>10} {:>8}",
        "stage", "fast", "baseline", "speedup"
    )?;
    let mut stage_json = serde_json::Map::new();
    for (k, (_, name)) in STAGES.iter().enumerate() {
        let (ours, theirs) = (fast.stages[k], baseline.stages[k]);
        writeln!(
            out,
            "{name:<24} {ours:>10.1} {theirs:>10.1} {:>7.1}x",
            theirs / ours
        )?;
        stage_json.insert(
            (*name).split(' ').next().unwrap_or(name).to_string(),
            json!({"fast_ms": ours, "baseline_ms": theirs}),
        );
    }
    writeln!(
        out,
        "{:<24} {:>10.1} {:>10.1} {:>7.1}x",
        "total",
        fast.total_ms,
        baseline.total_ms,
        baseline.total_ms / fast.total_ms
    )?;
    writeln!(
        out,
        "{:<24} {:>10.1} {:>10.1} {:>7.1}x",
        "total, thread CPU",
        fast.cpu_ms,
        baseline.cpu_ms,
        baseline.cpu_ms / fast.cpu_ms
    )?;
    writeln!(out,
        "same assignment cost: longest path {:.3} m, sum of squares {:.3} m^2; makespan {:.0} s (reference {:.0} s); target < {TARGET_TRAJECTORY_MS} ms",
        fast.plan.max_length,
        fast.plan.sum_of_squared_lengths,
        fast.plan.makespan,
        baseline.plan.makespan
    )?;
    Ok(json!({
        "boats": TRAJECTORY_BOATS,
        "fast_ms": fast.total_ms,
        "fast_cpu_ms": fast.cpu_ms,
        "baseline_ms": baseline.total_ms,
        "baseline_cpu_ms": baseline.cpu_ms,
        "baseline": "flotilla_planning::reference (the previous algorithms)",
        "speedup": baseline.total_ms / fast.total_ms,
        "stages": stage_json,
        "max_length_m": fast.plan.max_length,
        "sum_of_squared_lengths_m2": fast.plan.sum_of_squared_lengths,
        "makespan_s": fast.plan.makespan,
        "baseline_makespan_s": baseline.plan.makespan,
        "target_ms": TARGET_TRAJECTORY_MS,
    }))
}

/// CPU time of the calling thread (ms): on a machine shared with other work the wall time
/// includes waiting for a core.
fn thread_cpu_ms() -> f64 {
    use rustix::time::{clock_gettime_dynamic, ClockId, DynamicClockId};
    // The fallible variant: the plain one panics where the kernel lacks the clock.
    let Ok(time) = clock_gettime_dynamic(DynamicClockId::Known(ClockId::ThreadCPUTime)) else {
        return f64::NAN;
    };
    time.tv_sec as f64 * 1e3 + time.tv_nsec as f64 / 1e6
}

/// Random 120-module shapes with two basins timed (the median is reported).
const RANDOM_SHAPES: u64 = 5;
/// Targets of issue 13 in ms: one seed and auto seed of the six-basin rectangle, auto seed of
/// the 120-module shape.
const TARGET_SIX_ONE_MS: f64 = 50.0;
const TARGET_SIX_AUTO_MS: f64 = 1000.0;
const TARGET_RANDOM_AUTO_MS: f64 = 50.0;

/// Blueprints with holes: the default planner (level builder, disassembly where it stalls)
/// beside the disassembly search alone.
fn holes(out: &mut dyn Write) -> anyhow::Result<Vec<serde_json::Value>> {
    writeln!(out)?;
    writeln!(out, "blueprints with holes (enclosed basins):")?;
    writeln!(
        out,
        "{:<26} {:>6} {:<12} {:>10} {:>14} {:>7} {:>9} {:>6} {:>7}",
        "blueprint",
        "sites",
        "planner",
        "plan ms",
        "best seed ms",
        "height",
        "bound",
        "seeds",
        "proven"
    )?;
    let six = Blueprint::parse(&generate::six_basins()).context("six-basin blueprint")?;
    let mut rows = Vec::new();
    for method in [Method::Auto, Method::Disassembly] {
        let planner = Planner::new(&six).with_method(method);
        // One seed: the middle site.
        let seed = SiteId(six.sites().len() / 2);
        let mut times = Vec::new();
        for _ in 0..PLAN_REPEATS {
            let started = Instant::now();
            planner
                .plan(seed)
                .context("plan of the six-basin blueprint")?;
            times.push(started.elapsed().as_secs_f64() * 1e3);
        }
        times.sort_by(f64::total_cmp);
        let plan_ms = times[times.len() / 2];
        let started = Instant::now();
        let best = best_seed_with(&planner, BestSeedOptions::default())
            .context("best seed of the six-basin blueprint")?;
        let best_ms = started.elapsed().as_secs_f64() * 1e3;
        rows.push((
            "60 x 36, six basins",
            six.sites().len(),
            method,
            plan_ms,
            best_ms,
            best,
        ));
    }
    for method in [Method::Auto, Method::Disassembly] {
        let mut plan_times = Vec::new();
        let mut best_times = Vec::new();
        let mut bests = Vec::new();
        for shape in 0..RANDOM_SHAPES {
            let blueprint = Blueprint::parse(&generate::random_shape(shape, 120, 2))
                .context("random blueprint with basins")?;
            let planner = Planner::new(&blueprint).with_method(method);
            let started = Instant::now();
            planner
                .plan(SiteId(60))
                .context("plan of a random blueprint with basins")?;
            plan_times.push(started.elapsed().as_secs_f64() * 1e3);
            let started = Instant::now();
            let best = best_seed_with(&planner, BestSeedOptions::default())
                .context("best seed of a random blueprint with basins")?;
            best_times.push(started.elapsed().as_secs_f64() * 1e3);
            bests.push(best);
        }
        let median = |times: &mut Vec<f64>| {
            times.sort_by(f64::total_cmp);
            times[times.len() / 2]
        };
        let best_ms = median(&mut best_times);
        let plan_ms = median(&mut plan_times);
        // Heights, bounds and seeds of the shape with the median height.
        let index = bests.len() / 2;
        bests.sort_by_key(|b| b.plan.height);
        rows.push((
            "120 random, two basins",
            120,
            method,
            plan_ms,
            best_ms,
            bests.swap_remove(index),
        ));
    }
    let mut cases = Vec::new();
    for (name, sites, method, plan_ms, best_ms, best) in rows {
        let method_name = match method {
            Method::Auto => "default",
            Method::Disassembly => "disassembly",
        };
        writeln!(out,
            "{name:<26} {sites:>6} {method_name:<12} {plan_ms:>10.2} {best_ms:>14.1} {:>7} {:>9} {:>6} {:>7}",
            best.plan.height, best.eccentricity_bound, best.seeds_planned, best.proven_best
        )?;
        cases.push(json!({
            "blueprint": name,
            "sites": sites,
            "planner": method_name,
            "plan_ms": plan_ms,
            "best_seed_ms": best_ms,
            "height": best.plan.height,
            "height_lower_bound": best.eccentricity_bound,
            "seeds_planned": best.seeds_planned,
            "proven_best": best.proven_best,
        }));
    }
    writeln!(out,
        "plan: one seed (six basins: median of {PLAN_REPEATS} from the middle site; random: seed 60, median of \
         {RANDOM_SHAPES} shapes); best seed: at most {DEFAULT_MAX_SEEDS} seeds, random shapes the median of {RANDOM_SHAPES}; \
         bound: smallest eccentricity. Targets: six basins one seed < {TARGET_SIX_ONE_MS} ms, auto < \
         {TARGET_SIX_AUTO_MS} ms; random auto < {TARGET_RANDOM_AUTO_MS} ms"
    )?;
    Ok(cases)
}
