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
    Backoff, RestartType, Strategy, Supervisor, SupervisorEvent, SupervisorOptions, SupervisorSpec,
    WorkerSpec,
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
    let rounds = measured?;
    let percentiles = |part: fn(&Round) -> Duration| -> anyhow::Result<(f64, f64)> {
        let us: Vec<u64> = rounds.iter().map(|r| part(r).as_micros() as u64).collect();
        let p = Percentiles::of(us).context("no restarts measured")?;
        Ok((p.p50_ns as f64 / 1e3, p.p99_ns as f64 / 1e3))
    };
    let total = percentiles(|r| r.total)?;
    let reaped = percentiles(|r| r.reaped)?;
    let spawned = percentiles(|r| r.spawned)?;
    let first = percentiles(|r| r.first_message)?;
    writeln!(
        out,
        "restart: SIGKILL to the replacement's first message, {} kills",
        rounds.len()
    )?;
    writeln!(
        out,
        "p50 {:.2} ms, p99 {:.2} ms (target p99 < 10 ms)",
        total.0, total.1
    )?;
    writeln!(out, "parts (p50 / p99 ms):")?;
    for (part, (p50, p99)) in [
        ("SIGKILL to the exit reaped", reaped),
        (
            "reaped to the replacement spawned (dead-node cleanup, fork, exec)",
            spawned,
        ),
        (
            "spawned to its first message (the actor's start path)",
            first,
        ),
    ] {
        writeln!(out, "  {part:<68} {p50:>7.2} / {p99:>7.2}")?;
    }
    if args.json {
        let part = |(p50, p99): (f64, f64)| serde_json::json!({ "p50_ms": p50, "p99_ms": p99 });
        writeln!(
            out,
            "{}",
            serde_json::json!({
                "kills": rounds.len(), "p50_ms": total.0, "p99_ms": total.1,
                "reaped": part(reaped), "spawned": part(spawned), "first_message": part(first),
            })
        )?;
    }
    Ok(ExitCode::SUCCESS)
}

/// One kill, timed from the SIGKILL, and its parts as the supervisor's events show them.
struct Round {
    total: Duration,
    reaped: Duration,
    spawned: Duration,
    first_message: Duration,
}

fn measure(
    tree: &flotilla_supervisor::SupervisorHandle,
    deployment: &Deployment,
    kills: usize,
) -> anyhow::Result<Vec<Round>> {
    let node = deployment.node("bench-restart")?;
    let ticks = Subscriber::open(&node, &tick_topic())?;
    // The supervisor's events, stamped as they arrive on a thread of their own.
    let events = tree.events();
    let (stamped_tx, stamped) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for event in events {
            if stamped_tx.send((Instant::now(), event)).is_err() {
                return;
            }
        }
    });
    let mut rounds = Vec::with_capacity(kills);
    let mut current = wait_for_publisher(&ticks, |_| true, Duration::from_secs(20))?;
    for _ in 0..kills {
        std::thread::sleep(RESET_AFTER * 2);
        while ticks.try_recv()?.is_some() {}
        while stamped.try_recv().is_ok() {}
        let killed_at = Instant::now();
        tree.kill("ticker")?;
        let old = current;
        current = wait_for_publisher(&ticks, |pid| pid != old, Duration::from_secs(10))?;
        let published = Instant::now();
        let (mut reaped, mut spawned) = (None, None);
        while let Ok((at, event)) = stamped.try_recv() {
            match event {
                SupervisorEvent::Exited { pid: Some(pid), .. } if pid == old => reaped = Some(at),
                SupervisorEvent::Restarted { pid, .. } if pid == current => spawned = Some(at),
                _ => {}
            }
        }
        let (Some(reaped), Some(spawned)) = (reaped, spawned) else {
            anyhow::bail!("the supervisor did not report the exit and the restart of a kill");
        };
        rounds.push(Round {
            total: published - killed_at,
            reaped: reaped.saturating_duration_since(killed_at),
            spawned: spawned.saturating_duration_since(reaped),
            first_message: published.saturating_duration_since(spawned),
        });
    }
    Ok(rounds)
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
