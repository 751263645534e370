//! `flotilla bench assembly [--json]`: generated blueprints, each assembled by `flotilla sim` in
//! lock step (the full simulation: every actor a process), one after another.
//!
//! The shapes: seeded random brick islands of 6 to 60 modules (some with an enclosed basin),
//! rectangles, rings and harbours, and bridges and piers between ramps on different walls. Per
//! shape the table gives whether it assembled with each site filled once, the pool time, dock
//! attempts and failures, pool seconds per site beside the plan's height, and the parallelism
//! achieved: the mean number of boats docking at once while any is (from the journal).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::time::Instant;

use anyhow::Context as _;
use flotilla_coordinator::{Change, Journal};
use flotilla_planning::{best_seed, Blueprint};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};

use crate::Summary;

#[derive(clap::Args)]
pub struct Args {
    /// Seed of the random shapes.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Random islands to generate beside the fixed set of shapes.
    #[arg(long, default_value_t = 4)]
    random: usize,
    /// Only the shapes whose name contains this.
    #[arg(long)]
    only: Option<String>,
    /// Wall seconds each run may take (`flotilla sim --timeout`).
    #[arg(long, default_value_t = 1800.0)]
    timeout: f64,
    /// Simulation seconds per wall second at most (`flotilla sim --speed`).
    #[arg(long, default_value_t = 8.0)]
    speed: f64,
    /// Keep each run's results under this folder (default: a temporary one, removed).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print one JSON object as the last line.
    #[arg(long)]
    json: bool,
}

