//! Scenario assembly (paper VIII-2 and VIII-3, Figs. 7, 16 and 17): the coordinator on central
//! assembles a blueprint (default: the island of six) from free boats along the south of the
//! pool, and the structure is then held on station. The run ends when every site holds a module.
//!
//! Two ways to begin, as in the paper:
//! - a blueprint without fixed pieces (the island): boat 0 starts docked at the seed site of least
//!   plan height;
//! - a blueprint with fixed pieces `##` (the bridge between two ramps): the ramps are
//!   land-anchored in the pool, the blueprint's north edge along the pool's north wall, and the
//!   first module docks to the ramp at one end ("a seed fixed at one end"). Such a run has six
//!   motile boats unless `--boats` says otherwise; when all of them are docked and sites remain,
//!   the coordinator has each replaced by a passive module and the boat put back at its start (the
//!   paper's phases). `--boats` equal to the number of sites makes every module motile.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use flotilla_coordinator::{
    choose_seed, fixed_locations, site_locations, Change, DockingConfig, Holder, Journal,
    SeedChoice, SiteState,
};
use flotilla_physics::{Pose2, WorldConfig};
use flotilla_planning::{Blueprint, ModuleSize, Point, SiteId};
use serde_json::{Map, Value};

use super::monitor::Observed;
use super::scenario::{ActorLine, Marks, Scenario};

const ISLAND: &str = include_str!("../../blueprints/island6.txt");
/// The island's seed site in the pool: north of the middle, clear of the free boats' row.
const ISLAND_SEED_LOCATION: Point = Point::new(0.0, 0.6);
/// A blueprint with fixed pieces has the west edge of its bounding box here, its north edge on
/// the pool's north wall: the bridge then spans the north-east of the pool with open water east
/// of its far end, where the closing modules slide in.
const FIXED_WEST_EDGE_X_M: f64 = 1.5;
/// The paper's bridge phases: up to six motile modules at a time.
const PHASE_BOATS: usize = 6;
/// Free boats start in rows, west to east from this x, this far apart...
const START_WEST_X_M: f64 = -5.8;
const START_SPACING_M: f64 = 0.9;
const ROW_BOATS: usize = 12;
/// ...on these rows (the third only for a fleet of more than 24, west of the structure).
const START_ROWS_Y_M: [f64; 3] = [-1.2, -1.6, 0.4];
/// A module is in place within this distance of its site.
const SITE_TOLERANCE_M: f64 = 0.05;

pub struct Assembly {
    starts: Vec<Pose2>,
    sites: Vec<Point>,
    fixed: Vec<Point>,
    seed: SiteId,
    seed_location: Point,
    /// Seeded from a fixed piece: no boat starts docked.
    seeded_from_fixed: bool,
    blueprint: PathBuf,
    journal: PathBuf,
    /// A station plan at a site counts as docked once it is older than a closing stage lasts.
    settled_s: f64,
}

