//! The coordinator's event-based state machine (paper VI-A-2, Figs. 9 and 10).
//!
//! [`Machine::step`] takes the state with fresh poses at one instant and returns the changes to
//! journal: boats reaching their targets enter docking, the docking routine advances, docked
//! boats fill their sites. Whenever anything changed, REPLAN follows: sites whose plan parents
//! are all filled become active with an approach side, a target point and the neighbours to
//! join (boats, passive modules or fixed pieces); free boats, obstacles and targets go to the
//! trajectory planner; every boat whose trajectory or docking mechanism changed gets a new plan.
//!
//! A closing site, with pieces on both long sides, is entered along its row from an open end.
//! Two sites are never active at once where one lies in the other's approach lane.
//!
//! With fewer boats than sites the assembly runs in phases (paper VIII-3): once every boat is
//! docked and sites remain, each (but an island's seed boat, which holds it on station) is
//! replaced by a passive module and returns home, where it is free again.
//!
//! The world is the truth: a filled site whose module the cameras have not seen in place for
//! `lost_after_s` is lost (journaled, counted) and opens again to be refilled.

mod diagnosis;

use flotilla_messages::fleet::BoatPlan;
use flotilla_model::{HookCommand, MechanismCommand, Pose2, Waypoint, WinchCommand};
use flotilla_planning::{
    plan_trajectories, Blueprint, Cell, ConvexPolygon, Plan, Point, SiteId, TrajectoryParams,
    VisibilityGraph,
};
use serde::{Deserialize, Serialize};

use crate::docking::{self, DockView, DockingConfig, Next, Stage};
use crate::state::{
    long_side_cells, Approach, BoatState, Change, Holder, Neighbour, SiteState, State,
};

/// A boat by id, and where it is.
type BoatAt = (u32, Point);

/// A returning boat seen this close to its home is free again.
pub const HOME_TOLERANCE_M: f64 = 0.15;
/// A returning boat this far from its site has been swapped for a module by the pool.
const SWAPPED_M: f64 = 0.5;
/// A boat waiting at a standoff point keeps this far from every piece.
const STANDOFF_CLEARANCE_M: f64 = 0.02;
/// A target point from which a boat cannot see its standoff point is searched along the
/// standoff point's line in these steps, up to `ROW_TARGET_SEARCH_M` each way.
const STANDOFF_LINE_STEP_M: f64 = 0.1;
/// A closing site's target point is searched outwards along the row's axis in these steps...
const ROW_TARGET_STEP_M: f64 = 0.05;
/// ...at most this far beyond the first candidate.
const ROW_TARGET_SEARCH_M: f64 = 2.0;
/// A free boat inside the clearance of the structure or of a held boat backs off to the nearest
/// free point, searched in rings this far apart...
const ESCAPE_STEP_M: f64 = 0.05;
/// ...out to this far (about a module's length and a boat's clearance).
const ESCAPE_REACH_M: f64 = 1.0;
/// How far beyond the structure's corner a point counts as open water: more than any boat
/// radius the obstacles are inflated by.
const OPEN_WATER_MARGIN_M: f64 = 2.0;

/// Everything the machine can be tuned with (a TOML file; missing keys take the defaults).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MachineConfig {
    /// The docking routine's tolerances, times and spiral.
    pub docking: DockingConfig,
    /// The trajectory planner's parameters.
    pub trajectory: TrajectoryParams,
    /// Target candidates sit this far east or west of the site centre...
    pub target_dx_m: f64,
    /// ...and this far north or south of it.
    pub target_dy_m: f64,
    /// When sites wait for boats and nothing changes, REPLAN again after this long.
    pub idle_replan_s: f64,
    /// A filled site whose module is sensed no nearer than `lost_beyond_m`...
    pub lost_beyond_m: f64,
    /// ...for this long is lost: open again, to be refilled.
    pub lost_after_s: f64,
    /// An island floats free: at the end of a phase, at least one boat per this many filled
    /// sites stays docked to hold it on station (one boat cannot hold a large raft).
    pub sites_per_holding_boat: usize,
}

impl Default for MachineConfig {
    fn default() -> Self {
        MachineConfig {
            docking: DockingConfig::default(),
            trajectory: TrajectoryParams::default(),
            target_dx_m: 0.3,
            target_dy_m: 0.55,
            idle_replan_s: 5.0,
            lost_beyond_m: 0.3,
            lost_after_s: 5.0,
            sites_per_holding_boat: 4,
        }
    }
}

/// The state machine of one assembly: the blueprint, its plan and the configuration.
pub struct Machine {
    blueprint: Blueprint,
    /// The plan's seed site: an island's boat there is never recycled.
    seed: SiteId,
    parents: Vec<Vec<SiteId>>,
    config: MachineConfig,
}

impl Machine {
    /// The machine for `blueprint` and its assembly `plan`, tuned with `config`.
    pub fn new(blueprint: Blueprint, plan: &Plan, config: MachineConfig) -> Machine {
        let mut parents = vec![Vec::new(); blueprint.sites().len()];
        for &[parent, child] in &plan.edges {
            if let Some(p) = parents.get_mut(child) {
                p.push(parent);
            }
        }
        Machine {
            blueprint,
            seed: plan.seed,
            parents,
            config,
        }
    }

    /// What the machine was tuned with.
    pub fn config(&self) -> &MachineConfig {
        &self.config
    }

    /// The first changes of an assembly: `seed_boat` (if any) registered docked at the seed
    /// site, the sites that are open then activated (without a seed boat: the seed, whose
    /// neighbours are fixed pieces) and the first REPLAN.
    pub fn genesis(
        &self,
        state: &State,
        seed: SiteId,
        seed_boat: Option<u32>,
        time_s: f64,
    ) -> Vec<Change> {
        let mut changes = Vec::new();
        let mut next = state.clone();
        if let Some(boat) = seed_boat {
            push(
                &mut next,
                &mut changes,
                Change::Boat {
                    boat,
                    state: BoatState::Docked { site: seed },
                },
            );
            push(
                &mut next,
                &mut changes,
                Change::Site {
                    site: seed,
                    state: SiteState::Filled {
                        by: Holder::Boat(boat),
                    },
                },
            );
        }
        self.activate_open_sites(&mut next, &mut changes);
        let moved: Vec<u32> = seed_boat.into_iter().collect();
        self.replan(&mut next, &mut changes, time_s, &moved);
        changes
    }

    /// One event at `time_s` (poses already in `state`). `force_replan` re-plans every boat, as
    /// after a restart.
    pub fn step(&self, state: &State, time_s: f64, force_replan: bool) -> Vec<Change> {
        let mut next = state.clone();
        let mut changes = Vec::new();
        let mut moved = self.lose_missing_sites(&mut next, &mut changes, time_s);
        if !moved.is_empty() || changes.iter().any(|c| matches!(c, Change::Lost { .. })) {
            self.activate_open_sites(&mut next, &mut changes);
        }
        for boat in 0..next.boats.len() as u32 {
            if self.advance(&mut next, &mut changes, boat, time_s) {
                moved.push(boat);
            }
        }
        moved.extend(self.recycle_if_phase_is_over(&mut next, &mut changes));
        let waiting = self.needs_replan(&next, time_s);
        if force_replan {
            moved = (0..next.boats.len() as u32).collect();
        }
        if !changes.is_empty() || force_replan || waiting {
            self.replan(&mut next, &mut changes, time_s, &moved);
        }
        changes
    }