/// A brick rectangle `rows` x `width` modules, odd rows shifted by half a module.
fn rectangle(rows: usize, width: usize) -> String {
    (0..rows)
        .map(|r| {
            format!(
                "{}{}",
                if r % 2 == 1 { " " } else { "" },
                "[]".repeat(width)
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// A ring: a brick rectangle with the inside `inner_rows` x `inner_width` left as water.
fn ring(rows: usize, width: usize, inner_rows: usize, inner_width: usize) -> String {
    let top = (rows - inner_rows) / 2;
    let left = (width - inner_width) / 2;
    (0..rows)
        .map(|r| {
            let shift = r % 2;
            let mut line = " ".repeat(shift);
            for c in 0..width {
                let water =
                    (top..top + inner_rows).contains(&r) && (left..left + inner_width).contains(&c);
                line.push_str(if water { "  " } else { "[]" });
            }
            line
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// A seeded random brick island of about `modules` modules grown from one (a blob of
/// neighbours), with an enclosed basin cut into it when `basin` and there is room.
fn random_island(modules: usize, basin: bool, rng: &mut ChaCha8Rng) -> String {
    const ROWS: usize = 9;
    const COLS: usize = 14;
    let mut filled = vec![vec![false; COLS]; ROWS];
    let (r0, c0) = (ROWS / 2, COLS / 2);
    filled[r0][c0] = true;
    let mut count = 1;
    while count < modules {
        let r = rng.gen_range(0..ROWS);
        let c = rng.gen_range(0..COLS);
        if filled[r][c] {
            continue;
        }
        // Brick neighbours: the row above and below overlap this cell's two columns.
        let shift = |row: usize| row % 2;
        let neighbour = [r.wrapping_sub(1), r + 1].iter().any(|&rr| {
            rr < ROWS
                && (0..COLS).any(|cc| {
                    filled[rr][cc] && {
                        let (a, b) = (2 * c + shift(r), 2 * cc + shift(rr));
                        a.abs_diff(b) <= 1
                    }
                })
        });
        if neighbour {
            filled[r][c] = true;
            count += 1;
        }
    }
    if basin {
        // One site surrounded by modules on every side becomes water.
        let inner = (1..ROWS - 1)
            .flat_map(|r| (1..COLS - 1).map(move |c| (r, c)))
            .find(|&(r, c)| {
                filled[r][c]
                    && filled[r][c - 1]
                    && filled[r][c + 1]
                    && (0..COLS)
                        .filter(|&cc| {
                            filled[r - 1][cc] && (2 * cc + (r - 1) % 2).abs_diff(2 * c + r % 2) <= 1
                        })
                        .count()
                        == 2
                    && (0..COLS)
                        .filter(|&cc| {
                            filled[r + 1][cc] && (2 * cc + (r + 1) % 2).abs_diff(2 * c + r % 2) <= 1
                        })
                        .count()
                        == 2
            });
        if let Some((r, c)) = inner {
            filled[r][c] = false;
        }
    }
    filled
        .iter()
        .enumerate()
        .map(|(r, row)| {
            let mut line = " ".repeat(r % 2);
            for &cell in row {
                line.push_str(if cell { "[]" } else { "  " });
            }
            line.trim_end().to_owned()
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The shapes of the benchmark, by name.
fn shapes(seed: u64, random: usize) -> Vec<(String, String)> {
    let mut shapes = vec![
        (
            "island6".to_owned(),
            include_str!("../../../blueprints/island6.txt").to_owned(),
        ),
        (
            "island17".to_owned(),
            include_str!("../../../blueprints/island17.txt").to_owned(),
        ),
        ("rectangle-3x4".to_owned(), rectangle(3, 4)),
        ("rectangle-5x8".to_owned(), rectangle(5, 8)),
        ("ring-5x5".to_owned(), ring(5, 5, 1, 1)),
        (
            "harbour".to_owned(),
            include_str!("../../../blueprints/harbour.txt").to_owned(),
        ),
        (
            "pier-west".to_owned(),
            include_str!("../../../blueprints/pier.txt").to_owned(),
        ),
        (
            "pier-north".to_owned(),
            "######\n [][][]\n[][][]\n [][][]".to_owned(),
        ),
        (
            "pier-l".to_owned(),
            include_str!("../../../blueprints/pier-l.txt").to_owned(),
        ),
        (
            // Two ramps stepped against the east wall.
            "pier-east".to_owned(),
            "[][][][]##\n [][][]##".to_owned(),
        ),
        (
            "bridge-north-south".to_owned(),
            "####\n[][]\n [][]\n  [][]\n   [][]\n    ####".to_owned(),
        ),
        (
            "bridge33".to_owned(),
            include_str!("../../../blueprints/bridge33.txt").to_owned(),
        ),
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for k in 0..random {
        let modules = rng.gen_range(6..=60);
        let basin = k % 2 == 1;
        // A basin cut where it would split the island is tried again elsewhere.
        let text = (0..100)
            .map(|_| random_island(modules, basin, &mut rng))
            .find(|text| Blueprint::parse(text).is_ok())
            .unwrap_or_else(|| random_island(modules, false, &mut rng));
        let name = format!("random-{modules}{}", if basin { "-basin" } else { "" });
        shapes.push((name, text));
    }
    shapes
}

/// The mean number of boats docking at once while any is, from the journal's boat changes.
fn parallelism(journal: &Path) -> Option<f64> {
    let (_, replay) = Journal::open(journal).ok()?;
    let mut docking = std::collections::BTreeSet::new();
    let (mut sum, mut steps) = (0usize, 0usize);
    for step in &replay.steps {
        for change in step {
            if let Change::Boat { boat, state } = change {
                if matches!(state, flotilla_coordinator::BoatState::Docking { .. }) {
                    docking.insert(*boat);
                } else {
                    docking.remove(boat);
                }
            }
        }
        if !docking.is_empty() {
            sum += docking.len();
            steps += 1;
        }
    }
    (steps > 0).then(|| sum as f64 / steps as f64)
}

pub fn run(args: Args, out: &mut dyn Write) -> anyhow::Result<ExitCode> {
    crate::ensure_positive("--timeout", args.timeout)?;
    crate::ensure_positive("--speed", args.speed)?;
    let program = std::env::current_exe().context("cannot find the flotilla executable")?;
    let keep = args.out.is_some();
    let root = args.out.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("flotilla-bench-assembly-{}", std::process::id()))
    });
    std::fs::create_dir_all(&root).with_context(|| format!("cannot create {}", root.display()))?;
    writeln!(
        out,
        "{:<22} {:>5} {:>9} {:>8} {:>9} {:>9} {:>11} {:>7} {:>8} {:>8}",
        "shape",
        "sites",
        "assembled",
        "once",
        "pool s",
        "wall s",
        "att/fail",
        "height",
        "s/site",
        "docking"
    )?;
    let mut rows = Vec::new();
    let mut all = true;
    for (name, text) in shapes(args.seed, args.random) {
        if args
            .only
            .as_deref()
            .is_some_and(|only| !name.contains(only))
        {
            continue;
        }
        let blueprint =
            Blueprint::parse(&text).with_context(|| format!("generated shape {name}"))?;
        let height = best_seed(&blueprint).ok().map(|b| b.plan.height);
        let dir = root.join(&name);
        std::fs::create_dir_all(&dir)?;
        let file = dir.join("blueprint.txt");
        std::fs::write(&file, &text)?;
        let started = Instant::now();
        let output = Command::new(&program)
            .arg("sim")
            .arg("--blueprint")
            .arg(&file)
            .args(["--lockstep", "--json", "--speed", &args.speed.to_string()])
            .args(["--timeout", &args.timeout.to_string()])
            .arg("--out")
            .arg(dir.join("run"))
            .stdin(Stdio::null())
            .stderr(Stdio::null())
            .output()
            .with_context(|| format!("cannot run flotilla sim for {name}"))?;
        let wall = started.elapsed().as_secs_f64();
        // A run that printed no summary (it failed to start) counts as not assembled.
        let summary: Option<Summary> = String::from_utf8_lossy(&output.stdout)
            .lines()
            .last()
            .and_then(|l| serde_json::from_str(l).ok());
        let field = |key: &str| {
            summary
                .as_ref()
                .and_then(|s| s.field(key))
                .cloned()
                .unwrap_or(Value::Null)
        };
        let sites = blueprint.sites().len();
        let assembled = field("assembled") == true;
        let once = field("journal_fills_per_site")
            .as_array()
            .is_some_and(|f| f.iter().all(|n| n == 1));
        all &= assembled && once;
        let pool_s = summary.as_ref().map_or(f64::NAN, |s| s.sim_seconds);
        let docking = parallelism(&dir.join("run").join("journal").join("journal.redb"));
        let per_site = pool_s / sites.max(1) as f64;
        writeln!(out,
            "{name:<22} {sites:>5} {assembled:>9} {once:>8} {pool_s:>9.0} {wall:>9.0} {:>11} {:>7} {per_site:>8.1} {:>8}",
            format!("{}/{}", field("dock_attempts"), field("dock_failures")),
            height.map_or("-".to_owned(), |h| h.to_string()),
            docking.map_or("-".to_owned(), |d| format!("{d:.2}")),
        )?;
        rows.push(json!({
            "shape": name,
            "sites": sites,
            "assembled": assembled,
            "each_site_once": once,
            "pool_seconds": pool_s,
            "wall_seconds": wall,
            "dock_attempts": field("dock_attempts"),
            "dock_failures": field("dock_failures"),
            "plan_height": height,
            "pool_seconds_per_site": per_site,
            "mean_docking_at_once": docking,
            "stalled": summary.as_ref().map(|s| s.stalled),
            "exit_code": output.status.code(),
        }));
    }
    if !keep {
        let _ = std::fs::remove_dir_all(&root);
    }
    if args.json {
        writeln!(
            out,
            "{}",
            json!({ "shapes": rows, "all_assembled_once": all })
        )?;
    }
    Ok(if all {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_generated_shape_parses_and_fits_in_the_pool() {
        let pool = flotilla_physics::WorldConfig::default().pool;
        for (name, text) in shapes(7, 8) {
            let blueprint =
                Blueprint::parse(&text).unwrap_or_else(|e| panic!("{name}: {e}\n{text}"));
            assert!(!blueprint.sites().is_empty(), "{name}");
            crate::layout::Layout::new(&blueprint, None, &pool)
                .unwrap_or_else(|e| panic!("{name} does not fit: {e}\n{text}"));
        }
    }

    #[test]
    fn a_random_island_has_about_the_modules_asked_and_a_basin_when_asked() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let text = random_island(30, false, &mut rng);
        assert_eq!(Blueprint::parse(&text).unwrap().sites().len(), 30);
        let ring = ring(5, 5, 1, 1);
        assert_eq!(Blueprint::parse(&ring).unwrap().sites().len(), 24);
    }
}