impl Assembly {
    /// Lays out `boats` boats for `blueprint` (the island of six if none) and writes the
    /// coordinator's blueprint and a fresh journal path under `work`.
    pub fn new(boats: Option<usize>, blueprint: Option<&Path>, work: &Path) -> anyhow::Result<Self> {
        let text = match blueprint {
            Some(path) => flotilla_runtime::bounded_read::read_to_string_bounded(
                path,
                flotilla_runtime::bounded_read::MAX_INPUT_BYTES,
            )
            .context("cannot read the blueprint")?,
            None => ISLAND.to_owned(),
        };
        let parsed = Blueprint::parse(&text).context("blueprint")?;
        let site_count = parsed.sites().len();
        let seeded_from_fixed = !parsed.fixed_pieces().is_empty();
        let (seed, seed_location) = if seeded_from_fixed {
            let seed = choose_seed(&parsed, SeedChoice::Fixed)?;
            (seed, fixed_seed_location(&parsed, seed))
        } else {
            (choose_seed(&parsed, SeedChoice::Auto)?, ISLAND_SEED_LOCATION)
        };
        // Islands start their free boats on one row, fixed-piece blueprints on up to three.
        let most = if seeded_from_fixed {
            START_ROWS_Y_M.len() * ROW_BOATS
        } else {
            ROW_BOATS + 1
        };
        let boats = boats.unwrap_or(if seeded_from_fixed {
            PHASE_BOATS.min(site_count)
        } else {
            site_count.min(ROW_BOATS + 1)
        });
        anyhow::ensure!(
            (1..=most.min(site_count)).contains(&boats),
            "this assembly runs with 1 to {} boats (no more than its {site_count} sites), not {boats}",
            most.min(site_count)
        );
        let sites = site_locations(&parsed, seed, seed_location);
        let fixed = fixed_locations(&parsed, seed, seed_location);
        let mut starts = Vec::with_capacity(boats);
        let free = if seeded_from_fixed {
            boats
        } else {
            starts.push(Pose2::new(seed_location.x, seed_location.y, 0.0));
            boats - 1
        };
        if seeded_from_fixed {
            starts.extend((0..free).map(|k| {
                let x = START_WEST_X_M + (k % ROW_BOATS) as f64 * START_SPACING_M;
                Pose2::new(x, START_ROWS_Y_M[k / ROW_BOATS], 0.0)
            }));
        } else {
            // One row centred under the island.
            starts.extend((0..free).map(|k| {
                let x = (k as f64 - (free as f64 - 1.0) / 2.0) * START_SPACING_M;
                Pose2::new(x, START_ROWS_Y_M[0], 0.0)
            }));
        }
        std::fs::create_dir_all(work)
            .with_context(|| format!("cannot create {}", work.display()))?;
        let blueprint = work.join("blueprint.txt");
        std::fs::write(&blueprint, &text)
            .with_context(|| format!("cannot write {}", blueprint.display()))?;
        let journal = work.join("journal.redb");
        match std::fs::remove_file(&journal) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => {
                return Err(e).with_context(|| {
                    format!("cannot remove the old journal {}", journal.display())
                })
            }
        }
        let docking = DockingConfig::default();
        Ok(Self {
            starts,
            sites,
            fixed,
            seed,
            seed_location,
            seeded_from_fixed,
            blueprint,
            journal,
            settled_s: docking.close_wait_s + 2.0,
        })
    }

    /// Sites holding a passive module, or a boat that sits there on a station plan issued long
    /// enough ago.
    fn filled(&self, observed: &Observed) -> usize {
        let near = |pose: &Pose2, site: &Point| {
            (pose.x - site.x).hypot(pose.y - site.y) <= SITE_TOLERANCE_M
        };
        self.sites
            .iter()
            .filter(|site| {
                observed.modules.iter().any(|module| near(module, site))
                    || observed.truth.iter().any(|truth| {
                        near(&truth.pose, site)
                            && observed.plans.get(&truth.boat).is_some_and(|plan| {
                                let hold = plan.final_pose();
                                plan.waypoints().len() == 1
                                    && (hold.x - site.x).hypot(hold.y - site.y) < 1e-6
                                    && observed.time_s - plan.end_time_s() >= self.settled_s
                            })
                    })
            })
            .count()
    }
}

/// Where the seed site goes so that the blueprint's bounding box has its west edge at
/// `FIXED_WEST_EDGE_X_M` and its north edge on the pool's north wall.
fn fixed_seed_location(blueprint: &Blueprint, seed: SiteId) -> Point {
    let module = ModuleSize::POOL;
    let height = blueprint.rows() as f64 * module.width;
    let north_wall = WorldConfig::default().pool.max_y;
    let seed_at = blueprint.positions(module)[seed];
    Point::new(
        FIXED_WEST_EDGE_X_M + seed_at.x,
        north_wall - height + seed_at.y,
    )
}

impl Scenario for Assembly {
    fn start_poses(&self) -> &[Pose2] {
        &self.starts
    }

    fn anchored(&self) -> Vec<Pose2> {
        self.fixed.iter().map(|p| Pose2::new(p.x, p.y, 0.0)).collect()
    }

