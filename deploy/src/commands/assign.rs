//! `flotilla assign --costs FILE --n N --objective sum|bottleneck [--json]`: solves an n x n
//! assignment problem stored as little-endian f64, row-major (row = boat, column = goal).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use flotilla_planning::{solve_bottleneck, solve_sum, Costs};
use flotilla_runtime::bounded_read::{read_bounded, MAX_INPUT_BYTES};
use serde_json::json;

use super::cost_file::decode_costs;

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum Objective {
    /// Minimum total cost.
    Sum,
    /// Minimum largest cost, ties broken by minimum sum of squares.
    Bottleneck,
}

#[derive(clap::Args)]
pub struct Args {
    /// Matrix file: n*n little-endian f64, row-major.
    #[arg(long)]
    costs: PathBuf,
    /// Number of boats (rows) and goals (columns).
    #[arg(long)]
    n: usize,
    #[arg(long, value_enum)]
    objective: Objective,
    /// Print one JSON object {n, objective, total_cost, max_cost, assignment, seconds}.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let name = args.costs.display().to_string();
    let bytes = read_bounded(&args.costs, MAX_INPUT_BYTES)?;
    let values =
        decode_costs(&bytes, args.n).with_context(|| format!("{name}: not a cost matrix"))?;
    let costs = Costs {
        values: &values,
        rows: args.n,
        cols: args.n,
    };
    let started = Instant::now();
    let result = match args.objective {
        Objective::Sum => solve_sum(costs),
        Objective::Bottleneck => solve_bottleneck(costs),
    }
    .with_context(|| format!("{name}: no assignment"))?;
    let seconds = started.elapsed().as_secs_f64();
    let assignment: Vec<usize> = result
        .columns
        .iter()
        .map(|c| c.unwrap_or(usize::MAX))
        .collect();
    let objective = match args.objective {
        Objective::Sum => "sum",
        Objective::Bottleneck => "bottleneck",
    };
    if args.json {
        let value = json!({
            "n": args.n,
            "objective": objective,
            "total_cost": result.total_cost,
            "max_cost": result.max_cost,
            "assignment": assignment,
            "seconds": seconds,
        });
        println!("{value}");
    } else {
        println!(
            "objective {objective}, n = {}, solved in {:.3} ms",
            args.n,
            seconds * 1e3
        );
        println!("total_cost {}", result.total_cost);
        println!("max_cost {}", result.max_cost);
        let shown: Vec<String> = assignment
            .iter()
            .enumerate()
            .map(|(row, col)| format!("{row}->{col}"))
            .collect();
        println!("assignment (boat->goal): {}", shown.join(" "));
    }
    Ok(ExitCode::SUCCESS)
}
