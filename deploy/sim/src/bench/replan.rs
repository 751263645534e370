//! `flotilla bench replan`: one REPLAN's trajectory question answered by the trajectory planner
//! actor (a supervised process, over iceoryx2) beside the same question answered in process, as
//! `--trajectory-planner in-process` does: what making the planner an actor costs a REPLAN.
//!
//! The question is the bridge's: free boats on a row west of a structure of `--modules` modules
//! (a block of rows of five), each to a target on its open east side.

use std::io::Write;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use flotilla_messages::planner::{
    trajectory_answers_topic, trajectory_requests_topic, PlanePoint, TrajectoryRequest,
};
use flotilla_planning::{ConvexPolygon, Point, TrajectoryParams};
use flotilla_runtime::environment::vars;
use flotilla_runtime::launch::DeadNodeCleanup;
use flotilla_supervisor::{
    RestartType, Strategy, Supervisor, SupervisorOptions, SupervisorSpec, WorkerSpec,
};
use flotilla_trajectory_planner::answer::{answer, limits, wire_obstacle};
use flotilla_transports::{Deployment, EncodedPublisher, EncodedSubscriber};

use super::latency::Percentiles;

#[derive(clap::Args)]
pub struct Args {
    /// Questions asked of each.
    #[arg(long, default_value_t = 200)]
    pub rounds: usize,
    /// Free boats in the question.
    #[arg(long, default_value_t = 6)]
    pub boats: usize,
    /// Modules in the structure (obstacles).
    #[arg(long, default_value_t = 30)]
    pub modules: usize,
    #[arg(long)]
    pub json: bool,
}

/// A module's footprint in the pool (m).
const MODULE: (f64, f64) = (0.5, 0.3);

fn question(boats: usize, modules: usize) -> anyhow::Result<TrajectoryRequest> {
    let columns = 5;
    let mut obstacles = Vec::with_capacity(modules);
    for k in 0..modules {
        let (col, row) = ((k % columns) as f64, (k / columns) as f64);
        let min = Point::new(col * MODULE.0, row * MODULE.1 - 1.5);
        let max = Point::new(min.x + MODULE.0, min.y + MODULE.1);
        obstacles.push(wire_obstacle(&ConvexPolygon::spanning(min, max)?));
    }
    let east = columns as f64 * MODULE.0 + 0.8;
    Ok(TrajectoryRequest {
        id: 0,
        starts: (0..boats)
            .map(|k| PlanePoint {
                x: -4.0,
                y: -1.5 + 0.9 * k as f64,
            })
            .collect(),
        goals: (0..boats)
            .map(|k| PlanePoint {
                x: east + 0.9 * (k / 4) as f64,
                y: -1.5 + 0.9 * (k % 4) as f64,
            })
            .collect(),
        obstacles,
        limits: limits(TrajectoryParams::default()),
    })
}

pub fn run(args: Args, out: &mut dyn Write) -> anyhow::Result<ExitCode> {
    let rounds = args.rounds.max(1);
    let request = question(args.boats.max(1), args.modules)?;
    let used = answer(&request).goals_used;
    let local: Vec<u64> = (0..rounds)
        .map(|_| {
            let started = Instant::now();
            std::hint::black_box(answer(std::hint::black_box(&request)));
            started.elapsed().as_nanos() as u64
        })
        .collect();
    let remote = through_the_actor(&request, rounds)?;
    let local = Percentiles::of(local).context("no in-process samples")?;
    let remote = Percentiles::of(remote).context("no actor samples")?;
    let ms = |ns: u64| ns as f64 / 1e6;
    writeln!(
        out,
        "replan: {} boats, {} obstacles, {used} goals planned, {rounds} questions each",
        request.starts.len(),
        request.obstacles.len()
    )?;
    writeln!(
        out,
        "in process      p50 {:8.3} ms  p99 {:8.3} ms",
        ms(local.p50_ns),
        ms(local.p99_ns)
    )?;
    writeln!(
        out,
        "planner actor   p50 {:8.3} ms  p99 {:8.3} ms  (x{:.2} the in-process p50, +{:.3} ms)",
        ms(remote.p50_ns),
        ms(remote.p99_ns),
        remote.p50_ns as f64 / local.p50_ns.max(1) as f64,
        ms(remote.p50_ns.saturating_sub(local.p50_ns))
    )?;
    if args.json {
        writeln!(
            out,
            "{}",
            serde_json::json!({ "in_process": local, "actor": remote, "goals_planned": used })
        )?;
    }
    Ok(ExitCode::SUCCESS)
}

/// Round trips of `request` through a supervised `flotilla actor trajectory-planner`: sent, and
/// timed until its answer arrives.
fn through_the_actor(request: &TrajectoryRequest, rounds: usize) -> anyhow::Result<Vec<u64>> {
    let prefix = format!("benchreplan{}", std::process::id());
    let deployment = Deployment::new(&prefix)?;
    let program = std::env::current_exe()?;
    let log_dir = std::env::temp_dir().join(&prefix);
    let worker = WorkerSpec::new("trajectory-planner", &program)
        .args(["actor", "trajectory-planner"])
        .env(vars::ACTOR_NAME, "trajectory-planner")
        .env(vars::PREFIX, &prefix)
        .restart(RestartType::Permanent);
    let spec = SupervisorSpec::new("root", Strategy::OneForOne).child(worker);
    let options =
        SupervisorOptions::new(&log_dir).hooks(Arc::new(DeadNodeCleanup::new(deployment.clone())));
    let tree = Supervisor::start(spec, options)?;
    let measured = round_trips(&deployment, request, rounds);
    tree.shutdown();
    let _ = deployment.remove_files();
    let _ = std::fs::remove_dir_all(&log_dir);
    measured
}

fn round_trips(
    deployment: &Deployment,
    request: &TrajectoryRequest,
    rounds: usize,
) -> anyhow::Result<Vec<u64>> {
    let node = deployment.node("bench-replan")?;
    let mut requests = EncodedPublisher::open(&node, &trajectory_requests_topic())?;
    let answers = EncodedSubscriber::open(&node, &trajectory_answers_topic())?;
    let mut ask = |id: u64, timeout: Duration| -> anyhow::Result<Option<u64>> {
        let started = Instant::now();
        requests.send(&TrajectoryRequest {
            id,
            ..request.clone()
        })?;
        while started.elapsed() < timeout {
            answers
                .wakeup()
                .timed_wait(|_| {}, Duration::from_millis(50))
                .map_err(|e| anyhow::anyhow!("{e:?}"))?;
            while let Some(answer) = answers.next()? {
                if answer.id == id {
                    return Ok(Some(started.elapsed().as_nanos() as u64));
                }
            }
        }
        Ok(None)
    };
    // The planner is up once it answers (its subscriber may not exist at the first requests).
    let mut id = 1;
    let ready = Instant::now();
    while ask(id, Duration::from_millis(200))?.is_none() {
        anyhow::ensure!(
            ready.elapsed() < Duration::from_secs(20),
            "the trajectory planner actor never answered"
        );
        id += 1;
    }
    let mut samples = Vec::with_capacity(rounds);
    for _ in 0..rounds {
        id += 1;
        let sample = ask(id, Duration::from_secs(10))?
            .with_context(|| format!("no answer to question {id} within 10 s"))?;
        samples.push(sample);
    }
    Ok(samples)
}
