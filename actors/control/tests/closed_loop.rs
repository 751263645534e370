//! Closed loop: one simulated hull, the four overhead cameras, the Kalman localizer and the boat's
//! pilot, all as the actors will wire them, minus the processes.

use flotilla_control::{Mode, Pilot, Staleness, StalenessPolicy, Tracker, Trajectory};
use flotilla_estimation::{Calibration, Localizer, LocalizerConfig};
use flotilla_model::paper_rig;
use flotilla_model::{BoatCommand, Pose2, ThrusterLayout, Wrench2};
use flotilla_physics::{camera::Camera, camera::CameraNoise};
use flotilla_physics::{DisturbanceParams, World, WorldConfig};

#[test]
fn a_hull_tracks_a_straight_two_metre_path_at_a_tenth_of_a_metre_per_second_within_ten_centimetres()
{
    let mut world = World::new(WorldConfig {
        seed: 4,
        ..WorldConfig::default()
    })
    .unwrap();
    let start = Pose2::new(-1.0, 0.5, 0.0);
    world.add_boat(start).unwrap();
    let rig = paper_rig(false);
    let calibration = Calibration::new(rig.iter().map(|c| (c.id, c.calibration))).unwrap();
    let mut cameras: Vec<Camera> = rig
        .iter()
        .map(|&c| Camera::new(c, CameraNoise::default(), vec![], 4).unwrap())
        .collect();
    let mut localizer = Localizer::new(calibration, LocalizerConfig::default()).unwrap();
    let mut pilot = Pilot::new(
        Tracker::for_module(),
        Staleness::new(StalenessPolicy::default()).unwrap(),
    );
    // Hold the start for 3 s while the filter settles, then cross the camera boundary at x = 0.
    let path = Trajectory::straight(start, Pose2::new(1.0, 0.5, 0.0), 3.0, 0.1).unwrap();
    let end = path.end_time_s();
    pilot.command(0.0, path.clone());

    let dt = 0.01;
    let mut worst: f64 = 0.0;
    let mut command = BoatCommand::default();
    for step in 0..((end + 3.0) / dt) as usize {
        let t = step as f64 * dt;
        let truth = world.ground_truth();
        for camera in &mut cameras {
            if let Some(frame) = camera.observe(t, &truth) {
                for detection in &frame.detections {
                    localizer.ingest(detection).unwrap();
                }
                if let Some(pose) = localizer.pose_at(0, t) {
                    pilot.pose(t, pose.estimate.pose, pose.estimate.velocity);
                }
            }
        }
        if step % 50 == 0 {
            pilot.command_heartbeat(t);
        }
        let output = pilot.step(t).unwrap();
        if t > 1.0 {
            assert_eq!(output.mode, Mode::Track, "inputs went stale at {t:.2} s");
        }
        if t >= 3.0 {
            let reference = path.sample(t).pose;
            let p = truth[0].pose;
            worst = worst.max(((p.x - reference.x).powi(2) + (p.y - reference.y).powi(2)).sqrt());
        }
        command.thrust_n = output.thrust_n;
        world.step(dt, &[command]).unwrap();
    }
    let last = world.boat(0).unwrap().pose;
    eprintln!("worst tracking error {worst:.3} m; final pose {last:?}");
    assert!(worst < 0.1, "worst tracking error {worst} m");
    assert!(
        (last.x - 1.0).abs() < 0.05 && (last.y - 0.5).abs() < 0.05 && last.heading.abs() < 0.05
    );
}

#[test]
fn allocated_thrust_gives_the_hull_the_commanded_wrench_within_saturation() {
    let layout = ThrusterLayout::default();
    let config = WorldConfig {
        disturbances: DisturbanceParams::calm(),
        ..WorldConfig::default()
    };
    let inertia = config.hull.effective_inertia();
    for (k, desired) in [
        Wrench2::new(0.5, 0.0, 0.0),
        Wrench2::new(-0.2, 0.4, 0.05),
        Wrench2::new(0.0, 0.0, -0.2),
        Wrench2::new(3.0, 3.0, 0.0),
    ]
    .into_iter()
    .enumerate()
    {
        let mut world = World::new(config.clone()).unwrap();
        world
            .add_boat(Pose2::new(0.0, 0.0, 0.3 * k as f64))
            .unwrap();
        let command = BoatCommand {
            thrust_n: layout.allocate(&desired).unwrap(),
            ..BoatCommand::default()
        };
        // From rest there is no drag yet: one short step measures the wrench through the motion.
        let h = 1e-4;
        world.step(h, &[command]).unwrap();
        let v = world.boat(0).unwrap().velocity;
        let reached = Wrench2::new(
            v.x / h * inertia[0],
            v.y / h * inertia[1],
            v.yaw / h * inertia[2],
        );
        let alpha = (reached.x * desired.x + reached.y * desired.y + reached.yaw * desired.yaw)
            / (desired.x.powi(2) + desired.y.powi(2) + desired.yaw.powi(2));
        let off = ((reached.x - alpha * desired.x).powi(2)
            + (reached.y - alpha * desired.y).powi(2)
            + (reached.yaw - alpha * desired.yaw).powi(2))
        .sqrt();
        assert!(
            off < 1e-3,
            "wrench {k}: reached {reached:?} is not along {desired:?}"
        );
        let reachable = layout
            .allocate(&desired)
            .unwrap()
            .iter()
            .all(|f| f.abs() < 0.5 - 1e-9);
        if reachable {
            assert!(
                (alpha - 1.0).abs() < 1e-3,
                "wrench {k}: reached {alpha} of it"
            );
        } else {
            assert!(
                alpha > 0.1 && alpha < 1.0,
                "wrench {k}: saturated at {alpha}"
            );
        }
    }
}
