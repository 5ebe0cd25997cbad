//! `softmesh classify train` on an MCAP recording of the simulated gripper
//! (built in-process, no mesh), and the trained model put into two fusion
//! engines fed the same recorded finger samples: only the one with the
//! model publishes grasp shapes.

use std::path::Path;

use crate::synthetic_features::{describe, softmesh, stdout_json, temp_path};
use softmesh_codec::source::{SourceEvent, TruthMessage};
use softmesh_fusion::model::ModelCalibration;
use softmesh_fusion::{EngineConfig, FusedMessage, FusionEngine, ShapeClassifier};
use softmesh_schema::{keys, AnyMessage, GraspState, ResistanceSample};
use softmesh_sim::{presets, SimOptions, SimRobot};
use softmesh_tools::record::Recorder;

/// The simulated gripper's raw finger samples and truth, in event order.
struct SimRun {
    fingers: Vec<(String, String, ResistanceSample)>,
    truth: Vec<(String, TruthMessage)>,
}

fn run_simulated_gripper(duration_s: f64) -> SimRun {
    let mut scenario = presets::preset("gripper").expect("gripper preset");
    scenario.duration_s = Some(duration_s);
    let options = SimOptions { start_ns: 0 };
    let mut robot = SimRobot::new(scenario, options).expect("simulated gripper");
    let mut run = SimRun {
        fingers: Vec::new(),
        truth: Vec::new(),
    };
    let mut events = Vec::new();
    while robot.step(&mut events).expect("simulation step") {
        for event in events.drain(..) {
            match event {
                SourceEvent::Resistance {
                    device,
                    sensor,
                    sample,
                } => run.fingers.push((device, sensor, sample)),
                SourceEvent::Truth(truth) => run.truth.push((truth.device, truth.message)),
                _ => {}
            }
        }
    }
    run
}

fn truth_message(message: &TruthMessage) -> AnyMessage {
    match message.clone() {
        TruthMessage::Pose(m) => m.into(),
        TruthMessage::Wrench(m) => m.into(),
        TruthMessage::Shape(m) => m.into(),
        TruthMessage::Contact(m) => m.into(),
        TruthMessage::Grasp(m) => m.into(),
        TruthMessage::Chain(m) => m.into(),
    }
}

/// Writes the run as `softmesh record` would: raw samples and truth on
/// their keys, received at their stamp time.
fn write_recording(run: &SimRun, path: &Path) {
    let site = keys::DEFAULT_SITE;
    let file = std::fs::File::create(path).expect("create the recording");
    let mut recorder = Recorder::new(file).expect("start the recording");
    for (device, sensor, sample) in &run.fingers {
        let key = keys::raw(site, device, sensor).expect("raw key");
        let message = AnyMessage::from(sample.clone());
        recorder
            .record(key.as_str(), sample.stamp.timestamp_ns, &message)
            .expect("record a finger sample");
    }
    for (device, truth) in &run.truth {
        let key = keys::truth(site, device, truth.kind().as_str()).expect("truth key");
        let message = truth_message(truth);
        recorder
            .record(key.as_str(), message.stamp().timestamp_ns, &message)
            .expect("record a truth message");
    }
    recorder.finish().expect("finish the recording");
}

/// Every grasp an engine publishes for the recorded finger samples.
fn fused_grasps(engine: &mut FusionEngine, run: &SimRun) -> Vec<GraspState> {
    let mut out = Vec::new();
    let mut grasps = Vec::new();
    for (device, sensor, sample) in &run.fingers {
        engine.ingest_resistance(device, sensor, sample);
        engine.poll(sample.stamp.timestamp_ns, &mut out);
        grasps.extend(out.drain(..).filter_map(|o| match o.message {
            FusedMessage::Grasp(g) => Some(g),
            _ => None,
        }));
    }
    grasps
}

fn gripper_engine(calibration: &ModelCalibration) -> FusionEngine {
    let config = EngineConfig::from_toml_str("[[grippers]]\ndevice = \"gripper\"\n")
        .expect("engine config")
        .resolve(calibration)
        .expect("resolved engine config");
    FusionEngine::new(config, calibration.clone()).expect("fusion engine")
}