    /// The world over the journal: every filled site whose module has been missing from it for
    /// `lost_after_s` is lost. Returns the boats that held one, now free.
    fn lose_missing_sites(
        &self,
        next: &mut State,
        changes: &mut Vec<Change>,
        now: f64,
    ) -> Vec<u32> {
        let mut freed = Vec::new();
        let mut lost_any = false;
        for site in 0..next.sites.len() {
            let SiteState::Filled { by: holder } = next.sites[site].state else {
                continue;
            };
            let missing = next.missing_since.get(site).copied().flatten();
            if !missing.is_some_and(|since| now - since >= self.config.lost_after_s) {
                continue;
            }
            tracing::warn!(target: "flotilla::coordinator", site, ?holder, time_s = now, "site lost: its module is no longer sensed in place");
            push(next, changes, Change::Lost { site, holder });
            lost_any = true;
            if let Holder::Boat(boat) = holder {
                freed.push(boat);
            }
        }
        if lost_any {
            freed.extend(self.close_orphaned_sites(next, changes));
        }
        freed
    }

    /// Active sites that a loss left with a parent open close again, and a boat docking at one
    /// is free: its neighbour may be the piece that is gone, and it would wait on it for good.
    /// Returns the boats freed.
    fn close_orphaned_sites(&self, next: &mut State, changes: &mut Vec<Change>) -> Vec<u32> {
        let mut freed = Vec::new();
        for site in 0..next.sites.len() {
            let SiteState::Active { docking, .. } = next.sites[site].state else {
                continue;
            };
            if self.parents[site].iter().all(|&p| next.is_filled(p)) {
                continue;
            }
            tracing::info!(target: "flotilla::coordinator", site, ?docking, "site closed again: a site it depends on was lost");
            let state = SiteState::Inactive;
            push(next, changes, Change::Site { site, state });
            if let Some(boat) = docking {
                let state = BoatState::Free { site: None };
                push(next, changes, Change::Boat { boat, state });
                freed.push(boat);
            }
        }
        freed
    }

    /// The active `site` no longer has a boat docking there.
    fn release_docking(&self, next: &mut State, changes: &mut Vec<Change>, site: SiteId) {
        if let SiteState::Active {
            target,
            approach,
            neighbours,
            docking: Some(_),
        } = next.sites[site].state.clone()
        {
            let state = SiteState::Active {
                target,
                approach,
                neighbours,
                docking: None,
            };
            push(next, changes, Change::Site { site, state });
        }
    }

    /// Advances one boat's state; true if it changed.
    fn advance(&self, next: &mut State, changes: &mut Vec<Change>, boat: u32, now: f64) -> bool {
        let Some(b) = next.boats.get(boat as usize) else {
            return false;
        };
        let Some(pose) = b.pose else { return false };
        match b.state.clone() {
            BoatState::Free { site: Some(site) } => {
                let SiteState::Active {
                    target,
                    approach,
                    neighbours,
                    docking: None,
                } = next.sites[site].state.clone()
                else {
                    return false;
                };
                if distance(pose, target) > self.config.docking.arrival_tolerance_m {
                    return false;
                }
                let docking = BoatState::Docking {
                    site,
                    attempt: 0,
                    stage: Stage::Standoff,
                    since_s: now,
                };
                push(
                    next,
                    changes,
                    Change::Boat {
                        boat,
                        state: docking,
                    },
                );
                let active = SiteState::Active {
                    target,
                    approach,
                    neighbours,
                    docking: Some(boat),
                };
                push(
                    next,
                    changes,
                    Change::Site {
                        site,
                        state: active,
                    },
                );
                true
            }
            BoatState::Docking {
                site,
                attempt,
                stage,
                since_s,
            } => {
                let Some(view) = self.dock_view(next, site, attempt, pose) else {
                    return false;
                };
                let decision = docking::decide(stage, now - since_s, &view, &self.config.docking);
                if let Some(success) = decision.judged {
                    push(
                        next,
                        changes,
                        Change::Judged {
                            boat,
                            site,
                            success,
                        },
                    );
                }
                let state = match decision.next {
                    Next::Stay => return decision.judged.is_some(),
                    Next::Enter(stage) => BoatState::Docking {
                        site,
                        attempt,
                        stage,
                        since_s: now,
                    },
                    // A boat that never reached its standoff point lies where a straight line
                    // does not lead there (behind the structure, pressed against it): the
                    // trajectory planner takes it round to the site's target again.
                    Next::Retry if stage == Stage::Standoff => {
                        self.release_docking(next, changes, site);
                        BoatState::Free { site: Some(site) }
                    }
                    Next::Retry => BoatState::Docking {
                        site,
                        attempt: attempt + 1,
                        stage: Stage::Standoff,
                        since_s: now,
                    },
                    Next::Docked => {
                        push(
                            next,
                            changes,
                            Change::Site {
                                site,
                                state: SiteState::Filled {
                                    by: Holder::Boat(boat),
                                },
                            },
                        );
                        BoatState::Docked { site }
                    }
                };
                push(next, changes, Change::Boat { boat, state });
                if decision.next == Next::Docked {
                    self.activate_open_sites(next, changes);
                }
                true
            }
            BoatState::Returning { site, home } => {
                // Seen home, or seen far from its site: the pool has put it back (its plan then
                // pulls it towards the site until this REPLAN frees it).
                let home_reached = (pose.x - home.x).hypot(pose.y - home.y) <= HOME_TOLERANCE_M;
                if !home_reached && distance(pose, next.sites[site].location) < SWAPPED_M {
                    return false;
                }
                let free = BoatState::Free { site: None };
                push(next, changes, Change::Boat { boat, state: free });
                true
            }
            BoatState::Free { site: None } | BoatState::Docked { .. } => false,
        }
    }

