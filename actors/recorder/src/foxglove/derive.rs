//! The fleet's messages as Foxglove messages: the pool, boats and passive modules as a
//! `foxglove.SceneUpdate` (from the truth frames), every boat's estimated pose as a
//! `foxglove.FrameTransforms` (`world` to `boat_N`), each plan's trajectory as a
//! `foxglove.PosesInFrame` per boat, and log records as `foxglove.Log`.

use flotilla_messages::fleet::{BoatPlan, PoseBatch, TruthFrame};
use flotilla_model::{HullParams, Pose2};
use flotilla_physics::WorldConfig;
use flotilla_runtime::telemetry::LogRecord;
use serde_json::{json, Value};

/// The scene: pool outline, boats, passive modules.
pub const SCENE_TOPIC: &str = "/foxglove/scene";
/// Every boat's estimated pose as a transform.
pub const TF_TOPIC: &str = "/tf";
/// Log records.
pub const LOG_TOPIC: &str = "/foxglove/log";
/// Boat N's planned trajectory is on this topic followed by N.
pub const PLAN_TOPIC_PREFIX: &str = "/foxglove/plan/boat_";
/// The world frame every derived message is in.
pub const WORLD_FRAME: &str = "world";
/// Height of the hulls' boxes (m): only for drawing.
const HULL_HEIGHT_M: f64 = 0.1;

/// One derived Foxglove message.
#[derive(Debug, Clone, PartialEq)]
pub struct Derived {
    /// Its channel's topic.
    pub topic: String,
    /// Its Foxglove schema name.
    pub schema: &'static str,
    /// The message.
    pub message: Value,
}

/// The Foxglove messages a message on `topic` gives, stamped `log_ns`; none for a topic with
/// no Foxglove view or a message that does not decode.
pub fn derive(topic: &str, bytes: &[u8], log_ns: u64) -> Vec<Derived> {
    let stamp = timestamp(log_ns);
    match topic {
        "flotilla/pool/truth" => postcard::from_bytes::<TruthFrame>(bytes)
            .map(|truth| vec![scene(&truth, &stamp)])
            .unwrap_or_default(),
        "flotilla/fleet/poses" => postcard::from_bytes::<PoseBatch>(bytes)
            .map(|batch| vec![transforms(&batch, &stamp)])
            .unwrap_or_default(),
        "flotilla/fleet/plans" => postcard::from_bytes::<BoatPlan>(bytes)
            .map(|plan| vec![trajectory(&plan, &stamp)])
            .unwrap_or_default(),
        flotilla_runtime::telemetry::LOG_TOPIC => postcard::from_bytes::<LogRecord>(bytes)
            .map(|record| vec![log(&record, &stamp)])
            .unwrap_or_default(),
        _ => Vec::new(),
    }
}

