use flotilla_model::{BoatId, HookCommand, Point, Pose2, WinchCommand};
use flotilla_planning::{plan, Cell, ConvexPolygon, VisibilityGraph};

use super::*;
use crate::docking::{self, Stage};
use crate::state::{long_side_cells, Approach, Neighbour};

const BRIDGE: &str = include_str!("../../../../deploy/blueprints/bridge33.txt");

/// The bridge with every site filled but the last row (sites 30, 31, 32): the structure
/// to its north, the far ramp to its south.
fn last_row_open() -> (Machine, State) {
    let blueprint = Blueprint::parse(BRIDGE).unwrap();
    let plan = plan(&blueprint, SiteId(2)).unwrap();
    let mut state = State::new(&blueprint, SiteId(2), Point::new(2.7, 1.59), 33, &[]);
    for site in 0..30 {
        state.sites[site].state = SiteState::Filled {
            by: Holder::Boat(BoatId(site as u32)),
        };
        state.boats[site].state = BoatState::Docked { site: SiteId(site) };
    }
    (
        Machine::new(blueprint, &plan, MachineConfig::default()),
        state,
    )
}

impl Machine {
    /// REPLAN's planning of the free boats, its question answered in process.
    fn plan_free_boats(&self, state: &mut State, changes: &mut Vec<Change>, now: f64) {
        self.ask_trajectories(state, changes, now);
        answer_in_process(self, state, changes, now);
    }
}

/// The trajectory question waiting in `state` (if any) answered by the planner in process.
fn answer_in_process(machine: &Machine, state: &mut State, changes: &mut Vec<Change>, now: f64) {
    if let Some(query) = &state.asked {
        let answer = flotilla_trajectory_planner::answer(&query.request());
        for change in machine.answer_trajectories(state, &answer, now) {
            push(state, changes, change);
        }
    }
}

fn activate(machine: &Machine, state: &mut State) {
    let mut changes = Vec::new();
    machine.activate_open_sites(state, &mut changes);
}

fn assert_on_row_axis(machine: &Machine, state: &State, site: SiteId, approach: Approach) {
    let SiteState::Active {
        target,
        approach: active,
        ref neighbours,
        ..
    } = state.sites[site].state
    else {
        panic!("site {site} is not active: {:?}", state.sites[site].state);
    };
    assert_eq!(active, approach, "site {site}");
    let centre = state.sites[site].location;
    let standoff = docking::standoff_point(centre, approach, 0, &machine.config.docking);
    let out = approach.outward().x;
    for (what, p) in [("standoff", standoff), ("target", target)] {
        assert!(
            (p.y - centre.y).abs() < 1e-9,
            "site {site}: {what} {p:?} is off the row's axis"
        );
        assert!(
            (p.x - centre.x) * out > state.module.length,
            "site {site}: {what} {p:?} is not beyond the {approach:?} end"
        );
    }
    assert!((target.x - centre.x).abs() > (standoff.x - centre.x).abs());
    // One piece on each long side: the structure's north, the ramp's south.
    assert!(matches!(
        neighbours[..],
        [Neighbour::Boat(_), Neighbour::Fixed(_)]
    ));
}

#[test]
fn a_closing_site_is_approached_along_its_row_from_an_open_end_with_standoff_and_target_on_its_axis(
) {
    let (machine, mut state) = last_row_open();
    activate(&machine, &mut state);
    // Site 31 has open water past one empty site either way (east on the tie); site 32
    // lies in its lane, so it waits, and site 30 is not open before 31.
    assert_on_row_axis(&machine, &state, SiteId(31), Approach::FromEast);
    assert_eq!(state.sites[32].state, SiteState::Inactive);
    assert_eq!(state.sites[30].state, SiteState::Inactive);

    state.sites[31].state = SiteState::Filled {
        by: Holder::Boat(BoatId(31)),
    };
    activate(&machine, &mut state);
    // Now each end site has only one open end.
    assert_on_row_axis(&machine, &state, SiteId(30), Approach::FromWest);
    assert_on_row_axis(&machine, &state, SiteId(32), Approach::FromEast);
}

