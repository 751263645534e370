//! The coordinator's event-based state machine (paper VI-A-2, Figs. 9 and 10).
//!
//! [`Machine::step`] takes the state with fresh poses at one instant and returns the changes to
//! journal: boats reaching their targets enter docking, the docking routine advances, docked
//! boats fill their sites. Whenever anything changed, REPLAN follows: sites whose plan parents
//! are all filled become active with a target point (the first unblocked of four candidates
//! around the site) and their docked neighbours; free boats, obstacles and targets go to the
//! trajectory planner; every boat whose trajectory or docking mechanism changed gets a new plan.

use flotilla_control::Waypoint;
use flotilla_messages::fleet::BoatPlan;
use flotilla_physics::{HookCommand, MechanismCommand, Pose2, WinchCommand};
use flotilla_planning::{
    plan_trajectories, Blueprint, Plan, Point, SiteId, TrajectoryParams, VisibilityGraph,
};
use serde::{Deserialize, Serialize};

use crate::docking::{self, DockView, DockingConfig, Next, Stage};
use crate::state::{long_side_sites, BoatState, Change, SiteState, State};

/// Everything the machine can be tuned with (a TOML file; missing keys take the defaults).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MachineConfig {
    pub docking: DockingConfig,
    pub trajectory: TrajectoryParams,
    /// Target candidates sit this far east or west of the site centre...
    pub target_dx_m: f64,
    /// ...and this far north or south of it.
    pub target_dy_m: f64,
    /// When sites wait for boats and nothing changes, REPLAN again after this long.
    pub idle_replan_s: f64,
}

impl Default for MachineConfig {
    fn default() -> Self {
        MachineConfig {
            docking: DockingConfig::default(),
            trajectory: TrajectoryParams::default(),
            target_dx_m: 0.3,
            target_dy_m: 0.55,
            idle_replan_s: 5.0,
        }
    }
}

/// The state machine of one assembly: the blueprint, its plan and the configuration.
pub struct Machine {
    blueprint: Blueprint,
    parents: Vec<Vec<SiteId>>,
    config: MachineConfig,
}

impl Machine {
    pub fn new(blueprint: Blueprint, plan: &Plan, config: MachineConfig) -> Machine {
        let mut parents = vec![Vec::new(); blueprint.sites().len()];
        for &[parent, child] in &plan.edges {
            if let Some(p) = parents.get_mut(child) {
                p.push(parent);
            }
        }
        Machine {
            blueprint,
            parents,
            config,
        }
    }

    /// The seed boat registered docked at the seed site, then the first REPLAN.
    pub fn genesis(&self, state: &State, seed: SiteId, seed_boat: u32, time_s: f64) -> Vec<Change> {
        let mut changes = Vec::new();
        let mut next = state.clone();
        push(
            &mut next,
            &mut changes,
            Change::Boat {
                boat: seed_boat,
                state: BoatState::Docked { site: seed },
            },
        );
        push(
            &mut next,
            &mut changes,
            Change::Site {
                site: seed,
                state: SiteState::Filled { boat: seed_boat },
            },
        );
        self.activate_open_sites(&mut next, &mut changes);
        self.replan(&mut next, &mut changes, time_s, &[seed_boat]);
        changes
    }

