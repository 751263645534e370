use flotilla_model::thrusters::ThrusterLayout;
use flotilla_model::{HookCommand, MechanismCommand, WinchState};

use super::*;
use crate::disturbance::DisturbanceParams;

fn calm_world() -> World {
    World::new(WorldConfig {
        disturbances: DisturbanceParams::calm(),
        ..WorldConfig::default()
    })
    .unwrap()
}

fn forward(force: f64) -> BoatCommand {
    // Pure surge: all four jets equal (see `thrusters`).
    BoatCommand {
        thrust_n: [force; 4],
        ..BoatCommand::default()
    }
}

#[test]
fn the_same_seed_and_steps_reproduce_the_same_run() {
    let run = |seed: u64| {
        let mut world = World::new(WorldConfig {
            seed,
            ..WorldConfig::default()
        })
        .unwrap();
        for i in 0..5 {
            world
                .add_boat(Pose2::new(-2.0 + i as f64 * 0.6, 0.1 * i as f64, 0.2))
                .unwrap();
        }
        let commands = vec![forward(0.1); 5];
        for _ in 0..300 {
            world.step(0.02, &commands).unwrap();
        }
        world.ground_truth()
    };
    assert_eq!(run(11), run(11));
    assert_ne!(run(11), run(12));
}

#[test]
fn two_boats_driven_together_touch_and_do_not_pass_through() {
    let mut world = calm_world();
    world.add_boat(Pose2::new(-1.0, 0.0, 0.0)).unwrap();
    world
        .add_boat(Pose2::new(1.0, 0.0, std::f64::consts::PI))
        .unwrap();
    let mut began = 0;
    for _ in 0..2000 {
        let events = world.step(0.01, &[forward(0.3), forward(0.3)]).unwrap();
        began += events
            .iter()
            .filter(|e| matches!(e, WorldEvent::ContactBegan { .. }))
            .count();
    }
    let truth = world.ground_truth();
    let gap = truth[1].pose.x - truth[0].pose.x;
    assert!(began >= 1, "the boats should touch");
    assert!(
        gap > 0.45 && gap < 0.49,
        "centres {gap} m apart: the hulls overlap too much or never met"
    );
}

#[test]
fn a_boat_driven_into_the_wall_stays_in_the_pool() {
    let mut world = calm_world();
    world.add_boat(Pose2::new(5.5, 0.0, 0.0)).unwrap();
    let mut wall = false;
    for _ in 0..3000 {
        let events = world.step(0.01, &[forward(0.5)]).unwrap();
        wall |= events.contains(&WorldEvent::WallContact { boat: 0 });
    }
    let x = world.boat(0).unwrap().pose.x;
    assert!(wall && x < 6.4 - 0.24 + 0.02 && x > 6.0, "boat at x = {x}");
}

#[test]
fn a_boat_driven_into_an_obstacle_is_stopped_by_it() {
    let mut world = calm_world();
    world.add_boat(Pose2::new(-1.0, 0.0, 0.0)).unwrap();
    let pillar = ConvexPolygon::rectangle(0.4, 0.4).unwrap();
    world.add_obstacle(pillar);
    let mut hit = false;
    for _ in 0..3000 {
        let events = world.step(0.01, &[forward(0.4)]).unwrap();
        hit |= events.contains(&WorldEvent::ObstacleContact {
            boat: 0,
            obstacle: 0,
        });
    }
    let x = world.boat(0).unwrap().pose.x;
    assert!(hit && x < -0.2 - 0.24 + 0.02, "boat at x = {x}");
}

#[test]
fn boats_placed_at_their_docked_poses_start_docked_and_stay_joined() {
    let mut world = docking_pair(0.0);
    assert_eq!(world.dock_placed(0.005, 0.2), 1);
    let female = world.mechanism(BodyId::Boat(1)).unwrap();
    assert_eq!(female.winches[0].state, WinchState::Tensioned);
    assert!((female.winches[0].tension - 0.2).abs() < 1e-12);
    let hold = [BoatCommand {
        mechanism: MechanismCommand {
            hooks: [HookCommand::Sweep; 2],
            winches: [WinchCommand::Close { tension: 0.2 }; 2],
        },
        ..BoatCommand::default()
    }; 2];
    for _ in 0..100 {
        world.step(0.01, &hold).unwrap();
    }
    assert!(world.connected(BodyId::Boat(0), BodyId::Boat(1)));
    // Placed apart, nothing docks.
    let mut apart = docking_pair(0.05);
    assert_eq!(apart.dock_placed(0.005, 0.2), 0);
}