#[test]
fn classify_trains_on_a_recorded_simulated_robot_and_the_model_changes_what_fusion_publishes() {
    let run = run_simulated_gripper(20.0);
    assert!(!run.fingers.is_empty() && !run.truth.is_empty());
    let recording = temp_path("gripper.mcap");
    write_recording(&run, &recording);
    let model_path = temp_path("recorded-knn.json");

    let trained = stdout_json(&softmesh(&[
        "classify",
        "train",
        recording.to_str().unwrap(),
        "--output",
        model_path.to_str().unwrap(),
        "--json",
    ]));
    let cv = &trained["cross_validation"];
    let samples = cv["samples"].as_u64().expect("samples");
    assert!(samples >= 10, "only {samples} labelled grasps\n{trained:#}");
    let accuracy = cv["accuracy"].as_f64().expect("accuracy");
    let (low, high) = (
        cv["wilson_95"]["low"].as_f64().expect("wilson low"),
        cv["wilson_95"]["high"].as_f64().expect("wilson high"),
    );
    assert!(
        (0.0..=1.0).contains(&accuracy)
            && low <= accuracy + 1e-9
            && accuracy <= high + 1e-9
            && high <= 1.0 + 1e-9,
        "accuracy {accuracy}, Wilson [{low}, {high}]"
    );

    let model_json = std::fs::read_to_string(&model_path).expect("the model file");
    let model = ShapeClassifier::from_json(&model_json).expect("a valid model");
    let calibration = ModelCalibration::default();
    let mut without_model = gripper_engine(&calibration);
    let mut with_model = gripper_engine(&calibration);
    with_model.set_classifier(Some(model));

    let plain = fused_grasps(&mut without_model, &run);
    assert!(!plain.is_empty(), "the engine published no grasps");
    assert!(
        plain.iter().all(|g| g.shape.is_none()),
        "a shape without a model"
    );
    let classified = fused_grasps(&mut with_model, &run);
    let both_touch: Vec<&GraspState> = classified
        .iter()
        .filter(|g| g.fingers_in_contact.iter().all(|&c| c) && g.contact)
        .collect();
    assert!(!both_touch.is_empty(), "no grasp where both fingers touch");
    assert!(
        both_touch.iter().all(|g| g.shape.is_some()),
        "{} of {} two-finger grasps without a shape",
        both_touch.iter().filter(|g| g.shape.is_none()).count(),
        both_touch.len()
    );
    assert!(
        classified
            .iter()
            .filter(|g| !g.contact)
            .all(|g| g.shape.is_none()),
        "a shape for a grasp without contact"
    );
}

#[test]
fn classify_train_on_a_recording_without_grasp_truth_exits_2() {
    let mut run = run_simulated_gripper(1.0);
    run.truth.clear();
    let recording = temp_path("no-truth.mcap");
    write_recording(&run, &recording);
    let out = softmesh(&[
        "classify",
        "train",
        recording.to_str().unwrap(),
        "--output",
        temp_path("unused-knn.json").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("no grasp truth"), "{}", describe(&out));
}

#[test]
fn classify_train_on_a_recording_without_finger_samples_exits_2() {
    let mut run = run_simulated_gripper(5.0);
    run.fingers.clear();
    let recording = temp_path("no-fingers.mcap");
    write_recording(&run, &recording);
    let out = softmesh(&[
        "classify",
        "train",
        recording.to_str().unwrap(),
        "--output",
        temp_path("unused-knn-2.json").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("ResistanceSample"), "{}", describe(&out));
}

#[test]
fn exported_features_feed_stats_manova_and_train_the_classifier_as_the_recording_does() {
    let run = run_simulated_gripper(20.0);
    let recording = temp_path("export-gripper.mcap");
    write_recording(&run, &recording);
    let csv = temp_path("export-features.csv");
    let exported = softmesh(&[
        "export",
        "features",
        recording.to_str().unwrap(),
        "-o",
        csv.to_str().unwrap(),
    ]);
    assert!(exported.status.success(), "{}", describe(&exported));
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("a1,a2,a3,b1,b2,b3,label\n"), "{text}");

    let manova = stdout_json(&softmesh(&[
        "stats",
        "manova",
        csv.to_str().unwrap(),
        "--json",
    ]));
    let rows = text.lines().count() as u64 - 1;
    assert_eq!(manova["samples"], rows, "{manova:#}");
    assert_eq!(manova["group_column"], "label", "{manova:#}");
    assert_eq!(manova["features"][5], "b3", "{manova:#}");
    assert_eq!(manova["feature_count"], 6, "{manova:#}");
    assert_eq!(manova["groups"].as_array().unwrap().len(), 3, "{manova:#}");

    // The same samples, to the last bit: the same cross-validation.
    let train = |data: &Path, model: &str| {
        let model = temp_path(model);
        stdout_json(&softmesh(&[
            "classify",
            "train",
            data.to_str().unwrap(),
            "--output",
            model.to_str().unwrap(),
            "--json",
        ]))["cross_validation"]
            .clone()
    };
    let from_recording = train(&recording, "export-knn-rec.json");
    let from_csv = train(&csv, "export-knn-csv.json");
    assert!(from_recording["samples"].as_u64().unwrap() >= 10);
    assert_eq!(from_csv, from_recording);
}
