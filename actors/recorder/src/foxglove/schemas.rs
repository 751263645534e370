//! JSON schemas of the Foxglove message types the recorder writes, field for field as Foxglove
//! publishes them (`foxglove.SceneUpdate`, `foxglove.PosesInFrame`, `foxglove.FrameTransforms`,
//! `foxglove.Log`); the descriptions are left out.

use serde_json::{json, Map, Value};

/// The schema names this module has schemas for.
pub const NAMES: &[&str] = &[
    "foxglove.SceneUpdate",
    "foxglove.PosesInFrame",
    "foxglove.FrameTransforms",
    "foxglove.Log",
];

/// The JSON schema of Foxglove message type `name`, if it is one of [`NAMES`].
pub fn schema(name: &str) -> Option<Value> {
    Some(match name {
        "foxglove.SceneUpdate" => scene_update(),
        "foxglove.PosesInFrame" => poses_in_frame(),
        "foxglove.FrameTransforms" => frame_transforms(),
        "foxglove.Log" => log(),
        _ => return None,
    })
}

fn object(title: Option<&str>, fields: &[(&str, Value)]) -> Value {
    let mut properties = Map::new();
    for (name, value) in fields {
        properties.insert((*name).to_owned(), value.clone());
    }
    let mut schema = Map::new();
    if let Some(title) = title {
        schema.insert("title".into(), json!(title));
    }
    schema.insert("type".into(), json!("object"));
    schema.insert("properties".into(), Value::Object(properties));
    Value::Object(schema)
}

fn number() -> Value {
    json!({"type": "number"})
}

fn string() -> Value {
    json!({"type": "string"})
}

fn boolean() -> Value {
    json!({"type": "boolean"})
}

fn array(items: Value) -> Value {
    json!({"type": "array", "items": items})
}

fn enumeration(title: &str, values: &[&str]) -> Value {
    let one_of: Vec<Value> = values
        .iter()
        .enumerate()
        .map(|(i, name)| json!({"title": name, "const": i}))
        .collect();
    json!({"title": title, "oneOf": one_of})
}

fn time() -> Value {
    json!({
        "type": "object",
        "title": "time",
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}
        }
    })
}

fn duration() -> Value {
    json!({
        "type": "object",
        "title": "duration",
        "properties": {
            "sec": {"type": "integer"},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}
        }
    })
}

fn xyz(title: &str) -> Value {
    object(
        Some(title),
        &[("x", number()), ("y", number()), ("z", number())],
    )
}

fn quaternion() -> Value {
    object(
        Some("foxglove.Quaternion"),
        &[
            ("x", number()),
            ("y", number()),
            ("z", number()),
            ("w", number()),
        ],
    )
}

fn pose() -> Value {
    object(
        Some("foxglove.Pose"),
        &[
            ("position", xyz("foxglove.Vector3")),
            ("orientation", quaternion()),
        ],
    )
}

fn color() -> Value {
    object(
        Some("foxglove.Color"),
        &[
            ("r", number()),
            ("g", number()),
            ("b", number()),
            ("a", number()),
        ],
    )
}

fn indices() -> Value {
    array(json!({"type": "integer", "minimum": 0}))
}

