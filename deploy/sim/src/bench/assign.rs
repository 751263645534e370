//! `flotilla bench assign [--json]`: the assignment solvers against scipy's
//! `linear_sum_assignment` on the same random Euclidean matrices, and a full trajectory plan
//! for 1,000 boats.
//!
//! The Python side is `shared/bench/assign_scipy.py` (beside the repository; `FLOTILLA_SHARED`
//! overrides where shared/ is). If numpy or scipy is missing, the bench installs them with pip
//! as its own setup.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::time::Instant;

use anyhow::{bail, Context};
use flotilla_planning::{
    distance, plan_trajectories, solve_bottleneck, solve_sum, ConvexPolygon, Costs, Point,
    TrajectoryParams,
};
use serde_json::json;

#[derive(clap::Args)]
pub struct Args {
    /// Print one JSON object as the last line.
    #[arg(long)]
    json: bool,
}

const SIZES: [usize; 4] = [100, 500, 1000, 2000];
/// Boats and goals are drawn in a square of this side, metres.
const FIELD: f64 = 100.0;
const REPEATS: usize = 3;
const TRAJECTORY_BOATS: usize = 1000;

pub fn run(args: Args, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<ExitCode> {
    let script = scipy_script()?;
    ensure_scipy(err)?;
    let mut cases = Vec::new();
    writeln!(
        out,
        "{:>5} {:>10} {:>10} {:>8} {:>15} {:>18} {:>18}",
        "n", "sum ms", "scipy ms", "ratio", "bottleneck ms", "total", "scipy total"
    )?;
    for n in SIZES {
        let mut random = SplitMix(0x5eed_0000 + n as u64);
        let boats: Vec<Point> = (0..n).map(|_| random.point(FIELD)).collect();
        let goals: Vec<Point> = (0..n).map(|_| random.point(FIELD)).collect();
        let values: Vec<f64> = boats
            .iter()
            .flat_map(|b| goals.iter().map(move |g| distance(*b, *g)))
            .collect();
        let costs = Costs {
            values: &values,
            rows: n,
            cols: n,
        };
        let (sum_ms, sum) = best_of(REPEATS, || solve_sum(costs))?;
        let (bottleneck_ms, _) = best_of(REPEATS, || solve_bottleneck(costs))?;
        let scipy = run_scipy(&script, &values, n)?;
        let scipy_ms = scipy["seconds_min"].as_f64().context("scipy seconds")? * 1e3;
        let scipy_total = scipy["total_cost"].as_f64().context("scipy total")?;
        if (scipy_total - sum.total_cost).abs() > 1e-9 * scipy_total.abs().max(1.0) {
            bail!(
                "n = {n}: our total {} differs from scipy's {scipy_total}",
                sum.total_cost
            );
        }
        let ratio = sum_ms / scipy_ms;
        writeln!(out,
            "{n:>5} {sum_ms:>10.2} {scipy_ms:>10.2} {ratio:>8.2} {bottleneck_ms:>15.2} {:>18.6} {scipy_total:>18.6}",
            sum.total_cost
        )?;
        cases.push(json!({
            "n": n, "sum_ms": sum_ms, "scipy_ms": scipy_ms, "ratio": ratio, "bottleneck_ms": bottleneck_ms,
            "total_cost": sum.total_cost, "scipy_total_cost": scipy_total,
        }));
    }
    writeln!(
        out,
        "ratio = our sum time / scipy's (below 1: faster); totals agree to 1e-9"
    )?;
    let trajectory_ms = trajectory_plan_ms(out)?;
    writeln!(out, "trajectory plan for {TRAJECTORY_BOATS} boats (visibility graph, bottleneck assignment, schedule): {trajectory_ms:.1} ms")?;
    if args.json {
        writeln!(
            out,
            "{}",
            json!({"cases": cases, "trajectory_plan_1000_ms": trajectory_ms})
        )?;
    }
    Ok(ExitCode::SUCCESS)
}

fn best_of<T, E: std::error::Error + Send + Sync + 'static>(
    repeats: usize,
    mut solve: impl FnMut() -> Result<T, E>,
) -> anyhow::Result<(f64, T)> {
    let mut best = f64::INFINITY;
    let mut result = None;
    for _ in 0..repeats {
        let started = Instant::now();
        let value = solve()?;
        best = best.min(started.elapsed().as_secs_f64() * 1e3);
        result = Some(value);
    }
    Ok((best, result.context("no run")?))
}