#[test]
fn water_enclosed_by_the_structure_is_not_reachable_however_wide() {
    let wall = |x0: f64, y0: f64, x1: f64, y1: f64| {
        ConvexPolygon::spanning(Point::new(x0, y0), Point::new(x1, y1)).unwrap()
    };
    // A 4 m square frame of 0.3 m walls around a basin a boat fits in.
    let frame = [
        wall(0.0, 0.0, 4.0, 0.3),
        wall(0.0, 3.7, 4.0, 4.0),
        wall(0.0, 0.0, 0.3, 4.0),
        wall(3.7, 0.0, 4.0, 4.0),
    ];
    let graph = VisibilityGraph::new(&frame, 0.3);
    let basin = Point::new(2.0, 2.0);
    assert!(graph.is_free(basin));
    assert!(!reachable(&graph, &frame, basin));
    assert!(reachable(&graph, &frame, Point::new(5.0, 2.0)));
    // Opened on one side, the basin is open water again.
    let opened = [frame[0].clone(), frame[1].clone(), frame[2].clone()];
    let graph = VisibilityGraph::new(&opened, 0.3);
    assert!(reachable(&graph, &opened, basin));
}

#[test]
fn a_site_beside_a_one_module_gap_is_docked_from_the_side_a_boat_can_reach() {
    // Site 4 (third row, west end): nothing to its north but a piece two rows up that
    // leaves no room to wait there, a one-module gap to its east with site 5 beyond, open
    // water to its west; every other site is filled (the two rows below link the gap's sides).
    let blueprint =
        Blueprint::parse("    [][]\n     [][]\n  []  [][]\n [][][][][]\n[][][][][][]").unwrap();
    let plan = plan(&blueprint, SiteId(9)).unwrap();
    let mut state = State::new(&blueprint, SiteId(9), Point::new(0.0, 0.6), 18, &[]);
    for site in (0..18).filter(|&s| s != 4) {
        state.sites[site].state = SiteState::Filled {
            by: Holder::Boat(BoatId(site as u32)),
        };
        state.boats[site].state = BoatState::Docked { site: SiteId(site) };
    }
    let machine = Machine::new(blueprint, &plan, MachineConfig::default());
    let preferred = machine.approaches(&state, SiteId(4));
    assert_eq!(
        preferred.first(),
        Some(&Approach::FromEast),
        "the gap counts as the nearer open end: {preferred:?}"
    );
    activate(&machine, &mut state);
    let SiteState::Active {
        target, approach, ..
    } = state.sites[4].state
    else {
        panic!("site 4 is not active: {:?}", state.sites[4].state);
    };
    let obstacles = state.obstacles();
    let graph = VisibilityGraph::new(&obstacles, machine.config.trajectory.boat_radius);
    assert_ne!(approach, Approach::FromEast, "no boat fits in the gap");
    assert!(
        reachable(&graph, &obstacles, target),
        "{approach:?} {target:?}"
    );
    let centre = state.sites[4].location;
    assert!(
        target.x < centre.x,
        "the target lies in the open water west: {target:?}"
    );
}

#[test]
fn a_site_whose_standoff_point_would_lie_on_the_ramp_slides_in_along_its_row() {
    let (machine, mut state) = last_row_open();
    for site in 24..30 {
        state.sites[site].state = SiteState::Inactive;
        state.boats[site].state = BoatState::Free { site: None };
    }
    // Row 9 has open water down to the ramp: docked from the south.
    assert_eq!(
        machine.approaches(&state, SiteId(26))[0],
        Approach::FromSouth
    );
    state.sites[26].state = SiteState::Filled {
        by: Holder::Boat(BoatId(26)),
    };
    // Site 29 below it is one row above the ramp: no room south of it to wait in.
    assert_eq!(
        machine.approaches(&state, SiteId(29))[0],
        Approach::FromEast
    );
}

#[test]
fn a_boat_backing_out_of_a_row_keeps_its_loops_out_only_over_passive_pieces() {
    let (machine, mut state) = last_row_open();
    let (site, boat) = (SiteId(29), BoatId(29));
    state.sites[site].state = SiteState::Active {
        target: Point::new(6.0, state.sites[site].location.y),
        approach: Approach::FromEast,
        neighbours: vec![Neighbour::Boat(BoatId(26))],
        docking: Some(boat),
    };
    let loops = |state: &mut State, attempt: u32| {
        state.boats[boat].state = BoatState::Docking {
            site,
            attempt,
            stage: Stage::Standoff,
            since_s: 0.0,
        };
        machine.mechanism_for(state, boat).winches
    };
    let closed = [WinchCommand::Close {
        tension: machine.config.docking.winch_tension,
    }; 2];
    let open = [WinchCommand::Extend; 2];
    // Below site 29 lie sites 31 and 32, here modules: hooks that let a loop slide off.
    for below in [31, 32] {
        state.sites[below].state = SiteState::Filled { by: Holder::Module };
    }
    assert_eq!(loops(&mut state, 0), closed, "sliding in, loops drawn in");
    assert_eq!(
        loops(&mut state, 1),
        open,
        "backing out over modules, loops out"
    );
    // A docked boat's hooks are driven and would keep a loop: drawn in.
    state.sites[32].state = SiteState::Filled {
        by: Holder::Boat(BoatId(32)),
    };
    assert_eq!(loops(&mut state, 1), closed);
}

