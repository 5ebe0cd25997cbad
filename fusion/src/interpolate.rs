//! Interpolation between two fused messages of the same kind.
//!
//! Positions and scalars are linear, rotations slerp, curvature vectors
//! elementwise; booleans, classes, counts and input lists come from the
//! nearer message. The result carries the nearer message's stamp with its
//! timestamp set to the requested time, and the worse of the two qualities.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion};
use softmesh_schema::{
    ChainPose, ContactState, FingerShape, GraspState, JointFrame, JointPose, JointWrench,
    SegmentState,
};

use crate::output::{worst_quality, FusedMessage};

/// `a` at time `ta_ns`, `b` at `tb_ns > ta_ns`, interpolated at `t_ns` in between.
pub fn interpolate(
    a: &FusedMessage,
    ta_ns: u64,
    b: &FusedMessage,
    tb_ns: u64,
    t_ns: u64,
) -> FusedMessage {
    let span = tb_ns.saturating_sub(ta_ns).max(1) as f64;
    let s = (t_ns.saturating_sub(ta_ns) as f64 / span).clamp(0.0, 1.0);
    let nearer = if s <= 0.5 { a } else { b };
    let mut out = match (a, b) {
        (FusedMessage::Pose(x), FusedMessage::Pose(y)) => FusedMessage::Pose(pose(x, y, s)),
        (FusedMessage::Wrench(x), FusedMessage::Wrench(y)) => FusedMessage::Wrench(wrench(x, y, s)),
        (FusedMessage::Shape(x), FusedMessage::Shape(y)) => FusedMessage::Shape(shape(x, y, s)),
        (FusedMessage::Contact(x), FusedMessage::Contact(y)) => {
            FusedMessage::Contact(contact(x, y, s))
        }
        (FusedMessage::Grasp(x), FusedMessage::Grasp(y)) => FusedMessage::Grasp(grasp(x, y, s)),
        (FusedMessage::Chain(x), FusedMessage::Chain(y)) => FusedMessage::Chain(chain(x, y, s)),
        _ => nearer.clone(),
    };
    *out.stamp_mut() = nearer.stamp().clone();
    out.stamp_mut().timestamp_ns = t_ns;
    out.set_quality(worst_quality(a.quality(), b.quality()));
    out
}

fn lerp(a: f64, b: f64, s: f64) -> f64 {
    a + (b - a) * s
}

fn lerp3(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    std::array::from_fn(|i| lerp(a[i], b[i], s))
}

/// Elementwise when the lengths agree, else the nearer vector.
fn lerp_vec<T: Clone>(a: &[T], b: &[T], s: f64, mix: impl Fn(&T, &T, f64) -> T) -> Vec<T> {
    if a.len() == b.len() {
        a.iter().zip(b).map(|(x, y)| mix(x, y, s)).collect()
    } else if s <= 0.5 {
        a.to_vec()
    } else {
        b.to_vec()
    }
}

fn pick<T: Clone>(a: &T, b: &T, s: f64) -> T {
    if s <= 0.5 {
        a.clone()
    } else {
        b.clone()
    }
}

/// Angle interpolation along the shorter way round, result in (−π, π].
fn lerp_angle(a: f64, b: f64, s: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let delta = (b - a + PI).rem_euclid(TAU) - PI;
    let v = (a + delta * s + PI).rem_euclid(TAU) - PI;
    if v <= -PI {
        v + TAU
    } else {
        v
    }
}

fn quaternion(rotation: &[[f64; 3]; 3]) -> UnitQuaternion<f64> {
    let m = Matrix3::from_fn(|i, j| rotation[i][j]);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
}

fn row_major(q: &UnitQuaternion<f64>) -> [[f64; 3]; 3] {
    let m = q.to_rotation_matrix();
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

/// Slerp of two row-major rotations; the nearer one if they are opposite.
pub fn slerp_rotation(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3], s: f64) -> [[f64; 3]; 3] {
    let (qa, qb) = (quaternion(a), quaternion(b));
    match qa.try_slerp(&qb, s, 1e-12) {
        Some(q) => row_major(&q),
        None => pick(a, b, s),
    }
}

fn frame(a: &JointFrame, b: &JointFrame, s: f64) -> JointFrame {
    JointFrame {
        position_m: lerp3(a.position_m, b.position_m, s),
        rotation: slerp_rotation(&a.rotation, &b.rotation, s),
    }
}

