//! Which message type each topic carries: decode to JSON, encode from JSON, JSON schema.
//!
//! Topics are matched by name pattern (`flotilla/boat/*/pose`); their service limits come from
//! the topic declarations themselves, so a recorder or replayer opens each topic exactly as its
//! actors do.

use std::sync::OnceLock;

use flotilla_messages::fleet::{self, *};
use flotilla_messages::stiffness::{self, *};
use flotilla_model::Frame;
use flotilla_runtime::telemetry::{log_topic, LogRecord};
use flotilla_runtime::tree_telemetry::{tree_topic, TreeReport};
use flotilla_transports::TopicLimits;
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::Value;

use crate::glob::glob_matches;
use crate::schema::{enum_trace, json_schema_with, EnumTrace, SchemaError};

/// What a recorder or replayer needs to know about the messages of one topic.
#[derive(Clone, Copy)]
pub struct TopicType {
    /// The schema's name in the MCAP file (`flotilla.PoseBatch`).
    pub schema_name: &'static str,
    /// The topic's limits and initial message length, from its declaration.
    pub declared: fn() -> (TopicLimits, usize),
    /// Postcard bytes to the JSON serde_json writes for the decoded value.
    pub to_json: fn(&[u8]) -> Result<Value, String>,
    /// JSON back to postcard bytes (replay).
    pub from_json: fn(&Value) -> Result<Vec<u8>, String>,
    /// The JSON schema of the type, titled with the name given.
    pub schema: fn(&str) -> Result<Value, SchemaError>,
}

impl std::fmt::Debug for TopicType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TopicType")
            .field("schema_name", &self.schema_name)
            .finish_non_exhaustive()
    }
}

struct Entry {
    pattern: &'static str,
    kind: TopicType,
}

/// Every serde enum the message types contain, traced on its own (see [`EnumTrace`]).
const NESTED_ENUMS: &[EnumTrace] = &[
    enum_trace::<flotilla_messages::truth::Body>,
    enum_trace::<flotilla_messages::truth::PoolEvent>,
    enum_trace::<flotilla_model::Fiducial>,
    enum_trace::<flotilla_model::HookState>,
    enum_trace::<flotilla_model::WinchState>,
    enum_trace::<flotilla_model::HookCommand>,
    enum_trace::<flotilla_model::WinchCommand>,
    enum_trace::<SiteWait>,
];

fn to_json<M: DeserializeOwned + Serialize>(bytes: &[u8]) -> Result<Value, String> {
    let message: M = postcard::from_bytes(bytes).map_err(|e| e.to_string())?;
    serde_json::to_value(&message).map_err(|e| e.to_string())
}

fn from_json<M: DeserializeOwned + Serialize>(value: &Value) -> Result<Vec<u8>, String> {
    let message: M = M::deserialize(value).map_err(|e| e.to_string())?;
    postcard::to_stdvec(&message).map_err(|e| e.to_string())
}

macro_rules! entry {
    ($pattern:expr, $schema:expr, $ty:ty, $topic:expr) => {
        Entry {
            pattern: $pattern,
            kind: TopicType {
                schema_name: $schema,
                declared: || {
                    let topic = $topic;
                    (topic.limits(), topic.initial_max_len())
                },
                to_json: to_json::<$ty>,
                from_json: from_json::<$ty>,
                schema: |title| json_schema_with::<$ty>(title, NESTED_ENUMS),
            },
        }
    };
}

