//! Fused estimator outputs.
//!
//! Every fused message carries its own [`Stamp`](crate::Stamp), the list of
//! raw samples it was computed from ([`InputRef`], at most
//! [`MAX_INPUTS`]) and a [`Quality`] verdict.

#[macro_use]
pub mod meaning;
mod finger;
mod joint;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::error::SchemaError;
use crate::ids::{SourceId, Stamp};
use crate::validate::{bounded_field, len_within};

pub use finger::{
    ContactState, FingerShape, GraspState, SegmentState, ShapeClass, ShapeEstimate,
    MAX_CENTRELINE_POINTS, MAX_FINGERS, MAX_SEGMENTS,
};
pub use joint::{ChainPose, JointFrame, JointPose, JointWrench};

/// Largest number of [`InputRef`]s in one fused message.
pub const MAX_INPUTS: usize = 64;

/// Reference to one raw sample that went into a fused estimate.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct InputRef {
    /// Source of the sample.
    pub source: SourceId,
    /// The sample's timestamp, ns since the Unix epoch.
    pub timestamp_ns: u64,
    /// The sample's sequence number.
    pub sequence: u64,
}

impl From<&Stamp> for InputRef {
    fn from(stamp: &Stamp) -> Self {
        Self {
            source: stamp.source.clone(),
            timestamp_ns: stamp.timestamp_ns,
            sequence: stamp.sequence,
        }
    }
}

/// How far a fused estimate can be trusted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Quality {
    /// All inputs were valid and fresh.
    Ok,
    /// Estimated from partial, stale or flagged inputs.
    Degraded,
    /// Not usable; published so consumers see the gap.
    Invalid,
}

bounded_field!(
    /// `deserialize_with` for every fused `inputs` field.
    inputs,
    "inputs",
    MAX_INPUTS
);

/// Bound check shared by every fused message.
pub(crate) fn validate_inputs(inputs: &[InputRef]) -> Result<(), SchemaError> {
    len_within("inputs", inputs.len(), 0, MAX_INPUTS)
}
