//! Restart latency: SIGKILL of a worker to its replacement's spawn, beside the bare cost of
//! spawning the same program with `std::process::Command` in the same run, both by
//! `posix_spawn` (std's fast path) and by `fork` (the path a `pre_exec` hook forces, as the
//! supervisor's parent-death signal does).
//!
//! `cargo bench -p flotilla-supervisor --bench restart [-- KILLS]`

use std::os::unix::process::CommandExt;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use flotilla_supervisor::{
    Backoff, Strategy, Supervisor, SupervisorEvent, SupervisorOptions, SupervisorSpec, WorkerSpec,
};

const PROGRAM: &str = "/bin/sleep";
/// Kills are spaced beyond `reset_after`, so each is a first failure: restarted at once.
const HEALTHY_AFTER: Duration = Duration::from_millis(20);

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let kills: usize = std::env::args()
        .nth(1)
        .and_then(|arg| arg.parse().ok())
        .unwrap_or(200);
    let log_dir =
        std::env::temp_dir().join(format!("flotilla-supervisor-bench-{}", std::process::id()));

    let worker = WorkerSpec::new("actor", PROGRAM)
        .args(["30"])
        .backoff(Backoff {
            initial: Duration::from_secs(1),
            max: Duration::from_secs(1),
            reset_after: HEALTHY_AFTER,
        });
    let tree = SupervisorSpec::new("bench", Strategy::OneForOne)
        .intensity(u32::MAX, Duration::from_secs(1))
        .child(worker);
    let handle = Supervisor::start(tree, SupervisorOptions::new(&log_dir))?;
    let events = handle.events();
    let mut restarts = Vec::with_capacity(kills);
    let mut posix_spawn = Vec::with_capacity(kills);
    let mut fork = Vec::with_capacity(kills);
    // Interleaved, so all see the same load on a shared machine.
    for _ in 0..kills {
        posix_spawn.push(spawn_latency(false)?);
        fork.push(spawn_latency(true)?);
        std::thread::sleep(HEALTHY_AFTER + Duration::from_millis(5));
        let killed = Instant::now();
        handle.kill("actor")?;
        loop {
            if let SupervisorEvent::Restarted { .. } =
                events.recv_timeout(Duration::from_secs(5))?
            {
                break;
            }
        }
        restarts.push(killed.elapsed());
    }
    handle.shutdown();
    let _ = std::fs::remove_dir_all(&log_dir);

    let (restart_p50, restart_p99) = percentiles(&mut restarts);
    println!("restart of `{PROGRAM} 30` over {kills} kills, each a first failure");
    println!("  supervisor, SIGKILL -> replacement spawned: p50 {restart_p50:>9.1?}  p99 {restart_p99:>9.1?}");
    for (baseline, samples) in [
        ("Command::spawn, posix_spawn", &mut posix_spawn),
        ("Command::spawn, fork", &mut fork),
    ] {
        let (p50, p99) = percentiles(samples);
        println!(
            "  baseline {baseline:<27} p50 {p50:>9.1?}  p99 {p99:>9.1?}  (supervisor: {:.2}x, {:.2}x)",
            restart_p50.as_secs_f64() / p50.as_secs_f64(),
            restart_p99.as_secs_f64() / p99.as_secs_f64()
        );
    }
    Ok(())
}

fn spawn_latency(force_fork: bool) -> std::io::Result<Duration> {
    let mut command = Command::new(PROGRAM);
    command
        .arg("30")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    if force_fork {
        // SAFETY: the hook does nothing at all.
        unsafe { command.pre_exec(|| Ok(())) };
    }
    let started = Instant::now();
    let mut child = command.spawn()?;
    let took = started.elapsed();
    child.kill()?;
    child.wait()?;
    Ok(took)
}

fn percentiles(samples: &mut [Duration]) -> (Duration, Duration) {
    samples.sort();
    let at = |fraction: f64| samples[((samples.len() - 1) as f64 * fraction).round() as usize];
    (at(0.5), at(0.99))
}
