//! The coordinator's event-based state machine (paper VI-A-2, Figs. 9 and 10).
//!
//! [`Machine::step`] takes the state with fresh poses at one instant and returns the changes to
//! journal: boats reaching their targets enter docking, the docking routine advances, docked
//! boats fill their sites. Whenever anything changed, REPLAN follows: sites whose plan parents
//! are all filled become active with an approach side, a target point and the neighbours to
//! join (boats, passive modules or fixed pieces); free boats, obstacles and targets go to the
//! trajectory planner; every boat whose trajectory or docking mechanism changed gets a new plan.
//!
//! A closing site, with pieces on both long sides, is entered along its row from an open end.
//! Two sites are never active at once where one lies in the other's approach lane.
//!
//! With fewer boats than sites the assembly runs in phases (paper VIII-3): once every boat is
//! docked and sites remain, boats nearest the structure's anchors are replaced by passive
//! modules and return home, where they are free again; the outermost (one per four filled sites,
//! and an island's seed boat) stay docked, holding the structure on station.
//!
//! The world is the truth: a filled site whose module the cameras have not seen in place for
//! `lost_after_s` is lost (journaled, counted) and opens again to be refilled.

mod approach;
mod connectors;
mod diagnosis;
mod phases;
mod replan;
mod transitions;

use approach::reachable;

use flotilla_model::{distance, BoatId};
use flotilla_planning::{Blueprint, Plan, SiteId, TrajectoryParams};
use serde::{Deserialize, Serialize};

use crate::docking::DockingConfig;
use crate::state::{BoatState, Change, Holder, SiteState, State};

/// A returning boat seen this close to its home is free again.
pub const HOME_TOLERANCE_M: f64 = 0.15;
/// A boat waiting at a standoff point keeps this far from every piece.
const STANDOFF_CLEARANCE_M: f64 = 0.02;

/// Everything the machine can be tuned with (a TOML file; missing keys take the defaults).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MachineConfig {
    /// The docking routine's tolerances, times and spiral.
    pub docking: DockingConfig,
    /// The trajectory planner's parameters.
    pub trajectory: TrajectoryParams,
    /// Target candidates sit this far east or west of the site centre...
    pub target_dx_m: f64,
    /// ...and this far north or south of it.
    pub target_dy_m: f64,
    /// When sites wait for boats and nothing changes, REPLAN again after this long.
    pub idle_replan_s: f64,
    /// A filled site counts in place only with its module sensed within this of its centre:
    /// the assembly is not complete while a module is farther off. The default is the 5 cm the
    /// launcher checks the pool's truth with, plus three standard deviations of the localizer's
    /// error (under a centimetre), so estimation noise alone never holds a finished run open.
    pub in_place_m: f64,
    /// A filled site whose module is sensed no nearer than `lost_beyond_m`...
    pub lost_beyond_m: f64,
    /// ...for this long is lost: open again, to be refilled.
    pub lost_after_s: f64,
    /// An island floats free: at the end of a phase, at least one boat per this many filled
    /// sites stays docked to hold it on station (one boat cannot hold a large raft).
    pub sites_per_holding_boat: usize,
}

impl Default for MachineConfig {
    fn default() -> Self {
        MachineConfig {
            docking: DockingConfig::default(),
            trajectory: TrajectoryParams::default(),
            target_dx_m: 0.3,
            target_dy_m: 0.55,
            idle_replan_s: 5.0,
            in_place_m: 0.075,
            lost_beyond_m: 0.3,
            lost_after_s: 5.0,
            sites_per_holding_boat: 4,
        }
    }
}

/// The state machine of one assembly: the blueprint, its plan and the configuration.
pub struct Machine {
    blueprint: Blueprint,
    /// The plan's seed site: an island's boat there is never recycled.
    seed: SiteId,
    parents: Vec<Vec<SiteId>>,
    config: MachineConfig,
}

impl Machine {
    /// The machine for `blueprint` and its assembly `plan`, tuned with `config`.
    pub fn new(blueprint: Blueprint, plan: &Plan, config: MachineConfig) -> Machine {
        let mut parents = vec![Vec::new(); blueprint.sites().len()];
        for &[parent, child] in &plan.edges {
            if let Some(p) = parents.get_mut(child.index()) {
                p.push(parent);
            }
        }
        Machine {
            blueprint,
            seed: plan.seed,
            parents,
            config,
        }
    }

    /// The plan's seed site.
    pub fn seed(&self) -> SiteId {
        self.seed
    }

    /// What the machine was tuned with.
    pub fn config(&self) -> &MachineConfig {
        &self.config
    }

    /// The first changes of an assembly: `seed_boat` (if any) registered docked at the seed
    /// site, the sites that are open then activated (without a seed boat: the seed, whose
    /// neighbours are fixed pieces) and the first REPLAN.
    pub fn genesis(
        &self,
        state: &State,
        seed: SiteId,
        seed_boat: Option<BoatId>,
        time_s: f64,
    ) -> Vec<Change> {
        let mut changes = Vec::new();
        let mut next = state.clone();
        if let Some(boat) = seed_boat {
            push(
                &mut next,
                &mut changes,
                Change::Boat {
                    boat,
                    state: BoatState::Docked { site: seed },
                },
            );
            push(
                &mut next,
                &mut changes,
                Change::Site {
                    site: seed,
                    state: SiteState::Filled {
                        by: Holder::Boat(boat),
                    },
                },
            );
        }
        self.activate_open_sites(&mut next, &mut changes);
        let moved: Vec<BoatId> = seed_boat.into_iter().collect();
        self.replan(&mut next, &mut changes, time_s, &moved);
        changes
    }

    /// One event at `time_s` (poses already in `state`). `force_replan` re-plans every boat, as
    /// after a restart.
    pub fn step(&self, state: &State, time_s: f64, force_replan: bool) -> Vec<Change> {
        let mut next = state.clone();
        let mut changes = Vec::new();
        let mut moved = self.lose_missing_sites(&mut next, &mut changes, time_s);
        if !moved.is_empty() || changes.iter().any(|c| matches!(c, Change::Lost { .. })) {
            self.activate_open_sites(&mut next, &mut changes);
        }
        for boat in (0..next.boats.len() as u32).map(BoatId) {
            if self.advance(&mut next, &mut changes, boat, time_s) {
                moved.push(boat);
            }
        }
        moved.extend(self.recycle_if_phase_is_over(&mut next, &mut changes));
        let waiting = self.needs_replan(&next, time_s);
        if force_replan {
            moved = next.boat_ids().collect();
        }
        if !changes.is_empty() || force_replan || waiting {
            self.replan(&mut next, &mut changes, time_s, &moved);
        }
        changes
    }
}

fn push(next: &mut State, changes: &mut Vec<Change>, change: Change) {
    next.apply(&change);
    changes.push(change);
}

#[cfg(test)]
mod tests;
