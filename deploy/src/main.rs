//! `flotilla`: the CLI and every actor kind in one binary, so deploying to a boat is copying one file.

mod bench;
mod commands;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "flotilla", version, about = "Self-assembling robotic boat fleets: runtime, planners and simulation")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The assembly plan of a blueprint (precedence DAG, levels, best seed).
    Plan(commands::plan::Args),
    /// Solve an assignment problem on an n x n cost matrix (little-endian f64, row-major).
    Assign(commands::assign::Args),
    /// Fleet clock status of this or another host.
    #[command(subcommand)]
    Clock(commands::clock::Command),
    /// Benchmarks; each prints its figures beside its baseline measured in the same run.
    #[command(subcommand)]
    Bench(bench::Command),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Plan(args) => commands::plan::run(args),
        Command::Assign(args) => commands::assign::run(args),
        Command::Clock(command) => commands::clock::run(command),
        Command::Bench(command) => bench::run(command),
    };
    match result {
        Ok(code) => code,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::FAILURE
        }
    }
}
