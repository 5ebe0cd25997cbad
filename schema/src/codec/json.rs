//! JSON form: `{"schema": "...", "version": 1, <message fields>}`.

use serde::Serialize;
use serde_json::{Map, Value};

use super::{CodecError, MessageKind, WireMessage, SCHEMA_VERSION};
use crate::validate::take_recorded;

const SCHEMA_KEY: &str = "schema";
const VERSION_KEY: &str = "version";

#[derive(Serialize)]
struct Envelope<'a, M> {
    schema: &'static str,
    version: u8,
    #[serde(flatten)]
    body: &'a M,
}

/// Validates `msg` and renders it as one JSON object: `schema` and
/// `version` first, then the message fields under their Rust names.
pub fn to_json<M: WireMessage>(msg: &M) -> Result<String, CodecError> {
    msg.validate()?;
    serde_json::to_string(&Envelope {
        schema: M::SCHEMA_NAME,
        version: SCHEMA_VERSION,
        body: msg,
    })
    .map_err(CodecError::Json)
}

/// Parses the JSON form of `M`, checking `schema` and `version`, rejecting
/// unknown fields, and validating the result.
pub fn from_json<M: WireMessage>(json: &str) -> Result<M, CodecError> {
    let mut object = parse_object(json)?;
    check_version(&mut object)?;
    let schema = take_schema(&mut object)?;
    if schema != M::SCHEMA_NAME {
        return Err(CodecError::SchemaMismatch {
            expected: M::SCHEMA_NAME,
            found: schema,
        });
    }
    envelope_body(object)
}

pub(super) fn parse_object(json: &str) -> Result<Map<String, Value>, CodecError> {
    match serde_json::from_str::<Value>(json).map_err(CodecError::Json)? {
        Value::Object(object) => Ok(object),
        _ => Err(CodecError::JsonNotObject),
    }
}

/// Checks the envelope and returns the kind its `schema` names.
pub(super) fn envelope_kind(object: &mut Map<String, Value>) -> Result<MessageKind, CodecError> {
    check_version(object)?;
    let schema = take_schema(object)?;
    MessageKind::from_schema_name(&schema).ok_or(CodecError::SchemaMismatch {
        expected: "a softmesh.* schema",
        found: schema,
    })
}

/// Deserializes and validates the fields left after the envelope keys.
pub(super) fn envelope_body<M: WireMessage>(object: Map<String, Value>) -> Result<M, CodecError> {
    let _ = take_recorded();
    let msg: M =
        serde_json::from_value(Value::Object(object)).map_err(|e| match take_recorded() {
            Some(schema) => CodecError::Invalid(schema),
            None => CodecError::Json(e),
        })?;
    msg.validate()?;
    Ok(msg)
}

fn check_version(object: &mut Map<String, Value>) -> Result<(), CodecError> {
    let value = object
        .remove(VERSION_KEY)
        .ok_or(CodecError::MissingEnvelopeField { field: VERSION_KEY })?;
    match value.as_u64() {
        Some(found) if found == u64::from(SCHEMA_VERSION) => Ok(()),
        Some(found) => Err(CodecError::UnsupportedVersion {
            found,
            supported: SCHEMA_VERSION,
        }),
        None => Err(CodecError::InvalidEnvelopeField {
            field: VERSION_KEY,
            found: value.to_string(),
        }),
    }
}

fn take_schema(object: &mut Map<String, Value>) -> Result<String, CodecError> {
    match object.remove(SCHEMA_KEY) {
        Some(Value::String(schema)) => Ok(schema),
        Some(other) => Err(CodecError::InvalidEnvelopeField {
            field: SCHEMA_KEY,
            found: other.to_string(),
        }),
        None => Err(CodecError::MissingEnvelopeField { field: SCHEMA_KEY }),
    }
}