#[test]
fn a_boat_in_transit_keeps_its_loops_drawn_in_until_it_waits_at_its_standoff_point() {
    let (machine, mut state) = last_row_open();
    let closed = [WinchCommand::Close {
        tension: machine.config.docking.winch_tension,
    }; 2];
    assert_eq!(
        machine.mechanism_for(&state, BoatId(31)).winches,
        closed,
        "free"
    );
    let site = SiteId(31);
    state.sites[site].state = SiteState::Active {
        target: Point::new(5.0, -1.0),
        approach: Approach::FromNorth,
        neighbours: vec![Neighbour::Fixed(4)],
        docking: Some(BoatId(31)),
    };
    let mut at = |stage: Stage| {
        state.boats[31].state = BoatState::Docking {
            site,
            attempt: 0,
            stage,
            since_s: 0.0,
        };
        machine.mechanism_for(&state, BoatId(31))
    };
    assert_eq!(at(Stage::Standoff).winches, closed, "on its way");
    let waiting = at(Stage::Stabilise);
    assert_eq!(
        waiting.winches,
        [WinchCommand::Extend; 2],
        "out for the ramp's hooks"
    );
    assert_eq!(waiting.hooks, [HookCommand::Sweep; 2]);
}

#[test]
fn a_free_boat_waiting_in_a_held_boats_clearance_backs_off_and_is_then_sent_to_an_open_site() {
    let (machine, mut state) = last_row_open();
    activate(&machine, &mut state);
    let SiteState::Active {
        target, approach, ..
    } = state.sites[31].state
    else {
        panic!("site 31 is not active");
    };
    // Two boats in line beyond the target, nearer each other than a held boat's clearance
    // reaches: the one nearer the target moves, the other holds beside it.
    let out = approach.outward();
    let at = |d: f64| Some(Pose2::new(target.x + d * out.x, target.y + d * out.y, 0.0));
    state.boats[30].pose = at(1.0);
    state.boats[31].pose = at(1.45);
    let mut changes = Vec::new();
    machine.plan_free_boats(&mut state, &mut changes, 0.0);
    assert_eq!(state.boats[30].state, BoatState::Free { site: None });
    let backed_off = state.boats[30]
        .plan
        .as_ref()
        .unwrap()
        .trajectory
        .last()
        .unwrap()
        .pose;
    assert!(
        distance(backed_off.position(), target) < 1.0,
        "backs off away from the held boat: {backed_off:?}"
    );

    state.boats[30].pose = Some(backed_off);
    machine.plan_free_boats(&mut state, &mut changes, 10.0);
    assert_eq!(
        state.boats[30].state,
        BoatState::Free {
            site: Some(SiteId(31))
        }
    );
    assert_eq!(state.boats[31].state, BoatState::Free { site: None });
}

#[test]
fn a_docking_boat_that_never_reaches_its_standoff_point_is_handed_back_to_the_planner() {
    let (machine, mut state) = last_row_open();
    activate(&machine, &mut state);
    let SiteState::Active { target, .. } = state.sites[31].state else {
        panic!("site 31 is not active");
    };
    for site in 0..30 {
        let at = state.sites[site].location;
        state.boats[site].pose = Some(Pose2::new(at.x, at.y, 0.0));
    }
    // Boat 30 began docking at 31, then lay pressed against the far side of the structure.
    state.boats[30].state = BoatState::Docking {
        site: SiteId(31),
        attempt: 0,
        stage: Stage::Standoff,
        since_s: 0.0,
    };
    if let SiteState::Active { docking, .. } = &mut state.sites[31].state {
        *docking = Some(BoatId(30));
    }
    state.boats[30].pose = Some(Pose2::new(target.x, target.y - 1.5, 0.0));
    let mut changes = Vec::new();
    let timeout = machine.config.docking.stage_timeout_s;
    assert!(machine.advance(&mut state, &mut changes, BoatId(30), timeout + 1.0));
    assert_eq!(
        state.boats[30].state,
        BoatState::Free {
            site: Some(SiteId(31))
        }
    );
    assert!(matches!(
        state.sites[31].state,
        SiteState::Active { docking: None, .. }
    ));
}

