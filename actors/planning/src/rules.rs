//! The three assembly rules as an incremental state: which sites are filled, and whether filling
//! one more keeps the rules now and leaves every unfilled site fillable later as far as can be
//! seen locally. Used by the level builder and to turn a fill order into a plan.
//!
//! Rules (issue 3): growth — a filled or fixed neighbour; no corridor — filled neighbours all on
//! one long side, except for closing sites (one side all fixed); no slot — not both end
//! neighbours filled. Because a row never docks, the no-slot rule means the filled pieces of a
//! row run (pieces end to end) must always be one interval: a gap could never be closed.

use crate::blueprint::{Blueprint, Cell, SiteId};

/// Static facts the rules need, derived once per blueprint.
#[derive(Clone, Debug)]
pub(crate) struct Topology {
    /// Row run of every site and its index in the run.
    pub run_of: Vec<(usize, usize)>,
    /// For every run: index range of its fixed pieces, if any (they must be contiguous).
    pub run_fixed: Vec<Option<(usize, usize)>>,
    /// Sites whose neighbours on one long side are all fixed (and at least one).
    pub closing_candidate: Vec<bool>,
    /// Land components touching each site across a long side.
    pub site_lands: Vec<Vec<usize>>,
    /// Sites touching each land component across a long side.
    pub land_sites: Vec<Vec<SiteId>>,
    /// Number of fixed neighbours north / south of every site.
    pub fixed_north: Vec<u8>,
    pub fixed_south: Vec<u8>,
}

/// Why a site can never be filled whatever the seed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Hopeless {
    /// Its row run holds fixed pieces on both sides of it: the last module of the gap would slot in.
    BetweenFixedInRow,
    /// Fixed pieces on both long sides, and neither side is all fixed: it would slide into a corridor.
    FixedOnBothSides,
}

impl Topology {
    pub fn new(blueprint: &Blueprint) -> Topology {
        let sites = blueprint.sites().len();
        let mut run_of = vec![(0, 0); sites];
        let mut run_fixed = Vec::new();
        // Runs start at pieces without a west end neighbour; walk east.
        let starts = (0..sites)
            .map(|id| Cell::Site(SiteId(id)))
            .chain((0..blueprint.fixed_pieces().len()).map(Cell::Fixed))
            .filter(|&cell| ends_of(blueprint, cell).0.is_none());
        for start in starts {
            let run = run_fixed.len();
            let mut fixed_range: Option<(usize, usize)> = None;
            let mut cell = Some(start);
            let mut index = 0;
            while let Some(current) = cell {
                match current {
                    Cell::Site(id) => run_of[id] = (run, index),
                    Cell::Fixed(_) => {
                        fixed_range =
                            Some(fixed_range.map_or((index, index), |(lo, _)| (lo, index)));
                    }
                }
                cell = ends_of(blueprint, current).1;
                index += 1;
            }
            // Sites between non-contiguous fixed pieces are reported as hopeless; keep the hull.
            run_fixed.push(fixed_range);
        }
        let closing_candidate = (0..sites)
            .map(SiteId)
            .map(|id| {
                let all_fixed = |cells: Vec<Cell>| {
                    !cells.is_empty() && cells.iter().all(|c| matches!(c, Cell::Fixed(_)))
                };
                all_fixed(blueprint.north(id).collect()) || all_fixed(blueprint.south(id).collect())
            })
            .collect();
        let land_of = land_components(blueprint);
        let lands = land_of.iter().copied().max().map_or(0, |max| max + 1);
        let mut site_lands = vec![Vec::new(); sites];
        let mut land_sites = vec![Vec::new(); lands];
        let mut fixed_north = vec![0; sites];
        let mut fixed_south = vec![0; sites];
        for id in (0..sites).map(SiteId) {
            for (cell, north) in blueprint
                .north(id)
                .map(|c| (c, true))
                .chain(blueprint.south(id).map(|c| (c, false)))
            {
                if let Cell::Fixed(piece) = cell {
                    let land = land_of[piece];
                    if !site_lands[id].contains(&land) {
                        site_lands[id].push(land);
                        land_sites[land].push(id);
                    }
                    if north {
                        fixed_north[id] += 1;
                    } else {
                        fixed_south[id] += 1;
                    }
                }
            }
        }
        Topology {
            run_of,
            run_fixed,
            closing_candidate,
            site_lands,
            land_sites,
            fixed_north,
            fixed_south,
        }
    }

