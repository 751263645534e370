//! `flotilla`: the CLI and every actor kind in one binary, so deploying to a boat is copying one file.

mod actors;
mod commands;

use std::process::ExitCode;

use clap::{Parser, Subcommand};
// The CLI checks its numbers as the actors do (`crate::numbers::...` in the value parsers).
use flotilla_runtime::numbers;

#[derive(Parser)]
#[command(
    name = "flotilla",
    version,
    about = "Self-assembling robotic boat fleets: runtime, planners and simulation"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a host's supervision tree from its launch manifest (foreground; Ctrl-C stops it).
    Up(commands::up::Args),
    /// The running tree: each actor's state, pid, restarts, uptime and last exit.
    Status(flotilla_control_plane::tree::StatusArgs),
    /// An actor's captured log.
    Logs(flotilla_control_plane::tree::LogsArgs),
    /// SIGKILL an actor (fault injection); its supervisor reacts as to any crash.
    Kill(flotilla_control_plane::tree::ActorArgs),
    /// Stop an actor gracefully and start it again.
    Restart(flotilla_control_plane::tree::ActorArgs),
    /// Stop the running tree.
    Down(flotilla_control_plane::tree::DownArgs),
    /// Run one actor process (supervisors start these).
    #[command(subcommand)]
    Actor(actors::Kind),
    /// The assembly plan of a blueprint (precedence DAG, levels, best seed).
    Plan(flotilla_sim::plan::Args),
    /// Solve an assignment problem on an n x n cost matrix (little-endian f64, row-major).
    Assign(commands::assign::Args),
    /// Fleet clock status of this or another host.
    #[command(subcommand)]
    Clock(commands::clock::Command),
    /// Benchmarks; each prints its figures beside its baseline measured in the same run.
    #[command(subcommand)]
    Bench(flotilla_sim::bench::Command),
    /// The whole fleet simulated on this machine as supervised actor processes.
    Sim(flotilla_sim::Args),
    /// A fleet's certificates for mutual TLS: a CA, and one key and certificate per host.
    #[command(subcommand)]
    Certs(commands::certs::Command),
    /// An assembled structure's linear response to regular waves: RAOs and connection loads.
    Waves(flotilla_sim::waves::Args),
    /// What a coordinator decided: its journal, one JSON line per step (`--site`, `--boat`).
    Journal(commands::journal::Args),
    /// A host's topics as its actors measure them: list, echo, hz, bw.
    #[command(subcommand)]
    Topic(flotilla_dashboard::topic::Command),
    /// Every local host's actors: state, restarts, CPU, memory and publish rates.
    Top(flotilla_dashboard::top::Args),
    /// A live web page of the fleet and its JSON API, from every host's telemetry.
    Dashboard(flotilla_dashboard::Args),
    /// Active stiffness of a running fleet's connections (through the control plane).
    #[command(subcommand)]
    Stiffness(commands::stiffness::Command),
    /// Record a host's topics into an MCAP file (JSON with JSON schemas, Foxglove channels).
    Record(flotilla_recorder::cli::Args),
    /// Serve a host's topics live to Foxglove over its WebSocket protocol (the recording's channels).
    Foxglove(flotilla_recorder::cli::FoxgloveArgs),
    /// Republish a recording into a running host's topics on its recorded timing.
    Replay(commands::replay::Args),
    /// Traces of messages across actors and hosts (a REPLAN's timeline), from a recording.
    #[command(subcommand)]
    Trace(commands::trace::Command),
}

fn main() -> ExitCode {
    // Die quietly when a reader such as `head` closes the pipe, as command-line tools do.
    // Neither rustix nor nix restores a default disposition without unsafe.
    // SAFETY: SIG_DFL runs no code in the signal context, so no handler can be unsound.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Actor(kind) => return actors::run_kind(kind),
        command => dispatch(command),
    };
    match result {
        Ok(code) => code,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::FAILURE
        }
    }
}

/// Runs every command but `actor`; the libraries write to the stdout and stderr handed in.
fn dispatch(command: Command) -> anyhow::Result<ExitCode> {
    // The commands watch or launch the fleet: what they read takes part in no trace.
    flotilla_transports::trace::observe_only();
    let out = &mut std::io::stdout();
    let err = &mut std::io::stderr();
    Ok(match command {
        Command::Up(args) => commands::up::run(args)?,
        Command::Status(args) => flotilla_control_plane::tree::status(args, out)?,
        Command::Logs(args) => flotilla_control_plane::tree::logs(args, out)?,
        Command::Kill(args) => flotilla_control_plane::tree::kill(args, out)?,
        Command::Restart(args) => flotilla_control_plane::tree::restart(args, out)?,
        Command::Down(args) => flotilla_control_plane::tree::down(args, out)?,
        Command::Actor(kind) => actors::run_kind(kind),
        Command::Plan(args) => flotilla_sim::plan::run(args, out)?,
        Command::Assign(args) => commands::assign::run(args)?,
        Command::Clock(command) => commands::clock::run(command)?,
        Command::Bench(command) => flotilla_sim::bench::run(command, out, err)?,
        Command::Sim(args) => commands::sim::run(args)?,
        Command::Certs(command) => commands::certs::run(command)?,
        Command::Waves(args) => flotilla_sim::waves::run(args, out)?,
        Command::Journal(args) => commands::journal::run(args)?,
        Command::Stiffness(command) => commands::stiffness::run(command)?,
        Command::Dashboard(args) => flotilla_dashboard::run(args, out)?,
        Command::Topic(command) => flotilla_dashboard::topic::run(command, out)?,
        Command::Top(args) => flotilla_dashboard::top::run(args, out)?,
        Command::Record(args) => commands::record::run(args)?,
        Command::Replay(args) => commands::replay::run(args)?,
        Command::Foxglove(args) => commands::record::foxglove(args)?,
        Command::Trace(command) => commands::trace::run(command)?,
    })
}
