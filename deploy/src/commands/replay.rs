//! `flotilla replay FILE.mcap`: a recording's messages back onto a running host's topics, on
//! their recorded timing.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use anyhow::Context as _;
use flotilla_recorder::{ReplayConfig, TopicGlob};

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The recording (a killed recorder's file replays up to its last chunk).
    pub file: PathBuf,
    /// Recorded seconds per wall second.
    #[arg(long, default_value_t = 1.0, value_parser = crate::numbers::speed)]
    pub speed: f64,
    /// Topics to replay, as globs; default every recorded topic but the logs.
    #[arg(long = "topics", num_args = 1..)]
    pub topics: Vec<TopicGlob>,
    /// Start again at the end, until Ctrl-C.
    #[arg(long = "loop")]
    pub looped: bool,
    /// The host to publish into (its iceoryx2 prefix unless `--prefix` says otherwise).
    #[arg(long, env = "FLOTILLA_HOST")]
    pub host: Option<String>,
    /// The host's iceoryx2 prefix, when it is not the host's name.
    #[arg(long, env = "FLOTILLA_PREFIX")]
    pub prefix: Option<String>,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    super::log_to_stderr();
    let host = args
        .host
        .clone()
        .or_else(|| args.prefix.clone())
        .context("name the host to replay into with --host H")?;
    let config = ReplayConfig {
        file: args.file.clone(),
        prefix: args.prefix.clone().unwrap_or_else(|| host.clone()),
        host,
        speed: args.speed,
        globs: args.topics.clone(),
        looped: args.looped,
    };
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, stop.clone()).context("cannot handle signals")?;
    }
    let stats = flotilla_recorder::replay(&config, &stop)?;
    eprintln!(
        "replayed {} messages on {} topics in {} passes{}",
        stats.messages,
        stats.per_topic.len(),
        stats.passes,
        stats
            .truncated
            .as_deref()
            .map(|why| format!(" (the file ends early: {why})"))
            .unwrap_or_default()
    );
    Ok(ExitCode::SUCCESS)
}
