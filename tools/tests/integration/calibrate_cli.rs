//! `softmesh calibrate` through the binary on synthetic recordings made
//! from the forward models with known parameters: the fits recover them,
//! the written file parses and round-trips, and a recording without usable
//! data is refused with exit code 2.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use crate::synthetic_features::{describe, softmesh, temp_path};
use softmesh_fusion::calibration_file::{parse_calibration, CalibrationFile};
use softmesh_fusion::model::finger::{centreline_stretch, resistance_ratio_from_stretch};
use softmesh_fusion::model::joint::{
    actuator_load, arc_lengths, plate_position, plate_rotation, JointConfiguration,
};
use softmesh_fusion::model::{ActuatorCalibration, FingerCalibration, JointGeometry};
use softmesh_schema::{
    keys, ActuatorSample, AnyMessage, FingerShape, JointPose, JointWrench, Quality,
    ResistanceSample, SampleStatus, SegmentState, SourceId, Stamp,
};
use softmesh_tools::record::Recorder;

const T0_NS: u64 = 1_700_000_000_000_000_000;
const STEP_NS: u64 = 10_000_000;
const C10_PA: f64 = 150_000.0;
const FINGERS: [(&str, [f64; 3]); 2] = [
    ("finger_a", [2.04, 1.97, 2.02]),
    ("finger_b", [1.955, 2.061, 2.003]),
];
/// Added by the edge to each actuator's range while recording [mm]; the fit
/// finds the correction: true chord − recorded chord.
const OFFSET_ERRORS_MM: [f64; 4] = [1.5, -0.75, 0.25, 2.0];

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
    let path = temp_path(name);
    std::fs::write(&path, recorder.finish().unwrap().0.into_inner()).unwrap();
    path
}

/// Segment resistances at `pressure_pa` in free bending, each segment's
/// bend scaled by `bend_share` (1 free, < 1 held back by contact).
fn resistances(pressure_pa: f64, r0: [f64; 3], bend_share: [f64; 3]) -> Vec<f32> {
    let cal = FingerCalibration {
        c10_pa: C10_PA,
        ..FingerCalibration::default()
    };
    let stretch = centreline_stretch(pressure_pa, &cal).unwrap();
    let h0 = cal.constraint_thickness_m;
    let sensor_share = h0 / (h0 + cal.centreline_offset_m);
    // The bottom layer stretches with pressure; the sensor above it too.
    let bottom = 1.0 + cal.axial_strain_per_pa * pressure_pa;
    (0..3)
        .map(|i| {
            let sensor = bottom + bend_share[i] * (stretch - 1.0) * sensor_share;
            (r0[i] * resistance_ratio_from_stretch(sensor, cal.segments[i].gamma)) as f32
        })
        .collect()
}

fn truth_shape(t_ns: u64, contact: bool) -> AnyMessage {
    let segment = |c| SegmentState {
        pressure_curvature_per_m: 0.0,
        resistance_curvature_per_m: 0.0,
        delta_curvature_per_m: 0.0,
        held_back: c,
    };
    FingerShape {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: stamp("sim", t_ns, 1),
        inputs: vec![],
        quality: Quality::Ok,
        segments: vec![segment(false), segment(false), segment(contact)],
        centreline_m: vec![],
        tip_m: [0.0, 0.1],
    }
    .into()
}

/// Tare at zero pressure, then free bending from 1 to 30 kPa, then grasps (the
/// tip segment held back); with the truth shapes when `with_truth`.
fn finger_messages(with_truth: bool) -> Vec<(String, AnyMessage)> {
    let mut messages = Vec::new();
    let mut step = 0u64;
    let mut add = |pressure_pa: f64, contact: bool| {
        step += 1;
        let t = T0_NS + step * STEP_NS;
        for (finger, r0) in FINGERS {
            let share = if contact { [1.0, 1.0, 0.2] } else { [1.0; 3] };
            let sample = ResistanceSample {
                stamp: stamp(finger, t, step),
                resistances_ohm: resistances(pressure_pa, r0, share),
                pressure_pa: pressure_pa as f32,
                status: SampleStatus::VALID,
            };
            let raw = keys::raw("lab", "gripper", finger).unwrap().into_string();
            messages.push((raw, sample.into()));
            if with_truth {
                let device = format!("gripper.{finger}");
                let truth = keys::truth("lab", &device, "shape").unwrap().into_string();
                messages.push((truth, truth_shape(t, contact)));
            }
        }
    };
    for _ in 0..30 {
        add(0.0, false);
    }
    for k in 4..=120 {
        add(250.0 * f64::from(k), false);
    }
    for k in 0..40 {
        add(20_000.0 + 250.0 * f64::from(k), true);
    }
    messages
}

