//! `flotilla top [--once] [--json]`: every local host's actors with their state, restarts, CPU,
//! memory and the rates they publish at (from their own statistics).

use std::collections::BTreeMap;
use std::io::Write;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::bail;
use flotilla_runtime::topic_stats::Direction;
use serde_json::{json, Value};

use crate::stats_watch::StatsWatch;
use flotilla_control_plane::protocol::{Reply, Request};

/// How long CPU use is sampled and statistics gathered for one view.
const SAMPLE: Duration = Duration::from_millis(1500);

/// `flotilla top`'s options.
#[derive(clap::Args)]
pub struct Args {
    /// Print one view and exit (otherwise refresh every few seconds until Ctrl-C).
    #[arg(long)]
    pub once: bool,
    /// One JSON object: `{"hosts": [{"host", "actors": [{"name", "state", "pid", "restarts",
    /// "cpu_percent", "rss_bytes", "publishes": [{"topic", "rate_hz"}]}]}]}`.
    #[arg(long)]
    pub json: bool,
    /// Only this host's tree (default: every tree running on this computer).
    #[arg(long)]
    pub host: Option<String>,
}

/// Runs `flotilla top`, its views (tables, or JSON objects with `--json`) to `out`.
pub fn run(args: Args, out: &mut dyn Write) -> anyhow::Result<ExitCode> {
    loop {
        let view = view(args.host.as_deref())?;
        if args.json {
            writeln!(out, "{view}")?;
        } else {
            print(out, &view)?;
        }
        if args.once {
            return Ok(ExitCode::SUCCESS);
        }
    }
}

fn view(only: Option<&str>) -> anyhow::Result<Value> {
    let trees: Vec<(String, String)> = match only {
        Some(host) => match crate::discover::prefix_of(host) {
            Some(prefix) => vec![(host.to_owned(), prefix)],
            None => bail!("host {host} has no tree answering on this computer"),
        },
        None => crate::discover::local_trees(),
    };
    if trees.is_empty() {
        bail!("no tree is running on this computer (start one with `flotilla up MANIFEST`)");
    }
    let mut watches = Vec::new();
    for (host, prefix) in &trees {
        watches.push((host.clone(), StatsWatch::open(prefix)?, status(host)));
    }
    let pids: Vec<u32> = watches
        .iter()
        .flat_map(|(_, _, status)| status.iter().filter_map(|a| a["pid"].as_u64()))
        .map(|pid| pid as u32)
        .collect();
    let before: BTreeMap<u32, u64> = pids
        .iter()
        .filter_map(|&p| cpu_ticks(p).map(|t| (p, t)))
        .collect();
    let started = Instant::now();
    while started.elapsed() < SAMPLE {
        for (_, watch, _) in &mut watches {
            watch.poll();
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let elapsed = started.elapsed().as_secs_f64();
    let ticks_per_s = clock_ticks_per_s();
    let hosts: Vec<Value> = watches
        .into_iter()
        .map(|(host, watch, status)| {
            let actors: Vec<Value> = status
                .into_iter()
                .filter(|node| node["kind"] == "worker")
                .map(|node| {
                    let name = node["name"].as_str().unwrap_or_default().to_owned();
                    let pid = node["pid"].as_u64().map(|p| p as u32);
                    let cpu = pid.and_then(|p| {
                        let used = cpu_ticks(p)?.checked_sub(*before.get(&p)?)?;
                        Some(used as f64 / ticks_per_s / elapsed * 100.0)
                    });
                    let publishes: Vec<Value> = watch
                        .latest
                        .get(&name)
                        .map(|report| {
                            report
                                .topics
                                .iter()
                                .filter(|s| s.direction == Direction::Publish)
                                .map(|s| json!({"topic": s.topic, "rate_hz": s.rate_hz, "bytes_per_s": s.bytes_per_s}))
                                .collect()
                        })
                        .unwrap_or_default();
                    json!({
                        "name": name, "state": node["state"], "pid": pid, "restarts": node["restarts"],
                        "uptime_s": node["uptime_s"], "cpu_percent": cpu,
                        "rss_bytes": pid.and_then(rss_bytes), "publishes": publishes,
                    })
                })
                .collect();
            json!({"host": host, "actors": actors})
        })
        .collect();
    Ok(json!({"hosts": hosts}))
}

/// The tree's nodes, from its control socket.
fn status(host: &str) -> Vec<Value> {
    let target = flotilla_control_plane::client::Target {
        host: Some(host.to_owned()),
        connect: String::new(),
        tls: flotilla_control_plane::certs::Identity {
            tls_dir: None,
            tls_name: String::new(),
        },
    };
    let mut nodes = Vec::new();
    let asked = flotilla_control_plane::client::request(&target, &Request::Status, |reply| {
        if let Reply::Status { status, .. } = reply {
            nodes = status["nodes"].as_array().cloned().unwrap_or_default();
        }
        Ok::<(), flotilla_control_plane::client::RequestError>(())
    });
    if let Err(e) = asked {
        tracing::warn!(host, error = %e, "no status");
    }
    nodes
}

/// User plus system CPU time of a process, in clock ticks.
fn cpu_ticks(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name may hold spaces: the fields start after its closing parenthesis.
    let fields: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
    let utime: u64 = fields.get(11)?.parse().ok()?;
    let stime: u64 = fields.get(12)?.parse().ok()?;
    Some(utime + stime)
}

fn rss_bytes(pid: u32) -> Option<u64> {
    let statm = std::fs::read_to_string(format!("/proc/{pid}/statm")).ok()?;
    let pages: u64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096)
}

fn clock_ticks_per_s() -> f64 {
    let ticks = rustix::param::clock_ticks_per_second();
    if ticks > 0 {
        ticks as f64
    } else {
        100.0
    }
}

fn print(out: &mut dyn Write, view: &Value) -> std::io::Result<()> {
    for host in view["hosts"].as_array().into_iter().flatten() {
        writeln!(out, "host {}", host["host"].as_str().unwrap_or(""))?;
        writeln!(
            out,
            "  {:<24} {:<9} {:>8} {:>8} {:>6} {:>9}  publishes",
            "actor", "state", "pid", "restarts", "cpu%", "rss MiB"
        )?;
        for a in host["actors"].as_array().into_iter().flatten() {
            let rates: Vec<String> = a["publishes"]
                .as_array()
                .into_iter()
                .flatten()
                .map(|p| {
                    format!(
                        "{} {:.1} Hz",
                        p["topic"].as_str().unwrap_or(""),
                        p["rate_hz"].as_f64().unwrap_or(0.0)
                    )
                })
                .collect();
            writeln!(
                out,
                "  {:<24} {:<9} {:>8} {:>8} {:>6} {:>9}  {}",
                a["name"].as_str().unwrap_or(""),
                a["state"].as_str().unwrap_or(""),
                a["pid"].as_u64().map_or("-".into(), |p| p.to_string()),
                a["restarts"],
                a["cpu_percent"]
                    .as_f64()
                    .map_or("-".into(), |c| format!("{c:.1}")),
                a["rss_bytes"]
                    .as_u64()
                    .map_or("-".into(), |b| format!("{:.1}", b as f64 / 1048576.0)),
                rates.join(", ")
            )?;
        }
    }
    Ok(())
}
