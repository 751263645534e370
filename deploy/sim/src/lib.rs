//! `flotilla sim`: the whole fleet on this machine, as supervised actor processes.
//!
//! Every simulated host is a supervision tree started in this process from a generated manifest
//! (written to the results folder, so `flotilla up` can run the same files): a central host
//! (zenoh router, gateway, pool, four cameras, localizer, distributor and the scenario's actors)
//! and one host per boat (a client gateway that dials central, and the boat actor; with
//! `--boats-per-host K`, K boat actors behind one gateway). The launcher
//! watches the run from an iceoryx2 node of its own on the central host, shows progress on stderr,
//! stops at the scenario's end or the timeout, shuts every tree down (boats first, central last,
//! each in reverse start order), removes every host's iceoryx2 files and writes the results:
//! `summary.json`, the manifests, the actors' logs and `paths.svg`.
//!
//! [`run`] returns a [`Report`] and prints nothing itself: the progress line goes to the writer
//! handed in, and the binary prints the report. [`bench`] holds the benchmarks (`flotilla bench`).

#![warn(missing_docs)]

use std::collections::BTreeMap;

mod assembly;
pub mod bench;
mod chaos;
mod faults;
mod free10;
mod hosts;
mod layout;
mod metrics;
mod monitor;
mod network;
pub mod plan;
mod pose_age;
mod pull;
mod record;
mod scenario;
mod secure;
mod sim_dashboard;
mod stall;
mod station;
mod stiffness20;
mod summary;
mod svg;
pub mod waves;

pub use summary::Summary;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Receiver;
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::Context as _;
use flotilla_physics::WorldConfig;
use flotilla_runtime::launch::{supervisor_spec, DeadNodeCleanup};
use flotilla_runtime::manifest::Manifest;
use flotilla_runtime::manifest_file::ManifestFile;
use flotilla_supervisor::{Supervisor, SupervisorEvent, SupervisorHandle, SupervisorOptions};
use flotilla_transports::Deployment;
use serde_json::Value;

// The CLI checks its numbers as the actors do (`crate::numbers::...` in the value parsers).
use flotilla_runtime::numbers;
use hosts::Fleet;
use monitor::Monitor;
use scenario::Scenario;

/// How often the launcher reads the topics it watches.
const POLL: Duration = Duration::from_millis(10);
const PROGRESS_EVERY: Duration = Duration::from_millis(500);

/// The scenarios `flotilla sim --scenario` runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ScenarioName {
    /// Concurrent free manoeuvres (paper VIII-1, Fig. 15): left to a ring on the right.
    Free10,
    /// The coordinator assembles a blueprint (default: the island of six) and holds it on station.
    Assembly,
    /// Load test: up to 100 boats on a grid, each shuttling on its own line for a minute.
    Station,
    /// Active stiffness (paper VIII-4): 20 boats placed docked in waves of 1 m wavelength,
    /// stiffness switched from low to high halfway.
    Stiffness20,
}

