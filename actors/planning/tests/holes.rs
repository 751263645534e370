//! The failing cases of issue 13: blueprints with enclosed basins get valid plans (checked over
//! every linear extension by `check`) from every seed tried, and a best seed; an infeasible seed
//! is reported with the reason.

use flotilla_planning::generate::{self, Basin};
use flotilla_planning::{
    best_seed_with, check, BestSeedOptions, Blueprint, DeadEnd, PlanError, Planner, SiteId,
};

#[test]
fn a_random_120_module_blueprint_with_two_basins_has_a_valid_plan_from_every_seed() {
    for shape in [1, 2] {
        let text = generate::random_shape(shape, 120, 2);
        let blueprint = Blueprint::parse(&text).unwrap();
        assert_eq!(generate::enclosed_basins(&blueprint), 2, "{text}");
        let planner = Planner::new(&blueprint);
        for seed in (0..blueprint.sites().len()).map(SiteId) {
            let plan = planner
                .plan(seed)
                .unwrap_or_else(|error| panic!("seed {seed}: {error}\n{text}"));
            check(&blueprint, &plan).unwrap_or_else(|v| panic!("seed {seed}: {v}\n{text}"));
            assert!(plan.height >= planner.height_lower_bound(seed).unwrap());
        }
        let best = best_seed_with(&planner, BestSeedOptions::default()).unwrap();
        check(&blueprint, &best.plan).unwrap();
        assert!(
            best.plan.height >= best.eccentricity && best.eccentricity >= best.eccentricity_bound
        );
    }
}

#[test]
fn the_60_by_36_rectangle_with_six_basins_has_valid_plans_and_a_best_seed() {
    let blueprint = Blueprint::parse(&generate::six_basins()).unwrap();
    assert_eq!(generate::enclosed_basins(&blueprint), 6);
    let sites = blueprint.sites().len();
    let planner = Planner::new(&blueprint);
    // The middle, the corners, and sites next to basins.
    for seed in [
        sites / 2,
        0,
        59,
        sites - 60,
        sites - 1,
        7 * 60 + 10,
        28 * 60 + 45,
    ]
    .map(SiteId)
    {
        let plan = planner
            .plan(seed)
            .unwrap_or_else(|error| panic!("seed {seed}: {error}"));
        check(&blueprint, &plan).unwrap_or_else(|v| panic!("seed {seed}: {v}"));
    }
    // A few seeds only: planning is slow in a debug build.
    let options = BestSeedOptions { max_seeds: Some(3) };
    let best = best_seed_with(&planner, options).unwrap();
    check(&blueprint, &best.plan).unwrap();
    assert!(best.plan.height >= best.eccentricity_bound);
}

#[test]
fn an_infeasible_seed_of_a_ring_is_proven_so_naming_the_sites_that_cannot_come_last() {
    // Among small rings with fixed pieces some seeds have no fill order at all (the exhaustive
    // comparison in `completeness.rs` confirms each); the planner says why.
    let mut found = None;
    'search: for rows in 4..=6 {
        for width in 4..=5 {
            for modules in 1..=2 {
                let basin = Basin {
                    row: 2,
                    module: 1,
                    rows: 1,
                    modules,
                };
                let text = generate::rectangle_with_basins(rows, width, &[basin]);
                for fixed in 0..6 {
                    let text = generate::with_fixed_pieces(&text, fixed, 2);
                    let Ok(blueprint) = Blueprint::parse(&text) else {
                        continue;
                    };
                    let planner = Planner::new(&blueprint);
                    for seed in (0..blueprint.sites().len()).map(SiteId) {
                        if let Err(error @ PlanError::NoPlan { .. }) = planner.plan(seed) {
                            found = Some((text.clone(), error));
                            break 'search;
                        }
                    }
                }
            }
        }
    }
    let (text, error) = found.expect("some ring seed is infeasible");
    let PlanError::NoPlan { reason, .. } = &error else {
        unreachable!()
    };
    let message = error.to_string();
    // Small rings fail by the exhaustive search, not by a rule about the seed alone.
    let DeadEnd::EveryOrderStops { stuck, .. } = reason else {
        panic!("{message}\n{text}");
    };
    assert!(!stuck.is_empty(), "{message}\n{text}");
    let (site, _) = stuck[0];
    assert!(message.contains(&format!("site {site} would")), "{message}");
    assert!(message.contains("could have been filled last"), "{message}");
}