/// A female boat north of a male one, offset by half a module (brick pattern), `gap` apart.
fn docking_pair(gap: f64) -> World {
    let mut world = calm_world();
    world.add_boat(Pose2::new(0.0, 0.0, 0.0)).unwrap();
    let nominal = world.docking().docked_pose(1, 0);
    world
        .add_boat(Pose2::new(nominal.x, nominal.y + gap, 0.0))
        .unwrap();
    world
}

fn hooks_out_winch_closing(close: bool) -> [BoatCommand; 2] {
    let male = BoatCommand {
        mechanism: MechanismCommand {
            hooks: [HookCommand::Sweep; 2],
            ..MechanismCommand::default()
        },
        ..BoatCommand::default()
    };
    let winch = if close {
        WinchCommand::Close { tension: 1.0 }
    } else {
        WinchCommand::Extend
    };
    let female = BoatCommand {
        mechanism: MechanismCommand {
            winches: [winch; 2],
            ..MechanismCommand::default()
        },
        ..BoatCommand::default()
    };
    [male, female]
}

#[test]
fn a_hook_in_range_catches_the_loop_and_the_winch_pulls_the_boats_into_the_brick_pattern() {
    let mut world = docking_pair(0.05);
    let events = world.step(0.01, &hooks_out_winch_closing(false)).unwrap();
    assert!(events.contains(&WorldEvent::Captured {
        male: BodyId::Boat(0),
        female: BodyId::Boat(1),
        hook: 1,
        loop_index: 0
    }));
    let mut docked = false;
    for _ in 0..500 {
        let events = world.step(0.01, &hooks_out_winch_closing(true)).unwrap();
        docked |= events.contains(&WorldEvent::Docked {
            male: BodyId::Boat(0),
            female: BodyId::Boat(1),
        });
    }
    assert!(docked);
    let truth = world.ground_truth();
    let relative = truth[1].pose.relative_to(&truth[0].pose);
    let nominal = world.docking().docked_pose(1, 0);
    assert!(
        (relative.x - nominal.x).abs() < 0.01 && (relative.y - nominal.y).abs() < 0.01,
        "{relative:?}"
    );
    assert!(relative.heading.abs() < 0.02);
    // Retracting the hook releases the pair.
    let mut released = false;
    for _ in 0..10 {
        let events = world
            .step(0.01, &[BoatCommand::default(), BoatCommand::default()])
            .unwrap();
        released |= events.contains(&WorldEvent::Released {
            male: BodyId::Boat(0),
            female: BodyId::Boat(1),
        });
    }
    assert!(released && world.connections().is_empty());
}

#[test]
fn a_hook_too_close_strikes_the_other_hull_and_pushes_the_boats_apart() {
    let mut world = docking_pair(0.015);
    let mut struck = false;
    let mut captured = false;
    for _ in 0..100 {
        let events = world.step(0.01, &hooks_out_winch_closing(false)).unwrap();
        struck |= events
            .iter()
            .any(|e| matches!(e, WorldEvent::HookStruck { .. }));
        captured |= events
            .iter()
            .any(|e| matches!(e, WorldEvent::Captured { .. }));
    }
    let truth = world.ground_truth();
    let gap = truth[1].pose.y - truth[0].pose.y - world.config().hull.width_m;
    assert!(struck && gap > 0.015, "gap {gap}");
    // Pushed out of the strike band, the hook then catches the loop.
    assert!(captured);
}

