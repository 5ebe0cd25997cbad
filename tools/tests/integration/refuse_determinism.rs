//! `softmesh refuse` and `softmesh score` on a simulated run recorded with
//! no mesh (the simulator's raw samples and truth, each "received" a fixed
//! 1.5 ms after its stamp): re-fusing is a pure function of the recording,
//! the configuration and the calibration, and the scorer reads any
//! recording with truth.

use crate::refuse_live::quality;
use std::path::{Path, PathBuf};
use std::process::Command;

use softmesh_codec::source::{SourceEvent, TruthMessage};
use softmesh_edge::config::RawSim;
use softmesh_schema::{keys, AnyMessage, FusedKind, Mesh, Quality};
use softmesh_sim::{SimOptions, SimRobot};
use softmesh_tools::record::{read_recording_file, RecordedMessage};

use crate::record_support::record_in_memory;

/// Start of the simulated run [ns since the Unix epoch].
const T0_NS: u64 = 1_700_000_000_000_000_000;
/// The fixed "network" delay from stamp to receive time [ns].
const RECEIVED_AFTER_NS: u64 = 1_500_000;

/// The fusion config of the demo robot on site `refuse`.
fn fusion_toml() -> String {
    format!(
        "[engine]\nsite = \"refuse\"\n{}",
        softmesh_tests::DEMO_ROBOT_DEVICES
    )
}

