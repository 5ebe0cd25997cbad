//! A candump log written by independent tools (cantools encodes frames from
//! the DBC, python-can writes the log) replayed through `softmesh-edge`:
//! every frame arrives as the right sample on the right key in another
//! process, and the fusion process turns the joint trace into the same poses
//! as `softmesh model joint --chords` on the same inputs.

use std::collections::BTreeMap;
use std::time::Duration;

use serde_json::Value;
use softmesh_schema::codec;
use softmesh_schema::{keys, ActuatorSample, FusedKind, JointPose};
use softmesh_tests::{
    bin, endpoint, free_port, python, run, spawn_fusion, temp_file, test_router, unique_site,
    wait_for_remote_subscriber, Proc,
};
use softmesh_transport::{Subscriber, Transport};

struct Log {
    path: std::path::PathBuf,
    expected: Value,
}

fn python_can_log() -> Log {
    let dir = temp_file("placeholder", "").parent().unwrap().to_owned();
    let (log, json) = (dir.join("trace.log"), dir.join("trace.json"));
    let out = python(
        "make_candump.py",
        &[log.to_str().unwrap(), json.to_str().unwrap()],
    );
    assert!(
        out.status.success(),
        "make_candump.py failed (pip install cantools python-can):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let expected = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    Log {
        path: log,
        expected,
    }
}

/// How long the first message of a stream may take: process start-up and
/// Zenoh connection, a second or two here, on a machine many times slower.
const FIRST_MESSAGE: Duration = Duration::from_secs(60);

/// Up to `want` messages: waits up to [`FIRST_MESSAGE`] for the first, then
/// stops after `quiet` without one.
fn collect(
    sub: &mut impl Subscriber,
    want: usize,
    quiet: Duration,
) -> Vec<softmesh_transport::Envelope> {
    let mut got = Vec::new();
    // The first message is awaited for itself (its wait ends when it comes), so
    // a slow start cannot cut the stream short; `quiet` only times gaps in it.
    match sub.recv_timeout(FIRST_MESSAGE).unwrap() {
        Some(e) => got.push(e),
        None => return got,
    }
    let mut idle = Duration::ZERO;
    while got.len() < want && idle < quiet {
        match sub.recv_timeout(Duration::from_millis(100)).unwrap() {
            Some(e) => {
                idle = Duration::ZERO;
                got.push(e);
            }
            None => idle += Duration::from_millis(100),
        }
    }
    got
}

#[test]
fn every_frame_of_a_python_can_log_arrives_as_the_right_sample_on_the_right_key() {
    let log = python_can_log();
    let site = unique_site("candumpraw");
    let port = free_port();
    let observer = test_router(port);
    let mut raw = observer.subscriber(&keys::raw_all(&site).unwrap()).unwrap();
    let mut edge = Proc::spawn(
        "edge",
        &bin("softmesh-edge"),
        &[
            "--replay-candump".into(),
            log.path.display().to_string(),
            "--speed".into(),
            "0".into(),
            "--site".into(),
            site.clone(),
            "--no-iceoryx2".into(),
            "--zenoh-connect".into(),
            endpoint(port),
        ],
    );
    let expected = log.expected["samples"].as_array().unwrap();
    let got = collect(&mut raw, expected.len(), Duration::from_secs(10));
    // The replay ends by itself after its last frame (all of which have
    // arrived by now); 60 s is tens of times the exit of a process here.
    let status = edge
        .wait(Duration::from_secs(60))
        .expect("replay ends by itself");
    assert!(status.success(), "edge exited with {status}");
    assert!(
        edge.log().contains("malformed"),
        "malformed lines are reported:\n{}",
        edge.log()
    );
    assert_eq!(got.len(), expected.len(), "every frame arrives once");
    for (envelope, want) in got.iter().zip(expected) {
        let node = want["node"].as_u64().unwrap();
        let key = keys::raw(
            &site,
            format!("j{}", (node - 1) / 4 + 1),
            format!("a{}", (node - 1) % 4 + 1),
        )
        .unwrap();
        assert_eq!(envelope.key, key.as_str());
        let sample: ActuatorSample = codec::decode(&envelope.payload).unwrap();
        let pressure = want["pressure_kpa"].as_f64().unwrap() * 1e3;
        let range = want["range_mm"].as_f64().unwrap() * 1e-3;
        assert!(
            (f64::from(sample.pressure_pa) - pressure).abs() < 0.01,
            "{sample:?} vs {want}"
        );
        assert!(
            (f64::from(sample.range_m) - range).abs() < 1e-7,
            "{sample:?} vs {want}"
        );
        assert_eq!(
            u64::from(sample.status.bits()),
            want["status"].as_u64().unwrap()
        );
        assert_eq!(
            sample.stamp.timestamp_ns,
            want["timestamp_ns"].as_u64().unwrap()
        );
    }
}

