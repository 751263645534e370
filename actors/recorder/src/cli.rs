//! The recorder's command line: `flotilla record` (in the foreground, until Ctrl-C, SIGTERM or
//! `--duration`) and `flotilla actor recorder` (the same as a supervised actor, [`run_actor`])
//! take the same [`Args`]; `flotilla foxglove` and `flotilla actor foxglove` ([`run_live_actor`])
//! take [`FoxgloveArgs`].

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use crate::recorder::{Remote, Source};
use crate::{BlackBoxPolicy, LiveConfig, RecorderConfig, SplitPolicy, TopicGlob};

/// Largest split size and duration accepted.
const MAX_SPLIT_MB: f64 = 1_048_576.0;
const MAX_SPLIT_S: f64 = 604_800.0;
/// The longest black box accepted: an hour of a host's topics already takes gigabytes.
const MAX_BLACKBOX_S: f64 = 3_600.0;

/// Why the arguments give no recorder configuration.
#[derive(Debug, thiserror::Error)]
pub enum ArgsError {
    /// None of `--host`, `--prefix` and `--connect` was given (nor their environment
    /// variables).
    #[error("name the host to read with --host H, or the fleet's router with --connect ENDPOINT")]
    NoHost,
    /// `--manifests-dir` could not be read.
    #[error("cannot read {}", path.display())]
    ManifestsDir {
        /// The folder.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

/// Which host's topics to read: the options `flotilla record` and `flotilla foxglove` share.
#[derive(Debug, Clone, clap::Args)]
pub struct SourceArgs {
    /// Topics to read, as globs (`*` within a segment, `**` across); default every topic
    /// whose type is known.
    #[arg(long = "topics", num_args = 1..)]
    pub topics: Vec<TopicGlob>,
    /// The host whose topics to read (its iceoryx2 prefix unless `--prefix` says otherwise);
    /// default the actor's own host under a supervisor.
    #[arg(long, env = "FLOTILLA_HOST")]
    pub host: Option<String>,
    /// The host's iceoryx2 prefix, when it is not the host's name.
    #[arg(long, env = "FLOTILLA_PREFIX")]
    pub prefix: Option<String>,
    /// Read the fleet over zenoh through this router endpoint (`tcp/10.0.0.1:7447`) instead of
    /// a host's shared memory: every topic the gateways bridge out, one channel per host and
    /// topic (`flotilla/from/HOST/TOPIC`). `--host` then only names the recording.
    #[arg(long)]
    pub connect: Option<String>,
    /// The fleet's certificates, for `--connect` to a secured fleet.
    #[command(flatten)]
    pub tls: flotilla_control_plane::certs::Identity,
    /// Leave out the Foxglove channels (scene, transforms, plans, logs).
    #[arg(long)]
    pub no_foxglove: bool,
}

/// `flotilla record`'s and `flotilla actor recorder`'s options.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The host and topics to record.
    #[command(flatten)]
    pub source: SourceArgs,
    /// The recording's first file; later ones (splits, a restarted recorder) are numbered
    /// beside it, and no file is overwritten.
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// Start a new file after this many megabytes.
    #[arg(long, value_parser = split_mb)]
    pub split_size: Option<f64>,
    /// Start a new file after this many seconds.
    #[arg(long, value_parser = split_seconds)]
    pub split_duration: Option<f64>,
    /// Stop after this many seconds (default: until Ctrl-C or SIGTERM).
    #[arg(long, value_parser = split_seconds)]
    pub duration: Option<f64>,
    /// A launch manifest to keep in the recording's metadata; repeat per manifest.
    #[arg(long = "manifest")]
    pub manifests: Vec<PathBuf>,
    /// Every `*.toml` in this folder is kept in the metadata too.
    #[arg(long)]
    pub manifests_dir: Option<PathBuf>,
    /// The black box: keep only the last this-many seconds in memory and write them to `--out`
    /// (then numbered files beside it) when a supervisor gives up or a restart storm begins.
    #[arg(long, value_parser = blackbox_seconds)]
    pub blackbox: Option<f64>,
    /// The black box's memory budget, in megabytes; the oldest messages go first.
    #[arg(long, default_value_t = 256.0, value_parser = split_mb, requires = "blackbox")]
    pub blackbox_mb: f64,
}

/// `flotilla foxglove`'s and `flotilla actor foxglove`'s options.
#[derive(Debug, Clone, clap::Args)]
pub struct FoxgloveArgs {
    /// The host and topics to serve.
    #[command(flatten)]
    pub source: SourceArgs,
    /// The address Foxglove connects to (`ws://ADDR`); port 0 takes any free port.
    #[arg(long, default_value_t = SocketAddr::from(([127, 0, 0, 1], crate::live::DEFAULT_PORT)))]
    pub listen: SocketAddr,
}

impl FoxgloveArgs {
    /// The server's configuration these arguments give.
    pub fn config(&self) -> Result<LiveConfig, ArgsError> {
        Ok(LiveConfig {
            source: self.source.source()?,
            listen: self.listen,
        })
    }
}

fn in_range(text: &str, what: &str, max: f64) -> Result<f64, String> {
    let value: f64 = text
        .parse()
        .map_err(|_| format!("{what} {text:?} is not a number"))?;
    if value.is_finite() && value > 0.0 && value <= max {
        Ok(value)
    } else {
        Err(format!("{what} {text} is outside (0, {max}]"))
    }
}

fn split_mb(text: &str) -> Result<f64, String> {
    in_range(text, "megabytes", MAX_SPLIT_MB)
}

fn split_seconds(text: &str) -> Result<f64, String> {
    in_range(text, "seconds", MAX_SPLIT_S)
}

/// A black box's window: seconds in (0, 3600].
pub fn blackbox_seconds(text: &str) -> Result<f64, String> {
    in_range(text, "seconds", MAX_BLACKBOX_S)
}

impl SourceArgs {
    /// The host and topics these arguments name.
    pub fn source(&self) -> Result<Source, ArgsError> {
        let connect = self.connect.clone().map(|endpoint| Remote {
            endpoint,
            tls: self.tls.link_tls(),
        });
        let host = self
            .host
            .clone()
            .or_else(|| self.prefix.clone())
            .or_else(|| {
                connect
                    .as_ref()
                    .map(|c| format!("fleet via {}", c.endpoint))
            })
            .ok_or(ArgsError::NoHost)?;
        let prefix = self.prefix.clone().unwrap_or_else(|| host.clone());
        let globs = if self.topics.is_empty() {
            vec![TopicGlob::all()]
        } else {
            self.topics.clone()
        };
        Ok(Source {
            host,
            prefix,
            globs,
            foxglove: !self.no_foxglove,
            poll: Duration::from_millis(5),
            connect,
        })
    }
}

impl Args {
    /// The recorder's configuration these arguments give.
    pub fn config(&self) -> Result<RecorderConfig, ArgsError> {
        let source = self.source.source()?;
        let mut manifests = self.manifests.clone();
        if let Some(dir) = &self.manifests_dir {
            let entries = std::fs::read_dir(dir).map_err(|source| ArgsError::ManifestsDir {
                path: dir.clone(),
                source,
            })?;
            let mut found: Vec<PathBuf> = entries
                .filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "toml"))
                .collect();
            found.sort();
            manifests.extend(found);
        }
        if let Ok(own) = std::env::var("FLOTILLA_MANIFEST") {
            manifests.push(PathBuf::from(own));
        }
        manifests.dedup();
        Ok(RecorderConfig {
            source,
            out: self.out.clone(),
            split: SplitPolicy {
                max_bytes: self.split_size.map(|mb| (mb * 1_048_576.0) as u64),
                max_duration: self.split_duration.map(Duration::from_secs_f64),
            },
            manifests,
            version: env!("CARGO_PKG_VERSION").to_owned(),
            blackbox: self.blackbox.map(|seconds| BlackBoxPolicy {
                window: Duration::from_secs_f64(seconds),
                max_bytes: (self.blackbox_mb * 1_048_576.0) as usize,
            }),
        })
    }
}