/// 1,000 boats in the west of a 120 m x 60 m pool, 1,000 goals in the east, pillars between,
/// pool walls around.
fn trajectory_plan_ms(out: &mut dyn Write) -> anyhow::Result<f64> {
    let params = TrajectoryParams::default();
    let mut random = SplitMix(0x7a11);
    let mut obstacles = vec![
        ConvexPolygon::spanning(Point::new(-1.0, -1.0), Point::new(121.0, 0.0))?,
        ConvexPolygon::spanning(Point::new(-1.0, 60.0), Point::new(121.0, 61.0))?,
        ConvexPolygon::spanning(Point::new(-1.0, 0.0), Point::new(0.0, 60.0))?,
        ConvexPolygon::spanning(Point::new(120.0, 0.0), Point::new(121.0, 60.0))?,
    ];
    // Pillars between the boats and the goals, so many paths bend around them.
    for k in 0..4 {
        let y = 5.0 + 15.0 * k as f64;
        obstacles.push(ConvexPolygon::spanning(
            Point::new(60.0, y),
            Point::new(62.0, y + 7.0),
        )?);
    }
    // Boats and goals on jittered grids, so no two start or end closer than the safety distance.
    let jittered = |random: &mut SplitMix,
                    x0: f64,
                    y0: f64,
                    columns: usize,
                    spacing: f64,
                    count: usize|
     -> Vec<Point> {
        (0..count)
            .map(|k| {
                let (col, row) = ((k % columns) as f64, (k / columns) as f64);
                let jitter = random.point(spacing * 0.3);
                Point::new(x0 + col * spacing + jitter.x, y0 + row * spacing + jitter.y)
            })
            .collect()
    };
    let boats = jittered(&mut random, 2.0, 2.0, 40, 1.4, TRAJECTORY_BOATS);
    let goals = jittered(&mut random, 66.0, 4.0, 40, 1.3, TRAJECTORY_BOATS);
    let started = Instant::now();
    let plan = plan_trajectories(&boats, &goals, &obstacles, params).context("trajectory plan")?;
    let ms = started.elapsed().as_secs_f64() * 1e3;
    writeln!(
        out,
        "  longest path {:.1} m, makespan {:.0} s at {} m/s",
        plan.max_length, plan.makespan, params.speed
    )?;
    Ok(ms)
}

/// Where `assign_scipy.py` is: `$FLOTILLA_SHARED/bench/`, else `shared/bench/` beside the
/// repository (found from the build's manifest directory, then from the current directory).
fn scipy_script() -> anyhow::Result<PathBuf> {
    let relative = Path::new("bench").join("assign_scipy.py");
    if let Some(shared) = std::env::var_os("FLOTILLA_SHARED") {
        let path = PathBuf::from(shared).join(&relative);
        return if path.is_file() {
            Ok(path)
        } else {
            bail!(
                "FLOTILLA_SHARED is set but {} does not exist",
                path.display()
            )
        };
    }
    // deploy/sim: the checkout is two folders up.
    let manifest_root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .and_then(Path::parent)
        .map(Path::to_path_buf);
    let current = std::env::current_dir().ok();
    for root in [manifest_root, current].into_iter().flatten() {
        let path = root.join("..").join("shared").join(&relative);
        if path.is_file() {
            return Ok(path);
        }
    }
    bail!("cannot find ../shared/bench/assign_scipy.py beside the repository; set FLOTILLA_SHARED to the shared folder")
}

fn ensure_scipy(err: &mut dyn Write) -> anyhow::Result<()> {
    let present = Command::new("python3")
        .args(["-c", "import numpy, scipy"])
        .output()
        .context("python3 is needed")?;
    if present.status.success() {
        return Ok(());
    }
    let _ =
        writeln!(err,
        "bench setup: installing numpy and scipy with `python3 -m pip install --quiet numpy scipy`"
    );
    let status = Command::new("python3")
        .args(["-m", "pip", "install", "--quiet", "numpy", "scipy"])
        .status()?;
    if !status.success() {
        bail!("pip could not install numpy and scipy");
    }
    Ok(())
}

fn run_scipy(script: &Path, values: &[f64], n: usize) -> anyhow::Result<serde_json::Value> {
    let path = std::env::temp_dir().join(format!("flotilla-assign-{}-{n}.f64", std::process::id()));
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(&path, bytes).with_context(|| format!("cannot write {}", path.display()))?;
    let output = Command::new("python3")
        .arg(script)
        .arg(&path)
        .arg(n.to_string())
        .args(["--repeat", &REPEATS.to_string()])
        .output();
    let _ = std::fs::remove_file(&path);
    let output = output.context("cannot run python3")?;
    if !output.status.success() {
        bail!(
            "{} failed: {}",
            script.display(),
            String::from_utf8_lossy(&output.stderr)
        );
    }
    let text = String::from_utf8_lossy(&output.stdout);
    serde_json::from_str(text.trim())
        .with_context(|| format!("unexpected output from {}: {text}", script.display()))
}

/// A small deterministic generator (splitmix64), so every run uses the same instances.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn point(&mut self, side: f64) -> Point {
        Point::new(self.unit() * side, self.unit() * side)
    }
}
