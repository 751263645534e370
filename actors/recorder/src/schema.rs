//! JSON schemas of message types, derived from their serde shape.
//!
//! serde-reflection traces a type through its `Deserialize` implementation into a registry of
//! container formats; [`json_schema_with`] turns that into a JSON Schema (draft 2020-12) describing
//! exactly what `serde_json` writes for a value of the type: structs are objects with every
//! field required, enums are externally tagged, floats may be `null` (serde_json writes NaN and
//! infinities so), tuples and fixed arrays are arrays of their length.

use serde::de::DeserializeOwned;
use serde_json::{json, Map, Value};
use serde_reflection::{ContainerFormat, Format, Named, Tracer, TracerConfig, VariantFormat};

/// Why a type's schema could not be derived.
#[derive(Debug, thiserror::Error)]
#[error("cannot derive the JSON schema of {type_name}: {reason}")]
pub struct SchemaError {
    /// The Rust type.
    pub type_name: &'static str,
    /// What serde-reflection or the conversion said.
    pub reason: String,
}

/// Traces an enum type on its own: serde-reflection explores every variant of an enum it is
/// handed directly, but only the first of one nested in a sequence or option.
pub type EnumTrace = fn(&mut Tracer) -> serde_reflection::Result<()>;

/// An [`EnumTrace`] of `E`.
pub fn enum_trace<E: DeserializeOwned>(tracer: &mut Tracer) -> serde_reflection::Result<()> {
    tracer.trace_simple_type::<E>().map(drop)
}

/// The JSON schema of `M`, titled `title`, its nested enums traced with `enums` (enums that
/// `M` does not contain only add unused definitions).
pub fn json_schema_with<M: DeserializeOwned>(
    title: &str,
    enums: &[EnumTrace],
) -> Result<Value, SchemaError> {
    let type_name = std::any::type_name::<M>();
    let error = |reason: String| SchemaError { type_name, reason };
    let mut tracer = Tracer::new(TracerConfig::default());
    for trace in enums {
        trace(&mut tracer).map_err(|e| error(e.to_string()))?;
    }
    let (root, _) = tracer
        .trace_simple_type::<M>()
        .map_err(|e| error(e.to_string()))?;
    let registry = tracer.registry().map_err(|e| error(e.to_string()))?;
    let mut defs = Map::new();
    for (name, container) in &registry {
        defs.insert(name.clone(), container_schema(container).map_err(error)?);
    }
    let mut schema = match format_schema(&root).map_err(error)? {
        Value::Object(map) => map,
        other => {
            let mut map = Map::new();
            map.insert("allOf".into(), json!([other]));
            map
        }
    };
    schema.insert(
        "$schema".into(),
        json!("https://json-schema.org/draft/2020-12/schema"),
    );
    schema.insert("title".into(), json!(title));
    schema.insert("$defs".into(), Value::Object(defs));
    Ok(Value::Object(schema))
}

fn integer(min: f64, max: f64) -> Value {
    json!({"type": "integer", "minimum": min, "maximum": max})
}

fn format_schema(format: &Format) -> Result<Value, String> {
    Ok(match format {
        Format::Variable(_) => return Err("a type whose format was not traced".to_owned()),
        Format::TypeName(name) => json!({ "$ref": format!("#/$defs/{name}") }),
        Format::Unit => json!({"type": "null"}),
        Format::Bool => json!({"type": "boolean"}),
        Format::I8 => integer(i8::MIN as f64, i8::MAX as f64),
        Format::I16 => integer(i16::MIN as f64, i16::MAX as f64),
        Format::I32 => integer(i32::MIN as f64, i32::MAX as f64),
        Format::I64 => integer(i64::MIN as f64, i64::MAX as f64),
        Format::U8 => integer(0.0, u8::MAX as f64),
        Format::U16 => integer(0.0, u16::MAX as f64),
        Format::U32 => integer(0.0, u32::MAX as f64),
        Format::U64 => integer(0.0, u64::MAX as f64),
        Format::I128 | Format::U128 => json!({"type": "integer"}),
        // serde_json writes a non-finite float as null.
        Format::F32 | Format::F64 => json!({"type": ["number", "null"]}),
        Format::Char | Format::Str => json!({"type": "string"}),
        Format::Bytes => json!({"type": "array", "items": integer(0.0, 255.0)}),
        Format::Option(inner) => json!({"anyOf": [{"type": "null"}, format_schema(inner)?]}),
        Format::Seq(inner) => json!({"type": "array", "items": format_schema(inner)?}),
        // serde_json writes every map key as a string.
        Format::Map { value, .. } => {
            json!({"type": "object", "additionalProperties": format_schema(value)?})
        }
        Format::Tuple(items) => tuple_schema(items)?,
        Format::TupleArray { content, size } => json!({
            "type": "array", "items": format_schema(content)?, "minItems": size, "maxItems": size
        }),
    })
}