/// `flotilla sim`'s options.
#[derive(clap::Args)]
pub struct Args {
    #[arg(long, value_enum, default_value = "assembly")]
    scenario: ScenarioName,
    /// Boats in the pool (free10: 10; assembly: one per site up to 25 for an island, six for a
    /// blueprint with fixed pieces; station: 10).
    #[arg(long)]
    boats: Option<usize>,
    /// Scenario assembly: the blueprint to assemble (default: the island of six).
    #[arg(long)]
    blueprint: Option<PathBuf>,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Simulation seconds per wall second.
    #[arg(long, default_value_t = 1.0, value_parser = crate::numbers::speed)]
    speed: f64,
    /// Give up after this many wall seconds.
    #[arg(long, default_value_t = 900.0, value_parser = crate::numbers::wall_seconds)]
    timeout: f64,
    /// End the run with exit code 2 and a diagnosis when no site has been filled and no docking
    /// attempt made for this many seconds of pool time.
    #[arg(long, default_value_t = 180.0)]
    stall_after: f64,
    /// Mount camera 1 off its calibration, as in the paper (jumps at x = -3 m and 0 m).
    #[arg(long)]
    calibration_error: bool,
    /// Fault injection: `kill-every=SECONDS[,actors=KIND,...]` SIGKILLs a random actor at that
    /// period (kinds: coordinator, assembly-planner, trajectory-planner, free10-planner,
    /// localizer, distributor, camera, gateway, boat);
    /// wall seconds, or pool seconds with `--lockstep`.
    #[arg(long)]
    chaos: Option<chaos::ChaosSpec>,
    /// Lock step: the pool advances only when every actor of the loop has answered, so the same
    /// seed gives the same run (see the README).
    #[arg(long)]
    lockstep: bool,
    /// End the run at this simulated time.
    #[arg(long, value_parser = crate::numbers::sim_seconds)]
    sim_seconds: Option<f64>,
    /// A camera shadow `centre_x,centre_y,width,height,from_s,to_s` (m, pool seconds) every camera
    /// loses its detections in; repeat per shadow. Replaces the scenario's default shadow.
    #[arg(long = "occlusion", value_parser = flotilla_pool_sim::args::parse_occlusion, allow_hyphen_values = true)]
    occlusions: Vec<flotilla_physics::camera::Occlusion>,
    /// No camera shadow, not even the scenario's default.
    #[arg(long)]
    no_occlusion: bool,
    /// Boats per simulated boat computer (default 1: one host, gateway and zenoh session per
    /// boat). More per host saves a gateway each for load tests.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    boats_per_host: u64,
    /// Still water: no current, wind gusts or waves in the pool.
    #[arg(long)]
    calm: bool,
    /// Scenario assembly: `SITE[@DELAY]` takes the module at SITE out of the finished
    /// structure DELAY pool seconds (default 5) after it is first complete (a boat goes back
    /// to its home); the run ends when it is filled again. Repeat per pull.
    #[arg(long = "pull")]
    pulls: Vec<pull::PullSpec>,
    /// Mutual TLS on every zenoh link, fresh certificates in the results folder's `certs`, and
    /// the router's default-deny access control from the manifests.
    #[arg(long)]
    secure: bool,
    /// Serve a live dashboard of the run on ADDR (e.g. 127.0.0.1:8080; see `flotilla dashboard`).
    #[arg(long, value_name = "ADDR", value_parser = flotilla_dashboard::parse_addr)]
    dashboard: Option<std::net::SocketAddr>,
    /// Record the central host's topics into this MCAP file (a supervised `recorder` actor).
    #[arg(long)]
    record: Option<PathBuf>,
    /// Serve the central host's topics live to Foxglove on ADDR (e.g. 127.0.0.1:8765; a
    /// supervised `foxglove` actor, see `flotilla foxglove`).
    #[arg(long, value_name = "ADDR", value_parser = flotilla_dashboard::parse_addr)]
    foxglove: Option<std::net::SocketAddr>,
    /// Every host keeps its last S seconds of topics in memory and writes them to
    /// `OUT/blackbox/HOST.mcap` when a supervisor gives up or a restart storm begins.
    #[arg(long, value_name = "S", value_parser = flotilla_recorder::cli::blackbox_seconds)]
    blackbox: Option<f64>,
    /// Where the hosts' traffic goes: `loopback` (the default), or `netns`: every host in its own
    /// network namespace behind the userspace WiFi emulator (needs root).
    #[arg(long, value_enum, default_value = "loopback")]
    network: network::NetworkMode,
    /// With `--network netns`: what each boat host's link does to packets (`ideal`, `lan`,
    /// `wifi`: 5 ms +/- 2 ms and 5 % loss, `bad`: 20 % bursty loss and 200 ms stalls). Default lan.
    #[arg(long, value_parser = network::parse_profile)]
    link: Option<String>,
    /// A network fault on a schedule of pool seconds: `partition=HOST@START+DURATION`,
    /// `oneway=HOST@START+DURATION` (HOST's outgoing packets dropped) or `kill-router@T`; HOST is
    /// `central` or `boat:N`. Partitions need `--network netns`. Repeat per fault.
    #[arg(long = "fault")]
    faults: Vec<faults::FaultSpec>,
    /// Print the summary as one JSON object on the last line of stdout.
    #[arg(long)]
    json: bool,
    /// Results folder (default results/sim-<unix time>).
    #[arg(long)]
    out: Option<PathBuf>,
}

