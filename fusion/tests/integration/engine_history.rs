//! History: bounded, time-keyed, interpolating lookups.

use crate::support::*;
use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use softmesh_fusion::history::{History, HistoryError};
use softmesh_fusion::FusedMessage;
use softmesh_schema::{FusedKind, JointPose, Quality, SourceId, Stamp};

fn pose_at(t_ns: u64, position: [f64; 3], rotation: &Rotation3<f64>, bend: f64) -> FusedMessage {
    let m = rotation.matrix();
    FusedMessage::Pose(JointPose {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: Stamp::new(SourceId::new("fusion").unwrap(), t_ns, t_ns),
        inputs: vec![],
        quality: Quality::Ok,
        length_m: 0.05,
        curvature_per_m: bend / 0.05,
        bend_rad: bend,
        direction_rad: 0.0,
        position_m: position,
        position_std_m: [0.0; 3],
        rotation: std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)])),
        arc_lengths_m: vec![0.05; 4],
    })
}

fn history() -> History {
    History::new("j1", "pose", 10_000 * MS, 1_000)
}

#[test]
fn midway_between_two_poses_is_the_midpoint_position_and_the_slerp_rotation() {
    let mut h = history();
    let ra = Rotation3::from_axis_angle(&Vector3::y_axis(), 0.1);
    let rb = Rotation3::from_axis_angle(&Vector3::x_axis(), 0.5);
    h.record(&pose_at(T0, [0.0, 0.0, 0.05], &ra, 0.1));
    h.record(&pose_at(T0 + 10 * MS, [0.01, 0.002, 0.048], &rb, 0.3));
    let (mid, age) = h.at(T0 + 5 * MS).unwrap();
    let FusedMessage::Pose(p) = mid else { panic!() };
    assert_eq!(age, 5 * MS);
    assert_eq!(p.stamp.timestamp_ns, T0 + 5 * MS);
    for (got, want) in p.position_m.iter().zip([0.005, 0.001, 0.049]) {
        assert!((got - want).abs() < 1e-15);
    }
    assert!((p.bend_rad - 0.2).abs() < 1e-15);
    let expected = UnitQuaternion::from_rotation_matrix(&ra)
        .slerp(&UnitQuaternion::from_rotation_matrix(&rb), 0.5)
        .to_rotation_matrix();
    for i in 0..3 {
        for j in 0..3 {
            assert!((p.rotation[i][j] - expected[(i, j)]).abs() < 1e-12);
        }
    }
    // At a recorded time: exactly that entry, age 0.
    assert_eq!(
        h.at(T0).unwrap(),
        (pose_at(T0, [0.0, 0.0, 0.05], &ra, 0.1), 0)
    );
}

#[test]
fn before_the_oldest_entry_is_an_error_that_says_why() {
    let mut h = history();
    assert!(matches!(h.at(T0), Err(HistoryError::Empty { .. })));
    h.record(&pose_at(T0, [0.0; 3], &Rotation3::identity(), 0.0));
    let err = h.at(T0 - 1).unwrap_err();
    assert_eq!(
        err,
        HistoryError::BeforeOldest {
            device: "j1".into(),
            kind: "pose".into(),
            t_ns: T0 - 1,
            oldest_ns: T0
        }
    );
    assert!(err.to_string().contains("before the oldest"));
}

#[test]
fn after_the_newest_entry_is_the_latest_with_its_age() {
    let mut h = history();
    h.record(&pose_at(T0, [0.0; 3], &Rotation3::identity(), 0.0));
    h.record(&pose_at(
        T0 + 10 * MS,
        [1.0; 3],
        &Rotation3::identity(),
        0.0,
    ));
    let (m, age) = h.at(T0 + 35 * MS).unwrap();
    assert_eq!(Some(m), h.latest());
    assert_eq!(age, 25 * MS);
}

#[test]
fn history_is_bounded_by_its_window_and_its_entry_count() {
    let mut h = History::new("j1", "pose", 100 * MS, 1_000);
    for k in 0..50u64 {
        h.record(&pose_at(
            T0 + k * 10 * MS,
            [0.0; 3],
            &Rotation3::identity(),
            0.0,
        ));
    }
    assert_eq!(h.len(), 11, "entries within 100 ms of the newest");
    assert_eq!(h.oldest_ns(), Some(T0 + 390 * MS));
    let mut h = History::new("j1", "pose", u64::MAX, 8);
    for k in 0..50u64 {
        h.record(&pose_at(T0 + k * MS, [0.0; 3], &Rotation3::identity(), 0.0));
    }
    assert_eq!(h.len(), 8);
}