#[test]
fn a_docked_boat_lets_go_of_a_boat_backing_out_of_the_site_north_of_it_after_a_failed_attempt() {
    let blueprint = Blueprint::parse(BRIDGE).unwrap();
    let plan = plan(&blueprint, SiteId(2)).unwrap();
    let mut state = State::new(&blueprint, SiteId(2), Point::new(2.7, 1.59), 33, &[]);
    for site in 0..33 {
        state.sites[site].state = SiteState::Filled {
            by: Holder::Boat(BoatId(site as u32)),
        };
        state.boats[site].state = BoatState::Docked { site: SiteId(site) };
    }
    let failed = SiteId(28);
    state.sites[failed].state = SiteState::Active {
        target: state.sites[failed].location,
        approach: Approach::FromNorth,
        neighbours: Vec::new(),
        docking: Some(BoatId(28)),
    };
    let below: Vec<SiteId> = (0..33)
        .map(SiteId)
        .filter(|&s| {
            long_side_cells(&blueprint, s).any(|(c, north)| north && c == Cell::Site(failed))
        })
        .collect();
    assert!(!below.is_empty());
    let machine = Machine::new(blueprint, &plan, MachineConfig::default());
    let hooks = |state: &State, attempt: u32| {
        let mut state = state.clone();
        state.boats[failed.index()].state = BoatState::Docking {
            site: failed,
            attempt,
            stage: Stage::Standoff,
            since_s: 0.0,
        };
        below
            .iter()
            .map(|&s| {
                machine
                    .mechanism_for(&state, BoatId(s.index() as u32))
                    .hooks
            })
            .collect::<Vec<_>>()
    };
    for hooks in hooks(&state, 0) {
        assert_eq!(hooks, [HookCommand::Sweep; 2], "a boat coming in is caught");
    }
    for hooks in hooks(&state, 1) {
        // Brick rows: one hook faces the site, the other holds the next piece north.
        assert!(hooks.contains(&HookCommand::Retract), "{hooks:?}");
        assert!(hooks.contains(&HookCommand::Sweep), "{hooks:?}");
    }
}

#[test]
fn a_site_whose_parent_is_lost_closes_again_and_frees_the_boat_docking_there() {
    let (machine, mut state) = last_row_open();
    activate(&machine, &mut state);
    let docking_at = SiteId(31);
    let parent = machine.parents[docking_at][0];
    if let SiteState::Active { docking, .. } = &mut state.sites[docking_at].state {
        *docking = Some(BoatId(30));
    }
    state.boats[30].state = BoatState::Docking {
        site: docking_at,
        attempt: 0,
        stage: Stage::Approach,
        since_s: 0.0,
    };
    state.missing_since[parent] = Some(0.0);
    let mut changes = Vec::new();
    let freed =
        machine.lose_missing_sites(&mut state, &mut changes, machine.config.lost_after_s + 1.0);
    assert!(changes.contains(&Change::Lost {
        site: parent,
        holder: Holder::Boat(BoatId(parent.index() as u32)),
    }));
    assert_eq!(state.sites[docking_at].state, SiteState::Inactive);
    assert_eq!(state.boats[30].state, BoatState::Free { site: None });
    assert!(freed.contains(&BoatId(30)) && freed.contains(&BoatId(parent.index() as u32)));
}

/// `text` planned from `seed` at `seed_location`, its first `filled` sites filled by boats 0,
/// 1, ... (all docked), and every boat a home.
fn in_phases(text: &str, seed: usize, seed_location: Point, filled: usize) -> (Machine, State) {
    let blueprint = Blueprint::parse(text).unwrap();
    let seed = SiteId(seed);
    let plan = plan(&blueprint, seed).unwrap();
    let homes: Vec<Pose2> = (0..filled)
        .map(|b| Pose2::new(-5.0, b as f64 * 0.4, 0.0))
        .collect();
    let mut state = State::new(&blueprint, seed, seed_location, filled as u32, &homes);
    for site in 0..filled {
        state.sites[site].state = SiteState::Filled {
            by: Holder::Boat(BoatId(site as u32)),
        };
        state.boats[site].state = BoatState::Docked { site: SiteId(site) };
    }
    (
        Machine::new(blueprint, &plan, MachineConfig::default()),
        state,
    )
}

