//! Scenario assembly (paper VIII-2 and VIII-3, Figs. 7, 16 and 17): the coordinator on central
//! assembles a blueprint (default: the island of six) from free boats along the south of the
//! pool, and the structure is then held on station. The run ends when every site holds a module.
//!
//! Two ways to begin, as in the paper (the layout in the pool: [`super::layout`]):
//! - a blueprint without fixed pieces (an island): boat 0 starts docked at the seed site of least
//!   plan height;
//! - a blueprint with fixed pieces `##` (a bridge between ramps, a pier): the ramps are
//!   land-anchored against the pool wall they touch, and the first module docks to the ramp at
//!   one end ("a seed fixed at one end"). Such a run has six motile boats unless `--boats` says
//!   otherwise.
//!
//! When every boat is docked and sites remain, the coordinator has docked boats replaced by
//! passive modules and the boats put back at their homes (the paper's phases); an island keeps
//! its seed boat, which holds the structure on station. `--boats` equal to the number of sites
//! makes every module motile.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use flotilla_coordinator::{Change, DockingConfig, Holder, Journal, SiteState};
use flotilla_messages::fleet::PullOut;
use flotilla_model::Pose2;
use flotilla_physics::WorldConfig;
use flotilla_planning::{Blueprint, Point, SiteId};
use serde_json::{Map, Value};

use super::layout::Layout;
use super::monitor::Observed;
use super::scenario::{ActorLine, Marks, Scenario};

const ISLAND: &str = include_str!("../../blueprints/island6.txt");
/// A module is in place within this distance of its site.
const SITE_TOLERANCE_M: f64 = 0.05;

/// A site the pool's truth and the coordinator's journal disagree on.
struct Difference {
    site: usize,
    filled_in_pool: bool,
    /// The nearest module or boat to the site's centre: a drifted one shows here.
    nearest_m: Option<f64>,
}

