//! A recording's Foxglove 3D channels against Foxglove's published schemas:
//! `tests/reference/foxglove/check_recording.cjs` (node, with @mcap/core,
//! protobufjs, @foxglove/schemas and ajv from npm) decodes every message of
//! every `foxglove.*` channel with the descriptor the file carries and
//! validates it against Foxglove's JSON Schema of its type.
//!
//! This test FAILS (it does not skip) when node, npm or the install fails.

use std::io::Cursor;
use std::process::Output;

use foxglove::schemas::FrameTransforms;
use foxglove::Encode;
use serde_json::Value;
use softmesh_tests::node::run_foxglove_client;

use crate::record_support::{every_kind, record_in_memory};

fn report(out: &Output) -> String {
    format!(
        "exit {:?}\n--- stdout ---\n{}\n--- stderr ---\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

fn check(bytes: &[u8], name: &str) -> (Output, String) {
    let path = std::env::temp_dir().join(format!("softmesh-{name}-{}.mcap", std::process::id()));
    std::fs::write(&path, bytes).unwrap();
    let out = run_foxglove_client("check_recording.cjs", &[path.to_str().unwrap()]);
    std::fs::remove_file(&path).unwrap();
    let text = report(&out);
    (out, text)
}

fn names(channel: &Value, field: &str) -> Vec<String> {
    let mut names: Vec<String> = channel[field]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn a_recording_s_foxglove_channels_are_valid_against_foxglove_s_published_schemas() {
    let (out, text) = check(&record_in_memory(&every_kind(3)), "foxglove-ok");
    assert!(out.status.success(), "{text}");
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    let channels = summary["channels"].as_array().unwrap();
    let channel = |topic: &str| {
        channels
            .iter()
            .find(|c| c["topic"] == topic)
            .unwrap_or_else(|| panic!("no {topic}\n{text}"))
    };
    let transforms = channel("/softmesh/transforms");
    assert_eq!(transforms["schemaName"], "foxglove.FrameTransforms");
    // Three rounds of a JointPose, a ChainPose and a GraspState (the palm).
    assert_eq!(transforms["messages"], 9, "{text}");
    assert_eq!(
        names(transforms, "frames"),
        [
            "arm",
            "arm/joint1",
            "arm/joint2",
            "arm/tip",
            "gripper",
            "j1/plate"
        ],
        "{text}"
    );
    let scene = channel("/softmesh/scene");
    assert_eq!(scene["schemaName"], "foxglove.SceneUpdate");
    assert_eq!(
        names(scene, "entities"),
        ["finger-left/centreline", "gripper/object", "j1/wrench"],
        "{text}"
    );
}

#[test]
fn the_checker_reports_an_unknown_foxglove_schema_and_a_message_that_does_not_decode() {
    let mut writer = mcap::Writer::new(Cursor::new(Vec::new())).unwrap();
    let published = FrameTransforms::get_schema().unwrap();
    let good = writer
        .add_schema(&published.name, &published.encoding, &published.data)
        .unwrap();
    let unknown = writer
        .add_schema("foxglove.NoSuchType", "protobuf", &published.data)
        .unwrap();
    let broken = writer
        .add_channel(
            good,
            "/softmesh/transforms",
            "protobuf",
            &Default::default(),
        )
        .unwrap();
    writer
        .add_channel(unknown, "/other", "protobuf", &Default::default())
        .unwrap();
    let header = mcap::records::MessageHeader {
        channel_id: broken,
        sequence: 0,
        log_time: 5,
        publish_time: 5,
    };
    // Field 1 (transforms) as length-delimited, claiming more bytes than follow.
    writer
        .write_to_known_channel(&header, &[0x0a, 0x7f, 0x01])
        .unwrap();
    writer.finish().unwrap();
    let bytes = writer.into_inner().into_inner();
    let (out, text) = check(&bytes, "foxglove-bad");
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(
        text.contains("foxglove.NoSuchType: not a schema Foxglove publishes"),
        "{text}"
    );
    assert!(
        text.contains("/softmesh/transforms #0: cannot decode"),
        "{text}"
    );
}
