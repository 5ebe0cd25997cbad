//! Staleness: a silent or misaligned joint re-emits its last outputs as
//! Degraded, never fuses old samples with new ones, and recovers.

use crate::support::*;
use softmesh_fusion::{FusedMessage, FusionEngine};
use softmesh_schema::{FusedKind, JointPose, Quality};

const CHORDS: [f32; 4] = [0.055, 0.050, 0.045, 0.050];
const MOVED: [f32; 4] = [0.050, 0.055, 0.050, 0.045];

/// Feeds only a1..a3 at `t_ns`.
fn feed_three(e: &mut FusionEngine, t_ns: u64, sequence: u64) {
    for (i, &chord) in MOVED.iter().take(3).enumerate() {
        let s = actuator(&format!("j1.a{}", i + 1), t_ns, sequence, 0.0, chord);
        e.ingest_actuator("j1", &format!("a{}", i + 1), &s);
    }
}

/// A joint fused once at T0, then a4 silent while a1..a3 keep streaming at
/// 100 Hz up to `until_ms`; polls every 10 ms. Returns every pose seen.
fn run_with_silent_a4(e: &mut FusionEngine, until_ms: u64) -> Vec<JointPose> {
    feed_set(e, "j1", T0, 1, CHORDS, [0.0; 4]);
    let mut seen = poses(&poll(e, T0), "j1");
    for k in 1..=until_ms / 10 {
        let t = T0 + k * 10 * MS;
        feed_three(e, t, k + 1);
        seen.extend(poses(&poll(e, t), "j1"));
    }
    seen
}