    /// The end of a phase: when every boat is docked and sites remain, as many docked boats as
    /// there are open sites (never an island's seed boat) are replaced by passive modules and
    /// sent home, and the open sites' neighbour lists name the modules instead. Returns the
    /// recycled boats.
    fn recycle_if_phase_is_over(&self, next: &mut State, changes: &mut Vec<Change>) -> Vec<u32> {
        let docked: Vec<(u32, SiteId)> = next
            .boats
            .iter()
            .enumerate()
            .filter_map(|(b, boat)| match boat.state {
                BoatState::Docked { site } => Some((b as u32, site)),
                _ => None,
            })
            .collect();
        if docked.is_empty() || docked.len() < next.boats.len() || next.is_complete() {
            return Vec::new();
        }
        if next.boats.iter().any(|b| b.home.is_none()) {
            tracing::warn!(target: "flotilla::coordinator", "every boat is docked but not every boat has a home to return to; the assembly cannot go on");
            return Vec::new();
        }
        // An island floats free: the boat on its seed site stays, holding it on station.
        let island = next.fixed.is_empty();
        let mut recycled: Vec<(u32, SiteId)> = docked
            .into_iter()
            .filter(|&(_, site)| !(island && site == self.seed))
            .collect();
        // Only as many as the open sites need, innermost first, and an island keeps one boat
        // per `sites_per_holding_boat` filled sites: the boats left docked hold the structure
        // on station against the pool's currents, where passive modules and one seed boat
        // let a large island drift off its sites.
        let open = next
            .sites
            .iter()
            .filter(|s| !matches!(s.state, SiteState::Filled { .. }))
            .count();
        let holders = if island {
            let filled = next.sites.len() - open;
            filled.div_ceil(self.config.sites_per_holding_boat.max(1))
        } else {
            0
        };
        // Never none while one could go: a fleet too small to hold the island still goes on.
        let recyclable = (recycled.len() + usize::from(island))
            .saturating_sub(holders)
            .max(1);
        let seed_at = next.sites[self.seed].location;
        let from_seed = |site: SiteId| {
            let at = next.sites[site].location;
            (at.x - seed_at.x).hypot(at.y - seed_at.y)
        };
        recycled.sort_by(|a, b| {
            from_seed(a.1)
                .total_cmp(&from_seed(b.1))
                .then(a.0.cmp(&b.0))
        });
        recycled.truncate(open.min(recyclable));
        if recycled.is_empty() {
            tracing::warn!(target: "flotilla::coordinator", "every boat is docked and only the seed boat could be recycled; the assembly cannot go on");
            return Vec::new();
        }
        for &(boat, site) in &recycled {
            push(next, changes, Change::Recycled { boat, site });
        }
        let module_of = |n: Neighbour| match n {
            Neighbour::Boat(boat) => recycled
                .iter()
                .find(|&&(b, _)| b == boat)
                .map_or(n, |&(_, site)| Neighbour::Module(site)),
            other => other,
        };
        for site in 0..next.sites.len() {
            let SiteState::Active {
                target,
                approach,
                neighbours,
                docking,
            } = next.sites[site].state.clone()
            else {
                continue;
            };
            let renamed: Vec<Neighbour> = neighbours.iter().map(|&n| module_of(n)).collect();
            if renamed != neighbours {
                let state = SiteState::Active {
                    target,
                    approach,
                    neighbours: renamed,
                    docking,
                };
                push(next, changes, Change::Site { site, state });
            }
        }
        recycled.into_iter().map(|(boat, _)| boat).collect()
    }

    fn dock_view(
        &self,
        state: &State,
        site: SiteId,
        attempt: u32,
        pose: Pose2,
    ) -> Option<DockView> {
        let SiteState::Active {
            neighbours,
            approach,
            ..
        } = &state.sites[site].state
        else {
            return None;
        };
        let centroid = state.sites[site].location;
        let mut views = Vec::new();
        for &n in neighbours {
            let (there, pose) = state.neighbour_pose(n)?;
            views.push((pose, Point::new(there.x - centroid.x, there.y - centroid.y)));
        }
        Some(DockView {
            pose,
            centroid,
            standoff: docking::standoff_point(centroid, *approach, attempt, &self.config.docking),
            neighbours: views,
        })
    }

    /// The sides `site` could be docked from, best first: across the free long side (from the
    /// south if pieces are on the north side only; north, then south, with neither), then
    /// along the row from its open ends (fewest empty sites to cross first, east on a tie);
    /// an across side where a boat could not wait at the standoff point (a piece in the way,
    /// as beside a ramp) comes after the ends.
    fn approaches(&self, state: &State, site: SiteId) -> Vec<Approach> {
        let filled = |cell: Cell| state.neighbour_at(cell).is_some();
        let north = self.blueprint.north(site).any(filled);
        let south = self.blueprint.south(site).any(filled);
        let across: &[Approach] = match (north, south) {
            (true, true) => &[],
            (true, false) => &[Approach::FromSouth],
            (false, true) => &[Approach::FromNorth],
            (false, false) => &[Approach::FromNorth, Approach::FromSouth],
        };
        let (clear, waitless): (Vec<Approach>, Vec<Approach>) = across
            .iter()
            .partition(|&&a| self.standoff_clear(state, site, a));
        let mut order = clear;
        order.extend(self.open_ends(state, site));
        order.extend(waitless);
        if order.is_empty() {
            tracing::warn!(target: "flotilla::coordinator", site, "closing site with no open end; approaching from the south");
            order.push(Approach::FromSouth);
        }
        order
    }

    /// The approach to dock `site` from and its target point: the first of
    /// [`Machine::approaches`] whose target a boat can reach from open water (a side facing an
    /// enclosed basin or a one-module gap has none), else the first with its target as it is.
    fn approach_and_target(
        &self,
        state: &State,
        site: SiteId,
        graph: &VisibilityGraph,
        obstacles: &[ConvexPolygon],
    ) -> (Approach, Point) {
        let mut first = None;
        for approach in self.approaches(state, site) {
            let target = self.target_for(state, site, approach, graph, obstacles);
            if reachable(graph, obstacles, target) {
                return (approach, target);
            }
            first.get_or_insert((approach, target));
        }
        first.unwrap_or((Approach::FromSouth, state.sites[site].location))
    }

    /// Whether a boat at the nominal standoff point of `site` from `approach` keeps clear of
    /// every piece and docking boat.
    fn standoff_clear(&self, state: &State, site: SiteId, approach: Approach) -> bool {
        let centroid = state.sites[site].location;
        let p = docking::standoff_point(centroid, approach, 0, &self.config.docking);
        let (length, width) = (state.module.length, state.module.width);
        state.occupied().iter().all(|q| {
            (q.x - p.x).abs() >= length + STANDOFF_CLEARANCE_M
                || (q.y - p.y).abs() >= width + STANDOFF_CLEARANCE_M
        })
    }

    /// The ends of `site`'s row that reach open water, nearest first (fewest empty sites to
    /// cross before the row ends); east on a tie.
    fn open_ends(&self, state: &State, site: SiteId) -> Vec<Approach> {
        let mut ends: Vec<(usize, Approach)> = [Approach::FromEast, Approach::FromWest]
            .into_iter()
            .filter_map(|approach| {
                let (sites, open) = self.along_row(state, site, approach);
                open.then_some((sites.len(), approach))
            })
            .collect();
        // A stable sort keeps east first on a tie.
        ends.sort_by_key(|&(crossed, _)| crossed);
        ends.into_iter().map(|(_, approach)| approach).collect()
    }

    /// Walking `site`'s row towards the end an along-row `approach` comes from: the empty sites
    /// passed, and whether the walk reaches open water (rather than a filled site or a fixed
    /// piece).
    fn along_row(&self, state: &State, site: SiteId, approach: Approach) -> (Vec<SiteId>, bool) {
        let towards = |site: SiteId| {
            let (west, east) = self.blueprint.ends(site);
            if approach == Approach::FromWest {
                west
            } else {
                east
            }
        };
        let mut crossed = Vec::new();
        let mut cell = towards(site);
        loop {
            match cell {
                None => return (crossed, true),
                Some(Cell::Site(s)) if !state.is_filled(s) && !crossed.contains(&s) => {
                    crossed.push(s);
                    cell = towards(s);
                }
                Some(_) => return (crossed, false),
            }
        }
    }

    /// The empty sites a boat docking into `site` from `approach` passes through: the sites
    /// across the approach side, or along the row up to its open end.
    fn lane(&self, state: &State, site: SiteId, approach: Approach) -> Vec<SiteId> {
        let across: Vec<Cell> = match approach {
            Approach::FromSouth => self.blueprint.south(site).collect(),
            Approach::FromNorth => self.blueprint.north(site).collect(),
            Approach::FromWest | Approach::FromEast => {
                return self.along_row(state, site, approach).0
            }
        };
        across
            .into_iter()
            .filter_map(|c| match c {
                Cell::Site(s) => Some(s),
                Cell::Fixed(_) => None,
            })
            .collect()
    }

