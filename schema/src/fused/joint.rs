//! Origami soft parallel joint and manipulator chain estimates.

use serde::{Deserialize, Serialize};

use super::{validate_inputs, InputRef, Quality};
use crate::error::SchemaError;
use crate::ids::Stamp;
use crate::validate::{
    bounded_field, each, finite, finite_each, finite_rows, len_within, Validate,
};

/// Configuration and pose of one joint, in the joint's base frame.
///
/// Constant-curvature model: the joint bends by `bend_rad` (β = κL) toward
/// `direction_rad` (φ); `position_m` and `rotation` give the top plate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointPose {
    /// Producer, time and sequence of the estimate.
    pub stamp: Stamp,
    /// Samples the estimate came from (≤ 64), in actuator order: one per
    /// actuator whose sample was used as it is (all within half a sample
    /// period of `stamp`), or two, older first, for a reading interpolated
    /// to `stamp` (free-running boards: the consecutive samples before and
    /// after it).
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
    /// Top-plate origin in the joint base frame [m].
    pub position_m: [f64; 3],
    /// Top-plate orientation, row-major: `rotation[i][j]` = R_ij.
    pub rotation: [[f64; 3]; 3],
    /// Arc length of each actuator [m]; 3..=16 entries.
    #[serde(deserialize_with = "arc_lengths_m")]
    pub arc_lengths_m: Vec<f64>,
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

/// Axial force and bending torques at a joint's top plate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointWrench {
    /// Producer, time and sequence of the estimate.
    pub stamp: Stamp,
    /// Samples the estimate came from (≤ 64), as in [`JointPose::inputs`].
    #[serde(deserialize_with = "super::inputs")]
    pub inputs: Vec<InputRef>,
    /// Trust verdict.
    pub quality: Quality,
    /// Axial force F_z [N].
    pub force_z_n: f64,
    /// Torque about x, T_x [N·m].
    pub torque_x_nm: f64,
    /// Torque about y, T_y [N·m].
    pub torque_y_nm: f64,
}

impl Validate for JointWrench {
    fn validate(&self) -> Result<(), SchemaError> {
        validate_inputs(&self.inputs)?;
        finite("force_z_n", self.force_z_n)?;
        finite("torque_x_nm", self.torque_x_nm)?;
        finite("torque_y_nm", self.torque_y_nm)
    }
}

/// A rigid frame: origin and row-major rotation (`rotation[i][j]` = R_ij).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointFrame {
    /// Frame origin [m].
    pub position_m: [f64; 3],
    /// Frame orientation, row-major.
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

/// Pose of a stacked-joint manipulator in the chain base frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChainPose {
    /// Producer, time and sequence of the estimate.
    pub stamp: Stamp,
    /// Samples the estimate came from (≤ 64).
    #[serde(deserialize_with = "super::inputs")]
    pub inputs: Vec<InputRef>,
    /// Trust verdict.
    pub quality: Quality,
    /// Frame of each joint's top plate, base to tip; 1..=32 entries.
    #[serde(deserialize_with = "joints")]
    pub joints: Vec<JointFrame>,
    /// Frame of the end effector.
    pub tip: JointFrame,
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