fn dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("softmesh-refuse-{test}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `seconds` of the demo robot as a recording would hold them.
fn simulated_recording(seconds: f64) -> Vec<(String, u64, AnyMessage)> {
    let mesh = Mesh::new("refuse", None).unwrap();
    let sim = RawSim {
        preset: Some("demo".into()),
        seed: Some(7),
        run_seed: Some(10),
        duration_s: Some(seconds),
        ..RawSim::default()
    };
    let scenario = sim.scenario(Path::new(".")).unwrap();
    let mut robot = SimRobot::new(scenario, SimOptions { start_ns: T0_NS }).unwrap();
    let mut events = Vec::new();
    let mut out = Vec::new();
    while robot.step(&mut events).unwrap() {
        for event in events.drain(..) {
            let (topic, message): (_, AnyMessage) = match event {
                SourceEvent::Actuator {
                    device,
                    sensor,
                    sample,
                } => (keys::raw(&mesh, &device, &sensor), sample.into()),
                SourceEvent::Resistance {
                    device,
                    sensor,
                    sample,
                } => (keys::raw(&mesh, &device, &sensor), sample.into()),
                SourceEvent::Truth(truth) => {
                    let kind = truth.message.kind();
                    let message = match truth.message {
                        TruthMessage::Pose(m) => m.into(),
                        TruthMessage::Wrench(m) => m.into(),
                        TruthMessage::Shape(m) => m.into(),
                        TruthMessage::Contact(m) => m.into(),
                        TruthMessage::Grasp(m) => m.into(),
                        TruthMessage::Chain(m) => m.into(),
                    };
                    (keys::truth(&mesh, &truth.device, kind.as_str()), message)
                }
                _ => continue,
            };
            let message: AnyMessage = message;
            let received = message.stamp().timestamp_ns + RECEIVED_AFTER_NS;
            out.push((topic.unwrap().into_string(), received, message));
        }
    }
    out
}

fn softmesh(args: &[&str]) -> std::process::Output {
    let out = Command::new(env!("CARGO_BIN_EXE_softmesh"))
        .args(args)
        .output()
        .expect("softmesh runs");
    assert!(
        out.status.success(),
        "softmesh {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn refuse(input: &Path, output: &Path, extra: &[&str]) {
    let mut args = vec![
        "refuse",
        input.to_str().unwrap(),
        "-o",
        output.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    softmesh(&args);
}

fn fused_of<'a>(
    messages: &'a [RecordedMessage],
    kind: FusedKind,
) -> impl Iterator<Item = &'a RecordedMessage> + 'a {
    messages
        .iter()
        .filter(move |m| m.topic.contains("/fused/") && m.topic.ends_with(kind.as_str()))
}

#[test]
fn refusing_the_same_recording_twice_gives_byte_identical_files_with_every_output() {
    let dir = dir("twice");
    let input = dir.join("run.mcap");
    let recorded = simulated_recording(6.0);
    std::fs::write(&input, record_in_memory(&recorded)).unwrap();
    let config = dir.join("fusion.toml");
    std::fs::write(&config, fusion_toml()).unwrap();
    let config_arg = config.to_str().unwrap();
    let (first, second) = (dir.join("first.mcap"), dir.join("second.mcap"));
    refuse(&input, &first, &["--config", config_arg]);
    refuse(&input, &second, &["--config", config_arg]);
    let first_bytes = std::fs::read(&first).unwrap();
    assert_eq!(
        first_bytes,
        std::fs::read(&second).unwrap(),
        "two re-fusions of one recording are byte-identical"
    );

    let out = read_recording_file(&first).unwrap();
    assert!(!out.truncated && out.bad == 0);
    for kind in FusedKind::ALL {
        let ok = fused_of(&out.messages, kind)
            .filter(|m| quality(&m.message) == Some(Quality::Ok))
            .count();
        assert!(ok > 10, "the re-fused run has fresh {kind:?} output: {ok}");
    }
    let copied = out
        .messages
        .iter()
        .filter(|m| !m.topic.contains("/fused/"))
        .count();
    assert_eq!(
        copied,
        recorded.len(),
        "raw samples and truth are all copied"
    );

    // Re-fusing the re-fused file replaces its fused messages with the
    // same ones: nothing of the old fusion leaks through.
    let again = dir.join("again.mcap");
    refuse(&first, &again, &["--config", config_arg]);
    assert_eq!(std::fs::read(&again).unwrap(), first_bytes);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn without_a_config_the_recordings_joints_and_gripper_are_fused_and_scored() {
    let dir = dir("infer");
    let input = dir.join("run.mcap");
    std::fs::write(&input, record_in_memory(&simulated_recording(4.0))).unwrap();
    let nominal = dir.join("nominal.mcap");
    refuse(&input, &nominal, &[]);
    let out = read_recording_file(&nominal).unwrap();
    for kind in [FusedKind::Pose, FusedKind::Shape, FusedKind::Grasp] {
        assert!(fused_of(&out.messages, kind).count() > 10, "{kind:?} fused");
    }
    assert_eq!(
        fused_of(&out.messages, FusedKind::Chain).count(),
        0,
        "chains need a config"
    );

    // A wider pitch circle: another calibration, other poses, other score.
    let wide = dir.join("wide.toml");
    std::fs::write(&wide, "[joint]\npitch_diameter_m = 0.07\n").unwrap();
    let widened = dir.join("wide.mcap");
    refuse(&input, &widened, &["--calibration", wide.to_str().unwrap()]);
    let score = |file: &Path| -> serde_json::Value {
        let out = softmesh(&["score", file.to_str().unwrap(), "--json"]);
        serde_json::from_slice(&out.stdout).expect("score --json prints JSON")
    };
    let (a, b) = (score(&nominal), score(&widened));
    let rmse = |v: &serde_json::Value| v["position_rmse_mm"].as_f64().expect("a position RMSE");
    assert!(a["position_samples"].as_u64().unwrap() > 10);
    assert!(
        rmse(&a) < rmse(&b),
        "the simulated robot's pitch circle fits better than a wrong one: {} vs {} mm",
        rmse(&a),
        rmse(&b)
    );
    assert!(a["fingertip_rmse_mm"].as_f64().is_some(), "{a:#}");

    // A recording with no truth cannot be scored: a clear error, exit 2.
    let no_truth = dir.join("no-truth.mcap");
    let raw_only: Vec<_> = simulated_recording(1.0)
        .into_iter()
        .filter(|(topic, _, _)| topic.contains("/raw/"))
        .collect();
    std::fs::write(&no_truth, record_in_memory(&raw_only)).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_softmesh"))
        .args(["score", no_truth.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("0 truth messages"));
    std::fs::remove_dir_all(&dir).unwrap();
}
