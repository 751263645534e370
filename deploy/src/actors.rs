//! `flotilla actor <kind> ...`: every actor kind the binary carries. Supervisors start these;
//! a user can also run one by hand.

use std::net::{SocketAddr, UdpSocket};
use std::process::ExitCode;
use std::sync::OnceLock;

use clap::Subcommand;
use flotilla_boat::{BoatActor, BoatArgs};
use flotilla_coordinator::{Coordinator, CoordinatorArgs};
use flotilla_demo::faults;
use flotilla_demo::listener::{Listener, ListenerArgs};
use flotilla_demo::ticker::{Ticker, TickerArgs};
use flotilla_gateway::{Gateway, GatewayArgs};
use flotilla_localizer::{DistributorActor, DistributorArgs, LocalizerActor, LocalizerArgs};
use flotilla_pool_sim::{CameraActor, CameraArgs, PoolActor, PoolArgs};
use flotilla_runtime::blocking::{run_blocking, BlockingRunError};
use flotilla_runtime::{run, ActorEnvironment, RunError, Stopped};

#[derive(Subcommand)]
pub enum Kind {
    /// Publishes a tick every period.
    Ticker(TickerArgs),
    /// Logs the ticks it receives.
    Listener(ListenerArgs),
    /// Bridges this host's crossing topics to zenoh and back.
    Gateway(GatewayArgs),
    /// Fault kit: crashes (exit code 3) after N ticks.
    CrashAfter(faults::CrashAfterArgs),
    /// Fault kit: initialises, then hangs so its heartbeat stops.
    HangAfterInit(faults::AfterArgs),
    /// Fault kit: ignores SIGTERM; only SIGKILL ends it.
    IgnoreSigterm,
    /// Fault kit: exits with an error shortly after every start.
    CrashLoop(faults::AfterArgs),
    /// Fault kit: exits cleanly (code 0) after a while.
    ExitClean(faults::AfterArgs),
    /// Fleet clock server (central computer): answers time probes on a UDP socket.
    ClockServer(ClockServerArgs),
    /// Fleet clock client (every other host): estimates offset and drift, publishes the model.
    ClockClient(ClockClientArgs),
    /// Simulated pool: integrates every hull from the boats' actuations, publishes ground truth.
    Pool(PoolArgs),
    /// Simulated overhead camera: detections of the pool's truth in its own frame.
    Camera(CameraArgs),
    /// Camera detections to every boat's world pose (Kalman filter per boat).
    Localizer(LocalizerArgs),
    /// Splits the fleet's poses and plans into one topic per boat.
    Distributor(DistributorArgs),
    /// One boat: tracks its plan from its own poses, drives its thrusters, hooks and winches.
    Boat(BoatArgs),
    /// Scenario free10's planner: trajectories from the sensed starts to the ring.
    Free10Planner(flotilla_free10_planner::PlannerArgs),
    /// Scenario station's planner: every boat shuttles on its own line.
    StationPlanner(flotilla_station::StationPlannerArgs),
    /// The central computer's coordinator: assembles a blueprint, journaled so it resumes.
    Coordinator(CoordinatorArgs),
    /// The assembly planner (central): answers the coordinator's plan requests.
    AssemblyPlanner(flotilla_assembly_planner::AssemblyPlannerArgs),
    /// The trajectory planner (central): answers the coordinator's REPLAN trajectory requests.
    TrajectoryPlanner(flotilla_trajectory_planner::TrajectoryPlannerArgs),
    /// Active stiffness (central): stiffness maps to every docked boat's winch tension.
    Stiffness(flotilla_stiffness::StiffnessArgs),
    /// Records this host's topics into an MCAP file (`flotilla record` as an actor).
    Recorder(flotilla_recorder::cli::Args),
    /// Serves this host's topics to Foxglove over its WebSocket protocol (`flotilla foxglove`).
    Foxglove(flotilla_recorder::cli::FoxgloveArgs),
}

#[derive(Debug, Clone, clap::Args)]
pub struct ClockServerArgs {
    #[arg(long, default_value = "0.0.0.0:7450")]
    pub bind: SocketAddr,
}

#[derive(Debug, Clone, clap::Args)]
pub struct ClockClientArgs {
    /// The central computer's clock server.
    #[arg(long)]
    pub server: SocketAddr,
    /// Probes per second.
    #[arg(long, default_value_t = 8.0, value_parser = crate::numbers::rate_hz)]
    pub rate_hz: f64,
}

/// The kind names manifests may use: the `flotilla actor` subcommands, as clap spells them.
pub fn kinds() -> &'static [&'static str] {
    static ACTOR: OnceLock<clap::Command> = OnceLock::new();
    static KINDS: OnceLock<Vec<&'static str>> = OnceLock::new();
    KINDS.get_or_init(|| {
        ACTOR
            .get_or_init(|| Kind::augment_subcommands(clap::Command::new("actor")))
            .get_subcommands()
            .map(|kind| kind.get_name())
            .collect()
    })
}

