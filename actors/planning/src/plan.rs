//! Assembly plans (paper V-A): a DAG over the sites rooted at the seed, valid for every order of
//! filling consistent with it.
//!
//! The plan is built by the greedy level builder and, where it stalls, by a backtracking
//! search. Both give every site a step (a round, or a position in
//! one order); the DAG then orders every pair of interacting sites (long-side or end neighbours)
//! filled at different steps, so every linear extension sees, at each site, exactly the
//! neighbours the builder saw. Pairs filled in the same round stay unordered: the builder only
//! puts them together when either order keeps the rules.
//!
//! Fixed pieces are not sites: they appear in no list of the plan and are in the structure from
//! the start. The builder lets a site grow from fixed land only once a filled site touches that
//! land (the structure grows as one piece); the plan then has an edge from that site.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::blueprint::{Blueprint, Cell, SiteId};
use crate::eccentricity;
use crate::levels::{self, Filled};
use crate::rules::{Growth, Hopeless, Refusal, Topology};
use crate::search::{self, Outcome, SearchLimits};

/// An assembly plan. `edges` are `[parent, child]`: the child may be filled only after the
/// parent. `levels[k]` holds the sites whose longest precedence chain from the seed has k edges;
/// `height` is the number of levels minus one. `closing` lists the sites that may be filled with
/// neighbours on both long sides because one side is all fixed pieces.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Plan {
    pub seed: SiteId,
    pub edges: Vec<[SiteId; 2]>,
    pub levels: Vec<Vec<SiteId>>,
    pub height: usize,
    pub closing: Vec<SiteId>,
}

impl Plan {
    /// Level of every site, by id.
    pub fn level_of(&self, sites: usize) -> Vec<usize> {
        let mut level = vec![0; sites];
        for (k, ids) in self.levels.iter().enumerate() {
            for &id in ids {
                if id < sites {
                    level[id] = k;
                }
            }
        }
        level
    }
}

/// Why there is no plan.
#[derive(Clone, Debug, Error, PartialEq, Eq)]
pub enum PlanError {
    #[error("site {seed} does not exist: the blueprint has {sites} sites (0 to {})", sites.saturating_sub(1))]
    UnknownSeed { seed: SiteId, sites: usize },
    #[error("no valid plan exists for any seed because site {site} (line {line}, column {column}) {reason}")]
    Hopeless {
        site: SiteId,
        line: usize,
        column: usize,
        reason: HopelessReason,
    },
    #[error("no valid plan exists for seed {seed} because {reason}")]
    NoPlan { seed: SiteId, reason: DeadEnd },
    #[error("no plan found for seed {seed}: the backtracking search gave up after {states} partial structures (raise the search limit)")]
    GaveUp { seed: SiteId, states: usize },
    #[error("{} for any seed; for example: {example}", if *.proven { "no valid plan exists" } else { "no plan found" })]
    NoSeed {
        proven: bool,
        example: Box<PlanError>,
    },
}

/// Why a site can never be filled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HopelessReason {
    BetweenFixedInRow,
    FixedOnBothSides,
}

impl std::fmt::Display for HopelessReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            HopelessReason::BetweenFixedInRow => {
                write!(f, "lies in its row between fixed pieces: the last module between them would have to slot in end to end")
            }
            HopelessReason::FixedOnBothSides => write!(
                f,
                "has fixed pieces on both long sides and neither side is all fixed: it would have to slide in between two rows"
            ),
        }
    }
}

/// Why no order works from a seed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DeadEnd {
    /// The seed's row run holds fixed pieces the seed does not touch end to end.
    SeedApartFromFixedInRow,
    /// The seed alone already leaves a site with filled neighbours on both long sides.
    SeedTraps { site: SiteId },
    /// Every order stops short; the fullest partial structure and its open sites' refusals.
    EveryOrderStops {
        filled: usize,
        sites: usize,
        stuck: Vec<(SiteId, StuckReason)>,
    },
}

/// Why an open site could not be filled in the fullest partial structure.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StuckReason {
    /// The filled pieces of its row are not next to it (it would leave a gap that must be slotted).
    NotNextInRow,
    /// It would slide in between filled neighbours on both long sides.
    Corridor,
    /// Filling it would trap this site between filled neighbours on both long sides.
    Traps(SiteId),
}