fn joint_pose(t_ns: u64, c: &JointConfiguration, arcs: &[f64]) -> AnyMessage {
    let r = plate_rotation(c);
    JointPose {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: stamp("sim", t_ns, 1),
        inputs: vec![],
        quality: Quality::Ok,
        length_m: c.length_m,
        curvature_per_m: c.curvature_per_m,
        bend_rad: c.bend_rad,
        direction_rad: c.direction_rad,
        position_m: plate_position(c).into(),
        position_std_m: [0.0; 3],
        rotation: std::array::from_fn(|i| std::array::from_fn(|j| r[(i, j)])),
        arc_lengths_m: arcs.to_vec(),
    }
    .into()
}

/// Joint j1 moving through its workspace: raw actuator samples whose chords
/// are off by [`OFFSET_ERRORS_MM`], the truth pose and the truth wrench
/// from the default stiffness.
fn joint_messages() -> Vec<(String, AnyMessage)> {
    let geometry = JointGeometry::default();
    let actuator = ActuatorCalibration::default();
    let mut messages = Vec::new();
    for step in 0..200u64 {
        let t = T0_NS + step * STEP_NS;
        let s = step as f64 * 0.05;
        let bend = 0.3 * s.sin().abs();
        let c = JointConfiguration {
            length_m: 0.05 + 0.012 * (0.7 * s).sin(),
            curvature_per_m: 0.0,
            bend_rad: bend,
            direction_rad: 0.4 * s,
        };
        let c = JointConfiguration {
            curvature_per_m: bend / c.length_m,
            ..c
        };
        let arcs = arc_lengths(&c, &geometry);
        let mut force = 0.0;
        for (i, &arc) in arcs.iter().enumerate() {
            let pressure = (10_000.0 + 3_000.0 * (s + i as f64).cos()) as f32;
            let chord = softmesh_tools_chord(arc, bend);
            let sample = ActuatorSample {
                stamp: stamp(&format!("j1.a{}", i + 1), t, step),
                pressure_pa: pressure,
                range_m: (chord - OFFSET_ERRORS_MM[i] / 1e3) as f32,
                status: SampleStatus::VALID,
            };
            let raw = keys::raw("lab", "j1", format!("a{}", i + 1)).unwrap();
            messages.push((raw.into_string(), sample.into()));
            force += actuator_load(f64::from(pressure), arc, bend, &actuator)
                .unwrap()
                .force_n;
        }
        let pose = keys::truth("lab", "j1", "pose").unwrap().into_string();
        messages.push((pose, joint_pose(t, &c, &arcs)));
        let wrench = JointWrench {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp: stamp("sim", t, step),
            inputs: vec![],
            quality: Quality::Ok,
            force_z_n: force,
            torque_x_nm: 0.0,
            torque_y_nm: 0.0,
            force_z_std_n: 0.0,
            torque_x_std_nm: 0.0,
            torque_y_std_nm: 0.0,
        };
        let key = keys::truth("lab", "j1", "wrench").unwrap().into_string();
        messages.push((key, wrench.into()));
    }
    messages
}

/// The laser chord of an arc: l·tan β / β.
fn softmesh_tools_chord(arc: f64, bend: f64) -> f64 {
    if bend.abs() < 1e-9 {
        arc
    } else {
        arc * bend.tan() / bend
    }
}