#[test]
fn every_kept_entry_reads_back_as_recorded_while_old_ones_are_dropped() {
    // A 100 ms window at 1 kHz: the packed ring is refilled many times over.
    let mut h = History::new("j1", "pose", 100 * MS, 1_000);
    let at = |k: u64| {
        let angle = k as f64 * 1e-3;
        pose_at(
            T0 + k * MS,
            [angle, -angle, 0.05],
            &Rotation3::from_euler_angles(angle, 0.0, 0.0),
            angle,
        )
    };
    for k in 0..2_000u64 {
        h.record(&at(k));
    }
    assert_eq!(h.len(), 101);
    for k in 1_899..2_000u64 {
        assert_eq!(h.at(T0 + k * MS).unwrap(), (at(k), 0), "entry {k}");
    }
    assert_eq!(h.latest(), Some(at(1_999)));
    // A late entry and a replaced one read back too.
    h.record(&at(1_950));
    let mut replaced = at(1_999);
    replaced.set_quality(softmesh_schema::Quality::Degraded);
    h.record(&replaced);
    assert_eq!(h.latest(), Some(replaced));
    assert_eq!(h.at(T0 + 1_950 * MS).unwrap(), (at(1_950), 0));
}

#[test]
fn late_entries_are_kept_in_time_order() {
    let mut h = history();
    h.record(&pose_at(
        T0 + 20 * MS,
        [2.0; 3],
        &Rotation3::identity(),
        0.0,
    ));
    h.record(&pose_at(T0, [0.0; 3], &Rotation3::identity(), 0.0));
    let (FusedMessage::Pose(p), _) = h.at(T0 + 10 * MS).unwrap() else {
        panic!()
    };
    assert!((p.position_m[0] - 1.0).abs() < 1e-15);
}

#[test]
fn the_engine_keeps_one_history_per_output() {
    let mut e = engine(ONE_JOINT_SAMPLE_BY_SAMPLE);
    feed_set(&mut e, "j1", T0, 1, [0.05; 4], [0.0; 4]);
    feed_set(&mut e, "j1", T0 + 10 * MS, 2, [0.052; 4], [0.0; 4]);
    poll(&mut e, T0 + 10 * MS);
    let Some(FusedMessage::Pose(latest)) = e.latest("j1", FusedKind::Pose) else {
        panic!()
    };
    assert_eq!(latest.stamp.sequence, 2);
    let (FusedMessage::Pose(mid), _) = e.at("j1", FusedKind::Pose, T0 + 5 * MS).unwrap() else {
        panic!()
    };
    let expect = 0.5 * (f64::from(0.05f32) + f64::from(0.052f32));
    assert!((mid.position_m[2] - expect).abs() < 1e-12);
    assert!(e.latest("j1", FusedKind::Grasp).is_none());
    assert!(matches!(
        e.at("j9", FusedKind::Pose, T0),
        Err(HistoryError::Empty { .. })
    ));
    assert!(matches!(
        e.at("j1", FusedKind::Pose, T0 - 1),
        Err(HistoryError::BeforeOldest { .. })
    ));
}

#[test]
fn at_an_instant_repeated_as_degraded_the_answer_is_what_was_fused_then() {
    let mut h = history();
    for k in 0..3u64 {
        h.record(&pose_at(
            T0 + k * 10 * MS,
            [k as f64; 3],
            &Rotation3::identity(),
            0.0,
        ));
    }
    // The device went degraded: its last output and an earlier one are
    // repeated, stamps unchanged.
    for k in [1u64, 2] {
        let mut repeat = pose_at(T0 + k * 10 * MS, [k as f64; 3], &Rotation3::identity(), 0.0);
        repeat.set_quality(Quality::Degraded);
        h.record(&repeat);
    }
    for k in [1u64, 2] {
        let (m, age) = h.at(T0 + k * 10 * MS).unwrap();
        assert_eq!((m.quality(), age), (Quality::Ok, 0), "at {k}");
    }
    assert_eq!(
        h.latest().map(|m| m.quality()),
        Some(Quality::Degraded),
        "now: degraded"
    );
}
