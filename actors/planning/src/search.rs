//! Backtracking search for a fill order, for blueprints where the level builder stalls (holes:
//! two growth fronts around a basin must meet in a way the rules allow). Depth first over one
//! site at a time, nearest the seed first, never visiting the same filled set twice; from every
//! partial structure it first tries to finish with the level builder, so usually only the few
//! early choices that decide how the fronts meet are searched.

use std::collections::HashSet;

use crate::blueprint::SiteId;
use crate::levels::{self, Filled};
use crate::rules::{Growth, Refusal};

/// How much work the search may do before it gives up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SearchLimits {
    /// Distinct partial structures (filled sets) to expand at most.
    pub max_states: usize,
}

impl Default for SearchLimits {
    fn default() -> Self {
        SearchLimits { max_states: 20_000 }
    }
}

/// What the search found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum Outcome {
    /// `growth` is complete: a prefix found by search, the rest by rounds.
    Found,
    /// Every order fails; the largest partial structure reached and why its open sites refuse.
    Exhausted {
        deepest: Vec<SiteId>,
        stuck: Vec<(SiteId, Refusal)>,
    },
    /// The limit was reached first.
    GaveUp { states: usize },
}

/// Searches from `growth`, in which exactly the seed is filled (step 0). `priority` orders
/// candidates (smaller first, e.g. distance from the seed). Leaves `growth` fully filled (steps
/// increasing along a valid order, sites of one round unordered), or as it was.
pub(crate) fn search(
    growth: &mut Growth<'_>,
    seed: SiteId,
    priority: &[u32],
    limits: SearchLimits,
) -> Outcome {
    let sites = growth.blueprint.sites().len();
    let keys = zobrist_keys(sites);
    let mut hash = keys[seed];
    let mut visited: HashSet<u128> = HashSet::new();
    visited.insert(hash);
    let mut order = vec![seed];
    let mut frames: Vec<(Vec<SiteId>, usize)> = vec![(candidates(growth, priority), 0)];
    let mut deepest = order.clone();
    let mut states = 1;
    while let Some((options, next)) = frames.last_mut() {
        // The root is where the level builder already stalled.
        if *next == 0 && order.len() > 1 && finish_by_rounds(growth, seed) {
            return Outcome::Found;
        }
        if *next == options.len() {
            frames.pop();
            if order.len() > 1 {
                if let Some(site) = order.pop() {
                    growth.unfill(site);
                    hash ^= keys[site];
                }
            }
            continue;
        }
        let site = options[*next];
        *next += 1;
        if !visited.insert(hash ^ keys[site]) {
            continue;
        }
        states += 1;
        if states > limits.max_states {
            rewind(growth, &mut order);
            return Outcome::GaveUp {
                states: limits.max_states,
            };
        }
        growth.fill(site, order.len() as u32);
        hash ^= keys[site];
        order.push(site);
        if order.len() > deepest.len() {
            deepest = order.clone();
        }
        frames.push((candidates(growth, priority), 0));
    }
    rewind(growth, &mut order);
    for &site in &deepest[1..] {
        growth.fill(site, growth.filled_count as u32);
    }
    let stuck = (0..sites)
        .filter(|&site| !growth.is_filled(site))
        .map(|site| {
            let step = growth.filled_count as u32;
            let refusal = if growth.has_growth_before(site, step) {
                growth.check(site).err()
            } else {
                Some(Refusal::NoGrowth)
            };
            (site, refusal.unwrap_or(Refusal::NoGrowth))
        })
        .filter(|&(_, refusal)| refusal != Refusal::NoGrowth)
        .collect();
    rewind(growth, &mut deepest.clone());
    Outcome::Exhausted { deepest, stuck }
}

/// Whether the level builder (patient, then eager) completes `growth` from here; if so
/// `growth` is the completed fill.
fn finish_by_rounds(growth: &mut Growth<'_>, seed: SiteId) -> bool {
    for patient in [true, false] {
        let mut attempt = growth.clone();
        if let Filled::Complete(_) = levels::fill_by_rounds(&mut attempt, seed, usize::MAX, patient)
        {
            *growth = attempt;
            return true;
        }
    }
    false
}

/// Unfills everything but the seed.
fn rewind(growth: &mut Growth<'_>, order: &mut Vec<SiteId>) {
    while order.len() > 1 {
        if let Some(site) = order.pop() {
            growth.unfill(site);
        }
    }
}

/// Sites that can be filled next, best first.
fn candidates(growth: &Growth<'_>, priority: &[u32]) -> Vec<SiteId> {
    let step = growth.filled_count as u32;
    let mut found: Vec<SiteId> = (0..growth.blueprint.sites().len())
        .filter(|&site| {
            !growth.is_filled(site)
                && growth.has_growth_before(site, step)
                && growth.check(site).is_ok()
        })
        .collect();
    found.sort_by_key(|&site| (priority[site], site));
    found
}

/// Random 128-bit keys (splitmix64), one per site, so a filled set hashes to the xor of its keys.
fn zobrist_keys(count: usize) -> Vec<u128> {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    (0..count)
        .map(|_| (u128::from(next()) << 64) | u128::from(next()))
        .collect()
}
