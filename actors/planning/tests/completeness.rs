//! The planner against an exhaustive search over fill orders on every small blueprint generated
//! here (up to 16 sites; with and without holes: rings, annuli, random shapes, shapes touching
//! fixed pieces): it must plan exactly the seeds from which some fill order exists, with plans
//! `check` accepts, and call every other seed infeasible.

use flotilla_planning::generate::{self, Basin};
use flotilla_planning::{check, Blueprint, Cell, Method, PlanError, Planner, SiteId};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The rules read literally, on bitmasks of filled sites (independent of the planner's code).
struct Exhaustive<'a> {
    blueprint: &'a Blueprint,
    /// Land component of every fixed piece.
    land: Vec<usize>,
    closing: Vec<bool>,
}

impl<'a> Exhaustive<'a> {
    fn new(blueprint: &'a Blueprint) -> Exhaustive<'a> {
        let fixed = blueprint.fixed_pieces();
        // Fixed pieces touching end to end or across a long side are one piece of land.
        let mut land: Vec<usize> = (0..fixed.len()).collect();
        fn root(land: &mut [usize], mut x: usize) -> usize {
            while land[x] != x {
                x = land[x];
            }
            x
        }
        for a in 0..fixed.len() {
            for b in 0..fixed.len() {
                let (p, q) = (fixed[a], fixed[b]);
                let end_to_end = p.row == q.row && p.col.abs_diff(q.col) == 2;
                let docked = p.row.abs_diff(q.row) == 1 && p.col.abs_diff(q.col) <= 1;
                if end_to_end || docked {
                    let (ra, rb) = (root(&mut land, a), root(&mut land, b));
                    land[ra] = rb;
                }
            }
        }
        let land = (0..fixed.len()).map(|a| root(&mut land, a)).collect();
        let closing = (0..blueprint.sites().len())
            .map(|s| {
                let all_fixed = |cells: Vec<Cell>| {
                    !cells.is_empty() && cells.iter().all(|c| matches!(c, Cell::Fixed(_)))
                };
                all_fixed(blueprint.north(SiteId(s)).collect())
                    || all_fixed(blueprint.south(SiteId(s)).collect())
            })
            .collect();
        Exhaustive {
            blueprint,
            land,
            closing,
        }
    }

    /// Whether `site` may be filled into `filled` (growth skipped for the seed).
    fn fits(&self, site: usize, filled: u32, seed: bool) -> bool {
        let b = self.blueprint;
        let is_in = |cell: Cell| match cell {
            Cell::Site(id) => filled >> id.index() & 1 == 1,
            Cell::Fixed(_) => true,
        };
        let joined = |piece: usize| {
            (0..b.sites().len()).any(|other| {
                filled >> other & 1 == 1
                    && b.north(SiteId(other))
                        .chain(b.south(SiteId(other)))
                        .any(|c| matches!(c, Cell::Fixed(p) if self.land[p] == self.land[piece]))
            })
        };
        let grows = b
            .north(SiteId(site))
            .chain(b.south(SiteId(site)))
            .any(|cell| match cell {
                Cell::Site(id) => filled >> id.index() & 1 == 1,
                Cell::Fixed(piece) => joined(piece),
            });
        let north = b.north(SiteId(site)).any(is_in);
        let south = b.south(SiteId(site)).any(is_in);
        let (west, east) = b.ends(SiteId(site));
        let corridor = north && south && !self.closing[site];
        let slot = west.is_some_and(is_in) && east.is_some_and(is_in);
        (seed || grows) && !corridor && !slot
    }

    fn feasible(&self, seed: usize) -> bool {
        if !self.fits(seed, 0, true) {
            return false;
        }
        let all = (1u32 << self.blueprint.sites().len()) - 1;
        let mut failed = std::collections::HashSet::new();
        let mut stack = vec![1u32 << seed];
        // Depth first over filled sets; a set is expanded once.
        while let Some(filled) = stack.pop() {
            if filled == all {
                return true;
            }
            if !failed.insert(filled) {
                continue;
            }
            for site in 0..self.blueprint.sites().len() {
                if filled >> site & 1 == 0 && self.fits(site, filled, false) {
                    stack.push(filled | 1 << site);
                }
            }
        }
        false
    }
}

/// Compares planner and exhaustive search on every seed; returns (feasible, infeasible) counts.
fn compare(text: &str) -> (usize, usize) {
    let Ok(blueprint) = Blueprint::parse(text) else {
        return (0, 0);
    };
    let sites = blueprint.sites().len();
    assert!(sites <= 16, "too large for the exhaustive search:\n{text}");
    let exhaustive = Exhaustive::new(&blueprint);
    let planners =
        [Method::Auto, Method::Disassembly].map(|m| Planner::new(&blueprint).with_method(m));
    let mut counts = (0, 0);
    for seed in 0..sites {
        let exists = exhaustive.feasible(seed);
        for planner in &planners {
            match planner.plan(SiteId(seed)) {
                Ok(plan) => {
                    assert!(exists, "seed {seed} planned but no order exists:\n{text}");
                    assert_eq!(plan.seed, SiteId(seed));
                    check(&blueprint, &plan)
                        .unwrap_or_else(|v| panic!("seed {seed}: {v}\n{text}{plan:?}"));
                }
                Err(error) => {
                    assert!(
                        !exists,
                        "seed {seed} has a fill order, the planner says: {error}\n{text}"
                    );
                    assert!(
                        matches!(error, PlanError::NoPlan { .. } | PlanError::Hopeless { .. }),
                        "{error}"
                    );
                }
            }
        }
        if exists {
            counts.0 += 1;
        } else {
            counts.1 += 1;
        }
    }
    counts
}

fn add(total: &mut (usize, usize), counts: (usize, usize)) {
    total.0 += counts.0;
    total.1 += counts.1;
}

/// Every rectangle up to 6 x 5 with one rectangular basin inside, as long as it has at most 16
/// sites; each also with fixed pieces attached.
fn rings() -> Vec<String> {
    let mut texts = Vec::new();
    for rows in 3..=6 {
        for width in 3..=5 {
            for row in 1..rows - 1 {
                for module in 1..width - 1 {
                    for basin_rows in 1..rows - row {
                        for modules in 1..width - module {
                            let basin = Basin {
                                row,
                                module,
                                rows: basin_rows,
                                modules,
                            };
                            if rows * width - basin_rows * modules > 16 {
                                continue;
                            }
                            let text = generate::rectangle_with_basins(rows, width, &[basin]);
                            texts.push(generate::with_fixed_pieces(
                                &text,
                                texts.len() as u64,
                                1 + texts.len() % 2,
                            ));
                            texts.push(text);
                        }
                    }
                }
            }
        }
    }
    texts
}

/// Rings with some modules of the outline taken away (still one piece, maybe no longer closed).
fn broken_rings(count: usize) -> Vec<String> {
    let mut random = ChaCha8Rng::seed_from_u64(13);
    let mut texts = Vec::new();
    while texts.len() < count {
        let rows = random.gen_range(3..=6usize);
        let width = random.gen_range(3..=5usize);
        let basin = Basin {
            row: random.gen_range(1..rows - 1),
            module: random.gen_range(1..width - 1),
            rows: 1,
            modules: random.gen_range(1..=(width - 2).min(2)),
        };
        let text = generate::rectangle_with_basins(rows, width, &[basin]);
        // Take out random modules until at most 14 are left.
        let mut lines: Vec<Vec<u8>> = text.lines().map(|l| l.as_bytes().to_vec()).collect();
        let mut sites = Blueprint::parse(&text).map_or(0, |b| b.sites().len());
        let mut tries = 0;
        while (sites > 14 || random.gen_bool(0.3)) && tries < 40 {
            tries += 1;
            let row = random.gen_range(0..lines.len());
            let starts: Vec<usize> = (0..lines[row].len())
                .filter(|&c| lines[row][c] == b'[')
                .collect();
            if starts.is_empty() {
                continue;
            }
            let col = starts[random.gen_range(0..starts.len())];
            let mut trial = lines.clone();
            trial[row][col] = b' ';
            trial[row][col + 1] = b' ';
            let joined: String = trial
                .iter()
                .map(|l| String::from_utf8_lossy(l).into_owned() + "\n")
                .collect();
            if let Ok(blueprint) = Blueprint::parse(&joined) {
                lines = trial;
                sites = blueprint.sites().len();
            }
        }
        if sites <= 14 && sites > 1 {
            let joined: String = lines
                .iter()
                .map(|l| String::from_utf8_lossy(l).into_owned() + "\n")
                .collect();
            let fixed = random.gen_range(0..3usize);
            texts.push(generate::with_fixed_pieces(
                &joined,
                texts.len() as u64,
                fixed,
            ));
        }
    }
    texts
}

/// Random connected shapes on a small brick grid, some cells fixed pieces (may not parse:
/// skipped), as in the plan tests.
fn random_shapes(count: usize) -> Vec<String> {
    let mut random = ChaCha8Rng::seed_from_u64(7);
    (0..count)
        .map(|index| {
            let rows = random.gen_range(2..6usize);
            let width = random.gen_range(2..5usize);
            let target = random.gen_range(2..=14usize.min(rows * width));
            let mut taken = vec![vec![false; width]; rows];
            taken[random.gen_range(0..rows)][random.gen_range(0..width)] = true;
            let mut placed = 1;
            while placed < target {
                let (r, k) = (random.gen_range(0..rows), random.gen_range(0..width));
                if taken[r][k] {
                    continue;
                }
                let col = 2 * k + r % 2;
                let touches = [r.wrapping_sub(1), r + 1]
                    .into_iter()
                    .filter(|&o| o < rows)
                    .any(|o| (0..width).any(|j| taken[o][j] && (2 * j + o % 2).abs_diff(col) <= 1));
                if touches {
                    taken[r][k] = true;
                    placed += 1;
                }
            }
            let fixed_chance = if index % 3 == 0 { 0.15 } else { 0.0 };
            let mut text = String::new();
            for (r, row) in taken.iter().enumerate() {
                let mut line = String::new();
                for (k, &cell) in row.iter().enumerate() {
                    let col = 2 * k + r % 2;
                    while line.len() < col {
                        line.push(' ');
                    }
                    if cell {
                        line.push_str(if random.gen_bool(fixed_chance) {
                            "##"
                        } else {
                            "[]"
                        });
                    }
                }
                text.push_str(line.trim_end());
                text.push('\n');
            }
            text
        })
        .collect()
}

#[test]
fn every_small_ring_and_annulus_is_planned_exactly_where_some_fill_order_exists() {
    let mut total = (0, 0);
    for text in rings() {
        add(&mut total, compare(&text));
    }
    // Some seeds of rings are infeasible: the comparison covers both answers.
    assert!(total.0 > 400 && total.1 > 20, "{total:?}");
}

#[test]
fn every_small_broken_ring_is_planned_exactly_where_some_fill_order_exists() {
    let mut total = (0, 0);
    for text in broken_rings(150) {
        add(&mut total, compare(&text));
    }
    assert!(total.0 > 500, "{total:?}");
}

#[test]
fn every_small_random_shape_is_planned_exactly_where_some_fill_order_exists() {
    let mut total = (0, 0);
    for text in random_shapes(300) {
        add(&mut total, compare(&text));
    }
    assert!(total.0 > 1000 && total.1 > 0, "{total:?}");
}

/// A larger sweep (about a minute in debug): more broken rings and random shapes with fixed
/// pieces. Ignored by default to keep `cargo test` short; run with `--ignored`.
#[test]
#[ignore = "larger sweep, about a minute in debug"]
fn a_larger_sweep_of_small_blueprints_is_planned_exactly() {
    let mut total = (0, 0);
    for text in broken_rings(1500).into_iter().chain(random_shapes(3000)) {
        add(&mut total, compare(&text));
    }
    assert!(total.0 > 10_000, "{total:?}");
}
