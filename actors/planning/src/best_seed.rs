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
use std::sync::{Mutex, PoisonError};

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

/// As [`best_seed`], with the planner's search limits and the given options. Seeds are planned
/// on as many threads as the machine has cores; the result is the one a single thread finds.
pub fn best_seed_with(
    planner: &Planner<'_>,
    options: BestSeedOptions,
) -> Result<BestSeed, PlanError> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    search(planner, options, threads.min(MAX_THREADS))
}

/// Threads [`best_seed_with`] plans seeds on at most.
const MAX_THREADS: usize = 8;

/// Hands out seeds in increasing eccentricity, each with its place in that order, until the
/// best plan found is no higher than the next seed's eccentricity or `max_seeds` are out.
struct Dispatch<'p> {
    planner: &'p Planner<'p>,
    /// Lower bounds (`false`) and exact eccentricities (`true`), least first.
    queue: BinaryHeap<Reverse<(u32, bool, SiteId)>>,
    max_seeds: Option<usize>,
    /// Seeds handed out so far.
    planned: usize,
    /// The smallest eccentricity of any site, once the first exact one comes up.
    radius: Option<usize>,
    /// Set when `max_seeds` stopped the search: the eccentricity of the next seed, or `None`
    /// when every seed was handed out.
    cut_at: Option<Option<u32>>,
    done: bool,
}

/// The outcome of planning the seeds handed out, kept so the lowest place wins ties.
#[derive(Default)]
struct Found {
    /// The lowest plan: its place in the order and its seed's eccentricity.
    best: Option<(usize, Plan, usize)>,
    /// The error of the first seed (in the order) that had one.
    first_error: Option<(usize, PlanError)>,
    /// Whether every error was a proof that its seed has no plan.
    proven: bool,
}

impl Dispatch<'_> {
    /// The next seed to plan, its place in the order, its eccentricity and the height its plan
    /// must not exceed, or `None` once the search is over.
    fn next(&mut self, found: &Found) -> Option<(SiteId, usize, u32, usize)> {
        let blueprint = self.planner.blueprint();
        let topology = self.planner.topology();
        while !self.done {
            let Some(Reverse((value, exact, seed))) = self.queue.pop() else {
                self.done = true;
                if self.max_seeds.is_some_and(|max| self.planned >= max) {
                    self.cut_at = Some(None);
                }
                break;
            };
            if !exact {
                let exact_value = eccentricity::eccentricity(blueprint, topology, seed);
                self.queue.push(Reverse((exact_value, true, seed)));
                continue;
            }
            self.radius.get_or_insert(value as usize);
            // Every seed handed out before this one comes earlier in the order, so a plan
            // found for one of them wins a tie with this seed's.
            let best = found.best.as_ref().map(|(_, plan, _)| plan.height);
            if best.is_some_and(|height| height <= value as usize) {
                self.done = true;
                break;
            }
            if self.max_seeds.is_some_and(|max| self.planned >= max) {
                self.done = true;
                self.cut_at = Some(Some(value));
                break;
            }
            let place = self.planned;
            self.planned += 1;
            // Only a strictly lower plan can replace the best one.
            let limit = best.map_or(usize::MAX, |height| height.saturating_sub(1));
            return Some((seed, place, value, limit));
        }
        None
    }
}

impl Found {
    fn record(&mut self, place: usize, eccentricity: u32, result: Result<Option<Plan>, PlanError>) {
        match result {
            Ok(Some(plan)) => {
                let better = self
                    .best
                    .as_ref()
                    .is_none_or(|(at, current, _)| (plan.height, place) < (current.height, *at));
                if better {
                    self.best = Some((place, plan, eccentricity as usize));
                }
            }
            Ok(None) => {}
            Err(error) => {
                self.proven &= matches!(error, PlanError::NoPlan { .. });
                if self.first_error.as_ref().is_none_or(|(at, _)| place < *at) {
                    self.first_error = Some((place, error));
                }
            }
        }
    }
}

