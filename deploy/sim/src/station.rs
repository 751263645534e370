//! Scenario station, a load test: up to 100 boats on a grid over the whole workspace, each
//! shuttling a short way east and back on its own line for [`HOLD_S`] simulated seconds. It
//! answers how many boat processes this machine runs at a given speed: at 1x a fleet is held when
//! the run keeps pace (`achieved_speed`), the boats keep tracking (`max_tracking_error_m`) and
//! nothing restarts. The planner actor is `flotilla_station`.

use flotilla_model::Pose2;
use flotilla_station::{grid, FleetSize};
use serde_json::{Map, Value};

use super::monitor::Observed;
use super::scenario::{ActorLine, Scenario};

/// Simulated seconds the fleet shuttles before the run ends.
pub const HOLD_S: f64 = 60.0;

/// The station scenario: the grid of starts and the planner that shuttles them.
pub struct Station {
    starts: Vec<Pose2>,
}

impl Station {
    /// The scenario for `boats` boats.
    pub fn new(boats: usize) -> Result<Self, FleetSize> {
        Ok(Self {
            starts: grid(boats)?,
        })
    }
}

impl Scenario for Station {
    fn start_poses(&self) -> &[Pose2] {
        &self.starts
    }

    fn central_actors(&self) -> Vec<ActorLine> {
        vec![ActorLine {
            name: "station-planner".into(),
            kind: "station-planner".into(),
            args: vec!["--boats".into(), self.starts.len().to_string()],
        }]
    }

    fn done(&self, observed: &Observed) -> bool {
        observed.time_s >= HOLD_S
    }

    /// Boats the launcher has a plan for: every boat once its first pose went round the loop.
    fn reached(&self, observed: &Observed) -> usize {
        observed.plans.len()
    }

    fn summary(&self, _observed: &Observed) -> Map<String, Value> {
        let mut map = Map::new();
        map.insert("hold_s".into(), Value::from(HOLD_S));
        map
    }
}
