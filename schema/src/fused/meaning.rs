//! What the geometric fields of the fused messages mean: which point, in
//! which frame.
//!
//! Each text is written once and used twice: as the field's doc comment in
//! this crate (through the crate-private `meaning!` macro) and as the
//! field's description in the JSON Schema the recorder writes (through these
//! constants), so the two cannot drift apart. Fusion and the simulator's
//! ground truth both produce exactly these points.
//!
//! Frames: a joint's *base frame* has its origin at the base-plate centre,
//! z along the unbent joint axis and x toward actuator 1; its *top-plate
//! frame* is that frame carried to the top-plate centre by the joint's pose.
//! A chain's *base frame* is its first joint's base frame. A finger's frame
//! has its base at the origin, heading +y, bending toward +x (finger b's is
//! the mirror image of finger a's).

/// The text of one meaning, as a literal (usable in `#[doc = ...]`).
macro_rules! meaning {
    (joint_position) => {
        "Top-plate centre in the joint's base frame [m]: the end of the \
         joint's backbone arc."
    };
    (joint_rotation) => {
        "Top-plate orientation in the joint's base frame, row-major \
         (`rotation[i][j]` = R_ij): column j is the top plate's axis j, \
         column 2 its normal."
    };
    (wrench_force_z) => {
        "Axial force F_z [N] the actuators exert on the top plate, balancing \
         the external load (MODELS.md eq 21): along the top plate's normal \
         (its z), positive when a load presses the plate toward the base."
    };
    (wrench_torque_x) => {
        "Bending torque T_x [N·m] the actuators exert on the top plate, about \
         the top plate's x axis through its centre (MODELS.md eq 21)."
    };
    (wrench_torque_y) => {
        "Bending torque T_y [N·m] the actuators exert on the top plate, about \
         the top plate's y axis through its centre (MODELS.md eq 21)."
    };
    (chain_joints) => {
        "Each joint's top plate in the chain base frame, base to tip: the \
         point and axes of that joint's `JointPose` (`position_m`, \
         `rotation`), before the plate offset that leads to the next joint's \
         base."
    };
    (chain_tip) => {
        "The tool frame in the chain base frame: the last joint's top plate \
         followed by its plate offset."
    };
    (frame_position) => {
        "Frame origin [m]."
    };
    (frame_rotation) => {
        "Frame orientation, row-major (`rotation[i][j]` = R_ij): column j is \
         the frame's axis j."
    };
    (finger_centreline) => {
        "Centreline points `[x, y]` in the finger's frame [m], base to tip: \
         the line H1 + H0 above the bottom layer (MODELS.md), not the \
         contact surface."
    };
    (finger_tip) => {
        "Fingertip `[x, y]` in the finger's frame [m]: the centreline's end."
    };
    (grasp_size) => {
        "Size of the object in the gripper [m] (circle: diameter; square and \
         triangle: side length). Fusion estimates it from the contact point \
         on each finger (ContactState::contact_position_m, in the palm frame, \
         minus the pad thickness) and the object's class: a circle's diameter \
         from the two points and their surface normals, a square's or \
         triangle's side from the points' separation across the palm; only \
         while every finger touches the object. The simulator's truth has it \
         whenever an object is in place."
    };
    (contact_segment) => {
        "Where the object touches the finger: index of the sensing segment \
         (0 = base) holding the contact point, the most distal held-back \
         segment; `None` when no segment is held back. The simulator's truth \
         is the most distal segment carrying a contact force."
    };
    (contact_position) => {
        "Where the object touches the finger: arc length from the base along \
         the finger's unstretched bottom layer to the contact point [m]; \
         fusion fits it to the pattern of Δκ along the finger (a force at s_c \
         holds every element before s_c back in proportion to its lever arm \
         s_c − s). `None` when no segment is held back. The simulator's truth \
         is the most distal loaded contact point."
    };
}

/// [`JointPose::position_m`](crate::JointPose::position_m).
pub const JOINT_POSITION: &str = meaning!(joint_position);
/// [`JointPose::rotation`](crate::JointPose::rotation).
pub const JOINT_ROTATION: &str = meaning!(joint_rotation);
/// [`JointWrench::force_z_n`](crate::JointWrench::force_z_n).
pub const WRENCH_FORCE_Z: &str = meaning!(wrench_force_z);
/// [`JointWrench::torque_x_nm`](crate::JointWrench::torque_x_nm).
pub const WRENCH_TORQUE_X: &str = meaning!(wrench_torque_x);
/// [`JointWrench::torque_y_nm`](crate::JointWrench::torque_y_nm).
pub const WRENCH_TORQUE_Y: &str = meaning!(wrench_torque_y);
/// [`ChainPose::joints`](crate::ChainPose::joints).
pub const CHAIN_JOINTS: &str = meaning!(chain_joints);
/// [`ChainPose::tip`](crate::ChainPose::tip).
pub const CHAIN_TIP: &str = meaning!(chain_tip);
/// [`JointFrame::position_m`](crate::JointFrame::position_m).
pub const FRAME_POSITION: &str = meaning!(frame_position);
/// [`JointFrame::rotation`](crate::JointFrame::rotation).
pub const FRAME_ROTATION: &str = meaning!(frame_rotation);
/// [`FingerShape::centreline_m`](crate::FingerShape::centreline_m).
pub const FINGER_CENTRELINE: &str = meaning!(finger_centreline);
/// [`FingerShape::tip_m`](crate::FingerShape::tip_m).
pub const FINGER_TIP: &str = meaning!(finger_tip);
/// [`GraspState::size_m`](crate::GraspState::size_m).
pub const GRASP_SIZE: &str = meaning!(grasp_size);
/// [`ContactState::contact_segment`](crate::ContactState::contact_segment).
pub const CONTACT_SEGMENT: &str = meaning!(contact_segment);
/// [`ContactState::contact_position_m`](crate::ContactState::contact_position_m).
pub const CONTACT_POSITION: &str = meaning!(contact_position);