/// The best-seed search on `threads` threads.
fn search(
    planner: &Planner<'_>,
    options: BestSeedOptions,
    threads: usize,
) -> Result<BestSeed, PlanError> {
    planner.hopeless()?;
    let blueprint = planner.blueprint();
    let topology = planner.topology();
    let sites = blueprint.sites().len();
    let mut bound = vec![0u32; sites];
    let mut sweep_from = SiteId(0);
    for _ in 0..SWEEPS {
        let distance = eccentricity::distances(blueprint, topology, sweep_from);
        let mut farthest = sweep_from;
        for site in (0..sites).map(SiteId) {
            bound[site] = bound[site].max(distance[site]);
            if distance[site] > distance[farthest] {
                farthest = site;
            }
        }
        sweep_from = farthest;
    }
    // Exact entries sort after bounds of the same value, so a seed is planned only once no
    // unexamined site could have a smaller eccentricity.
    let dispatch = Mutex::new(Dispatch {
        planner,
        queue: (0..sites)
            .map(SiteId)
            .map(|site| Reverse((bound[site], false, site)))
            .collect(),
        max_seeds: options.max_seeds,
        planned: 0,
        radius: None,
        cut_at: None,
        done: false,
    });
    let found = Mutex::new(Found {
        proven: true,
        ..Found::default()
    });
    let work = || loop {
        let next = {
            let found = found.lock().unwrap_or_else(PoisonError::into_inner);
            let mut dispatch = dispatch.lock().unwrap_or_else(PoisonError::into_inner);
            dispatch.next(&found)
        };
        let Some((seed, place, eccentricity, limit)) = next else {
            break;
        };
        let result = planner.plan_within(seed, limit);
        found
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .record(place, eccentricity, result);
    };
    std::thread::scope(|scope| {
        for _ in 1..threads.max(1) {
            scope.spawn(work);
        }
        work();
    });
    let dispatch = dispatch
        .into_inner()
        .unwrap_or_else(PoisonError::into_inner);
    let found = found.into_inner().unwrap_or_else(PoisonError::into_inner);
    // Cut short by `max_seeds`: still proven if the best plan is no higher than the next seed's
    // eccentricity (or no seed was left).
    let proven_best = match dispatch.cut_at {
        None => true,
        Some(next) => found
            .best
            .as_ref()
            .is_some_and(|(_, plan, _)| next.is_none_or(|value| plan.height <= value as usize)),
    };
    match found.best {
        Some((_, plan, eccentricity)) => Ok(BestSeed {
            plan,
            eccentricity,
            eccentricity_bound: dispatch.radius.unwrap_or(eccentricity),
            seeds_planned: dispatch.planned,
            proven_best,
        }),
        None => Err(PlanError::NoSeed {
            proven: found.proven && proven_best,
            example: Box::new(found.first_error.map(|(_, error)| error).unwrap_or(
                PlanError::UnknownSeed {
                    seed: SiteId(0),
                    sites,
                },
            )),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::random_shape;

    #[test]
    fn seeds_planned_on_several_threads_give_the_seed_and_plan_one_thread_finds() {
        for (k, (sites, basins)) in [(30, 0), (60, 2), (90, 3), (120, 2)]
            .into_iter()
            .enumerate()
        {
            for seed in 0..4 {
                let text = random_shape(seed * 7 + k as u64, sites, basins);
                let blueprint = Blueprint::parse(&text).unwrap();
                let planner = Planner::new(&blueprint);
                for max_seeds in [None, Some(5)] {
                    let options = BestSeedOptions { max_seeds };
                    let one = search(&planner, options, 1).unwrap();
                    for threads in [2, 3] {
                        let many = search(&planner, options, threads).unwrap();
                        assert_eq!(many.plan, one.plan, "{threads} threads\n{text}");
                        assert_eq!(many.eccentricity, one.eccentricity);
                        assert_eq!(many.eccentricity_bound, one.eccentricity_bound);
                        assert_eq!(many.proven_best, one.proven_best, "{text}");
                        assert!(many.seeds_planned >= one.seeds_planned);
                    }
                }
            }
        }
    }
}
