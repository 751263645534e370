//! The coordinator's model of the system (paper VI-A-1): boats, dock sites and obstacles.
//!
//! Everything here except the boats' poses is durable: it changes only through [`Change`]s, which
//! the journal commits before [`State::apply`] applies them. Poses come fresh from the cameras and
//! are never journaled.

use flotilla_messages::fleet::BoatPlan;
use flotilla_model::{BoatId, Pose2};
use flotilla_planning::{Blueprint, Cell, ConvexPolygon, ModuleSize, Point, Position, SiteId};
use serde::{Deserialize, Serialize};

use crate::docking::Stage;
use crate::trajectories::TrajectoryQuery;

/// A boat's state in the coordinator (paper Fig. 10).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum BoatState {
    /// Managed by the trajectory planner; `site` is the active site it was last sent towards.
    Free {
        /// The active site it was last sent towards, if any.
        site: Option<SiteId>,
    },
    /// Managed by the docking routine.
    Docking {
        /// The site it docks at.
        site: SiteId,
        /// Which attempt it is at this site (0 is the first).
        attempt: u32,
        /// Where it is in the routine.
        stage: Stage,
        /// When it entered that stage (s of fleet time).
        since_s: f64,
    },
    /// In the structure, holding its site.
    Docked {
        /// The site it holds.
        site: SiteId,
    },
    /// To be replaced at `site` by a passive module and put back at `home` (by the pool, as the
    /// paper's operator did by hand); it holds its site until then, and is free once seen at
    /// home.
    Returning {
        /// The site it holds until it is replaced.
        site: SiteId,
        /// Where it is put back.
        home: Pose2,
    },
}

impl BoatState {
    /// The site the state is about, if any.
    pub fn site(&self) -> Option<SiteId> {
        match self {
            BoatState::Free { site } => *site,
            BoatState::Docking { site, .. }
            | BoatState::Docked { site }
            | BoatState::Returning { site, .. } => Some(*site),
        }
    }
}

/// A boat as the coordinator knows it.
#[derive(Clone, Debug, PartialEq)]
pub struct Boat {
    /// Where it is in the assembly.
    pub state: BoatState,
    /// Latest pose estimate; not durable.
    pub pose: Option<Pose2>,
    /// The last plan issued to it.
    pub plan: Option<BoatPlan>,
    /// Where it goes back to when recycled (from the genesis; `None` if not given).
    pub home: Option<Pose2>,
}

/// What holds a filled site.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Holder {
    /// The motile boat of this id.
    Boat(BoatId),
    /// A passive module (no thrusters) that replaced a recycled boat.
    Module,
}

/// A piece in the structure that a docking boat joins.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Neighbour {
    /// The boat of this id, docked in the structure.
    Boat(BoatId),
    /// A fixed piece `##`, by index into [`Blueprint::fixed_pieces`].
    Fixed(usize),
    /// The passive module at this site.
    Module(SiteId),
}

/// The side a docking boat comes from: across a long side, or along the row from an end (a
/// closing site, with pieces on both long sides, or a site with no room to wait across its
/// free side).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Approach {
    /// Across the south long side.
    FromSouth,
    /// Across the north long side.
    FromNorth,
    /// Along the row from the west end.
    FromWest,
    /// Along the row from the east end.
    FromEast,
}

impl Approach {
    /// Whether the boat slides in along its row.
    pub fn along_row(self) -> bool {
        matches!(self, Approach::FromWest | Approach::FromEast)
    }

    /// Unit vector from the site centre towards the side the boat comes from.
    pub fn outward(self) -> Point {
        match self {
            Approach::FromSouth => Point::new(0.0, -1.0),
            Approach::FromNorth => Point::new(0.0, 1.0),
            Approach::FromWest => Point::new(-1.0, 0.0),
            Approach::FromEast => Point::new(1.0, 0.0),
        }
    }
}

/// A dock site's state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum SiteState {
    /// Not open yet: some of its plan parents are not filled.
    Inactive,
    /// Open for occupancy: where a free boat is sent, the side it docks from and the neighbours
    /// it must join (one or two; the second is joined at zero distance).
    Active {
        /// The target point a free boat is sent to.
        target: Point,
        /// The side the boat docks from.
        approach: Approach,
        /// The pieces to join, the second (if any) at zero distance.
        neighbours: Vec<Neighbour>,
        /// The boat docking there now, if any.
        docking: Option<BoatId>,
    },
    /// A module is docked there.
    Filled {
        /// What holds it.
        by: Holder,
    },
}

