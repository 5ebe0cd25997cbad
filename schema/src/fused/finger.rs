//! Soft finger shape, contact and grasp estimates.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::{validate_inputs, InputRef, Quality};
use crate::error::SchemaError;
use crate::ids::{CalibrationId, Stamp};
use crate::validate::{
    bounded_field, each, finite, finite_each, finite_rows, in_range, len_within, Validate,
};

/// Most sensing segments per finger.
pub const MAX_SEGMENTS: usize = 16;
/// Most sampled centreline points in a [`FingerShape`].
pub const MAX_CENTRELINE_POINTS: usize = 256;
/// Most fingers in a [`GraspState`].
pub const MAX_FINGERS: usize = 16;

/// Curvature estimates of one sensing segment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SegmentState {
    /// Curvature from the pressure branch κ_p [1/m] (free bending only).
    pub pressure_curvature_per_m: f64,
    /// Curvature from the resistance branch κ_r [1/m].
    pub resistance_curvature_per_m: f64,
    /// Δκ = κ_p − κ_r [1/m].
    pub delta_curvature_per_m: f64,
    /// The segment is held back: Δκ exceeds its noise-scaled threshold
    /// (`z · σ(Δκ)`, see the fusion finger model). Every segment between
    /// the base and a contact is held back, so this is *not* where the
    /// object touches; [`ContactState::contact_segment`] is.
    pub held_back: bool,
}

impl Validate for SegmentState {
    fn validate(&self) -> Result<(), SchemaError> {
        finite("pressure_curvature_per_m", self.pressure_curvature_per_m)?;
        finite(
            "resistance_curvature_per_m",
            self.resistance_curvature_per_m,
        )?;
        finite("delta_curvature_per_m", self.delta_curvature_per_m)
    }
}

/// Shape of one finger in its bending plane: base at the origin, heading
/// +y, bending toward +x.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FingerShape {
    /// Producer, time and sequence of the estimate.
    pub stamp: Stamp,
    /// Samples the estimate came from (≤ 64).
    #[schemars(length(min = 0, max = super::MAX_INPUTS))]
    #[serde(deserialize_with = "super::inputs")]
    pub inputs: Vec<InputRef>,
    /// Trust verdict.
    pub quality: Quality,
    /// Per-segment curvatures, base to tip; 1..=16 entries.
    #[schemars(length(min = 1, max = MAX_SEGMENTS))]
    #[serde(deserialize_with = "segments")]
    pub segments: Vec<SegmentState>,
    #[doc = meaning!(finger_centreline)]
    ///
    /// At most 256 points.
    #[schemars(length(min = 0, max = MAX_CENTRELINE_POINTS))]
    #[serde(deserialize_with = "centreline_m")]
    pub centreline_m: Vec<[f64; 2]>,
    #[doc = meaning!(finger_tip)]
    pub tip_m: [f64; 2],
    /// Content hash of the calibration the estimate was computed with
    /// ([`CalibrationId`]; since version 3).
    pub calibration: CalibrationId,
}

bounded_field!(segments, "segments", MAX_SEGMENTS);
bounded_field!(centreline_m, "centreline_m", MAX_CENTRELINE_POINTS);

impl Validate for FingerShape {
    fn validate(&self) -> Result<(), SchemaError> {
        validate_inputs(&self.inputs)?;
        len_within("segments", self.segments.len(), 1, MAX_SEGMENTS)?;
        each("segments", &self.segments, SegmentState::validate)?;
        len_within(
            "centreline_m",
            self.centreline_m.len(),
            0,
            MAX_CENTRELINE_POINTS,
        )?;
        finite_rows("centreline_m", &self.centreline_m)?;
        finite_each("tip_m", self.tip_m)
    }
}

