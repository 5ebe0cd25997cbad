//! Joint fusion: one pose per complete aligned set, equal to the model.

use crate::support::*;
use softmesh_fusion::model::joint::{configuration_from_chords, joint_pose, joint_wrench};
use softmesh_fusion::model::ModelCalibration;
use softmesh_fusion::{FusedMessage, Ingest};
use softmesh_schema::{FusedKind, Quality, SampleStatus};

const CHORDS: [f32; 4] = [0.055, 0.050, 0.045, 0.050];
const PRESSURES: [f32; 4] = [20_000.0, 10_000.0, 5_000.0, 10_000.0];

/// Ingests actuator `i` (0-based) of j1 at `t_ns` with sequence 1.
fn ingest_one(e: &mut softmesh_fusion::FusionEngine, i: usize, t_ns: u64) -> Ingest {
    let s = actuator(&format!("j1.a{}", i + 1), t_ns, 1, 0.0, CHORDS[i]);
    e.ingest_actuator("j1", &format!("a{}", i + 1), &s)
}

#[test]
fn complete_aligned_set_yields_exactly_one_pose_equal_to_the_model() {
    let mut e = engine(ONE_JOINT);
    let verdicts = feed_set(&mut e, "j1", T0, 1, CHORDS, PRESSURES);
    assert!(verdicts.iter().all(|v| *v == Ingest::Accepted));
    let out = poll(&mut e, T0 + MS);
    let poses = poses(&out, "j1");
    assert_eq!(poses.len(), 1, "exactly one pose: {out:#?}");
    let pose = &poses[0];

    let cal = ModelCalibration::default();
    let chords: Vec<f64> = CHORDS.iter().map(|&c| f64::from(c)).collect();
    let (config, arcs) = configuration_from_chords(&chords, &cal.joint).unwrap();
    let iso = joint_pose(&config);
    let r = iso.rotation.to_rotation_matrix();
    assert!((pose.length_m - config.length_m).abs() < 1e-12);
    assert!((pose.curvature_per_m - config.curvature_per_m).abs() < 1e-12);
    assert!((pose.bend_rad - config.bend_rad).abs() < 1e-12);
    assert!((pose.direction_rad - config.direction_rad).abs() < 1e-12);
    for i in 0..3 {
        assert!((pose.position_m[i] - iso.translation.vector[i]).abs() < 1e-12);
        for j in 0..3 {
            assert!(
                (pose.rotation[i][j] - r[(i, j)]).abs() < 1e-12,
                "R[{i}][{j}]"
            );
        }
    }
    for (a, b) in pose.arc_lengths_m.iter().zip(&arcs) {
        assert!((a - b).abs() < 1e-12);
    }
    assert_eq!(pose.quality, Quality::Ok);
    assert_eq!(pose.stamp.source.as_str(), "fusion");
    assert_eq!(pose.stamp.timestamp_ns, T0);
    assert_eq!(pose.stamp.sequence, 1);
    assert_eq!(pose.inputs.len(), 4);
    assert_eq!(pose.inputs[3].source.as_str(), "j1.a4");
    assert_eq!(of_kind(&out, "j1", FusedKind::Wrench).len(), 1);
}

#[test]
fn the_set_is_fused_by_the_sample_that_completes_it_and_sequences_count_up() {
    let mut e = engine(ONE_JOINT);
    for k in 0..3u64 {
        feed_set(&mut e, "j1", T0 + k * 10 * MS, k + 1, CHORDS, PRESSURES);
    }
    let out = poll(&mut e, T0 + 30 * MS);
    let poses = poses(&out, "j1");
    assert_eq!(
        poses.iter().map(|p| p.stamp.sequence).collect::<Vec<_>>(),
        [1, 2, 3]
    );
    assert_eq!(poses[2].stamp.timestamp_ns, T0 + 20 * MS);
    assert_eq!(e.stats().fused.pose, 3);
}