/// A Foxglove `time` of `ns` since the epoch.
pub fn timestamp(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

fn quaternion(heading: f64) -> Value {
    json!({"x": 0.0, "y": 0.0, "z": (heading / 2.0).sin(), "w": (heading / 2.0).cos()})
}

fn pose(p: &Pose2, z: f64) -> Value {
    json!({"position": {"x": p.x, "y": p.y, "z": z}, "orientation": quaternion(p.heading)})
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Value {
    json!({"r": r, "g": g, "b": b, "a": a})
}

fn entity(id: String, stamp: &Value) -> serde_json::Map<String, Value> {
    let mut entity = serde_json::Map::new();
    entity.insert("timestamp".into(), stamp.clone());
    entity.insert("frame_id".into(), json!(WORLD_FRAME));
    entity.insert("id".into(), json!(id));
    entity.insert("lifetime".into(), json!({"sec": 0, "nsec": 0}));
    entity.insert("frame_locked".into(), json!(false));
    entity.insert("metadata".into(), json!([]));
    for list in [
        "arrows",
        "cubes",
        "spheres",
        "cylinders",
        "lines",
        "triangles",
        "texts",
        "models",
    ] {
        entity.insert(list.into(), json!([]));
    }
    entity
}

fn hull(id: String, at: &Pose2, rgba: Value, label: String, stamp: &Value) -> Value {
    let hull = HullParams::default();
    let mut e = entity(id, stamp);
    e.insert(
        "cubes".into(),
        json!([{
            "pose": pose(at, HULL_HEIGHT_M / 2.0),
            "size": {"x": hull.length_m, "y": hull.width_m, "z": HULL_HEIGHT_M},
            "color": rgba
        }]),
    );
    e.insert(
        "texts".into(),
        json!([{
            "pose": pose(at, HULL_HEIGHT_M * 2.0),
            "billboard": true,
            "font_size": 14.0,
            "scale_invariant": true,
            "color": color(1.0, 1.0, 1.0, 1.0),
            "text": label
        }]),
    );
    Value::Object(e)
}

fn scene(truth: &TruthFrame, stamp: &Value) -> Derived {
    let pool = WorldConfig::default().pool;
    let mut outline = entity("pool".into(), stamp);
    let corners = [
        (pool.min_x, pool.min_y),
        (pool.max_x, pool.min_y),
        (pool.max_x, pool.max_y),
        (pool.min_x, pool.max_y),
    ];
    outline.insert(
        "lines".into(),
        json!([{
            "type": 1,
            "pose": pose(&Pose2::default(), 0.0),
            "thickness": 0.03,
            "scale_invariant": false,
            "points": corners.iter().map(|&(x, y)| json!({"x": x, "y": y, "z": 0.0})).collect::<Vec<_>>(),
            "color": color(0.3, 0.6, 1.0, 1.0),
            "colors": [],
            "indices": []
        }]),
    );
    let mut entities = vec![Value::Object(outline)];
    for boat in &truth.boats {
        entities.push(hull(
            format!("boat/{}", boat.boat),
            &boat.pose,
            color(1.0, 0.55, 0.1, 1.0),
            format!("boat {}", boat.boat),
            stamp,
        ));
    }
    for (k, module) in truth.modules.iter().enumerate() {
        entities.push(hull(
            format!("module/{k}"),
            module,
            color(0.6, 0.6, 0.6, 1.0),
            format!("module {k}"),
            stamp,
        ));
    }
    Derived {
        topic: SCENE_TOPIC.into(),
        schema: "foxglove.SceneUpdate",
        message: json!({"deletions": [], "entities": entities}),
    }
}

fn transforms(batch: &PoseBatch, stamp: &Value) -> Derived {
    let transforms: Vec<Value> = batch
        .poses
        .iter()
        .map(|p| {
            let at = p.estimate.pose;
            json!({
                "timestamp": stamp,
                "parent_frame_id": WORLD_FRAME,
                "child_frame_id": format!("boat_{}", p.boat),
                "translation": {"x": at.x, "y": at.y, "z": 0.0},
                "rotation": quaternion(at.heading)
            })
        })
        .collect();
    Derived {
        topic: TF_TOPIC.into(),
        schema: "foxglove.FrameTransforms",
        message: json!({ "transforms": transforms }),
    }
}

fn trajectory(plan: &BoatPlan, stamp: &Value) -> Derived {
    let poses: Vec<Value> = plan.trajectory.iter().map(|w| pose(&w.pose, 0.0)).collect();
    Derived {
        topic: format!("{PLAN_TOPIC_PREFIX}{}", plan.boat),
        schema: "foxglove.PosesInFrame",
        message: json!({"timestamp": stamp, "frame_id": WORLD_FRAME, "poses": poses}),
    }
}

fn log(record: &LogRecord, stamp: &Value) -> Derived {
    let level = match record.level.as_str() {
        "TRACE" | "DEBUG" => 1,
        "INFO" => 2,
        "WARN" => 3,
        "ERROR" => 4,
        _ => 0,
    };
    let stamp = match record.unix_ns {
        0 => stamp.clone(),
        ns => timestamp(ns),
    };
    Derived {
        topic: LOG_TOPIC.into(),
        schema: "foxglove.Log",
        message: json!({
            "timestamp": stamp,
            "level": level,
            "message": record.text,
            "name": format!("{}/{}", record.host, record.actor),
            "file": record.target,
            "line": 0
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_log_record_becomes_a_foxglove_log_at_its_level() {
        let record = LogRecord {
            host: "central".into(),
            actor: "pool".into(),
            level: "WARN".into(),
            target: "flotilla::pool".into(),
            text: "late".into(),
            unix_ns: 1_500_000_000,
            fleet: None,
        };
        let bytes = postcard::to_stdvec(&record).unwrap();
        let derived = derive(flotilla_runtime::telemetry::LOG_TOPIC, &bytes, 7);
        assert_eq!(derived.len(), 1);
        assert_eq!(derived[0].message["level"], 3);
        assert_eq!(
            derived[0].message["timestamp"],
            json!({"sec": 1, "nsec": 500_000_000})
        );
        assert_eq!(derived[0].message["name"], "central/pool");
    }
}