#[test]
fn a_silent_actuator_past_stale_after_degrades_the_joint_without_fusing_old_data() {
    let mut e = engine(ONE_JOINT);
    let seen = run_with_silent_a4(&mut e, 600);
    let first = &seen[0];
    assert_eq!(first.quality, Quality::Ok);
    let degraded: Vec<&JointPose> = seen
        .iter()
        .filter(|p| p.quality == Quality::Degraded)
        .collect();
    assert!(!degraded.is_empty(), "a stale joint is reported");
    assert!(
        seen.iter().skip(1).all(|p| p.quality == Quality::Degraded),
        "no fresh fusion"
    );
    for p in &degraded {
        // The last pose, re-emitted: same data, same inputs, same time.
        assert_eq!(p.position_m, first.position_m);
        assert_eq!(p.inputs, first.inputs);
        assert_eq!(p.stamp.timestamp_ns, first.stamp.timestamp_ns);
        assert!(p.stamp.sequence > first.stamp.sequence);
    }
    // The first Degraded appears in the first poll past stale_after (300 ms).
    let stats = e.stats();
    assert_eq!(stats.fused.stale_transitions, 1);
    assert_eq!(stats.stale_devices.len(), 1);
    assert_eq!(stats.stale_devices[0].silent_sensors, ["a4"]);
    assert!(stats.streams[3].stale && !stats.streams[0].stale);
    // Wrenches are re-emitted too.
    match e.latest("j1", FusedKind::Wrench) {
        Some(FusedMessage::Wrench(w)) => assert_eq!(w.quality, Quality::Degraded),
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_first_degraded_pose_follows_stale_after_and_repeats_at_most_every_100_ms() {
    let mut e = engine(ONE_JOINT);
    feed_set(&mut e, "j1", T0, 1, CHORDS, [0.0; 4]);
    poll(&mut e, T0);
    assert!(
        poses(&poll(&mut e, T0 + 300 * MS), "j1").is_empty(),
        "not yet stale at 300 ms"
    );
    let mut times = Vec::new();
    for ms in (301..=700).step_by(7) {
        if !poses(&poll(&mut e, T0 + ms * MS), "j1").is_empty() {
            times.push(ms);
        }
    }
    assert_eq!(times[0], 301);
    assert!(times.windows(2).all(|w| w[1] - w[0] >= 100), "{times:?}");
    assert!(times.len() >= 3, "{times:?}");
}

#[test]
fn resuming_fresh_sets_returns_quality_to_ok() {
    let mut e = engine(ONE_JOINT);
    run_with_silent_a4(&mut e, 500);
    // a4 comes back at 510 ms alongside the others.
    let t = T0 + 510 * MS;
    feed_set(&mut e, "j1", t, 100, MOVED, [0.0; 4]);
    let out = poll(&mut e, t);
    let fresh = poses(&out, "j1");
    assert_eq!(fresh.len(), 1);
    assert_eq!(fresh[0].quality, Quality::Ok);
    assert_eq!(
        fresh[0].stamp.timestamp_ns, t,
        "fused from the new samples only"
    );
    assert!(fresh[0].inputs.iter().all(|i| i.timestamp_ns == t));
    assert!(e.stats().stale_devices.is_empty());
    // And no Degraded repeats follow while it stays fresh.
    feed_set(&mut e, "j1", t + 10 * MS, 101, MOVED, [0.0; 4]);
    let next = poses(&poll(&mut e, t + 10 * MS), "j1");
    assert!(next.iter().all(|p| p.quality == Quality::Ok));
}

#[test]
fn an_actuator_whose_clock_lags_far_behind_never_fuses_and_the_joint_goes_stale() {
    let mut e = engine(ONE_JOINT);
    feed_set(&mut e, "j1", T0 + 1_000 * MS, 1, CHORDS, [0.0; 4]);
    poll(&mut e, T0 + 1_000 * MS);
    // a4 keeps streaming, but its timestamps are a second behind the others.
    for k in 1..=40u64 {
        let t = T0 + 1_000 * MS + k * 10 * MS;
        feed_three(&mut e, t, k + 1);
        let s = actuator("j1.a4", t - 1_000 * MS, k + 1, 0.0, MOVED[3]);
        e.ingest_actuator("j1", "a4", &s);
        let out = poll(&mut e, t);
        assert!(
            poses(&out, "j1").iter().all(|p| p.quality != Quality::Ok),
            "never fused across skew"
        );
    }
    let stats = e.stats();
    assert_eq!(
        stats.fused.pose - stats.fused.degraded_repeats / 2,
        1,
        "only the first set fused"
    );
    assert!(stats.fused.degraded_repeats > 0);
    assert_eq!(stats.stale_devices.len(), 1);
    // a4 is behind rather than silent: its newest good sample is a second old.
    assert_eq!(stats.stale_devices[0].silent_sensors, ["a4"]);
}

/// The devices degraded as of the last poll, in engine order.
fn stale_device_names(e: &FusionEngine) -> Vec<String> {
    e.stats()
        .stale_devices
        .iter()
        .map(|d| d.device.clone())
        .collect()
}

/// Feeds both fingers of the gripper at `t_ns` (one serial row).
fn feed_row(e: &mut FusionEngine, t_ns: u64, sequence: u64) {
    for side in ["finger_a", "finger_b"] {
        let s = finger(
            &format!("gripper.{side}"),
            t_ns,
            sequence,
            20_000.0,
            finger_resistances(20_000.0, 0.5),
        );
        e.ingest_resistance("gripper", side, &s);
    }
}

#[test]
fn a_silent_serial_board_degrades_both_fingers_and_the_grasp_with_their_true_age() {
    let mut e = engine(GRIPPER);
    for k in 0..10u64 {
        let t = T0 + k * 10 * MS;
        feed_row(&mut e, t, k + 1);
        let out = poll(&mut e, t);
        assert!(out.iter().all(|o| o.message.quality() == Quality::Ok));
    }
    let last = T0 + 90 * MS;
    // The board goes silent; the poll clock runs on.
    let mut degraded_at = Vec::new();
    for ms in (100..=800).step_by(10) {
        let now = last + ms * MS;
        for o in poll(&mut e, now) {
            assert_eq!(o.message.quality(), Quality::Degraded, "{o:?}");
            assert_eq!(o.message.stamp().timestamp_ns, last, "stamp kept: true age");
            degraded_at.push((ms, o.device.clone(), o.message.kind()));
        }
    }
    let first = degraded_at.first().expect("the gripper degrades").0;
    assert_eq!(first, 310, "first poll past stale_after (300 ms)");
    for (device, kind) in [
        ("gripper.finger_a", FusedKind::Shape),
        ("gripper.finger_a", FusedKind::Contact),
        ("gripper.finger_b", FusedKind::Shape),
        ("gripper.finger_b", FusedKind::Contact),
        ("gripper", FusedKind::Grasp),
    ] {
        let times: Vec<u64> = degraded_at
            .iter()
            .filter(|(_, d, k)| d == device && *k == kind)
            .map(|(ms, _, _)| *ms)
            .collect();
        assert_eq!(times.first(), Some(&310), "{device}/{kind:?}: {times:?}");
        assert!(times.windows(2).all(|w| w[1] - w[0] >= 100), "{times:?}");
        // The latest state a query answers is the degraded copy.
        let latest = e.latest(device, kind).expect("latest");
        assert_eq!(latest.quality(), Quality::Degraded, "{device}/{kind:?}");
    }
    let stale = stale_device_names(&e);
    assert_eq!(stale, ["gripper.finger_a", "gripper.finger_b", "gripper"]);
    assert_eq!(e.stats().fused.stale_transitions, 3);
    // The board comes back: everything is fresh again.
    let back = last + 900 * MS;
    feed_row(&mut e, back, 100);
    let out = poll(&mut e, back);
    assert!(!out.is_empty());
    assert!(
        out.iter().all(|o| o.message.quality() == Quality::Ok),
        "{out:?}"
    );
    assert!(e.stats().stale_devices.is_empty());
}

#[test]
fn a_chain_ages_by_the_same_rule_when_one_of_its_joints_goes_silent() {
    let mut e = engine(TWO_JOINT_CHAIN);
    for k in 0..5u64 {
        let t = T0 + k * 10 * MS;
        feed_set(&mut e, "j1", t, k + 1, CHORDS, [0.0; 4]);
        feed_set(&mut e, "j2", t, k + 1, CHORDS, [0.0; 4]);
        poll(&mut e, t);
    }
    let last = T0 + 40 * MS;
    // j2 goes silent, j1 keeps fusing: j1 stays Ok, j2 and the chain degrade.
    let mut chain_repeats = 0;
    for k in 5..60u64 {
        let t = T0 + k * 10 * MS;
        feed_set(&mut e, "j1", t, k + 1, CHORDS, [0.0; 4]);
        for o in poll(&mut e, t) {
            match o.device.as_str() {
                "j1" => assert_eq!(o.message.quality(), Quality::Ok),
                _ => {
                    assert_eq!(o.message.quality(), Quality::Degraded, "{o:?}");
                    assert_eq!(o.message.stamp().timestamp_ns, last);
                    chain_repeats += usize::from(o.message.kind() == FusedKind::Chain);
                }
            }
        }
    }
    assert!(chain_repeats >= 2, "{chain_repeats}");
    let stale = stale_device_names(&e);
    assert_eq!(stale, ["j2", "arm"]);
    let arm = &e.stats().stale_devices[1];
    assert_eq!(arm.silent_sensors, ["j2/a1", "j2/a2", "j2/a3", "j2/a4"]);
}