    /// The pieces a boat docking into `site` from `approach` joins: along a row the first on
    /// each long side (north first), otherwise up to two on the long sides.
    fn neighbours_for(&self, state: &State, site: SiteId, approach: Approach) -> Vec<Neighbour> {
        let on = |north: bool| {
            long_side_cells(&self.blueprint, site)
                .filter(move |&(_, is_north)| is_north == north)
                .filter_map(|(cell, _)| state.neighbour_at(cell))
        };
        if approach.along_row() {
            on(true).take(1).chain(on(false).take(1)).collect()
        } else {
            on(true).chain(on(false)).take(2).collect()
        }
    }

    /// Inactive sites whose plan parents are all filled become active, unless an active site
    /// lies in their approach lane or they lie in an active site's.
    fn activate_open_sites(&self, next: &mut State, changes: &mut Vec<Change>) {
        let obstacles = next.obstacles();
        let graph = VisibilityGraph::new(&obstacles, self.config.trajectory.boat_radius);
        for site in 0..next.sites.len() {
            let open = next.sites[site].state == SiteState::Inactive
                && self.parents[site].iter().all(|&p| next.is_filled(p));
            if !open {
                continue;
            }
            let (approach, target) = self.approach_and_target(next, site, &graph, &obstacles);
            let lane = self.lane(next, site, approach);
            let crossing = next
                .sites
                .iter()
                .enumerate()
                .any(|(other, s)| match s.state {
                    SiteState::Active { approach: a, .. } => {
                        lane.contains(&other) || self.lane(next, other, a).contains(&site)
                    }
                    _ => false,
                });
            if crossing {
                continue;
            }
            let neighbours = self.neighbours_for(next, site, approach);
            push(
                next,
                changes,
                Change::Site {
                    site,
                    state: SiteState::Active {
                        target,
                        approach,
                        neighbours,
                        docking: None,
                    },
                },
            );
        }
    }

    /// Along a row: the first point on the row's axis beyond the standoff point that a boat can
    /// reach, short of any piece in the row. Otherwise a point a boat can reach and drive
    /// straight to the standoff point from: first of the two candidates on the approach side
    /// (the end facing away from the middle of the structure first), preferring one that keeps
    /// the safety distance from the other active sites' targets; then along the standoff
    /// point's line (a channel beside a ramp is entered from its end); then the far side.
    fn target_for(
        &self,
        state: &State,
        site: SiteId,
        approach: Approach,
        graph: &VisibilityGraph,
        obstacles: &[ConvexPolygon],
    ) -> Point {
        let c = state.sites[site].location;
        let out = approach.outward();
        if approach.along_row() {
            let first = self.config.docking.row_standoff_distance_m + self.config.target_dx_m;
            let at = |d: f64| Point::new(c.x + out.x * d, c.y);
            let steps = (ROW_TARGET_SEARCH_M / ROW_TARGET_STEP_M) as usize;
            return (0..=steps)
                .map(|k| at(first + k as f64 * ROW_TARGET_STEP_M))
                .take_while(|&p| !obstacles.iter().any(|o| o.blocks(c, p)))
                .find(|&p| graph.is_free(p))
                .unwrap_or_else(|| at(first));
        }
        let middle =
            state.sites.iter().map(|s| s.location.x).sum::<f64>() / state.sites.len().max(1) as f64;
        let outward = if c.x < middle { -1.0 } else { 1.0 };
        let (dx, dy) = (
            outward * self.config.target_dx_m,
            out.y * self.config.target_dy_m,
        );
        let candidates = [
            Point::new(c.x + dx, c.y + dy),
            Point::new(c.x - dx, c.y + dy),
            Point::new(c.x + dx, c.y - dy),
            Point::new(c.x - dx, c.y - dy),
        ];
        // From the target the boat drives straight to the standoff point: that line must keep
        // half a module's width off every piece.
        let standoff = docking::standoff_point(c, approach, 0, &self.config.docking);
        let corridor: Vec<ConvexPolygon> = obstacles
            .iter()
            .map(|o| o.inflate(state.module.width / 2.0 + STANDOFF_CLEARANCE_M / 2.0))
            .collect();
        let reaches =
            |p: Point| graph.is_free(p) && !corridor.iter().any(|o| o.blocks(p, standoff));
        let steps = (ROW_TARGET_SEARCH_M / STANDOFF_LINE_STEP_M) as usize;
        let along_standoff_line = [outward, -outward].into_iter().flat_map(|side| {
            (1..=steps)
                .map(move |k| Point::new(c.x + side * k as f64 * STANDOFF_LINE_STEP_M, standoff.y))
        });
        let others: Vec<Point> = state
            .sites
            .iter()
            .filter_map(|s| match s.state {
                SiteState::Active { target, .. } => Some(target),
                _ => None,
            })
            .collect();
        let spaced = |p: Point| {
            others
                .iter()
                .all(|o| o.distance(p) >= self.config.trajectory.safety_distance)
        };
        let near_side = || candidates.into_iter().take(2);
        near_side()
            .find(|&p| reaches(p) && spaced(p))
            .or_else(|| near_side().find(|&p| reaches(p)))
            .or_else(|| along_standoff_line.clone().find(|&p| reaches(p)))
            .or_else(|| candidates.into_iter().find(|&p| reaches(p)))
            .or_else(|| candidates.into_iter().find(|&p| graph.is_free(p)))
            .unwrap_or(candidates[0])
    }

    /// A boat with a pose has no plan yet, or sites wait while free boats sit unassigned and no
    /// REPLAN has run for `idle_replan_s`.
    fn needs_replan(&self, state: &State, now: f64) -> bool {
        if state
            .boats
            .iter()
            .any(|b| b.pose.is_some() && b.plan.is_none())
        {
            return true;
        }
        let open = state
            .sites
            .iter()
            .any(|s| matches!(s.state, SiteState::Active { docking: None, .. }));
        let free: Vec<_> = state
            .boats
            .iter()
            .filter(|b| matches!(b.state, BoatState::Free { .. }) && b.pose.is_some())
            .collect();
        let idle = free
            .iter()
            .any(|b| matches!(b.state, BoatState::Free { site: None }));
        let last = free
            .iter()
            .filter_map(|b| b.plan.as_ref().map(|p| p.issued_s))
            .fold(f64::NEG_INFINITY, f64::max);
        open && idle && now - last >= self.config.idle_replan_s
    }

    /// REPLAN: free boats to active sites through the trajectory planner; new plans for every
    /// boat in `moved` and every boat whose mechanism command changed.
    fn replan(&self, next: &mut State, changes: &mut Vec<Change>, now: f64, moved: &[u32]) {
        self.plan_free_boats(next, changes, now);
        for boat in 0..next.boats.len() as u32 {
            let b = &next.boats[boat as usize];
            if matches!(b.state, BoatState::Free { .. }) {
                continue;
            }
            let mechanism = self.mechanism_for(next, boat);
            let trajectory = if moved.contains(&boat) || b.plan.is_none() {
                self.docking_trajectory(next, boat, now)
            } else {
                match &b.plan {
                    Some(plan) if plan.mechanism != mechanism => plan.trajectory.clone(),
                    _ => continue,
                }
            };
            if trajectory.is_empty() {
                continue;
            }
            let plan = BoatPlan {
                boat,
                seq: next.next_seq,
                issued_s: now,
                trajectory,
                mechanism,
            };
            push(next, changes, Change::Planned(plan));
        }
    }