fn pose(a: &JointPose, b: &JointPose, s: f64) -> JointPose {
    JointPose {
        length_m: lerp(a.length_m, b.length_m, s),
        curvature_per_m: lerp(a.curvature_per_m, b.curvature_per_m, s),
        bend_rad: lerp(a.bend_rad, b.bend_rad, s),
        direction_rad: lerp_angle(a.direction_rad, b.direction_rad, s),
        position_m: lerp3(a.position_m, b.position_m, s),
        position_std_m: lerp3(a.position_std_m, b.position_std_m, s),
        rotation: slerp_rotation(&a.rotation, &b.rotation, s),
        arc_lengths_m: lerp_vec(&a.arc_lengths_m, &b.arc_lengths_m, s, |x, y, s| {
            lerp(*x, *y, s)
        }),
        ..pick(a, b, s)
    }
}

fn wrench(a: &JointWrench, b: &JointWrench, s: f64) -> JointWrench {
    JointWrench {
        force_z_n: lerp(a.force_z_n, b.force_z_n, s),
        torque_x_nm: lerp(a.torque_x_nm, b.torque_x_nm, s),
        torque_y_nm: lerp(a.torque_y_nm, b.torque_y_nm, s),
        force_z_std_n: lerp(a.force_z_std_n, b.force_z_std_n, s),
        torque_x_std_nm: lerp(a.torque_x_std_nm, b.torque_x_std_nm, s),
        torque_y_std_nm: lerp(a.torque_y_std_nm, b.torque_y_std_nm, s),
        ..pick(a, b, s)
    }
}

fn segment(a: &SegmentState, b: &SegmentState, s: f64) -> SegmentState {
    SegmentState {
        pressure_curvature_per_m: lerp(a.pressure_curvature_per_m, b.pressure_curvature_per_m, s),
        resistance_curvature_per_m: lerp(
            a.resistance_curvature_per_m,
            b.resistance_curvature_per_m,
            s,
        ),
        delta_curvature_per_m: lerp(a.delta_curvature_per_m, b.delta_curvature_per_m, s),
        held_back: pick(&a.held_back, &b.held_back, s),
    }
}

fn shape(a: &FingerShape, b: &FingerShape, s: f64) -> FingerShape {
    FingerShape {
        segments: lerp_vec(&a.segments, &b.segments, s, segment),
        centreline_m: lerp_vec(&a.centreline_m, &b.centreline_m, s, |x, y, s| {
            [lerp(x[0], y[0], s), lerp(x[1], y[1], s)]
        }),
        tip_m: [
            lerp(a.tip_m[0], b.tip_m[0], s),
            lerp(a.tip_m[1], b.tip_m[1], s),
        ],
        ..pick(a, b, s)
    }
}

fn contact(a: &ContactState, b: &ContactState, s: f64) -> ContactState {
    let nearer = pick(a, b, s);
    let delta = if a.delta_curvature_per_m.len() == b.delta_curvature_per_m.len() {
        lerp_vec(
            &a.delta_curvature_per_m,
            &b.delta_curvature_per_m,
            s,
            |x, y, s| lerp(*x, *y, s),
        )
    } else {
        nearer.delta_curvature_per_m.clone()
    };
    ContactState {
        delta_curvature_per_m: delta,
        ..nearer
    }
}

fn grasp(a: &GraspState, b: &GraspState, s: f64) -> GraspState {
    let size_m = match (a.size_m, b.size_m) {
        (Some(x), Some(y)) => Some(lerp(x, y, s)),
        _ => pick(&a.size_m, &b.size_m, s),
    };
    GraspState {
        size_m,
        ..pick(a, b, s)
    }
}

fn chain(a: &ChainPose, b: &ChainPose, s: f64) -> ChainPose {
    ChainPose {
        joints: lerp_vec(&a.joints, &b.joints, s, frame),
        tip: frame(&a.tip, &b.tip, s),
        ..pick(a, b, s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_interpolate_the_short_way_round() {
        let a = 170f64.to_radians();
        let b = -170f64.to_radians();
        let mid = lerp_angle(a, b, 0.5);
        assert!((mid.abs() - std::f64::consts::PI).abs() < 1e-12, "{mid}");
        assert!((lerp_angle(0.0, 1.0, 0.25) - 0.25).abs() < 1e-15);
    }

    #[test]
    fn slerp_halfway_to_a_half_turn_is_a_quarter_turn() {
        let id = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let flip = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];
        // The quaternions of a half turn are 90° apart, so slerp is defined:
        // halfway is a quarter turn about x.
        let mid = slerp_rotation(&id, &flip, 0.5);
        assert!(
            mid[1][1].abs() < 1e-12 && (mid[2][1].abs() - 1.0).abs() < 1e-12,
            "{mid:?}"
        );
    }
}