/// A dock site of the blueprint.
#[derive(Clone, Debug, PartialEq)]
pub struct Site {
    /// Whether it is open, filled or neither.
    pub state: SiteState,
    /// Where a module docked here sits (heading 0: long axis east-west, hooks north).
    pub location: Point,
}

/// Docking statistics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counters {
    /// Dock attempts judged.
    pub dock_attempts: u64,
    /// Dock attempts judged failed.
    pub dock_failures: u64,
    /// Filled sites whose module was sensed gone from them.
    pub sites_lost: u64,
    /// Fills of sites that had been lost before.
    pub refills: u64,
}

/// One durable change; the journal holds them in order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Change {
    /// A boat's state changed.
    Boat {
        /// The boat.
        boat: BoatId,
        /// Its new state.
        state: BoatState,
    },
    /// A site's state changed.
    Site {
        /// The site.
        site: SiteId,
        /// Its new state.
        state: SiteState,
    },
    /// A dock attempt was judged.
    Judged {
        /// The boat that docked.
        boat: BoatId,
        /// The site it docked at.
        site: SiteId,
        /// Whether it was judged docked.
        success: bool,
    },
    /// A REPLAN result or docking command: this plan is issued to its boat.
    Planned(BoatPlan),
    /// The docked `boat` is replaced at `site` by a passive module and returns to its home
    /// (a phase of the assembly is over).
    Recycled {
        /// The boat replaced.
        boat: BoatId,
        /// The site it held.
        site: SiteId,
    },
    /// The filled `site`'s module was not sensed there for a while (drifted, knocked off,
    /// taken out): the site is open again and a boat that held it is free.
    Lost {
        /// The site lost.
        site: SiteId,
        /// What held it.
        holder: Holder,
    },
    /// REPLAN asked the trajectory planner this; it waits for the answer.
    TrajectoriesAsked(TrajectoryQuery),
    /// The answer to the request `id` came and was acted on.
    TrajectoriesAnswered {
        /// The request answered.
        id: u64,
    },
}

/// Boats, sites and what was issued.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    /// Every boat, by id.
    pub boats: Vec<Boat>,
    /// Every dock site, by site id.
    pub sites: Vec<Site>,
    /// Fixed pieces `##` of the blueprint: in the structure from the start.
    pub fixed: Vec<Point>,
    /// Docking statistics.
    pub counters: Counters,
    /// The sequence number the next issued plan gets.
    pub next_seq: u64,
    /// The module's size, which sets the sites' spacing.
    pub module: ModuleSize,
    /// Sites lost once; a fill of one is a refill.
    pub lost: Vec<bool>,
    /// The passive modules the cameras see now, by module id; not durable.
    pub modules: Vec<(u32, Pose2)>,
    /// Since when each filled site's module has not been sensed in place; not durable.
    pub missing_since: Vec<Option<f64>>,
    /// The trajectory question waiting for its answer.
    pub asked: Option<TrajectoryQuery>,
    /// The id the next trajectory request gets.
    pub next_request: u64,
}