#[test]
fn stamp_carries_the_newest_input_timestamp() {
    let mut e = engine(ONE_JOINT);
    for (i, dt) in [0u64, 2, 4, 1].iter().enumerate() {
        let s = actuator(
            &format!("j1.a{}", i + 1),
            T0 + dt * MS,
            1,
            PRESSURES[i],
            CHORDS[i],
        );
        e.ingest_actuator("j1", &format!("a{}", i + 1), &s);
    }
    let out = poll(&mut e, T0 + 20 * MS);
    assert_eq!(poses(&out, "j1")[0].stamp.timestamp_ns, T0 + 4 * MS);
}

#[test]
fn wrench_with_lag_compensation_off_equals_the_model_on_raw_pressures() {
    let mut e = engine(&format!("pressure_lag_s = 0\n{ONE_JOINT}"));
    feed_set(&mut e, "j1", T0, 1, CHORDS, PRESSURES);
    let out = poll(&mut e, T0);
    let FusedMessage::Wrench(w) = of_kind(&out, "j1", FusedKind::Wrench)[0] else {
        panic!("no wrench");
    };
    let cal = ModelCalibration::default();
    let chords: Vec<f64> = CHORDS.iter().map(|&c| f64::from(c)).collect();
    let pressures: Vec<f64> = PRESSURES.iter().map(|&p| f64::from(p)).collect();
    let (config, arcs) = configuration_from_chords(&chords, &cal.joint).unwrap();
    let m = joint_wrench(&config, &arcs, &pressures, &cal.joint, &cal.actuator).unwrap();
    assert!((w.force_z_n - m.force_z_n).abs() < 1e-9);
    assert!((w.torque_x_nm - m.torque_x_nm).abs() < 1e-12);
    assert!((w.torque_y_nm - m.torque_y_nm).abs() < 1e-12);
}

#[test]
fn rising_pressure_is_compensated_ahead_of_the_raw_reading() {
    let mut lagged = engine(ONE_JOINT);
    let mut raw = engine(&format!("pressure_lag_s = 0\n{ONE_JOINT}"));
    for k in 0..20u64 {
        let p = 1_000.0 * k as f32;
        feed_set(&mut lagged, "j1", T0 + k * 10 * MS, k + 1, CHORDS, [p; 4]);
        feed_set(&mut raw, "j1", T0 + k * 10 * MS, k + 1, CHORDS, [p; 4]);
    }
    let fz = |e: &softmesh_fusion::FusionEngine| match e.latest("j1", FusedKind::Wrench) {
        Some(FusedMessage::Wrench(w)) => w.force_z_n,
        other => panic!("{other:?}"),
    };
    assert!(
        fz(&lagged) > fz(&raw) + 1.0,
        "compensated {} raw {}",
        fz(&lagged),
        fz(&raw)
    );
}

#[test]
fn the_same_sample_ingested_twice_is_used_once() {
    let mut e = engine(ONE_JOINT);
    let first = actuator("j1.a1", T0, 7, 0.0, 0.05);
    assert_eq!(e.ingest_actuator("j1", "a1", &first), Ingest::Accepted);
    assert_eq!(e.ingest_actuator("j1", "a1", &first), Ingest::Duplicate);
    feed_set(&mut e, "j1", T0, 7, CHORDS, PRESSURES);
    let out = poll(&mut e, T0);
    assert_eq!(poses(&out, "j1").len(), 1);
    let a1 = &e.stats().streams[0];
    assert_eq!((a1.sensor.as_str(), a1.good, a1.duplicates), ("a1", 1, 2));
}

#[test]
fn an_out_of_order_sample_is_dropped_and_counted() {
    let mut e = engine(ONE_JOINT);
    feed_set(&mut e, "j1", T0 + 10 * MS, 5, CHORDS, PRESSURES);
    let late = actuator("j1.a2", T0, 4, 0.0, 0.05);
    assert_eq!(e.ingest_actuator("j1", "a2", &late), Ingest::OutOfOrder);
    let stats = e.stats();
    assert_eq!(stats.streams[1].out_of_order, 1);
    assert_eq!(stats.streams[1].good, 1);
    assert_eq!(poses(&poll(&mut e, T0 + 10 * MS), "j1").len(), 1);
}