#[test]
fn at_zero_distance_the_hook_retracts_compliantly_and_still_docks() {
    let mut world = docking_pair(0.0);
    let events = world.step(0.01, &hooks_out_winch_closing(false)).unwrap();
    assert!(!events
        .iter()
        .any(|e| matches!(e, WorldEvent::HookStruck { .. })));
    assert!(events
        .iter()
        .any(|e| matches!(e, WorldEvent::Captured { .. })));
    let mechanism = world.mechanism(BodyId::Boat(0)).unwrap();
    assert_eq!(mechanism.hooks[1], HookState::CompliantRetraction);
}

/// A boat `beyond_m` north of where it would dock to the hook of an anchored piece (a ramp)
/// at the origin, and that docked pose.
fn boat_over_an_anchored_hook(beyond_m: f64) -> (World, Pose2) {
    let mut world = calm_world();
    world.add_anchored(Pose2::new(0.0, 0.0, 0.0)).unwrap();
    let nominal = world.docking().docked_pose(1, 0);
    world
        .add_boat(Pose2::new(nominal.x, nominal.y + beyond_m, 0.0))
        .unwrap();
    (world, nominal)
}

#[test]
fn a_passive_piece_folds_its_hook_under_a_hull_too_close_instead_of_striking_it() {
    // In the strike band of a motor-driven hook (see the boat-to-boat strike test).
    let (mut world, _) = boat_over_an_anchored_hook(0.015);
    let [_, loops_in] = hooks_out_winch_closing(true);
    for _ in 0..50 {
        let events = world.step(0.01, &[loops_in]).unwrap();
        assert!(!events
            .iter()
            .any(|e| matches!(e, WorldEvent::HookStruck { .. })));
    }
    let mechanism = world.mechanism(BodyId::Anchored(0)).unwrap();
    assert_eq!(mechanism.hooks[1], HookState::CompliantRetraction);
}

#[test]
fn a_hull_sliding_into_a_slot_one_module_wide_is_guided_in_by_its_bumpers_from_off_its_axis() {
    // Two pieces a module apart whose ends line up: the last site of a bridge row, between
    // the row above and the ramp below, entered along the row.
    let mut world = calm_world();
    let hull = world.config().hull;
    for side in [1.0, -1.0] {
        let centre = Pose2::new(hull.length_m / 2.0, side * hull.width_m, 0.0);
        world.add_anchored(centre).unwrap();
    }
    // Holding 1.5 cm south of the slot's axis with a sway spring like the tracker's.
    let (lateral_m, sway_n_m, yaw_n_m_rad) = (-0.015, 7.0, 2.0);
    world.add_boat(Pose2::new(-0.4, lateral_m, 0.0)).unwrap();
    let layout = ThrusterLayout::default();
    let loops_in = hooks_out_winch_closing(true)[1].mechanism;
    for _ in 0..3000 {
        let state = *world.boat(0).unwrap();
        let wrench = Wrench2::new(
            0.3,
            sway_n_m * (lateral_m - state.pose.y) - 10.0 * state.velocity.y,
            -yaw_n_m_rad * state.pose.heading - 1.0 * state.velocity.yaw,
        );
        let command = BoatCommand {
            thrust_n: layout.allocate(&wrench).unwrap(),
            mechanism: loops_in,
        };
        world.step(0.01, &[command]).unwrap();
    }
    let pose = world.boat(0).unwrap().pose;
    assert!(
        pose.x > hull.length_m / 2.0,
        "held at the slot's mouth: {pose:?}"
    );
}

#[test]
fn a_loop_caught_on_a_passive_hook_slides_off_when_its_boat_pulls_away_along_the_edge() {
    let (mut world, nominal) = boat_over_an_anchored_hook(0.03);
    let loops_out = BoatCommand::default();
    let events = world.step(0.01, &[loops_out]).unwrap();
    assert!(events
        .iter()
        .any(|e| matches!(e, WorldEvent::Captured { .. })));
    let mut released = false;
    for _ in 0..600 {
        let events = world.step(0.01, &[with_mechanism(0.3, loops_out)]).unwrap();
        released |= events.contains(&WorldEvent::Released {
            male: BodyId::Anchored(0),
            female: BodyId::Boat(0),
        });
    }
    assert!(released, "the boat stayed hooked");
    let boat = world.boat(0).unwrap().pose;
    assert!(
        boat.x > nominal.x + 0.3 && world.connections().is_empty(),
        "the boat at {boat:?} with {:?}",
        world.connections()
    );
}

