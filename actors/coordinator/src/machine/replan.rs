//! REPLAN (paper VI-A-2): trajectories for free boats to open sites, docking trajectories,
//! and when to plan again.

use flotilla_messages::fleet::BoatPlan;
use flotilla_messages::planner::{TimedPlanePoint, TrajectoryAnswer};
use flotilla_model::{BoatId, Pose2, Waypoint};
use flotilla_planning::{ConvexPolygon, Point, SiteId, VisibilityGraph};

use super::{distance, push, reachable, Machine};
use crate::docking::{self, Stage};
use crate::state::{BoatState, Change, SiteState, State};
use crate::trajectories::{BoatAt, TrajectoryQuery};

/// ...out to this far (about a module's length and a boat's clearance).
const ESCAPE_REACH_M: f64 = 1.0;
/// A free boat inside the clearance of the structure or of a held boat backs off to the nearest
/// free point, searched in rings this far apart...
const ESCAPE_STEP_M: f64 = 0.05;

impl Machine {
    /// A boat with a pose has no plan yet, or sites wait while free boats sit unassigned and no
    /// REPLAN has run for `idle_replan_s`.
    pub(super) fn needs_replan(&self, state: &State, now: f64) -> bool {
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
    pub(super) fn replan(
        &self,
        next: &mut State,
        changes: &mut Vec<Change>,
        now: f64,
        moved: &[BoatId],
    ) {
        self.ask_trajectories(next, changes, now);
        for boat in (0..next.boats.len() as u32).map(BoatId) {
            let b = &next.boats[boat];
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
                boat: boat.0,
                seq: next.next_seq,
                issued_s: now,
                trajectory,
                mechanism,
            };
            push(next, changes, Change::Planned(plan));
        }
    }