    fn central_actors(&self) -> Vec<ActorLine> {
        let seed_site = if self.seeded_from_fixed {
            "fixed".to_owned()
        } else {
            self.seed.to_string()
        };
        let mut args: Vec<String> = [
            ("--blueprint", self.blueprint.display().to_string()),
            ("--journal", self.journal.display().to_string()),
            ("--boats", self.starts.len().to_string()),
            ("--seed-site", seed_site),
            ("--seed-x", self.seed_location.x.to_string()),
            ("--seed-y", self.seed_location.y.to_string()),
        ]
        .into_iter()
        .flat_map(|(k, v)| [k.to_owned(), v])
        .collect();
        // Recycled boats go back where they started; `=` keeps a leading minus from reading as
        // a flag.
        args.extend(
            self.starts
                .iter()
                .map(|p| format!("--home={},{},{}", p.x, p.y, p.heading)),
        );
        vec![ActorLine {
            name: "coordinator".into(),
            kind: "coordinator".into(),
            args,
        }]
    }

    fn done(&self, observed: &Observed) -> bool {
        self.filled(observed) == self.sites.len()
    }

    fn reached(&self, observed: &Observed) -> usize {
        self.filled(observed)
    }

    /// The sites filled as the coordinator's journal has them: that count survives its
    /// restarts, where the pool's truth count (which ends the run) drops for a few seconds
    /// each time a restarted coordinator issues every hold again.
    fn progress(&self, observed: &Observed) -> String {
        const WIDTH: usize = 20;
        let (filled, attempts, failures) = observed
            .progress
            .map_or_else(
                || (self.filled(observed), 0, 0),
                |p| (p.filled as usize, p.dock_attempts, p.dock_failures),
            );
        let filled = filled.min(self.sites.len());
        let bar = filled * WIDTH / self.sites.len().max(1);
        format!(
            "[{}{}] {filled}/{} sites  docking attempts {attempts} ({failures} failed)",
            "#".repeat(bar),
            "-".repeat(WIDTH - bar),
            self.sites.len()
        )
    }

    fn summary(&self, observed: &Observed) -> Map<String, Value> {
        let mut map = Map::new();
        map.insert("sites".into(), Value::from(self.sites.len()));
        map.insert("filled".into(), Value::from(self.filled(observed)));
        map.insert("assembled".into(), Value::from(self.done(observed)));
        map.insert(
            "journal".into(),
            Value::from(self.journal.display().to_string()),
        );
        // The trees are down when the summary is made, so the journal is free to read.
        match Journal::open(&self.journal) {
            Ok((_, replay)) => {
                let changes = || replay.steps.iter().flatten();
                let judged = changes()
                    .filter(|c| matches!(c, Change::Judged { .. }))
                    .count();
                let failed = changes()
                    .filter(|c| matches!(c, Change::Judged { success: false, .. }))
                    .count();
                let mut fills = vec![0u32; self.sites.len()];
                for change in changes() {
                    if let Change::Site {
                        site,
                        state: SiteState::Filled { by: Holder::Boat(_) },
                    } = change
                    {
                        if let Some(n) = fills.get_mut(*site) {
                            *n += 1;
                        }
                    }
                }
                let recycled = changes()
                    .filter(|c| matches!(c, Change::Recycled { .. }))
                    .count();
                map.insert("dock_attempts".into(), Value::from(judged));
                map.insert("recycled".into(), Value::from(recycled));
                map.insert("dock_failures".into(), Value::from(failed));
                map.insert("journal_fills_per_site".into(), Value::from(fills));
            }
            Err(e) => {
                map.insert("journal_error".into(), Value::from(e.to_string()));
            }
        }
        map
    }

    /// The coordinator's recycle requests reach the pool in wall time.
    fn repeatable_in_lockstep(&self) -> bool {
        false
    }

    fn structure(&self, observed: &Observed) -> Vec<Pose2> {
        let near_a_site = |pose: &Pose2| {
            self.sites
                .iter()
                .any(|s| (pose.x - s.x).hypot(pose.y - s.y) <= SITE_TOLERANCE_M)
        };
        let boats = observed.truth.iter().map(|t| t.pose);
        observed
            .modules
            .iter()
            .copied()
            .chain(boats)
            .filter(near_a_site)
            .collect()
    }

    fn marks(&self) -> Marks {
        Marks {
            goals: self.sites.iter().map(|s| (s.x, s.y)).collect(),
            virtual_obstacles: Vec::new(),
            anchored: self.anchored(),
        }
    }
}

#[cfg(test)]
mod tests {
    use flotilla_messages::fleet::AssemblyProgress;

    use super::*;

