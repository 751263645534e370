//! `flotilla replay FILE.mcap`: a recording's messages back onto a running host's topics, on
//! their recorded timing; with `--diff`, what the host's actors answer compared with the
//! recording.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use anyhow::Context as _;
use flotilla_recorder::{DiffConfig, ReplayConfig, TopicGlob};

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
    /// Compare what the host's actors publish on these topics (globs, none of them replayed)
    /// with the recording; report the first divergence, exit 1 if there is one.
    #[arg(long = "diff", num_args = 1..)]
    pub diff: Vec<TopicGlob>,
    /// With `--diff`: numbers within this of each other match.
    #[arg(long, default_value_t = 1e-9, value_parser = tolerance, requires = "diff")]
    pub tolerance: f64,
    /// With `--diff`: fields not compared, by name at any depth (e.g. `velocity`).
    #[arg(long, num_args = 1.., requires = "diff")]
    pub diff_ignore: Vec<String>,
    /// With `--diff`: do not compare what arrives in the first S recorded seconds (a filter
    /// settling from its own start).
    #[arg(long, value_name = "S", default_value_t = 0.0, value_parser = seconds, requires = "diff")]
    pub diff_after: f64,
    /// With `--diff`: listen this many seconds after the last replayed message.
    #[arg(long, value_name = "S", default_value_t = 1.0, value_parser = seconds, requires = "diff")]
    pub diff_grace: f64,
}

fn tolerance(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(t) if t.is_finite() && t >= 0.0 => Ok(t),
        _ => Err(format!("{text:?} is not a tolerance: give a number >= 0")),
    }
}

fn seconds(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(s) if s.is_finite() && (0.0..=3600.0).contains(&s) => Ok(s),
        _ => Err(format!("{text:?} is not a number of seconds in [0, 3600]")),
    }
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
        diff: (!args.diff.is_empty()).then(|| DiffConfig {
            globs: args.diff.clone(),
            tolerance: args.tolerance,
            ignore: args.diff_ignore.clone(),
            after_s: args.diff_after,
            grace_s: args.diff_grace,
        }),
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
    let Some(diff) = stats.diff else {
        return Ok(ExitCode::SUCCESS);
    };
    // The report on stdout for scripts, the verdict on stderr for people.
    println!("{}", serde_json::to_string(&diff)?);
    match &diff.first_divergence {
        None => {
            eprintln!(
                "no divergence in {} messages compared (largest difference {:.3e})",
                diff.total_compared(),
                diff.worst_abs
            );
            Ok(ExitCode::SUCCESS)
        }
        Some(d) => {
            eprintln!(
                "first divergence: {} at {}, {}: recorded {}, live {}",
                d.topic, d.at, d.path, d.recorded, d.live
            );
            Ok(ExitCode::FAILURE)
        }
    }
}