fn fusion_config(site: &str, connect: &str) -> String {
    format!(
        r#"
ingest = "zenoh"
publish_iceoryx2 = false
[zenoh]
connect = ["{connect}"]
[engine]
site = "{site}"
pressure_lag_s = 0.0
# sample by sample: each fused pose is checked against the model of its own readings
joint_estimator = "derivative"
[[engine.joints]]
device = "j1"
"#
    )
}

#[test]
fn a_replayed_joint_trace_gives_the_poses_of_softmesh_model_joint_chords() {
    let log = python_can_log();
    let site = unique_site("candumpfused");
    let port = free_port();
    let observer = test_router(port);
    let mut poses = observer
        .subscriber(&keys::fused(&site, "j1", FusedKind::Pose).unwrap())
        .unwrap();
    let mut raw = observer.subscriber(&keys::raw_all(&site).unwrap()).unwrap();
    let config = temp_file("fusion.toml", &fusion_config(&site, &endpoint(port)));
    let _fusion = spawn_fusion(&config);
    // The edge replays once, at once: it starts only when fusion's raw
    // subscription has reached the router the edge publishes through (the
    // router hands it to the edge when the edge's session opens), not after
    // a guessed delay; 60 s is many times fusion's start-up.
    assert!(
        wait_for_remote_subscriber(
            &observer,
            &keys::raw(&site, "j1", "a1").unwrap(),
            Duration::from_secs(60)
        ),
        "fusion never subscribed to the raw samples"
    );
    let mut edge = Proc::spawn(
        "edge",
        &bin("softmesh-edge"),
        &[
            "--replay-candump".into(),
            log.path.display().to_string(),
            "--speed".into(),
            "1".into(),
            "--site".into(),
            site.clone(),
            "--no-iceoryx2".into(),
            "--zenoh-connect".into(),
            endpoint(port),
        ],
    );
    let got = collect(&mut poses, 100, Duration::from_secs(5));
    // A 1 s trace at speed 1: 60 s is tens of times the replay and exit.
    let _ = edge.wait(Duration::from_secs(60));
    // (source, timestamp) of each published sample → its chord, as fusion
    // received it. Every sample of the log is awaited by count (the first
    // test checks they all arrive), not by a short quiet window.
    let samples = log.expected["samples"].as_array().unwrap().len();
    let mut chords = BTreeMap::new();
    for envelope in collect(&mut raw, samples, Duration::from_secs(10)) {
        let sample: ActuatorSample = codec::decode(&envelope.payload).unwrap();
        chords.insert(
            (
                sample.stamp.source.as_str().to_owned(),
                sample.stamp.timestamp_ns,
            ),
            sample.range_m,
        );
    }
    assert!(
        got.len() >= 50,
        "only {} fused poses from a 1 s trace of 100 cycles",
        got.len()
    );
    let cli = bin("softmesh");
    for envelope in got.iter().step_by(9) {
        let pose: JointPose = codec::decode(&envelope.payload).unwrap();
        let mut inputs = pose.inputs.clone();
        inputs.sort_by_key(|i| i.source.as_str().to_owned());
        let lengths: Vec<String> = inputs
            .iter()
            .map(|i| {
                format!(
                    "{:e}",
                    f64::from(chords[&(i.source.as_str().to_owned(), i.timestamp_ns)])
                )
            })
            .collect();
        let out = run(
            &cli,
            &[
                "model",
                "joint",
                "--chords",
                "--lengths",
                &lengths.join(","),
            ],
        );
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let want: Value = serde_json::from_slice(&out.stdout).unwrap();
        for (i, &p) in pose.position_m.iter().enumerate() {
            let w = want["position_m"][i].as_f64().unwrap();
            assert!(
                (p - w).abs() < 1e-9,
                "position[{i}] {p} vs CLI {w} for chords {lengths:?}"
            );
        }
        for r in 0..3 {
            for c in 0..3 {
                let w = want["rotation"][r][c].as_f64().unwrap();
                assert!((pose.rotation[r][c] - w).abs() < 1e-9);
            }
        }
        assert!((pose.bend_rad - want["bend_rad"].as_f64().unwrap()).abs() < 1e-9);
    }
}
