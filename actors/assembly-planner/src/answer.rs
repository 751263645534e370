//! One plan request's answer, and the plan between its wire form and the planning crate's.

use flotilla_messages::planner::{AssemblyPlan, PlanAnswer, PlanRequest, SeedWish};
use flotilla_planning::{choose_plan, Blueprint, Plan, SeedChoice, SiteId};

/// The longest blueprint text the planner takes (a blueprint of about 30,000 sites).
pub const MAX_BLUEPRINT_BYTES: usize = 64 * 1024;

/// The answer to `request`: its blueprint's assembly plan from the seed it names, or why
/// there is none (a blueprint that does not parse, no plan from that seed).
pub fn answer(request: &PlanRequest) -> PlanAnswer {
    PlanAnswer {
        id: request.id,
        plan: plan(request),
    }
}

fn plan(request: &PlanRequest) -> Result<AssemblyPlan, String> {
    if request.blueprint.len() > MAX_BLUEPRINT_BYTES {
        return Err(format!(
            "blueprint of {} bytes refused (at most {MAX_BLUEPRINT_BYTES})",
            request.blueprint.len()
        ));
    }
    let blueprint = Blueprint::parse(&request.blueprint).map_err(|e| format!("blueprint: {e}"))?;
    let choice = match request.seed {
        SeedWish::LeastHeight => SeedChoice::Auto,
        SeedWish::FixedEnd => SeedChoice::Fixed,
        SeedWish::Site(site) => SeedChoice::Site(site_off_wire(site)),
    };
    choose_plan(&blueprint, choice)
        .map(|plan| to_wire(&plan))
        .map_err(|e| e.to_string())
}

/// A seed choice as the assembly planner reads it.
pub fn seed_wish(choice: SeedChoice) -> SeedWish {
    match choice {
        SeedChoice::Auto => SeedWish::LeastHeight,
        SeedChoice::Fixed => SeedWish::FixedEnd,
        SeedChoice::Site(site) => SeedWish::Site(site_on_wire(site)),
    }
}

/// A plan on the wire.
pub fn to_wire(plan: &Plan) -> AssemblyPlan {
    let id = site_on_wire;
    AssemblyPlan {
        seed: id(plan.seed),
        edges: plan.edges.iter().map(|&[p, c]| [id(p), id(c)]).collect(),
        levels: plan.levels.iter().map(|level| mapped(level, id)).collect(),
        height: u32::try_from(plan.height).unwrap_or(u32::MAX),
        closing: mapped(&plan.closing, id),
    }
}

/// A plan off the wire, still to be checked against its blueprint
/// ([`flotilla_planning::check`]).
pub fn from_wire(plan: &AssemblyPlan) -> Plan {
    let id = site_off_wire;
    Plan {
        seed: id(plan.seed),
        edges: plan.edges.iter().map(|&[p, c]| [id(p), id(c)]).collect(),
        levels: plan.levels.iter().map(|level| mapped(level, id)).collect(),
        height: plan.height as usize,
        closing: mapped(&plan.closing, id),
    }
}

/// A site id as the wire carries it: ids past `u32::MAX` (no blueprint the planner takes has
/// that many sites) become `u32::MAX`, which names no site, so the far side rejects them.
fn site_on_wire(site: SiteId) -> u32 {
    u32::try_from(site.index()).unwrap_or(u32::MAX)
}

/// A site id off the wire, still to be checked against the blueprint.
fn site_off_wire(site: u32) -> SiteId {
    SiteId(site as usize)
}

/// Every site id of `sites` converted by `id`.
fn mapped<A: Copy, B>(sites: &[A], id: impl Fn(A) -> B) -> Vec<B> {
    sites.iter().map(|&site| id(site)).collect()
}

#[cfg(test)]
mod tests {
    use flotilla_planning::{best_seed, check};

    use super::*;

    const ISLAND: &str = " [][]\n[][][]\n []\n";

    fn request(blueprint: &str, seed: SeedWish) -> PlanRequest {
        PlanRequest {
            id: 5,
            blueprint: blueprint.to_owned(),
            seed,
        }
    }

    #[test]
    fn a_plan_answer_is_the_best_seed_plan_and_survives_the_wire() {
        let answer = answer(&request(ISLAND, SeedWish::LeastHeight));
        assert_eq!(answer.id, 5);
        let plan = from_wire(&answer.plan.expect("a plan"));
        let blueprint = Blueprint::parse(ISLAND).unwrap();
        assert_eq!(plan, best_seed(&blueprint).unwrap().plan);
        assert_eq!(check(&blueprint, &plan), Ok(()));
    }

    #[test]
    fn a_bad_blueprint_or_seed_is_answered_with_the_reason() {
        for (request, reason) in [
            (request("[]x\n", SeedWish::LeastHeight), "blueprint"),
            (request(ISLAND, SeedWish::Site(99)), "assembly plan"),
            (request(ISLAND, SeedWish::FixedEnd), "fixed"),
            (
                request(&"[]".repeat(MAX_BLUEPRINT_BYTES), SeedWish::LeastHeight),
                "refused",
            ),
        ] {
            let answer = answer(&request);
            assert_eq!(answer.id, 5);
            let problem = answer.plan.expect_err("no plan");
            assert!(problem.contains(reason), "{problem:?} names {reason:?}");
        }
    }
}
