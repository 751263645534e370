//! Scenario assembly (paper VIII-2, Figs. 7 and 16): the coordinator on central assembles a
//! blueprint (default: the island of six) from boat 0, which starts docked at the seed site, and
//! free boats along the south of the pool; the structure is then held on station. The run ends
//! when every site holds a boat on its docked station plan.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use flotilla_coordinator::{
    choose_seed, site_locations, Change, DockingConfig, Journal, SeedChoice, SiteState,
};
use flotilla_physics::Pose2;
use flotilla_planning::{Blueprint, Point, SiteId};
use serde_json::{Map, Value};

use super::monitor::Observed;
use super::scenario::{ActorLine, Marks, Scenario};

const ISLAND: &str = include_str!("../../blueprints/island6.txt");
/// The seed site's place in the pool: north of the middle, clear of the free boats' row.
const SEED_LOCATION: Point = Point::new(0.0, 0.6);
/// Free boats start on this row, this far apart.
const START_ROW_Y_M: f64 = -1.2;
const START_SPACING_M: f64 = 0.9;
/// Widest row of free starts that fits the 12.8 m pool.
const MAX_FREE: usize = 12;
/// A module is in place within this distance of its site.
const SITE_TOLERANCE_M: f64 = 0.05;

pub struct Assembly {
    starts: Vec<Pose2>,
    sites: Vec<Point>,
    seed: SiteId,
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
            Some(path) => std::fs::read_to_string(path)
                .with_context(|| format!("cannot read blueprint {}", path.display()))?,
            None => ISLAND.to_owned(),
        };
        let parsed = Blueprint::parse(&text).context("blueprint")?;
        let boats = boats.unwrap_or_else(|| parsed.sites().len().min(MAX_FREE + 1));
        anyhow::ensure!(
            (1..=MAX_FREE + 1).contains(&boats),
            "assembly runs with 1 to {} boats, not {boats}",
            MAX_FREE + 1
        );
        let seed = choose_seed(&parsed, SeedChoice::Auto)?;
        let sites = site_locations(&parsed, seed, SEED_LOCATION);
        let free = boats - 1;
        let mut starts = vec![Pose2::new(SEED_LOCATION.x, SEED_LOCATION.y, 0.0)];
        starts.extend((0..free).map(|k| {
            let x = (k as f64 - (free as f64 - 1.0) / 2.0) * START_SPACING_M;
            Pose2::new(x, START_ROW_Y_M, 0.0)
        }));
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
            seed,
            blueprint,
            journal,
            settled_s: docking.close_wait_s + 2.0,
        })
    }

    /// Sites holding a boat that sits there on a station plan issued long enough ago.
    fn filled(&self, observed: &Observed) -> usize {
        self.sites
            .iter()
            .filter(|site| {
                observed.truth.iter().any(|truth| {
                    let near =
                        (truth.pose.x - site.x).hypot(truth.pose.y - site.y) <= SITE_TOLERANCE_M;
                    near && observed.plans.get(&truth.boat).is_some_and(|plan| {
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

impl Scenario for Assembly {
    fn start_poses(&self) -> &[Pose2] {
        &self.starts
    }

    fn central_actors(&self) -> Vec<ActorLine> {
        let args = [
            ("--blueprint", self.blueprint.display().to_string()),
            ("--journal", self.journal.display().to_string()),
            ("--boats", self.starts.len().to_string()),
            ("--seed-site", self.seed.to_string()),
            ("--seed-x", SEED_LOCATION.x.to_string()),
            ("--seed-y", SEED_LOCATION.y.to_string()),
        ];
        vec![ActorLine {
            name: "coordinator".into(),
            kind: "coordinator".into(),
            args: args
                .into_iter()
                .flat_map(|(k, v)| [k.to_owned(), v])
                .collect(),
        }]
    }

    fn done(&self, observed: &Observed) -> bool {
        self.filled(observed) == self.sites.len()
    }

    fn reached(&self, observed: &Observed) -> usize {
        self.filled(observed)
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
                        state: SiteState::Filled { .. },
                    } = change
                    {
                        if let Some(n) = fills.get_mut(*site) {
                            *n += 1;
                        }
                    }
                }
                map.insert("dock_attempts".into(), Value::from(judged));
                map.insert("dock_failures".into(), Value::from(failed));
                map.insert("journal_fills_per_site".into(), Value::from(fills));
            }
            Err(e) => {
                map.insert("journal_error".into(), Value::from(e.to_string()));
            }
        }
        map
    }

    fn marks(&self) -> Marks {
        Marks {
            goals: self.sites.iter().map(|s| (s.x, s.y)).collect(),
            virtual_obstacles: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        assert!(Assembly::new(Some(MAX_FREE + 2), None, &work).is_err());
        let _ = std::fs::remove_dir_all(&work);
    }
}
