//! Assembly plans (paper V-A): a DAG over the sites rooted at the seed, valid for every order of
//! filling consistent with it.
//!
//! The plan is built by the greedy level builder and, for blueprints with enclosed water or
//! where the builder stalls, by the exact disassembly search (`disassembly`), which finds a fill order whenever one exists
//! and otherwise proves that none does. Both give every site a step (a round, or a position in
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
use crate::disassembly::{self, Blocked, Disassembled, Links, SearchLimits};
use crate::eccentricity;
use crate::levels::{self, Filled};
use crate::rules::{Growth, Hopeless, Refusal, Topology};

/// An assembly plan. `edges` are `[parent, child]`: the child may be filled only after the
/// parent. `levels[k]` holds the sites whose longest precedence chain from the seed has k edges;
/// `height` is the number of levels minus one. `closing` lists the sites that may be filled with
/// neighbours on both long sides because one side is all fixed pieces.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Plan {
    /// The site filled first.
    pub seed: SiteId,
    /// Precedences, `[parent, child]`: the child is filled only after the parent.
    pub edges: Vec<[SiteId; 2]>,
    /// The sites by level: `levels[k]` holds those whose longest chain from the seed has k edges.
    pub levels: Vec<Vec<SiteId>>,
    /// The number of levels minus one.
    pub height: usize,
    /// The sites that may be filled with neighbours on both long sides, one side being all fixed
    /// pieces.
    pub closing: Vec<SiteId>,
}

impl Plan {
    /// Level of every site, by id.
    pub fn level_of(&self, sites: usize) -> Vec<usize> {
        let mut level = vec![0; sites];
        for (k, ids) in self.levels.iter().enumerate() {
            for &id in ids {
                if id.index() < sites {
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
    /// The seed is not a site of the blueprint.
    #[error("site {seed} does not exist: the blueprint has {sites} sites (0 to {})", sites.saturating_sub(1))]
    UnknownSeed {
        /// The seed asked.
        seed: SiteId,
        /// Sites in the blueprint.
        sites: usize,
    },
    /// A site can never be filled, whatever the seed.
    #[error("no valid plan exists for any seed because site {site} (line {line}, column {column}) {reason}")]
    Hopeless {
        /// The site.
        site: SiteId,
        /// Its line in the blueprint.
        line: usize,
        /// Its column in the blueprint.
        column: usize,
        /// Why it can never be filled.
        reason: HopelessReason,
    },
    /// No valid plan exists from this seed.
    #[error("no valid plan exists for seed {seed} because {reason}")]
    NoPlan {
        /// The seed.
        seed: SiteId,
        /// Why no order works from it.
        reason: DeadEnd,
    },
    /// The disassembly search hit its limit before it found a plan.
    #[error("no plan found for seed {seed}: the disassembly search gave up after {states} structures (raise or remove the search limit)")]
    GaveUp {
        /// The seed.
        seed: SiteId,
        /// Structures searched.
        states: usize,
    },
    /// No seed has a plan.
    #[error("{} for any seed; for example: {example}", if *.proven { "no valid plan exists" } else { "no plan found" })]
    NoSeed {
        /// Whether that is proven (every seed tried and none can have one), not only that none was
        /// found.
        proven: bool,
        /// The error of one seed.
        example: Box<PlanError>,
    },
}

/// Why a site can never be filled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HopelessReason {
    /// It lies in its row between fixed pieces: the last module between them would slot in end to
    /// end.
    BetweenFixedInRow,
    /// It has fixed pieces on both long sides and neither side is all fixed: it would slide in
    /// between two rows.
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
    SeedTraps {
        /// The site trapped.
        site: SiteId,
    },
    /// Exhaustive disassembly: taking the complete structure apart in reverse fill order never
    /// gets down to the seed. `remaining` sites are left at best, and none of them (but the
    /// seed) could have been filled last, for the reasons given.
    EveryOrderStops {
        /// Sites left, at best.
        remaining: usize,
        /// Sites in the blueprint.
        sites: usize,
        /// The sites left that could not have been filled last, and why.
        stuck: Vec<(SiteId, StuckReason)>,
    },
}

/// Why a site of the smallest structure the disassembly reached could not have been filled last.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StuckReason {
    /// It would slide in between neighbours on both long sides.
    Corridor,
    /// It would slot in between its two end neighbours.
    Slot,
    /// Before it, this site would not have been connected to the seed (it was its only link).
    Links(SiteId),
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
            DeadEnd::EveryOrderStops { remaining, sites, stuck } => {
                write!(f, "every fill order gets stuck (exhaustive search in reverse fill order): however the complete structure of {sites} sites is taken apart, at least {remaining} sites remain, and none but the seed could have been filled last:")?;
                write_stuck(f, stuck)
            }
        }
    }
}

fn write_stuck(
    f: &mut std::fmt::Formatter<'_>,
    stuck: &[(SiteId, StuckReason)],
) -> std::fmt::Result {
    for (index, (site, why)) in stuck.iter().take(4).enumerate() {
        let sep = if index == 0 { "" } else { ";" };
        match why {
            StuckReason::Corridor => {
                write!(f, "{sep} site {site} would slide in between two rows")?
            }
            StuckReason::Slot => write!(f, "{sep} site {site} would slot in end to end")?,
            StuckReason::Links(other) => write!(
                f,
                "{sep} site {site} is the only link of site {other} to the seed"
            )?,
        }
    }
    if stuck.len() > 4 {
        write!(f, "; and {} more", stuck.len() - 4)?;
    }
    Ok(())
}