impl std::fmt::Display for DeadEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DeadEnd::SeedApartFromFixedInRow => write!(
                f,
                "its row holds fixed pieces that it does not touch end to end: the modules between would have to slot in"
            ),
            DeadEnd::SeedTraps { site } => write!(
                f,
                "filling it first leaves site {site} with the seed on one long side and a fixed piece on the other"
            ),
            DeadEnd::EveryOrderStops { filled, sites, stuck } => {
                write!(f, "every fill order gets stuck; the fullest partial structure holds {filled} of {sites} sites, and there")?;
                for (index, (site, why)) in stuck.iter().take(4).enumerate() {
                    let sep = if index == 0 { "" } else { ";" };
                    match why {
                        StuckReason::NotNextInRow => write!(f, "{sep} site {site} would leave a gap in its row")?,
                        StuckReason::Corridor => write!(f, "{sep} site {site} would slide in between two rows")?,
                        StuckReason::Traps(victim) => {
                            write!(f, "{sep} site {site} would trap site {victim} between two rows")?
                        }
                    }
                }
                if stuck.is_empty() {
                    write!(f, " no open site touches the structure")?;
                }
                Ok(())
            }
        }
    }
}

/// Plans for one blueprint; keeps what does not depend on the seed.
pub struct Planner<'a> {
    blueprint: &'a Blueprint,
    topology: Topology,
    hopeless: Option<(SiteId, Hopeless)>,
    limits: SearchLimits,
}

impl<'a> Planner<'a> {
    pub fn new(blueprint: &'a Blueprint) -> Planner<'a> {
        let topology = Topology::new(blueprint);
        let hopeless = topology.hopeless_sites(blueprint).first().copied();
        Planner {
            blueprint,
            topology,
            hopeless,
            limits: SearchLimits::default(),
        }
    }

    /// Limits for the backtracking search.
    pub fn with_limits(mut self, limits: SearchLimits) -> Planner<'a> {
        self.limits = limits;
        self
    }

