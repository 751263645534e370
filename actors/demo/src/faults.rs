//! The fault-injection kit: actors that fail on purpose, one way each, so supervision can be
//! tested against real processes and real signals.

use std::time::Duration;

use flotilla_messages::demo::{tick_topic, Tick};
use flotilla_runtime::environment::ActorEnvironment;
use flotilla_runtime::heartbeat::Heartbeat;
use flotilla_runtime::{Actor, ActorError, Context, Flow, Setup, Wake};
use flotilla_transports::Subscriber;

/// Exit code of a deliberate crash, distinct from the runtime's own failures (1).
pub const CRASH_EXIT_CODE: i32 = 3;

/// Command-line arguments of the `crash-after` fault actor.
#[derive(Debug, Clone, clap::Args)]
pub struct CrashAfterArgs {
    /// Crash after receiving this many ticks.
    #[arg(long, default_value_t = 20)]
    pub messages: u64,
}

/// Consumes ticks and crashes (exit code 3) after N of them.
pub struct CrashAfter {
    ticks: Subscriber<Tick>,
    remaining: u64,
}

impl CrashAfter {
    /// Subscribes to the demo tick topic; the actor crashes once `args.messages` ticks have
    /// arrived.
    pub fn build(setup: &mut Setup<'_>, args: &CrashAfterArgs) -> Result<Self, ActorError> {
        Ok(Self {
            ticks: setup.subscribe(&tick_topic())?,
            remaining: args.messages,
        })
    }
}

impl Actor for CrashAfter {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, _wake: Wake) -> Result<Flow, ActorError> {
        while self.ticks.try_recv()?.is_some() {
            self.remaining = self.remaining.saturating_sub(1);
            if self.remaining == 0 {
                tracing::error!(target: "flotilla::faults", "crashing on purpose");
                std::process::exit(CRASH_EXIT_CODE);
            }
        }
        Ok(Flow::Continue)
    }
}

/// Command-line arguments of the fault actors that misbehave after a delay (hang, crash loop, clean
/// exit).
#[derive(Debug, Clone, clap::Args)]
pub struct AfterArgs {
    /// How long the actor behaves before it misbehaves.
    #[arg(long, default_value_t = 200)]
    pub after_ms: u64,
}

/// Initialises, beats a few times, then hangs in a handler: its heartbeat stops.
pub struct HangAfterInit;

impl HangAfterInit {
    /// Builds the actor; it hangs at its first wake, `args.after_ms` (at least 1 ms) after start.
    pub fn build(setup: &mut Setup<'_>, args: &AfterArgs) -> Result<Self, ActorError> {
        setup.every(Duration::from_millis(args.after_ms.max(1)));
        Ok(Self)
    }
}

impl Actor for HangAfterInit {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, _wake: Wake) -> Result<Flow, ActorError> {
        tracing::warn!(target: "flotilla::faults", "hanging on purpose");
        loop {
            std::thread::sleep(Duration::from_secs(3600));
        }
    }
}

/// Exits with an error shortly after every start, for restart intensity and backoff.
pub struct CrashLoop;

impl CrashLoop {
    /// Builds the actor; it exits with an error at its first wake, `args.after_ms` (at least 1 ms)
    /// after start.
    pub fn build(setup: &mut Setup<'_>, args: &AfterArgs) -> Result<Self, ActorError> {
        setup.every(Duration::from_millis(args.after_ms.max(1)));
        Ok(Self)
    }
}

impl Actor for CrashLoop {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, _wake: Wake) -> Result<Flow, ActorError> {
        tracing::error!(target: "flotilla::faults", "crash-looping on purpose");
        std::process::exit(CRASH_EXIT_CODE)
    }
}

/// Does its work and stops cleanly (exit code 0): a transient child is then not restarted.
pub struct ExitClean;

impl ExitClean {
    /// Builds the actor; it stops cleanly at its first wake, `args.after_ms` (at least 1 ms) after
    /// start.
    pub fn build(setup: &mut Setup<'_>, args: &AfterArgs) -> Result<Self, ActorError> {
        setup.every(Duration::from_millis(args.after_ms.max(1)));
        Ok(Self)
    }
}

impl Actor for ExitClean {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, _wake: Wake) -> Result<Flow, ActorError> {
        tracing::info!(target: "flotilla::faults", "work done, exiting cleanly");
        Ok(Flow::Stop)
    }
}

/// Ignores SIGTERM and keeps beating: only the supervisor's SIGKILL after the shutdown timeout
/// ends it. Runs without the WaitSet, whose signal handling would honour SIGTERM.
pub fn ignore_sigterm(env: &ActorEnvironment) -> ! {
    // Neither rustix nor nix offers ignoring a signal without unsafe (nix's `signal` is an unsafe
    // fn), and a caught-and-dropped signal would not be the same: SIG_IGN installs no handler.
    // SAFETY: SIG_IGN runs no code in the signal context, so no handler can be unsound.
    unsafe { libc::signal(libc::SIGTERM, libc::SIG_IGN) };
    tracing::warn!(target: "flotilla::faults", actor = %env.actor_name, "ignoring SIGTERM on purpose");
    let heartbeat = Heartbeat::new(env.heartbeat_fd);
    loop {
        heartbeat.beat();
        std::thread::sleep(env.heartbeat_interval.min(Duration::from_millis(100)));
    }
}
