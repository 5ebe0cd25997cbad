//! `softmesh plot fingers|chain|series` through the binary, on small
//! recordings written with `Recorder`: each writes a real PNG that changes
//! with its input, and bad arguments exit with code 2.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use crate::synthetic_features::{describe, softmesh, temp_path};
use softmesh_fusion::model::finger::{pressure_arc, sample_centreline, PlanarPose};
use softmesh_fusion::model::joint::{plate_position, plate_rotation, JointConfiguration};
use softmesh_fusion::model::FingerCalibration;
use softmesh_schema::{
    keys, AnyMessage, ChainPose, FingerShape, FusedKind, JointFrame, JointPose, Quality,
    SegmentState, SourceId, Stamp,
};
use softmesh_tools::record::Recorder;

const T0_NS: u64 = 1_700_000_000_000_000_000;
const STEP_NS: u64 = 10_000_000;
const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];

fn stamp(source: &str, t_ns: u64, sequence: u64) -> Stamp {
    Stamp::new(SourceId::new(source).unwrap(), t_ns, sequence)
}

fn write_recording(name: &str, messages: &[(String, AnyMessage)]) -> PathBuf {
    let mut recorder = Recorder::new(Cursor::new(Vec::new())).unwrap();
    for (topic, message) in messages {
        recorder
            .record(topic, message.stamp().timestamp_ns, message)
            .unwrap();
    }
    let bytes = recorder.finish().unwrap().0.into_inner();
    let path = temp_path(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

/// A three-segment finger shape at `pressure_pa`, the tip segment held
/// back (in contact) by `held` of its curvature.
fn finger_shape(device: &str, t_ns: u64, pressure_pa: f64, held: f64) -> AnyMessage {
    let cal = FingerCalibration::default();
    let free = pressure_arc(pressure_pa, &cal).unwrap();
    let mut arcs = vec![free; 3];
    arcs[2].curvature_per_m *= 1.0 - held;
    let centreline = sample_centreline(PlanarPose::default(), &arcs, 8);
    let segments = arcs
        .iter()
        .map(|a| SegmentState {
            pressure_curvature_per_m: free.curvature_per_m,
            resistance_curvature_per_m: a.curvature_per_m,
            delta_curvature_per_m: free.curvature_per_m - a.curvature_per_m,
            held_back: a.curvature_per_m < free.curvature_per_m,
        })
        .collect();
    let tip = *centreline.last().unwrap();
    FingerShape {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: stamp(device, t_ns, 1),
        inputs: vec![],
        quality: Quality::Ok,
        segments,
        centreline_m: centreline,
        tip_m: tip,
    }
    .into()
}

fn finger_recording(name: &str, pressure_pa: f64) -> PathBuf {
    let mut messages = Vec::new();
    for step in 0..5u64 {
        let t = T0_NS + step * STEP_NS;
        for device in ["gripper.finger_a", "gripper.finger_b"] {
            let fused = keys::fused("lab", device, FusedKind::Shape).unwrap();
            let truth = keys::truth("lab", device, "shape").unwrap();
            messages.push((
                fused.into_string(),
                finger_shape(device, t, pressure_pa, 0.4),
            ));
            messages.push((
                truth.into_string(),
                finger_shape("sim", t, pressure_pa, 0.3),
            ));
        }
    }
    write_recording(name, &messages)
}

fn config(bend_rad: f64, direction_rad: f64) -> JointConfiguration {
    JointConfiguration {
        length_m: 0.05,
        curvature_per_m: bend_rad / 0.05,
        bend_rad,
        direction_rad,
    }
}

fn joint_pose(source: &str, t_ns: u64, c: JointConfiguration) -> AnyMessage {
    let r = plate_rotation(&c);
    JointPose {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: stamp(source, t_ns, 1),
        inputs: vec![],
        quality: Quality::Ok,
        length_m: c.length_m,
        curvature_per_m: c.curvature_per_m,
        bend_rad: c.bend_rad,
        direction_rad: c.direction_rad,
        position_m: plate_position(&c).into(),
        position_std_m: [0.0; 3],
        rotation: std::array::from_fn(|i| std::array::from_fn(|j| r[(i, j)])),
        arc_lengths_m: vec![0.05; 4],
    }
    .into()
}

fn chain_pose(source: &str, t_ns: u64, bend_rad: f64) -> AnyMessage {
    let first = plate_position(&config(bend_rad, 0.3));
    let frame = |p: [f64; 3]| JointFrame {
        position_m: p,
        rotation: JointFrame::IDENTITY.rotation,
    };
    let second = [2.0 * first.x, 2.0 * first.y, 2.0 * first.z + 0.01];
    ChainPose {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: stamp(source, t_ns, 1),
        inputs: vec![],
        quality: Quality::Ok,
        joints: vec![frame(first.into()), frame(second)],
        tip: frame([second[0], second[1], second[2] + 0.01]),
    }
    .into()
}

/// Joint j1 bending over time (fused and truth) and the chain it belongs to.
fn joint_recording(name: &str, bend_scale: f64) -> PathBuf {
    let mut messages = Vec::new();
    for step in 0..40u64 {
        let t = T0_NS + step * STEP_NS;
        let bend = bend_scale * (step as f64 * 0.1).sin();
        let pose = keys::fused("lab", "j1", FusedKind::Pose)
            .unwrap()
            .into_string();
        let truth = keys::truth("lab", "j1", "pose").unwrap().into_string();
        messages.push((pose, joint_pose("j1", t, config(bend, 0.3))));
        messages.push((truth, joint_pose("sim", t, config(1.05 * bend, 0.3))));
        let chain = keys::fused("lab", "arm", FusedKind::Chain)
            .unwrap()
            .into_string();
        let chain_truth = keys::truth("lab", "arm", "chain").unwrap().into_string();
        messages.push((chain, chain_pose("arm", t, bend)));
        messages.push((chain_truth, chain_pose("sim", t, 1.05 * bend)));
    }
    write_recording(name, &messages)
}

/// Runs softmesh with `args`, expects success, and returns the PNG bytes.
fn plot(args: &[&str], output: &Path) -> Vec<u8> {
    let out = softmesh(args);
    assert!(out.status.success(), "{}", describe(&out));
    let png = std::fs::read(output).unwrap();
    assert_eq!(png[..8], PNG_SIGNATURE, "not a PNG");
    assert!(png.len() > 1024, "PNG of only {} bytes", png.len());
    png
}

fn s(path: &Path) -> &str {
    path.to_str().unwrap()
}

#[test]
fn plot_fingers_writes_a_png_that_follows_the_recording() {
    let (soft, hard) = (
        finger_recording("fingers-10kpa.mcap", 10_000.0),
        finger_recording("fingers-25kpa.mcap", 25_000.0),
    );
    let (a, b) = (temp_path("fingers-a.png"), temp_path("fingers-b.png"));
    let first = plot(
        &[
            "plot",
            "fingers",
            s(&soft),
            "--output",
            s(&a),
            "--at",
            "0.02",
        ],
        &a,
    );
    let second = plot(&["plot", "fingers", s(&hard), "--output", s(&b)], &b);
    assert_ne!(first, second);
}

#[test]
fn plot_chain_draws_the_chain_pose_and_follows_the_recording() {
    let (small, large) = (
        joint_recording("chain-small.mcap", 0.2),
        joint_recording("chain-large.mcap", 0.5),
    );
    let (a, b) = (temp_path("chain-a.png"), temp_path("chain-b.png"));
    let first = plot(
        &[
            "plot",
            "chain",
            s(&small),
            "--output",
            s(&a),
            "--at",
            "0.15",
        ],
        &a,
    );
    let second = plot(
        &[
            "plot",
            "chain",
            s(&large),
            "--output",
            s(&b),
            "--at",
            "0.15",
        ],
        &b,
    );
    assert_ne!(first, second);
}

#[test]
fn plot_chain_falls_back_to_joint_poses() {
    let mut messages = Vec::new();
    for step in 0..3u64 {
        let t = T0_NS + step * STEP_NS;
        let key = keys::fused("lab", "j1", FusedKind::Pose)
            .unwrap()
            .into_string();
        messages.push((key, joint_pose("j1", t, config(0.3, 1.0))));
    }
    let recording = write_recording("joints-only.mcap", &messages);
    let png = temp_path("joints-only.png");
    plot(&["plot", "chain", s(&recording), "--output", s(&png)], &png);
}

#[test]
fn plot_series_draws_a_field_against_its_truth() {
    let (small, large) = (
        joint_recording("series-small.mcap", 0.2),
        joint_recording("series-large.mcap", 0.5),
    );
    let (a, b) = (temp_path("series-a.png"), temp_path("series-b.png"));
    let key = "softmesh/lab/fused/j1/pose";
    let args = |rec: &PathBuf, out: &PathBuf| {
        vec![
            "plot".to_owned(),
            "series".into(),
            s(rec).into(),
            "--key".into(),
            key.into(),
            "--field".into(),
            "position_m[0]".into(),
            "--output".into(),
            s(out).into(),
        ]
    };
    let run = |rec: &PathBuf, out: &PathBuf| {
        let args = args(rec, out);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let out_proc = softmesh(&args);
        assert!(out_proc.status.success(), "{}", describe(&out_proc));
        let stderr = String::from_utf8_lossy(&out_proc.stderr).into_owned();
        assert!(stderr.contains("40 truth points"), "{stderr}");
        plot(&args, out)
    };
    assert_ne!(run(&small, &a), run(&large, &b));
}

#[test]
fn bad_plot_arguments_exit_with_code_2() {
    let recording = joint_recording("bad-args.mcap", 0.2);
    let rec = s(&recording);
    let png = temp_path("bad.png");
    let out = s(&png);
    let missing = temp_path("no-such-recording.mcap");
    let cases: Vec<Vec<&str>> = vec![
        vec!["plot", "fingers", rec, "--output", out],
        vec!["plot", "chain", s(&missing), "--output", out],
        vec!["plot", "chain", rec],
        vec!["plot", "chain", rec, "--output", out, "--at", "soon"],
        vec![
            "plot",
            "series",
            rec,
            "--key",
            "softmesh/lab/fused/**",
            "--field",
            "x",
            "--output",
            out,
        ],
        vec![
            "plot",
            "series",
            rec,
            "--key",
            "softmesh/lab/fused/j9/pose",
            "--field",
            "bend_rad",
            "--output",
            out,
        ],
        vec![
            "plot",
            "series",
            rec,
            "--key",
            "softmesh/lab/fused/j1/pose",
            "--field",
            "position_m[7]",
            "--output",
            out,
        ],
        vec![
            "plot",
            "series",
            rec,
            "--key",
            "softmesh/lab/fused/j1/pose",
            "--field",
            "nope[",
            "--output",
            out,
        ],
        vec![
            "plot",
            "series",
            rec,
            "--key",
            "softmesh/lab/fused/j1/pose",
            "--field",
            "bend_rad",
            "--output",
            "/no/such/dir/z.png",
        ],
    ];
    for args in cases {
        let result = softmesh(&args);
        assert_eq!(
            result.status.code(),
            Some(2),
            "{args:?}\n{}",
            describe(&result)
        );
        assert!(!result.stderr.is_empty(), "{args:?}: no message");
    }
}

#[test]
fn plot_series_skips_and_counts_null_values_of_a_nullable_field_and_labels_its_unit() {
    // Grasps alternate a size with none (fingers not both touching).
    let path = temp_path("series-nullable.mcap");
    std::fs::write(
        &path,
        crate::record_support::record_in_memory(&crate::record_support::every_kind(6)),
    )
    .unwrap();
    let png = temp_path("series-nullable.png");
    let args = [
        "plot",
        "series",
        s(&path),
        "--key",
        "softmesh/lab/fused/gripper/grasp",
        "--field",
        "size_m",
        "--output",
        s(&png),
    ];
    let out = softmesh(&args);
    assert!(out.status.success(), "{}", describe(&out));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(
            "drew 3 points of softmesh/lab/fused/gripper/grasp size_m [mm] (3 null values skipped)"
        ),
        "{stderr}"
    );
    plot(&args, &png);
}

/// Two fingers holding an object of `size_m`: shapes, contacts and grasps.
fn gripper_recording(name: &str, size_m: f64) -> PathBuf {
    use softmesh_schema::{ContactState, GraspState, ShapeClass, ShapeEstimate};
    let mut messages = Vec::new();
    for step in 0..5u64 {
        let t = T0_NS + step * STEP_NS;
        for device in ["gripper.finger_a", "gripper.finger_b"] {
            let fused = keys::fused("lab", device, FusedKind::Shape).unwrap();
            messages.push((fused.into_string(), finger_shape(device, t, 20_000.0, 0.4)));
            let contact = ContactState {
                calibration: softmesh_schema::CalibrationId::NONE,
                stamp: stamp(device, t, 1),
                inputs: vec![],
                quality: Quality::Ok,
                segments_held_back: vec![true, true, false],
                delta_curvature_per_m: vec![1.0, 1.0, 0.0],
                contact_segment: Some(2),
                contact_position_m: Some(0.045),
            };
            let key = keys::fused("lab", device, FusedKind::Contact).unwrap();
            messages.push((key.into_string(), contact.into()));
        }
        let grasp = GraspState {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp: stamp("gripper", t, 1),
            inputs: vec![],
            quality: Quality::Ok,
            contact: true,
            fingers_in_contact: vec![true, true],
            size_m: Some(size_m),
            shape: Some(ShapeEstimate {
                class: ShapeClass::Circle,
                confidence: 0.9,
            }),
        };
        let key = keys::fused("lab", "gripper", FusedKind::Grasp).unwrap();
        messages.push((key.into_string(), grasp.into()));
    }
    write_recording(name, &messages)
}

#[test]
fn plot_fingers_draws_a_gripper_s_two_fingers_as_one_picture_with_its_object() {
    let (small, large) = (
        gripper_recording("gripper-30mm.mcap", 0.030),
        gripper_recording("gripper-50mm.mcap", 0.050),
    );
    let (a, b) = (temp_path("gripper-a.png"), temp_path("gripper-b.png"));
    let draw = |rec: &PathBuf, png: &PathBuf| {
        let args = ["plot", "fingers", s(rec), "--output", s(png)];
        let out = softmesh(&args);
        assert!(out.status.success(), "{}", describe(&out));
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(
            stderr.contains("drew gripper's two fingers with the object"),
            "{stderr}"
        );
        plot(&args, png)
    };
    // The object's size changes the picture.
    assert_ne!(draw(&small, &a), draw(&large, &b));
}
