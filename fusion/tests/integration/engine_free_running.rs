//! A joint of free-running boards (each sampling at 100 Hz with its own
//! phase): every pose names its inputs and equals the model on the readings
//! brought to its instant.

use crate::support::*;
use softmesh_fusion::model::joint::{configuration_from_chords, joint_pose, joint_wrench};
use softmesh_fusion::model::ModelCalibration;
use softmesh_fusion::{FusedMessage, FusionEngine, Ingest};
use softmesh_schema::{FusedKind, JointPose, Quality};

/// Phases of the four boards [ms]: no half period holds them all.
const PHASES_MS: [u64; 4] = [0, 3, 6, 9];
const CYCLES: u64 = 12;

/// The chord actuator `i` reads at `t_ns` (f32, as sent): a slow ramp.
fn chord_m(i: usize, t_ns: u64) -> f32 {
    let t_s = (t_ns - T0) as f64 * 1e-9;
    (0.045 + 0.003 * i as f64 + 0.02 * t_s) as f32
}

fn pressure_pa(i: usize, t_ns: u64) -> f32 {
    let t_s = (t_ns - T0) as f64 * 1e-9;
    (8_000.0 + 2_000.0 * i as f64 + 50_000.0 * t_s) as f32
}

fn stamp(i: usize, cycle: u64) -> u64 {
    T0 + cycle * 10 * MS + PHASES_MS[i] * MS
}

fn feed(e: &mut FusionEngine) {
    for cycle in 0..CYCLES {
        for i in 0..4 {
            let t = stamp(i, cycle);
            let s = actuator(
                &format!("j1.a{}", i + 1),
                t,
                cycle + 1,
                pressure_pa(i, t),
                chord_m(i, t),
            );
            assert_eq!(
                e.ingest_actuator("j1", &format!("a{}", i + 1), &s),
                Ingest::Accepted
            );
        }
    }
}

/// The reading of actuator `i` at `t_ns` from the samples the pose names:
/// its own sample, or linear between the two named ones.
fn reading_at(pose: &JointPose, i: usize, t_ns: u64, f: fn(usize, u64) -> f32) -> f64 {
    let source = format!("j1.a{}", i + 1);
    let named: Vec<u64> = pose
        .inputs
        .iter()
        .filter(|r| r.source.as_str() == source)
        .map(|r| r.timestamp_ns)
        .collect();
    match named[..] {
        [t] => f64::from(f(i, t)),
        [t0, t1] => {
            let w = (t_ns - t0) as f64 / (t1 - t0) as f64;
            f64::from(f(i, t0)) + w * (f64::from(f(i, t1)) - f64::from(f(i, t0)))
        }
        _ => panic!("actuator {i}: {named:?}"),
    }
}

#[test]
fn free_running_boards_fuse_every_cycle_from_readings_brought_to_its_instant() {
    let mut e = engine(ONE_JOINT_SAMPLE_BY_SAMPLE);
    feed(&mut e);
    let out = poll(&mut e, stamp(3, CYCLES - 1));
    let poses = poses(&out, "j1");
    // Every cycle but the first (no earlier sample of the others; the
    // others' samples of the last cycle all follow its instant).
    let instants: Vec<u64> = poses.iter().map(|p| p.stamp.timestamp_ns).collect();
    let expected: Vec<u64> = (1..CYCLES).map(|c| stamp(0, c)).collect();
    assert_eq!(instants, expected);
    let wrenches = of_kind(&out, "j1", FusedKind::Wrench);
    assert_eq!(wrenches.len(), poses.len());
    let cal = ModelCalibration::default();
    for (pose, wrench) in poses.iter().zip(wrenches) {
        let t = pose.stamp.timestamp_ns;
        assert_eq!(pose.quality, Quality::Ok);
        // One input for the reference, two (older first, one period apart,
        // the nearer within half a period) for each other actuator.
        assert_eq!(pose.inputs.len(), 7, "{:?}", pose.inputs);
        assert_eq!(pose.inputs[0].timestamp_ns, t);
        for pair in pose.inputs[1..].chunks(2) {
            let (b, a) = (pair[0].timestamp_ns, pair[1].timestamp_ns);
            assert_eq!(pair[0].source, pair[1].source);
            assert!(b < t && t < a && a - b == 10 * MS);
            assert!((t - b).min(a - t) <= 5 * MS);
        }
        let sources: Vec<&str> = pose.inputs.iter().map(|r| r.source.as_str()).collect();
        assert_eq!(
            sources,
            ["j1.a1", "j1.a2", "j1.a2", "j1.a3", "j1.a3", "j1.a4", "j1.a4"]
        );
        // The model on the readings brought to the instant...
        let chords: Vec<f64> = (0..4).map(|i| reading_at(pose, i, t, chord_m)).collect();
        let pressures: Vec<f64> = (0..4)
            .map(|i| reading_at(pose, i, t, pressure_pa))
            .collect();
        let (config, arcs) = configuration_from_chords(&chords, &cal.joint).unwrap();
        let iso = joint_pose(&config);
        assert!((pose.length_m - config.length_m).abs() < 1e-12);
        assert!((pose.bend_rad - config.bend_rad).abs() < 1e-12);
        for k in 0..3 {
            assert!((pose.position_m[k] - iso.translation.vector[k]).abs() < 1e-12);
        }
        let m = joint_wrench(&config, &arcs, &pressures, &cal.joint, &cal.actuator).unwrap();
        let FusedMessage::Wrench(w) = wrench else {
            panic!("{wrench:?}")
        };
        assert!((w.force_z_n - m.force_z_n).abs() < 1e-9);
        assert_eq!(w.inputs, pose.inputs);
        // ... which is the chord ramp at the instant, within 0.1 mm.
        for (i, c) in chords.iter().enumerate() {
            assert!((c - f64::from(chord_m(i, t))).abs() < 1e-4, "actuator {i}");
        }
    }
}

#[test]
fn a_lost_sample_of_a_free_running_board_costs_only_the_instants_it_brackets() {
    let mut e = engine(ONE_JOINT);
    for cycle in 0..CYCLES {
        for i in 0..4 {
            if (cycle, i) == (5, 2) {
                continue;
            }
            let t = stamp(i, cycle);
            let s = actuator(&format!("j1.a{}", i + 1), t, cycle + 1, 0.0, chord_m(i, t));
            e.ingest_actuator("j1", &format!("a{}", i + 1), &s);
        }
    }
    let out = poll(&mut e, stamp(3, CYCLES - 1));
    let cycles: Vec<u64> = poses(&out, "j1")
        .iter()
        .map(|p| (p.stamp.timestamp_ns - T0) / (10 * MS))
        .collect();
    // a3's 56 ms sample alone brackets 50 and 60 ms.
    assert_eq!(cycles, [1, 2, 3, 4, 7, 8, 9, 10, 11]);
}
