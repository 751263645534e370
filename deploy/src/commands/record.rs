//! `flotilla record`: a host's topics into an MCAP recording, in the foreground until Ctrl-C,
//! SIGTERM or `--duration`; `flotilla foxglove`: the same channels served live to Foxglove (the
//! options and the actor kinds are `flotilla_recorder::cli`'s).

use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use flotilla_recorder::cli::{Args, FoxgloveArgs};

/// `flotilla record`: records in the foreground.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    super::log_to_stderr();
    let config = args.config()?;
    let stop = stop_flag(args.duration)?;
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

/// `flotilla foxglove`: serves in the foreground until Ctrl-C or SIGTERM.
pub fn foxglove(args: FoxgloveArgs) -> anyhow::Result<ExitCode> {
    super::log_to_stderr();
    let config = args.config()?;
    let stop = stop_flag(None)?;
    let stats = flotilla_recorder::serve(&config, &stop, |addr| {
        // The one line a user (or a script) waits for.
        println!("serving Foxglove on ws://{addr}");
    })?;
    eprintln!(
        "served {} messages from {} topics ({} malformed)",
        stats.messages,
        stats.topics.len(),
        stats.malformed
    );
    Ok(ExitCode::SUCCESS)
}

/// A flag set by SIGINT, SIGTERM or, given `seconds`, once they have passed.
fn stop_flag(seconds: Option<f64>) -> anyhow::Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, stop.clone()).context("cannot handle signals")?;
    }
    if let Some(seconds) = seconds {
        let stop = stop.clone();
        let started = Instant::now();
        std::thread::spawn(move || {
            while started.elapsed().as_secs_f64() < seconds && !stop.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(20));
            }
            stop.store(true, Ordering::Relaxed);
        });
    }
    Ok(stop)
}
