//! `cargo bench -p flotilla-physics --bench dense_pool`: the world's step cost per boat with up to
//! 200 boats packed into the paper's 12.8 m x 3.7 m pool, where every hull has neighbours within
//! reach (`flotilla bench pool` grows the pool with the fleet instead). Baseline measured in the
//! same run: integrating the same hulls alone (no contact, docking or disturbances).

use std::error::Error;
use std::hint::black_box;
use std::time::Instant;

use flotilla_physics::{
    BoatCommand, HullParams, HullState, Pose2, Vector2, World, WorldConfig, Wrench2,
};

const STEP_S: f64 = 0.01;
const STEPS: usize = 500;

/// Rows of boats spread over the pool, at least 0.55 m apart along a row.
fn packed(boats: usize) -> Vec<Pose2> {
    let columns = ((boats as f64 * 3.5).sqrt().ceil() as usize).clamp(1, 22);
    let rows = boats.div_ceil(columns);
    let (dx, dy) = (12.4 / columns as f64, 3.3 / rows as f64);
    (0..boats)
        .map(|i| {
            let (c, r) = ((i % columns) as f64, (i / columns) as f64);
            Pose2::new(
                (c - (columns as f64 - 1.0) / 2.0) * dx,
                (r - (rows as f64 - 1.0) / 2.0) * dy,
                0.05 * ((i * 7) % 5) as f64,
            )
        })
        .collect()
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

fn main() -> Result<(), Box<dyn Error>> {
    println!("dense pool step cost (12.8 m x 3.7 m, 10 ms steps, {STEPS} timed per fleet)");
    println!(
        "{:>6} {:>14} {:>14} {:>7}",
        "boats", "world ns/boat", "hulls ns/boat", "ratio"
    );
    for boats in [50, 100, 200] {
        let poses = packed(boats);
        let mut world = World::new(WorldConfig::default())?;
        for pose in &poses {
            world.add_boat(*pose)?;
        }
        let commands = commands(boats);
        for _ in 0..20 {
            world.step(STEP_S, &commands)?;
        }
        let started = Instant::now();
        for _ in 0..STEPS {
            black_box(world.step(STEP_S, &commands)?);
        }
        let world_ns = started.elapsed().as_nanos() as f64 / (STEPS * boats) as f64;

        let hull = HullParams::default();
        let layout = world.config().thrusters.clone();
        let mut hulls: Vec<HullState> = poses.iter().map(|p| HullState::at_rest(*p)).collect();
        let started = Instant::now();
        for _ in 0..STEPS {
            for (state, command) in hulls.iter_mut().zip(&commands) {
                let thrust = layout.wrench(&layout.saturate(&command.thrust_n));
                let force = state.pose.rotate(thrust.force());
                let wrench = Wrench2::new(force.x, force.y, thrust.yaw);
                state.step(&hull, STEP_S, wrench, Vector2::zeros());
            }
            black_box(&hulls);
        }
        let hulls_ns = started.elapsed().as_nanos() as f64 / (STEPS * boats) as f64;
        println!(
            "{boats:>6} {world_ns:>14.0} {hulls_ns:>14.0} {:>7.1}",
            world_ns / hulls_ns
        );
    }
    Ok(())
}