fn tuple_schema(items: &[Format]) -> Result<Value, String> {
    let items = items
        .iter()
        .map(format_schema)
        .collect::<Result<Vec<_>, _>>()?;
    let n = items.len();
    Ok(json!({"type": "array", "prefixItems": items, "items": false, "minItems": n, "maxItems": n}))
}

fn struct_schema(fields: &[Named<Format>]) -> Result<Value, String> {
    let mut properties = Map::new();
    for field in fields {
        properties.insert(field.name.clone(), format_schema(&field.value)?);
    }
    let required: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
    Ok(json!({
        "type": "object",
        "properties": properties,
        "required": required,
        "additionalProperties": false
    }))
}

fn container_schema(container: &ContainerFormat) -> Result<Value, String> {
    Ok(match container {
        ContainerFormat::UnitStruct => json!({"type": "null"}),
        ContainerFormat::NewTypeStruct(inner) => format_schema(inner)?,
        ContainerFormat::TupleStruct(items) => tuple_schema(items)?,
        ContainerFormat::Struct(fields) => struct_schema(fields)?,
        ContainerFormat::Enum(variants) => {
            let mut one_of = Vec::with_capacity(variants.len());
            for variant in variants.values() {
                let content = match &variant.value {
                    VariantFormat::Variable(_) => {
                        return Err(format!("variant {} was not traced", variant.name))
                    }
                    VariantFormat::Unit => {
                        one_of.push(json!({"const": variant.name}));
                        continue;
                    }
                    VariantFormat::NewType(inner) => format_schema(inner)?,
                    VariantFormat::Tuple(items) => tuple_schema(items)?,
                    VariantFormat::Struct(fields) => struct_schema(fields)?,
                };
                // Externally tagged: `{"Variant": content}`.
                one_of.push(json!({
                    "type": "object",
                    "properties": { variant.name.clone(): content },
                    "required": [variant.name],
                    "additionalProperties": false
                }));
            }
            json!({ "oneOf": one_of })
        }
    })
}

#[cfg(test)]
mod tests {
    use serde::{Deserialize, Serialize};

    use super::*;

    #[derive(Serialize, Deserialize)]
    enum Shape {
        Empty,
        Circle(f64),
        Rect { w: f64, h: f64 },
    }

    #[derive(Serialize, Deserialize)]
    struct Scene {
        id: u32,
        name: Option<String>,
        shapes: Vec<Shape>,
        pair: (u8, bool),
    }

    #[test]
    fn a_struct_schema_names_every_field_and_every_nested_variant() {
        let schema = json_schema_with::<Scene>("test.Scene", &[enum_trace::<Shape>]).unwrap();
        assert_eq!(schema["title"], "test.Scene");
        assert_eq!(schema["$ref"], "#/$defs/Scene");
        let scene = &schema["$defs"]["Scene"];
        assert_eq!(scene["required"], json!(["id", "name", "shapes", "pair"]));
        let variants = schema["$defs"]["Shape"]["oneOf"].as_array().unwrap();
        assert_eq!(variants.len(), 3, "{schema:#}");
    }
}
