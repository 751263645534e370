//! The greedy level builder: fills, round after round, every site the rules allow, as long as
//! doing so in the same round is safe in every order and dooms no neighbour. A site facing the
//! seed's row from the north (south) may wait one round if not all its south (north) neighbours
//! are in yet (patient mode). Linear in the number of sites; it can stall on blueprints with holes, where the
//! disassembly search takes over.

use crate::blueprint::{Cell, SiteId};
use crate::rules::Growth;

/// How the level builder ended.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum Filled {
    /// Every site filled; the longest chain from the seed to each site.
    Complete(Vec<usize>),
    /// Sites are left and none can be filled.
    Stalled,
    /// A precedence chain grew longer than the height limit.
    TooHigh,
}

/// Fills the rest of the blueprint from `growth` (the seed and possibly more already filled,
/// with steps below the number filled). Each new site's step is its round. Stops early once some
/// chain from the seed is longer than `max_height` (chains counted from the first round on).
/// With `patient`, sites wait a round for full support on the side facing the seed's row.
pub(crate) fn fill_by_rounds(
    growth: &mut Growth<'_>,
    seed: SiteId,
    max_height: usize,
    patient: bool,
) -> Filled {
    let sites = growth.blueprint.sites().len();
    let mut level = vec![0usize; sites];
    let mut candidates = Vec::new();
    for site in (0..sites)
        .map(SiteId)
        .filter(|&site| growth.is_filled(site))
    {
        growth.affected_by(site, &mut candidates);
    }
    let mut next = Vec::new();
    let mut accepted = Vec::new();
    let mut examined_in = vec![0u32; sites];
    let mut waited = vec![!patient; sites];
    let seed_row = growth.blueprint.sites()[seed].row;
    let mut round = growth.filled_count as u32;
    while growth.filled_count < sites {
        if candidates.is_empty() {
            return Filled::Stalled;
        }
        accepted.clear();
        next.clear();
        for &candidate in &candidates {
            if examined_in[candidate] == round || growth.is_filled(candidate) {
                continue;
            }
            examined_in[candidate] = round;
            // Sites refused here are offered again when a neighbour changes.
            if !growth.has_growth_before(candidate, round) || growth.check(candidate).is_err() {
                continue;
            }
            // Waiting one round for full support keeps rows growing outward from the middle
            // instead of forcing neighbours to dock from the far side (which slows everything).
            if !waited[candidate] && !supported(growth, candidate, seed_row, round) {
                waited[candidate] = true;
                next.push(candidate);
                continue;
            }
            growth.fill(candidate, round);
            if order_independent(growth, candidate, round) {
                accepted.push(candidate);
            } else {
                growth.unfill(candidate);
                next.push(candidate);
            }
        }
        for &site in &accepted {
            level[site] = chain_length(growth, &level, site, round);
            if level[site] > max_height {
                return Filled::TooHigh;
            }
        }
        for &site in &accepted {
            growth.affected_by(site, &mut next);
        }
        std::mem::swap(&mut candidates, &mut next);
        round += 1;
    }
    Filled::Complete(level)
}

/// Whether every neighbour on the side facing the seed's row is filled (a site north of the
/// seed's row grows from the south, one south of it from the north).
fn supported(growth: &Growth<'_>, site: SiteId, seed_row: usize, round: u32) -> bool {
    let blueprint = growth.blueprint;
    let row = blueprint.sites()[site].row;
    let earlier = |cell: Cell| match cell {
        Cell::Site(other) => growth.step[other] < round,
        Cell::Fixed(_) => true,
    };
    match row.cmp(&seed_row) {
        std::cmp::Ordering::Less => blueprint.south(site).all(earlier),
        std::cmp::Ordering::Greater => blueprint.north(site).all(earlier),
        std::cmp::Ordering::Equal => true,
    }
}

/// Longest chain from the seed to `site` through interacting sites of earlier rounds (the
/// edges the plan will have).
fn chain_length(growth: &Growth<'_>, level: &[usize], site: SiteId, round: u32) -> usize {
    let blueprint = growth.blueprint;
    let (west, east) = blueprint.ends(site);
    let from_sites = blueprint
        .north(site)
        .chain(blueprint.south(site))
        .chain(west)
        .chain(east)
        .filter_map(|cell| match cell {
            Cell::Site(other) if growth.step[other] < round => Some(level[other] + 1),
            _ => None,
        })
        .max();
    // The plan links a site to the land's joiner only if it grew from no site (as `assemble`).
    let from_land = if grew_from_site(growth, site, round) {
        None
    } else {
        growth
            .joined_land_before(site, round)
            .map(|(joiner, _)| level[joiner] + 1)
    };
    from_sites.max(from_land).unwrap_or(0)
}

fn grew_from_site(growth: &Growth<'_>, site: SiteId, round: u32) -> bool {
    let blueprint = growth.blueprint;
    blueprint
        .north(site)
        .chain(blueprint.south(site))
        .any(|cell| matches!(cell, Cell::Site(other) if growth.step[other] < round))
}

/// Whether `site` and every site filled in the same round that interacts with it keep the
/// rules whichever of them is filled first (the rules only get stricter as more is filled, so
/// checking with all of them filled is enough).
fn order_independent(growth: &Growth<'_>, site: SiteId, round: u32) -> bool {
    let blueprint = growth.blueprint;
    if !growth.sides_ok(site) || !growth.ends_ok(site) {
        return false;
    }
    let (west, east) = blueprint.ends(site);
    blueprint
        .north(site)
        .chain(blueprint.south(site))
        .chain(west)
        .chain(east)
        .all(|cell| match cell {
            Cell::Site(other) if growth.step[other] == round && other != site => {
                growth.sides_ok(other) && growth.ends_ok(other)
            }
            _ => true,
        })
}