/// `flotilla actor recorder`: the same under a supervisor (SIGTERM closes the recording).
pub fn run_actor(args: Args) -> Result<(), flotilla_runtime::blocking::BlockingRunError> {
    flotilla_runtime::blocking::run_blocking("recorder", move |_, stop| {
        let config = args
            .config()
            .map_err(|e| flotilla_runtime::error_chain(&e))?;
        let stats = crate::record(&config, stop).map_err(|e| e.to_string())?;
        tracing::info!(
            target: "flotilla::recorder",
            messages = stats.messages,
            topics = stats.topics.len(),
            malformed = stats.malformed,
            files = ?stats.files,
            cpu_s = own_cpu_seconds(),
            "recording closed"
        );
        Ok(())
    })
}

/// `flotilla actor foxglove`: the live server under a supervisor (SIGTERM closes it).
pub fn run_live_actor(
    args: FoxgloveArgs,
) -> Result<(), flotilla_runtime::blocking::BlockingRunError> {
    flotilla_runtime::blocking::run_blocking("foxglove", move |_, stop| {
        let config = args
            .config()
            .map_err(|e| flotilla_runtime::error_chain(&e))?;
        let stats = crate::serve(&config, stop, |addr| {
            tracing::info!(target: "flotilla::foxglove", url = %format!("ws://{addr}"), "serving Foxglove");
        })
        .map_err(|e| flotilla_runtime::error_chain(&e))?;
        tracing::info!(
            target: "flotilla::foxglove",
            messages = stats.messages,
            topics = stats.topics.len(),
            malformed = stats.malformed,
            cpu_s = own_cpu_seconds(),
            "server closed"
        );
        Ok(())
    })
}

/// This process's user and system CPU time so far (s), from `/proc/self/stat`; the recorder
/// logs it when it closes, which is how its cost is measured.
fn own_cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the parenthesised command name; utime and stime are the 12th and 13th.
    let Some((_, rest)) = stat.rsplit_once(')') else {
        return f64::NAN;
    };
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| fields.get(i).and_then(|f| f.parse::<f64>().ok());
    match (ticks(11), ticks(12)) {
        // The kernel counts in USER_HZ, 100 on Linux.
        (Some(user), Some(system)) => (user + system) / 100.0,
        _ => f64::NAN,
    }
}
