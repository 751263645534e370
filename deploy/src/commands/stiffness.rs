//! `flotilla stiffness set --uniform K | --map FILE`: a stiffness map for a running fleet's
//! stiffness actor, through the control plane of the host it runs on (central).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context as _};
use flotilla_messages::stiffness::StiffnessCommand;

use flotilla_control_plane::client::{request, Target};
use flotilla_control_plane::protocol::{Reply, Request};

#[derive(clap::Subcommand)]
pub enum Command {
    /// Command every docked connection's roll stiffness (N m/rad per brick joint, pool scale).
    Set(SetArgs),
}

#[derive(clap::Args)]
pub struct SetArgs {
    /// One roll stiffness for every connection (N m/rad), within the connector's range (about
    /// 20 with the winches slack to 2000 at full pretension).
    #[arg(
        long,
        conflicts_with = "map",
        required_unless_present = "map",
        allow_hyphen_values = true
    )]
    pub uniform: Option<f64>,
    /// A TOML map: `uniform = K` and/or `[[connection]]` entries of `male`, `female` and
    /// `roll_nm_rad`.
    #[arg(long)]
    pub map: Option<PathBuf>,
    #[command(flatten)]
    pub target: Target,
}

pub fn run(command: Command) -> anyhow::Result<ExitCode> {
    let Command::Set(args) = command;
    let map = match (&args.uniform, &args.map) {
        (Some(k), None) => {
            let command = StiffnessCommand {
                uniform: Some(*k),
                connections: Vec::new(),
            };
            flotilla_stiffness::map::validate(&command)?;
            command
        }
        (None, Some(path)) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            flotilla_stiffness::parse_map(&text).with_context(|| path.display().to_string())?
        }
        _ => bail!("give one of --uniform K or --map FILE"),
    };
    request(
        &args.target,
        &Request::Stiffness { command: map },
        |reply| match reply {
            Reply::Done => {
                println!("stiffness map sent");
                Ok(())
            }
            Reply::Error { message } => bail!("{message}"),
            other => bail!("unexpected reply {other:?}"),
        },
    )?;
    Ok(ExitCode::SUCCESS)
}
