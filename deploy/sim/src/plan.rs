//! `flotilla plan BLUEPRINT [--seed auto|SITE] [--json]`: the assembly plan of a blueprint.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::bail;
use flotilla_planning::{
    best_seed_with, BestSeed, BestSeedOptions, Blueprint, ModuleSize, Plan, Planner, SiteId,
    DEFAULT_MAX_SEEDS,
};
use flotilla_runtime::bounded_read::{read_bounded, MAX_INPUT_BYTES};
use serde_json::json;

/// `flotilla plan`'s options.
#[derive(clap::Args)]
pub struct Args {
    /// Blueprint file (rows of `[]` modules and `##` fixed pieces; see DESIGN.md).
    blueprint: PathBuf,
    /// Seed site id, or `auto` for the seed with the lowest plan.
    #[arg(long, default_value = "auto")]
    seed: String,
    /// Print one JSON object: sites, seed, edges, levels, height, closing, height_lower_bound.
    #[arg(long)]
    json: bool,
    /// With `--seed auto`: plan at most this many seeds (in increasing eccentricity); 0 plans
    /// until the best is proven.
    #[arg(long, default_value_t = DEFAULT_MAX_SEEDS)]
    max_seeds: usize,
}

/// Pictures wider or taller than this are left out of the summary.
const MAX_PICTURE_COLUMNS: usize = 240;
const MAX_PICTURE_ROWS: usize = 120;

/// Runs `flotilla plan`, its summary (or with `--json` its JSON object) to `out`.
pub fn run(args: Args, out: &mut dyn Write) -> anyhow::Result<ExitCode> {
    let name = args.blueprint.display().to_string();
    let bytes = read_bounded(&args.blueprint, MAX_INPUT_BYTES)?;
    let blueprint =
        Blueprint::from_bytes(&bytes).map_err(|error| anyhow::anyhow!("{name}: {error}"))?;
    let planner = Planner::new(&blueprint);
    let (plan, best) = match args.seed.as_str() {
        "auto" => {
            let options = BestSeedOptions {
                max_seeds: (args.max_seeds > 0).then_some(args.max_seeds),
            };
            let best = best_seed_with(&planner, options)
                .map_err(|error| anyhow::anyhow!("{name}: {error}"))?;
            (best.plan.clone(), Some(best))
        }
        text => {
            let Ok(seed) = text.parse::<SiteId>() else {
                bail!("--seed must be `auto` or a site id, not {text:?}");
            };
            let plan = planner
                .plan(seed)
                .map_err(|error| anyhow::anyhow!("{name}: {error}"))?;
            (plan, None)
        }
    };
    // For a given seed its eccentricity; for the best seed the smallest of any site.
    let lower_bound = match &best {
        Some(best) => best.eccentricity_bound,
        None => planner
            .height_lower_bound(plan.seed)
            .map_err(|error| anyhow::anyhow!("{name}: {error}"))?,
    };
    if args.json {
        writeln!(
            out,
            "{}",
            to_json(&blueprint, &plan, best.as_ref(), lower_bound)
        )?;
    } else {
        print_summary(out, &name, &blueprint, &plan, best.as_ref(), lower_bound)?;
    }
    Ok(ExitCode::SUCCESS)
}

fn to_json(
    blueprint: &Blueprint,
    plan: &Plan,
    best: Option<&BestSeed>,
    lower_bound: usize,
) -> serde_json::Value {
    let positions = blueprint.positions(ModuleSize::default());
    let sites: Vec<_> = blueprint
        .sites()
        .iter()
        .zip(&positions)
        .enumerate()
        .map(|(id, (place, position))| json!({"id": id, "row": place.row, "col": place.col, "x": position.x, "y": position.y}))
        .collect();
    let mut value = json!({
        "sites": sites,
        "seed": plan.seed,
        "edges": plan.edges,
        "levels": plan.levels,
        "height": plan.height,
        "closing": plan.closing,
        "height_lower_bound": lower_bound,
    });
    if let Some(best) = best {
        value["seed_eccentricity"] = json!(best.eccentricity);
        value["eccentricity_bound"] = json!(best.eccentricity_bound);
        value["seeds_planned"] = json!(best.seeds_planned);
        value["proven_best"] = json!(best.proven_best);
    }
    value
}