    /// One event at `time_s` (poses already in `state`). `force_replan` re-plans every boat, as
    /// after a restart.
    pub fn step(&self, state: &State, time_s: f64, force_replan: bool) -> Vec<Change> {
        let mut next = state.clone();
        let mut changes = Vec::new();
        let mut moved = Vec::new();
        for boat in 0..next.boats.len() as u32 {
            if self.advance(&mut next, &mut changes, boat, time_s) {
                moved.push(boat);
            }
        }
        let waiting = self.needs_replan(&next, time_s);
        if force_replan {
            moved = (0..next.boats.len() as u32).collect();
        }
        if !changes.is_empty() || force_replan || waiting {
            self.replan(&mut next, &mut changes, time_s, &moved);
        }
        changes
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
                                state: SiteState::Filled { boat },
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
            BoatState::Free { site: None } | BoatState::Docked { .. } => false,
        }
    }

    fn dock_view(
        &self,
        state: &State,
        site: SiteId,
        attempt: u32,
        pose: Pose2,
    ) -> Option<DockView> {
        let SiteState::Active { neighbours, .. } = &state.sites[site].state else {
            return None;
        };
        let centroid = state.sites[site].location;
        let mut views = Vec::new();
        for &n in neighbours {
            let BoatState::Docked { site: at } = state.boats.get(n as usize)?.state else {
                return None;
            };
            let there = state.sites[at].location;
            views.push((
                state.boats[n as usize].pose?,
                Point::new(there.x - centroid.x, there.y - centroid.y),
            ));
        }
        let from_south = self.neighbours_north(state, site);
        Some(DockView {
            pose,
            centroid,
            standoff: docking::standoff_point(centroid, from_south, attempt, &self.config.docking),
            neighbours: views,
        })
    }

    /// Whether the filled neighbours of `site` are on its north side (so it is approached from
    /// the south).
    fn neighbours_north(&self, state: &State, site: SiteId) -> bool {
        long_side_sites(&self.blueprint, site).any(|(s, north)| north && state.boat_at(s).is_some())
    }

    /// Inactive sites whose plan parents are all filled become active.
    fn activate_open_sites(&self, next: &mut State, changes: &mut Vec<Change>) {
        let obstacles = next.obstacles();
        let graph = VisibilityGraph::new(&obstacles, self.config.trajectory.boat_radius);
        for site in 0..next.sites.len() {
            let open = next.sites[site].state == SiteState::Inactive
                && self.parents[site]
                    .iter()
                    .all(|&p| next.boat_at(p).is_some());
            if !open {
                continue;
            }
            let neighbours: Vec<u32> = long_side_sites(&self.blueprint, site)
                .filter_map(|(s, _)| next.boat_at(s))
                .take(2)
                .collect();
            let target = self.target_for(next, site, &graph);
            push(
                next,
                changes,
                Change::Site {
                    site,
                    state: SiteState::Active {
                        target,
                        neighbours,
                        docking: None,
                    },
                },
            );
        }
    }

    /// The first of the candidates NE, NW, SE, SW that is not blocked and keeps the safety
    /// distance from the other active sites' targets: the approach side first, and on it the
    /// end facing away from the middle of the structure.
    fn target_for(&self, state: &State, site: SiteId, graph: &VisibilityGraph) -> Point {
        let c = state.sites[site].location;
        let middle =
            state.sites.iter().map(|s| s.location.x).sum::<f64>() / state.sites.len().max(1) as f64;
        let outward = if c.x < middle { -1.0 } else { 1.0 };
        let (dx, dy) = (outward * self.config.target_dx_m, self.config.target_dy_m);
        let approach = if self.neighbours_north(state, site) {
            -1.0
        } else {
            1.0
        };
        let candidates = [
            Point::new(c.x + dx, c.y + approach * dy),
            Point::new(c.x - dx, c.y + approach * dy),
            Point::new(c.x + dx, c.y - approach * dy),
            Point::new(c.x - dx, c.y - approach * dy),
        ];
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
        candidates
            .into_iter()
            .find(|&p| graph.is_free(p) && spaced(p))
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

    fn plan_free_boats(&self, next: &mut State, changes: &mut Vec<Change>, now: f64) {
        let obstacles = next.obstacles();
        let graph = VisibilityGraph::new(&obstacles, self.config.trajectory.boat_radius);
        let free: Vec<(u32, Point)> = next
            .boats
            .iter()
            .enumerate()
            .filter(|(_, b)| matches!(b.state, BoatState::Free { .. }))
            .filter_map(|(i, b)| b.pose.map(|p| (i as u32, Point::new(p.x, p.y))))
            .filter(|&(_, p)| graph.is_free(p))
            .collect();
        let goals: Vec<(SiteId, Point)> = next
            .sites
            .iter()
            .enumerate()
            .filter_map(|(k, s)| match s.state {
                SiteState::Active {
                    target,
                    docking: None,
                    ..
                } if graph.is_free(target) => Some((k, target)),
                _ => None,
            })
            .collect();
        if free.is_empty() {
            return;
        }
        let starts: Vec<Point> = free.iter().map(|f| f.1).collect();
        let targets: Vec<Point> = goals.iter().map(|g| g.1).collect();
        let planned = if targets.is_empty() {
            None
        } else {
            match plan_trajectories(&starts, &targets, &obstacles, self.config.trajectory) {
                Ok(plan) => Some(plan),
                Err(error) => {
                    tracing::warn!(target: "flotilla::coordinator", %error, "trajectory planning failed; free boats hold");
                    None
                }
            }
        };
        for (k, &(boat, start)) in free.iter().enumerate() {
            let assigned = planned.as_ref().and_then(|p| p.boats.get(k));
            let site = assigned.and_then(|a| a.goal).map(|g| goals[g].0);
            let trajectory = match assigned {
                Some(a) if site.is_some() => timed(&a.trajectory.waypoints, now),
                _ => vec![station(start, now)],
            };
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
                mechanism: MechanismCommand::default(),
            };
            push(next, changes, Change::Planned(plan));
        }
    }

    /// The trajectory of a docking or docked boat for its current stage, starting now.
    fn docking_trajectory(&self, state: &State, boat: u32, now: f64) -> Vec<Waypoint> {
        let b = &state.boats[boat as usize];
        let Some(pose) = b.pose else {
            return Vec::new();
        };
        let here = Point::new(pose.x, pose.y);
        let speed = self.config.docking.approach_speed_m_s;
        match b.state {
            BoatState::Docked { site } => vec![station(state.sites[site].location, now)],
            BoatState::Docking {
                site,
                attempt,
                stage,
                ..
            } => {
                let centroid = state.sites[site].location;
                let standoff = docking::standoff_point(
                    centroid,
                    self.neighbours_north(state, site),
                    attempt,
                    &self.config.docking,
                );
                match stage {
                    Stage::Standoff => straight(here, standoff, now, speed),
                    Stage::Stabilise => vec![station(standoff, now)],
                    Stage::Approach => straight(here, centroid, now, speed),
                    Stage::Capture | Stage::Close | Stage::ZeroDistance => {
                        vec![station(centroid, now)]
                    }
                }
            }
            BoatState::Free { .. } => Vec::new(),
        }
    }

    /// Hooks swept once a boat is stabilising or docked; a winch closed where its loop joins a
    /// docked boat, or the docking boat that is closing on it.
    fn mechanism_for(&self, state: &State, boat: u32) -> MechanismCommand {
        let mut command = MechanismCommand::default();
        let b = &state.boats[boat as usize];
        let site = match b.state {
            BoatState::Free { .. } => return command,
            BoatState::Docking {
                stage: Stage::Standoff,
                ..
            } => return command,
            BoatState::Docking { site, .. } | BoatState::Docked { site } => site,
        };
        command.hooks = [HookCommand::Sweep; 2];
        let close = WinchCommand::Close {
            tension: self.config.docking.winch_tension,
        };
        for (other_site, other_is_north) in long_side_sites(&self.blueprint, site) {
            // This boat's loops are on its south side.
            if other_is_north {
                continue;
            }
            let Some(other) = self.boat_joining(state, other_site) else {
                continue;
            };
            if self.pair_closed(state, boat, other) {
                let west = state.sites[site].location.x < state.sites[other_site].location.x;
                command.winches[if west { 1 } else { 0 }] = close;
            }
        }
        command
    }

    /// The boat that is at (docked) or docking into `site`.
    fn boat_joining(&self, state: &State, site: SiteId) -> Option<u32> {
        match &state.sites[site].state {
            SiteState::Filled { boat } => Some(*boat),
            SiteState::Active { docking, .. } => *docking,
            SiteState::Inactive => None,
        }
    }

    /// Whether the connection between boats `a` and `b` is to be closed.
    fn pair_closed(&self, state: &State, a: u32, b: u32) -> bool {
        let closing = |docking: u32, other: u32| {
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
        let docked = |x: u32| matches!(state.boats[x as usize].state, BoatState::Docked { .. });
        (docked(a) && docked(b)) || closing(a, b) || closing(b, a)
    }
}

fn push(next: &mut State, changes: &mut Vec<Change>, change: Change) {
    next.apply(&change);
    changes.push(change);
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