#[test]
fn a_boat_whose_controller_goes_quiet_over_a_ramps_hook_keeps_its_loops_in_and_is_not_caught() {
    let (mut world, _) = boat_over_an_anchored_hook(0.03);
    let captured = |events: &[WorldEvent]| {
        events
            .iter()
            .any(|e| matches!(e, WorldEvent::Captured { .. }))
    };
    let [_, loops_in] = hooks_out_winch_closing(true);
    let quiet = BoatCommand {
        thrust_n: [0.2; 4],
        ..loops_in
    }
    .jets_off();
    assert_eq!(quiet.thrust_n, [0.0; 4]);
    for _ in 0..300 {
        let events = world.step(0.01, &[quiet]).unwrap();
        assert!(!captured(&events), "caught with its loops held in");
    }
    // Reset to the default instead, its loops paid out, it is caught at once.
    let events = world.step(0.01, &[BoatCommand::default()]).unwrap();
    assert!(captured(&events));
}

#[test]
fn a_boat_docks_to_a_land_anchored_piece() {
    let mut world = calm_world();
    world.add_anchored(Pose2::new(0.0, 0.0, 0.0)).unwrap();
    // The boat is the female: its loops face the anchored piece's hooks.
    let nominal = world.docking().docked_pose(0, 1);
    world
        .add_boat(Pose2::new(nominal.x, nominal.y + 0.05, 0.0))
        .unwrap();
    let events = world.step(0.01, &[BoatCommand::default()]).unwrap();
    assert!(events.iter().any(|e| matches!(
        e,
        WorldEvent::Captured {
            male: BodyId::Anchored(0),
            ..
        }
    )));
    let [_, close] = hooks_out_winch_closing(true);
    let mut docked = false;
    for _ in 0..300 {
        let events = world.step(0.01, &[close]).unwrap();
        docked |= events.contains(&WorldEvent::Docked {
            male: BodyId::Anchored(0),
            female: BodyId::Boat(0),
        });
    }
    assert!(docked);
    let pose = world.boat(0).unwrap().pose;
    assert!((pose.y - nominal.y).abs() < 0.01, "{pose:?}");
}

#[test]
fn bad_steps_and_commands_are_rejected() {
    let mut world = calm_world();
    world.add_boat(Pose2::new(0.0, 0.0, 0.0)).unwrap();
    assert_eq!(
        world.step(0.0, &[BoatCommand::default()]),
        Err(StepError::BadDuration(0.0))
    );
    assert_eq!(
        world.step(0.01, &[]),
        Err(StepError::CommandCount {
            expected: 1,
            got: 0
        })
    );
    let nan = BoatCommand {
        thrust_n: [f64::NAN, 0.0, 0.0, 0.0],
        ..BoatCommand::default()
    };
    assert_eq!(
        world.step(0.01, &[nan]),
        Err(StepError::NonFiniteThrust { boat: 0 })
    );
    let mut tight = BoatCommand::default();
    tight.mechanism.winches[0] = WinchCommand::Close { tension: 2.0 };
    assert_eq!(
        world.step(0.01, &[tight]),
        Err(StepError::BadTension {
            boat: 0,
            tension: 2.0
        })
    );
    assert_eq!(
        world.add_boat(Pose2::new(9.0, 0.0, 0.0)),
        Err(PlaceError::OutsidePool { x: 9.0, y: 0.0 })
    );
}

fn with_mechanism(thrust: f64, of: BoatCommand) -> BoatCommand {
    BoatCommand {
        thrust_n: [thrust; 4],
        mechanism: of.mechanism,
    }
}

