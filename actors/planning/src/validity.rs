//! Checks a plan against the three rules for every linear extension of its DAG at once.
//!
//! For a site s, a neighbour t is *necessarily before* s in every order iff t is an ancestor of
//! s, and *may be before* s in some order iff t is not a descendant of s. Two sites that may each
//! be before s may also both be (fill the ancestors of both first; s is not among them), so:
//! growth holds in every order iff some neighbour is fixed or an ancestor; no corridor iff not
//! (a north neighbour may be before and a south neighbour may be before); no slot iff not both
//! end neighbours may be before. Ancestor sets are bitsets, built in topological order.

use thiserror::Error;

use crate::blueprint::{Blueprint, Cell, SiteId};
use crate::plan::Plan;
use crate::rules::Topology;

/// What is wrong with a plan.
#[derive(Clone, Debug, Error, PartialEq, Eq)]
pub enum Violation {
    /// The plan names a site the blueprint does not have.
    #[error("the plan names site {site}, but the blueprint has {sites} sites")]
    UnknownSite {
        /// The site named.
        site: SiteId,
        /// Sites in the blueprint.
        sites: usize,
    },
    /// The edges have a cycle.
    #[error("the edges have a cycle through site {site}")]
    Cycle {
        /// A site on the cycle.
        site: SiteId,
    },
    /// A site is not reachable from the seed.
    #[error("site {site} is not reachable from the seed {seed}")]
    NotRooted {
        /// The site.
        site: SiteId,
        /// The seed.
        seed: SiteId,
    },
    /// A site is listed at the wrong level.
    #[error("site {site} is listed at level {listed}, but its longest chain from the seed has {actual} edges")]
    WrongLevel {
        /// The site.
        site: SiteId,
        /// The level it is listed at.
        listed: usize,
        /// The edges in its longest chain from the seed.
        actual: usize,
    },
    /// The height does not match the levels.
    #[error("height {listed} does not match the {levels} levels")]
    WrongHeight {
        /// The height listed.
        listed: usize,
        /// Levels listed.
        levels: usize,
    },
    /// Rule 1 (growth) fails: in some order the site is filled with no neighbour in the structure.
    #[error(
        "rule 1 (growth): in some order site {site} is filled with no neighbour in the structure"
    )]
    NoGrowth {
        /// The site.
        site: SiteId,
    },
    /// Rule 2 (no corridor) fails: in some order the site slides in between neighbours north and
    /// south.
    #[error("rule 2 (no corridor): in some order site {site} slides in between neighbours north and south")]
    Corridor {
        /// The site.
        site: SiteId,
    },
    /// Rule 3 (no slot) fails: in some order the site is filled with both end neighbours in place.
    #[error(
        "rule 3 (no slot): in some order site {site} is filled with both end neighbours in place"
    )]
    Slot {
        /// The site.
        site: SiteId,
    },
    /// The site's place on the closing list is wrong.
    #[error("site {site} {} closing list", if *.listed { "is wrongly on the" } else { "uses the closing exception but is missing from the" })]
    Closing {
        /// The site.
        site: SiteId,
        /// Whether it is on the list.
        listed: bool,
    },
}

