//! One module per CLI command.

pub mod assign;
pub mod certs;
pub mod clock;
pub mod cost_file;
pub mod journal;
pub mod record;
pub mod replay;
pub mod sim;
pub mod stiffness;
pub mod trace;
pub mod up;

/// Logs of a foreground command (`record`, `replay`) go to stderr, `RUST_LOG` filtered (`info`
/// by default).
pub fn log_to_stderr() {
    let _ = tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .try_init();
}
