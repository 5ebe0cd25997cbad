//! JSON Schemas (encoding `jsonschema`) of the codec's JSON form, one per
//! message kind, so Foxglove and other MCAP tools can show field types,
//! units and bounds.
//!
//! Derived by schemars from the schema crate's serde types themselves
//! (their doc comments are the descriptions, their `#[schemars(length)]`
//! the bounds that the codec enforces), with the codec's envelope keys
//! (`schema`, `version`) added; the tests check them against the JSON the
//! codec really produces, and the Python `jsonschema` package validates
//! every message of a recording against them
//! (`tools/tests/integration/record_python_reader.rs`).

use schemars::generate::SchemaSettings;
use schemars::transform::{transform_subschemas, Transform};
use schemars::{JsonSchema, Schema};
use serde_json::{json, Map, Value};
use softmesh_schema::{
    ActuatorCycle, ActuatorSample, BusCycle, ChainPose, ContactState, DeviceDescription,
    FingerShape, GraspState, Health, JointPose, JointWrench, MessageKind, ResistanceSample,
    SCHEMA_VERSION,
};

/// MCAP schema encoding of these schemas.
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// MCAP message encoding of the codec's JSON form.
pub const MESSAGE_ENCODING: &str = "json";

/// The JSON Schema of `kind`'s JSON form, envelope keys included.
pub fn json_schema(kind: MessageKind) -> Value {
    let body = match kind {
        MessageKind::ActuatorSample => body_schema::<ActuatorSample>(),
        MessageKind::ResistanceSample => body_schema::<ResistanceSample>(),
        MessageKind::ActuatorCycle => body_schema::<ActuatorCycle>(),
        MessageKind::BusCycle => body_schema::<BusCycle>(),
        MessageKind::JointPose => body_schema::<JointPose>(),
        MessageKind::JointWrench => body_schema::<JointWrench>(),
        MessageKind::FingerShape => body_schema::<FingerShape>(),
        MessageKind::ContactState => body_schema::<ContactState>(),
        MessageKind::GraspState => body_schema::<GraspState>(),
        MessageKind::ChainPose => body_schema::<ChainPose>(),
        MessageKind::Health => body_schema::<Health>(),
        MessageKind::DeviceDescription => body_schema::<DeviceDescription>(),
    };
    with_envelope(kind, body)
}

/// [`json_schema`] as the bytes stored in the MCAP schema record.
pub fn json_schema_bytes(kind: MessageKind) -> Vec<u8> {
    json_schema(kind).to_string().into_bytes()
}

/// `M`'s schema, self-contained (no `$ref`: MCAP viewers read one schema
/// per channel), every property required (the codec writes every field,
/// `null` for none).
fn body_schema<M: JsonSchema>() -> Value {
    let mut settings = SchemaSettings::draft2020_12();
    settings.inline_subschemas = true;
    settings.transforms.push(Box::new(RequireEveryProperty));
    settings
        .into_generator()
        .into_root_schema_for::<M>()
        .to_value()
}

/// Makes every property of every object required.
#[derive(Debug, Clone)]
struct RequireEveryProperty;

impl Transform for RequireEveryProperty {
    fn transform(&mut self, schema: &mut Schema) {
        transform_subschemas(self, schema);
        let names: Option<Vec<Value>> = schema
            .get("properties")
            .and_then(Value::as_object)
            .map(|properties| properties.keys().cloned().map(Value::String).collect());
        if let Some(names) = names {
            schema.insert("required".into(), Value::Array(names));
        }
    }
}

/// `body` with the codec's `schema` and `version` keys first, its title
/// the schema name.
fn with_envelope(kind: MessageKind, body: Value) -> Value {
    let Value::Object(mut schema) = body else {
        return body;
    };
    let mut properties = Map::new();
    properties.insert(
        "schema".into(),
        json!({"type": "string", "const": kind.schema_name(), "description": "schema name"}),
    );
    properties.insert(
        "version".into(),
        json!({"type": "integer", "const": SCHEMA_VERSION, "description": "schema version"}),
    );
    if let Some(Value::Object(fields)) = schema.remove("properties") {
        properties.extend(fields);
    }
    let required: Vec<Value> = properties.keys().cloned().map(Value::String).collect();
    schema.insert("properties".into(), Value::Object(properties));
    schema.insert("required".into(), Value::Array(required));
    schema.insert("title".into(), kind.schema_name().into());
    Value::Object(schema)
}

#[cfg(test)]
mod tests {
    use super::*;
    use softmesh_schema::fused::MAX_INPUTS;

    #[test]
    fn the_codec_bounds_and_strictness_are_in_the_derived_schemas() {
        let pose = json_schema(MessageKind::JointPose);
        let at = |pointer: &str| pose.pointer(pointer).cloned().unwrap_or(Value::Null);
        assert_eq!(at("/properties/inputs/maxItems"), json!(MAX_INPUTS));
        assert_eq!(
            at("/properties/arc_lengths_m/minItems"),
            json!(JointPose::MIN_ACTUATORS)
        );
        assert_eq!(
            at("/properties/arc_lengths_m/maxItems"),
            json!(JointPose::MAX_ACTUATORS)
        );
        assert_eq!(at("/properties/position_m/minItems"), json!(3));
        assert_eq!(
            at("/properties/calibration/pattern"),
            json!("^[0-9a-f]{16}$")
        );
        assert_eq!(
            at("/properties/stamp/properties/source/pattern"),
            json!("^[A-Za-z0-9_.-]{1,64}$")
        );
        assert_eq!(
            at("/additionalProperties"),
            json!(false),
            "unknown fields refused"
        );
        assert_eq!(at("/properties/stamp/additionalProperties"), json!(false));
        assert_eq!(at("/properties/version/const"), json!(SCHEMA_VERSION));
        assert!(
            !pose.to_string().contains("$ref"),
            "self-contained: one schema per MCAP channel"
        );
        let grasp = json_schema(MessageKind::GraspState);
        let required = grasp["required"].as_array().unwrap();
        assert!(
            required.contains(&json!("size_m")),
            "nullable fields are written, as null"
        );
    }
}