#[test]
fn a_recycled_boat_leaves_a_module_that_holds_its_connection_and_the_boat_docks_again_elsewhere() {
    // Pool disturbances throughout.
    let mut world = World::new(WorldConfig::default()).unwrap();
    world.add_boat(Pose2::new(0.0, 0.0, 0.0)).unwrap();
    let nominal = world.docking().docked_pose(1, 0);
    let in_reach = Pose2::new(nominal.x, nominal.y + 0.05, 0.0);
    world.add_boat(in_reach).unwrap();
    let elsewhere = Pose2::new(-4.0, 0.0, 0.0);
    world.add_boat(elsewhere).unwrap();
    let [sweep, close] = hooks_out_winch_closing(true);
    let idle = BoatCommand::default();
    world.step(0.01, &[sweep, idle, idle]).unwrap();
    let mut docked = false;
    for _ in 0..300 {
        let events = world.step(0.01, &[sweep, close, idle]).unwrap();
        docked |= events.contains(&WorldEvent::Docked {
            male: BodyId::Boat(0),
            female: BodyId::Boat(1),
        });
    }
    assert!(docked);

    // Put boat 1 where boat 2's hook reaches its loop.
    let to = elsewhere.compose(&in_reach);
    assert_eq!(world.recycle(1, to), Ok(0));
    assert_eq!(world.boat(1), Some(&HullState::at_rest(to)));
    assert_eq!(
        world.mechanism(BodyId::Boat(1)),
        Some(&Mechanism::new(&world.config().docking))
    );
    assert!(
        world.connected(BodyId::Boat(0), BodyId::Module(0))
            && !world.connected(BodyId::Boat(0), BodyId::Boat(1))
    );

    // 10 s: boat 0 drags the module through the disturbances while boat 1 docks to boat 2.
    let mut events = world
        .step(0.01, &[with_mechanism(0.2, sweep), idle, sweep])
        .unwrap();
    for _ in 0..1000 {
        events.extend(
            world
                .step(0.01, &[with_mechanism(0.2, sweep), close, sweep])
                .unwrap(),
        );
    }
    assert!(events.contains(&WorldEvent::Recycled { boat: 1, module: 0 }));
    assert!(events.contains(&WorldEvent::Docked {
        male: BodyId::Boat(2),
        female: BodyId::Boat(1),
    }));
    let touches_the_old_pair = |e: &&WorldEvent| match **e {
        WorldEvent::Captured { male, female, .. }
        | WorldEvent::Docked { male, female }
        | WorldEvent::Released { male, female } => {
            male == BodyId::Boat(0) || female == BodyId::Module(0)
        }
        _ => false,
    };
    assert_eq!(events.iter().find(touches_the_old_pair), None);
    let boat = world.boat(0).unwrap().pose;
    assert!(boat.x > 0.5, "boat 0 should have moved, at {boat:?}");
    let relative = world.modules()[0].relative_to(&boat);
    assert!(
        (relative.x - nominal.x).abs() < 0.01
            && (relative.y - nominal.y).abs() < 0.01
            && relative.heading.abs() < 0.02,
        "module at {relative:?} from boat 0"
    );
}

#[test]
fn a_free_boat_docks_to_a_passive_module_as_male_and_as_female() {
    let mut world = calm_world();
    world.add_boat(Pose2::new(0.0, 0.0, 0.0)).unwrap();
    let module = world.recycle(0, Pose2::new(-4.0, 0.0, 0.0)).unwrap();
    let nominal = world.docking().docked_pose(1, 0);
    // Boat 1 north of the module (the module's hooks catch its loop), boat 2 south of it.
    world
        .add_boat(Pose2::new(nominal.x, nominal.y + 0.05, 0.0))
        .unwrap();
    world
        .add_boat(Pose2::new(-nominal.x, -nominal.y - 0.05, 0.0))
        .unwrap();
    let [sweep, close] = hooks_out_winch_closing(true);
    let idle = BoatCommand::default();
    let mut events = world.step(0.01, &[idle, idle, sweep]).unwrap();
    for _ in 0..300 {
        events.extend(world.step(0.01, &[idle, close, sweep]).unwrap());
    }
    let module = BodyId::Module(module);
    for (male, female) in [(module, BodyId::Boat(1)), (BodyId::Boat(2), module)] {
        assert!(
            events.contains(&WorldEvent::Docked { male, female }),
            "{male:?} and {female:?} should dock: {events:?}"
        );
    }
    let module_pose = world.modules()[0];
    for (boat, expected) in [(1, nominal), (2, nominal.inverse())] {
        let relative = world.boat(boat).unwrap().pose.relative_to(&module_pose);
        assert!(
            (relative.x - expected.x).abs() < 0.01 && (relative.y - expected.y).abs() < 0.01,
            "boat {boat} at {relative:?} from the module"
        );
    }
}