struct Host {
    name: String,
    prefix: String,
    tree: SupervisorHandle,
    events: Receiver<SupervisorEvent>,
    _telemetry: flotilla_runtime::tree_telemetry::TreeTelemetry,
}

/// An option that must be a positive finite number, refused with its name and value otherwise.
pub(crate) fn ensure_positive(flag: &str, value: f64) -> anyhow::Result<()> {
    anyhow::ensure!(
        value.is_finite() && value > 0.0,
        "{flag} {value} must be positive"
    );
    Ok(())
}

/// Runs the simulation `args` describes to its end, writing a progress line to `progress` as it
/// goes; `kinds` are the actor kinds the binary carries (every manifest is checked against
/// them). The results are in the folder the report names.
pub fn run(args: Args, kinds: &[&str], progress: &mut dyn Write) -> anyhow::Result<Report> {
    ensure_positive("--speed", args.speed)?;
    ensure_positive("--timeout", args.timeout)?;
    ensure_positive("--stall-after", args.stall_after)?;
    let link = link_profile(&args)?;
    let out = args.out.clone().unwrap_or_else(default_out);
    std::fs::create_dir_all(out.join("manifests"))
        .with_context(|| format!("cannot create {}", out.display()))?;
    let scenario: Box<dyn Scenario> = match args.scenario {
        ScenarioName::Free10 => Box::new(free10::Free10::new(args.boats.unwrap_or(10), args.seed)?),
        ScenarioName::Assembly => Box::new(assembly::Assembly::new(
            args.boats,
            args.blueprint.as_deref(),
            &out.join("journal"),
        )?),
        ScenarioName::Station => Box::new(station::Station::new(args.boats.unwrap_or(10))?),
        ScenarioName::Stiffness20 => Box::new(stiffness20::Stiffness20::new(
            args.boats.unwrap_or(stiffness20::BOATS),
            args.sim_seconds,
        )?),
    };
    check_faults(&args, scenario.start_poses().len())?;
    let mut fleet = Fleet {
        run: format!("sim{}", std::process::id()),
        // In namespaces of its own the router's port is free by construction.
        port: if link.is_some() {
            ROUTER_PORT
        } else {
            free_port()?
        },
        central_addr: link.as_ref().map(|_| flotilla_netem::address(0)),
        speed: args.speed,
        seed: args.seed,
        calibration_error: args.calibration_error,
        starts: scenario.start_poses().to_vec(),
        obstacles: scenario.obstacles(),
        anchored: scenario.anchored(),
        boats_per_host: args.boats_per_host as usize,
        calm: args.calm,
        chaos_every: args.chaos.as_ref().map(|c| c.every),
        extra: scenario.central_actors(),
        blackbox: match args.blackbox {
            Some(seconds) => Some((seconds, record::blackbox_dir(&out)?)),
            None => None,
        },
        lockstep: args.lockstep,
        sim_seconds: args.sim_seconds,
        occlusions: args.occlusions.clone(),
        default_occlusions: scenario.occlusions(),
        no_occlusion: args.no_occlusion,
        secure: args.secure,
        pool_args: scenario.pool_args(),
        boat_args: scenario.boat_args(),
    };
    if let Some(file) = &args.record {
        fleet.extra.push(record::recorder_line(file, &out)?);
    }
    if let Some(addr) = args.foxglove {
        fleet.extra.push(record::foxglove_line(addr)?);
    }
    if args.secure {
        secure::issue_certificates(&out, &fleet)?;
    }
    let mut manifests = vec![write_manifest(
        &out,
        "central",
        &fleet.central_manifest(),
        kinds,
    )?];
    for host in 0..fleet.boat_hosts() {
        manifests.push(write_manifest(
            &out,
            &secure::boat_manifest_name(host),
            &fleet.boat_manifest(host),
            kinds,
        )?);
    }

    // Before anything starts, so that every way out of this function (an error, Ctrl-C, the end)
    // drops it after the hosts and removes its namespaces.
    let net = match &link {
        Some(profile) => {
            let names: Vec<String> = manifests.iter().map(|m| m.host.clone()).collect();
            Some(network::SimNetwork::create(
                &names,
                profile,
                fleet.boats_per_host,
                args.seed,
            )?)
        }
        None => None,
    };
    let mut faults = faults::Faults::new(&args.faults);
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, stop.clone()).context("cannot handle signals")?;
    }
    let central = Deployment::new(&fleet.central_host())?;
    let mut monitor = Monitor::open(&central)?;
    let boat_hosts: Vec<(String, Vec<u32>)> = (0..fleet.boat_hosts())
        .map(|h| {
            (
                fleet.boat_host(h),
                fleet.boats_of(h).map(|b| b as u32).collect(),
            )
        })
        .collect();
    let mut pose_ages = pose_age::PoseAges::open(&boat_hosts)?;
    let program = std::env::current_exe().context("cannot find the flotilla executable")?;
    let started = Instant::now();
    let mut hosts = Vec::with_capacity(manifests.len());
    let mut outcome = Ok(());
    for (index, manifest) in manifests.iter().enumerate() {
        let namespace = net.as_ref().and_then(|n| n.namespace(index));
        // A tree started from a thread inside a namespace runs there, and so do the children its
        // supervisor thread spawns: threads and processes inherit their creator's namespace.
        let started = match namespace {
            Some(namespace) => namespace
                .run(|| start_host(manifest, &program, &out))
                .map_err(anyhow::Error::from)
                .and_then(|started| started),
            None => start_host(manifest, &program, &out),
        };
        match started {
            Ok(host) => hosts.push(host),
            Err(e) => {
                outcome = Err(e);
                break;
            }
        }
    }

    let mut dashboard = None;
    if let (Some(addr), Ok(())) = (args.dashboard, &outcome) {
        match sim_dashboard::start(addr, &hosts, &fleet, scenario.as_ref(), progress) {
            Ok(served) => dashboard = Some(served),
            Err(e) => outcome = Err(e),
        }
    }
    if let (Some(addr), Ok(())) = (args.foxglove, &outcome) {
        let _ = writeln!(progress, "Foxglove on ws://{addr}");
    }
    let mut chaos = args
        .chaos
        .clone()
        .map(|spec| chaos::Chaos::new(spec, &manifests, args.seed));
    let timeout = Duration::from_secs_f64(args.timeout);
    let mut restarts = 0u64;
    // Restarts by actor name (the same name on every boat host counts together).
    let mut restarted: std::collections::BTreeMap<String, u64> = Default::default();
    let mut last_progress = Instant::now();
    let mut finished = false;
    anyhow::ensure!(
        args.pulls.is_empty() || args.scenario == ScenarioName::Assembly,
        "--pull takes a module out of an assembled structure: it needs --scenario assembly"
    );
    let mut pulls = pull::Pulls::new(&args.pulls);
    let mut stall = stall::StallWatch::new(args.stall_after);
    let mut stalled = false;
    let mut stiffness_commanded = false;
    // `--sim-seconds` reached: the run was as long as asked, whether or not the scenario is done.
    let mut at_limit = false;
    while outcome.is_ok() && !stop.load(Ordering::Relaxed) && started.elapsed() < timeout {
        std::thread::sleep(POLL);
        monitor.poll(&|o| scenario.complete_in_truth(o));
        pose_ages.poll(monitor.observed.time_s);
        for (index, host) in hosts.iter().enumerate() {
            for event in host.events.try_iter() {
                if let SupervisorEvent::Restarted { name, .. } = event {
                    if index == 0 && name == "gateway" {
                        faults.router_restarted(
                            monitor.observed.time_s,
                            started.elapsed().as_secs_f64(),
                        );
                    }
                    restarts += 1;
                    *restarted.entry(name).or_insert(0u64) += 1;
                }
            }
        }
        if let Some((down, ended)) = hosts
            .iter()
            .find_map(|h| h.tree.wait_timeout(Duration::ZERO).map(|ended| (h, ended)))
        {
            outcome = Err(match ended {
                Err(failure) => anyhow::anyhow!("host {} stopped: {failure}", down.name),
                Ok(()) => anyhow::anyhow!("host {} stopped", down.name),
            });
            break;
        }
        if let Some(chaos) = chaos.as_mut() {
            let trees: Vec<&SupervisorHandle> = hosts.iter().map(|h| &h.tree).collect();
            // In lock step every timer of the run is on pool time, the kills' too.
            let now_s = if args.lockstep {
                monitor.observed.time_s
            } else {
                started.elapsed().as_secs_f64()
            };
            chaos.tick(now_s, &trees);
        }
        for action in faults.due(monitor.observed.time_s, started.elapsed().as_secs_f64()) {
            match (action, hosts.first(), &net) {
                (faults::Action::KillRouter, Some(central), _) => {
                    if let Err(error) = central.tree.kill("gateway") {
                        tracing::warn!(%error, "kill-router: the central gateway was not killed");
                    }
                }
                (faults::Action::Cut { .. }, _, Some(net)) => net.apply(action),
                _ => {}
            }
        }
        if last_progress.elapsed() >= PROGRESS_EVERY {
            last_progress = Instant::now();
            show_progress(
                progress,
                scenario.as_ref(),
                &monitor,
                started.elapsed(),
                restarts,
            );
        }
        if !stiffness_commanded {
            if let Some(command) = scenario.stiffness_command(&monitor.observed) {
                monitor.command_stiffness(&command);
                stiffness_commanded = true;
            }
        }
        let done = scenario.done(&monitor.observed);
        for site in pulls.due(monitor.observed.time_s, done) {
            match scenario.pull_out(site, &monitor.observed) {
                Some(request) => monitor.pull_out(&request),
                None => tracing::warn!(site, "nothing to pull out at that site"),
            }
        }
        if done && pulls.all_made() {
            finished = true;
            break;
        }
        if monitor.observed.pool_ended() {
            at_limit = true;
            break;
        }
        let observed = &monitor.observed;
        if stall.observe(observed.time_s, scenario.advancing(observed)) {
            stalled = true;
            break;
        }
    }
    let wall_seconds = started.elapsed().as_secs_f64();
    drop(dashboard);
    // Heal what is still cut, so the trees shut down over a working network.
    if let Some(net) = &net {
        for host in faults.open_cuts() {
            for both_ways in [true, false] {
                net.apply(faults::Action::Cut {
                    host,
                    both_ways,
                    cut: false,
                });
            }
        }
    }
    let _ = writeln!(progress);
    // `restarts` counts failures during the run: whatever the shutdown does is not one.
    for host in hosts.iter().rev() {
        host.tree.shutdown();
    }
    let observed = &monitor.observed;
    let diagnosis = if stalled {
        scenario.diagnose(observed)
    } else {
        Vec::new()
    };
    let summary = summary(
        scenario.as_ref(),
        observed,
        &args,
        RunFigures {
            finished,
            restarts,
            restarts_by_actor: restarted,
            wall_seconds,
            stalled: stalled.then(|| (stall.since_s(), diagnosis.clone())),
            pulled_out: pulls.performed(),
            link,
            faults: faults.summary(),
            link_stats: net.as_ref().map(|net| net.summary()),
            pose_ages: &pose_ages,
            chaos: chaos.as_ref().map(|chaos| chaos.kills()),
        },
    );
    let headline = scenario.headline(observed);
    let pool = WorldConfig::default().pool;
    let written = std::fs::write(out.join("summary.json"), pretty(&summary)).and_then(|()| {
        std::fs::write(
            out.join("paths.svg"),
            svg::render(
                &pool,
                &observed.sensed,
                &scenario.marks(),
                &scenario.structure(observed),
            ),
        )
    });
    let written = written.and_then(|()| {
        scenario
            .figures(observed)
            .into_iter()
            .try_for_each(|(name, text)| std::fs::write(out.join(name), text))
    });
    drop(monitor);
    drop(pose_ages);
    for host in &hosts {
        remove_files(&host.name);
    }
    if hosts.len() < manifests.len() {
        remove_files(&fleet.central_host());
    }
    outcome?;
    written.with_context(|| format!("cannot write the results to {}", out.display()))?;
    Ok(Report {
        summary,
        headline,
        out,
        stall: stalled.then(|| Stall {
            after_s: stall.after_s(),
            since_s: stall.since_s(),
            diagnosis,
        }),
        json: args.json,
        ended: finished || at_limit,
    })
}

