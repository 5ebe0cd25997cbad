//! `ChainPose.joints` and `ChainPose.tip` mean the same points in fusion and
//! in the simulator's truth: joint i's top plate (its `JointPose` frame in
//! the chain base frame) and the tool frame after the last plate offset.
//!
//! The simulated manipulator here is ideal (constant curvature, no beam
//! tilt), so its noiseless chords carry the exact configuration and fusion
//! must reproduce the true frames to round-off.

use softmesh_fusion::engine_config::parse_engine_config;
use softmesh_fusion::model::joint::{configuration_from_chords, joint_pose};
use softmesh_fusion::model::{chain_pose, ChainGeometry, ModelCalibration};
use softmesh_fusion::{FusedMessage, FusionEngine};
use softmesh_schema::{
    ActuatorSample, ChainPose, JointFrame, JointPose, SampleStatus, SourceId, Stamp,
};
use softmesh_sim::manipulator::{Manipulator, ManipulatorSample};
use softmesh_sim::scenario::ManipulatorScenario;
use softmesh_sim::{presets, truth};

/// Position agreement [m].
const POSITION_TOLERANCE_M: f64 = 1e-6;
/// Rotation agreement, per matrix element (≈ rad for small differences).
const ROTATION_TOLERANCE: f64 = 1e-6;
/// Sample times [s]: the demo program sweeps both joints and loads them.
const TIMES_S: [f64; 6] = [0.0, 2.3, 5.9, 13.5, 19.0, 27.7];
const T0_NS: u64 = 1_700_000_000_000_000_000;

/// The demo's two-joint manipulator with constant curvature and aligned
/// lasers, so the closed-form model is exact for it.
fn ideal_manipulator() -> ManipulatorScenario {
    let mut manipulator = presets::preset("demo")
        .expect("demo preset")
        .manipulator
        .expect("the demo has a manipulator");
    manipulator.sensors.beam_tilt_rad = 0.0;
    for joint in &mut manipulator.joints {
        joint.bend_nonuniformity = 0.0;
    }
    manipulator
}

/// The fusion calibration of that manipulator.
fn calibration(scenario: &ManipulatorScenario) -> ModelCalibration {
    let mut calibration = ModelCalibration::default();
    calibration.joint.pitch_diameter_m = scenario.joints[0].pitch_diameter_m;
    calibration.chain = ChainGeometry::uniform(scenario.joints.len(), scenario.plate_offset_m);
    calibration
}

/// Samples the ideal manipulator at every time of [`TIMES_S`].
fn samples(scenario: &ManipulatorScenario) -> Vec<ManipulatorSample> {
    let mut manipulator = Manipulator::new(scenario, 11, 12);
    let samples: Vec<ManipulatorSample> = TIMES_S
        .iter()
        .map(|&t| manipulator.sample(t).expect("equilibrium"))
        .collect();
    let widest = samples
        .iter()
        .flat_map(|s| &s.joints)
        .map(|j| j.truth.config.bend_rad())
        .fold(0.0f64, f64::max);
    assert!(widest > 0.1, "the program must bend the joints: {widest}");
    samples
}

fn assert_same_frame(what: &str, estimate: &JointFrame, truth: &JointFrame) {
    for k in 0..3 {
        let d = (estimate.position_m[k] - truth.position_m[k]).abs();
        assert!(
            d <= POSITION_TOLERANCE_M,
            "{what}: position {:?} vs truth {:?}",
            estimate.position_m,
            truth.position_m
        );
        for j in 0..3 {
            let d = (estimate.rotation[k][j] - truth.rotation[k][j]).abs();
            assert!(
                d <= ROTATION_TOLERANCE,
                "{what}: rotation {:?} vs truth {:?}",
                estimate.rotation,
                truth.rotation
            );
        }
    }
}

fn assert_same_chain(at: &str, estimate: &ChainPose, truth: &ChainPose) {
    assert_eq!(estimate.joints.len(), truth.joints.len(), "{at}");
    for (i, (e, t)) in estimate.joints.iter().zip(&truth.joints).enumerate() {
        assert_same_frame(&format!("{at}: joints[{i}]"), e, t);
    }
    assert_same_frame(&format!("{at}: tip"), &estimate.tip, &truth.tip);
}

fn frame(iso: &nalgebra::Isometry3<f64>) -> JointFrame {
    let m = iso.rotation.to_rotation_matrix();
    JointFrame {
        position_m: iso.translation.vector.into(),
        rotation: std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)])),
    }
}

fn stamp(source: &str, t_ns: u64, sequence: u64) -> Stamp {
    Stamp::new(SourceId::new(source).unwrap(), t_ns, sequence)
}