#[test]
fn skew_beyond_max_skew_never_fuses() {
    let fixed = format!("max_skew_ms = 20\n{ONE_JOINT}");
    let mut e = engine(&fixed);
    for i in 0..3 {
        ingest_one(&mut e, i, T0);
    }
    let s = actuator("j1.a4", T0 + 21 * MS, 1, 0.0, CHORDS[3]);
    assert_eq!(e.ingest_actuator("j1", "a4", &s), Ingest::Accepted);
    assert!(poses(&poll(&mut e, T0 + 21 * MS), "j1").is_empty());
    assert_eq!(e.stats().fused.pose, 0);
    // Within the limit it fuses.
    let mut e = engine(&fixed);
    for i in 0..4 {
        ingest_one(&mut e, i, T0 + i as u64 * 6 * MS);
    }
    assert_eq!(poses(&poll(&mut e, T0 + 20 * MS), "j1").len(), 1);
}

#[test]
fn by_default_a_set_spans_at_most_half_the_measured_period() {
    // Before any period is measured: half the boards' 10 ms cycle.
    for (step_ms, fused) in [(1, 1), (2, 0)] {
        let mut e = engine(ONE_JOINT);
        for i in 0..4 {
            ingest_one(&mut e, i, T0 + i as u64 * step_ms * MS);
        }
        let spread = 3 * step_ms;
        assert_eq!(e.stats().fused.pose, fused, "{spread} ms spread");
    }
    // Streams at 40 ms: sets spanning up to 20 ms fuse, wider ones never.
    let mut e = engine(ONE_JOINT);
    for k in 0..5u64 {
        feed_set(&mut e, "j1", T0 + k * 40 * MS, k + 1, CHORDS, [0.0; 4]);
    }
    assert_eq!(e.stats().fused.pose, 5);
    let t = T0 + 200 * MS;
    for (i, dt) in [0u64, 19, 7, 12].iter().enumerate() {
        let s = actuator(&format!("j1.a{}", i + 1), t + dt * MS, 6, 0.0, CHORDS[i]);
        e.ingest_actuator("j1", &format!("a{}", i + 1), &s);
    }
    assert_eq!(e.stats().fused.pose, 6, "19 ms within half of 40 ms");
    let t = T0 + 240 * MS;
    for (i, dt) in [0u64, 21, 7, 12].iter().enumerate() {
        let s = actuator(&format!("j1.a{}", i + 1), t + dt * MS, 7, 0.0, CHORDS[i]);
        e.ingest_actuator("j1", &format!("a{}", i + 1), &s);
    }
    assert_eq!(e.stats().fused.pose, 6, "21 ms is more than half of 40 ms");
}

#[test]
fn a_flagged_sample_is_counted_and_not_fused() {
    let mut e = engine(ONE_JOINT);
    let mut bad = actuator("j1.a4", T0, 1, 0.0, CHORDS[3]);
    bad.status = SampleStatus::INVALID_RANGE;
    for i in 0..3 {
        ingest_one(&mut e, i, T0);
    }
    assert!(matches!(
        e.ingest_actuator("j1", "a4", &bad),
        Ingest::Invalid(_)
    ));
    assert!(poses(&poll(&mut e, T0 + MS), "j1").is_empty());
    let stats = e.stats();
    assert_eq!(stats.streams[3].bad, 1);
    assert_eq!(stats.stale_devices[0].faulted_sensors, ["a4"]);
}

#[test]
fn absurd_but_finite_values_are_refused_counted_and_degrade_the_joint() {
    for (pressure, chord, what) in [
        (3e38_f32, 0.05_f32, "pressure"),
        (1e7, 0.05, "pressure"),
        (0.0, 1.5, "chord"),
        (0.0, -0.01, "chord"),
    ] {
        let mut e = engine(ONE_JOINT);
        feed_set(&mut e, "j1", T0, 1, CHORDS, PRESSURES);
        poll(&mut e, T0);
        for i in 0..3 {
            ingest_one(&mut e, i, T0 + 10 * MS);
        }
        let s = actuator("j1.a4", T0 + 10 * MS, 2, pressure, chord);
        match e.ingest_actuator("j1", "a4", &s) {
            Ingest::Invalid(reason) => assert!(reason.contains(what), "{reason}"),
            other => panic!("{pressure} Pa, {chord} m: {other:?}"),
        }
        let out = poll(&mut e, T0 + 10 * MS);
        assert!(poses(&out, "j1").is_empty(), "never fused");
        let stats = e.stats();
        assert_eq!((stats.streams[3].bad, stats.streams[3].implausible), (1, 1));
        assert_eq!(stats.stale_devices[0].faulted_sensors, ["a4"]);
        // The next good sample of the same stream fuses again.
        feed_set(&mut e, "j1", T0 + 20 * MS, 3, CHORDS, PRESSURES);
        let out = poll(&mut e, T0 + 20 * MS);
        assert_eq!(poses(&out, "j1")[0].quality, Quality::Ok);
    }
}

