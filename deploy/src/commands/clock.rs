//! `flotilla clock status`: the fleet clock models published on this host.

use std::process::ExitCode;

use anyhow::Context;
use flotilla_clock::{published_prefixes, ClockStatus, FleetClock};

use flotilla_control_plane::client::{request, Target};
use flotilla_control_plane::clock_entry::clock_entry;
use flotilla_control_plane::protocol::{Reply, Request};

#[derive(clap::Subcommand)]
pub enum Command {
    /// Each host's offset, drift, bound, samples used and last sync.
    Status(StatusArgs),
}

#[derive(clap::Args)]
pub struct StatusArgs {
    /// Only the model of this deployment prefix (default: every model in /dev/shm).
    #[arg(long, conflicts_with = "host")]
    prefix: Option<String>,
    /// The running tree of this host (here or, over zenoh, on another computer) reports its model.
    #[arg(long)]
    host: Option<String>,
    /// zenoh endpoint to reach a host that does not run on this computer.
    #[arg(long, env = "FLOTILLA_CONNECT", default_value = "tcp/127.0.0.1:7447")]
    connect: String,
    #[command(flatten)]
    tls: flotilla_control_plane::certs::Identity,
    /// One JSON object: {"clocks": [{"prefix", "synced", "offset_ns", "drift_ppm", "bound_ns", ...}]}.
    #[arg(long)]
    json: bool,
}

pub fn run(command: Command) -> anyhow::Result<ExitCode> {
    match command {
        Command::Status(args) => status(args),
    }
}

fn status(args: StatusArgs) -> anyhow::Result<ExitCode> {
    if let Some(host) = &args.host {
        let target = Target {
            host: Some(host.clone()),
            connect: args.connect.clone(),
            tls: args.tls.clone(),
        };
        return remote_status(&target, args.json);
    }
    let prefixes = match args.prefix {
        Some(prefix) => vec![prefix],
        None => published_prefixes().context("listing /dev/shm")?,
    };
    let mut clocks = Vec::new();
    for prefix in prefixes {
        let status = FleetClock::open(&prefix)?
            .status()
            .with_context(|| format!("reading the clock model of prefix {prefix}"))?;
        clocks.push((prefix, status));
    }
    if args.json {
        let entries: Vec<serde_json::Value> = clocks
            .iter()
            .map(|(prefix, status)| clock_entry(prefix, status))
            .collect();
        println!("{}", serde_json::json!({ "clocks": entries }));
    } else if clocks.is_empty() {
        println!("no fleet clock models in /dev/shm (is a clock client running?)");
    } else {
        print_table(&clocks);
    }
    Ok(if clocks.is_empty() {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}

/// Asks a host's `flotilla up` for its clock model.
fn remote_status(target: &Target, json: bool) -> anyhow::Result<ExitCode> {
    request(target, &Request::Clock, |reply| match reply {
        Reply::Clock { host, clock } if json => {
            println!("{}", serde_json::json!({ "host": host, "clocks": [clock] }));
            Ok(())
        }
        Reply::Clock { host, clock } => {
            println!("host {host}: {clock}");
            Ok(())
        }
        Reply::Error { message } => anyhow::bail!("{message}"),
        other => anyhow::bail!("unexpected reply: {other:?}"),
    })?;
    Ok(ExitCode::SUCCESS)
}

fn print_table(clocks: &[(String, ClockStatus)]) {
    println!(
        "{:<20} {:>7} {:>16} {:>11} {:>12} {:>8} {:>11} {:>10}",
        "PREFIX", "CLIENT", "OFFSET", "DRIFT", "BOUND", "SAMPLES", "MIN DELAY", "LAST SYNC"
    );
    for (prefix, status) in clocks {
        let client = if status.publisher_running {
            "running"
        } else {
            "stopped"
        };
        if !status.synced {
            println!("{prefix:<20} {client:>7} {:>16}", "not synced");
            continue;
        }
        println!(
            "{:<20} {:>7} {:>16} {:>11} {:>12} {:>8} {:>11} {:>10}",
            prefix,
            client,
            format!("{:+.3} ms", status.offset_ns as f64 / 1e6),
            format!("{:+.3} ppm", status.drift_ppm),
            format!("±{:.1} µs", status.bound_ns as f64 / 1e3),
            status.samples_used,
            format!("{:.3} ms", status.min_delay_ns as f64 / 1e6),
            format!("{:.1} s ago", status.since_last_sync_s),
        );
    }
}
