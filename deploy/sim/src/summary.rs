//! What a run found, as `summary.json` holds it (and `--json` prints): the fields every run has,
//! typed, and the scenario's own beside them.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::metrics::Collision;

/// A run's summary. Readers (tests, `flotilla bench assembly`) deserialize it; the scenario's
/// own fields (`sites`, `filled`, `dock_attempts`, ...) are in `scenario_fields`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The scenario run (`assembly`, `free10`, `station`, `stiffness20`).
    pub scenario: String,
    /// The scenario's goal was reached.
    pub complete: bool,
    /// Boats in the fleet.
    pub boats: usize,
    /// Boats that reached their goals.
    pub reached: usize,
    /// Boats meeting another body faster than a touch.
    pub collisions: usize,
    /// Slower contacts.
    pub touches: usize,
    /// Every collision, in order.
    pub collision_log: Vec<Collision>,
    /// The least distance between two boats' centres (m).
    pub min_separation_m: Option<f64>,
    /// The largest distance from a boat to its plan (m).
    pub max_tracking_error_m: f64,
    /// The localizer's error (m).
    pub localization_rmse_m: Option<f64>,
    /// A low-pass filter's error on the same detections, for comparison (m).
    pub lowpass_rmse_m: Option<f64>,
    /// Poses the localization error is over.
    pub localization_samples: u64,
    /// Pool seconds simulated.
    pub sim_seconds: f64,
    /// Wall seconds the run took.
    pub wall_seconds: f64,
    /// The speed asked (`--speed`).
    pub speed: f64,
    /// Pool seconds per wall second.
    pub achieved_speed: f64,
    /// Actor restarts during the run (failures, not the shutdown).
    pub restarts: u64,
    /// Restarts by actor name.
    pub restarts_by_actor: BTreeMap<String, u64>,
    /// The run's seed.
    pub seed: u64,
    /// Camera 1 was mounted off its calibration.
    pub calibration_error: bool,
    /// FNV-1a over every truth frame's poses, up to the first at which the goal held.
    pub truth_digest: String,
    /// The pool time the goal first held in the truth.
    pub completed_at_s: Option<f64>,
    /// Truth frames the pool published.
    pub truth_frames: u64,
    /// The run was in lock step.
    pub lockstep: bool,
    /// Rounds the lock-step pool stepped a silent boat with its jets off.
    pub lockstep_stalls: u64,
    /// A rerun of the seed gives the same digest: lock step, no stall, no restart.
    pub repeatable: bool,
    /// Detections lost to shadows.
    pub occluded_detections: u64,
    /// The run ended because nothing advanced for `--stall-after`.
    pub stalled: bool,
    /// Since when nothing advanced (pool seconds), for a stalled run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stalled_since_s: Option<f64>,
    /// What held a stalled run up, one line each.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diagnosis: Option<Vec<String>>,
    /// Modules taken out by hand (`--pull-out`).
    pub pulled_out: usize,
    /// The network mode (`loopback`, `netns`).
    pub network: String,
    /// The emulated link's profile, with `--network netns`.
    pub link: Option<String>,
    /// The faults injected (`--fault`), each with when it began and ended.
    pub faults: Value,
    /// Bytes each host's link carried, with `--network netns`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link_stats: Option<Value>,
    /// The median age of the poses the boats acted on (s).
    pub pose_age_p50_s: Option<f64>,
    /// Their 99th percentile (s).
    pub pose_age_p99_s: Option<f64>,
    /// Poses the ages are over.
    pub pose_age_samples: u64,
    /// Actors `--chaos` killed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chaos_kills: Option<u64>,
    /// Those kills by actor kind.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chaos_kills_by_kind: Option<BTreeMap<String, u64>>,
    /// The scenario's own fields.
    #[serde(flatten)]
    pub scenario_fields: Map<String, Value>,
}

impl Summary {
    /// The scenario's field `key`, if it has one.
    pub fn field(&self, key: &str) -> Option<&Value> {
        self.scenario_fields.get(key)
    }
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;

    fn summary() -> Summary {
        Summary {
            scenario: "assembly".into(),
            complete: true,
            boats: 6,
            reached: 6,
            collisions: 0,
            touches: 2,
            collision_log: Vec::new(),
            min_separation_m: Some(0.3),
            max_tracking_error_m: 0.1,
            localization_rmse_m: Some(0.007),
            lowpass_rmse_m: None,
            localization_samples: 10,
            sim_seconds: 135.0,
            wall_seconds: 60.0,
            speed: 4.0,
            achieved_speed: 2.25,
            restarts: 0,
            restarts_by_actor: BTreeMap::new(),
            seed: 0,
            calibration_error: false,
            truth_digest: "86213f069125dc6d".into(),
            completed_at_s: Some(131.2),
            truth_frames: 3380,
            lockstep: true,
            lockstep_stalls: 0,
            repeatable: true,
            occluded_detections: 0,
            stalled: false,
            stalled_since_s: None,
            diagnosis: None,
            pulled_out: 0,
            network: "loopback".into(),
            link: None,
            faults: json!([]),
            link_stats: None,
            pose_age_p50_s: Some(0.05),
            pose_age_p99_s: Some(0.1),
            pose_age_samples: 100,
            chaos_kills: None,
            chaos_kills_by_kind: None,
            scenario_fields: Map::from_iter([
                ("sites".to_owned(), json!(6)),
                ("assembled".to_owned(), json!(true)),
            ]),
        }
    }

    #[test]
    fn a_summary_reads_back_as_written_with_the_scenarios_fields_beside_its_own() {
        let written = serde_json::to_value(summary()).unwrap();
        assert_eq!(written["sites"], 6, "{written}");
        assert_eq!(written["truth_digest"], "86213f069125dc6d");
        assert!(written.get("chaos_kills").is_none(), "absent, not null");
        let read: Summary = serde_json::from_value(written).unwrap();
        assert_eq!(read, summary());
        assert_eq!(read.field("assembled"), Some(&json!(true)));
    }
}
