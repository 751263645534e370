//! `flotilla topic list | echo | hz | bw`: a host's topics as its actors measure them (the source
//! statistics on telemetry); only `echo` reads payloads, and only of the telemetry topics, whose
//! types it knows.

use std::collections::BTreeMap;
use std::io::Write;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::bail;
use flotilla_runtime::telemetry::{log_topic, LOG_TOPIC};
use flotilla_runtime::topic_stats::{stats_topic, Direction, STATS_TOPIC};
use flotilla_runtime::tree_telemetry::{tree_topic, TREE_TOPIC};
use flotilla_transports::{Deployment, EncodedSubscriber};
use serde_json::json;

use crate::model::STALE_AFTER;
use crate::stats_watch::{HostChoice, StatsWatch};

/// Reports are once a second: gathering a little longer sees every actor at least once.
const GATHER: Duration = Duration::from_millis(1500);

/// `flotilla topic`'s subcommands.
#[derive(clap::Subcommand)]
pub enum Command {
    /// Every topic an actor of the host publishes or reads, with its publishers and readers.
    List(ListArgs),
    /// Print a telemetry topic's messages as JSON lines (tree, stats, logs).
    Echo(EchoArgs),
    /// The topic's message rate, as its publishers measure it, once a second.
    Hz(RateArgs),
    /// The topic's bandwidth (payload bytes a second), as its publishers measure it.
    Bw(RateArgs),
}

/// `flotilla topic list`'s options.
#[derive(clap::Args)]
pub struct ListArgs {
    /// Which host's topics.
    #[command(flatten)]
    pub host: HostChoice,
    /// One JSON object: `{"host", "topics": [{"name", "rate_hz", "bytes_per_s", "publishers", "subscribers"}]}`.
    #[arg(long)]
    pub json: bool,
}

/// `flotilla topic echo`'s options.
#[derive(clap::Args)]
pub struct EchoArgs {
    /// The telemetry topic to print.
    pub topic: String,
    /// Which host's topic.
    #[command(flatten)]
    pub host: HostChoice,
    /// Stop after this many messages.
    #[arg(long)]
    pub count: Option<u64>,
}

/// `flotilla topic hz` and `bw`'s options.
#[derive(clap::Args)]
pub struct RateArgs {
    /// The topic to measure.
    pub topic: String,
    /// Which host's topic.
    #[command(flatten)]
    pub host: HostChoice,
    /// One JSON object a line: `{"topic", "rate_hz", "bytes_per_s", "publishers"}`.
    #[arg(long)]
    pub json: bool,
    /// Stop after this many lines (default: until Ctrl-C).
    #[arg(long)]
    pub count: Option<u64>,
}

/// Runs a `flotilla topic` subcommand, its lines to `out`.
pub fn run(command: Command, out: &mut dyn Write) -> anyhow::Result<ExitCode> {
    match command {
        Command::List(args) => list(args, out),
        Command::Echo(args) => echo(args, out),
        Command::Hz(args) => rate(args, false, out),
        Command::Bw(args) => rate(args, true, out),
    }
}

fn list(args: ListArgs, out: &mut dyn Write) -> anyhow::Result<ExitCode> {
    let (host, prefix) = args.host.resolve()?;
    let mut watch = StatsWatch::open(&prefix)?;
    watch.gather(GATHER);
    let mut topics: BTreeMap<&str, (Vec<&str>, Vec<&str>)> = BTreeMap::new();
    for (actor, report) in &watch.latest {
        for stat in &report.topics {
            let entry = topics.entry(stat.topic.as_str()).or_default();
            match stat.direction {
                Direction::Publish => entry.0.push(actor),
                Direction::Subscribe => entry.1.push(actor),
            }
        }
    }
    let rows: Vec<_> = topics
        .iter()
        .map(|(name, (publishers, subscribers))| {
            let (rate_hz, bytes_per_s, _) = watch.rate(name).unwrap_or_default();
            json!({"name": name, "rate_hz": rate_hz, "bytes_per_s": bytes_per_s,
                   "publishers": publishers, "subscribers": subscribers})
        })
        .collect();
    if args.json {
        writeln!(out, "{}", json!({"host": host, "topics": rows}))?;
    } else {
        writeln!(
            out,
            "{:<40} {:>9} {:>11}  publishers / readers",
            "topic", "Hz", "B/s"
        )?;
        for row in &rows {
            writeln!(
                out,
                "{:<40} {:>9.2} {:>11.0}  {} / {}",
                row["name"].as_str().unwrap_or(""),
                row["rate_hz"].as_f64().unwrap_or(0.0),
                row["bytes_per_s"].as_f64().unwrap_or(0.0),
                row["publishers"],
                row["subscribers"]
            )?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn rate(args: RateArgs, bandwidth: bool, out: &mut dyn Write) -> anyhow::Result<ExitCode> {
    let (_, prefix) = args.host.resolve()?;
    let mut watch = StatsWatch::open(&prefix)?;
    watch.gather(GATHER);
    let mut printed = 0u64;
    let mut silent = Duration::ZERO;
    loop {
        match watch.rate(&args.topic) {
            Some((rate_hz, bytes_per_s, publishers)) => {
                silent = Duration::ZERO;
                if args.json {
                    writeln!(
                        out,
                        "{}",
                        json!({"topic": args.topic, "rate_hz": rate_hz,
                               "bytes_per_s": bytes_per_s, "publishers": publishers})
                    )?;
                } else if bandwidth {
                    writeln!(
                        out,
                        "{}: {bytes_per_s:.0} B/s ({rate_hz:.2} Hz, {publishers} publishers)",
                        args.topic
                    )?;
                } else {
                    writeln!(
                        out,
                        "{}: {rate_hz:.3} Hz ({publishers} publishers)",
                        args.topic
                    )?;
                }
                printed += 1;
            }
            None => {
                silent += Duration::from_secs(1);
                if silent > STALE_AFTER {
                    bail!(
                        "no actor of this host reports topic {:?} (see `flotilla topic list`)",
                        args.topic
                    );
                }
            }
        }
        if args.count.is_some_and(|count| printed >= count) {
            return Ok(ExitCode::SUCCESS);
        }
        watch.latest.clear();
        watch.gather(Duration::from_secs(1));
    }
}

fn echo(args: EchoArgs, out: &mut dyn Write) -> anyhow::Result<ExitCode> {
    let (_, prefix) = args.host.resolve()?;
    let deployment = Deployment::new(&prefix)?;
    let node = deployment.node(&format!("topic-echo-{}", std::process::id()))?;
    let mut printed = 0u64;
    let mut print = |line: serde_json::Value| {
        // A reader that went away ends the echo.
        if writeln!(out, "{line}").is_err() {
            return true;
        }
        printed += 1;
        args.count.is_some_and(|count| printed >= count)
    };
    macro_rules! echo_loop {
        ($topic:expr) => {{
            let subscriber = EncodedSubscriber::open(&node, &$topic)?;
            loop {
                while let Some(message) = subscriber.next()? {
                    if print(serde_json::to_value(&message)?) {
                        return Ok(ExitCode::SUCCESS);
                    }
                }
                std::thread::sleep(Duration::from_millis(20));
            }
        }};
    }
    match args.topic.as_str() {
        TREE_TOPIC => echo_loop!(tree_topic()),
        STATS_TOPIC => echo_loop!(stats_topic()),
        LOG_TOPIC => echo_loop!(log_topic()),
        other => bail!(
            "echo knows the telemetry topics ({TREE_TOPIC}, {STATS_TOPIC}, {LOG_TOPIC}); {other:?} is not one (use `flotilla topic hz` for its rate)"
        ),
    }
}
