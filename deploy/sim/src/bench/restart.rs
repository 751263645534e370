//! `flotilla bench restart`: SIGKILL of an actor to its replacement publishing again.
//!
//! A real supervision tree of one ticker process (1 ms period, heartbeat on). Each round waits
//! until the ticker has run healthy past its backoff reset, so every kill is a first failure and
//! restarts at once as in OTP; the clock runs from the kill to the first tick carrying the new
//! process's pid, as seen by a subscriber in this process.

use std::io::Write;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use flotilla_messages::demo::tick_topic;
use flotilla_runtime::environment::vars;
use flotilla_runtime::launch::DeadNodeCleanup;
use flotilla_supervisor::{
    Backoff, RestartType, Strategy, Supervisor, SupervisorOptions, SupervisorSpec, WorkerSpec,
};
use flotilla_transports::{Deployment, Subscriber};

use super::latency::Percentiles;

#[derive(clap::Args)]
pub struct Args {
    #[arg(long, default_value_t = 60)]
    pub kills: usize,
    #[arg(long)]
    pub json: bool,
}

/// Healthy run after which a failure counts as a first failure again.
const RESET_AFTER: Duration = Duration::from_millis(150);

pub fn run(args: Args, out: &mut dyn Write) -> anyhow::Result<ExitCode> {
    let prefix = format!("benchrestart{}", std::process::id());
    let deployment = Deployment::new(&prefix)?;
    let program = std::env::current_exe()?;
    let log_dir = std::env::temp_dir().join(&prefix);
    let worker = WorkerSpec::new("ticker", &program)
        .args(["actor", "ticker", "--period-ms", "1"])
        .env(vars::ACTOR_NAME, "ticker")
        .env(vars::PREFIX, &prefix)
        .env(vars::HEARTBEAT_INTERVAL_MS, "250")
        .restart(RestartType::Permanent)
        .heartbeat(Duration::from_secs(2))
        .backoff(Backoff {
            initial: Duration::from_millis(100),
            max: Duration::from_secs(1),
            reset_after: RESET_AFTER,
        });
    let spec = SupervisorSpec::new("root", Strategy::OneForOne)
        .intensity(u32::MAX, Duration::from_secs(1))
        .child(worker);
    let options =
        SupervisorOptions::new(&log_dir).hooks(Arc::new(DeadNodeCleanup::new(deployment.clone())));
    let tree = Supervisor::start(spec, options)?;

    let measured = measure(&tree, &deployment, args.kills.max(1));
    tree.shutdown();
    let _ = deployment.remove_files();
    let _ = std::fs::remove_dir_all(&log_dir);
    let samples = measured?;
    let ms: Vec<u64> = samples.iter().map(|d| d.as_micros() as u64).collect();
    let p = Percentiles::of(ms).context("no restarts measured")?;
    let (p50_ms, p99_ms) = (p.p50_ns as f64 / 1e3, p.p99_ns as f64 / 1e3);
    writeln!(
        out,
        "restart: SIGKILL to the replacement's first message, {} kills",
        samples.len()
    )?;
    writeln!(
        out,
        "p50 {p50_ms:.2} ms, p99 {p99_ms:.2} ms (target p99 < 20 ms)"
    )?;
    if args.json {
        writeln!(
            out,
            "{}",
            serde_json::json!({ "kills": samples.len(), "p50_ms": p50_ms, "p99_ms": p99_ms })
        )?;
    }
    Ok(ExitCode::SUCCESS)
}

fn measure(
    tree: &flotilla_supervisor::SupervisorHandle,
    deployment: &Deployment,
    kills: usize,
) -> anyhow::Result<Vec<Duration>> {
    let node = deployment.node("bench-restart")?;
    let ticks = Subscriber::open(&node, &tick_topic())?;
    let mut samples = Vec::with_capacity(kills);
    let mut current = wait_for_publisher(&ticks, |_| true, Duration::from_secs(20))?;
    for _ in 0..kills {
        std::thread::sleep(RESET_AFTER * 2);
        while ticks.try_recv()?.is_some() {}
        let killed_at = Instant::now();
        tree.kill("ticker")?;
        let old = current;
        current = wait_for_publisher(&ticks, |pid| pid != old, Duration::from_secs(10))?;
        samples.push(killed_at.elapsed());
    }
    Ok(samples)
}

/// Blocks until a tick from a publisher that `accept`s arrives; returns that pid.
fn wait_for_publisher(
    ticks: &Subscriber<flotilla_messages::demo::Tick>,
    accept: impl Fn(u32) -> bool,
    timeout: Duration,
) -> anyhow::Result<u32> {
    let start = Instant::now();
    while start.elapsed() < timeout {
        ticks
            .wakeup()
            .timed_wait(|_| {}, Duration::from_millis(50))
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        while let Some(tick) = ticks.try_recv()? {
            if accept(tick.publisher_pid) {
                return Ok(tick.publisher_pid);
            }
        }
    }
    anyhow::bail!("no tick from a new ticker within {timeout:?}")
}