fn print_summary(
    out: &mut dyn Write,
    name: &str,
    blueprint: &Blueprint,
    plan: &Plan,
    best: Option<&BestSeed>,
    lower_bound: usize,
) -> std::io::Result<()> {
    let sites = blueprint.sites().len();
    let seed = blueprint.sites()[plan.seed];
    writeln!(
        out,
        "{name}: {sites} sites, {} fixed pieces",
        blueprint.fixed_pieces().len()
    )?;
    write!(
        out,
        "seed {} (row {}, column {}), height {}",
        plan.seed, seed.row, seed.col, plan.height
    )?;
    match best {
        Some(best) => writeln!(
            out,
            " ({} after planning {} seeds; its eccentricity {}, no seed can go below {})",
            if best.proven_best {
                "best seed, proven"
            } else {
                "lowest found, not proven best"
            },
            best.seeds_planned,
            best.eccentricity,
            best.eccentricity_bound
        ),
        None => writeln!(out),
    }?;
    writeln!(
        out,
        "height lower bound {lower_bound} ({}): the plan is {} above it",
        if best.is_some() {
            "the smallest eccentricity of any seed"
        } else {
            "this seed's eccentricity"
        },
        plan.height.saturating_sub(lower_bound)
    )?;
    writeln!(
        out,
        "{} precedence edges; sites per level: {}",
        plan.edges.len(),
        level_counts(plan)
    )?;
    if plan.closing.is_empty() {
        writeln!(out, "no closing sites")?;
    } else {
        let ids: Vec<String> = plan.closing.iter().map(ToString::to_string).collect();
        writeln!(
            out,
            "closing sites (dock to the structure and to fixed pieces at once): {}",
            ids.join(", ")
        )?;
    }
    let width = blueprint
        .sites()
        .iter()
        .chain(blueprint.fixed_pieces())
        .map(|p| p.col + 2)
        .max()
        .unwrap_or(0);
    if width > MAX_PICTURE_COLUMNS || blueprint.rows() > MAX_PICTURE_ROWS {
        writeln!(
            out,
            "(blueprint too large to draw: {} rows x {width} columns)",
            blueprint.rows()
        )?;
        return Ok(());
    }
    writeln!(out)?;
    let wide = plan.height >= 100;
    writeln!(
        out,
        "levels at each site ({}`##` fixed, `()` seed):",
        if wide { "last two digits; " } else { "" }
    )?;
    let mut canvas = vec![vec![' '; width]; blueprint.rows()];
    let level = plan.level_of(sites);
    for (id, place) in blueprint.sites().iter().enumerate() {
        let label = if SiteId(id) == plan.seed {
            "()".to_string()
        } else {
            format!("{:02}", level[id] % 100)
        };
        for (offset, ch) in label.chars().enumerate() {
            canvas[place.row][place.col + offset] = ch;
        }
    }
    for place in blueprint.fixed_pieces() {
        canvas[place.row][place.col] = '#';
        canvas[place.row][place.col + 1] = '#';
    }
    for row in canvas {
        writeln!(out, "  {}", row.into_iter().collect::<String>().trim_end())?;
    }
    Ok(())
}

fn level_counts(plan: &Plan) -> String {
    const SHOWN: usize = 24;
    let mut counts: Vec<String> = plan
        .levels
        .iter()
        .take(SHOWN)
        .map(|ids| ids.len().to_string())
        .collect();
    if plan.levels.len() > SHOWN {
        counts.push("...".to_string());
    }
    counts.join(" ")
}
