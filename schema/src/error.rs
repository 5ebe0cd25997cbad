//! Validation errors shared by identifiers, key expressions and message
//! bounds. Codec-level failures live in [`crate::codec::CodecError`], which
//! wraps a [`SchemaError`] whenever a message decoded fine but is not valid.

use std::fmt;

use thiserror::Error;

/// Why a name (source id or key segment) was rejected.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NameViolation {
    /// The name is empty.
    Empty,
    /// The name is longer than `max` bytes.
    TooLong {
        /// Largest allowed length in bytes.
        max: usize,
        /// Actual length in bytes.
        actual: usize,
    },
    /// The name contains a character outside `[A-Za-z0-9_.-]`.
    BadChar {
        /// The offending character.
        ch: char,
        /// Its byte offset in the name.
        index: usize,
    },
}

impl fmt::Display for NameViolation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Empty => f.write_str("is empty"),
            Self::TooLong { max, actual } => {
                write!(f, "is {actual} bytes long, at most {max} allowed")
            }
            Self::BadChar { ch, index } => write!(
                f,
                "contains {ch:?} at byte {index}; only [A-Za-z0-9_.-] is allowed"
            ),
        }
    }
}

/// A value that violates the softmesh schema.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SchemaError {
    /// A source id failed validation.
    #[error("invalid source id {value:?}: {reason}")]
    InvalidSourceId {
        /// The rejected text.
        value: String,
        /// What is wrong with it.
        reason: NameViolation,
    },
    /// A key-expression segment (site, device, sensor, ...) failed validation.
    #[error("invalid {role} segment {value:?}: {reason}")]
    InvalidKeySegment {
        /// Which segment: `"site"`, `"device"`, `"sensor"`, `"node"`, `"what"`.
        role: &'static str,
        /// The rejected text.
        value: String,
        /// What is wrong with it.
        reason: NameViolation,
    },
    /// A key segment is valid text but reserved for another use (the sensor
    /// name `cycle` names the raw key of [`crate::ActuatorCycle`]s).
    #[error("{role} segment {value:?} is reserved: {reason}")]
    ReservedSegment {
        /// Which segment, e.g. `"sensor"`.
        role: &'static str,
        /// The rejected text.
        value: String,
        /// What the name is reserved for.
        reason: &'static str,
    },
    /// A key expression does not have a known softmesh shape.
    #[error("invalid key expression {key:?}: {reason}")]
    InvalidKey {
        /// The rejected key expression.
        key: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A calibration id is not 16 lowercase hex digits.
    #[error("invalid calibration id {0:?}: expected 16 lowercase hex digits")]
    InvalidCalibrationId(String),
    /// A fused-output kind name is not one of the known kinds.
    #[error("unknown fused kind {0:?} (expected pose, wrench, shape, contact, grasp or chain)")]
    UnknownFusedKind(String),
    /// A sample status byte has bits that are not defined.
    #[error("sample status {bits:#04x} has undefined bits {unknown:#04x}")]
    UnknownStatusBits {
        /// The whole status byte.
        bits: u8,
        /// The undefined bits in it.
        unknown: u8,
    },
    /// A float field is NaN or infinite.
    #[error("field `{field}` is not finite")]
    NonFinite {
        /// Path of the field, e.g. `joints[2].position_m[0]`.
        field: String,
    },
    /// A collection or string is longer than the schema allows.
    #[error("field `{field}` has length {actual}, at most {max} allowed")]
    TooLong {
        /// Path of the field.
        field: String,
        /// Largest allowed length (elements, or bytes for strings).
        max: usize,
        /// Actual length. When a decoder stops early because the declared
        /// length cannot be trusted this is a lower bound (`max + 1`).
        actual: usize,
    },
    /// A collection is shorter than the schema requires.
    #[error("field `{field}` has length {actual}, at least {min} required")]
    TooShort {
        /// Path of the field.
        field: String,
        /// Smallest allowed length.
        min: usize,
        /// Actual length.
        actual: usize,
    },
    /// Two collections that must be parallel have different lengths.
    #[error("field `{field}` has length {actual}, expected {expected} to match its sibling")]
    LengthMismatch {
        /// Path of the field.
        field: String,
        /// Length it must have.
        expected: usize,
        /// Actual length.
        actual: usize,
    },
    /// A collection whose entries must be unique holds a value twice.
    #[error("field `{field}` = {value:?} repeats an earlier entry")]
    Duplicate {
        /// Path of the repeated field, e.g. `samples[3].sensor`.
        field: String,
        /// The repeated value.
        value: String,
    },
    /// A number is outside its allowed closed range.
    #[error("field `{field}` = {value} is outside [{min}, {max}]")]
    OutOfRange {
        /// Path of the field.
        field: String,
        /// The offending value.
        value: f64,
        /// Lower bound (inclusive).
        min: f64,
        /// Upper bound (inclusive).
        max: f64,
    },
}

impl SchemaError {
    /// Prefix the field path of a field-level error with `parent[index].`,
    /// so errors from nested structs point at the exact element.
    pub fn within(self, parent: &str, index: usize) -> Self {
        self.map_field(|field| format!("{parent}[{index}].{field}"))
    }

    /// Prefix the field path of a field-level error with `parent.`.
    pub fn in_field(self, parent: &str) -> Self {
        self.map_field(|field| format!("{parent}.{field}"))
    }

    /// The field path, for the variants that carry one.
    pub fn field(&self) -> Option<&str> {
        match self {
            Self::NonFinite { field }
            | Self::TooLong { field, .. }
            | Self::TooShort { field, .. }
            | Self::LengthMismatch { field, .. }
            | Self::Duplicate { field, .. }
            | Self::OutOfRange { field, .. } => Some(field),
            _ => None,
        }
    }

    fn map_field(mut self, rename: impl FnOnce(String) -> String) -> Self {
        match &mut self {
            Self::NonFinite { field }
            | Self::TooLong { field, .. }
            | Self::TooShort { field, .. }
            | Self::LengthMismatch { field, .. }
            | Self::Duplicate { field, .. }
            | Self::OutOfRange { field, .. } => {
                *field = rename(std::mem::take(field));
            }
            _ => {}
        }
        self
    }
}
