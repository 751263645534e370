//! `flotilla certs`: a fleet's certificate authority and the certificates of its hosts (made by
//! [`flotilla_control_plane::certs`]).

use std::path::PathBuf;
use std::process::ExitCode;

use flotilla_control_plane::certs::{init, issue};

#[derive(clap::Subcommand)]
pub enum Command {
    /// Make a fleet CA: DIR/ca.crt (give it to every host) and DIR/ca.key (keep it safe).
    Init {
        dir: PathBuf,
        /// Days the CA is valid for.
        #[arg(long, default_value_t = 3650, value_parser = clap::value_parser!(u32).range(1..=36500))]
        days: u32,
    },
    /// Issue HOST's key and certificate (common name HOST), signed by DIR's CA: DIR/HOST.crt and
    /// DIR/HOST.key. Name the operator's `operator`.
    Issue {
        dir: PathBuf,
        host: String,
        /// Another name or IP address the host is reached at, e.g. the router's listen address
        /// (clients check the router's certificate against the address they dial). Repeatable.
        #[arg(long = "san")]
        alt_names: Vec<String>,
        /// Days the certificate is valid for.
        #[arg(long, default_value_t = 825, value_parser = clap::value_parser!(u32).range(1..=36500))]
        days: u32,
    },
}

pub fn run(command: Command) -> anyhow::Result<ExitCode> {
    match command {
        Command::Init { dir, days } => {
            let (cert, key) = init(&dir, days)?;
            println!("fleet CA: {} (key {})", cert.display(), key.display());
        }
        Command::Issue {
            dir,
            host,
            alt_names,
            days,
        } => {
            let (cert, key) = issue(&dir, &host, &alt_names, days)?;
            println!("{host}: {} (key {})", cert.display(), key.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}