/// What a run found: the summary (also in `summary.json`), and how it ended.
#[derive(Debug, Clone)]
pub struct Report {
    /// What `summary.json` holds.
    pub summary: Summary,
    /// The scenario's one-line result.
    pub headline: String,
    /// The results folder.
    pub out: PathBuf,
    /// Set when the run ended because it stalled.
    pub stall: Option<Stall>,
    /// `--json`: the summary goes on the last line of stdout too.
    pub json: bool,
    /// The scenario finished, or the run was as long as `--sim-seconds` asked.
    pub ended: bool,
}

/// How a stalled run stalled.
#[derive(Debug, Clone)]
pub struct Stall {
    /// The `--stall-after` threshold, pool seconds.
    pub after_s: f64,
    /// Pool time since which nothing advanced.
    pub since_s: f64,
    /// What the scenario says held it up, one line each.
    pub diagnosis: Vec<String>,
}

impl Report {
    /// The process's exit code: 2 for a stall, success when the run ended as asked.
    pub fn exit_code(&self) -> ExitCode {
        if self.stall.is_some() {
            ExitCode::from(2)
        } else if self.ended {
            ExitCode::SUCCESS
        } else {
            ExitCode::FAILURE
        }
    }

    /// Writes the summary lines (and with `--json` the summary object last) to `out` and the
    /// stall's diagnosis to `err`, as `flotilla sim` prints them.
    pub fn write(&self, out: &mut dyn Write, err: &mut dyn Write) -> std::io::Result<()> {
        write_summary(out, &self.summary, &self.headline, &self.out)?;
        if let Some(stall) = &self.stall {
            writeln!(
                err,
                "stalled: no site filled and no docking attempt for {:.0} s of pool time (since {:.1} s):",
                stall.after_s, stall.since_s
            )?;
            for line in &stall.diagnosis {
                writeln!(err, "  {line}")?;
            }
        }
        if self.json {
            writeln!(
                out,
                "{}",
                serde_json::to_string(&self.summary).unwrap_or_default()
            )?;
        }
        Ok(())
    }
}

