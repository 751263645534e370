//! The coordinator in a pure closed loop: the simulated pool (`flotilla_physics::World`) with
//! ideal poses, one pilot per boat as the boat actors run it, and the coordinator's assembly with
//! its journal on disk. No processes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use flotilla_control::{Pilot, Staleness, StalenessPolicy, Tracker, Trajectory};
use flotilla_coordinator::{
    choose_plan, choose_seed, fixed_locations, site_locations, Assembly, BoatState, Change,
    Genesis, Holder, Journal, JournalError, MachineConfig, Planning, SeedChoice, Seeding,
    SiteState, State,
};
use flotilla_messages::fleet::RECYCLE_REACH_M;
use flotilla_model::{BoatCommand, Fiducial, Pose2};
use flotilla_physics::{BodyId, DisturbanceParams, World, WorldConfig};
use flotilla_planning::{Blueprint, Cell, ModuleSize, Point, SiteId};

/// The closed loops here call the planner in process: the loop is the test, not the topics.
const IN_PROCESS: Planning = Planning::InProcess;

const ISLAND: &str = include_str!("../../../deploy/blueprints/island6.txt");
const BRIDGE: &str = include_str!("../../../deploy/blueprints/bridge33.txt");

struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Scratch {
        let dir = std::env::temp_dir().join(format!(
            "flotilla-coordinator-{name}-{}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }

    fn file(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Calm water, twice the default substep: keeps the closed loop quick in a debug build.
fn calm_pool() -> World {
    World::new(WorldConfig {
        disturbances: DisturbanceParams::calm(),
        step_s: 0.02,
        ..WorldConfig::default()
    })
    .unwrap()
}

/// The island of six with boat 0 at the seed and five free boats along the south of the pool.
fn island() -> (Genesis, World) {
    let blueprint = Blueprint::parse(ISLAND).unwrap();
    let plan = choose_plan(&blueprint, SeedChoice::Auto).unwrap();
    let seed_location = Point::new(0.0, 0.6);
    let mut world = calm_pool();
    world
        .add_boat(Pose2::new(seed_location.x, seed_location.y, 0.0))
        .unwrap();
    for k in 0..5 {
        world
            .add_boat(Pose2::new(-2.0 + k as f64, -1.2, 0.0))
            .unwrap();
    }
    let genesis = Genesis {
        blueprint: ISLAND.to_owned(),
        plan,
        seed_location,
        boats: 6,
        seeding: Seeding::SeedBoat,
        homes: Vec::new(),
    };
    (genesis, world)
}

/// The bridge of 33 between its two ramps, seeded from the north ramp, with `boats` free boats
/// in rows along the south and west of the pool (their homes). The blueprint's south-west
/// corner lies at (1.5, -0.4), so the north ramp runs along the north wall.
fn bridge(boats: usize) -> (Genesis, World) {
    let blueprint = Blueprint::parse(BRIDGE).unwrap();
    let plan = choose_plan(&blueprint, SeedChoice::Fixed).unwrap();
    let seed = plan.seed;
    let at = blueprint.positions(ModuleSize::POOL)[seed];
    let seed_location = Point::new(1.5 + at.x, -0.4 + at.y);
    let mut world = calm_pool();
    for p in fixed_locations(&blueprint, seed, seed_location) {
        world.add_anchored(Pose2::new(p.x, p.y, 0.0)).unwrap();
    }
    let rows = [-1.2, -1.6, 0.4];
    let homes: Vec<Pose2> = (0..boats)
        .map(|k| Pose2::new(-5.8 + (k % 12) as f64 * 0.9, rows[k / 12], 0.0))
        .collect();
    for &home in &homes {
        world.add_boat(home).unwrap();
    }
    let genesis = Genesis {
        blueprint: BRIDGE.to_owned(),
        plan,
        seed_location,
        boats: boats as u32,
        seeding: Seeding::FixedEnd,
        homes,
    };
    (genesis, world)
}

/// Runs the loop until the structure is complete or `limit_s` passes. `after_commit` sees the
/// assembly after every step that committed something and may replace it (a restart).
fn assemble(
    genesis: &Genesis,
    world: &mut World,
    journal: &Path,
    limit_s: f64,
    after_commit: impl FnMut(Assembly, usize) -> Assembly,
) -> Assembly {
    run_loop(
        genesis,
        world,
        journal,
        limit_s,
        after_commit,
        |assembly, _, _| assembly.progress().done,
    )
}

/// The closed loop until `finished` (seeing the assembly, the pool and the time after every
/// step, free to act on the pool) says so, or `limit_s` passes.
fn run_loop(
    genesis: &Genesis,
    world: &mut World,
    journal: &Path,
    limit_s: f64,
    mut after_commit: impl FnMut(Assembly, usize) -> Assembly,
    mut finished: impl FnMut(&Assembly, &mut World, f64) -> bool,
) -> Assembly {
    let config = MachineConfig::default();
    let mut assembly = Assembly::open(journal, genesis.clone(), config, IN_PROCESS).unwrap();
    let boats = world.boat_count();
    let mut pilots: Vec<Pilot> = (0..boats)
        .map(|_| {
            Pilot::new(
                Tracker::for_module(),
                Staleness::new(StalenessPolicy::default()).unwrap(),
            )
        })
        .collect();
    let mut commands = vec![BoatCommand::default(); boats];
    let dt = 0.05;
    let mut commits = 0;
    for step in 0..(limit_s / dt) as usize {
        let t = step as f64 * dt;
        let truth = world.ground_truth();
        // The cameras see the passive modules' fiducials too.
        let modules = world.modules();
        let seen = modules
            .iter()
            .enumerate()
            .filter_map(|(k, &pose)| Some((Fiducial::Module(u32::try_from(k).ok()?).id()?, pose)));
        let plans = assembly
            .update(t, truth.iter().map(|g| (g.boat, g.pose)).chain(seen))
            .unwrap();
        if !plans.is_empty() {
            commits += 1;
            assembly = after_commit(assembly, commits);
        }
        // The bridge operator: a returning boat still at its site is swapped for a module.
        for request in assembly.recycles(t) {
            let pose = world.boat(request.boat).unwrap().pose;
            if (pose.x - request.at.x).hypot(pose.y - request.at.y) <= RECYCLE_REACH_M {
                world.recycle(request.boat, request.to).unwrap();
            }
        }
        let truth = world.ground_truth();
        for plan in plans {
            let b = plan.boat as usize;
            pilots[b].command(t, Trajectory::new(plan.trajectory).unwrap());
            commands[b].mechanism = plan.mechanism;
        }
        if finished(&assembly, world, t) {
            return assembly;
        }
        for (b, pilot) in pilots.iter_mut().enumerate() {
            if step % 10 == 0 {
                pilot.command_heartbeat(t);
            }
            pilot.pose(t, truth[b].pose, truth[b].velocity);
            commands[b].thrust_n = pilot.step(t).unwrap().thrust_n;
        }
        world.step(dt, &commands).unwrap();
    }
    assembly
}

/// The journaled part of a state (poses are not journaled).
fn durable(state: &State) -> State {
    let mut state = state.clone();
    state.boats.iter_mut().for_each(|b| b.pose = None);
    state.modules.clear();
    state.missing_since.iter_mut().for_each(|m| *m = None);
    state
}

fn assert_assembled_as_blueprint(assembly: &Assembly, world: &World, journal: &Path) {
    let state = assembly.state();
    let progress = assembly.progress();
    assert!(progress.done, "not assembled: {progress:?}");
    let blueprint = Blueprint::parse(ISLAND).unwrap();
    // Every site filled by its own boat, each docked boat where the blueprint puts its module
    // relative to the seed boat.
    let boat_at: Vec<u32> = state
        .site_ids()
        .map(|s| state.boat_at(s).unwrap().0)
        .collect();
    let mut distinct = boat_at.clone();
    distinct.sort();
    distinct.dedup();
    assert_eq!(
        distinct.len(),
        boat_at.len(),
        "a boat fills two sites: {boat_at:?}"
    );
    let locations = site_locations(&blueprint, SiteId(0), Point::new(0.0, 0.0));
    let origin = world.boat(boat_at[0]).unwrap().pose;
    for (site, &boat) in boat_at.iter().enumerate() {
        assert_eq!(
            state.boats[boat as usize].state,
            BoatState::Docked { site: SiteId(site) }
        );
        let pose = world.boat(boat).unwrap().pose;
        // In the seed boat's frame: the whole structure may turn a little as it holds station.
        let (wx, wy) = (pose.x - origin.x, pose.y - origin.y);
        let (sin, cos) = origin.heading.sin_cos();
        let (dx, dy) = (cos * wx + sin * wy, -sin * wx + cos * wy);
        let (ex, ey) = (
            locations[site].x - locations[0].x,
            locations[site].y - locations[0].y,
        );
        assert!(
            (dx - ex).hypot(dy - ey) < 0.04 && (pose.heading - origin.heading).abs() < 0.1,
            "site {site}: boat {boat} at offset ({dx:.3}, {dy:.3}) from site 0, expected ({ex:.3}, {ey:.3})"
        );
    }
    // Every pair of long-side neighbours is joined hook to loop in the pool.
    for site in state.site_ids() {
        for cell in blueprint.north(site) {
            if let Cell::Site(other) = cell {
                let (a, b) = (BodyId::Boat(boat_at[site]), BodyId::Boat(boat_at[other]));
                assert!(
                    world.connected(a, b),
                    "sites {site} and {other} are not connected"
                );
            }
        }
    }
    // The journal shows each site filled exactly once.
    drop_journal_check(journal, state.sites.len());
}

/// The bridge in the pool's truth: every site held by one boat docked there or one passive
/// module, each within 4 cm and 0.1 rad of its site, every long-side pair of pieces (the ramps
/// included) joined, and the journal showing each site filled once.
fn assert_bridge_as_blueprint(assembly: &Assembly, world: &World, journal: &Path) {
    let state = assembly.state();
    let progress = assembly.progress();
    assert!(progress.done, "not assembled: {progress:?}");
    let blueprint = Blueprint::parse(BRIDGE).unwrap();
    let modules = world.modules();
    let near = |pose: Pose2, site: Point| {
        (pose.x - site.x).hypot(pose.y - site.y) < 0.04 && pose.heading.abs() < 0.1
    };
    let mut bodies: Vec<BodyId> = Vec::new();
    for (site, s) in state.site_ids().zip(&state.sites) {
        let body = match s.state {
            SiteState::Filled {
                by: Holder::Boat(boat),
            } => {
                assert_eq!(state.boats[boat].state, BoatState::Docked { site });
                let pose = world.boat(boat.0).unwrap().pose;
                assert!(
                    near(pose, s.location),
                    "site {site}: boat {boat} at {pose:?}, site at {:?}",
                    s.location
                );
                BodyId::Boat(boat.0)
            }
            SiteState::Filled { by: Holder::Module } => {
                let found = modules.iter().position(|&m| near(m, s.location));
                let module = found.unwrap_or_else(|| {
                    panic!(
                        "site {site}: no module within tolerance of {:?}",
                        s.location
                    )
                });
                BodyId::Module(module as u32)
            }
            ref other => panic!("site {site} is {other:?}"),
        };
        assert!(!bodies.contains(&body), "{body:?} holds two sites");
        bodies.push(body);
    }
    assert_eq!(
        modules.len(),
        bodies
            .iter()
            .filter(|b| matches!(b, BodyId::Module(_)))
            .count(),
        "modules outside the structure"
    );
    for site in state.site_ids() {
        for cell in blueprint.north(site).chain(blueprint.south(site)) {
            let other = match cell {
                Cell::Site(other) => bodies[other],
                Cell::Fixed(piece) => BodyId::Anchored(piece as u32),
            };
            assert!(
                world.connected(bodies[site], other),
                "site {site} ({:?}) is not joined to {cell:?} ({other:?})",
                bodies[site]
            );
        }
    }
    drop_journal_check(journal, state.sites.len());
}

fn drop_journal_check(journal: &Path, sites: usize) {
    let copy = journal.with_extension("check");
    std::fs::copy(journal, &copy).unwrap();
    let (_journal, replay) = Journal::open(&copy).unwrap();
    let mut fills: BTreeMap<SiteId, usize> = BTreeMap::new();
    for change in replay.steps.iter().flatten() {
        if let Change::Site {
            site,
            state: SiteState::Filled { .. },
        } = change
        {
            *fills.entry(*site).or_default() += 1;
        }
    }
    assert_eq!(fills.len(), sites, "filled sites in the journal: {fills:?}");
    assert!(
        fills.values().all(|&n| n == 1),
        "a site was filled twice: {fills:?}"
    );
}

#[test]
fn the_island_of_six_assembles_in_a_closed_loop_with_every_site_filled_once_as_the_blueprint() {
    let scratch = Scratch::new("island");
    let journal = scratch.file("journal.redb");
    let (genesis, mut world) = island();
    let assembly = assemble(&genesis, &mut world, &journal, 600.0, |a, _| a);
    let p = assembly.progress();
    eprintln!("assembled at {:.1} s: {p:?}", world.time_s());
    assert_assembled_as_blueprint(&assembly, &world, &journal);
}

#[test]
fn a_boat_pulled_out_of_the_finished_island_is_seen_lost_and_its_site_refilled() {
    let scratch = Scratch::new("pulled");
    let journal = scratch.file("journal.redb");
    let (genesis, mut world) = island();
    let mut pulled_at = None;
    let assembly = run_loop(
        &genesis,
        &mut world,
        &journal,
        900.0,
        |a, _| a,
        |a, world, t| {
            let progress = a.progress();
            match pulled_at {
                None if progress.done => {
                    // A hand lifts the boat at the last site out and sets it down in free water.
                    let site = SiteId(a.state().sites.len() - 1);
                    let at = a.state().sites[site].location;
                    world
                        .pull_out(at.x, at.y, 0.1, Pose2::new(-4.0, -1.2, 0.0))
                        .unwrap();
                    pulled_at = Some((site, t));
                    false
                }
                None => false,
                Some(_) => progress.done && progress.refills >= 1,
            }
        },
    );
    let (site, _) = pulled_at.expect("the island was finished once");
    let progress = assembly.progress();
    assert!(progress.done, "refilled: {progress:?}");
    assert_eq!(
        (progress.sites_lost, progress.refills),
        (1, 1),
        "{progress:?}"
    );
    drop(assembly);
    let (_, replay) = Journal::open(&journal).unwrap();
    let lost: Vec<SiteId> = replay
        .steps
        .iter()
        .flatten()
        .filter_map(|c| match c {
            Change::Lost { site, .. } => Some(*site),
            _ => None,
        })
        .collect();
    assert_eq!(lost, [site], "the loss is journaled");
}

#[test]
fn bridge_seeded_from_a_fixed_ramp_assembles_with_all_boats_motile() {
    let scratch = Scratch::new("bridge-motile");
    let journal = scratch.file("journal.redb");
    let (genesis, mut world) = bridge(33);
    let assembly = assemble(&genesis, &mut world, &journal, 3000.0, |a, _| a);
    eprintln!(
        "assembled at {:.1} s: {:?}",
        world.time_s(),
        assembly.progress()
    );
    assert!(world.modules().is_empty(), "a boat was recycled");
    assert_bridge_as_blueprint(&assembly, &world, &journal);
}

#[test]
fn bridge_in_phases_of_six_recycled_boats_assembles() {
    let scratch = Scratch::new("bridge-phases");
    let journal = scratch.file("journal.redb");
    let (genesis, mut world) = bridge(6);
    let assembly = assemble(&genesis, &mut world, &journal, 4000.0, |a, _| a);
    eprintln!(
        "assembled at {:.1} s with {} modules: {:?}",
        world.time_s(),
        world.modules().len(),
        assembly.progress()
    );
    // The last phase recycles only the three boats its three sites need: six boats end in the
    // structure, beside 27 modules.
    assert_eq!(
        world.modules().len(),
        27,
        "six boats stay in the structure at the end"
    );
    assert_bridge_as_blueprint(&assembly, &world, &journal);
}

/// Replaying the whole journal at every one of a bridge run's thousands of commits is
/// quadratic; the coordinator is dropped and reopened at every commit that leaves a boat
/// returning home (the end of each phase: its recycle requests must be repeated by the new
/// coordinator) and at every 20th commit otherwise.
#[test]
fn a_bridge_coordinator_dropped_and_reopened_across_its_phases_still_completes() {
    let scratch = Scratch::new("bridge-crash");
    let journal = scratch.file("journal.redb");
    let (genesis, mut world) = bridge(6);
    let (mut restarts, mut phase_restarts) = (0, 0);
    let assembly = assemble(
        &genesis,
        &mut world,
        &journal,
        4000.0,
        |assembly, commit| {
            let returning = assembly
                .state()
                .boats
                .iter()
                .any(|b| matches!(b.state, BoatState::Returning { .. }));
            if !returning && commit % 20 != 0 {
                return assembly;
            }
            let before = durable(assembly.state());
            drop(assembly);
            restarts += 1;
            phase_restarts += usize::from(returning);
            let reopened = Assembly::open(
                &journal,
                genesis.clone(),
                MachineConfig::default(),
                IN_PROCESS,
            )
            .unwrap();
            assert_eq!(
                durable(reopened.state()),
                before,
                "replay differs after a restart"
            );
            reopened
        },
    );
    eprintln!(
        "assembled at {:.1} s after {restarts} restarts ({phase_restarts} with boats returning): {:?}",
        world.time_s(),
        assembly.progress()
    );
    assert!(
        phase_restarts >= 5,
        "restarted in {phase_restarts} phase changes"
    );
    assert_eq!(world.modules().len(), 27, "six boats stay in the structure");
    assert_bridge_as_blueprint(&assembly, &world, &journal);
}

#[test]
fn a_coordinator_dropped_after_any_commit_replays_to_the_same_state_and_still_completes() {
    let scratch = Scratch::new("crash");
    let journal = scratch.file("journal.redb");
    let (genesis, mut world) = island();
    let mut crashes = 0;
    let assembly = assemble(&genesis, &mut world, &journal, 900.0, |assembly, commit| {
        // After every commit: what a restarted coordinator would replay equals what it had.
        let copy = scratch.file(&format!("copy-{commit}.redb"));
        std::fs::copy(&journal, &copy).unwrap();
        let reopened =
            Assembly::open(&copy, genesis.clone(), MachineConfig::default(), IN_PROCESS).unwrap();
        assert_eq!(
            durable(reopened.state()),
            durable(assembly.state()),
            "replay differs after commit {commit}"
        );
        drop(reopened);
        std::fs::remove_file(&copy).unwrap();
        // Every 4th commit the live coordinator really dies and resumes from its journal.
        if commit % 4 == 0 {
            crashes += 1;
            drop(assembly);
            Assembly::open(
                &journal,
                genesis.clone(),
                MachineConfig::default(),
                IN_PROCESS,
            )
            .unwrap()
        } else {
            assembly
        }
    });
    assert!(crashes > 0);
    eprintln!(
        "assembled at {:.1} s after {crashes} restarts: {:?}",
        world.time_s(),
        assembly.progress()
    );
    assert_assembled_as_blueprint(&assembly, &world, &journal);
}

#[test]
fn a_garbage_or_torn_journal_is_a_clear_error_and_another_assemblys_journal_is_refused() {
    let scratch = Scratch::new("garbage");
    let garbage = scratch.file("garbage.redb");
    std::fs::write(
        &garbage,
        b"this is not a journal, just some bytes that happen to be here".repeat(100),
    )
    .unwrap();
    let (genesis, _) = island();
    let error = Assembly::open(
        &garbage,
        genesis.clone(),
        MachineConfig::default(),
        IN_PROCESS,
    )
    .err()
    .unwrap();
    let message = error.to_string();
    assert!(
        message.contains("garbage.redb") && message.contains("cannot open"),
        "{message}"
    );

    let journal = scratch.file("journal.redb");
    drop(
        Assembly::open(
            &journal,
            genesis.clone(),
            MachineConfig::default(),
            IN_PROCESS,
        )
        .unwrap(),
    );
    let length = std::fs::metadata(&journal).unwrap().len();
    let torn = scratch.file("torn.redb");
    std::fs::copy(&journal, &torn).unwrap();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&torn)
        .unwrap()
        .set_len(length / 3)
        .unwrap();
    // A torn file either recovers to a committed prefix or is refused; it never panics.
    match Journal::open(&torn) {
        Ok((_, replay)) => {
            assert!(replay.genesis.is_none() || replay.genesis == Some(genesis.clone()))
        }
        Err(error) => assert!(error.to_string().contains("torn.redb"), "{error}"),
    }

    let other = Genesis {
        boats: 7,
        ..genesis
    };
    let error = Assembly::open(&journal, other, MachineConfig::default(), IN_PROCESS)
        .err()
        .unwrap();
    assert!(
        matches!(
            error,
            flotilla_coordinator::AssemblyError::Journal(JournalError::Mismatch {
                what: "the number of boats",
                ..
            })
        ),
        "{error}"
    );
}

#[test]
fn a_fixed_seed_needs_fixed_pieces_and_phases_need_a_home_for_every_boat() {
    let island = Blueprint::parse(ISLAND).unwrap();
    assert!(matches!(
        choose_seed(&island, SeedChoice::Fixed),
        Err(flotilla_planning::SeedChoiceError::NoFixedSeed)
    ));
    // The bridge's seed lies under the north ramp, the land of fixed piece 0 (pieces 0 to 2).
    let bridge_blueprint = Blueprint::parse(BRIDGE).unwrap();
    let seed = choose_seed(&bridge_blueprint, SeedChoice::Fixed).unwrap();
    assert!(bridge_blueprint
        .north(seed)
        .all(|cell| matches!(cell, Cell::Fixed(piece) if piece < 3)));

    let scratch = Scratch::new("homes");
    let (genesis, _) = bridge(6);
    let homeless = Genesis {
        homes: genesis.homes[..5].to_vec(),
        ..genesis
    };
    let error = Assembly::open(
        &scratch.file("journal.redb"),
        homeless,
        MachineConfig::default(),
        IN_PROCESS,
    )
    .err()
    .unwrap();
    assert!(
        matches!(
            error,
            flotilla_coordinator::AssemblyError::Homes {
                homes: 5,
                boats: 6,
                ..
            }
        ),
        "{error}"
    );
}

/// The island's boats where `island` puts them, as the cameras would report them.
fn island_poses() -> Vec<(u32, Pose2)> {
    let mut poses = vec![(0, Pose2::new(0.0, 0.6, 0.0))];
    poses.extend((0..5).map(|k| (k + 1, Pose2::new(-2.0 + f64::from(k), -1.2, 0.0))));
    poses
}

#[test]
fn a_question_the_planner_actor_answers_at_once_gives_the_plans_the_planner_gives_in_process() {
    let scratch = Scratch::new("ask-equal");
    let (genesis, _) = island();
    let config = MachineConfig::default();
    let mut local = Assembly::open(
        &scratch.file("local.redb"),
        genesis.clone(),
        config,
        IN_PROCESS,
    )
    .unwrap();
    let mut remote = Assembly::open(
        &scratch.file("remote.redb"),
        genesis,
        config,
        Planning::Actor,
    )
    .unwrap();
    for step in 0..5 {
        let t = 0.1 * f64::from(step);
        let expected = local.update(t, island_poses()).unwrap();
        let mut plans = remote.update(t, island_poses()).unwrap();
        if let Some(request) = remote.asked() {
            let answer = flotilla_trajectory_planner::answer(&request);
            plans.extend(remote.answer(&answer, t).unwrap());
        }
        assert_eq!(plans, expected, "step {step}");
        assert_eq!(remote.state(), local.state(), "step {step}");
    }
    let sent = local
        .state()
        .boats
        .iter()
        .filter(|b| matches!(b.state, BoatState::Free { site: Some(_) }))
        .count();
    assert!(sent >= 1, "REPLAN sent free boats to the open sites");
}

#[test]
fn a_question_waits_for_its_own_answer_and_is_asked_again_after_the_coordinator_restarts() {
    let scratch = Scratch::new("ask-restart");
    let journal = scratch.file("journal.redb");
    let (genesis, _) = island();
    let open = || {
        Assembly::open(
            &journal,
            genesis.clone(),
            MachineConfig::default(),
            Planning::Actor,
        )
        .unwrap()
    };
    let mut assembly = open();
    let plans = assembly.update(0.1, island_poses()).unwrap();
    assert!(
        plans.iter().all(|p| p.boat == 0),
        "only the seed boat has a plan before the answer: {plans:?}"
    );
    let request = assembly.asked().expect("REPLAN asked for the free boats");
    assert_eq!(request.starts.len(), 5);
    let answer = flotilla_trajectory_planner::answer(&request);
    let stale = flotilla_messages::planner::TrajectoryAnswer {
        id: request.id + 1,
        ..answer.clone()
    };
    assert!(assembly.answer(&stale, 0.2).unwrap().is_empty());

    drop(assembly);
    let mut assembly = open();
    assert_eq!(
        assembly.asked(),
        Some(request),
        "the journal keeps the question"
    );
    let plans = assembly.answer(&answer, 0.3).unwrap();
    let free: Vec<u32> = plans.iter().map(|p| p.boat).filter(|&b| b != 0).collect();
    assert_eq!(free.len(), 5, "every free boat gets its plan: {plans:?}");
    assert!(assembly
        .state()
        .boats
        .iter()
        .any(|b| matches!(b.state, BoatState::Free { site: Some(_) })));
    assert!(
        assembly.answer(&answer, 0.4).unwrap().is_empty(),
        "an answer acts once"
    );
}
