//! `flotilla trace export --chrome OUT.json --from RECORDING.mcap [--trace ID]`: the trace events
//! of a recording (`flotilla/telemetry/trace`) as a Chrome trace, for `chrome://tracing`,
//! Perfetto (ui.perfetto.dev) or speedscope.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context as _};
use flotilla_dashboard::chrome_trace::chrome_trace;
use flotilla_runtime::trace_telemetry::{TraceBatch, TRACE_TOPIC};
use mcap::read::Options;

/// Recordings larger than this are refused rather than read into memory.
const MAX_FILE_BYTES: u64 = 4 << 30;

#[derive(clap::Subcommand)]
pub enum Command {
    /// A recording's trace events as a timeline file.
    Export(ExportArgs),
}

#[derive(clap::Args)]
pub struct ExportArgs {
    /// Write a Chrome trace (JSON) here: one process per host, one thread per actor, an arrow
    /// from every traced send to each of its receives.
    #[arg(long, value_name = "OUT.json")]
    chrome: PathBuf,
    /// The recording (`flotilla sim --record`, `flotilla record`).
    #[arg(long, value_name = "RECORDING.mcap")]
    from: PathBuf,
    /// Only this trace (its id, as in the events' `trace` argument).
    #[arg(long, value_name = "ID")]
    trace: Option<u64>,
}

pub fn run(command: Command) -> anyhow::Result<ExitCode> {
    match command {
        Command::Export(args) => export(&args),
    }
}

fn export(args: &ExportArgs) -> anyhow::Result<ExitCode> {
    let batches = read_batches(&args.from)?;
    let trace = chrome_trace(&batches, args.trace);
    if trace.traces == 0 {
        match args.trace {
            Some(id) => bail!("{} holds no events of trace {id}", args.from.display()),
            None => bail!(
                "{} holds no trace events (was {TRACE_TOPIC} recorded?)",
                args.from.display()
            ),
        }
    }
    let json = serde_json::to_vec(&trace.json).context("cannot encode the trace")?;
    std::fs::write(&args.chrome, json)
        .with_context(|| format!("cannot write {}", args.chrome.display()))?;
    println!(
        "{}: {} traces, {} actors, {} arrows{}",
        args.chrome.display(),
        trace.traces,
        trace.actors,
        trace.flows,
        if trace.dropped > 0 {
            format!(" ({} events dropped by full buffers)", trace.dropped)
        } else {
            String::new()
        }
    );
    Ok(ExitCode::SUCCESS)
}

/// Every trace batch in the recording at `file`. A file cut short (a killed recorder) is read
/// up to where it ends; one that is not MCAP, or a batch that does not decode, is an error.
fn read_batches(file: &Path) -> anyhow::Result<Vec<TraceBatch>> {
    let len = std::fs::metadata(file)
        .with_context(|| format!("cannot read {}", file.display()))?
        .len();
    if len > MAX_FILE_BYTES {
        bail!(
            "{} is {len} bytes, over the {MAX_FILE_BYTES} this reads",
            file.display()
        );
    }
    let bytes = std::fs::read(file).with_context(|| format!("cannot read {}", file.display()))?;
    let stream = mcap::MessageStream::new_with_options(
        &bytes,
        Options::IgnoreEndMagic | Options::ValidateChunkCrcs,
    )
    .with_context(|| format!("{} is not an MCAP recording", file.display()))?;
    let mut batches = Vec::new();
    for (index, message) in stream.enumerate() {
        let message = match message {
            Ok(message) => message,
            Err(e) if index == 0 => {
                return Err(e)
                    .with_context(|| format!("{} is not an MCAP recording", file.display()))
            }
            Err(e) => {
                eprintln!(
                    "warning: {} ends early ({e}); read up to there",
                    file.display()
                );
                break;
            }
        };
        if message.channel.topic != TRACE_TOPIC {
            continue;
        }
        let batch: TraceBatch = serde_json::from_slice(&message.data).with_context(|| {
            format!(
                "{}: message {} on {TRACE_TOPIC} is not a trace batch",
                file.display(),
                message.sequence
            )
        })?;
        batches.push(batch);
    }
    Ok(batches)
}