/// The router's port when central has a namespace of its own.
const ROUTER_PORT: u16 = 7447;

/// The link profile of a `--network netns` run (`lan` unless `--link` names one); `None` on
/// loopback, where `--link` is refused.
fn link_profile(args: &Args) -> anyhow::Result<Option<String>> {
    match (args.network, &args.link) {
        (network::NetworkMode::Loopback, Some(link)) => anyhow::bail!(
            "--link {link} emulates a link between network namespaces: it needs --network netns"
        ),
        (network::NetworkMode::Loopback, None) => Ok(None),
        (network::NetworkMode::Netns, link) => {
            Ok(Some(link.clone().unwrap_or_else(|| "lan".to_owned())))
        }
    }
}

/// Faults that cut a link need the emulated network, and must name boats the run has.
fn check_faults(args: &Args, boats: usize) -> anyhow::Result<()> {
    for fault in &args.faults {
        let Some(host) = fault.cut_host() else {
            continue;
        };
        anyhow::ensure!(
            args.network == network::NetworkMode::Netns,
            "--fault {host}: partitions cut an emulated link, they need --network netns"
        );
        if let faults::HostRef::Boat(boat) = host {
            anyhow::ensure!(
                boat < boats,
                "--fault names boat {boat}, but the run has boats 0 to {}",
                boats.saturating_sub(1)
            );
        }
    }
    Ok(())
}