/// Plans for one blueprint; keeps what does not depend on the seed.
pub struct Planner<'a> {
    blueprint: &'a Blueprint,
    topology: Topology,
    links: Links,
    hopeless: Option<(SiteId, Hopeless)>,
    limits: SearchLimits,
    method: Method,
    /// Whether the blueprint encloses water: the level builder then mostly stalls, and the
    /// disassembly goes first.
    holes: bool,
}

/// Which algorithms [`Planner::plan`] uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Method {
    /// The level builder, and the disassembly search where it stalls (the default); for
    /// blueprints with enclosed basins the disassembly search alone (the builder stalls there).
    #[default]
    Auto,
    /// The disassembly search only (to test and benchmark it on its own).
    Disassembly,
}

impl<'a> Planner<'a> {
    /// A planner for `blueprint`, with unlimited search and the automatic method.
    pub fn new(blueprint: &'a Blueprint) -> Planner<'a> {
        let topology = Topology::new(blueprint);
        let hopeless = topology.hopeless_sites(blueprint).first().copied();
        let links = Links::new(blueprint, &topology);
        Planner {
            blueprint,
            topology,
            links,
            hopeless,
            limits: SearchLimits::default(),
            method: Method::Auto,
            holes: crate::generate::enclosed_basins(blueprint) > 0,
        }
    }

    /// Limits for the exact disassembly search (unlimited by default).
    pub fn with_limits(mut self, limits: SearchLimits) -> Planner<'a> {
        self.limits = limits;
        self
    }

    /// The algorithms to use.
    pub fn with_method(mut self, method: Method) -> Planner<'a> {
        self.method = method;
        self
    }

    /// The blueprint it plans for.
    pub fn blueprint(&self) -> &'a Blueprint {
        self.blueprint
    }

    pub(crate) fn topology(&self) -> &Topology {
        &self.topology
    }

    /// The seed's eccentricity in the growth graph: no plan from `seed` is lower than this.
    pub fn height_lower_bound(&self, seed: SiteId) -> Result<usize, PlanError> {
        let sites = self.blueprint.sites().len();
        if seed.index() >= sites {
            return Err(PlanError::UnknownSeed { seed, sites });
        }
        Ok(eccentricity::eccentricity(self.blueprint, &self.topology, seed) as usize)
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
        if seed.index() >= sites {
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
        if self.method == Method::Disassembly || self.holes {
            return self.disassemble(seed, max_height);
        }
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
        self.disassemble(seed, max_height)
    }

    /// The plan from `seed` by the exact disassembly search (`None` if higher than `max_height`).
    fn disassemble(&self, seed: SiteId, max_height: usize) -> Result<Option<Plan>, PlanError> {
        let sites = self.blueprint.sites().len();
        let found = disassembly::disassemble(
            self.blueprint,
            &self.topology,
            &self.links,
            seed,
            self.limits,
        );
        match found {
            Disassembled::Order(order) => {
                let mut growth = Growth::new(self.blueprint, &self.topology);
                for (step, &site) in order.iter().enumerate() {
                    growth.fill(site, step as u32);
                }
                let plan = self.assemble(&growth, seed, None);
                Ok((plan.height <= max_height).then_some(plan))
            }
            Disassembled::Steps(steps) => {
                let mut growth = Growth::new(self.blueprint, &self.topology);
                let mut by_step: Vec<SiteId> = (0..sites).map(SiteId).collect();
                by_step.sort_unstable_by_key(|&site| steps[site]);
                for site in by_step {
                    growth.fill(site, steps[site]);
                }
                let plan = self.assemble(&growth, seed, None);
                Ok((plan.height <= max_height).then_some(plan))
            }
            Disassembled::GaveUp { states } => Err(PlanError::GaveUp { seed, states }),
            Disassembled::Stuck { remaining, blocked } => {
                let stuck = blocked
                    .into_iter()
                    .map(|(site, why)| {
                        let why = match why {
                            Blocked::Corridor => StuckReason::Corridor,
                            Blocked::Slot => StuckReason::Slot,
                            Blocked::Cut(other) => StuckReason::Links(other),
                        };
                        (site, why)
                    })
                    .collect();
                Err(PlanError::NoPlan {
                    seed,
                    reason: DeadEnd::EveryOrderStops {
                        remaining,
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
        for child in (0..sites).map(SiteId) {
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
            let mut by_step: Vec<SiteId> = (0..sites).map(SiteId).collect();
            by_step.sort_unstable_by_key(|&site| step[site]);
            let mut level = vec![0usize; sites];
            for &child in &by_step {
                level[child] = edges[parents_start[child]..parents_start[child.index() + 1]]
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
            levels[k].push(SiteId(site));
        }
        let closing = (0..sites)
            .map(SiteId)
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

/// The plan of `blueprint` from `seed` (no search limit: an error proves that none exists).
pub fn plan(blueprint: &Blueprint, seed: SiteId) -> Result<Plan, PlanError> {
    Planner::new(blueprint).plan(seed)
}
