//! Chains: a chain pose each time every joint has a pose of one cycle.

use crate::support::*;
use softmesh_fusion::{FusedMessage, FusionEngine};
use softmesh_schema::{ChainPose, FusedKind, Quality};

const STRAIGHT: [f32; 4] = [0.05; 4];

fn chains(e: &mut FusionEngine, now: u64) -> Vec<ChainPose> {
    of_kind(&poll(e, now), "arm", FusedKind::Chain)
        .into_iter()
        .map(|m| match m {
            FusedMessage::Chain(c) => c.clone(),
            _ => unreachable!(),
        })
        .collect()
}

#[test]
fn chain_pose_of_two_straight_joints_is_the_lengths_plus_plates_along_z() {
    let mut e = engine(TWO_JOINT_CHAIN);
    feed_set(&mut e, "j1", T0, 1, STRAIGHT, [0.0; 4]);
    feed_set(&mut e, "j2", T0 + MS, 1, STRAIGHT, [0.0; 4]);
    let c = chains(&mut e, T0 + MS);
    assert_eq!(c.len(), 1);
    let c = &c[0];
    let l = f64::from(0.05f32);
    let expect = 2.0 * l + 2.0 * 0.010;
    assert!((c.tip.position_m[2] - expect).abs() < 1e-12, "{:?}", c.tip);
    assert!(c.tip.position_m[0].abs() < 1e-12 && c.tip.position_m[1].abs() < 1e-12);
    // joints[i] is joint i's top plate: before its own plate offset.
    assert!(
        (c.joints[0].position_m[2] - l).abs() < 1e-12,
        "{:?}",
        c.joints
    );
    assert!((c.joints[1].position_m[2] - (2.0 * l + 0.010)).abs() < 1e-12);
    for i in 0..3 {
        for j in 0..3 {
            let id = if i == j { 1.0 } else { 0.0 };
            assert!((c.tip.rotation[i][j] - id).abs() < 1e-12);
        }
    }
    assert_eq!(c.quality, Quality::Ok);
    assert_eq!(c.stamp.timestamp_ns, T0 + MS);
    assert_eq!(c.inputs.len(), 2, "one reference per joint pose");
    assert_eq!(c.inputs[0].source.as_str(), "fusion");
}

#[test]
fn the_chain_waits_until_every_joint_has_a_new_pose() {
    let mut e = engine(TWO_JOINT_CHAIN);
    feed_set(&mut e, "j1", T0, 1, STRAIGHT, [0.0; 4]);
    feed_set(&mut e, "j1", T0 + 10 * MS, 2, STRAIGHT, [0.0; 4]);
    assert!(chains(&mut e, T0 + 10 * MS).is_empty());
    feed_set(&mut e, "j2", T0 + 11 * MS, 1, STRAIGHT, [0.0; 4]);
    let c = chains(&mut e, T0 + 11 * MS);
    assert_eq!(c.len(), 1);
    assert_eq!(c[0].inputs[0].sequence, 2, "the newest pose of j1");
    feed_set(&mut e, "j2", T0 + 21 * MS, 2, STRAIGHT, [0.0; 4]);
    assert!(chains(&mut e, T0 + 21 * MS).is_empty());
}

#[test]
fn the_chain_quality_is_the_worst_of_its_joints() {
    let mut e = engine(TWO_JOINT_CHAIN);
    feed_set(&mut e, "j1", T0, 1, STRAIGHT, [0.0; 4]);
    // j2 far outside the axial workspace: its pose is Invalid.
    feed_set(&mut e, "j2", T0, 1, [0.095; 4], [0.0; 4]);
    let c = chains(&mut e, T0);
    assert_eq!(c[0].quality, Quality::Invalid);
}

#[test]
fn a_chain_whose_length_differs_from_the_calibration_is_refused() {
    use softmesh_fusion::engine_config::{parse_engine_config, EngineConfigError};
    let err = parse_engine_config(
        "[[joints]]\ndevice = \"j1\"\n[[chains]]\ndevice = \"arm\"\njoints = [\"j1\"]\n",
        &softmesh_fusion::model::ModelCalibration::default(),
    )
    .unwrap_err();
    assert!(matches!(err, EngineConfigError::ChainLength { .. }));
}