impl State {
    /// Every site inactive and every boat free, with site locations placing `seed` at
    /// `seed_location`; `homes` (one per boat, or none) are where recycled boats return.
    pub fn new(
        blueprint: &Blueprint,
        seed: SiteId,
        seed_location: Point,
        boats: u32,
        homes: &[Pose2],
    ) -> State {
        let module = ModuleSize::POOL;
        let (sites, fixed) = site_locations(blueprint, seed, seed_location, module);
        let site_count = sites.len();
        State {
            boats: (0..boats as usize)
                .map(|b| Boat {
                    state: BoatState::Free { site: None },
                    pose: None,
                    plan: None,
                    home: homes.get(b).copied(),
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
            lost: vec![false; site_count],
            modules: Vec::new(),
            missing_since: vec![None; site_count],
            asked: None,
            next_request: 1,
        }
    }

    /// Applies one journaled change.
    pub fn apply(&mut self, change: &Change) {
        match change {
            Change::Boat { boat, state } => {
                if let Some(b) = self.boat_mut(*boat) {
                    b.state = state.clone();
                }
            }
            Change::Site { site, state } => {
                if let Some(s) = self.sites.get_mut(site.index()) {
                    let filling = !matches!(s.state, SiteState::Filled { .. })
                        && matches!(state, SiteState::Filled { .. });
                    if filling && self.lost.get(site.index()) == Some(&true) {
                        self.counters.refills += 1;
                    }
                    s.state = state.clone();
                }
            }
            Change::Lost { site, holder } => {
                if let Some(s) = self.sites.get_mut(site.index()) {
                    s.state = SiteState::Inactive;
                    self.counters.sites_lost += 1;
                }
                if let Some(lost) = self.lost.get_mut(site.index()) {
                    *lost = true;
                }
                if let Some(missing) = self.missing_since.get_mut(site.index()) {
                    *missing = None;
                }
                if let Holder::Boat(boat) = holder {
                    if let Some(b) = self.boat_mut(*boat) {
                        if b.state == (BoatState::Docked { site: *site }) {
                            b.state = BoatState::Free { site: None };
                        }
                    }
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
                if let Some(b) = self.boat_mut(BoatId(plan.boat)) {
                    b.plan = Some(plan.clone());
                }
            }
            Change::TrajectoriesAsked(query) => {
                self.next_request = self.next_request.max(query.id + 1);
                self.asked = Some(query.clone());
            }
            Change::TrajectoriesAnswered { id } => {
                if self.asked.as_ref().is_some_and(|q| q.id == *id) {
                    self.asked = None;
                }
            }
            Change::Recycled { boat, site } => {
                if let Some(s) = self.site_mut(*site) {
                    s.state = SiteState::Filled { by: Holder::Module };
                }
                if let Some(b) = self.boat_mut(*boat) {
                    if let Some(home) = b.home {
                        b.state = BoatState::Returning { site: *site, home };
                    }
                }
            }
        }
    }

    /// The boat `id`, if the fleet has it: ids come from messages too, so one the state does
    /// not know is an answer, never a panic.
    pub fn boat(&self, id: BoatId) -> Option<&Boat> {
        self.boats.get(id.index())
    }

    /// The boat `id` to change, if the fleet has it (see [`State::boat`]).
    pub fn boat_mut(&mut self, id: BoatId) -> Option<&mut Boat> {
        self.boats.get_mut(id.index())
    }

    /// The site `id`, if the blueprint has it: ids come from messages too (a planner's answer),
    /// so one out of range is an answer, never a panic.
    pub fn site(&self, id: SiteId) -> Option<&Site> {
        self.sites.get(id.index())
    }

    /// The site `id` to change, if the blueprint has it (see [`State::site`]).
    pub fn site_mut(&mut self, id: SiteId) -> Option<&mut Site> {
        self.sites.get_mut(id.index())
    }

    /// Every boat's id, in order.
    pub fn boat_ids(&self) -> impl Iterator<Item = BoatId> + '_ {
        (0..self.boats.len()).map(|b| BoatId(b as u32))
    }

    /// Every site's id, in order.
    pub fn site_ids(&self) -> impl Iterator<Item = SiteId> + '_ {
        (0..self.sites.len()).map(SiteId)
    }

    /// Sites filled now.
    pub fn filled(&self) -> usize {
        self.sites
            .iter()
            .filter(|s| matches!(s.state, SiteState::Filled { .. }))
            .count()
    }

    /// Whether every site is filled.
    pub fn is_complete(&self) -> bool {
        self.filled() == self.sites.len()
    }

    /// The boat filling `site`, if any.
    pub fn boat_at(&self, site: SiteId) -> Option<BoatId> {
        match self.site(site)?.state {
            SiteState::Filled {
                by: Holder::Boat(boat),
            } => Some(boat),
            _ => None,
        }
    }

    /// Whether `site` holds a boat or a module.
    pub fn is_filled(&self, site: SiteId) -> bool {
        self.site(site)
            .is_some_and(|s| matches!(s.state, SiteState::Filled { .. }))
    }

    /// `cell` as a piece in the structure, if it is one now.
    pub fn neighbour_at(&self, cell: Cell) -> Option<Neighbour> {
        match cell {
            Cell::Fixed(piece) => Some(Neighbour::Fixed(piece)),
            Cell::Site(site) => match self.site(site)?.state {
                SiteState::Filled {
                    by: Holder::Boat(boat),
                } => Some(Neighbour::Boat(boat)),
                SiteState::Filled { by: Holder::Module } => Some(Neighbour::Module(site)),
                _ => None,
            },
        }
    }

    /// Where `neighbour` is meant to sit, and its pose for judging a dock against it: a boat's
    /// or a module's latest estimate (a module's nominal place while none is sensed there); a
    /// fixed piece's nominal place.
    pub fn neighbour_pose(&self, neighbour: Neighbour) -> Option<(Point, Pose2)> {
        let at_rest = |p: Point| Some((p, Pose2::new(p.x, p.y, 0.0)));
        match neighbour {
            Neighbour::Fixed(piece) => at_rest(*self.fixed.get(piece)?),
            Neighbour::Module(site) => {
                let location = self.site(site)?.location;
                match self.module_near(location, MODULE_MATCH_M) {
                    Some(pose) => Some((location, pose)),
                    None => at_rest(location),
                }
            }
            Neighbour::Boat(boat) => {
                let b = self.boat(boat)?;
                let BoatState::Docked { site } = b.state else {
                    return None;
                };
                Some((self.site(site)?.location, b.pose?))
            }
        }
    }

    /// The sensed passive module nearest `at`, if one lies within `within` metres.
    pub fn module_near(&self, at: Point, within: f64) -> Option<Pose2> {
        self.modules
            .iter()
            .map(|&(_, pose)| pose)
            .filter(|pose| (pose.x - at.x).hypot(pose.y - at.y) <= within)
            .min_by(|a, b| {
                let d = |p: &Pose2| (p.x - at.x).hypot(p.y - at.y);
                d(a).total_cmp(&d(b))
            })
    }

    /// Whether filled `site`'s module is sensed within `within` metres of it (see
    /// [`State::holder_offset`]); a site not filled counts as in place.
    pub fn holder_in_place(&self, site: SiteId, within: f64) -> bool {
        match self.site(site).map(|s| &s.state) {
            Some(SiteState::Filled { .. }) => self.holder_offset(site).is_some_and(|d| d <= within),
            Some(_) => true,
            None => false,
        }
    }

    /// How far filled `site`'s module is sensed from the site's centre: the boat holding it (or
    /// still returning from it, until the pool swaps it), or the nearest passive module. `None`
    /// when the site is not filled or its module is not sensed.
    pub fn holder_offset(&self, site: SiteId) -> Option<f64> {
        let s = self.site(site)?;
        let from = |pose: &Pose2| (pose.x - s.location.x).hypot(pose.y - s.location.y);
        match s.state {
            SiteState::Filled {
                by: Holder::Boat(boat),
            } => self.boat(boat)?.pose.map(|p| from(&p)),
            SiteState::Filled { by: Holder::Module } => {
                let module = self.modules.iter().map(|(_, pose)| from(pose));
                let returning = self.boats.iter().filter_map(|b| match b.state {
                    BoatState::Returning { site: at, .. } if at == site => b.pose.map(|p| from(&p)),
                    _ => None,
                });
                module.chain(returning).min_by(f64::total_cmp)
            }
            _ => None,
        }
    }

    /// Footprint of a module at `centre` (heading 0).
    pub fn footprint(&self, centre: Point) -> Option<ConvexPolygon> {
        let (hx, hy) = (self.module.length / 2.0, self.module.width / 2.0);
        ConvexPolygon::spanning(
            Point::new(centre.x - hx, centre.y - hy),
            Point::new(centre.x + hx, centre.y + hy),
        )
        .ok()
    }

    /// Areas free boats may not enter (paper: every non-free boat and the cluster): filled
    /// sites (boats or modules), the sites of docking boats and those boats where they are, and
    /// the fixed pieces.
    pub fn obstacles(&self) -> Vec<ConvexPolygon> {
        self.occupied()
            .into_iter()
            .filter_map(|c| self.footprint(c))
            .collect()
    }

    /// The centres of the obstacles' footprints (see [`State::obstacles`]).
    pub fn occupied(&self) -> Vec<Point> {
        let mut centres: Vec<Point> = self.fixed.clone();
        for site in &self.sites {
            match site.state {
                SiteState::Inactive | SiteState::Active { docking: None, .. } => {}
                SiteState::Filled { .. } => centres.push(site.location),
                SiteState::Active {
                    docking: Some(boat),
                    ..
                } => {
                    centres.push(site.location);
                    centres.extend(
                        self.boat(boat)
                            .and_then(|b| b.pose)
                            .map(|p| Point::new(p.x, p.y)),
                    );
                }
            }
        }
        centres
    }
}

/// A sensed module stands for a site's module within this distance of its place.
pub const MODULE_MATCH_M: f64 = 0.1;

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
        .get(seed.index())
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

/// The cells (sites and fixed pieces) that share a long side with `site`, north side first,
/// each with whether it is on the north side.
pub fn long_side_cells(
    blueprint: &Blueprint,
    site: SiteId,
) -> impl Iterator<Item = (Cell, bool)> + '_ {
    let north = blueprint.north(site).map(|c| (c, true));
    let south = blueprint.south(site).map(|c| (c, false));
    north.chain(south)
}

