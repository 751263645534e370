//! `flotilla bench ...`: one module per benchmark.

use std::io::Write;
use std::process::ExitCode;

use clap::Subcommand;

mod assembly;
mod assign;
mod clock;
mod ipc;
mod ipc_payload;
mod latency;
mod plan;
mod pool;
mod raw_iceoryx2;
mod replan;
mod restart;
mod waves;

/// The benchmarks `flotilla bench` runs.
#[derive(Subcommand)]
pub enum Command {
    /// One-way latency: Flotilla topic, raw iceoryx2, zenoh over loopback TCP, UDP loopback.
    Ipc(ipc::Args),
    /// SIGKILL of an actor to its replacement publishing again.
    Restart(restart::Args),
    /// Assembly plan and best seed for 1,000 / 10,000 / 14,500 sites.
    Plan(plan::Args),
    /// Generated blueprints assembled in the full simulation, in lock step, one after another.
    Assembly(assembly::Args),
    /// Assignment (sum and bottleneck) against scipy's linear_sum_assignment.
    Assign(assign::Args),
    /// Fleet clock error against the truth, beside chrony, through an emulated link.
    Clock(clock::Args),
    /// Pool physics step cost per boat, and localization RMSE (Kalman against low-pass).
    Pool(pool::Args),
    /// One REPLAN's trajectory question: the planner actor over iceoryx2 against in process.
    Replan(replan::Args),
    /// Wave response of a 1,000-module raft across 50 frequencies: band LU against dense LU.
    Waves(waves::Args),
}

/// Runs one benchmark, its figures to `out` and its setup notes to `err`.
pub fn run(command: Command, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<ExitCode> {
    match command {
        Command::Ipc(args) => ipc::run(args, out),
        Command::Restart(args) => restart::run(args, out),
        Command::Plan(args) => plan::run(args, out),
        Command::Assembly(args) => assembly::run(args, out),
        Command::Assign(args) => assign::run(args, out, err),
        Command::Clock(args) => clock::run(args, out, err),
        Command::Pool(args) => pool::run(args, out),
        Command::Replan(args) => replan::run(args, out),
        Command::Waves(args) => waves::run(args, out),
    }
}