/// Per-finger contact detection (published under the `contact` key): which
/// segments are held back, and where along the finger the contact is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ContactState {
    /// Producer, time and sequence of the estimate.
    pub stamp: Stamp,
    /// Samples the estimate came from (≤ 64).
    #[schemars(length(min = 0, max = super::MAX_INPUTS))]
    #[serde(deserialize_with = "super::inputs")]
    pub inputs: Vec<InputRef>,
    /// Trust verdict.
    pub quality: Quality,
    /// Held-back flag per segment, base to tip (Δκ above its noise-scaled
    /// threshold: the segment lies between the base and a contact); 1..=16
    /// entries.
    #[schemars(length(min = 1, max = MAX_SEGMENTS))]
    #[serde(deserialize_with = "segments_held_back")]
    pub segments_held_back: Vec<bool>,
    /// Δκ = κ_p − κ_r per segment [1/m]; same length as `segments_held_back`.
    #[schemars(length(min = 1, max = MAX_SEGMENTS))]
    #[serde(deserialize_with = "delta_curvature_per_m")]
    pub delta_curvature_per_m: Vec<f64>,
    #[doc = meaning!(contact_segment)]
    pub contact_segment: Option<u8>,
    #[doc = meaning!(contact_position)]
    pub contact_position_m: Option<f64>,
    /// Content hash of the calibration the estimate was computed with
    /// ([`CalibrationId`]; since version 3).
    pub calibration: CalibrationId,
}

bounded_field!(segments_held_back, "segments_held_back", MAX_SEGMENTS);
bounded_field!(delta_curvature_per_m, "delta_curvature_per_m", MAX_SEGMENTS);

impl Validate for ContactState {
    fn validate(&self) -> Result<(), SchemaError> {
        validate_inputs(&self.inputs)?;
        let n = self.segments_held_back.len();
        len_within("segments_held_back", n, 1, MAX_SEGMENTS)?;
        len_within(
            "delta_curvature_per_m",
            self.delta_curvature_per_m.len(),
            1,
            MAX_SEGMENTS,
        )?;
        if self.delta_curvature_per_m.len() != n {
            return Err(SchemaError::LengthMismatch {
                field: "delta_curvature_per_m".into(),
                expected: n,
                actual: self.delta_curvature_per_m.len(),
            });
        }
        finite_each(
            "delta_curvature_per_m",
            self.delta_curvature_per_m.iter().copied(),
        )?;
        if let Some(segment) = self.contact_segment {
            if usize::from(segment) >= n {
                return Err(SchemaError::OutOfRange {
                    field: "contact_segment".into(),
                    value: f64::from(segment),
                    min: 0.0,
                    max: (n - 1) as f64,
                });
            }
        }
        if let Some(position) = self.contact_position_m {
            in_range("contact_position_m", position, 0.0, f64::MAX)?;
        }
        Ok(())
    }
}

/// Object shape classes the classifier knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ShapeClass {
    /// Round cross-section.
    Circle,
    /// Triangular cross-section.
    Triangle,
    /// Square cross-section.
    Square,
}

/// A classifier verdict with its confidence.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ShapeEstimate {
    /// Most likely class.
    pub class: ShapeClass,
    /// Confidence in `[0, 1]`.
    pub confidence: f64,
}

impl Validate for ShapeEstimate {
    fn validate(&self) -> Result<(), SchemaError> {
        in_range("confidence", self.confidence, 0.0, 1.0)
    }
}

/// Grasp summary over a multi-finger gripper.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GraspState {
    /// Producer, time and sequence of the estimate.
    pub stamp: Stamp,
    /// Samples the estimate came from (≤ 64).
    #[schemars(length(min = 0, max = super::MAX_INPUTS))]
    #[serde(deserialize_with = "super::inputs")]
    pub inputs: Vec<InputRef>,
    /// Trust verdict.
    pub quality: Quality,
    /// Both (all) fingers touch the object.
    pub contact: bool,
    /// Contact flag per finger; at most 16 entries.
    #[schemars(length(min = 0, max = MAX_FINGERS))]
    #[serde(deserialize_with = "fingers_in_contact")]
    pub fingers_in_contact: Vec<bool>,
    #[doc = meaning!(grasp_size)]
    pub size_m: Option<f64>,
    /// Object shape classification, when available.
    pub shape: Option<ShapeEstimate>,
    /// Content hash of the calibration the estimate was computed with
    /// ([`CalibrationId`]; since version 3).
    pub calibration: CalibrationId,
}

bounded_field!(fingers_in_contact, "fingers_in_contact", MAX_FINGERS);

impl Validate for GraspState {
    fn validate(&self) -> Result<(), SchemaError> {
        validate_inputs(&self.inputs)?;
        len_within(
            "fingers_in_contact",
            self.fingers_in_contact.len(),
            0,
            MAX_FINGERS,
        )?;
        if let Some(size) = self.size_m {
            finite("size_m", size)?;
        }
        if let Some(shape) = &self.shape {
            shape.validate().map_err(|e| e.in_field("shape"))?;
        }
        Ok(())
    }
}
