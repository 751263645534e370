//! `flotilla bench plan [--json]`: assembly plan and best-seed times for brick rectangles of
//! 1,000, 10,000 and 14,500 sites, beside the paper's figure.
//!
//! The blueprints are rectangles 100 modules wide (rows alternately shifted by half a module)
//! of 10, 100 and 145 rows: a pool-scale 48 m wide platform, or at full scale a 610 m wide
//! deployment of one container ship's 14,500 modules.

use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use flotilla_planning::{best_seed, Blueprint, Planner, DEFAULT_MAX_SEEDS};
use serde_json::json;

#[derive(clap::Args)]
pub struct Args {
    /// Print one JSON object as the last line.
    #[arg(long)]
    json: bool,
}

const WIDTH: usize = 100;
const ROWS: [usize; 3] = [10, 100, 145];
/// The paper: plan of 10,000 sites in 0.61 s on a 2.53 GHz CPU.
const PAPER_PLAN_10000_MS: f64 = 610.0;
const PLAN_REPEATS: usize = 5;

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let mut cases = Vec::new();
    println!(
        "{:>7} {:>10} {:>14} {:>7} {:>10} {:>8} {:>7}",
        "sites", "plan ms", "best seed ms", "height", "ecc bound", "seeds", "proven"
    );
    for rows in ROWS {
        let blueprint = Blueprint::parse(&rectangle(rows, WIDTH)).context("generated blueprint")?;
        let sites = blueprint.sites().len();
        let planner = Planner::new(&blueprint);
        let centre = (rows / 2) * WIDTH + WIDTH / 2;
        let mut times = Vec::new();
        for _ in 0..PLAN_REPEATS {
            let started = Instant::now();
            planner.plan(centre).context("plan of the centre seed")?;
            times.push(started.elapsed().as_secs_f64() * 1e3);
        }
        times.sort_by(f64::total_cmp);
        let plan_ms = times[times.len() / 2];
        let started = Instant::now();
        let best = best_seed(&blueprint).context("best seed")?;
        let best_seed_ms = started.elapsed().as_secs_f64() * 1e3;
        println!(
            "{sites:>7} {plan_ms:>10.2} {best_seed_ms:>14.1} {:>7} {:>10} {:>8} {:>7}",
            best.plan.height, best.eccentricity_bound, best.seeds_planned, best.proven_best
        );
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
    println!(
        "plan: median of {PLAN_REPEATS} from the middle site; best seed: at most {DEFAULT_MAX_SEEDS} seeds in increasing \
         eccentricity (proven: the eccentricity bound ruled out every other seed)"
    );
    if let Some(case) = cases.iter().find(|c| c["sites"] == 10_000) {
        let ours = case["plan_ms"].as_f64().unwrap_or(f64::NAN);
        println!(
            "paper: plan of 10,000 sites in {PAPER_PLAN_10000_MS} ms (2.53 GHz); here {ours:.2} ms, {:.0}x faster",
            PAPER_PLAN_10000_MS / ours
        );
    }
    if args.json {
        println!(
            "{}",
            json!({"cases": cases, "paper_plan_10000_ms": PAPER_PLAN_10000_MS})
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// `rows` rows of `width` modules, odd rows shifted east by half a module.
fn rectangle(rows: usize, width: usize) -> String {
    let mut text = String::with_capacity(rows * (2 * width + 2));
    for row in 0..rows {
        if row % 2 == 1 {
            text.push(' ');
        }
        text.push_str(&"[]".repeat(width));
        text.push('\n');
    }
    text
}