    /// Free boats to the open sites' targets. The trajectory planner needs its boats to start
    /// the safety distance apart, so it gets a spaced set of them, nearest the targets first;
    /// the others hold station and are obstacles to it.
    fn plan_free_boats(&self, next: &mut State, changes: &mut Vec<Change>, now: f64) {
        let radius = self.config.trajectory.boat_radius;
        let mut obstacles = next.obstacles();
        let structure = VisibilityGraph::new(&obstacles, radius);
        self.retarget_blocked_sites(next, changes, &structure, &obstacles);
        let (free, trapped): (Vec<BoatAt>, Vec<BoatAt>) = next
            .boats
            .iter()
            .enumerate()
            .filter(|(_, b)| matches!(b.state, BoatState::Free { .. }))
            .filter_map(|(i, b)| b.pose.map(|p| (i as u32, Point::new(p.x, p.y))))
            .partition(|&(_, p)| structure.is_free(p));
        // A boat the structure grew up to (or a docking boat passed) cannot be planned from where
        // it is: it backs off to free water, and a later REPLAN takes it from there.
        for (boat, start) in trapped {
            let trajectory = self.back_off(&structure, start, now);
            self.plan_free(next, changes, boat, None, trajectory, now);
        }
        if free.is_empty() {
            return;
        }
        let open: Vec<(SiteId, Point)> = next
            .sites
            .iter()
            .enumerate()
            .filter_map(|(k, s)| match s.state {
                SiteState::Active {
                    target,
                    docking: None,
                    ..
                } => Some((k, target)),
                _ => None,
            })
            .collect();
        let moving = self.spaced(&free, &open);
        obstacles.extend(
            free.iter()
                .filter(|(boat, _)| !moving.contains(boat))
                .filter_map(|&(_, p)| next.footprint(p)),
        );
        let graph = VisibilityGraph::new(&obstacles, radius);
        // A moving boat that starts inside a held boat's clearance backs off from it first.
        let (planned_boats, blocked): (Vec<BoatAt>, Vec<BoatAt>) = free
            .iter()
            .copied()
            .filter(|(boat, _)| moving.contains(boat))
            .partition(|&(_, p)| graph.is_free(p));
        // The planner also needs the goals the safety distance apart: the others wait for a
        // later REPLAN.
        let mut goals: Vec<(SiteId, Point)> = Vec::new();
        for (site, target) in open {
            let spaced = goals
                .iter()
                .all(|&(_, g)| g.distance(target) >= self.config.trajectory.safety_distance);
            if spaced && graph.is_free(target) {
                goals.push((site, target));
            }
        }
        let starts: Vec<Point> = planned_boats.iter().map(|f| f.1).collect();
        let mut planned = None;
        // Fewer goals until the planner finds a schedule (a boat that stays may sit too close
        // to a goal, or two boats may block each other).
        while !goals.is_empty() && !starts.is_empty() {
            let targets: Vec<Point> = goals.iter().map(|g| g.1).collect();
            match plan_trajectories(&starts, &targets, &obstacles, self.config.trajectory) {
                Ok(plan) => {
                    planned = Some(plan);
                    break;
                }
                Err(error) => {
                    tracing::warn!(target: "flotilla::coordinator", %error, goals = goals.len(), "trajectory planning failed; planning for one goal fewer");
                    goals.pop();
                }
            }
        }
        for &(boat, start) in &free {
            let assigned = planned_boats
                .iter()
                .position(|&(b, _)| b == boat)
                .and_then(|k| planned.as_ref()?.boats.get(k));
            let site = assigned.and_then(|a| a.goal).map(|g| goals[g].0);
            let trajectory = match assigned {
                Some(a) if site.is_some() => timed(&a.trajectory.waypoints, now),
                _ if blocked.iter().any(|&(b, _)| b == boat) => self.back_off(&graph, start, now),
                _ => vec![station(start, now)],
            };
            self.plan_free(next, changes, boat, site, trajectory, now);
        }
    }

    /// An open site's target chosen before a neighbouring piece docked may now lie inside that
    /// piece's clearance, where no boat can be sent: it is chosen again.
    fn retarget_blocked_sites(
        &self,
        next: &mut State,
        changes: &mut Vec<Change>,
        structure: &VisibilityGraph,
        obstacles: &[ConvexPolygon],
    ) {
        for site in 0..next.sites.len() {
            let SiteState::Active {
                target,
                approach,
                ref neighbours,
                docking: None,
            } = next.sites[site].state
            else {
                continue;
            };
            if structure.is_free(target) {
                continue;
            }
            let mut neighbours = neighbours.clone();
            let mut approach = approach;
            let mut retarget = self.target_for(next, site, approach, structure, obstacles);
            // The piece that blocked the target may have closed that side: choose it again.
            if !reachable(structure, obstacles, retarget) {
                let (again, target) = self.approach_and_target(next, site, structure, obstacles);
                if again != approach {
                    neighbours = self.neighbours_for(next, site, again);
                }
                (approach, retarget) = (again, target);
            }
            if retarget == target {
                continue;
            }
            let state = SiteState::Active {
                target: retarget,
                approach,
                neighbours,
                docking: None,
            };
            push(next, changes, Change::Site { site, state });
        }
    }

    /// Straight to the free point of `graph` nearest `start` (a hold at `start` if there is none
    /// within `ESCAPE_REACH_M`).
    fn back_off(&self, graph: &VisibilityGraph, start: Point, now: f64) -> Vec<Waypoint> {
        match graph.nearest_free(start, ESCAPE_STEP_M, ESCAPE_REACH_M) {
            Some(way_out) => straight(start, way_out, now, self.config.trajectory.speed),
            None => vec![station(start, now)],
        }
    }

    /// Issues a free boat its `trajectory`, sent towards `site`.
    fn plan_free(
        &self,
        next: &mut State,
        changes: &mut Vec<Change>,
        boat: u32,
        site: Option<SiteId>,
        trajectory: Vec<Waypoint>,
        now: f64,
    ) {
        if next.boats[boat as usize].state != (BoatState::Free { site }) {
            push(
                next,
                changes,
                Change::Boat {
                    boat,
                    state: BoatState::Free { site },
                },
            );
        }
        let plan = BoatPlan {
            boat,
            seq: next.next_seq,
            issued_s: now,
            trajectory,
            mechanism: self.mechanism_for(next, boat),
        };
        push(next, changes, Change::Planned(plan));
    }

    /// The boats of `free` that start at least the safety distance from each other, taken
    /// greedily by their distance to the nearest target.
    fn spaced(&self, free: &[(u32, Point)], open: &[(SiteId, Point)]) -> Vec<u32> {
        let nearest = |p: Point| {
            open.iter()
                .map(|&(_, t)| t.distance(p))
                .fold(f64::INFINITY, f64::min)
        };
        let mut order: Vec<(u32, Point)> = free.to_vec();
        order.sort_by(|a, b| nearest(a.1).total_cmp(&nearest(b.1)).then(a.0.cmp(&b.0)));
        let mut chosen: Vec<(u32, Point)> = Vec::new();
        for (boat, p) in order {
            if chosen
                .iter()
                .all(|&(_, q)| q.distance(p) >= self.config.trajectory.safety_distance)
            {
                chosen.push((boat, p));
            }
        }
        chosen.into_iter().map(|(boat, _)| boat).collect()
    }