fn default_out() -> PathBuf {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    PathBuf::from("results").join(format!("sim-{secs}"))
}

fn free_port() -> anyhow::Result<u16> {
    let listener = std::net::TcpListener::bind("127.0.0.1:0")
        .context("no free loopback port for the central router")?;
    Ok(listener.local_addr()?.port())
}

fn write_manifest(
    out: &Path,
    name: &str,
    file: &ManifestFile,
    kinds: &[&str],
) -> anyhow::Result<Manifest> {
    let path = out.join("manifests").join(format!("{name}.toml"));
    let text = file
        .to_toml()
        .with_context(|| format!("cannot write manifest {name}"))?;
    std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))?;
    let mut manifest = Manifest::load(&path)?;
    manifest.check_kinds(kinds)?;
    manifest.resolve_bridges(flotilla_messages::topics::DECLARATIONS)?;
    Ok(manifest)
}

fn start_host(manifest: &Manifest, program: &Path, out: &Path) -> anyhow::Result<Host> {
    let deployment = Deployment::new(&manifest.prefix)?;
    let options = SupervisorOptions::new(out.join("logs").join(&manifest.host))
        .hooks(Arc::new(DeadNodeCleanup::new(deployment.clone())));
    let tree = Supervisor::start(supervisor_spec(manifest, program), options)
        .with_context(|| format!("cannot start host {}", manifest.host))?;
    let events = tree.events();
    let telemetry =
        flotilla_runtime::tree_telemetry::TreeTelemetry::spawn(&tree, &deployment, &manifest.host);
    Ok(Host {
        name: manifest.host.clone(),
        prefix: manifest.prefix.clone(),
        tree,
        events,
        _telemetry: telemetry,
    })
}