    pub fn blueprint(&self) -> &'a Blueprint {
        self.blueprint
    }

    pub(crate) fn topology(&self) -> &Topology {
        &self.topology
    }

    /// Sites no plan can fill, whatever the seed (the first one, as an error).
    pub fn hopeless(&self) -> Result<(), PlanError> {
        match self.hopeless {
            None => Ok(()),
            Some((site, why)) => {
                let (line, column) = self.blueprint.source_of(site);
                let reason = match why {
                    Hopeless::BetweenFixedInRow => HopelessReason::BetweenFixedInRow,
                    Hopeless::FixedOnBothSides => HopelessReason::FixedOnBothSides,
                };
                Err(PlanError::Hopeless {
                    site,
                    line,
                    column,
                    reason,
                })
            }
        }
    }

    /// The plan from `seed`.
    pub fn plan(&self, seed: SiteId) -> Result<Plan, PlanError> {
        match self.plan_within(seed, usize::MAX)? {
            Some(plan) => Ok(plan),
            None => unreachable!("no precedence chain is longer than usize::MAX"),
        }
    }

    /// The plan from `seed` if its height is at most `max_height` (`None` if the level builder
    /// finds it would be higher: the best-seed search need not finish it).
    pub(crate) fn plan_within(
        &self,
        seed: SiteId,
        max_height: usize,
    ) -> Result<Option<Plan>, PlanError> {
        let sites = self.blueprint.sites().len();
        if seed >= sites {
            return Err(PlanError::UnknownSeed { seed, sites });
        }
        self.hopeless()?;
        let mut growth = Growth::new(self.blueprint, &self.topology);
        match growth.check(seed) {
            Ok(()) => {}
            Err(Refusal::Dooms(site)) => {
                return Err(PlanError::NoPlan {
                    seed,
                    reason: DeadEnd::SeedTraps { site },
                })
            }
            Err(_) => {
                return Err(PlanError::NoPlan {
                    seed,
                    reason: DeadEnd::SeedApartFromFixedInRow,
                })
            }
        }
        growth.fill(seed, 0);
        // Patient growth usually gives lower plans; the eager one wins on some shapes and may
        // get through where the patient one stalls. Keep the lower complete one.
        let mut best: Option<(Growth<'_>, Vec<usize>, usize)> = None;
        let mut too_high = Vec::new();
        for patient in [true, false] {
            let limit = best
                .as_ref()
                .map_or(max_height, |(_, _, height)| height.saturating_sub(1));
            let mut attempt = growth.clone();
            match levels::fill_by_rounds(&mut attempt, seed, limit, patient) {
                Filled::Complete(level) => {
                    let height = level.iter().copied().max().unwrap_or(0);
                    best = Some((attempt, level, height));
                }
                Filled::TooHigh => too_high.push(patient),
                Filled::Stalled => {}
            }
        }
        if let Some((filled, level, _)) = best {
            return Ok(Some(self.assemble(&filled, seed, Some(level))));
        }
        // A builder stopped for height would end higher than the limit if it completes; only if
        // it would stall too does the search decide (as it does without a limit).
        for patient in too_high {
            let mut attempt = growth.clone();
            if let Filled::Complete(_) =
                levels::fill_by_rounds(&mut attempt, seed, usize::MAX, patient)
            {
                return Ok(None);
            }
        }
        let priority = eccentricity::distances(self.blueprint, &self.topology, seed);
        match search::search(&mut growth, seed, &priority, self.limits) {
            Outcome::Found => Ok(Some(self.assemble(&growth, seed, None))),
            Outcome::GaveUp { states } => Err(PlanError::GaveUp { seed, states }),
            Outcome::Exhausted { deepest, stuck } => {
                let stuck = stuck
                    .into_iter()
                    .map(|(site, refusal)| {
                        let why = match refusal {
                            Refusal::NotNextInRow | Refusal::NoGrowth => StuckReason::NotNextInRow,
                            Refusal::Corridor => StuckReason::Corridor,
                            Refusal::Dooms(victim) => StuckReason::Traps(victim),
                        };
                        (site, why)
                    })
                    .collect();
                Err(PlanError::NoPlan {
                    seed,
                    reason: DeadEnd::EveryOrderStops {
                        filled: deepest.len(),
                        sites,
                        stuck,
                    },
                })
            }
        }
    }

    /// The DAG from a complete fill: interacting pairs at different steps, plus growth from land.
    /// `level` is the longest chain to each site if already known.
    fn assemble(&self, growth: &Growth<'_>, seed: SiteId, level: Option<Vec<usize>>) -> Plan {
        let blueprint = self.blueprint;
        let sites = blueprint.sites().len();
        let step = &growth.step;
        let mut edges = Vec::with_capacity(sites * 3);
        let mut parents_start = Vec::with_capacity(sites + 1);
        for child in 0..sites {
            parents_start.push(edges.len());
            let (west, east) = blueprint.ends(child);
            let mut grew_from_site = false;
            for cell in blueprint.north(child).chain(blueprint.south(child)) {
                if let Cell::Site(parent) = cell {
                    if step[parent] < step[child] {
                        edges.push([parent, child]);
                        grew_from_site = true;
                    }
                }
            }
            for cell in [west, east].into_iter().flatten() {
                if let Cell::Site(parent) = cell {
                    if step[parent] < step[child] {
                        edges.push([parent, child]);
                    }
                }
            }
            if child != seed && !grew_from_site {
                if let Some((joiner, _)) = growth.joined_land_before(child, step[child]) {
                    if !edges[parents_start[child]..]
                        .iter()
                        .any(|&[parent, _]| parent == joiner)
                    {
                        edges.push([joiner, child]);
                    }
                }
            }
        }
        parents_start.push(edges.len());
        let level = level.unwrap_or_else(|| {
            let mut by_step: Vec<SiteId> = (0..sites).collect();
            by_step.sort_unstable_by_key(|&site| step[site]);
            let mut level = vec![0usize; sites];
            for &child in &by_step {
                level[child] = edges[parents_start[child]..parents_start[child + 1]]
                    .iter()
                    .map(|&[parent, _]| level[parent] + 1)
                    .max()
                    .unwrap_or(0);
            }
            level
        });
        let height = level.iter().copied().max().unwrap_or(0);
        let mut levels = vec![Vec::new(); height + 1];
        for (site, &k) in level.iter().enumerate() {
            levels[k].push(site);
        }
        let closing = (0..sites)
            .filter(|&site| self.uses_closing(growth, site))
            .collect();
        Plan {
            seed,
            edges,
            levels,
            height,
            closing,
        }
    }

    /// A closing candidate whose other side has a fixed piece or a site filled no later than it.
    fn uses_closing(&self, growth: &Growth<'_>, site: SiteId) -> bool {
        if !self.topology.closing_candidate[site] {
            return false;
        }
        let blueprint = self.blueprint;
        let no_later = |cell: Cell| match cell {
            Cell::Fixed(_) => true,
            Cell::Site(other) => growth.step[other] <= growth.step[site],
        };
        let north_fixed = blueprint.north(site).all(|c| matches!(c, Cell::Fixed(_)))
            && blueprint.north(site).count() > 0;
        let south_fixed = blueprint.south(site).all(|c| matches!(c, Cell::Fixed(_)))
            && blueprint.south(site).count() > 0;
        (north_fixed && (south_fixed || blueprint.south(site).any(no_later)))
            || (south_fixed && blueprint.north(site).any(no_later))
    }
}

/// The plan of `blueprint` from `seed` (default search limits).
pub fn plan(blueprint: &Blueprint, seed: SiteId) -> Result<Plan, PlanError> {
    Planner::new(blueprint).plan(seed)
}