    /// The trajectory of a docking, docked or returning boat for its current stage, starting
    /// now.
    fn docking_trajectory(&self, state: &State, boat: u32, now: f64) -> Vec<Waypoint> {
        let b = &state.boats[boat as usize];
        let Some(pose) = b.pose else {
            return Vec::new();
        };
        let here = Point::new(pose.x, pose.y);
        let speed = self.config.docking.approach_speed_m_s;
        match b.state {
            BoatState::Docked { site } => vec![station(state.sites[site].location, now)],
            // Until the pool has swapped it for a module it holds its site, connectors closed,
            // whenever this plan reaches it: it must not leave the structure first.
            BoatState::Returning { site, .. } => vec![station(state.sites[site].location, now)],
            BoatState::Docking {
                site,
                attempt,
                stage,
                ..
            } => {
                let SiteState::Active { approach, .. } = state.sites[site].state else {
                    return Vec::new();
                };
                let centroid = state.sites[site].location;
                let standoff =
                    docking::standoff_point(centroid, approach, attempt, &self.config.docking);
                match stage {
                    Stage::Standoff => straight(here, standoff, now, speed),
                    Stage::Stabilise => vec![station(standoff, now)],
                    Stage::Approach
                        if approach.along_row() && self.leans_south(state, standoff) =>
                    {
                        let pressed =
                            Point::new(centroid.x, centroid.y - self.config.docking.row_press_m);
                        straight(here, pressed, now, speed)
                    }
                    Stage::Approach => straight(here, centroid, now, speed),
                    Stage::Capture | Stage::Close | Stage::ZeroDistance => {
                        vec![station(centroid, now)]
                    }
                }
            }
            BoatState::Free { .. } => Vec::new(),
        }
    }

    /// Whether a boat waiting at the row standoff point `standoff` already lies along a piece on
    /// its south side: it then slides in leaning on that row of pieces. Without one there, it
    /// would meet the first piece's corner low.
    fn leans_south(&self, state: &State, standoff: Point) -> bool {
        let (length, width) = (state.module.length, state.module.width);
        state.occupied().iter().any(|q| {
            (q.y - (standoff.y - width)).abs() < STANDOFF_CLEARANCE_M
                && (q.x - standoff.x).abs() < length
        })
    }

    /// Hooks swept once a boat is stabilising or docked; a winch closed where its loop faces a
    /// piece it is joined to (a docked boat, a module, a fixed piece) or the docking boat that
    /// is closing on it. A boat sliding in along a row keeps its hooks in and its loops drawn
    /// in until it holds at the centroid: out, they would strike or be caught by the pieces it
    /// slides past. Backing out after an attempt over passive pieces only, its loops are out
    /// (see `only_passive_pieces_south`). In transit (free, or on its way to the standoff
    /// point) and docking from the south, a boat keeps its loops drawn in: out, a hook it passes
    /// (a ramp's, a docked boat's) would catch one and hold the boat there.
    fn mechanism_for(&self, state: &State, boat: u32) -> MechanismCommand {
        let mut command = MechanismCommand::default();
        let close = WinchCommand::Close {
            tension: self.config.docking.winch_tension,
        };
        let b = &state.boats[boat as usize];
        let (site, stage, attempt) = match b.state {
            BoatState::Free { .. } => {
                command.winches = [close; 2];
                return command;
            }
            BoatState::Docking {
                site,
                stage,
                attempt,
                ..
            } => (site, Some(stage), attempt),
            BoatState::Docked { site } | BoatState::Returning { site, .. } => (site, None, 0),
        };
        let approach = match state.sites[site].state {
            SiteState::Active { approach, .. } if stage.is_some() => Some(approach),
            _ => None,
        };
        let sliding = approach.is_some_and(Approach::along_row)
            && matches!(
                stage,
                Some(Stage::Standoff | Stage::Stabilise | Stage::Approach)
            );
        if sliding {
            // Backing out after an attempt with only passive pieces below, loops out: one that a
            // ramp's or module's hook caught slides off as the boat pulls away along the row,
            // where drawing it in would dock the boat there.
            let backing_out = stage == Some(Stage::Standoff) && attempt > 0;
            if !(backing_out && self.only_passive_pieces_south(state, site)) {
                command.winches = [close; 2];
            }
            return command;
        }
        if stage == Some(Stage::Standoff) {
            command.winches = [close; 2];
            return command;
        }
        if approach == Some(Approach::FromSouth) {
            command.winches = [close; 2];
        }
        command.hooks = [HookCommand::Sweep; 2];
        if stage.is_none() {
            self.let_go_of_failed_attempts(state, site, &mut command);
        }
        let here = state.sites[site].location;
        for (cell, is_north) in long_side_cells(&self.blueprint, site) {
            // This boat's loops are on its south side.
            if is_north {
                continue;
            }
            let Some((other, there)) = self.joining(state, cell) else {
                continue;
            };
            if !self.pair_closed(state, boat, other) {
                continue;
            }
            // The loop under the piece: west, east, or both for a piece right below.
            let dx = there.x - here.x;
            if dx.abs() < state.module.length / 4.0 {
                command.winches = [close; 2];
            } else {
                command.winches[if dx > 0.0 { 1 } else { 0 }] = close;
            }
        }
        command
    }

    /// A piece in the structure at `site` retracts the hook facing a site to its north whose
    /// boat backs out after a failed attempt: a caught loop is held until its hook retracts, so
    /// the boat, judged off its site, would stay tethered there for good.
    fn let_go_of_failed_attempts(
        &self,
        state: &State,
        site: SiteId,
        command: &mut MechanismCommand,
    ) {
        let here = state.sites[site].location;
        for (cell, is_north) in long_side_cells(&self.blueprint, site) {
            let Cell::Site(north) = cell else { continue };
            if !is_north {
                continue;
            }
            let SiteState::Active {
                docking: Some(boat),
                ..
            } = state.sites[north].state
            else {
                continue;
            };
            let backing_out = matches!(
                state.boats[boat as usize].state,
                BoatState::Docking { stage: Stage::Standoff, attempt, .. } if attempt > 0
            );
            if !backing_out {
                continue;
            }
            // The hook under that site: west, east, or both for a site right above.
            let dx = state.sites[north].location.x - here.x;
            if dx.abs() < state.module.length / 4.0 {
                command.hooks = [HookCommand::Retract; 2];
            } else {
                command.hooks[if dx > 0.0 { 1 } else { 0 }] = HookCommand::Retract;
            }
        }
    }

    /// Whether every piece on the south side of `site` (facing its loops) is passive: a fixed
    /// piece or a module, whose hooks let go of a loop pulled away along the row.
    fn only_passive_pieces_south(&self, state: &State, site: SiteId) -> bool {
        long_side_cells(&self.blueprint, site)
            .filter(|&(_, is_north)| !is_north)
            .all(|(cell, _)| !matches!(self.joining(state, cell), Some((Neighbour::Boat(_), _))))
    }