    #[test]
    fn the_progress_bar_counts_the_sites_the_coordinators_journal_has_filled() {
        let work =
            std::env::temp_dir().join(format!("flotilla-assembly-progress-{}", std::process::id()));
        let scenario = Assembly::new(None, None, &work).unwrap();
        let mut observed = Observed::default();
        let line = scenario.progress(&observed);
        assert!(line.contains("0/6 sites"), "{line}");
        // No boat is on its site in the pool's truth, but the journal has four filled.
        observed.progress = Some(AssemblyProgress {
            sites: 6,
            filled: 4,
            dock_attempts: 5,
            dock_failures: 1,
            done: false,
        });
        let line = scenario.progress(&observed);
        assert!(
            line.contains("4/6 sites") && line.contains("docking attempts 5 (1 failed)"),
            "{line}"
        );
        let _ = std::fs::remove_dir_all(&work);
    }

    #[test]
    fn the_island_layout_puts_boat_zero_on_the_seed_site_and_the_free_boats_clear_of_the_structure()
    {
        let work =
            std::env::temp_dir().join(format!("flotilla-assembly-layout-{}", std::process::id()));
        let scenario = Assembly::new(None, None, &work).unwrap();
        let seed = scenario.sites[scenario.seed];
        assert!(
            (scenario.starts[0].x - seed.x).abs() < 1e-9
                && (scenario.starts[0].y - seed.y).abs() < 1e-9
        );
        for start in &scenario.starts[1..] {
            assert!(scenario
                .sites
                .iter()
                .all(|s| (s.x - start.x).hypot(s.y - start.y) > 1.0));
        }
        assert_eq!(scenario.central_actors()[0].kind, "coordinator");
        assert!(scenario.anchored().is_empty());
        assert!(
            Assembly::new(Some(7), None, &work).is_err(),
            "more boats than sites"
        );
        let _ = std::fs::remove_dir_all(&work);
    }

    #[test]
    fn the_bridge_hangs_from_the_north_wall_inside_the_pool_with_six_motile_boats_clear_of_it() {
        let work =
            std::env::temp_dir().join(format!("flotilla-bridge-layout-{}", std::process::id()));
        // The checkout cargo runs the test from (a shared target directory keeps the path of
        // the one it was compiled in).
        let deploy = std::env::var_os("CARGO_MANIFEST_DIR")
            .map_or_else(|| env!("CARGO_MANIFEST_DIR").into(), PathBuf::from);
        let bridge_path = deploy.join("blueprints/bridge33.txt");
        let bridge = bridge_path.as_path();
        let scenario = Assembly::new(None, Some(bridge), &work).unwrap();
        assert_eq!(scenario.starts.len(), PHASE_BOATS);
        assert_eq!((scenario.sites.len(), scenario.anchored().len()), (33, 6));
        let pool = WorldConfig::default().pool;
        let module = ModuleSize::POOL;
        let north = scenario
            .fixed
            .iter()
            .map(|p| p.y + module.width / 2.0)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!((north - pool.max_y).abs() < 1e-9, "north ramp on the wall");
        for p in scenario.sites.iter().chain(&scenario.fixed) {
            assert!(p.x - module.length / 2.0 >= pool.min_x && p.x + module.length / 2.0 <= pool.max_x);
            assert!(p.y - module.width / 2.0 >= pool.min_y - 1e-9);
            for start in &scenario.starts {
                assert!((p.x - start.x).hypot(p.y - start.y) > 0.5, "{start:?} clear of {p:?}");
            }
        }
        let args = &scenario.central_actors()[0].args;
        assert!(args.windows(2).any(|w| w[0] == "--seed-site" && w[1] == "fixed"));
        assert_eq!(args.iter().filter(|a| a.starts_with("--home=")).count(), PHASE_BOATS);
        let all_motile = Assembly::new(Some(33), Some(bridge), &work).unwrap();
        for (k, a) in all_motile.starts.iter().enumerate() {
            for b in &all_motile.starts[k + 1..] {
                assert!((a.x - b.x).hypot(a.y - b.y) >= 0.4);
            }
            for p in all_motile.sites.iter().chain(&all_motile.fixed) {
                assert!((p.x - a.x).hypot(p.y - a.y) > 0.5, "{a:?} clear of {p:?}");
            }
        }
        assert!(Assembly::new(Some(34), Some(bridge), &work).is_err());
        let _ = std::fs::remove_dir_all(&work);
    }
}
