//! `flotilla status | logs | kill | restart | down`: a running tree, here or on another host.

use std::io::Write;
use std::process::ExitCode;

use crate::client::{request, RequestError, Target};
use crate::protocol::{Reply, Request};

/// Why a tree command failed.
#[derive(Debug, thiserror::Error)]
pub enum TreeCommandError {
    /// The request did not reach the tree, or its replies did not come back.
    #[error(transparent)]
    Request(#[from] RequestError),
    /// The tree refused the request; its message says why.
    #[error("{0}")]
    Refused(String),
    /// The tree answered with a reply that does not fit the request.
    #[error("unexpected reply: {0}")]
    Unexpected(String),
    /// The output could not be written.
    #[error("cannot write the output")]
    Output(#[from] std::io::Error),
}

/// `flotilla status`'s options.
#[derive(clap::Args)]
pub struct StatusArgs {
    /// Which tree.
    #[command(flatten)]
    pub target: Target,
    /// One JSON object: `{"host", "actors": [{"name", "state", "pid", "restarts", "restart_type", ...}], "nodes": [...]}`.
    #[arg(long)]
    pub json: bool,
}

/// `flotilla logs`'s options.
#[derive(clap::Args)]
pub struct LogsArgs {
    /// The actor whose log to print.
    pub actor: String,
    /// Keep printing new lines.
    #[arg(short, long)]
    pub follow: bool,
    /// Lines from the end of the log to print.
    #[arg(short = 'n', long, default_value_t = 50)]
    pub lines: usize,
    /// Which tree.
    #[command(flatten)]
    pub target: Target,
}

/// `flotilla kill` and `restart`'s options.
#[derive(clap::Args)]
pub struct ActorArgs {
    /// The actor, by its name in the manifest.
    pub actor: String,
    /// Which tree.
    #[command(flatten)]
    pub target: Target,
}

/// `flotilla down`'s options.
#[derive(clap::Args)]
pub struct DownArgs {
    /// Which tree.
    #[command(flatten)]
    pub target: Target,
}

/// `flotilla status`: the tree's nodes as a table (or one JSON object) on `out`.
pub fn status(args: StatusArgs, out: &mut dyn Write) -> Result<ExitCode, TreeCommandError> {
    request(&args.target, &Request::Status, |reply| {
        let Reply::Status { host, status } = reply else {
            return unexpected(reply);
        };
        if args.json {
            let mut object = status;
            object["host"] = serde_json::Value::String(host);
            writeln!(out, "{object}")?;
        } else {
            print_status(out, &host, &status)?;
        }
        Ok(())
    })?;
    Ok(ExitCode::SUCCESS)
}

fn print_status(
    out: &mut dyn Write,
    host: &str,
    status: &serde_json::Value,
) -> std::io::Result<()> {
    writeln!(out, "host {host}")?;
    writeln!(
        out,
        "{:<28} {:<10} {:>8} {:>8} {:<10} {:>9}  last exit",
        "actor", "state", "pid", "restarts", "restart", "uptime"
    )?;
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
        writeln!(
            out,
            "{name:<28} {:<10} {pid:>8} {:>8} {:<10} {uptime:>9}  {}",
            text(&node["state"]),
            node["restarts"],
            text(&node["restart_type"]),
            text(&node["last_exit"]),
        )?;
    }
    Ok(())
}

/// `flotilla logs`: an actor's last lines (and with `--follow` every new one) on `out`.
pub fn logs(args: LogsArgs, out: &mut dyn Write) -> Result<ExitCode, TreeCommandError> {
    let (actor, lines) = (args.actor, args.lines);
    let ask = if args.follow {
        Request::Follow { actor, lines }
    } else {
        Request::Logs { actor, lines }
    };
    request(&args.target, &ask, |reply| print_lines(out, reply))?;
    Ok(ExitCode::SUCCESS)
}

fn print_lines(out: &mut dyn Write, reply: Reply) -> Result<(), TreeCommandError> {
    let Reply::Lines { lines } = reply else {
        return unexpected(reply);
    };
    for line in lines {
        writeln!(out, "{line}")?;
    }
    Ok(())
}

/// `flotilla kill`: SIGKILLs an actor, and says so on `out`.
pub fn kill(args: ActorArgs, out: &mut dyn Write) -> Result<ExitCode, TreeCommandError> {
    request(
        &args.target,
        &Request::Kill { actor: args.actor },
        |reply| {
            let Reply::Killed { actor, pid } = reply else {
                return unexpected(reply);
            };
            writeln!(out, "killed {actor} (pid {pid}) with SIGKILL")?;
            Ok(())
        },
    )?;
    Ok(ExitCode::SUCCESS)
}

/// `flotilla restart`: stops an actor gracefully and starts it again, and says so on `out`.
pub fn restart(args: ActorArgs, out: &mut dyn Write) -> Result<ExitCode, TreeCommandError> {
    let actor = args.actor.clone();
    request(
        &args.target,
        &Request::Restart { actor: args.actor },
        |reply| done(out, reply, &format!("restarted {actor}")),
    )?;
    Ok(ExitCode::SUCCESS)
}

/// `flotilla down`: stops the tree, and says so on `out`.
pub fn down(args: DownArgs, out: &mut dyn Write) -> Result<ExitCode, TreeCommandError> {
    request(&args.target, &Request::Down, |reply| {
        done(out, reply, "tree stopped")
    })?;
    Ok(ExitCode::SUCCESS)
}

fn done(out: &mut dyn Write, reply: Reply, message: &str) -> Result<(), TreeCommandError> {
    let Reply::Done = reply else {
        return unexpected(reply);
    };
    writeln!(out, "{message}")?;
    Ok(())
}

fn unexpected(reply: Reply) -> Result<(), TreeCommandError> {
    match reply {
        Reply::Error { message } => Err(TreeCommandError::Refused(message)),
        other => Err(TreeCommandError::Unexpected(format!("{other:?}"))),
    }
}