pub fn run_kind(kind: Kind) -> ExitCode {
    let result = match kind {
        Kind::Ticker(args) => run("ticker", |setup| Ticker::build(setup, &args)),
        Kind::Listener(args) => run("listener", |setup| Listener::build(setup, &args)),
        Kind::Gateway(args) => run("gateway", |setup| Gateway::build(setup, &args)),
        Kind::CrashAfter(args) => run("crash-after", |setup| {
            faults::CrashAfter::build(setup, &args)
        }),
        Kind::HangAfterInit(args) => run("hang-after-init", |setup| {
            faults::HangAfterInit::build(setup, &args)
        }),
        Kind::IgnoreSigterm => {
            let env = ActorEnvironment::from_process("ignore-sigterm");
            flotilla_runtime::telemetry::install(&env.host, &env.prefix, &env.actor_name);
            faults::ignore_sigterm(&env)
        }
        Kind::CrashLoop(args) => run("crash-loop", |setup| faults::CrashLoop::build(setup, &args)),
        Kind::ExitClean(args) => run("exit-clean", |setup| faults::ExitClean::build(setup, &args)),
        Kind::ClockServer(args) => {
            return blocking_exit_code(run_blocking("clock-server", move |_, stop| {
                let socket = UdpSocket::bind(args.bind)
                    .map_err(|e| format!("cannot bind {}: {e}", args.bind))?;
                flotilla_clock::run_server(socket, stop)
                    .map(drop)
                    .map_err(|e| e.to_string())
            }))
        }
        Kind::ClockClient(args) => {
            return blocking_exit_code(run_blocking("clock-client", move |env, stop| {
                let config = flotilla_clock::ClientConfig {
                    server: args.server,
                    prefix: env.prefix.clone(),
                    rate_hz: args.rate_hz,
                    local_clock: flotilla_clock::LocalClock::default(),
                    estimator: flotilla_clock::EstimatorConfig::default(),
                };
                std::thread::scope(|scope| {
                    scope.spawn(|| report_clock(&env.prefix, stop));
                    flotilla_clock::run_client(config, stop)
                        .map(drop)
                        .map_err(|e| e.to_string())
                })
            }))
        }
        Kind::Pool(args) => run("pool", |setup| PoolActor::build(setup, &args)),
        Kind::Camera(args) => run("camera", |setup| CameraActor::build(setup, &args)),
        Kind::Localizer(args) => run("localizer", |setup| LocalizerActor::build(setup, &args)),
        Kind::Distributor(args) => {
            run("distributor", |setup| DistributorActor::build(setup, &args))
        }
        Kind::Boat(args) => run("boat", |setup| BoatActor::build(setup, &args)),
        Kind::Free10Planner(args) => run("free10-planner", |setup| {
            flotilla_free10_planner::Planner::build(setup, &args)
        }),
        Kind::StationPlanner(args) => run("station-planner", |setup| {
            flotilla_station::StationPlanner::build(setup, &args)
        }),
        Kind::Coordinator(args) => run("coordinator", |setup| Coordinator::build(setup, &args)),
        Kind::AssemblyPlanner(args) => run("assembly-planner", |setup| {
            flotilla_assembly_planner::AssemblyPlanner::build(setup, &args)
        }),
        Kind::TrajectoryPlanner(args) => run("trajectory-planner", |setup| {
            flotilla_trajectory_planner::TrajectoryPlanner::build(setup, &args)
        }),
        Kind::Recorder(args) => return blocking_exit_code(flotilla_recorder::cli::run_actor(args)),
        Kind::Foxglove(args) => {
            return blocking_exit_code(flotilla_recorder::cli::run_live_actor(args))
        }
        Kind::Stiffness(args) => run("stiffness", |setup| {
            flotilla_stiffness::StiffnessActor::build(setup, &args)
        }),
    };
    exit_code(result)
}

/// How often the clock client puts its figures on the telemetry topic.
const CLOCK_REPORT_PERIOD: std::time::Duration = std::time::Duration::from_secs(5);

/// Logs the host's clock model (offset, drift, bound, samples, last sync) every few seconds; the
/// runtime forwards these records to the telemetry topic for dashboards.
fn report_clock(prefix: &str, stop: &std::sync::atomic::AtomicBool) {
    let step = std::time::Duration::from_millis(100);
    let mut waited = std::time::Duration::ZERO;
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        std::thread::sleep(step);
        waited += step;
        if waited < CLOCK_REPORT_PERIOD {
            continue;
        }
        waited = std::time::Duration::ZERO;
        let status = flotilla_clock::FleetClock::open(prefix)
            .map_err(|e| e.to_string())
            .and_then(|c| c.status().map_err(|e| e.to_string()));
        match status {
            Ok(s) if s.synced => tracing::info!(
                target: "flotilla::clock",
                offset_ns = s.offset_ns,
                drift_ppm = s.drift_ppm,
                bound_ns = s.bound_ns,
                samples = s.samples_used,
                since_last_sync_s = s.since_last_sync_s,
                "fleet clock"
            ),
            Ok(_) => tracing::info!(target: "flotilla::clock", "fleet clock not synced yet"),
            Err(e) => {
                tracing::warn!(target: "flotilla::clock", error = %e, "fleet clock model unreadable")
            }
        }
    }
}

fn blocking_exit_code(result: Result<(), BlockingRunError>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let error = flotilla_runtime::error_chain(&e);
            tracing::error!(target: "flotilla::runtime", %error, "actor failed");
            ExitCode::FAILURE
        }
    }
}

fn exit_code(result: Result<Stopped, RunError>) -> ExitCode {
    match result {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            // The tracing subscriber may not be installed if the failure came first.
            eprintln!("{}", flotilla_runtime::error_chain(&e));
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_manifest_kinds_are_the_actor_subcommands_without_clap_help() {
        let kinds = super::kinds();
        for kind in [
            "ticker",
            "ignore-sigterm",
            "clock-server",
            "coordinator",
            "assembly-planner",
            "trajectory-planner",
            "recorder",
            "foxglove",
        ] {
            assert!(kinds.contains(&kind), "{kind} missing from {kinds:?}");
        }
        assert!(!kinds.contains(&"help"), "{kinds:?}");
    }
}
