//! Identity and time stamp carried by every message.

use std::fmt;
use std::sync::Arc;

use schemars::JsonSchema;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::error::{NameViolation, SchemaError};
use crate::validate::de_error;

/// Checks the shared name rule: `1..=max` bytes of `[A-Za-z0-9_.-]`.
pub(crate) fn check_name(value: &str, max: usize) -> Result<(), NameViolation> {
    if value.is_empty() {
        return Err(NameViolation::Empty);
    }
    if value.len() > max {
        return Err(NameViolation::TooLong {
            max,
            actual: value.len(),
        });
    }
    match value
        .char_indices()
        .find(|(_, c)| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '-')))
    {
        Some((index, ch)) => Err(NameViolation::BadChar { ch, index }),
        None => Ok(()),
    }
}

/// Name of the sensor, node or estimator that produced a message, for
/// example `"j1.a1"` (joint 1, actuator 1) or `"finger-left"`.
///
/// Always 1..=64 bytes of `[A-Za-z0-9_.-]`; the only constructor validates,
/// and so does deserialization. Shared text: a clone (every fused message
/// names its inputs' sources) copies a pointer, not the string.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct SourceId(Arc<str>);

impl SourceId {
    /// Longest allowed source id, in bytes.
    pub const MAX_LEN: usize = 64;

    /// Validates and wraps `value`.
    pub fn new(value: &str) -> Result<Self, SchemaError> {
        match check_name(value, Self::MAX_LEN) {
            Ok(()) => Ok(Self(Arc::from(value))),
            Err(reason) => Err(SchemaError::InvalidSourceId {
                value: value.to_owned(),
                reason,
            }),
        }
    }

    /// The id as text.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// Unwraps into the inner string.
    pub fn into_string(self) -> String {
        self.0.as_ref().to_owned()
    }
}

impl TryFrom<String> for SourceId {
    type Error = SchemaError;

    fn try_from(value: String) -> Result<Self, SchemaError> {
        match check_name(&value, Self::MAX_LEN) {
            Ok(()) => Ok(Self(Arc::from(value))),
            Err(reason) => Err(SchemaError::InvalidSourceId { value, reason }),
        }
    }
}

impl TryFrom<&str> for SourceId {
    type Error = SchemaError;

    fn try_from(value: &str) -> Result<Self, SchemaError> {
        Self::new(value)
    }
}

impl std::str::FromStr for SourceId {
    type Err = SchemaError;

    fn from_str(s: &str) -> Result<Self, SchemaError> {
        Self::new(s)
    }
}

impl From<SourceId> for String {
    fn from(id: SourceId) -> String {
        id.into_string()
    }
}

impl AsRef<str> for SourceId {
    fn as_ref(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for SourceId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl Serialize for SourceId {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(&self.0)
    }
}

impl<'de> Deserialize<'de> for SourceId {
    /// Decodes a string and validates it exactly like [`SourceId::new`].
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Text;
        impl serde::de::Visitor<'_> for Text {
            type Value = SourceId;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a source id string")
            }
            fn visit_str<E: serde::de::Error>(self, value: &str) -> Result<SourceId, E> {
                SourceId::new(value).map_err(de_error)
            }
        }
        deserializer.deserialize_str(Text)
    }
}

impl JsonSchema for SourceId {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "SourceId".into()
    }

    fn inline_schema() -> bool {
        true
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "type": "string",
            "pattern": format!("^[A-Za-z0-9_.-]{{1,{}}}$", Self::MAX_LEN),
            "description": "a name: 1 to 64 characters of [A-Za-z0-9_.-]",
        })
    }
}

/// Who produced a message, when, and in which order.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Stamp {
    /// Producer of the message.
    pub source: SourceId,
    /// Wall time of the measurement or estimate, ns since the Unix epoch.
    pub timestamp_ns: u64,
    /// The producer's own monotonically increasing counter.
    pub sequence: u64,
}

impl Stamp {
    /// Builds a stamp.
    pub fn new(source: SourceId, timestamp_ns: u64, sequence: u64) -> Self {
        Self {
            source,
            timestamp_ns,
            sequence,
        }
    }
}

