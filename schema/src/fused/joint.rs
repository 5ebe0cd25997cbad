//! Origami soft parallel joint and manipulator chain estimates.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::{validate_inputs, InputRef, Quality};
use crate::error::SchemaError;
use crate::ids::{CalibrationId, Stamp};
use crate::validate::{
    bounded_field, each, finite, finite_each, finite_rows, in_range, len_within, Validate,
};

/// A standard deviation: finite and not negative.
fn standard_deviation(field: &str, value: f64) -> Result<(), SchemaError> {
    in_range(field, value, 0.0, f64::MAX)
}

/// Configuration and pose of one joint, in the joint's base frame (origin at
/// the base-plate centre, z along the unbent axis, x toward actuator 1).
///
/// Constant-curvature model: the joint bends by `bend_rad` (β = κL) toward
/// `direction_rad` (φ); `position_m` and `rotation` give the top plate.
/// What each geometric field means is in [`meaning`](super::meaning).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct JointPose {
    /// Producer, time and sequence of the estimate.
    pub stamp: Stamp,
    /// Samples the estimate came from (≤ 64), in actuator order: one per
    /// actuator whose sample was used as it is (all within half a sample
    /// period of `stamp`), or two, older first, for a reading interpolated
    /// to `stamp` (free-running boards: the consecutive samples before and
    /// after it).
    #[schemars(length(min = 0, max = super::MAX_INPUTS))]
    #[serde(deserialize_with = "super::inputs")]
    pub inputs: Vec<InputRef>,
    /// Trust verdict.
    pub quality: Quality,
    /// Centreline length L [m].
    pub length_m: f64,
    /// Curvature κ [1/m].
    pub curvature_per_m: f64,
    /// Bending angle β = κL [rad].
    pub bend_rad: f64,
    /// Bending direction φ about +z from +x [rad].
    pub direction_rad: f64,
    #[doc = meaning!(joint_position)]
    pub position_m: [f64; 3],
    /// Standard deviation of each axis of `position_m` [m] (≥ 0; 0 when
    /// unknown or exact, as in simulator truth).
    pub position_std_m: [f64; 3],
    #[doc = meaning!(joint_rotation)]
    pub rotation: [[f64; 3]; 3],
    /// Arc length of each actuator [m]; 3..=16 entries.
    #[schemars(length(min = JointPose::MIN_ACTUATORS, max = JointPose::MAX_ACTUATORS))]
    #[serde(deserialize_with = "arc_lengths_m")]
    pub arc_lengths_m: Vec<f64>,
    /// Content hash of the calibration the estimate was computed with
    /// ([`CalibrationId`]; since version 3).
    pub calibration: CalibrationId,
}

impl JointPose {
    /// Fewest actuators in a joint.
    pub const MIN_ACTUATORS: usize = 3;
    /// Most actuators in a joint.
    pub const MAX_ACTUATORS: usize = 16;
}

bounded_field!(arc_lengths_m, "arc_lengths_m", JointPose::MAX_ACTUATORS);

impl Validate for JointPose {
    fn validate(&self) -> Result<(), SchemaError> {
        validate_inputs(&self.inputs)?;
        finite("length_m", self.length_m)?;
        finite("curvature_per_m", self.curvature_per_m)?;
        finite("bend_rad", self.bend_rad)?;
        finite("direction_rad", self.direction_rad)?;
        finite_each("position_m", self.position_m)?;
        for value in self.position_std_m {
            standard_deviation("position_std_m", value)?;
        }
        finite_rows("rotation", &self.rotation)?;
        len_within(
            "arc_lengths_m",
            self.arc_lengths_m.len(),
            Self::MIN_ACTUATORS,
            Self::MAX_ACTUATORS,
        )?;
        finite_each("arc_lengths_m", self.arc_lengths_m.iter().copied())
    }
}