#[test]
fn recycling_with_bad_input_is_refused_and_changes_nothing() {
    let mut world = calm_world();
    world.add_boat(Pose2::new(0.0, 0.0, 0.0)).unwrap();
    world.add_boat(Pose2::new(2.0, 0.0, 0.0)).unwrap();
    world.add_obstacle(
        ConvexPolygon::rectangle(0.4, 0.4)
            .unwrap()
            .transformed(&Pose2::new(-2.0, 0.0, 0.0)),
    );
    let commands = [forward(0.2), forward(-0.1)];
    for _ in 0..20 {
        world.step(0.01, &commands).unwrap();
    }
    let pristine = world.clone();
    let here = world.boat(0).unwrap().pose;
    let edge = world.config().pool.max_x - 0.1;
    let refused = [
        (7, Pose2::new(3.0, 1.0, 0.0), RecycleError::UnknownBoat(7)),
        (
            0,
            Pose2::new(f64::NAN, 1.0, 0.0),
            RecycleError::NonFinite(Pose2::new(f64::NAN, 1.0, 0.0)),
        ),
        (
            0,
            Pose2::new(edge, 1.0, 0.0),
            RecycleError::OutsidePool { x: edge, y: 1.0 },
        ),
        (
            0,
            Pose2::new(here.x + 0.3, here.y, here.heading),
            RecycleError::OverlapsBody {
                x: here.x + 0.3,
                y: here.y,
                body: BodyId::Boat(0),
            },
        ),
        (
            0,
            Pose2::new(2.0, 0.1, 0.0),
            RecycleError::OverlapsBody {
                x: 2.0,
                y: 0.1,
                body: BodyId::Boat(1),
            },
        ),
        (
            1,
            Pose2::new(-2.2, 0.1, 0.5),
            RecycleError::OverlapsObstacle {
                x: -2.2,
                y: 0.1,
                obstacle: 0,
            },
        ),
    ];
    for (boat, to, error) in refused {
        match world.recycle(boat, to) {
            // NaN is not equal to itself: compare the variant.
            Err(RecycleError::NonFinite(_)) if matches!(error, RecycleError::NonFinite(_)) => {}
            result => assert_eq!(result, Err(error)),
        }
    }
    assert!(world.modules().is_empty());
    let mut twin = pristine;
    for _ in 0..100 {
        assert_eq!(
            world.step(0.01, &commands).unwrap(),
            twin.step(0.01, &commands).unwrap()
        );
    }
    assert_eq!(world.ground_truth(), twin.ground_truth());
}

#[test]
fn a_contact_reports_the_speed_at_which_the_hulls_closed() {
    let impact = |thrust: f64| {
        let mut world = calm_world();
        world.add_boat(Pose2::new(-0.8, 0.0, 0.0)).unwrap();
        world.add_boat(Pose2::new(0.0, 0.0, 0.0)).unwrap();
        let mut speed_before = 0.0;
        for _ in 0..2000 {
            let events = world
                .step(0.01, &[forward(thrust), BoatCommand::default()])
                .unwrap();
            if let Some(&WorldEvent::ContactBegan {
                a,
                b,
                closing_speed_m_s,
            }) = events.first()
            {
                assert_eq!((a, b), (BodyId::Boat(0), BodyId::Boat(1)));
                return (closing_speed_m_s, speed_before);
            }
            speed_before = world.boat(0).unwrap().velocity.x;
        }
        panic!("the boats never touched");
    };
    let (slow, slow_before) = impact(0.05);
    let (fast, fast_before) = impact(0.4);
    // The hull behind is at rest: the closing speed is the driven hull's speed at impact.
    for (closing, before) in [(slow, slow_before), (fast, fast_before)] {
        assert!((closing - before).abs() < 1e-3, "{closing} vs {before}");
    }
    assert!(slow > 0.04 && fast > 2.0 * slow, "slow {slow}, fast {fast}");
}