#[cfg(test)]
mod tests {
    use flotilla_messages::fleet::BoatPlan;
    use flotilla_model::MechanismCommand;

    use super::*;

    const ISLAND: &str = " [][]\n[][][]\n []\n";

    fn island() -> State {
        let blueprint = Blueprint::parse(ISLAND).unwrap();
        State::new(&blueprint, SiteId(3), Point::new(0.0, 0.0), 6, &[])
    }

    #[test]
    fn a_lookup_of_a_boat_or_site_the_state_does_not_know_is_none_not_a_panic() {
        let state = island();
        assert!(state.boat(BoatId(5)).is_some());
        assert!(state.boat(BoatId(6)).is_none());
        assert!(state.boat(BoatId(999)).is_none());
        assert!(state.site(SiteId(5)).is_some());
        assert!(state.site(SiteId(6)).is_none());
        assert_eq!(state.boat_at(SiteId(999)), None);
        assert!(!state.is_filled(SiteId(999)));
        assert!(!state.holder_in_place(SiteId(999), 1.0));
        assert_eq!(state.holder_offset(SiteId(999)), None);
        assert_eq!(state.neighbour_at(Cell::Site(SiteId(999))), None);
        assert_eq!(state.neighbour_pose(Neighbour::Boat(BoatId(999))), None);
        assert_eq!(state.neighbour_pose(Neighbour::Module(SiteId(999))), None);
        assert_eq!(state.boat_ids().count(), 6);
        assert_eq!(state.site_ids().last(), Some(SiteId(5)));
    }