fn calibrate(recording: &Path, name: &str) -> (String, String) {
    let output = temp_path(name);
    let out = softmesh(&[
        "calibrate",
        recording.to_str().unwrap(),
        "--output",
        output.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", describe(&out));
    (
        std::fs::read_to_string(&output).unwrap(),
        String::from_utf8(out.stdout).unwrap(),
    )
}

fn assert_fingers_recovered(text: &str) {
    let cal = parse_calibration(text).unwrap();
    for (finger, r0) in FINGERS {
        let fitted = &cal.finger_sensors[finger];
        for (segment, want) in fitted.iter().zip(r0) {
            let relative = (segment.r0_ohm - want).abs() / want;
            assert!(relative < 1e-6, "{finger}: R0 {} vs {want}", segment.r0_ohm);
        }
    }
    let c10_error = (cal.finger.c10_pa - C10_PA).abs() / C10_PA;
    assert!(c10_error < 0.01, "C10 {} vs {C10_PA}", cal.finger.c10_pa);
    assert_eq!(cal.finger.c01_pa, 0.0);
    let file = CalibrationFile::from_toml_str(text).unwrap();
    let again = CalibrationFile::from_toml_str(&file.to_toml_string().unwrap()).unwrap();
    assert_eq!(again, file);
}

#[test]
fn calibrate_recovers_r0_and_c10_with_truth_shapes() {
    let recording = write_recording("calibrate-truth.mcap", &finger_messages(true));
    let (text, stdout) = calibrate(&recording, "calibration-truth.toml");
    assert_fingers_recovered(&text);
    let file = CalibrationFile::from_toml_str(&text).unwrap();
    assert_eq!(
        file.fitted_from.as_deref(),
        recording.file_name().and_then(|n| n.to_str()),
        "the file names the recording it was fitted from"
    );
    assert!(stdout.contains("truth shape has no contact"), "{stdout}");
    assert!(stdout.contains("R²"), "{stdout}");
}

#[test]
fn calibrate_recovers_c10_without_truth_from_small_delta_kappa() {
    let recording = write_recording("calibrate-no-truth.mcap", &finger_messages(false));
    let (text, stdout) = calibrate(&recording, "calibration-no-truth.toml");
    assert_fingers_recovered(&text);
    assert!(
        stdout.contains("|Δκ| is below the contact threshold"),
        "{stdout}"
    );
}

#[test]
fn calibrate_fits_range_offsets_and_stiffness_from_joint_truth() {
    let recording = write_recording("calibrate-joint.mcap", &joint_messages());
    let (text, stdout) = calibrate(&recording, "calibration-joint.toml");
    for (i, want) in OFFSET_ERRORS_MM.iter().enumerate() {
        let line = stdout
            .lines()
            .find(|l| l.starts_with(&format!("range offset j1 a{}:", i + 1)))
            .unwrap_or_else(|| panic!("no offset line for a{}\n{stdout}", i + 1));
        let value: f64 = line.split_whitespace().nth(4).unwrap().parse().unwrap();
        assert!((value - want).abs() < 1e-3, "{line}");
    }
    assert!(stdout.contains("[[can.board]]"), "{stdout}");
    let cal = parse_calibration(&text).unwrap();
    let want = ActuatorCalibration::default().stiffness_n_per_mm;
    for (got, want) in cal.actuator.stiffness_n_per_mm.iter().zip(want) {
        assert!(
            (got - want).abs() < 1e-3 * want.abs().max(1e-3),
            "{got} vs {want}"
        );
    }
}

#[test]
fn calibrate_keeps_the_base_and_its_sensor_entries() {
    let base = temp_path("calibrate-base.toml");
    std::fs::write(
        &base,
        "[finger]\nlength_m = 0.1\n[[finger.sensor]]\nname = \"finger_a\"\ngamma = [0.9, 0.9, 0.9]\n\
         [gripper]\npalm_gap_m = 0.08\n",
    )
    .unwrap();
    let recording = write_recording("calibrate-base.mcap", &finger_messages(true));
    let output = temp_path("calibration-from-base.toml");
    let out = softmesh(&[
        "calibrate",
        recording.to_str().unwrap(),
        "--output",
        output.to_str().unwrap(),
        "--base",
        base.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", describe(&out));
    let text = std::fs::read_to_string(&output).unwrap();
    let file = CalibrationFile::from_toml_str(&text).unwrap();
    assert_eq!(file.gripper.unwrap().palm_gap_m, Some(0.08));
    let sensors = file.finger.unwrap().sensor;
    let a = sensors.iter().find(|s| s.name == "finger_a").unwrap();
    assert_eq!(a.gamma, Some(vec![0.9; 3]));
    assert!(a.r0_ohm.is_some());
    assert_fingers_recovered(&text);
}

#[test]
fn calibrate_without_usable_data_exits_with_code_2() {
    let messages = vec![(
        keys::truth("lab", "gripper.finger_a", "shape")
            .unwrap()
            .into_string(),
        truth_shape(T0_NS, false),
    )];
    let recording = write_recording("calibrate-empty.mcap", &messages);
    let output = temp_path("calibration-empty.toml");
    let out = softmesh(&[
        "calibrate",
        recording.to_str().unwrap(),
        "--output",
        output.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("nothing to calibrate"), "{stderr}");
    assert!(!output.exists());
    let missing = softmesh(&[
        "calibrate",
        "/no/such.mcap",
        "--output",
        output.to_str().unwrap(),
    ]);
    assert_eq!(missing.status.code(), Some(2), "{}", describe(&missing));
    let no_output = softmesh(&["calibrate", recording.to_str().unwrap()]);
    assert_eq!(no_output.status.code(), Some(2), "{}", describe(&no_output));
}
