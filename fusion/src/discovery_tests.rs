use super::*;
use softmesh_schema::{GripperGeometry, JointGeometry, SourceId, Stamp};

fn joint(device: &str, parent: Option<&str>) -> DeviceDescription {
    DeviceDescription {
        stamp: Stamp::new(SourceId::new("edge").unwrap(), 1, 1),
        device: device.into(),
        kind: DescribedKind::Joint,
        sensors: ["a1", "a2", "a3", "a4"].map(String::from).to_vec(),
        joint: Some(JointGeometry {
            pitch_diameter_m: 0.058,
            plate_offset_m: 0.010,
            parent: parent.map(String::from),
            chain: None,
        }),
        gripper: None,
    }
}

fn named_chain(mut description: DeviceDescription, chain: &str) -> DeviceDescription {
    description.joint.as_mut().unwrap().chain = Some(chain.into());
    description
}

fn gripper(device: &str, segments: u8) -> DeviceDescription {
    DeviceDescription {
        stamp: Stamp::new(SourceId::new("edge").unwrap(), 1, 1),
        device: device.into(),
        kind: DescribedKind::Gripper,
        sensors: vec!["finger_a".into(), "finger_b".into()],
        joint: None,
        gripper: Some(GripperGeometry {
            finger_segments: segments,
        }),
    }
}

fn plan(configured: &DeviceSet, described: &[DeviceDescription], extras: Extras) -> DiscoveryPlan {
    plan_devices(configured, described, extras, &ModelCalibration::default())
}

fn chain_names(plan: &DiscoveryPlan) -> Vec<(String, Vec<String>)> {
    plan.devices
        .chains
        .iter()
        .map(|c| (c.device.clone(), c.joints.clone()))
        .collect()
}

#[test]
fn with_no_device_list_every_described_device_is_fused_and_chains_follow_parents() {
    let described = [
        joint("j2", Some("j1")),
        gripper("gripper", 3),
        named_chain(joint("j1", None), "arm"),
        joint("j3", Some("j2")),
    ];
    let plan = plan(&DeviceSet::default(), &described, Extras::Ignore);
    let joints: Vec<&str> = plan
        .devices
        .joints
        .iter()
        .map(|j| j.device.as_str())
        .collect();
    assert_eq!(joints, ["j1", "j2", "j3"]);
    assert_eq!(plan.devices.joints[0].actuators, ["a1", "a2", "a3", "a4"]);
    assert_eq!(plan.devices.grippers[0].fingers, ["finger_a", "finger_b"]);
    assert_eq!(
        chain_names(&plan),
        [(
            "arm".to_owned(),
            vec!["j1".into(), "j2".into(), "j3".into()]
        )]
    );
    let geometry = plan.devices.chains[0].geometry.as_ref().unwrap();
    assert_eq!(geometry.joint_count(), 3);
    assert_eq!(geometry.plate_offsets[2].translation.vector.z, 0.010);
    assert!(plan.refused.is_empty(), "{:?}", plan.refused);
}

#[test]
fn an_unnamed_chain_is_named_after_its_base_and_a_lone_joint_makes_no_chain() {
    let plan = plan(
        &DeviceSet::default(),
        &[joint("b", Some("a")), joint("a", None), joint("solo", None)],
        Extras::Ignore,
    );
    assert_eq!(
        chain_names(&plan),
        [("a-chain".to_owned(), vec!["a".into(), "b".into()])]
    );
}

#[test]
fn a_joint_whose_parent_is_not_described_is_fused_alone() {
    let plan = plan(
        &DeviceSet::default(),
        &[joint("j3", Some("j2"))],
        Extras::Ignore,
    );
    assert_eq!(plan.devices.joints.len(), 1);
    assert!(plan.devices.chains.is_empty());
}

