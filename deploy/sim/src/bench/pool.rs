//! `flotilla bench pool`: the pool world's step cost per boat, on a grid in a pool that grows with
//! the fleet and packed into the paper's 12.8 m x 3.7 m pool (every hull with neighbours in
//! reach), and localization RMSE of the Kalman filter against the paper's low-pass filter on the
//! same noisy detections.
//!
//! Baselines measured in the same run: the world step against integrating the same hulls alone
//! (no contact, docking or disturbances), and the Kalman filter against the low-pass filter.

use std::hint::black_box;
use std::io::Write;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use flotilla_estimation::{Calibration, Localizer, LocalizerConfig};
use flotilla_model::paper_rig;
use flotilla_model::{BoatCommand, HullParams, HullState, Pose2, Rect, Twist2, Vector2, Wrench2};
use flotilla_physics::{camera::Camera, camera::CameraNoise, camera::Occlusion};
use flotilla_physics::{GroundTruth, World, WorldConfig};
use serde_json::json;

#[derive(clap::Args)]
pub struct Args {
    /// Print one JSON object as the last line.
    #[arg(long)]
    json: bool,
    /// World steps (10 ms each) timed per fleet size.
    #[arg(long, default_value_t = 300)]
    steps: usize,
    /// Seconds of simulated camera data for the localization comparison.
    #[arg(long, default_value_t = 120.0, value_parser = crate::numbers::sim_seconds)]
    track_seconds: f64,
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

const FLEETS: [usize; 3] = [10, 100, 1000];
const DENSE_FLEETS: [usize; 3] = [50, 100, 200];
const STEP_S: f64 = 0.01;

struct StepCost {
    boats: usize,
    world_ns: f64,
    hulls_only_ns: f64,
}

impl StepCost {
    /// Simulated seconds per wall second the world alone could run at.
    fn realtime(&self) -> f64 {
        STEP_S * 1e9 / (self.world_ns * self.boats as f64)
    }
}

/// Boats on a grid 0.7 m x 0.45 m apart (hulls 0.48 m x 0.17 m), in a pool just big enough.
fn grid(boats: usize) -> (Rect, Vec<Pose2>) {
    let columns = ((boats as f64) * 2.0).sqrt().ceil() as usize;
    let rows = boats.div_ceil(columns);
    let (dx, dy) = (0.7, 0.45);
    let pool = Rect::centred(0.0, 0.0, columns as f64 * dx + 2.0, rows as f64 * dy + 2.0);
    let poses = (0..boats)
        .map(|i| {
            let (c, r) = ((i % columns) as f64, (i / columns) as f64);
            Pose2::new(
                (c - (columns as f64 - 1.0) / 2.0) * dx,
                (r - (rows as f64 - 1.0) / 2.0) * dy,
                0.1 * ((i * 7) % 5) as f64,
            )
        })
        .collect();
    (pool, poses)
}

/// Rows of boats spread over the paper's pool, at least 0.55 m apart along a row.
fn packed(boats: usize) -> (Rect, Vec<Pose2>) {
    let columns = ((boats as f64 * 3.5).sqrt().ceil() as usize).clamp(1, 22);
    let rows = boats.div_ceil(columns);
    let (dx, dy) = (12.4 / columns as f64, 3.3 / rows as f64);
    let poses = (0..boats)
        .map(|i| {
            let (c, r) = ((i % columns) as f64, (i / columns) as f64);
            Pose2::new(
                (c - (columns as f64 - 1.0) / 2.0) * dx,
                (r - (rows as f64 - 1.0) / 2.0) * dy,
                0.05 * ((i * 7) % 5) as f64,
            )
        })
        .collect();
    (WorldConfig::default().pool, poses)
}

/// A fixed thrust pattern per boat, so the fleet drifts, turns and now and then touches.
fn commands(boats: usize) -> Vec<BoatCommand> {
    (0..boats)
        .map(|i| {
            let phase = i as f64 * 0.618;
            BoatCommand {
                thrust_n: [0, 1, 2, 3].map(|j: i32| 0.15 * (phase + f64::from(j) * 1.3).sin()),
                ..BoatCommand::default()
            }
        })
        .collect()
}

fn step_cost(
    (pool, poses): (Rect, Vec<Pose2>),
    steps: usize,
    seed: u64,
) -> anyhow::Result<StepCost> {
    let boats = poses.len();
    let mut world = World::new(WorldConfig {
        pool,
        seed,
        ..WorldConfig::default()
    })?;
    for pose in &poses {
        world.add_boat(*pose)?;
    }
    let commands = commands(boats);
    for _ in 0..20 {
        world.step(STEP_S, &commands)?;
    }
    let started = Instant::now();
    for _ in 0..steps {
        black_box(world.step(STEP_S, &commands)?);
    }
    let world_ns = started.elapsed().as_nanos() as f64 / (steps * boats) as f64;

    let hull = HullParams::default();
    let layout = world.config().thrusters.clone();
    let mut hulls: Vec<HullState> = poses.iter().map(|p| HullState::at_rest(*p)).collect();
    let started = Instant::now();
    for _ in 0..steps {
        for (state, command) in hulls.iter_mut().zip(&commands) {
            let thrust = layout.wrench(&layout.saturate(&command.thrust_n));
            let force = state.pose.rotate(thrust.force());
            state.step(
                &hull,
                STEP_S,
                Wrench2::new(force.x, force.y, thrust.yaw),
                Vector2::zeros(),
            );
        }
        black_box(&hulls);
    }
    let hulls_only_ns = started.elapsed().as_nanos() as f64 / (steps * boats) as f64;
    Ok(StepCost {
        boats,
        world_ns,
        hulls_only_ns,
    })
}

/// Ten boats weaving along the pool across all four cameras, one shadowed for 2 s.
fn truth(boat: u32, t: f64) -> GroundTruth {
    let lane = -1.35 + 0.3 * f64::from(boat);
    let speed = 0.08 + 0.005 * f64::from(boat);
    let w = 0.15 + 0.01 * f64::from(boat);
    let (x, y) = (-6.0 + speed * t, lane + 0.12 * (w * t).sin());
    let (vx, vy) = (speed, 0.12 * w * (w * t).cos());
    GroundTruth {
        boat,
        time_s: t,
        pose: Pose2::new(x, y, vy.atan2(vx)),
        velocity: Twist2::new(vx, vy, 0.0),
    }
}

struct Rmse {
    kalman_m: f64,
    lowpass_m: f64,
    samples: usize,
}

fn localization(seconds: f64, seed: u64) -> anyhow::Result<Rmse> {
    let rig = paper_rig(false);
    let calibration = Calibration::new(rig.iter().map(|c| (c.id, c.calibration)))?;
    let shadow = Occlusion {
        region: Rect::centred(-1.0, 0.0, 1.5, 3.7),
        start_s: seconds / 2.0,
        end_s: seconds / 2.0 + 2.0,
    };
    let mut cameras = rig
        .iter()
        .map(|&c| Camera::new(c, CameraNoise::default(), vec![shadow], seed))
        .collect::<Result<Vec<_>, _>>()?;
    let mut kalman = Localizer::new(calibration.clone(), LocalizerConfig::default())?;
    let mut lowpass = Localizer::new(calibration, LocalizerConfig::low_pass())?;
    let (mut k_sq, mut l_sq, mut samples) = (0.0, 0.0, 0usize);
    for step in 0..(seconds / STEP_S) as usize {
        let t = step as f64 * STEP_S;
        let now: Vec<GroundTruth> = (0..10).map(|b| truth(b, t)).collect();
        for camera in &mut cameras {
            if let Some(frame) = camera.observe(t, &now) {
                for d in &frame.detections {
                    kalman.ingest(d).context("Kalman localizer")?;
                    lowpass.ingest(d).context("low-pass localizer")?;
                }
            }
        }
        if step % 4 != 0 {
            continue;
        }
        for g in &now {
            if let (Some(k), Some(l)) = (kalman.pose_at(g.boat, t), lowpass.pose_at(g.boat, t)) {
                let err = |p: &Pose2| (p.x - g.pose.x).powi(2) + (p.y - g.pose.y).powi(2);
                k_sq += err(&k.estimate.pose);
                l_sq += err(&l.estimate.pose);
                samples += 1;
            }
        }
    }
    anyhow::ensure!(samples > 0, "no boat was ever localized");
    Ok(Rmse {
        kalman_m: (k_sq / samples as f64).sqrt(),
        lowpass_m: (l_sq / samples as f64).sqrt(),
        samples,
    })
}

/// Times each layout and prints a table of their costs under `title`.
fn print_costs(
    out: &mut dyn Write,
    title: &str,
    layouts: [(Rect, Vec<Pose2>); 3],
    args: &Args,
) -> anyhow::Result<Vec<StepCost>> {
    writeln!(
        out,
        "pool world step cost, {title} (10 ms steps, {} timed per fleet)",
        args.steps
    )?;
    writeln!(
        out,
        "{:>6} {:>14} {:>14} {:>7} {:>12}",
        "boats", "world ns/boat", "hulls ns/boat", "ratio", "x real time"
    )?;
    let mut costs = Vec::new();
    for layout in layouts {
        let cost = step_cost(layout, args.steps, args.seed)?;
        writeln!(
            out,
            "{:>6} {:>14.0} {:>14.0} {:>7.1} {:>12.1}",
            cost.boats,
            cost.world_ns,
            cost.hulls_only_ns,
            cost.world_ns / cost.hulls_only_ns,
            cost.realtime()
        )?;
        costs.push(cost);
    }
    Ok(costs)
}

fn costs_json(costs: &[StepCost]) -> Vec<serde_json::Value> {
    costs
        .iter()
        .map(|c| {
            json!({
                "boats": c.boats,
                "world_ns_per_boat_step": c.world_ns,
                "hulls_only_ns_per_boat_step": c.hulls_only_ns,
                "ratio": c.world_ns / c.hulls_only_ns,
                "realtime_factor": c.realtime(),
            })
        })
        .collect()
}

pub fn run(args: Args, out: &mut dyn Write) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(args.steps > 0, "--steps must be at least 1");
    anyhow::ensure!(
        args.track_seconds.is_finite() && args.track_seconds >= 10.0,
        "--track-seconds must be at least 10"
    );
    let costs = print_costs(
        out,
        "grid, pool grown with the fleet",
        FLEETS.map(grid),
        &args,
    )?;
    let dense = print_costs(
        out,
        "packed into 12.8 m x 3.7 m",
        DENSE_FLEETS.map(packed),
        &args,
    )?;
    let rmse = localization(args.track_seconds, args.seed)?;
    let ratio = rmse.lowpass_m / rmse.kalman_m;
    writeln!(out,
        "localization RMSE over {} samples (10 boats, {} s, outliers, 2 s shadow): Kalman {:.4} m, low-pass {:.4} m, low-pass / Kalman {:.2}",
        rmse.samples, args.track_seconds, rmse.kalman_m, rmse.lowpass_m, ratio
    )?;
    if args.json {
        let summary = json!({
            "step_s": STEP_S,
            "steps": args.steps,
            "fleets": costs_json(&costs),
            "dense_fleets": costs_json(&dense),
            "kalman_rmse_m": rmse.kalman_m,
            "lowpass_rmse_m": rmse.lowpass_m,
            "rmse_ratio_lowpass_over_kalman": ratio,
        });
        writeln!(out, "{summary}")?;
    }
    Ok(ExitCode::SUCCESS)
}