/// Axial force and bending torques at a joint's top plate, in the top
/// plate's frame (MODELS.md eq 21).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct JointWrench {
    /// Producer, time and sequence of the estimate.
    pub stamp: Stamp,
    /// Samples the estimate came from (≤ 64), as in [`JointPose::inputs`].
    #[schemars(length(min = 0, max = super::MAX_INPUTS))]
    #[serde(deserialize_with = "super::inputs")]
    pub inputs: Vec<InputRef>,
    /// Trust verdict.
    pub quality: Quality,
    #[doc = meaning!(wrench_force_z)]
    pub force_z_n: f64,
    #[doc = meaning!(wrench_torque_x)]
    pub torque_x_nm: f64,
    #[doc = meaning!(wrench_torque_y)]
    pub torque_y_nm: f64,
    /// Standard deviation of `force_z_n` [N] (≥ 0; 0 when unknown or exact).
    pub force_z_std_n: f64,
    /// Standard deviation of `torque_x_nm` [N·m] (≥ 0).
    pub torque_x_std_nm: f64,
    /// Standard deviation of `torque_y_nm` [N·m] (≥ 0).
    pub torque_y_std_nm: f64,
    /// Content hash of the calibration the estimate was computed with
    /// ([`CalibrationId`]; since version 3).
    pub calibration: CalibrationId,
}

impl Validate for JointWrench {
    fn validate(&self) -> Result<(), SchemaError> {
        validate_inputs(&self.inputs)?;
        finite("force_z_n", self.force_z_n)?;
        finite("torque_x_nm", self.torque_x_nm)?;
        finite("torque_y_nm", self.torque_y_nm)?;
        standard_deviation("force_z_std_n", self.force_z_std_n)?;
        standard_deviation("torque_x_std_nm", self.torque_x_std_nm)?;
        standard_deviation("torque_y_std_nm", self.torque_y_std_nm)
    }
}

/// A rigid frame: origin and row-major rotation (`rotation[i][j]` = R_ij).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct JointFrame {
    #[doc = meaning!(frame_position)]
    pub position_m: [f64; 3],
    #[doc = meaning!(frame_rotation)]
    pub rotation: [[f64; 3]; 3],
}

impl JointFrame {
    /// The identity frame.
    pub const IDENTITY: Self = Self {
        position_m: [0.0; 3],
        rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    };
}

impl Validate for JointFrame {
    fn validate(&self) -> Result<(), SchemaError> {
        finite_each("position_m", self.position_m)?;
        finite_rows("rotation", &self.rotation)
    }
}

/// Pose of a stacked-joint manipulator in the chain base frame (the first
/// joint's base frame): joint i's top plate is
/// Π_{k<i} (T_joint_k · T_plate_k) · T_joint_i and the tip is
/// Π_i (T_joint_i · T_plate_i), with T_plate_i the rigid plate offset after
/// joint i (MODELS.md, manipulator).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ChainPose {
    /// Producer, time and sequence of the estimate.
    pub stamp: Stamp,
    /// Samples the estimate came from (≤ 64).
    #[schemars(length(min = 0, max = super::MAX_INPUTS))]
    #[serde(deserialize_with = "super::inputs")]
    pub inputs: Vec<InputRef>,
    /// Trust verdict.
    pub quality: Quality,
    #[doc = meaning!(chain_joints)]
    ///
    /// 1..=32 entries.
    #[schemars(length(min = 1, max = ChainPose::MAX_JOINTS))]
    #[serde(deserialize_with = "joints")]
    pub joints: Vec<JointFrame>,
    #[doc = meaning!(chain_tip)]
    pub tip: JointFrame,
    /// Content hash of the calibration the estimate was computed with
    /// ([`CalibrationId`]; since version 3).
    pub calibration: CalibrationId,
}

impl ChainPose {
    /// Most joints in a chain.
    pub const MAX_JOINTS: usize = 32;
}

bounded_field!(joints, "joints", ChainPose::MAX_JOINTS);

impl Validate for ChainPose {
    fn validate(&self) -> Result<(), SchemaError> {
        validate_inputs(&self.inputs)?;
        len_within("joints", self.joints.len(), 1, Self::MAX_JOINTS)?;
        each("joints", &self.joints, JointFrame::validate)?;
        self.tip.validate().map_err(|e| e.in_field("tip"))
    }
}
