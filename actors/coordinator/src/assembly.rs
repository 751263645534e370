//! One assembly run: the state machine, its state and its journal together. Every step's
//! changes are committed to the journal before they are applied and their plans handed out.

use std::path::Path;

use flotilla_messages::fleet::{AssemblyProgress, BoatPlan};
use flotilla_physics::Pose2;
use flotilla_planning::{best_seed, plan, Blueprint, ParseError, PlanError, Point, SiteId};
use thiserror::Error;

use crate::journal::{Genesis, Journal, JournalError};
use crate::machine::{Machine, MachineConfig};
use crate::state::{Change, State};

/// The seed site: the plan of least height, or a given site.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SeedChoice {
    Auto,
    Site(SiteId),
}

impl std::str::FromStr for SeedChoice {
    type Err = String;
    fn from_str(text: &str) -> Result<Self, String> {
        match text {
            "auto" => Ok(SeedChoice::Auto),
            id => id
                .parse()
                .map(SeedChoice::Site)
                .map_err(|_| format!("seed site must be `auto` or a site id, got {id:?}")),
        }
    }
}

#[derive(Debug, Error)]
pub enum AssemblyError {
    #[error("blueprint: {0}")]
    Blueprint(#[from] ParseError),
    #[error("assembly plan: {0}")]
    Plan(#[from] PlanError),
    #[error("an assembly needs at least one boat (the seed boat)")]
    NoBoats,
    #[error(transparent)]
    Journal(#[from] JournalError),
}

/// The boat registered docked at the seed site.
pub const SEED_BOAT: u32 = 0;

pub struct Assembly {
    machine: Machine,
    state: State,
    journal: Journal,
    /// Re-plan every boat at the next step (after a restart: boats in flight).
    replan_pending: bool,
}

impl Assembly {
    /// Opens the journal at `journal`: resumes the assembly it holds, or begins `genesis` (with
    /// the seed boat docked at the seed) if it is new.
    pub fn open(
        journal: &Path,
        genesis: Genesis,
        config: MachineConfig,
    ) -> Result<Assembly, AssemblyError> {
        if genesis.boats == 0 {
            return Err(AssemblyError::NoBoats);
        }
        let blueprint = Blueprint::parse(&genesis.blueprint)?;
        let plan = plan(&blueprint, genesis.seed)?;
        let (mut journal, replay) = Journal::open(journal)?;
        let mut state = State::new(
            &blueprint,
            genesis.seed,
            genesis.seed_location,
            genesis.boats,
        );
        let machine = Machine::new(blueprint, &plan, config);
        match &replay.genesis {
            None => journal.begin(&genesis)?,
            Some(held) => {
                let what = if held.blueprint != genesis.blueprint {
                    Some("the blueprint")
                } else if held.seed != genesis.seed {
                    Some("the seed site")
                } else if held.boats != genesis.boats {
                    Some("the number of boats")
                } else if held.seed_location != genesis.seed_location {
                    Some("the seed location")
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
        if replay.steps.is_empty() {
            let changes = machine.genesis(&state, genesis.seed, SEED_BOAT, 0.0);
            journal.commit(&changes)?;
            changes.iter().for_each(|c| state.apply(c));
        }
        Ok(Assembly {
            machine,
            state,
            journal,
            replan_pending: !replay.steps.is_empty(),
        })
    }

    /// One pose update at `time_s`: the plans to issue, already journaled.
    pub fn update(
        &mut self,
        time_s: f64,
        poses: impl IntoIterator<Item = (u32, Pose2)>,
    ) -> Result<Vec<BoatPlan>, AssemblyError> {
        for (boat, pose) in poses {
            if let Some(b) = self.state.boats.get_mut(boat as usize) {
                b.pose = Some(pose);
            }
        }
        let changes = self.machine.step(&self.state, time_s, self.replan_pending);
        if changes.is_empty() {
            return Ok(Vec::new());
        }
        self.journal.commit(&changes)?;
        let mut plans = Vec::new();
        for change in &changes {
            self.state.apply(change);
            if let Change::Planned(plan) = change {
                plans.push(plan.clone());
            }
        }
        if !plans.is_empty() {
            self.replan_pending = false;
        }
        Ok(plans)
    }

    pub fn state(&self) -> &State {
        &self.state
    }

    /// The plan each boat holds now (to repeat, keeping the boats' commands fresh).
    pub fn current_plans(&self) -> impl Iterator<Item = &BoatPlan> {
        self.state.boats.iter().filter_map(|b| b.plan.as_ref())
    }

    pub fn progress(&self) -> AssemblyProgress {
        AssemblyProgress {
            sites: self.state.sites.len() as u32,
            filled: self.state.filled() as u32,
            dock_attempts: self.state.counters.dock_attempts,
            dock_failures: self.state.counters.dock_failures,
            done: self.state.is_complete(),
        }
    }
}

/// Resolves the seed of `blueprint`.
pub fn choose_seed(blueprint: &Blueprint, choice: SeedChoice) -> Result<SiteId, AssemblyError> {
    match choice {
        SeedChoice::Auto => Ok(best_seed(blueprint)?.plan.seed),
        SeedChoice::Site(site) => Ok(plan(blueprint, site)?.seed),
    }
}

/// Where the launcher must place each site's module, seed at `seed_location`.
pub fn site_locations(blueprint: &Blueprint, seed: SiteId, seed_location: Point) -> Vec<Point> {
    crate::state::site_locations(
        blueprint,
        seed,
        seed_location,
        flotilla_planning::ModuleSize::POOL,
    )
    .0
}