fn remove_files(prefix: &str) {
    match Deployment::new(prefix).map(|d| d.remove_files()) {
        Ok(Ok(_)) => {}
        Ok(Err(e)) => {
            tracing::warn!(prefix, error = %e, "could not remove the host's iceoryx2 files")
        }
        Err(e) => tracing::warn!(prefix, error = %e, "could not open the host's deployment"),
    }
}

fn show_progress(
    progress: &mut dyn Write,
    scenario: &dyn Scenario,
    monitor: &Monitor,
    wall: Duration,
    restarts: u64,
) {
    let o = &monitor.observed;
    let wall = wall.as_secs_f64();
    let line = format!(
        "\rsim {:7.1} s  wall {:6.1} s  x{:4.2}  {}  restarts {}   ",
        o.time_s,
        wall,
        o.time_s / wall.max(1e-9),
        scenario.progress(o),
        restarts
    );
    // Progress is for a person watching; a closed terminal must not end the run.
    let _ = progress.write_all(line.as_bytes());
    let _ = progress.flush();
}

/// Everything a run found but what only the end of the run knows.
struct RunFigures<'a> {
    finished: bool,
    restarts: u64,
    restarts_by_actor: BTreeMap<String, u64>,
    wall_seconds: f64,
    stalled: Option<(f64, Vec<String>)>,
    pulled_out: usize,
    link: Option<String>,
    faults: Value,
    link_stats: Option<Value>,
    pose_ages: &'a pose_age::PoseAges,
    chaos: Option<&'a BTreeMap<String, u64>>,
}

