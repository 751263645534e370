//! `flotilla status | logs | kill | restart | down`: a running tree, here or on another host.

use std::process::ExitCode;

use anyhow::bail;

use flotilla_control_plane::client::{request, Target};
use flotilla_control_plane::protocol::{Reply, Request};

#[derive(clap::Args)]
pub struct StatusArgs {
    #[command(flatten)]
    pub target: Target,
    /// One JSON object: `{"host", "actors": [{"name", "state", "pid", "restarts", "restart_type", ...}], "nodes": [...]}`.
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::Args)]
pub struct LogsArgs {
    pub actor: String,
    /// Keep printing new lines.
    #[arg(short, long)]
    pub follow: bool,
    #[arg(short = 'n', long, default_value_t = 50)]
    pub lines: usize,
    #[command(flatten)]
    pub target: Target,
}

#[derive(clap::Args)]
pub struct ActorArgs {
    pub actor: String,
    #[command(flatten)]
    pub target: Target,
}

#[derive(clap::Args)]
pub struct DownArgs {
    #[command(flatten)]
    pub target: Target,
}

pub fn status(args: StatusArgs) -> anyhow::Result<ExitCode> {
    request(&args.target, &Request::Status, |reply| {
        let Reply::Status { host, status } = reply else {
            return unexpected(reply);
        };
        if args.json {
            let mut object = status;
            object["host"] = serde_json::Value::String(host);
            println!("{object}");
        } else {
            print_status(&host, &status);
        }
        Ok(())
    })?;
    Ok(ExitCode::SUCCESS)
}

fn print_status(host: &str, status: &serde_json::Value) {
    println!("host {host}");
    println!(
        "{:<28} {:<10} {:>8} {:>8} {:<10} {:>9}  last exit",
        "actor", "state", "pid", "restarts", "restart", "uptime"
    );
    let text = |v: &serde_json::Value| v.as_str().map(str::to_owned).unwrap_or_else(|| "-".into());
    for node in status["nodes"].as_array().into_iter().flatten() {
        let depth = text(&node["path"]).matches('/').count();
        let name = format!(
            "{}{}{}",
            "  ".repeat(depth),
            text(&node["name"]),
            if node["kind"] == "supervisor" {
                "/"
            } else {
                ""
            }
        );
        let uptime = node["uptime_s"]
            .as_f64()
            .map(|s| format!("{s:.1}s"))
            .unwrap_or_else(|| "-".into());
        let pid = node["pid"]
            .as_u64()
            .map(|p| p.to_string())
            .unwrap_or_else(|| "-".into());
        println!(
            "{name:<28} {:<10} {pid:>8} {:>8} {:<10} {uptime:>9}  {}",
            text(&node["state"]),
            node["restarts"],
            text(&node["restart_type"]),
            text(&node["last_exit"]),
        );
    }
}

pub fn logs(args: LogsArgs) -> anyhow::Result<ExitCode> {
    let (actor, lines) = (args.actor, args.lines);
    let ask = if args.follow {
        Request::Follow { actor, lines }
    } else {
        Request::Logs { actor, lines }
    };
    request(&args.target, &ask, print_lines)?;
    Ok(ExitCode::SUCCESS)
}

fn print_lines(reply: Reply) -> anyhow::Result<()> {
    let Reply::Lines { lines } = reply else {
        return unexpected(reply);
    };
    for line in lines {
        println!("{line}");
    }
    Ok(())
}

pub fn kill(args: ActorArgs) -> anyhow::Result<ExitCode> {
    request(
        &args.target,
        &Request::Kill { actor: args.actor },
        |reply| {
            let Reply::Killed { actor, pid } = reply else {
                return unexpected(reply);
            };
            println!("killed {actor} (pid {pid}) with SIGKILL");
            Ok(())
        },
    )?;
    Ok(ExitCode::SUCCESS)
}

pub fn restart(args: ActorArgs) -> anyhow::Result<ExitCode> {
    let actor = args.actor.clone();
    request(
        &args.target,
        &Request::Restart { actor: args.actor },
        |reply| done(reply, &format!("restarted {actor}")),
    )?;
    Ok(ExitCode::SUCCESS)
}

pub fn down(args: DownArgs) -> anyhow::Result<ExitCode> {
    request(&args.target, &Request::Down, |reply| {
        done(reply, "tree stopped")
    })?;
    Ok(ExitCode::SUCCESS)
}

fn done(reply: Reply, message: &str) -> anyhow::Result<()> {
    let Reply::Done = reply else {
        return unexpected(reply);
    };
    println!("{message}");
    Ok(())
}

fn unexpected(reply: Reply) -> anyhow::Result<()> {
    match reply {
        Reply::Error { message } => bail!("{message}"),
        other => bail!("unexpected reply: {other:?}"),
    }
}