fn table() -> &'static [Entry] {
    static TABLE: OnceLock<Vec<Entry>> = OnceLock::new();
    TABLE.get_or_init(|| {
        vec![
            entry!(
                "flotilla/pool/truth",
                "flotilla.TruthFrame",
                TruthFrame,
                fleet::truth_topic()
            ),
            entry!(
                "flotilla/camera/*/frame",
                "flotilla.CameraFrame",
                Frame,
                fleet::camera_topic(0)
            ),
            entry!(
                "flotilla/fleet/poses",
                "flotilla.PoseBatch",
                PoseBatch,
                fleet::poses_topic()
            ),
            entry!(
                "flotilla/fleet/plans",
                "flotilla.BoatPlan",
                BoatPlan,
                fleet::plans_topic()
            ),
            entry!(
                "flotilla/boat/*/pose",
                "flotilla.BoatPose",
                BoatPose,
                fleet::boat_pose_topic(0)
            ),
            entry!(
                "flotilla/boat/*/plan",
                "flotilla.BoatPlan",
                BoatPlan,
                fleet::boat_plan_topic(0)
            ),
            entry!(
                "flotilla/boat/*/actuation",
                "flotilla.BoatActuation",
                BoatActuation,
                fleet::boat_actuation_topic(0)
            ),
            entry!(
                "flotilla/pool/recycle",
                "flotilla.Recycle",
                Recycle,
                fleet::recycle_topic()
            ),
            entry!(
                "flotilla/pool/pull-out",
                "flotilla.PullOut",
                PullOut,
                fleet::pull_out_topic()
            ),
            entry!(
                "flotilla/fleet/planned",
                "flotilla.Planned",
                Planned,
                fleet::planned_topic()
            ),
            entry!(
                "flotilla/fleet/progress",
                "flotilla.AssemblyProgress",
                AssemblyProgress,
                fleet::progress_topic()
            ),
            entry!(
                "flotilla/fleet/diagnosis",
                "flotilla.AssemblyDiagnosis",
                AssemblyDiagnosis,
                fleet::diagnosis_topic()
            ),
            entry!(
                "flotilla/fleet/stiffness",
                "flotilla.StiffnessCommand",
                StiffnessCommand,
                stiffness::stiffness_command_topic()
            ),
            entry!(
                "flotilla/boat/*/tension",
                "flotilla.TensionSetPoint",
                TensionSetPoint,
                stiffness::boat_tension_topic(0)
            ),
            entry!(
                "flotilla/fleet/tension",
                "flotilla.TensionOrder",
                TensionOrder,
                stiffness::tension_order_topic()
            ),
            entry!(
                "flotilla/pool/out_of_plane",
                "flotilla.OutOfPlaneFrame",
                OutOfPlaneFrame,
                stiffness::out_of_plane_topic()
            ),
            entry!(
                "flotilla/telemetry/tree",
                "flotilla.TreeReport",
                TreeReport,
                tree_topic()
            ),
            entry!(
                "flotilla/telemetry/logs",
                "flotilla.LogRecord",
                LogRecord,
                log_topic()
            ),
            entry!(
                "flotilla/telemetry/trace",
                "flotilla.TraceBatch",
                flotilla_runtime::trace_telemetry::TraceBatch,
                flotilla_runtime::trace_telemetry::trace_topic()
            ),
        ]
    })
}

/// The type of the messages on `topic`, if the registry knows it.
pub fn lookup(topic: &str) -> Option<TopicType> {
    table()
        .iter()
        .find(|entry| glob_matches(entry.pattern, topic))
        .map(|entry| entry.kind)
}

/// Every topic pattern the registry knows, with its schema name.
pub fn patterns() -> impl Iterator<Item = (&'static str, &'static str)> {
    table().iter().map(|e| (e.pattern, e.kind.schema_name))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_registered_type_has_a_json_schema() {
        for entry in table() {
            let schema = (entry.kind.schema)(entry.kind.schema_name);
            assert!(schema.is_ok(), "{}: {:?}", entry.pattern, schema.err());
        }
    }

    #[test]
    fn per_boat_topics_are_found_by_pattern() {
        assert_eq!(
            lookup("flotilla/boat/17/pose").map(|t| t.schema_name),
            Some("flotilla.BoatPose")
        );
        assert!(lookup("flotilla/boat/17/unknown").is_none());
    }

    #[test]
    fn a_message_goes_to_json_and_back_unchanged() {
        let progress = AssemblyProgress {
            sites: 6,
            filled: 2,
            ..Default::default()
        };
        let bytes = postcard::to_stdvec(&progress).unwrap();
        let kind = lookup("flotilla/fleet/progress").unwrap();
        let json = (kind.to_json)(&bytes).unwrap();
        assert_eq!(json["filled"], 2);
        assert_eq!((kind.from_json)(&json).unwrap(), bytes);
    }
}
