//! One assembly run: the state machine, its state and its journal together. Every step's
//! changes are committed to the journal before they are applied and their plans handed out.

use std::path::Path;

use flotilla_messages::fleet::{AssemblyDiagnosis, AssemblyProgress, BoatPlan, Recycle};
use flotilla_messages::planner::{TrajectoryAnswer, TrajectoryRequest};
use flotilla_model::{BoatId, Fiducial, Pose2};
use flotilla_planning::{check, Blueprint, ModuleSize, ParseError, Point, SiteId, Violation};
use thiserror::Error;

use crate::journal::{Genesis, Journal, JournalError, Replay, Seeding};
use crate::machine::{Machine, MachineConfig};
use crate::state::{BoatState, Change, State};

/// Why an assembly cannot be begun or resumed.
#[derive(Debug, Error)]
pub enum AssemblyError {
    /// The blueprint does not parse.
    #[error("blueprint: {0}")]
    Blueprint(#[from] ParseError),
    /// The assembly plan is not a valid plan for the blueprint.
    #[error("assembly plan: {0}")]
    Plan(#[from] Violation),
    /// The fleet has no boats.
    #[error("an assembly needs at least one boat")]
    NoBoats,
    /// The number of home poses is neither zero nor one per boat (and homes are needed).
    #[error("{homes} home poses given for {boats} boats: give one per boat (in boat-id order), or none when there are at least as many boats as the {sites} sites")]
    Homes {
        /// Home poses given.
        homes: usize,
        /// Boats in the fleet.
        boats: u32,
        /// Sites in the blueprint.
        sites: usize,
    },
    /// An island assembled in phases has only its seed boat, which must stay docked.
    #[error("an island of {sites} sites needs at least two boats: its seed boat stays docked, holding it on station, while the others fill it in phases")]
    SeedBoatAlone {
        /// Sites in the blueprint.
        sites: usize,
    },
    /// The journal cannot be opened, read or written.
    #[error(transparent)]
    Journal(#[from] JournalError),
}

/// Where a planner runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Planning {
    /// The planner's own actor, asked over the planner topics.
    Actor,
    /// The planner called in the coordinator's process, each question answered as it is asked
    /// (for tests, benchmarks and a coordinator run alone).
    InProcess,
}

/// The boat registered docked at the seed site (unless the structure is seeded from a fixed
/// end).
pub const SEED_BOAT: BoatId = BoatId(0);

/// One assembly run: the state machine, its state and its journal, each step's changes journaled
/// before they are applied.
pub struct Assembly {
    machine: Machine,
    state: State,
    journal: Journal,
    /// Re-plan every boat at the next step (after a restart: boats in flight).
    replan_pending: bool,
    planning: Planning,
    /// A REPLAN came while a trajectory question waited: ask again once it is answered.
    ask_again: bool,
}

impl Assembly {
    /// Opens the journal at `journal`: resumes the assembly it holds, or begins `genesis` if it
    /// is new.
    pub fn open(
        journal: &Path,
        genesis: Genesis,
        config: MachineConfig,
        planning: Planning,
    ) -> Result<Assembly, AssemblyError> {
        let (journal, replay) = Journal::open(journal)?;
        Self::with_journal(journal, replay, genesis, config, planning)
    }

    /// [`Assembly::open`] on a journal already opened, which held `replay`.
    pub fn with_journal(
        mut journal: Journal,
        replay: Replay,
        genesis: Genesis,
        config: MachineConfig,
        planning: Planning,
    ) -> Result<Assembly, AssemblyError> {
        if genesis.boats == 0 {
            return Err(AssemblyError::NoBoats);
        }
        let blueprint = Blueprint::parse(&genesis.blueprint)?;
        let sites = blueprint.sites().len();
        let homes = genesis.homes.len();
        let recycles = (genesis.boats as usize) < sites;
        if (homes != 0 || recycles) && homes != genesis.boats as usize {
            return Err(AssemblyError::Homes {
                homes,
                boats: genesis.boats,
                sites,
            });
        }
        if recycles && genesis.boats < 2 && genesis.seeding == Seeding::SeedBoat {
            return Err(AssemblyError::SeedBoatAlone { sites });
        }
        // The plan may come from another process: it is checked, not trusted.
        check(&blueprint, &genesis.plan)?;
        let plan = &genesis.plan;
        let mut state = State::new(
            &blueprint,
            plan.seed,
            genesis.seed_location,
            genesis.boats,
            &genesis.homes,
        );
        let machine = Machine::new(blueprint, plan, config);
        match &replay.genesis {
            None => journal.begin(&genesis)?,
            Some(held) => {
                let what = if held.blueprint != genesis.blueprint {
                    Some("the blueprint")
                } else if held.plan != genesis.plan {
                    Some("the assembly plan")
                } else if held.boats != genesis.boats {
                    Some("the number of boats")
                } else if held.seed_location != genesis.seed_location {
                    Some("the seed location")
                } else if held.seeding != genesis.seeding {
                    Some("the seeding")
                } else if held.homes != genesis.homes {
                    Some("the boats' homes")
                } else {
                    None
                };
                if let Some(what) = what {
                    return Err(JournalError::Mismatch {
                        path: journal.path().to_owned(),
                        what,
                    }
                    .into());
                }
            }
        }
        for step in &replay.steps {
            for change in step {
                state.apply(change);
            }
        }
        let resumed = !replay.steps.is_empty();
        let mut assembly = Assembly {
            machine,
            state,
            journal,
            replan_pending: resumed,
            planning,
            ask_again: false,
        };
        if !resumed {
            let seed_boat = match genesis.seeding {
                Seeding::SeedBoat => Some(SEED_BOAT),
                Seeding::FixedEnd => None,
            };
            let changes = assembly
                .machine
                .genesis(&assembly.state, genesis.seed(), seed_boat, 0.0);
            assembly.commit(&changes)?;
            assembly.answer_in_process(0.0)?;
        }
        Ok(assembly)
    }

    /// One pose update at `time_s`: the plans to issue, already journaled.
    pub fn update(
        &mut self,
        time_s: f64,
        poses: impl IntoIterator<Item = (u32, Pose2)>,
    ) -> Result<Vec<BoatPlan>, AssemblyError> {
        self.state.modules.clear();
        for (id, pose) in poses {
            match Fiducial::from_id(id) {
                Fiducial::Boat(boat) => match self.state.boat_mut(BoatId(boat)) {
                    Some(b) => b.pose = Some(pose),
                    // A camera may see a boat of another fleet, or a batch may be corrupt: the
                    // fleet this assembly runs is what it was begun with.
                    None => tracing::warn!(
                        target: "flotilla::coordinator",
                        boat,
                        boats = self.state.boats.len(),
                        "pose of a boat not in the fleet ignored"
                    ),
                },
                Fiducial::Module(module) => self.state.modules.push((module, pose)),
            }
        }
        let within = self.machine.config().lost_beyond_m;
        for site in (0..self.state.sites.len()).map(SiteId) {
            let in_place = self.state.holder_in_place(site, within);
            if let Some(missing) = self.state.missing_since.get_mut(site.index()) {
                *missing = match (*missing, in_place) {
                    (_, true) => None,
                    (None, false) => Some(time_s),
                    (since, false) => since,
                };
            }
        }
        let waiting = self.state.asked.is_some();
        let changes = self.machine.step(&self.state, time_s, self.replan_pending);
        // A question asked before a restart is answered (in process) on the first step.
        let mut plans = self.commit(&changes)?;
        plans.extend(self.answer_in_process(time_s)?);
        if changes.is_empty() {
            return Ok(plans);
        }
        // The step's REPLAN could not ask for the free boats while a question waited.
        self.ask_again |= waiting;
        if !plans.is_empty() {
            self.replan_pending = false;
        }
        Ok(plans)
    }

    /// The trajectory planner's answer at `time_s`: the plans it gives, already journaled (none
    /// for an answer to a question that no longer waits).
    pub fn answer(
        &mut self,
        answer: &TrajectoryAnswer,
        time_s: f64,
    ) -> Result<Vec<BoatPlan>, AssemblyError> {
        let changes = self
            .machine
            .answer_trajectories(&self.state, answer, time_s);
        if changes.is_empty() {
            return Ok(Vec::new());
        }
        let mut plans = self.commit(&changes)?;
        if std::mem::take(&mut self.ask_again) {
            let again = self.machine.ask_again(&self.state, time_s);
            plans.extend(self.commit(&again)?);
            plans.extend(self.answer_in_process(time_s)?);
        }
        Ok(plans)
    }

    /// The trajectory question waiting for its answer, as the planner reads it: to send, and to
    /// send again while no answer comes.
    pub fn asked(&self) -> Option<TrajectoryRequest> {
        self.state.asked.as_ref().map(|q| q.request())
    }

    /// In process, the question waiting is answered at once.
    fn answer_in_process(&mut self, time_s: f64) -> Result<Vec<BoatPlan>, AssemblyError> {
        match (&self.state.asked, self.planning) {
            (Some(query), Planning::InProcess) => {
                let answer = flotilla_trajectory_planner::answer(&query.request());
                self.answer(&answer, time_s)
            }
            _ => Ok(Vec::new()),
        }
    }

    /// Journals `changes`, then applies them: the plans among them.
    fn commit(&mut self, changes: &[Change]) -> Result<Vec<BoatPlan>, AssemblyError> {
        if changes.is_empty() {
            return Ok(Vec::new());
        }
        self.journal.commit(changes)?;
        let mut plans = Vec::new();
        for change in changes {
            self.state.apply(change);
            if let Change::Planned(plan) = change {
                plans.push(plan.clone());
            }
        }
        Ok(plans)
    }

    /// The seed site of the assembly's plan.
    pub fn seed(&self) -> SiteId {
        self.machine.seed()
    }

    /// The coordinator's model of boats and sites now.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// The plan each boat holds now (to repeat, keeping the boats' commands fresh).
    pub fn current_plans(&self) -> impl Iterator<Item = &BoatPlan> {
        self.state.boats.iter().filter_map(|b| b.plan.as_ref())
    }

    /// A recycle request for every boat returning home, issued at `time_s`: the pool swaps it for
    /// a passive module at its site and puts it at its home (repeated until the boat is seen
    /// there).
    pub fn recycles(&self, time_s: f64) -> impl Iterator<Item = Recycle> + '_ {
        self.state
            .boat_ids()
            .zip(&self.state.boats)
            .filter_map(move |(boat, b)| match b.state {
                BoatState::Returning { site, home } => {
                    let at = self.state.site(site)?.location;
                    Some(Recycle {
                        boat: boat.0,
                        issued_s: time_s,
                        at: Pose2::new(at.x, at.y, 0.0),
                        to: home,
                    })
                }
                _ => None,
            })
    }

    /// How far the assembly has come: done once every site is filled with its module sensed
    /// in place.
    pub fn progress(&self) -> AssemblyProgress {
        AssemblyProgress {
            sites: self.state.sites.len() as u32,
            filled: self.state.filled() as u32,
            dock_attempts: self.state.counters.dock_attempts,
            dock_failures: self.state.counters.dock_failures,
            sites_lost: self.state.counters.sites_lost,
            refills: self.state.counters.refills,
            done: self.state.is_complete() && self.machine.displaced(&self.state).is_empty(),
        }
    }

    /// Why the open sites wait, at `time_s`.
    pub fn diagnosis(&self, time_s: f64) -> AssemblyDiagnosis {
        self.machine.diagnose(&self.state, time_s)
    }
}

/// Where the launcher must place each site's module, seed at `seed_location`.
pub fn site_locations(blueprint: &Blueprint, seed: SiteId, seed_location: Point) -> Vec<Point> {
    crate::state::site_locations(blueprint, seed, seed_location, ModuleSize::POOL).0
}

/// The pool-frame centre of every fixed piece, seed at `seed_location` (where the launcher
/// anchors them).
pub fn fixed_locations(blueprint: &Blueprint, seed: SiteId, seed_location: Point) -> Vec<Point> {
    crate::state::site_locations(blueprint, seed, seed_location, ModuleSize::POOL).1
}

#[cfg(test)]
mod tests {
    use flotilla_planning::best_seed;