/// Content hash of the calibration a fused message was computed with (see
/// `softmesh_fusion::calibration_file::calibration_id`): 64 bits, written
/// as a number in the binary form and as 16 lowercase hex digits in JSON
/// (`"3f2a09c1d4e5b6a7"`), so a JSON reader never rounds it. `NONE` (0)
/// means "not known" (no fusion engine made the message).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct CalibrationId(pub u64);

impl CalibrationId {
    /// No calibration known.
    pub const NONE: CalibrationId = CalibrationId(0);
}

impl fmt::Display for CalibrationId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:016x}", self.0)
    }
}

impl std::str::FromStr for CalibrationId {
    type Err = SchemaError;

    /// Exactly 16 lowercase hex digits (the form `Display` writes).
    fn from_str(text: &str) -> Result<Self, SchemaError> {
        let canonical = text.len() == 16
            && text
                .bytes()
                .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b));
        match u64::from_str_radix(text, 16) {
            Ok(value) if canonical => Ok(CalibrationId(value)),
            _ => Err(SchemaError::InvalidCalibrationId(text.to_owned())),
        }
    }
}

impl JsonSchema for CalibrationId {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "CalibrationId".into()
    }

    fn inline_schema() -> bool {
        true
    }

    /// The JSON form: 16 lowercase hex digits.
    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "type": "string",
            "pattern": "^[0-9a-f]{16}$",
        })
    }
}

impl Serialize for CalibrationId {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        if serializer.is_human_readable() {
            serializer.collect_str(self)
        } else {
            serializer.serialize_u64(self.0)
        }
    }
}

impl<'de> Deserialize<'de> for CalibrationId {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        if deserializer.is_human_readable() {
            let text = String::deserialize(deserializer)?;
            text.parse().map_err(serde::de::Error::custom)
        } else {
            u64::deserialize(deserializer).map(CalibrationId)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_calibration_id_reads_back_only_from_its_16_hex_digits() {
        let id = CalibrationId(0x3f2a_09c1_d4e5_b6a7);
        assert_eq!(id.to_string(), "3f2a09c1d4e5b6a7");
        assert_eq!("3f2a09c1d4e5b6a7".parse::<CalibrationId>().unwrap(), id);
        assert_eq!(CalibrationId::NONE.to_string(), "0000000000000000");
        for bad in [
            "",
            "3f2a09c1d4e5b6a",
            "3F2A09C1D4E5B6A7",
            "+f2a09c1d4e5b6a7",
            "3f2a09c1d4e5b6a7 ",
        ] {
            assert!(bad.parse::<CalibrationId>().is_err(), "{bad:?}");
        }
    }

    #[test]
    fn source_id_accepts_allowed_characters_up_to_64_bytes() {
        assert!(SourceId::new("j1.a1").is_ok());
        assert!(SourceId::new("Finger_left-2.v3").is_ok());
        assert!(SourceId::new(&"a".repeat(64)).is_ok());
    }

    #[test]
    fn source_id_rejects_empty_long_and_bad_characters() {
        assert!(matches!(
            SourceId::new(""),
            Err(SchemaError::InvalidSourceId {
                reason: NameViolation::Empty,
                ..
            })
        ));
        assert!(matches!(
            SourceId::new(&"a".repeat(65)),
            Err(SchemaError::InvalidSourceId {
                reason: NameViolation::TooLong {
                    max: 64,
                    actual: 65
                },
                ..
            })
        ));
        for bad in ["a/b", "a b", "a*", "x$", "q?", "#", "é"] {
            assert!(
                matches!(
                    SourceId::new(bad),
                    Err(SchemaError::InvalidSourceId {
                        reason: NameViolation::BadChar { .. },
                        ..
                    })
                ),
                "{bad:?} should be rejected"
            );
        }
    }

    #[test]
    fn source_id_deserialization_validates() {
        assert!(serde_json::from_str::<SourceId>(r#""j1.a1""#).is_ok());
        assert!(serde_json::from_str::<SourceId>(r#""j1/a1""#).is_err());
        assert!(serde_json::from_str::<SourceId>(r#""""#).is_err());
    }

    #[test]
    fn source_id_serializes_as_plain_string() {
        let id = SourceId::new("j1.a1").unwrap();
        assert_eq!(serde_json::to_string(&id).unwrap(), r#""j1.a1""#);
        assert_eq!(String::from(id), "j1.a1");
    }
}