#[test]
fn a_branch_ends_the_chain_at_the_branching_joint_and_is_named() {
    let plan = plan(
        &DeviceSet::default(),
        &[
            joint("j1", None),
            joint("j2", Some("j1")),
            joint("x", Some("j2")),
            joint("y", Some("j2")),
        ],
        Extras::Ignore,
    );
    assert_eq!(
        chain_names(&plan),
        [("j1-chain".to_owned(), vec!["j1".into(), "j2".into()])]
    );
    assert_eq!(plan.refused.len(), 1);
    assert_eq!(plan.refused[0].device, "j2");
    assert!(
        plan.refused[0].reason.contains("x, y"),
        "{:?}",
        plan.refused
    );
    assert_eq!(
        plan.devices.joints.len(),
        4,
        "the branches are fused as joints"
    );
}

#[test]
fn a_parent_cycle_makes_no_chain_and_no_endless_walk() {
    let plan = plan(
        &DeviceSet::default(),
        &[joint("p", Some("q")), joint("q", Some("p"))],
        Extras::Ignore,
    );
    assert_eq!(plan.devices.joints.len(), 2);
    assert!(plan.devices.chains.is_empty());
}

#[test]
fn devices_the_calibration_cannot_fuse_are_refused_with_a_reason() {
    let mut three = joint("j9", None);
    three.sensors.pop();
    let plan = plan(
        &DeviceSet::default(),
        &[three, gripper("g", 5), joint("j1", None)],
        Extras::Ignore,
    );
    let refused: Vec<&str> = plan.refused.iter().map(|r| r.device.as_str()).collect();
    assert_eq!(refused, ["g", "j9"]);
    assert!(
        plan.refused[1].reason.contains("3 actuators"),
        "{:?}",
        plan.refused
    );
    assert_eq!(plan.devices.joints.len(), 1);
    assert!(plan.devices.grippers.is_empty());
}

#[test]
fn a_configured_list_wins_and_extras_are_ignored_unless_added() {
    let configured = DeviceSet {
        joints: vec![JointDevice {
            device: "j1".into(),
            actuators: ["p", "q", "r", "s"].map(String::from).to_vec(),
        }],
        ..DeviceSet::default()
    };
    let described = [joint("j1", None), joint("j2", Some("j1"))];
    let ignored = plan(&configured, &described, Extras::Ignore);
    assert_eq!(ignored.devices, configured);
    let added = plan(&configured, &described, Extras::Add);
    assert_eq!(added.devices.joints.len(), 2);
    assert_eq!(
        added.devices.joints[0].actuators,
        ["p", "q", "r", "s"],
        "the configured j1 as configured"
    );
    assert_eq!(added.devices.joints[1].device, "j2");
    assert!(
        added.devices.chains.is_empty(),
        "j2's parent is configured, not described: no chain is assembled"
    );
}

#[test]
fn a_described_name_that_clashes_with_an_output_name_is_refused() {
    // `g.finger_a` is an output device of gripper g.
    let described = [gripper("g", 3), joint("g.finger_a", None)];
    let plan = plan(&DeviceSet::default(), &described, Extras::Ignore);
    assert_eq!(plan.devices.grippers.len(), 1);
    assert!(plan.devices.joints.is_empty());
    assert_eq!(plan.refused[0].device, "g.finger_a");
}

#[test]
fn the_plan_is_a_set_the_engine_takes() {
    let described = [
        named_chain(joint("j1", None), "arm"),
        joint("j2", Some("j1")),
        joint("j3", Some("j2")),
        gripper("gripper", 3),
    ];
    let plan = plan(&DeviceSet::default(), &described, Extras::Ignore);
    let config = crate::engine_config::EngineConfig::default()
        .resolve(&ModelCalibration::default())
        .unwrap();
    let mut engine = crate::FusionEngine::new(config, ModelCalibration::default()).unwrap();
    engine.set_devices(plan.devices.clone()).unwrap();
    assert_eq!(engine.devices(), plan.devices);
}