    use super::*;

    const ISLAND: &str = " [][]\n[][][]\n []\n";

    /// A new assembly of the island of six with six boats, its journal in a fresh file.
    fn island(name: &str) -> (Assembly, std::path::PathBuf) {
        let dir = std::env::temp_dir().join(format!(
            "flotilla-coordinator-{name}-{}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let blueprint = Blueprint::parse(ISLAND).unwrap();
        let genesis = Genesis {
            blueprint: ISLAND.to_owned(),
            plan: best_seed(&blueprint).unwrap().plan,
            seed_location: Point::new(0.0, 0.0),
            boats: 6,
            seeding: Seeding::SeedBoat,
            homes: Vec::new(),
        };
        let assembly = Assembly::open(
            &dir.join("journal.redb"),
            genesis,
            MachineConfig::default(),
            Planning::InProcess,
        )
        .unwrap();
        (assembly, dir)
    }

    #[test]
    fn a_pose_naming_an_unknown_boat_is_ignored_not_a_panic() {
        let (mut assembly, dir) = island("unknown-boat");
        let before = assembly.state().clone();
        let pose = Pose2::new(-1.0, -1.0, 0.0);
        // Boat 6 is one past the fleet; 999 far past it; both below the modules' fiducials.
        assembly
            .update(1.0, [(6, pose), (999, pose), (1, pose)])
            .unwrap();
        let state = assembly.state();
        assert_eq!(state.boats.len(), before.boats.len());
        assert_eq!(state.boats[1].pose, Some(pose));
        assert!(state.modules.is_empty(), "a boat id is not a module");
        drop(assembly);
        let _ = std::fs::remove_dir_all(dir);
    }
}
