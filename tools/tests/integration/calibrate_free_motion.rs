//! `softmesh calibrate` on MCAP recordings of free motion of the simulated
//! joint (built in-process, no mesh, no truth recorded): each actuator's
//! stiffness is fitted from raw samples alone, and two recordings of the
//! same robot with fresh noise agree within 5 %.

use std::path::Path;

use crate::synthetic_features::{softmesh, temp_path};
use softmesh_codec::source::SourceEvent;
use softmesh_fusion::calibration_file::parse_calibration;
use softmesh_schema::{keys, AnyMessage};
use softmesh_sim::{presets, SimOptions, SimRobot};
use softmesh_tools::record::Recorder;

/// Records `duration_s` of the `joint` preset's robot (build seed 7) with
/// no load, run seed `run_seed`: raw actuator samples only.
fn record_free_motion(run_seed: u64, duration_s: f64, path: &Path) {
    let mut scenario = presets::preset("joint").expect("joint preset");
    scenario.seed = 7;
    scenario.run_seed = Some(run_seed);
    scenario.duration_s = Some(duration_s);
    if let Some(m) = scenario.manipulator.as_mut() {
        m.loads.clear();
    }
    let options = SimOptions { start_ns: 0 };
    let mut robot = SimRobot::new(scenario, options).expect("simulated joint");
    let file = std::fs::File::create(path).expect("create the recording");
    let mut recorder = Recorder::new(file).expect("start the recording");
    let mut events = Vec::new();
    while robot.step(&mut events).expect("simulation step") {
        for event in events.drain(..) {
            if let SourceEvent::Actuator {
                device,
                sensor,
                sample,
            } = event
            {
                let key = keys::raw(keys::DEFAULT_SITE, &device, &sensor).expect("raw key");
                recorder
                    .record(
                        key.as_str(),
                        sample.stamp.timestamp_ns,
                        &AnyMessage::from(sample),
                    )
                    .expect("record a sample");
            }
        }
    }
    recorder.finish().expect("finish the recording");
}

/// The per-actuator stiffness c0 [N/mm] `softmesh calibrate` writes for j1.
fn calibrate(recording: &Path, output: &Path) -> Vec<f64> {
    let out = softmesh(&[
        "calibrate",
        recording.to_str().unwrap(),
        "-o",
        output.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "calibrate failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("j1 per-actuator stiffness from free motion"),
        "{stdout}"
    );
    let text = std::fs::read_to_string(output).expect("calibration written");
    let cal = parse_calibration(&text).expect("the written calibration loads");
    let units = cal
        .joint_actuators
        .get("j1")
        .expect("[[actuator.joint]] j1");
    assert!(units.iter().all(|u| u.stiffness_std_fraction > 0.0));
    units
        .iter()
        .map(|u| u.actuator.stiffness_n_per_mm[0])
        .collect()
}

#[test]
fn calibrate_on_two_free_motion_recordings_of_one_robot_gives_each_actuator_the_same_stiffness() {
    let (a, b) = (temp_path("free-a.mcap"), temp_path("free-b.mcap"));
    record_free_motion(101, 20.0, &a);
    record_free_motion(202, 20.0, &b);
    let ka = calibrate(&a, &temp_path("cal-a.toml"));
    let kb = calibrate(&b, &temp_path("cal-b.toml"));
    assert_eq!(ka.len(), 4);
    for (i, (x, y)) in ka.iter().zip(&kb).enumerate() {
        println!(
            "a{}: {x:.4} vs {y:.4} N/mm ({:+.2} %)",
            i + 1,
            (y - x) / x * 100.0
        );
        assert!(
            (x - y).abs() <= 0.05 * x.max(*y),
            "a{}: {x} vs {y} N/mm",
            i + 1
        );
    }
    // The robot's own spread is seen: not every actuator at the nominal.
    let nominal = 2.7148;
    assert!(
        ka.iter().any(|k| (k - nominal).abs() > 0.02 * nominal),
        "{ka:?}"
    );
}