    /// Sites that no plan can ever fill, with the reason.
    pub fn hopeless_sites(&self, blueprint: &Blueprint) -> Vec<(SiteId, Hopeless)> {
        let mut hopeless = Vec::new();
        for id in (0..blueprint.sites().len()).map(SiteId) {
            let (run, index) = self.run_of[id];
            if let Some((lo, hi)) = self.run_fixed[run] {
                if lo < index && index < hi {
                    hopeless.push((id, Hopeless::BetweenFixedInRow));
                    continue;
                }
            }
            if self.fixed_north[id] > 0 && self.fixed_south[id] > 0 && !self.closing_candidate[id] {
                hopeless.push((id, Hopeless::FixedOnBothSides));
            }
        }
        hopeless
    }
}

fn ends_of(blueprint: &Blueprint, cell: Cell) -> (Option<Cell>, Option<Cell>) {
    match cell {
        Cell::Site(id) => blueprint.ends(id),
        Cell::Fixed(id) => blueprint.fixed_ends(id),
    }
}

/// Fixed pieces touching each other (across a long side or end to end) form one land component.
fn land_components(blueprint: &Blueprint) -> Vec<usize> {
    let count = blueprint.fixed_pieces().len();
    let mut component = vec![usize::MAX; count];
    let mut next = 0;
    for start in 0..count {
        if component[start] != usize::MAX {
            continue;
        }
        component[start] = next;
        let mut stack = vec![start];
        while let Some(piece) = stack.pop() {
            let (west, east) = blueprint.fixed_ends(piece);
            let touching = blueprint
                .fixed_north(piece)
                .chain(blueprint.fixed_south(piece))
                .chain(west)
                .chain(east);
            for cell in touching {
                if let Cell::Fixed(other) = cell {
                    if component[other] == usize::MAX {
                        component[other] = next;
                        stack.push(other);
                    }
                }
            }
        }
        next += 1;
    }
    component
}

/// Why a site cannot be filled right now.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Refusal {
    /// Filled pieces of its row run are not next to it.
    NotNextInRow,
    /// Filled neighbours would be on both long sides.
    Corridor,
    /// Filling it would leave `victim` with filled neighbours on both long sides.
    Dooms(SiteId),
}

/// Filled sites and the counters the rules read; `fill`/`unfill` are O(1) (unfill in reverse order).
#[derive(Clone, Debug)]
pub(crate) struct Growth<'a> {
    pub blueprint: &'a Blueprint,
    pub topology: &'a Topology,
    /// Step at which each site was filled (`UNFILLED` if not).
    pub step: Vec<u32>,
    north_filled: Vec<u8>,
    south_filled: Vec<u8>,
    /// Filled interval (index range) of each run; fixed pieces count as filled.
    interval: Vec<Option<(usize, usize)>>,
    /// Site that joined each land component to the structure, and at which step.
    joined_by: Vec<Option<(SiteId, u32)>>,
    pub filled_count: usize,
}

pub(crate) const UNFILLED: u32 = u32::MAX;