    /// The piece at `cell` (a boat docked or docking there, a module, a fixed piece) and where
    /// it is meant to sit.
    fn joining(&self, state: &State, cell: Cell) -> Option<(Neighbour, Point)> {
        match cell {
            Cell::Fixed(piece) => Some((Neighbour::Fixed(piece), *state.fixed.get(piece)?)),
            Cell::Site(site) => {
                let s = state.sites.get(site)?;
                let piece = match s.state {
                    SiteState::Filled {
                        by: Holder::Boat(boat),
                    } => Neighbour::Boat(boat),
                    SiteState::Filled { by: Holder::Module } => Neighbour::Module(site),
                    SiteState::Active {
                        docking: Some(boat),
                        ..
                    } => Neighbour::Boat(boat),
                    _ => return None,
                };
                Some((piece, s.location))
            }
        }
    }

    /// Whether the connection between boat `a` and the piece `b` is to be closed: both in the
    /// structure, or one docking boat closing on the other.
    fn pair_closed(&self, state: &State, a: u32, b: Neighbour) -> bool {
        let closing = |docking: u32, other: Neighbour| {
            let BoatState::Docking { site, stage, .. } = state.boats[docking as usize].state else {
                return false;
            };
            let SiteState::Active { neighbours, .. } = &state.sites[site].state else {
                return false;
            };
            match stage {
                Stage::Close => neighbours.first() == Some(&other),
                Stage::ZeroDistance => neighbours.iter().take(2).any(|&n| n == other),
                _ => false,
            }
        };
        let docked = |x: u32| {
            matches!(
                state.boats[x as usize].state,
                BoatState::Docked { .. } | BoatState::Returning { .. }
            )
        };
        match b {
            Neighbour::Boat(other) => {
                (docked(a) && docked(other)) || closing(a, b) || closing(other, Neighbour::Boat(a))
            }
            Neighbour::Fixed(_) | Neighbour::Module(_) => docked(a) || closing(a, b),
        }
    }
}

fn push(next: &mut State, changes: &mut Vec<Change>, change: Change) {
    next.apply(&change);
    changes.push(change);
}

/// Whether a boat can get to `target` from open water: it is free, and a path leads there from
/// beyond every obstacle (not from inside an enclosed basin or a gap no boat fits).
fn reachable(graph: &VisibilityGraph, obstacles: &[ConvexPolygon], target: Point) -> bool {
    // The pool's walls are not obstacles here, so water past the structure's corner is open.
    let corner = obstacles
        .iter()
        .flat_map(|o| o.vertices().iter())
        .fold(target, |low, v| Point::new(low.x.min(v.x), low.y.min(v.y)));
    let outside = Point::new(
        corner.x - OPEN_WATER_MARGIN_M,
        corner.y - OPEN_WATER_MARGIN_M,
    );
    graph.is_free(target) && graph.shortest_path(outside, target).is_some()
}

fn distance(pose: Pose2, point: Point) -> f64 {
    (pose.x - point.x).hypot(pose.y - point.y)
}

fn station(point: Point, now: f64) -> Waypoint {
    Waypoint {
        time_s: now,
        pose: Pose2::new(point.x, point.y, 0.0),
    }
}

fn straight(from: Point, to: Point, now: f64, speed: f64) -> Vec<Waypoint> {
    let length = from.distance(to);
    if length < 1e-6 || speed.is_nan() || speed <= 0.0 {
        return vec![station(to, now)];
    }
    vec![station(from, now), station(to, now + length / speed)]
}

/// A planned trajectory (times from 0) as waypoints from `now`, heading 0, times strictly
/// increasing.
fn timed(points: &[flotilla_planning::TimedPoint], now: f64) -> Vec<Waypoint> {
    let mut out: Vec<Waypoint> = Vec::with_capacity(points.len());
    for p in points {
        let time_s = now + p.t;
        if out.last().is_some_and(|w| time_s <= w.time_s) {
            continue;
        }
        out.push(station(p.point, time_s));
    }
    out
}

#[cfg(test)]
mod tests {
    use flotilla_planning::plan;

    use super::*;

    const BRIDGE: &str = include_str!("../../../../deploy/blueprints/bridge33.txt");

    /// The bridge with every site filled but the last row (sites 30, 31, 32): the structure
    /// to its north, the far ramp to its south.
    fn last_row_open() -> (Machine, State) {
        let blueprint = Blueprint::parse(BRIDGE).unwrap();
        let plan = plan(&blueprint, 2).unwrap();
        let mut state = State::new(&blueprint, 2, Point::new(2.7, 1.59), 33, &[]);
        for site in 0..30 {
            state.sites[site].state = SiteState::Filled {
                by: Holder::Boat(site as u32),
            };
            state.boats[site].state = BoatState::Docked { site };
        }
        (
            Machine::new(blueprint, &plan, MachineConfig::default()),
            state,
        )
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
        assert_on_row_axis(&machine, &state, 31, Approach::FromEast);
        assert_eq!(state.sites[32].state, SiteState::Inactive);
        assert_eq!(state.sites[30].state, SiteState::Inactive);

        state.sites[31].state = SiteState::Filled {
            by: Holder::Boat(31),
        };
        activate(&machine, &mut state);
        // Now each end site has only one open end.
        assert_on_row_axis(&machine, &state, 30, Approach::FromWest);
        assert_on_row_axis(&machine, &state, 32, Approach::FromEast);
    }

