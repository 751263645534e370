//! The best seed: the one whose plan has the minimum height.
//!
//! A seed's height is at least its eccentricity in the growth graph, so seeds are tried in
//! increasing eccentricity and the search stops as soon as the best height found is no more than
//! the next seed's eccentricity. Exact eccentricities (one breadth-first search each) are only
//! computed for seeds that come up; the queue is ordered by cheap lower bounds (distances from a
//! few far-apart sites) until then.
//!
//! The bound is loose on compact shapes: plans there are up to about twice as high as the
//! eccentricity (rows grow outward from one cut row, so height goes like the sum of the
//! horizontal and vertical offsets, the eccentricity like their maximum), and the early stop
//! comes late. [`BestSeedOptions::max_seeds`] caps the seeds planned; the result says whether it
//! is proven best.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use serde::{Deserialize, Serialize};

use crate::blueprint::{Blueprint, SiteId};
use crate::eccentricity;
use crate::plan::{Plan, PlanError, Planner};

/// The best seed's plan and how close its height is to the eccentricity bound.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct BestSeed {
    /// The plan of the chosen seed.
    pub plan: Plan,
    /// Eccentricity of the chosen seed (its plan's height is at least this).
    pub eccentricity: usize,
    /// The smallest eccentricity of any site: no seed's plan can be lower than this.
    pub eccentricity_bound: usize,
    /// Seeds planned before the search could stop.
    pub seeds_planned: usize,
    /// Whether no other seed can have a lower plan (false if `max_seeds` stopped the search).
    pub proven_best: bool,
}

/// Seeds [`BestSeedOptions::default`] plans at most.
pub const DEFAULT_MAX_SEEDS: usize = 100;

/// How hard [`best_seed_with`] tries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BestSeedOptions {
    /// Plan at most this many seeds, in increasing eccentricity (`None`: until proven best).
    pub max_seeds: Option<usize>,
}

impl Default for BestSeedOptions {
    /// Up to 100 seeds: every seed of a small blueprint, under a second at 14,500 sites.
    fn default() -> Self {
        BestSeedOptions {
            max_seeds: Some(DEFAULT_MAX_SEEDS),
        }
    }
}

/// Far-apart sites whose distances bound every eccentricity from below.
const SWEEPS: usize = 4;

/// The seed with the minimum plan height (ties: smallest eccentricity, then smallest id), with
/// the default options.
pub fn best_seed(blueprint: &Blueprint) -> Result<BestSeed, PlanError> {
    best_seed_with(&Planner::new(blueprint), BestSeedOptions::default())
}

/// As [`best_seed`], with the planner's search limits and the given options.
pub fn best_seed_with(
    planner: &Planner<'_>,
    options: BestSeedOptions,
) -> Result<BestSeed, PlanError> {
    planner.hopeless()?;
    let blueprint = planner.blueprint();
    let topology = planner.topology();
    let sites = blueprint.sites().len();
    let mut bound = vec![0u32; sites];
    let mut sweep_from = 0;
    for _ in 0..SWEEPS {
        let distance = eccentricity::distances(blueprint, topology, sweep_from);
        let mut farthest = sweep_from;
        for site in 0..sites {
            bound[site] = bound[site].max(distance[site]);
            if distance[site] > distance[farthest] {
                farthest = site;
            }
        }
        sweep_from = farthest;
    }
    let mut queue: BinaryHeap<Reverse<(u32, bool, SiteId)>> = (0..sites)
        .map(|site| Reverse((bound[site], false, site)))
        .collect();
    let mut best: Option<(Plan, usize)> = None;
    let mut radius = None;
    let mut first_error = None;
    let mut proven = true;
    let mut seeds_planned = 0;
    let mut proven_best = true;
    // Exact entries sort after bounds of the same value, so a seed is planned only once no
    // unexamined site could have a smaller eccentricity.
    while let Some(Reverse((value, exact, seed))) = queue.pop() {
        if !exact {
            let exact_value = eccentricity::eccentricity(blueprint, topology, seed);
            queue.push(Reverse((exact_value, true, seed)));
            continue;
        }
        radius.get_or_insert(value as usize);
        if best
            .as_ref()
            .is_some_and(|(plan, _)| plan.height <= value as usize)
        {
            break;
        }
        if options.max_seeds.is_some_and(|max| seeds_planned >= max) {
            proven_best = false;
            break;
        }
        seeds_planned += 1;
        // Only a strictly lower plan can replace the best one.
        let limit = best
            .as_ref()
            .map_or(usize::MAX, |(plan, _)| plan.height.saturating_sub(1));
        match planner.plan_within(seed, limit) {
            Ok(Some(plan)) => {
                if best
                    .as_ref()
                    .is_none_or(|(current, _)| plan.height < current.height)
                {
                    best = Some((plan, value as usize));
                }
            }
            Ok(None) => {}
            Err(error) => {
                proven &= matches!(error, PlanError::NoPlan { .. });
                first_error.get_or_insert(error);
            }
        }
    }
    match best {
        Some((plan, eccentricity)) => Ok(BestSeed {
            plan,
            eccentricity,
            eccentricity_bound: radius.unwrap_or(eccentricity),
            seeds_planned,
            proven_best,
        }),
        None => Err(PlanError::NoSeed {
            proven: proven && proven_best,
            example: Box::new(first_error.unwrap_or(PlanError::UnknownSeed { seed: 0, sites })),
        }),
    }
}
