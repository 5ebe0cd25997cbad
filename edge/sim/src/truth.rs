//! Ground truth in the fused message types, so estimates and truth compare
//! field by field.

use softmesh_schema::{
    ChainPose, ContactState, FingerShape, GraspState, JointPose, JointWrench, Quality,
    SegmentState, ShapeEstimate, Stamp,
};

use super::gripper::{FingerTruth, GripperSample};

/// Most centreline points a `FingerShape` may carry (schema bound).
const MAX_CENTRELINE_POINTS: usize = 256;
use super::manipulator::{JointTruth, ManipulatorSample};

/// The true pose of a joint.
pub fn joint_pose(stamp: Stamp, truth: &JointTruth) -> JointPose {
    let bend = truth.config.bend_rad();
    JointPose {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp,
        inputs: Vec::new(),
        quality: Quality::Ok,
        length_m: truth.config.length_m,
        curvature_per_m: bend / truth.config.length_m,
        bend_rad: bend,
        direction_rad: if bend > 0.0 {
            truth.config.direction_rad()
        } else {
            0.0
        },
        position_m: truth.position_m,
        position_std_m: [0.0; 3],
        rotation: truth.rotation,
        arc_lengths_m: truth.arc_lengths_m.to_vec(),
    }
}

/// The wrench a joint balances, in its top plate's frame as
/// [`JointWrench`] means it: the load's force and torque (base-frame
/// components, about the top-plate centre) turned by the plate's rotation
/// Rᵀ; the axial force and the two bending torques of that.
pub fn joint_wrench(stamp: Stamp, truth: &JointTruth) -> JointWrench {
    let r = &truth.rotation;
    let w = &truth.wrench;
    // (Rᵀ v)_i = Σ_k R_ki v_k, with force (0, 0, F_z) and torque (T_x, T_y, 0).
    JointWrench {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp,
        inputs: Vec::new(),
        quality: Quality::Ok,
        force_z_n: r[2][2] * w.force_z_n,
        torque_x_nm: r[0][0] * w.torque_x_nm + r[1][0] * w.torque_y_nm,
        torque_y_nm: r[0][1] * w.torque_x_nm + r[1][1] * w.torque_y_nm,
        force_z_std_n: 0.0,
        torque_x_std_nm: 0.0,
        torque_y_std_nm: 0.0,
    }
}

/// The true chain pose.
pub fn chain_pose(stamp: Stamp, sample: &ManipulatorSample) -> ChainPose {
    ChainPose {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp,
        inputs: Vec::new(),
        quality: Quality::Ok,
        joints: sample.frames.clone(),
        tip: sample.tip,
    }
}

/// Per segment: whether a contact holds it back, i.e. a loaded contact
/// lies on it or beyond it (its force bends every element before it).
fn held_back(truth: &FingerTruth) -> Vec<bool> {
    (0..truth.contact.len())
        .map(|i| {
            truth
                .contact_location
                .is_some_and(|(segment, _)| i <= segment)
        })
        .collect()
}

/// The true shape of a finger. Per segment, `pressure_curvature_per_m` is
/// the curvature the finger would have at this pressure without contact,
/// `resistance_curvature_per_m` its actual curvature, `delta` their
/// difference and `held_back` whether a contact lies on or beyond it.
pub fn finger_shape(stamp: Stamp, truth: &FingerTruth) -> FingerShape {
    let segments = truth
        .free_curvature_per_m
        .iter()
        .zip(&truth.curvature_per_m)
        .zip(held_back(truth))
        .map(|((&free, &actual), held_back)| SegmentState {
            pressure_curvature_per_m: free,
            resistance_curvature_per_m: actual,
            delta_curvature_per_m: free - actual,
            held_back,
        })
        .collect();
    let centreline_m = thin_out(&truth.centreline_m, MAX_CENTRELINE_POINTS);
    FingerShape {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp,
        inputs: Vec::new(),
        quality: Quality::Ok,
        segments,
        tip_m: *truth.centreline_m.last().unwrap_or(&[0.0, 0.0]),
        centreline_m,
    }
}

/// The true contact of a finger: the segments held back, Δκ per segment,
/// and the segment and position of the most distal loaded contact.
pub fn contact_state(stamp: Stamp, truth: &FingerTruth) -> ContactState {
    ContactState {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp,
        inputs: Vec::new(),
        quality: Quality::Ok,
        segments_held_back: held_back(truth),
        delta_curvature_per_m: truth
            .free_curvature_per_m
            .iter()
            .zip(&truth.curvature_per_m)
            .map(|(free, actual)| free - actual)
            .collect(),
        // A finger has at most 16 segments (schema bound).
        contact_segment: truth.contact_location.map(|(s, _)| s as u8),
        contact_position_m: truth.contact_location.map(|(_, p)| p),
    }
}

/// The true grasp: contact per finger, and the size and class of the
/// object in place (`None` between grasps, whether touched or not).
pub fn grasp_state(stamp: Stamp, sample: &GripperSample) -> GraspState {
    let fingers_in_contact: Vec<bool> = sample
        .fingers
        .iter()
        .map(|f| f.contact.iter().any(|&c| c))
        .collect();
    GraspState {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp,
        inputs: Vec::new(),
        quality: Quality::Ok,
        contact: fingers_in_contact.iter().all(|&c| c),
        fingers_in_contact,
        size_m: sample.object.map(|o| o.size_m),
        shape: sample.object.map(|o| ShapeEstimate {
            class: o.shape,
            confidence: 1.0,
        }),
    }
}

/// At most `max` points, keeping the first and the last.
fn thin_out(points: &[[f64; 2]], max: usize) -> Vec<[f64; 2]> {
    if points.len() <= max || max < 2 {
        return points.to_vec();
    }
    (0..max)
        .map(|k| points[k * (points.len() - 1) / (max - 1)])
        .collect()
}