pub struct Assembly {
    starts: Vec<Pose2>,
    /// Where each boat returns when recycled.
    homes: Vec<Pose2>,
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
    pub fn new(
        boats: Option<usize>,
        blueprint: Option<&Path>,
        work: &Path,
    ) -> anyhow::Result<Self> {
        let text = match blueprint {
            Some(path) => flotilla_runtime::bounded_read::read_to_string_bounded(
                path,
                flotilla_runtime::bounded_read::MAX_INPUT_BYTES,
            )
            .context("cannot read the blueprint")?,
            None => ISLAND.to_owned(),
        };
        let parsed = Blueprint::parse(&text).context("blueprint")?;
        let layout = Layout::new(&parsed, boats, &WorldConfig::default().pool)?;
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
            starts: layout.starts,
            homes: layout.homes,
            sites: layout.sites,
            fixed: layout.fixed,
            seed: layout.seed,
            seed_location: layout.seed_location,
            seeded_from_fixed: layout.seeded_from_fixed,
            blueprint,
            journal,
            settled_s: docking.close_wait_s + 2.0,
        })
    }

    /// Sites holding a passive module, or a boat that sits there on a station plan issued long
    /// enough ago.
    fn filled(&self, observed: &Observed) -> usize {
        self.filled_sites(observed).iter().filter(|&&f| f).count()
    }

    /// Which sites hold a module in the pool's truth, by site id.
    fn filled_sites(&self, observed: &Observed) -> Vec<bool> {
        let near = |pose: &Pose2, site: &Point| {
            (pose.x - site.x).hypot(pose.y - site.y) <= SITE_TOLERANCE_M
        };
        self.sites
            .iter()
            .map(|site| {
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
            .collect()
    }

    /// The sites where the pool's truth and the coordinator's latest account differ.
    fn differences(&self, observed: &Observed) -> Vec<Difference> {
        let Some(diagnosis) = &observed.diagnosis else {
            return Vec::new();
        };
        self.filled_sites(observed)
            .into_iter()
            .enumerate()
            .filter(|&(site, truth)| diagnosis.filled.contains(&(site as u32)) != truth)
            .map(|(site, filled_in_pool)| Difference {
                site,
                filled_in_pool,
                nearest_m: self.nearest_piece(site, observed),
            })
            .collect()
    }

    /// How far the nearest module or boat in the pool's truth is from `site`'s centre.
    fn nearest_piece(&self, site: usize, observed: &Observed) -> Option<f64> {
        let at = self.sites.get(site)?;
        observed
            .modules
            .iter()
            .chain(observed.truth.iter().map(|t| &t.pose))
            .map(|p| (p.x - at.x).hypot(p.y - at.y))
            .min_by(f64::total_cmp)
    }
}

impl Scenario for Assembly {
    fn start_poses(&self) -> &[Pose2] {
        &self.starts
    }

    fn anchored(&self) -> Vec<Pose2> {
        self.fixed
            .iter()
            .map(|p| Pose2::new(p.x, p.y, 0.0))
            .collect()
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
        // `=` keeps a leading minus from reading as a flag.
        args.extend(
            self.homes
                .iter()
                .map(|p| format!("--home={},{},{}", p.x, p.y, p.heading)),
        );
        vec![
            ActorLine {
                name: "coordinator".into(),
                kind: "coordinator".into(),
                args,
            },
            ActorLine {
                name: "assembly-planner".into(),
                kind: "assembly-planner".into(),
                args: Vec::new(),
            },
            ActorLine {
                name: "trajectory-planner".into(),
                kind: "trajectory-planner".into(),
                args: Vec::new(),
            },
        ]
    }

    /// Every site filled in the pool's truth, and the coordinator, which checks its journal
    /// against the sensed structure, agrees.
    fn complete_in_truth(&self, observed: &Observed) -> bool {
        self.filled(observed) == self.sites.len()
    }

    fn done(&self, observed: &Observed) -> bool {
        self.filled(observed) == self.sites.len() && observed.progress.is_none_or(|p| p.done)
    }

    fn advancing(&self, observed: &Observed) -> Option<u64> {
        let progress = observed.progress.unwrap_or_default();
        Some(
            [
                self.filled(observed) as u64,
                u64::from(progress.filled),
                progress.dock_attempts,
                progress.sites_lost,
            ]
            .iter()
            .fold(0, |key, &v| key.wrapping_mul(1_000_003).wrapping_add(v)),
        )
    }

    /// A boat at the site goes back to its home; a passive module leaves the pool.
    fn pull_out(&self, site: usize, observed: &Observed) -> Option<PullOut> {
        let at = *self.sites.get(site)?;
        let boat = observed
            .truth
            .iter()
            .find(|t| (t.pose.x - at.x).hypot(t.pose.y - at.y) <= SITE_TOLERANCE_M)
            .map(|t| t.boat as usize);
        let to = boat
            .and_then(|b| self.homes.get(b))
            .copied()
            .unwrap_or_default();
        Some(PullOut {
            at: Pose2::new(at.x, at.y, 0.0),
            to,
        })
    }

    fn diagnose(&self, observed: &Observed) -> Vec<String> {
        let mut lines = Vec::new();
        match &observed.diagnosis {
            None => lines.push("the coordinator has sent no diagnosis".to_owned()),
            Some(d) => {
                if d.open.is_empty() && d.lanes_crossed.is_empty() && d.displaced.is_empty() {
                    lines.push("no site is open".to_owned());
                }
                lines.extend(d.displaced.iter().map(|(site, off)| {
                    format!("site {site}: filled, but its module is sensed {off:.3} m off the site")
                }));
                lines.extend(
                    d.open
                        .iter()
                        .map(|o| format!("site {}: {}", o.site, o.wait)),
                );
                lines.extend(d.lanes_crossed.iter().map(|(site, other)| {
                    format!(
                        "site {site}: cannot open, its docking lane crosses open site {other}'s"
                    )
                }));
            }
        }
        lines.extend(self.differences(observed).into_iter().map(|d| {
            let site = d.site;
            match (d.filled_in_pool, d.nearest_m) {
                (true, _) => {
                    format!("site {site}: filled in the pool, open in the coordinator's journal")
                }
                (false, Some(m)) => format!("site {site}: filled in the coordinator's journal, but the nearest piece in the pool is {m:.3} m from it"),
                (false, None) => format!("site {site}: filled in the coordinator's journal, but no piece is in the pool"),
            }
        }));
        lines
    }

    fn reached(&self, observed: &Observed) -> usize {
        self.filled(observed)
    }

    fn headline(&self, observed: &Observed) -> String {
        format!(
            "{} of {} sites filled",
            self.filled(observed),
            self.sites.len()
        )
    }

    /// The sites filled as the coordinator's journal has them: that count survives its
    /// restarts, where the pool's truth count (which ends the run) drops for a few seconds
    /// each time a restarted coordinator issues every hold again.
    fn progress(&self, observed: &Observed) -> String {
        const WIDTH: usize = 20;
        let (filled, attempts, failures) = observed.progress.map_or_else(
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
        if let Some(progress) = observed.progress {
            map.insert("coordinator_filled".into(), Value::from(progress.filled));
        }
        let differ: Vec<Value> = self
            .differences(observed)
            .into_iter()
            .map(|d| serde_json::json!({"site": d.site, "filled_in_pool": d.filled_in_pool, "filled_in_journal": !d.filled_in_pool, "nearest_piece_m": d.nearest_m}))
            .collect();
        map.insert("sites_differ".into(), Value::from(differ));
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
                let mut lost = vec![false; self.sites.len()];
                let (mut sites_lost, mut refills) = (0u64, 0u64);
                for change in changes() {
                    match change {
                        Change::Site {
                            site,
                            state:
                                SiteState::Filled {
                                    by: Holder::Boat(_),
                                },
                        } => {
                            if let Some(n) = fills.get_mut(site.index()) {
                                *n += 1;
                            }
                            if lost.get(site.index()) == Some(&true) {
                                refills += 1;
                            }
                        }
                        Change::Lost { site, .. } => {
                            sites_lost += 1;
                            if let Some(l) = lost.get_mut(site.index()) {
                                *l = true;
                            }
                        }
                        _ => {}
                    }
                }
                map.insert("sites_lost".into(), Value::from(sites_lost));
                map.insert("refills".into(), Value::from(refills));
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
            sites_lost: 0,
            refills: 0,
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
        let bridge_path = deploy.join("../blueprints/bridge33.txt");
        let bridge = bridge_path.as_path();
        let scenario = Assembly::new(None, Some(bridge), &work).unwrap();
        assert_eq!(scenario.starts.len(), super::super::layout::PHASE_BOATS);
        assert_eq!((scenario.sites.len(), scenario.anchored().len()), (33, 6));
        let pool = WorldConfig::default().pool;
        let module = flotilla_planning::ModuleSize::POOL;
        let north = scenario
            .fixed
            .iter()
            .map(|p| p.y + module.width / 2.0)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!((north - pool.max_y).abs() < 1e-9, "north ramp on the wall");
        for p in scenario.sites.iter().chain(&scenario.fixed) {
            assert!(
                p.x - module.length / 2.0 >= pool.min_x && p.x + module.length / 2.0 <= pool.max_x
            );
            assert!(p.y - module.width / 2.0 >= pool.min_y - 1e-9);
            for start in &scenario.starts {
                assert!(
                    (p.x - start.x).hypot(p.y - start.y) > 0.5,
                    "{start:?} clear of {p:?}"
                );
            }
        }
        let args = &scenario.central_actors()[0].args;
        assert!(args
            .windows(2)
            .any(|w| w[0] == "--seed-site" && w[1] == "fixed"));
        assert_eq!(
            args.iter().filter(|a| a.starts_with("--home=")).count(),
            super::super::layout::PHASE_BOATS
        );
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