/// The bridge of 33 with its first `filled` sites filled by boats 0, 1, ..., all docked.
fn bridge_in_phases(filled: usize) -> (Machine, State) {
    in_phases(BRIDGE, 2, Point::new(2.7, 1.59), filled)
}

/// How far `site` lies from the nearest fixed piece.
fn from_ramps(state: &State, site: usize) -> f64 {
    let at = state.sites[site].location;
    state
        .fixed
        .iter()
        .map(|f| distance(*f, at))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn a_phase_ends_by_recycling_only_as_many_boats_as_sites_remain_nearest_a_ramp_first() {
    let (machine, mut state) = bridge_in_phases(30);
    let recycled = machine.recycle_if_phase_is_over(&mut state, &mut Vec::new());
    assert_eq!(recycled.len(), 3, "three sites remain: {recycled:?}");
    let farthest_recycled = recycled
        .iter()
        .map(|&b| from_ramps(&state, b.index()))
        .fold(0.0, f64::max);
    let nearest_kept = (0..30)
        .filter(|b| !recycled.contains(&BoatId(*b as u32)))
        .map(|b| from_ramps(&state, b))
        .fold(f64::INFINITY, f64::min);
    assert!(farthest_recycled <= nearest_kept + 1e-9);
}

#[test]
fn a_structure_on_ramps_keeps_a_boat_per_four_filled_sites_docked_the_farthest_from_them() {
    let (machine, mut state) = bridge_in_phases(8);
    let recycled = machine.recycle_if_phase_is_over(&mut state, &mut Vec::new());
    // 25 sites open, but 2 of the 8 boats stay to hold the 8 filled.
    assert_eq!(recycled.len(), 6, "{recycled:?}");
    let nearest_kept = (0..8)
        .filter(|b| !recycled.contains(&BoatId(*b as u32)))
        .map(|b| from_ramps(&state, b))
        .fold(f64::INFINITY, f64::min);
    assert!(recycled
        .iter()
        .all(|&b| from_ramps(&state, b.index()) <= nearest_kept + 1e-9));
}

/// An island of 40 sites with its first `filled` filled by boats 0, 1, ... (all docked),
/// the seed at site 0, and every boat a home.
fn island_in_phases(filled: usize) -> (Machine, State) {
    let text = include_str!("../../../../deploy/blueprints/rectangle5x8.txt");
    in_phases(text, 0, Point::new(0.0, 0.6), filled)
}

#[test]
fn an_island_keeps_a_boat_per_four_filled_sites_docked_to_hold_it_outermost_and_the_seed() {
    let (machine, mut state) = island_in_phases(20);
    let recycled = machine.recycle_if_phase_is_over(&mut state, &mut Vec::new());
    // 20 sites remain, but 5 of the 20 boats stay to hold the 20 filled.
    assert_eq!(recycled.len(), 15, "{recycled:?}");
    assert!(!recycled.contains(&BoatId(0)), "the seed boat stays");
    let seed_at = state.sites[0].location;
    let from_seed = |boat: BoatId| distance(seed_at, state.sites[boat.index()].location);
    let farthest_recycled = recycled.iter().map(|&b| from_seed(b)).fold(0.0, f64::max);
    let nearest_kept = (1..20)
        .map(BoatId)
        .filter(|b| !recycled.contains(b))
        .map(from_seed)
        .fold(f64::INFINITY, f64::min);
    assert!(farthest_recycled <= nearest_kept + 1e-9);
}

#[test]
fn a_filled_site_whose_module_is_sensed_off_it_is_displaced_until_it_is_back_in_place() {
    let (machine, mut state) = island_in_phases(6);
    let at = |state: &State, site: usize| {
        let p = state.sites[site].location;
        Some(Pose2::new(p.x, p.y, 0.0))
    };
    for boat in 0..6 {
        state.boats[boat].pose = at(&state, boat);
    }
    assert!(machine.displaced(&state).is_empty());
    state.boats[3].pose = at(&state, 3).map(|p| Pose2::new(p.x + 0.08, p.y, 0.0));
    let displaced = machine.displaced(&state);
    assert_eq!(displaced.len(), 1, "{displaced:?}");
    assert_eq!(displaced[0].0, 3);
    assert!((displaced[0].1 - 0.08).abs() < 1e-9);
    // Unseen is not in place either.
    state.boats[3].pose = None;
    assert_eq!(machine.displaced(&state)[0].0, 3);
}

#[test]
fn a_fleet_too_small_to_hold_its_island_still_recycles_one_boat() {
    let (machine, mut state) = island_in_phases(2);
    for site in 2..12 {
        state.sites[site].state = SiteState::Filled { by: Holder::Module };
    }
    let recycled = machine.recycle_if_phase_is_over(&mut state, &mut Vec::new());
    assert_eq!(recycled, vec![BoatId(1)]);
}

#[test]
fn a_free_boat_inside_the_structures_clearance_backs_off_to_free_water() {
    let (machine, mut state) = last_row_open();
    activate(&machine, &mut state);
    // Boat 30 drifted up to the last filled row, half a module below site 27's centre.
    let docked = state.sites[27].location;
    state.boats[30].pose = Some(Pose2::new(docked.x, docked.y - 0.3, 0.0));
    let mut changes = Vec::new();
    machine.plan_free_boats(&mut state, &mut changes, 0.0);
    let plan = state.boats[30]
        .plan
        .as_ref()
        .expect("boat 30 is given a plan");
    let end = plan.trajectory.last().expect("a trajectory").pose;
    let structure = VisibilityGraph::new(&state.obstacles(), machine.config.trajectory.boat_radius);
    assert!(
        structure.is_free(Point::new(end.x, end.y)),
        "ends at {end:?}"
    );
    assert!(
        end.y < docked.y - 0.3,
        "backs off away from the structure: {end:?}"
    );
}

#[test]
fn an_open_sites_target_left_inside_a_newly_docked_pieces_clearance_is_chosen_again() {
    let (machine, mut state) = last_row_open();
    // Where its target lay before site 27, in the row above, was filled.
    let row = state.sites[31].location;
    let blocked = Point::new(row.x - 0.9, row.y);
    state.sites[31].state = SiteState::Active {
        target: blocked,
        approach: Approach::FromWest,
        neighbours: vec![Neighbour::Boat(BoatId(26)), Neighbour::Fixed(3)],
        docking: None,
    };
    let radius = machine.config.trajectory.boat_radius;
    let structure = VisibilityGraph::new(&state.obstacles(), radius);
    assert!(
        !structure.is_free(blocked),
        "site 27's boat covers the old target"
    );
    state.boats[31].pose = Some(Pose2::new(-5.0, -1.0, 0.0));
    let mut changes = Vec::new();
    machine.plan_free_boats(&mut state, &mut changes, 0.0);
    let SiteState::Active { target, .. } = state.sites[31].state else {
        panic!("site 31 is still open");
    };
    assert!(structure.is_free(target), "{target:?}");
    assert!(
        (target.y - row.y).abs() < 1e-9,
        "still on the row's axis: {target:?}"
    );
    assert_eq!(
        state.boats[31].state,
        BoatState::Free {
            site: Some(SiteId(31))
        }
    );
}

#[test]
fn a_trajectory_answer_naming_goals_or_paths_the_question_does_not_have_holds_the_boats_not_a_panic(
) {
    use flotilla_messages::planner::{PlanePoint, PlannedPath, TimedPlanePoint, TrajectoryAnswer};

    let (machine, mut state) = last_row_open();
    activate(&machine, &mut state);
    let here = Pose2::new(-3.0, -2.0, 0.0);
    state.boats[30].pose = Some(here);
    let mut changes = Vec::new();
    machine.ask_trajectories(&mut state, &mut changes, 0.0);
    let query = state.asked.clone().expect("a question for the free boat");
    assert_eq!(query.planned.len(), 1);
    let path = |goal| PlannedPath {
        goal,
        waypoints: vec![TimedPlanePoint {
            t_s: 1.0,
            point: PlanePoint { x: 0.0, y: 0.0 },
        }],
    };
    // A goal far past the question's, more goals used than it had, and paths for starts it
    // never asked about.
    let answer = TrajectoryAnswer {
        id: query.id,
        goals_used: u32::MAX,
        paths: vec![path(Some(999)), path(Some(0)), path(None)],
        problem: None,
    };
    let changes = machine.answer_trajectories(&state, &answer, 1.0);
    assert!(changes.contains(&Change::TrajectoriesAnswered { id: query.id }));
    for change in &changes {
        push(&mut state, &mut Vec::new(), change.clone());
    }
    assert_eq!(state.boats[30].state, BoatState::Free { site: None });
    let plan = state.boats[30]
        .plan
        .as_ref()
        .expect("boat 30 holds station");
    let end = plan.trajectory.last().expect("a waypoint").pose;
    assert!((end.x - here.x).abs() < 1e-9 && (end.y - here.y).abs() < 1e-9);
    assert_eq!(state.asked, None);
}
