//! Actors written as a blocking loop with a stop flag (socket servers such as the fleet clock),
//! rather than as wake-up handlers.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use crate::environment::ActorEnvironment;
use crate::heartbeat::Heartbeat;
use crate::telemetry;

/// Why [`run_blocking`] ended other than with a clean stop.
#[derive(Debug, thiserror::Error)]
pub enum BlockingRunError {
    /// The SIGTERM and SIGINT handlers could not be installed.
    #[error("cannot handle SIGTERM: {0}")]
    Signals(std::io::Error),
    /// The thread that runs the work could not be started.
    #[error("cannot start the actor's thread: {0}")]
    Thread(std::io::Error),
    /// The work's thread panicked.
    #[error("actor thread panicked")]
    Panicked,
    /// The work returned an error, given as text.
    #[error("actor failed: {0}")]
    Actor(String),
}

/// Runs `work` on a thread until it returns or SIGTERM/SIGINT sets its stop flag. The main
/// thread beats the heartbeat for as long as that thread is alive, so a loop that dies is noticed
/// by its exit; loops must check `stop` at least every heartbeat period to stop promptly.
pub fn run_blocking(
    kind: &str,
    work: impl FnOnce(&ActorEnvironment, &AtomicBool) -> Result<(), String> + Send + 'static,
) -> Result<(), BlockingRunError> {
    let env = ActorEnvironment::from_process(kind);
    telemetry::install(&env.host, &env.prefix, &env.actor_name);
    // Blocking actors (recorders, the fleet clock) watch the fleet; they take part in no trace.
    flotilla_transports::trace::observe_only();
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [libc::SIGTERM, libc::SIGINT] {
        signal_hook::flag::register(signal, stop.clone()).map_err(BlockingRunError::Signals)?;
    }
    let heartbeat = Heartbeat::new(env.heartbeat_fd);
    let (worker_env, worker_stop) = (env.clone(), stop.clone());
    let worker = std::thread::Builder::new()
        .name(kind.to_owned())
        .spawn(move || work(&worker_env, &worker_stop))
        .map_err(BlockingRunError::Thread)?;
    tracing::info!(target: "flotilla::runtime", actor = %env.actor_name, kind, "running");
    while !worker.is_finished() {
        heartbeat.beat();
        std::thread::sleep(
            env.heartbeat_interval
                .min(std::time::Duration::from_millis(100)),
        );
    }
    let result = worker.join().map_err(|_| BlockingRunError::Panicked)?;
    let stopped = stop.load(Ordering::Relaxed);
    tracing::info!(target: "flotilla::runtime", actor = %env.actor_name, stopped, "stopped");
    result.map_err(BlockingRunError::Actor)
}
