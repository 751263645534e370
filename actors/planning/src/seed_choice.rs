//! Which seed an assembly starts from: the plan of least height, a given site, or the site of
//! least plan height beside the fixed pieces at one end (a bridge begun from its ramp).

use thiserror::Error;

use crate::{best_seed, plan, Blueprint, Cell, Plan, PlanError, SiteId};

/// The seed site: the plan of least height, a given site, or (`Fixed`) the site of least plan
/// height beside the fixed pieces at one end of the blueprint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SeedChoice {
    /// The seed site whose plan has the least height.
    Auto,
    /// The site of least plan height beside the fixed pieces at one end; no boat starts docked.
    Fixed,
    /// This site.
    Site(SiteId),
}

impl std::str::FromStr for SeedChoice {
    type Err = String;
    fn from_str(text: &str) -> Result<Self, String> {
        match text {
            "auto" => Ok(SeedChoice::Auto),
            "fixed" => Ok(SeedChoice::Fixed),
            id => id
                .parse()
                .map(SeedChoice::Site)
                .map_err(|_| format!("seed site must be `auto`, `fixed` or a site id, got {id:?}")),
        }
    }
}

/// Why no plan can be chosen.
#[derive(Clone, Debug, Error, PartialEq, Eq)]
pub enum SeedChoiceError {
    /// The blueprint has no assembly plan from the seed.
    #[error("assembly plan: {0}")]
    Plan(#[from] PlanError),
    /// A seed fixed at one end was asked, but no site lies beside the blueprint's fixed pieces.
    #[error("a seed fixed at one end needs a site sharing a long side with the blueprint's first fixed piece `##` or the pieces it touches; this blueprint has none")]
    NoFixedSeed,
}

/// The assembly plan of `blueprint` from the seed `choice` names.
pub fn choose_plan(blueprint: &Blueprint, choice: SeedChoice) -> Result<Plan, SeedChoiceError> {
    match choice {
        SeedChoice::Auto => Ok(best_seed(blueprint)?.plan),
        SeedChoice::Site(site) => Ok(plan(blueprint, site)?),
        SeedChoice::Fixed => fixed_plan(blueprint),
    }
}

/// The seed site of [`choose_plan`].
pub fn choose_seed(blueprint: &Blueprint, choice: SeedChoice) -> Result<SiteId, SeedChoiceError> {
    choose_plan(blueprint, choice).map(|plan| plan.seed)
}

/// Among the sites sharing a long side with the land of fixed piece 0 (the first `##` and
/// the pieces it touches, also end to end), the plan of least height; the lowest seed id on a
/// tie.
fn fixed_plan(blueprint: &Blueprint) -> Result<Plan, SeedChoiceError> {
    let land = land_of_first_fixed_piece(blueprint);
    let beside = |site: SiteId| {
        blueprint
            .north(site)
            .chain(blueprint.south(site))
            .any(|cell| matches!(cell, Cell::Fixed(piece) if land.contains(&piece)))
    };
    let mut best: Option<Plan> = None;
    for site in (0..blueprint.sites().len())
        .map(SiteId)
        .filter(|&s| beside(s))
    {
        let plan = plan(blueprint, site)?;
        if best.as_ref().is_none_or(|b| plan.height < b.height) {
            best = Some(plan);
        }
    }
    best.ok_or(SeedChoiceError::NoFixedSeed)
}

/// Fixed piece 0 and every fixed piece joined to it through touching fixed pieces.
fn land_of_first_fixed_piece(blueprint: &Blueprint) -> Vec<usize> {
    let pieces = blueprint.fixed_pieces();
    if pieces.is_empty() {
        return Vec::new();
    }
    let touch = |a: usize, b: usize| {
        let (p, q) = (pieces[a], pieces[b]);
        let rows = p.row.abs_diff(q.row);
        let cols = p.col.abs_diff(q.col);
        (rows == 0 && cols == 2) || (rows == 1 && cols <= 1)
    };
    let mut land = vec![0];
    let mut k = 0;
    while let Some(&piece) = land.get(k) {
        for other in 0..pieces.len() {
            if !land.contains(&other) && touch(piece, other) {
                land.push(other);
            }
        }
        k += 1;
    }
    land
}