impl<'a> Growth<'a> {
    pub fn new(blueprint: &'a Blueprint, topology: &'a Topology) -> Growth<'a> {
        Growth {
            blueprint,
            topology,
            step: vec![UNFILLED; blueprint.sites().len()],
            north_filled: topology.fixed_north.clone(),
            south_filled: topology.fixed_south.clone(),
            interval: topology.run_fixed.clone(),
            joined_by: vec![None; topology.land_sites.len()],
            filled_count: 0,
        }
    }

    pub fn is_filled(&self, site: SiteId) -> bool {
        self.step[site] != UNFILLED
    }

    /// Land component touching `site` that joined the structure before `step`.
    pub fn joined_land_before(&self, site: SiteId, step: u32) -> Option<(SiteId, u32)> {
        self.topology.site_lands[site]
            .iter()
            .filter_map(|&land| self.joined_by[land])
            .find(|&(_, joined)| joined < step)
    }

    /// Whether `site` has a neighbour filled before `step`, or joined land.
    pub fn has_growth_before(&self, site: SiteId, step: u32) -> bool {
        let earlier = |cell: Cell| matches!(cell, Cell::Site(id) if self.step[id] < step);
        self.blueprint
            .north(site)
            .chain(self.blueprint.south(site))
            .any(earlier)
            || self.joined_land_before(site, step).is_some()
    }

    /// Rule 2 for `site` given the current counters (which may include same-step sites).
    pub fn sides_ok(&self, site: SiteId) -> bool {
        self.topology.closing_candidate[site]
            || self.north_filled[site] == 0
            || self.south_filled[site] == 0
    }

    /// Rule 3 for a site given what is filled now.
    pub fn ends_ok(&self, site: SiteId) -> bool {
        let (west, east) = self.blueprint.ends(site);
        !(self.cell_filled(west) && self.cell_filled(east))
    }

    fn cell_filled(&self, cell: Option<Cell>) -> bool {
        match cell {
            None => false,
            Some(Cell::Fixed(_)) => true,
            Some(Cell::Site(id)) => self.is_filled(id),
        }
    }

    /// Whether filling `site` now keeps the rules and dooms no neighbour (growth not checked).
    pub fn check(&self, site: SiteId) -> Result<(), Refusal> {
        let (run, index) = self.topology.run_of[site];
        if let Some((lo, hi)) = self.interval[run] {
            if index + 1 != lo && index != hi + 1 {
                return Err(Refusal::NotNextInRow);
            }
        }
        if !self.sides_ok(site) {
            return Err(Refusal::Corridor);
        }
        // A neighbour north of `site` would gain a filled south neighbour, and vice versa.
        for (cell, site_is_south_of_it) in self.long_sides(site) {
            if let Cell::Site(victim) = cell {
                if self.is_filled(victim) || self.topology.closing_candidate[victim] {
                    continue;
                }
                let other_side = if site_is_south_of_it {
                    self.north_filled[victim]
                } else {
                    self.south_filled[victim]
                };
                if other_side > 0 {
                    return Err(Refusal::Dooms(victim));
                }
            }
        }
        Ok(())
    }

    fn long_sides(&self, site: SiteId) -> impl Iterator<Item = (Cell, bool)> + '_ {
        let north = self.blueprint.north(site).map(|c| (c, true));
        north.chain(self.blueprint.south(site).map(|c| (c, false)))
    }

    pub fn fill(&mut self, site: SiteId, step: u32) {
        debug_assert!(!self.is_filled(site));
        self.step[site] = step;
        self.filled_count += 1;
        for (cell, site_is_south_of_it) in self.long_sides(site).collect::<smallvec::Neighbours>() {
            if let Cell::Site(other) = cell {
                if site_is_south_of_it {
                    self.south_filled[other] += 1;
                } else {
                    self.north_filled[other] += 1;
                }
            }
        }
        let (run, index) = self.topology.run_of[site];
        self.interval[run] = Some(match self.interval[run] {
            None => (index, index),
            Some((lo, hi)) => (lo.min(index), hi.max(index)),
        });
        for &land in &self.topology.site_lands[site] {
            if self.joined_by[land].is_none() {
                self.joined_by[land] = Some((site, step));
            }
        }
    }

    /// Undoes the latest `fill` (in reverse order of filling).
    pub fn unfill(&mut self, site: SiteId) {
        self.step[site] = UNFILLED;
        self.filled_count -= 1;
        for (cell, site_is_south_of_it) in self.long_sides(site).collect::<smallvec::Neighbours>() {
            if let Cell::Site(other) = cell {
                if site_is_south_of_it {
                    self.south_filled[other] -= 1;
                } else {
                    self.north_filled[other] -= 1;
                }
            }
        }
        let (run, index) = self.topology.run_of[site];
        self.interval[run] = match self.interval[run] {
            Some((lo, hi)) if lo == hi => None,
            Some((lo, hi)) if index == lo => Some((lo + 1, hi)),
            Some((lo, hi)) => Some((lo, hi - 1)),
            None => None,
        };
        for &land in &self.topology.site_lands[site] {
            if self.joined_by[land].is_some_and(|(by, _)| by == site) {
                self.joined_by[land] = None;
            }
        }
    }

    /// Sites whose status may change when `site` is filled: long-side and end neighbours, and
    /// the sites of land it joins.
    pub fn affected_by(&self, site: SiteId, out: &mut Vec<SiteId>) {
        let (west, east) = self.blueprint.ends(site);
        for cell in self
            .blueprint
            .north(site)
            .chain(self.blueprint.south(site))
            .chain(west)
            .chain(east)
        {
            if let Cell::Site(id) = cell {
                out.push(id);
            }
        }
        for &land in &self.topology.site_lands[site] {
            if self.joined_by[land].is_some_and(|(by, _)| by == site) {
                out.extend_from_slice(&self.topology.land_sites[land]);
            }
        }
    }
}

/// A fixed-capacity neighbour list (at most four long-side neighbours), to avoid allocating.
mod smallvec {
    use crate::blueprint::Cell;

    #[derive(Default)]
    pub struct Neighbours {
        cells: [Option<(Cell, bool)>; 4],
        len: usize,
    }

    impl FromIterator<(Cell, bool)> for Neighbours {
        fn from_iter<I: IntoIterator<Item = (Cell, bool)>>(iter: I) -> Self {
            let mut list = Neighbours::default();
            for item in iter {
                list.cells[list.len] = Some(item);
                list.len += 1;
            }
            list
        }
    }

    impl IntoIterator for Neighbours {
        type Item = (Cell, bool);
        type IntoIter = std::iter::Flatten<std::array::IntoIter<Option<(Cell, bool)>, 4>>;
        fn into_iter(self) -> Self::IntoIter {
            self.cells.into_iter().flatten()
        }
    }
}
