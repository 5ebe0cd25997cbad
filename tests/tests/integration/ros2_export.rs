//! `softmesh export ros2`: a recording of the simulated robot's live mesh
//! (edge agent, fusion process, `softmesh record`) becomes a rosbag2 bag
//! that the pure-Python rosbags library reads with the standard ROS 2 type
//! definitions; every message decodes and equals the recorded fused
//! message it came from (`tests/reference/check_ros2_bag.py`).

use std::collections::BTreeSet;
use std::time::{Duration, Instant};

use serde_json::Value;
use softmesh_schema::keys::ParsedKey;
use softmesh_schema::KeyExpr;
use softmesh_tests::{
    bin, endpoint, free_port, python, run, spawn_fusion, spawn_sim_edge, temp_file, test_router,
    unique_site,
};
use softmesh_tools::record::read_recording_file;

/// Every fused kind of the demo robot.
const KINDS: [&str; 6] = ["pose", "wrench", "chain", "shape", "contact", "grasp"];

fn fusion_config(site: &str, listen: &str) -> String {
    let devices = softmesh_tests::DEMO_ROBOT_DEVICES;
    format!("[zenoh]\nconnect = [\"{listen}\"]\n[engine]\nsite = \"{site}\"\n{devices}")
}

/// The fused kinds a recording holds.
fn kinds_in(path: &std::path::Path) -> BTreeSet<String> {
    let Ok(readout) = read_recording_file(path) else {
        return BTreeSet::new();
    };
    readout
        .messages
        .iter()
        .filter_map(|m| match KeyExpr::parse(&m.topic) {
            Ok(ParsedKey::Fused { kind, .. }) => Some(kind.as_str().to_owned()),
            _ => None,
        })
        .collect()
}

#[test]
fn an_exported_bag_reads_in_rosbags_with_the_standard_types_and_matches_the_recording() {
    let site = unique_site("ros2bag");
    let port = free_port();
    let _router = test_router(port);
    let _edge = spawn_sim_edge("demo", &site, port);
    let config = temp_file("fusion.toml", &fusion_config(&site, &endpoint(port)));
    let _fusion = spawn_fusion(&config);
    let dir = config.parent().unwrap().to_owned();
    let recording = dir.join("run.mcap");
    let fused = format!("softmesh/{site}/fused/**");
    // Records 4 s at a time until one recording holds every fused kind: a
    // debug-built fusion process needs a few seconds to connect and fuse;
    // only a broken mesh reaches the deadline.
    let deadline = Instant::now() + Duration::from_secs(240);
    loop {
        let out = run(
            &bin("softmesh"),
            &[
                "record",
                "-o",
                recording.to_str().unwrap(),
                "--duration",
                "4",
                "--keys",
                &fused,
                "--site",
                &site,
                "--zenoh-connect",
                &endpoint(port),
            ],
        );
        assert!(
            out.status.success(),
            "softmesh record: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let kinds = kinds_in(&recording);
        if KINDS.iter().all(|k| kinds.contains(*k)) {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "no recording with every fused kind within 240 s: {kinds:?}"
        );
    }
    let bag = dir.join("run_bag");
    let out = run(
        &bin("softmesh"),
        &[
            "export",
            "ros2",
            recording.to_str().unwrap(),
            "-o",
            bag.to_str().unwrap(),
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "softmesh export ros2: {stderr}");
    assert!(stderr.contains("ROS 2 messages"), "{stderr}");
    assert!(bag.join("metadata.yaml").is_file());
    assert!(bag.join("run_bag_0.mcap").is_file());

    let out = python(
        "check_ros2_bag.py",
        &[bag.to_str().unwrap(), recording.to_str().unwrap(), &site],
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "check_ros2_bag.py: {stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: Value = serde_json::from_str(stdout.trim()).unwrap();
    let ns = format!("/softmesh/{site}");
    for topic in [
        format!("{ns}/j1/pose"),
        format!("{ns}/j2/wrench"),
        format!("{ns}/arm/tip"),
        "/tf".to_owned(),
        format!("{ns}/gripper/finger_a/centreline"),
        format!("{ns}/gripper/finger_b/contact"),
        format!("{ns}/gripper/grasp"),
    ] {
        assert!(
            summary["topics"][&topic].as_u64().unwrap_or(0) > 0,
            "{topic} empty: {summary}"
        );
    }
    // Exporting into the same directory again is refused, naming it.
    let again = run(
        &bin("softmesh"),
        &[
            "export",
            "ros2",
            recording.to_str().unwrap(),
            "-o",
            bag.to_str().unwrap(),
        ],
    );
    assert!(!again.status.success());
    assert!(
        String::from_utf8_lossy(&again.stderr).contains("not empty"),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
}