    #[test]
    fn water_enclosed_by_the_structure_is_not_reachable_however_wide() {
        let wall = |x0: f64, y0: f64, x1: f64, y1: f64| {
            ConvexPolygon::rectangle(Point::new(x0, y0), Point::new(x1, y1)).unwrap()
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
        let plan = plan(&blueprint, 9).unwrap();
        let mut state = State::new(&blueprint, 9, Point::new(0.0, 0.6), 18, &[]);
        for site in (0..18).filter(|&s| s != 4) {
            state.sites[site].state = SiteState::Filled {
                by: Holder::Boat(site as u32),
            };
            state.boats[site].state = BoatState::Docked { site };
        }
        let machine = Machine::new(blueprint, &plan, MachineConfig::default());
        let preferred = machine.approaches(&state, 4);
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
        assert_eq!(machine.approaches(&state, 26)[0], Approach::FromSouth);
        state.sites[26].state = SiteState::Filled {
            by: Holder::Boat(26),
        };
        // Site 29 below it is one row above the ramp: no room south of it to wait in.
        assert_eq!(machine.approaches(&state, 29)[0], Approach::FromEast);
    }

    #[test]
    fn a_boat_backing_out_of_a_row_keeps_its_loops_out_only_over_passive_pieces() {
        let (machine, mut state) = last_row_open();
        let (site, boat) = (29, 29);
        state.sites[site].state = SiteState::Active {
            target: Point::new(6.0, state.sites[site].location.y),
            approach: Approach::FromEast,
            neighbours: vec![Neighbour::Boat(26)],
            docking: Some(boat),
        };
        let loops = |state: &mut State, attempt: u32| {
            state.boats[boat as usize].state = BoatState::Docking {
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
            by: Holder::Boat(32),
        };
        assert_eq!(loops(&mut state, 1), closed);
    }

    #[test]
    fn a_boat_in_transit_keeps_its_loops_drawn_in_until_it_waits_at_its_standoff_point() {
        let (machine, mut state) = last_row_open();
        let closed = [WinchCommand::Close {
            tension: machine.config.docking.winch_tension,
        }; 2];
        assert_eq!(machine.mechanism_for(&state, 31).winches, closed, "free");
        let site = 31;
        state.sites[site].state = SiteState::Active {
            target: Point::new(5.0, -1.0),
            approach: Approach::FromNorth,
            neighbours: vec![Neighbour::Fixed(4)],
            docking: Some(31),
        };
        let mut at = |stage: Stage| {
            state.boats[31].state = BoatState::Docking {
                site,
                attempt: 0,
                stage,
                since_s: 0.0,
            };
            machine.mechanism_for(&state, 31)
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
            distance(backed_off, target) < 1.0,
            "backs off away from the held boat: {backed_off:?}"
        );

        state.boats[30].pose = Some(backed_off);
        machine.plan_free_boats(&mut state, &mut changes, 10.0);
        assert_eq!(state.boats[30].state, BoatState::Free { site: Some(31) });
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
            site: 31,
            attempt: 0,
            stage: Stage::Standoff,
            since_s: 0.0,
        };
        if let SiteState::Active { docking, .. } = &mut state.sites[31].state {
            *docking = Some(30);
        }
        state.boats[30].pose = Some(Pose2::new(target.x, target.y - 1.5, 0.0));
        let mut changes = Vec::new();
        let timeout = machine.config.docking.stage_timeout_s;
        assert!(machine.advance(&mut state, &mut changes, 30, timeout + 1.0));
        assert_eq!(state.boats[30].state, BoatState::Free { site: Some(31) });
        assert!(matches!(
            state.sites[31].state,
            SiteState::Active { docking: None, .. }
        ));
    }

    #[test]
    fn a_docked_boat_lets_go_of_a_boat_backing_out_of_the_site_north_of_it_after_a_failed_attempt()
    {
        let blueprint = Blueprint::parse(BRIDGE).unwrap();
        let plan = plan(&blueprint, 2).unwrap();
        let mut state = State::new(&blueprint, 2, Point::new(2.7, 1.59), 33, &[]);
        for site in 0..33 {
            state.sites[site].state = SiteState::Filled {
                by: Holder::Boat(site as u32),
            };
            state.boats[site].state = BoatState::Docked { site };
        }
        let failed = 28;
        state.sites[failed].state = SiteState::Active {
            target: state.sites[failed].location,
            approach: Approach::FromNorth,
            neighbours: Vec::new(),
            docking: Some(failed as u32),
        };
        let below: Vec<SiteId> = (0..33)
            .filter(|&s| {
                long_side_cells(&blueprint, s).any(|(c, north)| north && c == Cell::Site(failed))
            })
            .collect();
        assert!(!below.is_empty());
        let machine = Machine::new(blueprint, &plan, MachineConfig::default());
        let hooks = |state: &State, attempt: u32| {
            let mut state = state.clone();
            state.boats[failed].state = BoatState::Docking {
                site: failed,
                attempt,
                stage: Stage::Standoff,
                since_s: 0.0,
            };
            below
                .iter()
                .map(|&s| machine.mechanism_for(&state, s as u32).hooks)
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
        let docking_at = 31;
        let parent = machine.parents[docking_at][0];
        if let SiteState::Active { docking, .. } = &mut state.sites[docking_at].state {
            *docking = Some(30);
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
            holder: Holder::Boat(parent as u32),
        }));
        assert_eq!(state.sites[docking_at].state, SiteState::Inactive);
        assert_eq!(state.boats[30].state, BoatState::Free { site: None });
        assert!(freed.contains(&30) && freed.contains(&(parent as u32)));
    }

    #[test]
    fn a_phase_ends_by_recycling_only_as_many_boats_as_sites_remain_innermost_first() {
        let blueprint = Blueprint::parse(BRIDGE).unwrap();
        let plan = plan(&blueprint, 2).unwrap();
        let homes: Vec<Pose2> = (0..30)
            .map(|b| Pose2::new(-5.0, b as f64 * 0.1, 0.0))
            .collect();
        let mut state = State::new(&blueprint, 2, Point::new(2.7, 1.59), 30, &homes);
        for site in 0..30 {
            state.sites[site].state = SiteState::Filled {
                by: Holder::Boat(site as u32),
            };
            state.boats[site].state = BoatState::Docked { site };
        }
        let machine = Machine::new(blueprint, &plan, MachineConfig::default());
        let mut changes = Vec::new();
        let recycled = machine.recycle_if_phase_is_over(&mut state, &mut changes);
        assert_eq!(recycled.len(), 3, "three sites remain: {recycled:?}");
        let seed_at = state.sites[2].location;
        let from_seed = |site: usize| {
            distance(
                Pose2::new(seed_at.x, seed_at.y, 0.0),
                state.sites[site].location,
            )
        };
        let farthest_recycled = recycled
            .iter()
            .map(|&b| from_seed(b as usize))
            .fold(0.0, f64::max);
        let nearest_kept = (0..30)
            .filter(|b| !recycled.contains(&(*b as u32)))
            .map(from_seed)
            .fold(f64::INFINITY, f64::min);
        assert!(farthest_recycled <= nearest_kept + 1e-9);
    }

    /// An island of 40 sites with its first `filled` filled by boats 0, 1, ... (all docked),
    /// the seed at site 0, and every boat a home.
    fn island_in_phases(filled: usize) -> (Machine, State) {
        let blueprint = Blueprint::parse(include_str!(
            "../../../../deploy/blueprints/rectangle5x8.txt"
        ))
        .unwrap();
        let plan = plan(&blueprint, 0).unwrap();
        let homes: Vec<Pose2> = (0..filled)
            .map(|b| Pose2::new(-5.0, b as f64 * 0.4, 0.0))
            .collect();
        let mut state = State::new(&blueprint, 0, Point::new(0.0, 0.6), filled as u32, &homes);
        for site in 0..filled {
            state.sites[site].state = SiteState::Filled {
                by: Holder::Boat(site as u32),
            };
            state.boats[site].state = BoatState::Docked { site };
        }
        (
            Machine::new(blueprint, &plan, MachineConfig::default()),
            state,
        )
    }

    #[test]
    fn an_island_keeps_a_boat_per_four_filled_sites_docked_to_hold_it_outermost_and_the_seed() {
        let (machine, mut state) = island_in_phases(20);
        let recycled = machine.recycle_if_phase_is_over(&mut state, &mut Vec::new());
        // 20 sites remain, but 5 of the 20 boats stay to hold the 20 filled.
        assert_eq!(recycled.len(), 15, "{recycled:?}");
        assert!(!recycled.contains(&0), "the seed boat stays");
        let seed_at = state.sites[0].location;
        let from_seed = |boat: u32| seed_at.distance(state.sites[boat as usize].location);
        let farthest_recycled = recycled.iter().map(|&b| from_seed(b)).fold(0.0, f64::max);
        let nearest_kept = (1..20)
            .filter(|b| !recycled.contains(b))
            .map(from_seed)
            .fold(f64::INFINITY, f64::min);
        assert!(farthest_recycled <= nearest_kept + 1e-9);
    }

    #[test]
    fn a_fleet_too_small_to_hold_its_island_still_recycles_one_boat() {
        let (machine, mut state) = island_in_phases(2);
        for site in 2..12 {
            state.sites[site].state = SiteState::Filled { by: Holder::Module };
        }
        let recycled = machine.recycle_if_phase_is_over(&mut state, &mut Vec::new());
        assert_eq!(recycled, vec![1]);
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
        let structure =
            VisibilityGraph::new(&state.obstacles(), machine.config.trajectory.boat_radius);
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
            neighbours: vec![Neighbour::Boat(26), Neighbour::Fixed(3)],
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
        assert_eq!(state.boats[31].state, BoatState::Free { site: Some(31) });
    }
}
