//! Placeholder until its owner lands it.

use std::process::ExitCode;

#[derive(clap::Subcommand)]
pub enum Command {
    /// Each host's offset, drift, bound, samples used and last sync.
    Status,
}

pub fn run(_command: Command) -> anyhow::Result<ExitCode> {
    anyhow::bail!("not built yet")
}
