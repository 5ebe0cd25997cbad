//! Devices added and removed at run time (`FusionEngine::set_devices`):
//! the others are not disturbed.

use crate::support::*;
use proptest::prelude::*;
use softmesh_fusion::engine::DeviceSet;
use softmesh_fusion::engine_config::{ChainDevice, GripperDevice, JointDevice};
use softmesh_fusion::model::ChainGeometry;
use softmesh_fusion::{EngineError, FusedOutput, FusionEngine};
use softmesh_schema::FusedKind;

fn joint(device: &str) -> JointDevice {
    JointDevice {
        device: device.into(),
        actuators: ["a1", "a2", "a3", "a4"].map(String::from).to_vec(),
    }
}

fn arm(joints: &[&str]) -> ChainDevice {
    ChainDevice {
        device: "arm".into(),
        joints: joints.iter().map(|j| (*j).to_owned()).collect(),
        geometry: Some(ChainGeometry::uniform(joints.len(), 0.010)),
    }
}

/// Feeds one cycle of `devices` at `t_ns` and polls just after it.
fn cycle(e: &mut FusionEngine, devices: &[&str], k: u64, chords: [f32; 4]) -> Vec<FusedOutput> {
    let t = T0 + k * 10 * MS;
    for device in devices {
        feed_set(e, device, t, k + 1, chords, [10_000.0; 4]);
    }
    poll(e, t + MS)
}

fn of_device(outputs: &[FusedOutput], device: &str) -> Vec<FusedOutput> {
    outputs
        .iter()
        .filter(|o| o.device == device)
        .cloned()
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// A joint's outputs are the same whether other devices are added
    /// (and removed again) beside it mid-run or never exist.
    #[test]
    fn adding_and_removing_devices_mid_run_does_not_disturb_the_others(
        chords in proptest::collection::vec(
            proptest::array::uniform4(0.045f32..0.055), 4..16),
        add_at in 0usize..8,
        stay in 1usize..8,
    ) {
        let mut alone = engine(ONE_JOINT);
        let mut busy = engine(ONE_JOINT);
        let remove_at = add_at + stay;
        let (mut want, mut got, mut chains) = (Vec::new(), Vec::new(), 0);
        for (k, c) in chords.iter().enumerate() {
            want.extend(of_device(&cycle(&mut alone, &["j1"], k as u64, *c), "j1"));
            if k == add_at {
                busy.add_joint(joint("j2")).unwrap();
                busy.add_chain(arm(&["j1", "j2"])).unwrap();
                busy.add_gripper(GripperDevice {
                    device: "gripper".into(),
                    fingers: ["finger_a".into(), "finger_b".into()],
                }).unwrap();
            }
            if k == remove_at {
                prop_assert!(busy.remove_device("j2"));
                prop_assert!(busy.remove_device("gripper"));
            }
            let devices: &[&str] = if (add_at..remove_at).contains(&k) { &["j1", "j2"] } else { &["j1"] };
            let out = cycle(&mut busy, devices, k as u64, *c);
            chains += of_kind(&out, "arm", FusedKind::Chain).len();
            got.extend(of_device(&out, "j1"));
        }
        prop_assert_eq!(got, want);
        let chained = (add_at..remove_at.min(chords.len())).count();
        prop_assert_eq!(chains, chained, "one chain pose per cycle both joints were fused");
    }
}

#[test]
fn a_joint_kept_through_a_change_keeps_its_half_assembled_set() {
    let mut e = engine(ONE_JOINT);
    let feed = |e: &mut FusionEngine, n: usize| {
        let s = actuator(&format!("j1.a{n}"), T0, 1, 0.0, 0.05);
        e.ingest_actuator("j1", &format!("a{n}"), &s);
    };
    feed(&mut e, 1);
    feed(&mut e, 2);
    e.add_joint(joint("j2")).unwrap();
    feed(&mut e, 3);
    feed(&mut e, 4);
    let out = poll(&mut e, T0 + MS);
    assert_eq!(
        poses(&out, "j1").len(),
        1,
        "the set begun before j2 was added"
    );
    assert_eq!(e.stats().streams.len(), 8);
    assert_eq!(
        e.stats().streams[0].good,
        1,
        "j1/a1 (one sample, before the change) keeps its counters"
    );
}

#[test]
fn a_device_set_breaking_a_rule_is_refused_and_changes_nothing() {
    let mut e = engine(ONE_JOINT);
    let before = e.devices();
    let dup = e.add_joint(joint("j1"));
    assert!(matches!(dup, Err(EngineError::Config(_))), "{dup:?}");
    let mut three = joint("j3");
    three.actuators.pop();
    assert!(
        e.add_joint(three).is_err(),
        "3 actuators, the calibration has 4"
    );
    assert!(e.add_chain(arm(&["j1", "j9"])).is_err(), "an unknown joint");
    let mut short = arm(&["j1"]);
    short.geometry = Some(ChainGeometry::uniform(2, 0.01));
    assert!(
        e.add_chain(short).is_err(),
        "geometry for two joints, one given"
    );
    let long_finger = GripperDevice {
        device: "g".repeat(60),
        fingers: ["finger_a".into(), "finger_b".into()],
    };
    assert!(
        e.add_gripper(long_finger).is_err(),
        "finger outputs over 64 bytes"
    );
    assert_eq!(e.devices(), before);
    // And the engine still fuses j1.
    let out = cycle(&mut e, &["j1"], 0, [0.05; 4]);
    assert_eq!(poses(&out, "j1").len(), 1);
}

#[test]
fn removing_a_joint_removes_its_chains_and_an_unknown_name_nothing() {
    let mut e = engine(TWO_JOINT_CHAIN);
    assert!(!e.remove_device("j9"));
    assert!(e.remove_device("j2"));
    assert_eq!(
        e.devices(),
        DeviceSet {
            joints: vec![joint("j1")],
            ..DeviceSet::default()
        }
    );
    let out = cycle(&mut e, &["j1", "j2"], 0, [0.05; 4]);
    assert!(poses(&out, "j2").is_empty());
    assert_eq!(
        e.stats().unknown_stream,
        4,
        "j2's samples are no stream now"
    );
}
