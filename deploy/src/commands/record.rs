//! `flotilla record`: a host's topics into an MCAP recording, in the foreground until Ctrl-C,
//! SIGTERM or `--duration` (the options and the actor kind are `flotilla_recorder::cli`'s).

use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use flotilla_recorder::cli::Args;

/// `flotilla record`: records in the foreground.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    super::log_to_stderr();
    let config = args.config()?;
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, stop.clone()).context("cannot handle signals")?;
    }
    if let Some(seconds) = args.duration {
        let stop = stop.clone();
        let started = Instant::now();
        std::thread::spawn(move || {
            while started.elapsed().as_secs_f64() < seconds && !stop.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(20));
            }
            stop.store(true, Ordering::Relaxed);
        });
    }
    let stats = flotilla_recorder::record(&config, &stop)?;
    eprintln!(
        "recorded {} messages from {} topics ({} malformed) into {}",
        stats.messages,
        stats.topics.len(),
        stats.malformed,
        stats
            .files
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(ExitCode::SUCCESS)
}
