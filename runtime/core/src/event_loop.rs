//! The blocking loop every actor process runs.

use flotilla_transports::trace;
use flotilla_transports::LocalNode;
use iceoryx2::prelude::{ipc, CallbackProgression, WaitSetBuilder};
use iceoryx2::waitset::WaitSetRunResult;

use crate::actor::{Actor, ActorError, Context, Flow, Setup, TimerId, Wake};
use crate::environment::ActorEnvironment;
use crate::heartbeat::Heartbeat;
use crate::telemetry::{self, TelemetryForwarder, TelemetryQueue};
use crate::topic_stats::{StatsReporter, STATS_PERIOD};
use crate::trace_telemetry::TraceForwarder;

/// How the loop ended when the actor did not fail.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stopped {
    /// SIGTERM: the supervisor asked the actor to stop.
    Terminated,
    /// SIGINT (Ctrl-C on an actor run by hand).
    Interrupted,
    /// The actor returned [`Flow::Stop`].
    Finished,
}

/// Why [`run`] ended other than with a clean stop.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The actor's iceoryx2 node could not be made.
    #[error(transparent)]
    Node(#[from] flotilla_transports::deployment::NodeCreateError),
    /// The host's iceoryx2 deployment (its prefix) is not usable.
    #[error(transparent)]
    Deployment(#[from] flotilla_transports::deployment::DeploymentError),
    /// The actor's `build` failed.
    #[error("actor failed to start")]
    Build(#[source] ActorError),
    /// The actor failed while handling a wake-up.
    #[error("actor failed")]
    Actor(#[source] ActorError),
    /// The iceoryx2 WaitSet the loop blocks in failed.
    #[error("event loop failed: {0}")]
    WaitSet(String),
}

/// Runs an actor until SIGTERM, SIGINT, [`Flow::Stop`] or an error.
///
/// `build` opens the actor's ports through [`Setup`]; the loop then blocks in an iceoryx2 WaitSet
/// on the subscribed topics, the actor's timers and the heartbeat period, so an idle actor uses no
/// CPU. The heartbeat is beaten from this loop (not a thread of its own) so that an actor stuck in
/// a handler stops beating and its supervisor kills it.
pub fn run<A: Actor>(
    kind: &str,
    build: impl FnOnce(&mut Setup<'_>) -> Result<A, ActorError>,
) -> Result<Stopped, RunError> {
    let env = ActorEnvironment::from_process(kind);
    let queue = telemetry::install(&env.host, &env.prefix, &env.actor_name);
    let deployment = flotilla_transports::Deployment::new(&env.prefix)?;
    let node = deployment.node(&env.actor_name)?;
    let heartbeat = Heartbeat::new(env.heartbeat_fd);
    heartbeat.beat();

    let mut setup = Setup {
        env: &env,
        node: &node,
        wakeups: Vec::new(),
        timers: Vec::new(),
    };
    let mut actor = build(&mut setup).map_err(RunError::Build)?;
    let Setup {
        wakeups, timers, ..
    } = setup;
    // The telemetry and statistics topics open after the actor's first turn: a restarted actor
    // publishes its first message without waiting for them (the log queue holds what comes
    // before).
    let mut deferred = Some(queue);
    let mut telemetry = None;
    let mut stats = None;
    let mut traces = None;

    // Building the ports (a zenoh session, on a gateway) may take most of a deadline on a loaded
    // machine: the actor is alive once they are open.
    heartbeat.beat();

    let waitset = WaitSetBuilder::new()
        .create::<ipc::Service>()
        .map_err(|e| RunError::WaitSet(format!("{e:?}")))?;
    let attach_failed = |e| RunError::WaitSet(format!("cannot attach to the WaitSet: {e:?}"));
    let mut wakeup_guards = Vec::with_capacity(wakeups.len());
    for wakeup in &wakeups {
        wakeup_guards.push(
            waitset
                .attach_notification(&**wakeup)
                .map_err(attach_failed)?,
        );
    }
    let mut timer_guards = Vec::with_capacity(timers.len());
    for period in &timers {
        timer_guards.push(waitset.attach_interval(*period).map_err(attach_failed)?);
    }
    let heartbeat_guard = waitset
        .attach_interval(env.heartbeat_interval)
        .map_err(attach_failed)?;
    let stats_guard = waitset
        .attach_interval(STATS_PERIOD)
        .map_err(attach_failed)?;

    tracing::info!(target: "flotilla::runtime", actor = %env.actor_name, kind, "running");
    let clock = flotilla_clock::FleetClock::open(&env.prefix).ok();
    let mut ctx = Context {
        env: &env,
        node: &node,
        clock: clock.as_ref(),
    };
    let mut failure = None;
    let mut finished = false;
    let stopped = loop {
        let mut messages = false;
        let mut report_stats = false;
        let mut fired = Vec::new();
        let result = waitset.wait_and_process_once(|id| {
            for (wakeup, guard) in wakeups.iter().zip(&wakeup_guards) {
                if id.has_event_from(guard) {
                    // Consume the notification, or the WaitSet would report it again at once.
                    let _ = wakeup.try_wait(|_| {});
                    messages = true;
                }
            }
            if id.has_event_from(&stats_guard) {
                report_stats = true;
            }
            for (index, guard) in timer_guards.iter().enumerate() {
                if id.has_event_from(guard) {
                    fired.push(TimerId(index));
                }
            }
            CallbackProgression::Continue
        });
        match result {
            Ok(WaitSetRunResult::TerminationRequest) => break Stopped::Terminated,
            Ok(WaitSetRunResult::Interrupt) => break Stopped::Interrupted,
            Ok(_) => {}
            Err(e) => return Err(RunError::WaitSet(format!("{e:?}"))),
        }
        heartbeat.beat();
        let wakes = messages
            .then_some(Wake::Messages)
            .into_iter()
            .chain(fired.into_iter().map(Wake::Timer));
        for wake in wakes {
            // Each wake starts untraced: a trace comes in with a message, or the actor begins one.
            trace::clear();
            let _ = trace::take_touched();
            let began_ns = trace::unix_ns();
            match actor.on_wake(&mut ctx, wake) {
                Ok(Flow::Continue) => {}
                Ok(Flow::Stop) => finished = true,
                Err(e) => failure = Some(e),
            }
            let touched = trace::take_touched();
            if touched != 0 {
                let name = match wake {
                    Wake::Messages => "messages".to_owned(),
                    Wake::Timer(TimerId(index)) => format!("timer {index}"),
                };
                trace::record_turn(touched, &name, began_ns);
            }
            if finished || failure.is_some() {
                break;
            }
        }
        // What the runtime publishes itself (logs, statistics, traces) is no part of a trace.
        trace::clear();
        if let Some(queue) = deferred.take() {
            (telemetry, stats, traces) = open_telemetry(&node, &env, queue);
        }
        if let Some(forwarder) = telemetry.as_mut() {
            forwarder.flush();
        }
        if let Some(forwarder) = traces.as_mut() {
            forwarder.flush(clock.as_ref());
        }
        if report_stats {
            if let Some(reporter) = stats.as_mut() {
                reporter.report();
            }
        }
        if let Some(e) = failure.take() {
            let error = crate::actor::error_chain(&e);
            tracing::error!(target: "flotilla::runtime", %error, "actor failed");
            if let Some(forwarder) = telemetry.as_mut() {
                forwarder.flush();
            }
            return Err(RunError::Actor(e));
        }
        if finished {
            break Stopped::Finished;
        }
    };
    let _ = &heartbeat_guard;
    if let Some(queue) = deferred.take() {
        (telemetry, _, traces) = open_telemetry(&node, &env, queue);
    }
    trace::clear();
    actor.on_stop(&mut ctx);
    tracing::info!(target: "flotilla::runtime", actor = %env.actor_name, ?stopped, "stopped");
    trace::clear();
    if let Some(forwarder) = telemetry.as_mut() {
        forwarder.flush();
    }
    if let Some(forwarder) = traces.as_mut() {
        forwarder.flush(clock.as_ref());
    }
    Ok(stopped)
}

/// The actor's log forwarder, topic statistics and trace events; any is `None`, with a warning,
/// when its topic cannot be opened (the actor runs on without it).
fn open_telemetry(
    node: &LocalNode,
    env: &ActorEnvironment,
    queue: TelemetryQueue,
) -> (
    Option<TelemetryForwarder>,
    Option<StatsReporter>,
    Option<TraceForwarder>,
) {
    let telemetry = match TelemetryForwarder::open(node, queue) {
        Ok(forwarder) => Some(forwarder),
        Err(e) => {
            tracing::warn!(target: "flotilla::runtime", error = %e, "telemetry topic unavailable; logs go to stderr only");
            None
        }
    };
    let stats = match StatsReporter::open(node, &env.host, &env.actor_name, &env.prefix) {
        Ok(reporter) => Some(reporter),
        Err(e) => {
            tracing::warn!(target: "flotilla::runtime", error = %e, "statistics topic unavailable; no topic statistics");
            None
        }
    };
    let traces = match TraceForwarder::open(node, &env.host, &env.actor_name) {
        Ok(forwarder) => Some(forwarder),
        Err(e) => {
            tracing::warn!(target: "flotilla::runtime", error = %e, "trace topic unavailable; no trace events");
            None
        }
    };
    (telemetry, stats, traces)
}
