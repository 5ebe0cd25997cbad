//! Manipulator: joints stacked with rigid plates between them.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};

use super::ModelError;

/// Rigid offsets of a stack of joints.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainGeometry {
    /// Offset from joint i's top plate to the next joint's base (for the
    /// last joint: to the tool frame), one per joint, base to tip. Default:
    /// two joints, each with a 10 mm plate along its local z.
    pub plate_offsets: Vec<Isometry3<f64>>,
}

impl Default for ChainGeometry {
    fn default() -> Self {
        Self::uniform(2, 0.010)
    }
}

impl ChainGeometry {
    /// `joints` joints separated by plates of thickness `plate_m` along z.
    pub fn uniform(joints: usize, plate_m: f64) -> Self {
        let plate = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, plate_m),
            UnitQuaternion::identity(),
        );
        Self {
            plate_offsets: vec![plate; joints],
        }
    }

    /// Number of joints in the stack.
    pub fn joint_count(&self) -> usize {
        self.plate_offsets.len()
    }

    /// Checks the offsets are finite and the stack is not empty.
    pub fn validate(&self) -> Result<(), ModelError> {
        if self.plate_offsets.is_empty() || self.plate_offsets.len() > 32 {
            return Err(ModelError::InvalidCalibration(format!(
                "a chain needs 1 to 32 joints, got {}",
                self.plate_offsets.len()
            )));
        }
        let finite = self.plate_offsets.iter().all(|o| {
            o.translation.vector.iter().all(|v| v.is_finite())
                && o.rotation.coords.iter().all(|v| v.is_finite())
        });
        if finite {
            Ok(())
        } else {
            Err(ModelError::InvalidCalibration(
                "chain plate offsets must be finite".into(),
            ))
        }
    }
}

/// Frames of a stacked manipulator, in the chain base frame (the first
/// joint's base frame).
#[derive(Debug, Clone, PartialEq)]
pub struct ChainFrames {
    /// Each joint's top plate, base to tip: the point and axes of its
    /// `JointPose` (`position_m`, `rotation`), carried into the chain base
    /// frame. Joint i's top plate is
    /// Π_{k<i} (T_joint_k · T_plate_k) · T_joint_i: before its own plate
    /// offset, so it is not the next joint's base.
    pub joints: Vec<Isometry3<f64>>,
    /// The tool frame: the last joint's top plate followed by its plate
    /// offset, T_tip = Π_i (T_joint_i · T_plate_i).
    pub tip: Isometry3<f64>,
}

/// Each joint's top plate and the tip: T_tip = Π_i (T_joint_i · T_plate_i).
pub fn chain_pose(
    joint_poses: &[Isometry3<f64>],
    geometry: &ChainGeometry,
) -> Result<ChainFrames, ModelError> {
    if joint_poses.len() != geometry.joint_count() {
        return Err(ModelError::CountMismatch {
            what: "joint poses of the chain",
            expected: geometry.joint_count(),
            got: joint_poses.len(),
        });
    }
    let mut base = Isometry3::identity();
    let joints: Vec<Isometry3<f64>> = joint_poses
        .iter()
        .zip(&geometry.plate_offsets)
        .map(|(pose, plate)| {
            let top_plate = base * pose;
            base = top_plate * plate;
            top_plate
        })
        .collect();
    Ok(ChainFrames { tip: base, joints })
}