#[test]
fn non_finite_samples_are_invalid_not_fused() {
    let mut e = engine(ONE_JOINT);
    let s = actuator("j1.a1", T0, 1, f32::NAN, 0.05);
    assert!(matches!(
        e.ingest_actuator("j1", "a1", &s),
        Ingest::Invalid(_)
    ));
}

#[test]
fn unknown_streams_are_reported_and_counted() {
    let mut e = engine(ONE_JOINT);
    let s = actuator("j9.a1", T0, 1, 0.0, 0.05);
    assert_eq!(e.ingest_actuator("j9", "a1", &s), Ingest::UnknownStream);
    assert_eq!(e.ingest_actuator("j1", "a7", &s), Ingest::UnknownStream);
    let stats = e.stats();
    assert_eq!((stats.inputs, stats.unknown_stream), (2, 2));
}

#[test]
fn a_pose_outside_the_workspace_is_emitted_invalid() {
    let mut e = engine(ONE_JOINT);
    // 45 mm of axial travel beyond the 25 mm workspace.
    feed_set(&mut e, "j1", T0, 1, [0.095; 4], PRESSURES);
    let out = poll(&mut e, T0);
    let poses = poses(&out, "j1");
    assert_eq!(poses.len(), 1);
    assert_eq!(poses[0].quality, Quality::Invalid);
    assert_eq!(e.stats().fused.invalid, 2, "pose and wrench");
}

#[test]
fn a_model_error_emits_nothing_but_is_counted() {
    // A negative chord reaches the model only with a range that admits it.
    let mut e = engine(&format!("chord_range_mm = [-100, 500]\n{ONE_JOINT}"));
    feed_set(&mut e, "j1", T0, 1, [0.05, 0.05, -0.01, 0.05], PRESSURES);
    assert!(poll(&mut e, T0).is_empty());
    assert_eq!(e.stats().fused.model_errors, 1);
}

#[test]
fn outputs_are_handed_out_once() {
    let mut e = engine(ONE_JOINT);
    feed_set(&mut e, "j1", T0, 1, CHORDS, PRESSURES);
    assert_eq!(poll(&mut e, T0).len(), 2);
    assert!(poll(&mut e, T0 + MS).is_empty());
    assert_eq!(e.stats().outputs, 2);
}

#[test]
fn take_outputs_hands_out_a_fused_set_without_the_staleness_sweep() {
    let mut e = engine(ONE_JOINT);
    feed_set(&mut e, "j1", T0, 1, CHORDS, PRESSURES);
    let mut out = Vec::new();
    e.take_outputs(&mut out);
    assert_eq!(poses(&out, "j1").len(), 1, "{out:#?}");
    assert_eq!(of_kind(&out, "j1", FusedKind::Wrench).len(), 1);
    // Handed out once: neither call gives it again.
    let mut again = Vec::new();
    e.take_outputs(&mut again);
    assert!(again.is_empty(), "{again:#?}");
    assert!(poses(&poll(&mut e, T0 + MS), "j1").is_empty());
    // And no sweep ran: a joint silent far beyond stale_after is not yet
    // reported degraded until `poll` runs.
    e.take_outputs(&mut again);
    assert!(again.is_empty());
    let swept = poll(&mut e, T0 + 10 * 1_000 * MS);
    assert!(
        poses(&swept, "j1")
            .iter()
            .all(|p| p.quality == Quality::Degraded)
            && !swept.is_empty(),
        "{swept:#?}"
    );
}
