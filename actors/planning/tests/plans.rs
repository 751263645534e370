//! Assembly plans on the example blueprints and on random ones, checked over every linear
//! extension by `check`.

use flotilla_planning::{
    best_seed, best_seed_with, check, plan, BestSeedOptions, Blueprint, Cell, Plan, PlanError,
    Planner, SearchLimits, SiteId, Violation,
};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Plan edges from bare site numbers.
fn edges(pairs: &[[usize; 2]]) -> Vec<[SiteId; 2]> {
    pairs.iter().map(|&[a, b]| [SiteId(a), SiteId(b)]).collect()
}

/// Plan levels from bare site numbers.
fn levels(levels: &[&[usize]]) -> Vec<Vec<SiteId>> {
    levels
        .iter()
        .map(|level| level.iter().copied().map(SiteId).collect())
        .collect()
}

fn example(name: &str) -> Blueprint {
    // Where cargo runs the test from, not where this binary was first compiled: a target
    // directory shared by several checkouts keeps the first one's path.
    let manifest_dir = std::env::var_os("CARGO_MANIFEST_DIR").map_or_else(
        || env!("CARGO_MANIFEST_DIR").into(),
        std::path::PathBuf::from,
    );
    let path = manifest_dir.join("../../deploy/blueprints").join(name);
    Blueprint::parse(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

#[test]
fn island_of_six_has_best_seed_three_with_height_three_as_in_the_paper() {
    let blueprint = example("island6.txt");
    let best = best_seed(&blueprint).unwrap();
    assert_eq!(best.plan.seed, SiteId(3));
    assert_eq!(best.plan.height, 3);
    check(&blueprint, &best.plan).unwrap();
    // The paper's right-hand plan: seed 1 gives height 4.
    assert_eq!(plan(&blueprint, SiteId(1)).unwrap().height, 4);
}

#[test]
fn the_bridge_between_two_ramps_closes_at_the_ramps() {
    let blueprint = example("bridge33.txt");
    assert_eq!(blueprint.sites().len(), 33);
    let best = best_seed(&blueprint).unwrap();
    check(&blueprint, &best.plan).unwrap();
    assert!(!best.plan.closing.is_empty());
    for &site in &best.plan.closing {
        let all_fixed = |cells: Vec<Cell>| cells.iter().all(|c| matches!(c, Cell::Fixed(_)));
        assert!(
            all_fixed(blueprint.north(site).collect())
                || all_fixed(blueprint.south(site).collect())
        );
    }
}

#[test]
fn the_harbour_ring_around_its_basin_has_valid_plans_from_every_seed() {
    let blueprint = example("harbour.txt");
    for seed in (0..blueprint.sites().len()).map(SiteId) {
        let plan = plan(&blueprint, seed).unwrap();
        check(&blueprint, &plan).unwrap();
    }
}

#[test]
fn a_site_between_two_fixed_pieces_in_its_row_makes_every_seed_fail_with_the_reason() {
    let blueprint = Blueprint::parse("[][][]\n ##[]##\n").unwrap();
    let error = plan(&blueprint, SiteId(0)).unwrap_err();
    assert!(
        matches!(
            error,
            PlanError::Hopeless {
                site: SiteId(3),
                line: 2,
                column: 4,
                ..
            }
        ),
        "{error}"
    );
    assert!(error
        .to_string()
        .contains("no valid plan exists for any seed because site 3"));
}

#[test]
fn unknown_seeds_are_errors() {
    let blueprint = example("island6.txt");
    assert_eq!(
        plan(&blueprint, SiteId(6)).unwrap_err(),
        PlanError::UnknownSeed {
            seed: SiteId(6),
            sites: 6
        }
    );
}

#[test]
fn the_checker_reports_a_site_slid_in_between_two_rows() {
    let blueprint = Blueprint::parse("[][]\n [][]\n[][]\n").unwrap();
    // Site 2 (middle row) gets site 1 north of it and site 5 south of it before it.
    let corridor = Plan {
        seed: SiteId(1),
        edges: edges(&[[1, 3], [3, 5], [1, 2], [5, 2], [2, 0], [2, 4]]),
        levels: levels(&[&[1], &[3], &[5], &[2], &[0, 4]]),
        height: 4,
        closing: vec![],
    };
    assert_eq!(
        check(&blueprint, &corridor),
        Err(Violation::Corridor { site: SiteId(2) })
    );
    let valid = plan(&blueprint, SiteId(1)).unwrap();
    check(&blueprint, &valid).unwrap();
}

#[test]
fn the_checker_reports_a_module_slotted_in_end_to_end() {
    let blueprint = Blueprint::parse("  []\n [][]\n[][][]\n").unwrap();
    // Sites 3 and 5 flank site 4 in the bottom row and both come first.
    let slot = Plan {
        seed: SiteId(0),
        edges: edges(&[
            [0, 1],
            [0, 2],
            [1, 3],
            [2, 5],
            [1, 4],
            [2, 4],
            [3, 4],
            [5, 4],
        ]),
        levels: levels(&[&[0], &[1, 2], &[3, 5], &[4]]),
        height: 3,
        closing: vec![],
    };
    assert_eq!(
        check(&blueprint, &slot),
        Err(Violation::Slot { site: SiteId(4) })
    );
}

/// Blueprint text from rows of (column, is fixed) pieces.
fn render(rows: &[Vec<(usize, bool)>]) -> String {
    let mut text = String::new();
    for row in rows {
        let mut line = String::new();
        for &(col, fixed) in row {
            while line.len() < col {
                line.push(' ');
            }
            line.push_str(if fixed { "##" } else { "[]" });
        }
        text.push_str(&line);
        text.push('\n');
    }
    text
}

/// A random connected brick-pattern shape grown cell by cell; some cells may become fixed.
fn random_shape(seed: u64, max_sites: usize, fixed_chance: f64) -> String {
    let mut random = ChaCha8Rng::seed_from_u64(seed);
    let rows = random.gen_range(2..6usize);
    let width = random.gen_range(2..5usize);
    let target = random.gen_range(2..=max_sites.min(rows * width));
    let mut taken = vec![vec![false; width]; rows];
    taken[random.gen_range(0..rows)][random.gen_range(0..width)] = true;
    let mut count = 1;
    while count < target {
        let (r, k) = (random.gen_range(0..rows), random.gen_range(0..width));
        if taken[r][k] {
            continue;
        }
        // A brick cell (r, k) starts at column 2k + r % 2 and docks with rows r +- 1.
        let col = 2 * k + r % 2;
        let touches = [r.wrapping_sub(1), r + 1]
            .into_iter()
            .filter(|&o| o < rows)
            .any(|o| (0..width).any(|j| taken[o][j] && (2 * j + o % 2).abs_diff(col) <= 1));
        if touches {
            taken[r][k] = true;
            count += 1;
        }
    }
    let pieces: Vec<Vec<(usize, bool)>> = (0..rows)
        .map(|r| {
            (0..width)
                .filter(|&k| taken[r][k])
                .map(|k| (2 * k + r % 2, random.gen_bool(fixed_chance)))
                .collect()
        })
        .collect();
    render(&pieces)
}

/// A rectangle with a rectangular basin inside, and a few modules removed.
fn random_ring(seed: u64) -> String {
    let mut random = ChaCha8Rng::seed_from_u64(seed);
    let rows = random.gen_range(6..9usize);
    let width = random.gen_range(4..7usize);
    // Two rows above and below the basin: a row never docks to itself.
    let first = random.gen_range(2..rows - 3);
    let hole_rows: Vec<usize> = (first..)
        .take(random.gen_range(1..3usize).min(rows - 3 - first))
        .collect();
    let hole_start = random.gen_range(1..width - 2);
    let hole_width = random.gen_range(1..=(width - 1 - hole_start).min(3));
    let pieces: Vec<Vec<(usize, bool)>> = (0..rows)
        .map(|r| {
            (0..width)
                .filter(|&k| {
                    !(hole_rows.contains(&r) && (hole_start..hole_start + hole_width).contains(&k))
                })
                .map(|k| (2 * k + r % 2, false))
                .collect()
        })
        .collect();
    render(&pieces)
}

/// Small enough to keep the debug test run short; seeds the search gives up on count as failed.
const LIMITS: SearchLimits = SearchLimits { max_states: 500 };

fn check_every_seed(blueprint: &Blueprint) -> Vec<Option<Plan>> {
    let planner = Planner::new(blueprint).with_limits(LIMITS);
    (0..blueprint.sites().len())
        .map(SiteId)
        .map(|seed| match planner.plan(seed) {
            Ok(plan) => {
                check(blueprint, &plan).unwrap_or_else(|v| panic!("seed {seed}: {v}\n{plan:?}"));
                assert_eq!(plan.seed, seed);
                Some(plan)
            }
            Err(_) => None,
        })
        .collect()
}

/// Independent brute force over fill orders with the literal rules: does any order work?
fn some_order_exists(blueprint: &Blueprint, seed: usize) -> bool {
    fn fits(blueprint: &Blueprint, site: usize, filled: u32) -> bool {
        let is_in = |cell: Cell| match cell {
            Cell::Site(id) => filled >> id.index() & 1 == 1,
            Cell::Fixed(_) => true,
        };
        let north = blueprint.north(SiteId(site)).any(is_in);
        let south = blueprint.south(SiteId(site)).any(is_in);
        let (west, east) = blueprint.ends(SiteId(site));
        let grows = north || south;
        let corridor = north && south;
        let slot = west.is_some_and(is_in) && east.is_some_and(is_in);
        grows && !corridor && !slot
    }
    fn extend(
        blueprint: &Blueprint,
        filled: u32,
        all: u32,
        seen: &mut std::collections::HashSet<u32>,
    ) -> bool {
        if filled == all {
            return true;
        }
        if !seen.insert(filled) {
            return false;
        }
        (0..blueprint.sites().len()).any(|s| {
            filled >> s & 1 == 0
                && fits(blueprint, s, filled)
                && extend(blueprint, filled | 1 << s, all, seen)
        })
    }
    let all = (1u32 << blueprint.sites().len()) - 1;
    extend(blueprint, 1 << seed, all, &mut Default::default())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn plan_of_every_random_blueprint_is_valid_for_every_order(seed in any::<u64>(), fixed in prop::bool::weighted(0.3)) {
        let text = random_shape(seed, 14, if fixed { 0.15 } else { 0.0 });
        if let Ok(blueprint) = Blueprint::parse(&text) {
            check_every_seed(&blueprint);
        }
    }

    #[test]
    fn the_planner_finds_a_plan_whenever_some_fill_order_exists(seed in any::<u64>()) {
        let text = random_shape(seed, 9, 0.0);
        let blueprint = Blueprint::parse(&text).unwrap();
        for seed in 0..blueprint.sites().len() {
            let exists = some_order_exists(&blueprint, seed);
            let planned = plan(&blueprint, SiteId(seed));
            prop_assert_eq!(planned.is_ok(), exists, "seed {} of\n{}{:?}", seed, text, planned.err());
        }
    }

    #[test]
    fn best_seed_height_is_the_minimum_over_planning_from_every_seed(seed in any::<u64>(), ring in prop::bool::weighted(0.25)) {
        let text = if ring { random_ring(seed) } else { random_shape(seed, 14, 0.0) };
        let blueprint = Blueprint::parse(&text).unwrap();
        let minimum = check_every_seed(&blueprint).into_iter().flatten().map(|p| p.height).min();
        let exhaustive = BestSeedOptions { max_seeds: None };
        match best_seed_with(&Planner::new(&blueprint).with_limits(LIMITS), exhaustive) {
            Ok(best) => {
                prop_assert_eq!(Some(best.plan.height), minimum);
                prop_assert!(best.proven_best);
                prop_assert!(best.plan.height >= best.eccentricity && best.eccentricity >= best.eccentricity_bound);
                check(&blueprint, &best.plan).unwrap();
            }
            Err(_) => prop_assert_eq!(minimum, None),
        }
    }
}

proptest! {
    // Blueprints with holes take the backtracking search on some seeds: fewer cases.
    #![proptest_config(ProptestConfig { cases: 16, ..ProptestConfig::default() })]

    #[test]
    fn plan_of_every_random_blueprint_with_a_hole_is_valid_for_every_order(seed in any::<u64>()) {
        let blueprint = Blueprint::parse(&random_ring(seed)).unwrap();
        prop_assert!(blueprint.sites().len() > 8);
        let plans = check_every_seed(&blueprint);
        prop_assert!(plans.iter().any(Option::is_some), "no seed planned for\n{}", random_ring(seed));
    }
}