#[test]
fn the_chain_model_on_ideal_chords_gives_the_simulators_true_joint_frames_and_tip() {
    let scenario = ideal_manipulator();
    let calibration = calibration(&scenario);
    for (k, sample) in samples(&scenario).iter().enumerate() {
        let poses: Vec<_> = sample
            .joints
            .iter()
            .map(|j| {
                let (config, _) =
                    configuration_from_chords(&j.truth.laser_distance_m, &calibration.joint)
                        .expect("ideal chords are in range");
                joint_pose(&config)
            })
            .collect();
        let frames = chain_pose(&poses, &calibration.chain).expect("chain");
        let truth = truth::chain_pose(stamp("sim", T0_NS, 0), sample);
        let estimate = ChainPose {
            joints: frames.joints.iter().map(frame).collect(),
            tip: frame(&frames.tip),
            ..truth.clone()
        };
        assert_same_chain(&format!("t = {} s", TIMES_S[k]), &estimate, &truth);
        // joints[i] is the joint's own top plate: joint 1's is its JointPose.
        let first = &sample.joints[0].truth;
        assert_same_frame(
            "joints[0] vs the first joint's JointPose",
            &truth.joints[0],
            &JointFrame {
                position_m: first.position_m,
                rotation: first.rotation,
            },
        );
    }
}

#[test]
fn the_engine_on_the_ideal_simulators_chords_publishes_its_true_joint_and_chain_poses() {
    let scenario = ideal_manipulator();
    let calibration = calibration(&scenario);
    let devices: Vec<&str> = scenario.joints.iter().map(|j| j.device.as_str()).collect();
    // Sample by sample (no filtering): each ideal sample is a different
    // pose a second apart, and the test checks the models' exact answer.
    let mut text = String::from("joint_estimator = \"derivative\"\npressure_lag_s = 0\n");
    for device in &devices {
        text.push_str(&format!("[[joints]]\ndevice = \"{device}\"\n"));
    }
    text.push_str(&format!(
        "[[chains]]\ndevice = \"{}\"\njoints = {devices:?}\n",
        scenario.device
    ));
    let config = parse_engine_config(&text, &calibration).expect("engine config");
    let mut engine = FusionEngine::new(config, calibration).expect("engine");
    let mut checked = 0;
    for (k, sample) in samples(&scenario).iter().enumerate() {
        let t_ns = T0_NS + k as u64 * 1_000_000_000;
        for (device, joint) in devices.iter().zip(&sample.joints) {
            for (i, chord) in joint.truth.laser_distance_m.iter().enumerate() {
                let sensor = format!("a{}", i + 1);
                let reading = ActuatorSample {
                    stamp: stamp(&format!("{device}.{sensor}"), t_ns, k as u64),
                    pressure_pa: joint.truth.chamber_pressure_pa[i] as f32,
                    range_m: *chord as f32,
                    status: SampleStatus::VALID,
                };
                engine.ingest_actuator(device, &sensor, &reading);
            }
        }
        let mut out = Vec::new();
        engine.poll(t_ns, &mut out);
        let chains: Vec<&ChainPose> = out
            .iter()
            .filter(|o| o.device == scenario.device)
            .filter_map(|o| match &o.message {
                FusedMessage::Chain(c) => Some(c),
                _ => None,
            })
            .collect();
        let [estimate] = chains.as_slice() else {
            panic!("one chain pose per complete set, got {chains:?}");
        };
        let truth = truth::chain_pose(stamp("sim", t_ns, 0), sample);
        // The chords travel as f32 (≈ 4 nm at 50 mm): well inside 1 µm.
        assert_same_chain(&format!("t = {} s", TIMES_S[k]), estimate, &truth);
        // Each joint's own pose is its true top plate in its base frame.
        for (device, joint) in devices.iter().zip(&sample.joints) {
            let poses: Vec<&JointPose> = out
                .iter()
                .filter(|o| o.device == *device)
                .filter_map(|o| match &o.message {
                    FusedMessage::Pose(p) => Some(p),
                    _ => None,
                })
                .collect();
            let [pose] = poses.as_slice() else {
                panic!("{device}: one pose per set, got {poses:?}");
            };
            let truth = truth::joint_pose(stamp("sim", t_ns, 0), &joint.truth);
            assert_same_frame(
                &format!("t = {} s: {device} JointPose", TIMES_S[k]),
                &JointFrame {
                    position_m: pose.position_m,
                    rotation: pose.rotation,
                },
                &JointFrame {
                    position_m: truth.position_m,
                    rotation: truth.rotation,
                },
            );
            assert!((pose.length_m - truth.length_m).abs() <= POSITION_TOLERANCE_M);
            assert!((pose.bend_rad - truth.bend_rad).abs() <= ROTATION_TOLERANCE);
        }
        checked += 1;
    }
    assert_eq!(checked, TIMES_S.len());
}
