//! What a scenario adds to the common simulated pool and how its run is judged.
//!
//! Every run has the same central actors (gateway, pool, four cameras, localizer, distributor)
//! and one host per boat. A scenario says where the boats start, which actors of its own run on
//! central (planners, a coordinator), when the run is done and what it adds to the summary. To add
//! one: implement [`Scenario`], give it a file of its own beside `free10.rs`, and name it in
//! `ScenarioName` in `mod.rs`.

use flotilla_messages::fleet::PullOut;
use flotilla_messages::stiffness::StiffnessCommand;
use flotilla_model::{Pose2, Rect};
use flotilla_physics::Occlusion;
use serde_json::{Map, Value};

use super::monitor::Observed;

/// A central child the scenario adds: `name` in the tree, started as `flotilla actor <kind> <args>`.
#[derive(Debug, Clone, PartialEq)]
pub struct ActorLine {
    pub name: String,
    pub kind: String,
    pub args: Vec<String>,
}

/// Things the SVG draws besides the paths: goals, virtual (planning-only) obstacles and
/// land-anchored pieces.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Marks {
    pub goals: Vec<(f64, f64)>,
    pub virtual_obstacles: Vec<Rect>,
    pub anchored: Vec<Pose2>,
}

pub trait Scenario {
    /// The boats' start poses, by boat id; their number is the fleet's size.
    fn start_poses(&self) -> &[Pose2];

    /// Physical obstacles the pool holds.
    fn obstacles(&self) -> Vec<Rect> {
        Vec::new()
    }

    /// Camera shadows when none are given on the command line.
    fn occlusions(&self) -> Vec<Occlusion> {
        Vec::new()
    }

    /// Land-anchored pieces the pool holds (a blueprint's fixed ramps).
    fn anchored(&self) -> Vec<Pose2> {
        Vec::new()
    }

    /// The scenario's own central actors, started after the common ones.
    fn central_actors(&self) -> Vec<ActorLine>;

    /// Whether the pool's truth alone shows the scenario's goal reached: checked after every
    /// truth frame, so a lock-step run's digest can stop at the first such frame, which every
    /// run of the same seed reaches at the same pool time.
    fn complete_in_truth(&self, _observed: &Observed) -> bool {
        false
    }

    /// Whether the run has reached its end, from what the launcher has observed.
    fn done(&self, observed: &Observed) -> bool;

    /// Boats that reached their goals (the summary's `reached`).
    fn reached(&self, observed: &Observed) -> usize;

    /// A value that changes whenever the run makes progress (sites filled, attempts made), for
    /// the launcher to tell a stalled run; `None` when the scenario cannot stall.
    fn advancing(&self, _observed: &Observed) -> Option<u64> {
        None
    }

    /// Why the run is not advancing, a line per reason (see [`Scenario::advancing`]).
    fn diagnose(&self, _observed: &Observed) -> Vec<String> {
        Vec::new()
    }

    /// The hand that takes the module at `site` out of the structure (`--pull`), if the
    /// scenario has sites.
    fn pull_out(&self, _site: usize, _observed: &Observed) -> Option<PullOut> {
        None
    }

    /// What the summary line says the run achieved.
    fn headline(&self, observed: &Observed) -> String {
        format!(
            "{} of {} boats reached",
            self.reached(observed),
            self.start_poses().len()
        )
    }

    /// The scenario's part of the progress line.
    fn progress(&self, observed: &Observed) -> String {
        format!(
            "reached {}/{}  min sep {:.2} m  collisions {}",
            self.reached(observed),
            self.start_poses().len(),
            observed.min_separation_m.unwrap_or(f64::NAN),
            observed.collisions
        )
    }

    /// Fields the scenario adds to the summary.
    fn summary(&self, _observed: &Observed) -> Map<String, Value> {
        Map::new()
    }

    /// Whether a lock-step run of it repeats bit for bit: not when an actor of its own acts on
    /// wall time.
    fn repeatable_in_lockstep(&self) -> bool {
        true
    }

    /// Where the modules of the structure ended (drawn in the SVG).
    fn structure(&self, _observed: &Observed) -> Vec<Pose2> {
        Vec::new()
    }

    fn marks(&self) -> Marks {
        Marks::default()
    }

    /// The scenario's own arguments to the pool actor.
    fn pool_args(&self) -> Vec<String> {
        Vec::new()
    }

    /// The scenario's own arguments to every boat actor.
    fn boat_args(&self) -> Vec<String> {
        Vec::new()
    }

    /// A stiffness map for the launcher to command now, on the topic the control plane's
    /// `flotilla stiffness set` uses (asked after every poll; the launcher sends one once).
    fn stiffness_command(&self, _observed: &Observed) -> Option<StiffnessCommand> {
        None
    }

    /// Figures written to the results folder besides the summary: (file name, contents).
    fn figures(&self, _observed: &Observed) -> Vec<(String, String)> {
        Vec::new()
    }
}
