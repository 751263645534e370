//! The coordinator's model of the system (paper VI-A-1): boats, dock sites and obstacles.
//!
//! Everything here except the boats' poses is durable: it changes only through [`Change`]s, which
//! the journal commits before [`State::apply`] applies them. Poses come fresh from the cameras and
//! are never journaled.

use flotilla_messages::fleet::BoatPlan;
use flotilla_physics::Pose2;
use flotilla_planning::{Blueprint, Cell, ConvexPolygon, ModuleSize, Point, Position, SiteId};
use serde::{Deserialize, Serialize};

use crate::docking::Stage;

/// A boat's state in the coordinator (paper Fig. 10).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum BoatState {
    /// Managed by the trajectory planner; `site` is the active site it was last sent towards.
    Free { site: Option<SiteId> },
    /// Managed by the docking routine.
    Docking {
        site: SiteId,
        attempt: u32,
        stage: Stage,
        since_s: f64,
    },
    /// In the structure, holding its site.
    Docked { site: SiteId },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Boat {
    pub state: BoatState,
    /// Latest pose estimate; not durable.
    pub pose: Option<Pose2>,
    /// The last plan issued to it.
    pub plan: Option<BoatPlan>,
}

/// A dock site's state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum SiteState {
    Inactive,
    /// Open for occupancy: where a free boat is sent and the docked neighbours it must join
    /// (one or two; the second is joined at zero distance).
    Active {
        target: Point,
        neighbours: Vec<u32>,
        docking: Option<u32>,
    },
    Filled {
        boat: u32,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Site {
    pub state: SiteState,
    /// Where a module docked here sits (heading 0: long axis east-west, hooks north).
    pub location: Point,
}

/// Docking statistics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counters {
    pub dock_attempts: u64,
    pub dock_failures: u64,
}

/// One durable change; the journal holds them in order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Change {
    Boat {
        boat: u32,
        state: BoatState,
    },
    Site {
        site: SiteId,
        state: SiteState,
    },
    /// A dock attempt was judged.
    Judged {
        boat: u32,
        site: SiteId,
        success: bool,
    },
    /// A REPLAN result or docking command: this plan is issued to its boat.
    Planned(BoatPlan),
}

/// Boats, sites and what was issued.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    pub boats: Vec<Boat>,
    pub sites: Vec<Site>,
    /// Fixed pieces `##` of the blueprint: in the structure from the start.
    pub fixed: Vec<Point>,
    pub counters: Counters,
    pub next_seq: u64,
    pub module: ModuleSize,
}

impl State {
    /// Every site inactive and every boat free, with site locations placing `seed` at
    /// `seed_location`.
    pub fn new(blueprint: &Blueprint, seed: SiteId, seed_location: Point, boats: u32) -> State {
        let module = ModuleSize::POOL;
        let (sites, fixed) = site_locations(blueprint, seed, seed_location, module);
        State {
            boats: (0..boats)
                .map(|_| Boat {
                    state: BoatState::Free { site: None },
                    pose: None,
                    plan: None,
                })
                .collect(),
            sites: sites
                .into_iter()
                .map(|location| Site {
                    state: SiteState::Inactive,
                    location,
                })
                .collect(),
            fixed,
            counters: Counters::default(),
            next_seq: 1,
            module,
        }
    }

    pub fn apply(&mut self, change: &Change) {
        match change {
            Change::Boat { boat, state } => {
                if let Some(b) = self.boats.get_mut(*boat as usize) {
                    b.state = state.clone();
                }
            }
            Change::Site { site, state } => {
                if let Some(s) = self.sites.get_mut(*site) {
                    s.state = state.clone();
                }
            }
            Change::Judged { success, .. } => {
                self.counters.dock_attempts += 1;
                if !success {
                    self.counters.dock_failures += 1;
                }
            }
            Change::Planned(plan) => {
                self.next_seq = self.next_seq.max(plan.seq + 1);
                if let Some(b) = self.boats.get_mut(plan.boat as usize) {
                    b.plan = Some(plan.clone());
                }
            }
        }
    }

    pub fn filled(&self) -> usize {
        self.sites
            .iter()
            .filter(|s| matches!(s.state, SiteState::Filled { .. }))
            .count()
    }

    pub fn is_complete(&self) -> bool {
        self.filled() == self.sites.len()
    }

    /// The boat filling `site`, if any.
    pub fn boat_at(&self, site: SiteId) -> Option<u32> {
        match self.sites.get(site)?.state {
            SiteState::Filled { boat } => Some(boat),
            _ => None,
        }
    }

    /// Footprint of a module at `centre` (heading 0).
    pub fn footprint(&self, centre: Point) -> Option<ConvexPolygon> {
        let (hx, hy) = (self.module.length / 2.0, self.module.width / 2.0);
        ConvexPolygon::rectangle(
            Point::new(centre.x - hx, centre.y - hy),
            Point::new(centre.x + hx, centre.y + hy),
        )
        .ok()
    }

    /// Areas free boats may not enter (paper: every non-free boat and the cluster): the sites
    /// of docked and docking boats, docking boats where they are, and the fixed pieces.
    pub fn obstacles(&self) -> Vec<ConvexPolygon> {
        let mut centres: Vec<Point> = self.fixed.clone();
        for boat in &self.boats {
            match boat.state {
                BoatState::Free { .. } => {}
                BoatState::Docked { site } => {
                    centres.extend(self.sites.get(site).map(|s| s.location))
                }
                BoatState::Docking { site, .. } => {
                    centres.extend(self.sites.get(site).map(|s| s.location));
                    centres.extend(boat.pose.map(|p| Point::new(p.x, p.y)));
                }
            }
        }
        centres
            .into_iter()
            .filter_map(|c| self.footprint(c))
            .collect()
    }
}

/// The pool-frame location of every site and fixed piece when site `seed` sits at
/// `seed_location` (the launcher places the seed boat there).
pub fn site_locations(
    blueprint: &Blueprint,
    seed: SiteId,
    seed_location: Point,
    module: ModuleSize,
) -> (Vec<Point>, Vec<Point>) {
    let positions = blueprint.positions(module);
    let origin = positions
        .get(seed)
        .copied()
        .unwrap_or(Position { x: 0.0, y: 0.0 });
    let shift = |p: Position| {
        Point::new(
            p.x - origin.x + seed_location.x,
            p.y - origin.y + seed_location.y,
        )
    };
    let sites = positions.into_iter().map(shift).collect();
    let fixed = blueprint
        .fixed_pieces()
        .iter()
        .map(|&place| shift(blueprint.position_of(place, module)))
        .collect();
    (sites, fixed)
}

/// The sites that share a long side with `site` (north side first), as sites; fixed pieces left
/// out.
pub fn long_side_sites(
    blueprint: &Blueprint,
    site: SiteId,
) -> impl Iterator<Item = (SiteId, bool)> + '_ {
    let north = blueprint.north(site).map(|c| (c, true));
    let south = blueprint.south(site).map(|c| (c, false));
    north
        .chain(south)
        .filter_map(|(cell, is_north)| match cell {
            Cell::Site(s) => Some((s, is_north)),
            Cell::Fixed(_) => None,
        })
}
