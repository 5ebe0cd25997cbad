//! An independent reader, the Python `mcap` package
//! (`tests/reference/read_mcap.py`), reads softmesh recordings: every
//! channel with its schema, every message valid against its JSON Schema.
//!
//! This test FAILS (it does not skip) when python3 or the `mcap` package is
//! missing: `pip install -r tests/requirements.txt`.

use std::path::PathBuf;
use std::process::{Command, Output};

use serde_json::Value;
use softmesh_schema::MessageKind;

use crate::record_support::{every_kind, record_in_memory, topic};

fn workspace_root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

fn python3(args: &[&str]) -> Output {
    Command::new(softmesh_tests::python::python3())
        .args(args)
        .current_dir(workspace_root())
        .output()
        .unwrap_or_else(|e| {
            panic!("cannot run python3 ({e}): install Python 3 and `pip install mcap`")
        })
}

fn report(out: &Output) -> String {
    format!(
        "exit {:?}\n--- stdout ---\n{}\n--- stderr ---\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

#[test]
fn mcap_recording_is_read_by_the_python_mcap_package_with_every_channel_schema() {
    let import = python3(&["-c", "import mcap.reader"]);
    assert!(
        import.status.success(),
        "the Python `mcap` package is required: pip install mcap (see tests/requirements.txt)\n{}",
        report(&import)
    );

    const ROUNDS: u64 = 4;
    let path = std::env::temp_dir().join(format!("softmesh-python-{}.mcap", std::process::id()));
    std::fs::write(&path, record_in_memory(&every_kind(ROUNDS))).unwrap();
    let out = python3(&["tests/reference/read_mcap.py", path.to_str().unwrap()]);
    std::fs::remove_file(&path).unwrap();
    let text = report(&out);
    assert!(out.status.success(), "read_mcap.py found problems\n{text}");

    let summary: Value =
        serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(summary["problem_count"], 0, "{text}");
    let total = ROUNDS * MessageKind::ALL.len() as u64;
    let channels = summary["channels"].as_array().unwrap();
    // Beside one JSON channel per key, the two Foxglove 3D channels
    // (protobuf; checked against Foxglove's schemas by the foxglove tests).
    let foxglove: Vec<&Value> = channels
        .iter()
        .filter(|c| c["schema_encoding"] == "protobuf")
        .collect();
    assert_eq!(foxglove.len(), 2, "{text}");
    let foxglove_messages: u64 = foxglove
        .iter()
        .map(|c| c["messages"].as_u64().unwrap())
        .sum();
    assert_eq!(summary["messages"], total + foxglove_messages, "{text}");
    assert_eq!(
        summary["statistics"]["message_count"],
        total + foxglove_messages,
        "{text}"
    );
    assert_eq!(
        summary["statistics"]["schema_count"],
        MessageKind::ALL.len() + 2,
        "{text}"
    );
    assert_eq!(channels.len(), MessageKind::ALL.len() + 2, "{text}");
    for kind in MessageKind::ALL {
        let channel = channels
            .iter()
            .find(|c| c["topic"] == topic(kind))
            .unwrap_or_else(|| panic!("no channel for {kind}\n{text}"));
        assert_eq!(channel["schema_name"], kind.schema_name(), "{text}");
        assert_eq!(channel["schema_encoding"], "jsonschema", "{text}");
        assert_eq!(channel["message_encoding"], "json", "{text}");
        assert_eq!(channel["messages"], ROUNDS, "{text}");
    }
}

#[test]
fn the_python_reader_reports_a_message_that_breaks_its_schema() {
    // The validator must be able to fail: a recording whose JSON Schema
    // demands a field the message lacks is reported, not passed.
    let path =
        std::env::temp_dir().join(format!("softmesh-python-bad-{}.mcap", std::process::id()));
    let mut writer = mcap::Writer::new(std::io::Cursor::new(Vec::new())).unwrap();
    let schema = br#"{"type":"object","required":["stamp","missing_field"],"properties":{}}"#;
    let schema_id = writer
        .add_schema("softmesh.JointPose", "jsonschema", schema)
        .unwrap();
    let channel = writer
        .add_channel(
            schema_id,
            "softmesh/lab/fused/j1/pose",
            "json",
            &Default::default(),
        )
        .unwrap();
    let header = mcap::records::MessageHeader {
        channel_id: channel,
        sequence: 0,
        log_time: 5,
        publish_time: 5,
    };
    writer
        .write_to_known_channel(
            &header,
            br#"{"schema":"softmesh.JointPose","stamp":{"timestamp_ns":5}}"#,
        )
        .unwrap();
    writer.finish().unwrap();
    std::fs::write(&path, writer.into_inner().into_inner()).unwrap();
    let out = python3(&["tests/reference/read_mcap.py", path.to_str().unwrap()]);
    std::fs::remove_file(&path).unwrap();
    let text = report(&out);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(text.contains("missing_field"), "{text}");
}