    /// Free boats to the open sites' targets. The trajectory planner needs its boats to start
    /// the safety distance apart, so it is asked for a spaced set of them, nearest the targets
    /// first; the others hold station and are obstacles to it. The question is journaled as
    /// asked, and [`Machine::answer_trajectories`] turns its answer into plans (without a goal or
    /// a boat to move there is nothing to ask: the boats get their plans at once). While a
    /// question waits for its answer, no other is asked: the boats keep the plans they hold.
    pub(super) fn ask_trajectories(&self, next: &mut State, changes: &mut Vec<Change>, now: f64) {
        if next.asked.is_some() {
            return;
        }
        let radius = self.config.trajectory.boat_radius;
        let mut obstacles = next.obstacles();
        let structure = VisibilityGraph::new(&obstacles, radius);
        self.retarget_blocked_sites(next, changes, &structure, &obstacles);
        let (free, trapped): (Vec<BoatAt>, Vec<BoatAt>) = next
            .boat_ids()
            .zip(&next.boats)
            .filter(|(_, b)| matches!(b.state, BoatState::Free { .. }))
            .filter_map(|(i, b)| b.pose.map(|p| (i, Point::new(p.x, p.y))))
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
                } => Some((SiteId(k), target)),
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
        let (planned, blocked): (Vec<BoatAt>, Vec<BoatAt>) = free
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
                .all(|&(_, g)| distance(g, target) >= self.config.trajectory.safety_distance);
            if spaced && graph.is_free(target) {
                goals.push((site, target));
            }
        }
        let query = TrajectoryQuery {
            id: next.next_request,
            free,
            planned,
            blocked,
            goals,
            obstacles,
            params: self.config.trajectory,
        };
        if query.planned.is_empty() || query.goals.is_empty() {
            self.plan_from_answer(next, changes, &query, None, now);
        } else {
            push(next, changes, Change::TrajectoriesAsked(query));
        }
    }

    /// The plans of the free boats from the trajectory planner's `answer` to the question that
    /// waits for it, as it stands at `now`: a boat no longer free is left alone, a boat sent to a
    /// site no longer open with the same target holds station. An answer to another question
    /// (asked before a restart, or already answered) changes nothing.
    pub fn answer_trajectories(
        &self,
        state: &State,
        answer: &TrajectoryAnswer,
        now: f64,
    ) -> Vec<Change> {
        let Some(query) = state.asked.as_ref().filter(|q| q.id == answer.id) else {
            return Vec::new();
        };
        let mut next = state.clone();
        let mut changes = Vec::new();
        self.plan_from_answer(&mut next, &mut changes, query, Some(answer), now);
        push(
            &mut next,
            &mut changes,
            Change::TrajectoriesAnswered { id: query.id },
        );
        changes
    }

    /// Asks the trajectory planner again for the free boats, as REPLAN does, once no question
    /// waits: after an answer that came while the state moved on.
    pub fn ask_again(&self, state: &State, now: f64) -> Vec<Change> {
        let mut next = state.clone();
        let mut changes = Vec::new();
        self.ask_trajectories(&mut next, &mut changes, now);
        changes
    }

    fn plan_from_answer(
        &self,
        next: &mut State,
        changes: &mut Vec<Change>,
        query: &TrajectoryQuery,
        answer: Option<&TrajectoryAnswer>,
        now: f64,
    ) {
        let goals_used = answer.map_or(0, |a| a.goals_used as usize);
        let radius = self.config.trajectory.boat_radius;
        let mut graph = None;
        for &(boat, start) in &query.free {
            let Some(b) = next.boat(boat) else {
                continue;
            };
            if !matches!(b.state, BoatState::Free { .. }) {
                continue;
            }
            let here = b.pose.map_or(start, |p| Point::new(p.x, p.y));
            let assigned = query
                .planned
                .iter()
                .position(|&(b, _)| b == boat)
                .and_then(|k| answer?.paths.get(k));
            let site = assigned
                .and_then(|a| a.goal)
                .map(|g| g as usize)
                .filter(|&g| g < goals_used)
                .and_then(|g| query.goals.get(g))
                .filter(|&&(site, target)| still_open(next, site, target))
                .map(|&(site, _)| site);
            let trajectory = assigned.and_then(|a| timed(&a.waypoints, now));
            let trajectory = match (site, trajectory) {
                (Some(_), Some(trajectory)) => trajectory,
                _ if query.blocked.iter().any(|&(b, _)| b == boat) => {
                    let graph =
                        graph.get_or_insert_with(|| VisibilityGraph::new(&query.obstacles, radius));
                    self.back_off(graph, here, now)
                }
                _ => vec![station(here, now)],
            };
            self.plan_free(next, changes, boat, site, trajectory, now);
        }
    }

    /// An open site's target chosen before a neighbouring piece docked may now lie inside that
    /// piece's clearance, where no boat can be sent: it is chosen again.
    pub(super) fn retarget_blocked_sites(
        &self,
        next: &mut State,
        changes: &mut Vec<Change>,
        structure: &VisibilityGraph,
        obstacles: &[ConvexPolygon],
    ) {
        for site in (0..next.sites.len()).map(SiteId) {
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
    pub(super) fn back_off(
        &self,
        graph: &VisibilityGraph,
        start: Point,
        now: f64,
    ) -> Vec<Waypoint> {
        match graph.nearest_free(start, ESCAPE_STEP_M, ESCAPE_REACH_M) {
            Some(way_out) => straight(start, way_out, now, self.config.trajectory.speed),
            None => vec![station(start, now)],
        }
    }

    /// Issues a free boat its `trajectory`, sent towards `site`.
    pub(super) fn plan_free(
        &self,
        next: &mut State,
        changes: &mut Vec<Change>,
        boat: BoatId,
        site: Option<SiteId>,
        trajectory: Vec<Waypoint>,
        now: f64,
    ) {
        if next.boats[boat].state != (BoatState::Free { site }) {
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
            boat: boat.0,
            seq: next.next_seq,
            issued_s: now,
            trajectory,
            mechanism: self.mechanism_for(next, boat),
        };
        push(next, changes, Change::Planned(plan));
    }

    /// The boats of `free` that start at least the safety distance from each other, taken
    /// greedily by their distance to the nearest target.
    pub(super) fn spaced(&self, free: &[BoatAt], open: &[(SiteId, Point)]) -> Vec<BoatId> {
        let nearest = |p: Point| {
            open.iter()
                .map(|&(_, t)| distance(t, p))
                .fold(f64::INFINITY, f64::min)
        };
        let mut order: Vec<BoatAt> = free.to_vec();
        order.sort_by(|a, b| nearest(a.1).total_cmp(&nearest(b.1)).then(a.0.cmp(&b.0)));
        let mut chosen: Vec<BoatAt> = Vec::new();
        for (boat, p) in order {
            if chosen
                .iter()
                .all(|&(_, q)| distance(q, p) >= self.config.trajectory.safety_distance)
            {
                chosen.push((boat, p));
            }
        }
        chosen.into_iter().map(|(boat, _)| boat).collect()
    }

    /// The trajectory of a docking, docked or returning boat for its current stage, starting
    /// now.
    pub(super) fn docking_trajectory(
        &self,
        state: &State,
        boat: BoatId,
        now: f64,
    ) -> Vec<Waypoint> {
        let b = &state.boats[boat];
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
}

pub(super) fn station(point: Point, now: f64) -> Waypoint {
    Waypoint {
        time_s: now,
        pose: Pose2::new(point.x, point.y, 0.0),
    }
}

pub(super) fn straight(from: Point, to: Point, now: f64, speed: f64) -> Vec<Waypoint> {
    let length = distance(from, to);
    if length < 1e-6 || speed.is_nan() || speed <= 0.0 {
        return vec![station(to, now)];
    }
    vec![station(from, now), station(to, now + length / speed)]
}

/// A planned trajectory (times from 0) as waypoints from `now`, heading 0, times strictly
/// increasing; `None` if it has no waypoint or one that is not finite.
pub(super) fn timed(points: &[TimedPlanePoint], now: f64) -> Option<Vec<Waypoint>> {
    let finite =
        |p: &TimedPlanePoint| p.t_s.is_finite() && p.point.x.is_finite() && p.point.y.is_finite();
    if points.is_empty() || !points.iter().all(finite) {
        return None;
    }
    let mut out: Vec<Waypoint> = Vec::with_capacity(points.len());
    for p in points {
        let time_s = now + p.t_s;
        if out.last().is_some_and(|w| time_s <= w.time_s) {
            continue;
        }
        out.push(station(Point::new(p.point.x, p.point.y), time_s));
    }
    Some(out)
}

/// Whether `site` is still open, waiting for a boat, with its target at `target`.
fn still_open(state: &State, site: SiteId, target: Point) -> bool {
    matches!(
        state.site(site).map(|s| &s.state),
        Some(SiteState::Active { target: t, docking: None, .. }) if *t == target
    )
}
