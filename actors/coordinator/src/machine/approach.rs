//! Where a site is docked from: its approach side, target and standoff points, the lane a
//! docking boat sweeps and the neighbours it joins.

use flotilla_model::Pose2;
use flotilla_planning::{Cell, ConvexPolygon, Point, SiteId, VisibilityGraph};

use super::{distance, push, Machine, STANDOFF_CLEARANCE_M};
use crate::docking::{self, DockView};
use crate::state::{long_side_cells, Approach, Change, Neighbour, SiteState, State};

/// How far beyond the structure's corner a point counts as open water: more than any boat
/// radius the obstacles are inflated by.
const OPEN_WATER_MARGIN_M: f64 = 2.0;
/// ...at most this far beyond the first candidate.
const ROW_TARGET_SEARCH_M: f64 = 2.0;
/// A closing site's target point is searched outwards along the row's axis in these steps...
const ROW_TARGET_STEP_M: f64 = 0.05;
/// A target point from which a boat cannot see its standoff point is searched along the
/// standoff point's line in these steps, up to `ROW_TARGET_SEARCH_M` each way.
const STANDOFF_LINE_STEP_M: f64 = 0.1;

impl Machine {
    pub(super) fn dock_view(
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
    pub(super) fn approaches(&self, state: &State, site: SiteId) -> Vec<Approach> {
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
            tracing::warn!(target: "flotilla::coordinator", site = site.index(), "closing site with no open end; approaching from the south");
            order.push(Approach::FromSouth);
        }
        order
    }

    /// The approach to dock `site` from and its target point: the first of
    /// [`Machine::approaches`] whose target a boat can reach from open water (a side facing an
    /// enclosed basin or a one-module gap has none), else the first with its target as it is.
    pub(super) fn approach_and_target(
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
    pub(super) fn standoff_clear(&self, state: &State, site: SiteId, approach: Approach) -> bool {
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
    pub(super) fn open_ends(&self, state: &State, site: SiteId) -> Vec<Approach> {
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
    pub(super) fn along_row(
        &self,
        state: &State,
        site: SiteId,
        approach: Approach,
    ) -> (Vec<SiteId>, bool) {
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
    pub(super) fn lane(&self, state: &State, site: SiteId, approach: Approach) -> Vec<SiteId> {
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
    pub(super) fn neighbours_for(
        &self,
        state: &State,
        site: SiteId,
        approach: Approach,
    ) -> Vec<Neighbour> {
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
    pub(super) fn activate_open_sites(&self, next: &mut State, changes: &mut Vec<Change>) {
        let obstacles = next.obstacles();
        let graph = VisibilityGraph::new(&obstacles, self.config.trajectory.boat_radius);
        for site in (0..next.sites.len()).map(SiteId) {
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
                .map(|(other, s)| (SiteId(other), s))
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
    pub(super) fn target_for(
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
                .all(|o| distance(*o, p) >= self.config.trajectory.safety_distance)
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
}

/// Whether a boat can get to `target` from open water: it is free, and a path leads there from
/// beyond every obstacle (not from inside an enclosed basin or a gap no boat fits).
pub(super) fn reachable(
    graph: &VisibilityGraph,
    obstacles: &[ConvexPolygon],
    target: Point,
) -> bool {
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