/// Checks `plan` for `blueprint`: a DAG rooted at the seed, levels and height as defined, and
/// rules 1 to 3 in every order consistent with it.
pub fn check(blueprint: &Blueprint, plan: &Plan) -> Result<(), Violation> {
    let sites = blueprint.sites().len();
    let known = |site: SiteId| {
        if site.index() < sites {
            Ok(())
        } else {
            Err(Violation::UnknownSite { site, sites })
        }
    };
    known(plan.seed)?;
    let mut children = vec![Vec::new(); sites];
    let mut indegree = vec![0usize; sites];
    for &[parent, child] in &plan.edges {
        known(parent)?;
        known(child)?;
        children[parent].push(child);
        indegree[child] += 1;
    }
    let order = topological_order(&children, &mut indegree)?;
    let words = sites.div_ceil(64);
    let mut ancestors = vec![0u64; sites * words];
    let mut longest = vec![None::<usize>; sites];
    longest[plan.seed] = Some(0);
    for &site in &order {
        for &child in &children[site] {
            let (from, to) = (site.index(), child.index());
            for word in 0..words {
                let value = ancestors[from * words + word];
                ancestors[to * words + word] |= value;
            }
            ancestors[to * words + from / 64] |= 1 << (from % 64);
            if let Some(length) = longest[site] {
                longest[child] = Some(longest[child].map_or(length + 1, |l| l.max(length + 1)));
            }
        }
    }
    let is_ancestor = |ancestor: SiteId, of: SiteId| {
        let (ancestor, of) = (ancestor.index(), of.index());
        ancestors[of * words + ancestor / 64] >> (ancestor % 64) & 1 == 1
    };
    for site in (0..sites).map(SiteId) {
        if site != plan.seed && !is_ancestor(plan.seed, site) {
            return Err(Violation::NotRooted {
                site,
                seed: plan.seed,
            });
        }
    }
    let mut listed = vec![None; sites];
    for (level, ids) in plan.levels.iter().enumerate() {
        for &site in ids {
            known(site)?;
            listed[site] = Some(level);
        }
    }
    for site in (0..sites).map(SiteId) {
        let actual = longest[site].unwrap_or(0);
        if listed[site] != Some(actual) {
            return Err(Violation::WrongLevel {
                site,
                listed: listed[site].unwrap_or(usize::MAX),
                actual,
            });
        }
    }
    if plan.levels.is_empty() || plan.height + 1 != plan.levels.len() {
        return Err(Violation::WrongHeight {
            listed: plan.height,
            levels: plan.levels.len(),
        });
    }
    let topology = Topology::new(blueprint);
    let before = |cell: Cell, site: SiteId| match cell {
        Cell::Fixed(_) => true,
        Cell::Site(other) => is_ancestor(other, site),
    };
    let may_be_before = |cell: Option<Cell>, site: SiteId| match cell {
        None => false,
        Some(Cell::Fixed(_)) => true,
        Some(Cell::Site(other)) => other != site && !is_ancestor(site, other),
    };
    let mut closing = vec![false; sites];
    for &site in &plan.closing {
        known(site)?;
        closing[site] = true;
    }
    for (site, &listed_closing) in closing.iter().enumerate() {
        let site = SiteId(site);
        let mut long_sides = blueprint.north(site).chain(blueprint.south(site));
        if site != plan.seed && !long_sides.any(|cell| before(cell, site)) {
            return Err(Violation::NoGrowth { site });
        }
        let north = blueprint
            .north(site)
            .any(|cell| may_be_before(Some(cell), site));
        let south = blueprint
            .south(site)
            .any(|cell| may_be_before(Some(cell), site));
        let uses_exception = north && south;
        if uses_exception && !topology.closing_candidate[site] {
            return Err(Violation::Corridor { site });
        }
        if uses_exception != listed_closing {
            return Err(Violation::Closing {
                site,
                listed: listed_closing,
            });
        }
        let (west, east) = blueprint.ends(site);
        if may_be_before(west, site) && may_be_before(east, site) {
            return Err(Violation::Slot { site });
        }
    }
    Ok(())
}

fn topological_order(
    children: &[Vec<SiteId>],
    indegree: &mut [usize],
) -> Result<Vec<SiteId>, Violation> {
    let mut order: Vec<SiteId> = (0..children.len())
        .map(SiteId)
        .filter(|&site| indegree[site] == 0)
        .collect();
    let mut next = 0;
    while next < order.len() {
        let site = order[next];
        next += 1;
        for &child in &children[site] {
            indegree[child] -= 1;
            if indegree[child] == 0 {
                order.push(child);
            }
        }
    }
    match (0..children.len())
        .map(SiteId)
        .find(|&site| indegree[site] > 0)
    {
        Some(site) => Err(Violation::Cycle { site }),
        None => Ok(order),
    }
}