    #[test]
    fn a_change_naming_a_boat_or_site_the_state_does_not_know_changes_nothing_not_a_panic() {
        let mut state = island();
        let before = state.clone();
        let (boat, site) = (BoatId(999), SiteId(999));
        for change in [
            Change::Boat {
                boat,
                state: BoatState::Docked { site: SiteId(0) },
            },
            Change::Site {
                site,
                state: SiteState::Filled {
                    by: Holder::Boat(BoatId(0)),
                },
            },
            Change::Lost {
                site,
                holder: Holder::Boat(boat),
            },
            Change::Recycled { boat, site },
            Change::Planned(BoatPlan {
                boat: boat.0,
                seq: 0,
                issued_s: 0.0,
                trajectory: Vec::new(),
                mechanism: MechanismCommand::default(),
            }),
        ] {
            state.apply(&change);
        }
        assert_eq!(state, before);
    }

    #[test]
    fn journaled_changes_keep_the_bytes_of_bare_integer_ids() {
        // Journals written while boats were `u32` and sites `usize` must still load: a change
        // is its variant's index, then each id as the bare integer's varint.
        let judged = Change::Judged {
            boat: BoatId(3),
            site: SiteId(300),
            success: true,
        };
        let bytes = [2, 3, 0xac, 0x02, 1];
        assert_eq!(postcard::to_allocvec(&judged).unwrap(), bytes);
        assert_eq!(postcard::from_bytes::<Change>(&bytes).unwrap(), judged);
        let filled = Change::Site {
            site: SiteId(5),
            state: SiteState::Filled {
                by: Holder::Boat(BoatId(200)),
            },
        };
        let bytes = [1, 5, 2, 0, 0xc8, 0x01];
        assert_eq!(postcard::to_allocvec(&filled).unwrap(), bytes);
        assert_eq!(postcard::from_bytes::<Change>(&bytes).unwrap(), filled);
    }
}
