//! `flotilla bench ...`: one module per benchmark.

use std::process::ExitCode;

use clap::Subcommand;

mod assign;
mod clock;
mod plan;
mod pool;

#[derive(Subcommand)]
pub enum Command {
    /// Assembly plan and best seed for 1,000 / 10,000 / 14,500 sites.
    Plan(plan::Args),
    /// Assignment (sum and bottleneck) against scipy's linear_sum_assignment.
    Assign(assign::Args),
    /// Fleet clock error against the truth, beside chrony, through an emulated link.
    Clock(clock::Args),
    /// Pool physics step cost per boat, and localization RMSE (Kalman against low-pass).
    Pool(pool::Args),
}

pub fn run(command: Command) -> anyhow::Result<ExitCode> {
    match command {
        Command::Plan(args) => plan::run(args),
        Command::Assign(args) => assign::run(args),
        Command::Clock(args) => clock::run(args),
        Command::Pool(args) => pool::run(args),
    }
}