fn scene_entity() -> Value {
    let arrow = object(
        Some("foxglove.ArrowPrimitive"),
        &[
            ("pose", pose()),
            ("shaft_length", number()),
            ("shaft_diameter", number()),
            ("head_length", number()),
            ("head_diameter", number()),
            ("color", color()),
        ],
    );
    let sized = |title: &str| {
        object(
            Some(title),
            &[
                ("pose", pose()),
                ("size", xyz("foxglove.Vector3")),
                ("color", color()),
            ],
        )
    };
    let cylinder = object(
        Some("foxglove.CylinderPrimitive"),
        &[
            ("pose", pose()),
            ("size", xyz("foxglove.Vector3")),
            ("bottom_scale", number()),
            ("top_scale", number()),
            ("color", color()),
        ],
    );
    let line = object(
        Some("foxglove.LinePrimitive"),
        &[
            (
                "type",
                enumeration(
                    "foxglove.LineType",
                    &["LINE_STRIP", "LINE_LOOP", "LINE_LIST"],
                ),
            ),
            ("pose", pose()),
            ("thickness", number()),
            ("scale_invariant", boolean()),
            ("points", array(xyz("foxglove.Point3"))),
            ("color", color()),
            ("colors", array(color())),
            ("indices", indices()),
        ],
    );
    let triangles = object(
        Some("foxglove.TriangleListPrimitive"),
        &[
            ("pose", pose()),
            ("points", array(xyz("foxglove.Point3"))),
            ("color", color()),
            ("colors", array(color())),
            ("indices", indices()),
        ],
    );
    let text = object(
        Some("foxglove.TextPrimitive"),
        &[
            ("pose", pose()),
            ("billboard", boolean()),
            ("font_size", number()),
            ("scale_invariant", boolean()),
            ("color", color()),
            ("text", string()),
        ],
    );
    let model = object(
        Some("foxglove.ModelPrimitive"),
        &[
            ("pose", pose()),
            ("scale", xyz("foxglove.Vector3")),
            ("color", color()),
            ("override_color", boolean()),
            ("url", string()),
            ("media_type", string()),
            (
                "data",
                json!({"type": "string", "contentEncoding": "base64"}),
            ),
        ],
    );
    object(
        Some("foxglove.SceneEntity"),
        &[
            ("timestamp", time()),
            ("frame_id", string()),
            ("id", string()),
            ("lifetime", duration()),
            ("frame_locked", boolean()),
            (
                "metadata",
                array(object(
                    Some("foxglove.KeyValuePair"),
                    &[("key", string()), ("value", string())],
                )),
            ),
            ("arrows", array(arrow)),
            ("cubes", array(sized("foxglove.CubePrimitive"))),
            ("spheres", array(sized("foxglove.SpherePrimitive"))),
            ("cylinders", array(cylinder)),
            ("lines", array(line)),
            ("triangles", array(triangles)),
            ("texts", array(text)),
            ("models", array(model)),
        ],
    )
}

fn scene_update() -> Value {
    let deletion = object(
        Some("foxglove.SceneEntityDeletion"),
        &[
            ("timestamp", time()),
            (
                "type",
                enumeration("foxglove.SceneEntityDeletionType", &["MATCHING_ID", "ALL"]),
            ),
            ("id", string()),
        ],
    );
    object(
        Some("foxglove.SceneUpdate"),
        &[
            ("deletions", array(deletion)),
            ("entities", array(scene_entity())),
        ],
    )
}

fn poses_in_frame() -> Value {
    object(
        Some("foxglove.PosesInFrame"),
        &[
            ("timestamp", time()),
            ("frame_id", string()),
            ("poses", array(pose())),
        ],
    )
}

fn frame_transforms() -> Value {
    let transform = object(
        Some("foxglove.FrameTransform"),
        &[
            ("timestamp", time()),
            ("parent_frame_id", string()),
            ("child_frame_id", string()),
            ("translation", xyz("foxglove.Vector3")),
            ("rotation", quaternion()),
        ],
    );
    object(
        Some("foxglove.FrameTransforms"),
        &[("transforms", array(transform))],
    )
}

fn log() -> Value {
    object(
        Some("foxglove.Log"),
        &[
            ("timestamp", time()),
            (
                "level",
                enumeration(
                    "foxglove.LogLevel",
                    &["UNKNOWN", "DEBUG", "INFO", "WARNING", "ERROR", "FATAL"],
                ),
            ),
            ("message", string()),
            ("name", string()),
            ("file", string()),
            ("line", json!({"type": "integer", "minimum": 0})),
        ],
    )
}
