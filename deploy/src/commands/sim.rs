//! `flotilla sim`: runs [`flotilla_sim::run`] with this binary's actor kinds and prints its report.

use std::process::ExitCode;

/// Runs the simulation, its progress on stderr, and prints the summary as it ends.
pub fn run(args: flotilla_sim::Args) -> anyhow::Result<ExitCode> {
    let report = flotilla_sim::run(args, crate::actors::kinds(), &mut std::io::stderr())?;
    report.write(&mut std::io::stdout().lock(), &mut std::io::stderr())?;
    Ok(report.exit_code())
}