fn summary(
    scenario: &dyn Scenario,
    o: &monitor::Observed,
    args: &Args,
    run: RunFigures<'_>,
) -> Summary {
    let lockstep = o.lockstep();
    let lockstep_stalls = o.lockstep_stalls();
    let (stalled_since_s, diagnosis) = run.stalled.clone().unzip();
    Summary {
        scenario: format!("{:?}", args.scenario).to_lowercase(),
        complete: run.finished,
        boats: scenario.start_poses().len(),
        reached: scenario.reached(o),
        collisions: o.collisions,
        touches: o.touches,
        collision_log: o.collision_log.clone(),
        min_separation_m: o.min_separation_m,
        max_tracking_error_m: o.max_tracking_error_m,
        localization_rmse_m: o.kalman.value(),
        lowpass_rmse_m: o.low_pass.value(),
        localization_samples: o.kalman.count(),
        sim_seconds: o.time_s,
        wall_seconds: run.wall_seconds,
        speed: args.speed,
        achieved_speed: o.time_s / run.wall_seconds.max(1e-9),
        restarts: run.restarts,
        restarts_by_actor: run.restarts_by_actor,
        seed: args.seed,
        calibration_error: args.calibration_error,
        truth_digest: o.truth_digest_hex(),
        completed_at_s: o.completed.map(|(t, _)| t),
        truth_frames: o.truth_frames,
        lockstep,
        lockstep_stalls,
        // A restarted actor or a stalled round changes the run without the digest saying why.
        repeatable: scenario.repeatable_in_lockstep()
            && lockstep
            && lockstep_stalls == 0
            && run.restarts == 0,
        occluded_detections: o.occluded_detections(),
        stalled: run.stalled.is_some(),
        stalled_since_s,
        diagnosis,
        pulled_out: run.pulled_out,
        network: args.network.name().to_owned(),
        link: run.link,
        faults: run.faults,
        link_stats: run.link_stats,
        pose_age_p50_s: run.pose_ages.quantile(0.5),
        pose_age_p99_s: run.pose_ages.quantile(0.99),
        pose_age_samples: run.pose_ages.count(),
        chaos_kills: run.chaos.map(|kills| kills.values().sum()),
        chaos_kills_by_kind: run.chaos.cloned(),
        scenario_fields: scenario.summary(o),
    }
}

/// The summary as `summary.json` holds it: pretty JSON, a newline at the end.
fn pretty(summary: &Summary) -> String {
    // A summary is plain data: encoding it cannot fail.
    serde_json::to_string_pretty(summary).unwrap_or_default() + "\n"
}

fn write_summary(
    w: &mut dyn Write,
    summary: &Summary,
    headline: &str,
    out: &Path,
) -> std::io::Result<()> {
    let f = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.3}"));
    writeln!(
        w,
        "{}: {headline}, {} collisions, min separation {} m, max tracking error {} m",
        if summary.complete {
            "complete"
        } else {
            "incomplete"
        },
        summary.collisions,
        f(summary.min_separation_m),
        f(Some(summary.max_tracking_error_m))
    )?;
    writeln!(
        w,
        "localization RMSE: Kalman {} m, low-pass {} m",
        f(summary.localization_rmse_m),
        f(summary.lowpass_rmse_m)
    )?;
    writeln!(
        w,
        "simulated {} s in {} s wall (x{}), {} restarts; results in {}",
        f(Some(summary.sim_seconds)),
        f(Some(summary.wall_seconds)),
        f(Some(summary.achieved_speed)),
        summary.restarts,
        out.display()
    )
}
