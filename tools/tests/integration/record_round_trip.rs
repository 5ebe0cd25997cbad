//! A recording written by `Recorder` gives back every message of every kind,
//! with its topic and times, and is laid out as Foxglove expects: `json`
//! messages, one `jsonschema` schema per kind, one channel per key.

use std::collections::BTreeSet;

use serde_json::Value;
use softmesh_schema::MessageKind;
use softmesh_tools::record::json_schema::json_schema;
use softmesh_tools::record::{read_recording, read_recording_file, DurableFile, Recorder};

use crate::record_support::{every_kind, message, record_in_memory, T0_NS};

#[test]
fn every_message_kind_round_trips_through_an_mcap_file() {
    let sent = every_kind(3);
    let readout = read_recording(&record_in_memory(&sent)).unwrap();
    assert!(!readout.truncated);
    assert_eq!(readout.bad, 0);
    assert_eq!(readout.messages.len(), sent.len());
    for (got, (topic, received, msg)) in readout.messages.iter().zip(&sent) {
        assert_eq!(&got.topic, topic);
        assert_eq!(got.log_time_ns, *received);
        assert_eq!(got.publish_time_ns, msg.stamp().timestamp_ns);
        assert_eq!(&got.message, msg);
    }
    let kinds: BTreeSet<MessageKind> = readout.messages.iter().map(|m| m.message.kind()).collect();
    assert_eq!(kinds.len(), MessageKind::ALL.len());
}

#[test]
fn a_recording_written_to_disk_through_durable_file_reads_back() {
    let path = std::env::temp_dir().join(format!("softmesh-record-{}.mcap", std::process::id()));
    let sent = every_kind(2);
    let mut recorder = Recorder::new(DurableFile::create(&path).unwrap()).unwrap();
    for (i, (topic, received, msg)) in sent.iter().enumerate() {
        recorder.record(topic, *received, msg).unwrap();
        if i % 5 == 0 {
            recorder.flush().unwrap();
        }
    }
    assert_eq!(recorder.stats().messages, sent.len() as u64);
    assert_eq!(recorder.stats().channels, MessageKind::ALL.len());
    let (mut file, stats) = recorder.finish().unwrap();
    file.sync().unwrap();
    assert!(stats.bytes > 0);
    let readout = read_recording_file(&path).unwrap();
    std::fs::remove_file(&path).unwrap();
    assert!(!readout.truncated);
    assert_eq!(readout.messages.len(), sent.len());
}

#[test]
fn each_kind_has_one_jsonschema_schema_and_each_key_one_json_channel() {
    let bytes = record_in_memory(&every_kind(2));
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a finished file has a summary");
    // Beside them, the two Foxglove 3D channels in Foxglove's protobuf schemas.
    let (foxglove, softmesh): (Vec<_>, Vec<_>) = summary
        .channels
        .values()
        .partition(|c| c.message_encoding == "protobuf");
    let mut foxglove: Vec<(&str, &str)> = foxglove
        .iter()
        .map(|c| (c.topic.as_str(), c.schema.as_ref().unwrap().name.as_str()))
        .collect();
    foxglove.sort();
    assert_eq!(
        foxglove,
        [
            ("/softmesh/scene", "foxglove.SceneUpdate"),
            ("/softmesh/transforms", "foxglove.FrameTransforms")
        ]
    );
    assert_eq!(softmesh.len(), MessageKind::ALL.len());
    assert_eq!(summary.schemas.len(), MessageKind::ALL.len() + 2);
    for channel in softmesh {
        assert_eq!(channel.message_encoding, "json");
        let schema = channel.schema.as_ref().expect("every channel has a schema");
        assert_eq!(schema.encoding, "jsonschema");
        let kind = MessageKind::from_schema_name(&schema.name).expect("a softmesh schema name");
        assert_eq!(crate::record_support::topic(kind), channel.topic);
        let stored: Value = serde_json::from_slice(&schema.data).unwrap();
        assert_eq!(stored, json_schema(kind));
    }
    let stats = summary.stats.expect("statistics are written");
    let softmesh_messages: u64 = summary
        .channels
        .values()
        .filter(|c| c.message_encoding == "json")
        .map(|c| stats.channel_message_counts[&c.id])
        .sum();
    assert_eq!(softmesh_messages, 2 * MessageKind::ALL.len() as u64);
    assert!(
        !summary.chunk_indexes.is_empty(),
        "the file is chunked and indexed"
    );
}

#[test]
fn the_mcap_crate_strict_reader_agrees_with_the_recovery_reader() {
    let sent = every_kind(2);
    let bytes = record_in_memory(&sent);
    let all: Vec<mcap::Message> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    // The recovery reader gives softmesh messages and counts the Foxglove
    // 3D channels' messages as other.
    let (strict, foxglove): (Vec<_>, Vec<_>) = all
        .into_iter()
        .partition(|m| m.channel.message_encoding == "json");
    let recovered = read_recording(&bytes).unwrap();
    assert_eq!(recovered.bad, 0);
    assert_eq!(recovered.other, foxglove.len());
    assert!(!foxglove.is_empty());
    assert_eq!(strict.len(), recovered.messages.len());
    for (s, r) in strict.iter().zip(&recovered.messages) {
        assert_eq!(s.channel.topic, r.topic);
        assert_eq!(s.log_time, r.log_time_ns);
        assert_eq!(s.data.as_ref(), r.message.to_json().unwrap().as_bytes());
    }
}

/// Checks that `value` has exactly the fields, types and nesting `schema`
/// describes.
fn assert_fits(value: &Value, schema: &Value, path: &str) {
    if let Some(options) = schema.get("anyOf").and_then(Value::as_array) {
        if value.is_null() {
            return;
        }
        return assert_fits(value, &options[0], path);
    }
    // An enum: one `const` per variant (with its doc comment).
    if let Some(options) = schema.get("oneOf").and_then(Value::as_array) {
        assert!(
            options.iter().any(|o| o["const"] == *value),
            "{path}: {value} is none of {options:?}"
        );
        return;
    }
    // `["number", "null"]` for an `Option<f64>`.
    let types: Vec<&str> = match &schema["type"] {
        Value::String(ty) => vec![ty.as_str()],
        Value::Array(types) => types.iter().filter_map(Value::as_str).collect(),
        _ => panic!("{path}: no type in {schema}"),
    };
    if value.is_null() && types.contains(&"null") {
        return;
    }
    let ty = types[0];
    match (ty, value) {
        ("object", Value::Object(fields)) => {
            let properties = schema["properties"].as_object().unwrap();
            let want: BTreeSet<&str> = properties.keys().map(String::as_str).collect();
            let have: BTreeSet<&str> = fields.keys().map(String::as_str).collect();
            assert_eq!(
                have, want,
                "{path}: fields differ from the schema's properties"
            );
            let required: BTreeSet<&str> = schema["required"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_str().unwrap())
                .collect();
            assert_eq!(required, want, "{path}: every property is required");
            for (name, sub) in fields {
                assert_fits(sub, &properties[name], &format!("{path}.{name}"));
            }
        }
        ("array", Value::Array(items)) => {
            for (i, item) in items.iter().enumerate() {
                assert_fits(item, &schema["items"], &format!("{path}[{i}]"));
            }
        }
        ("number", Value::Number(_))
        | ("boolean", Value::Bool(_))
        | ("string", Value::String(_)) => {}
        ("integer", Value::Number(n)) => {
            assert!(n.is_u64(), "{path}: {n} is not an unsigned integer")
        }
        _ => panic!("{path}: {value} is not of type {ty}"),
    }
}

#[test]
fn json_schemas_describe_exactly_the_fields_of_the_codec_json_form() {
    for kind in MessageKind::ALL {
        for seq in [0, 1] {
            let json: Value =
                serde_json::from_str(&message(kind, T0_NS, seq).to_json().unwrap()).unwrap();
            let schema = json_schema(kind);
            assert_eq!(schema["title"], kind.schema_name());
            assert_eq!(schema["properties"]["schema"]["const"], kind.schema_name());
            assert_fits(&json, &schema, kind.schema_name());
        }
    }
}

/// Each geometric field's JSON Schema description is the text of its doc
/// comment in `softmesh_schema` ([`meaning`]): the same point and frame.
#[test]
fn json_schema_descriptions_of_geometric_fields_are_their_documented_meanings() {
    use softmesh_schema::fused::meaning;
    let cases = [
        (
            MessageKind::JointPose,
            "/position_m",
            meaning::JOINT_POSITION,
        ),
        (MessageKind::JointPose, "/rotation", meaning::JOINT_ROTATION),
        (
            MessageKind::JointWrench,
            "/force_z_n",
            meaning::WRENCH_FORCE_Z,
        ),
        (
            MessageKind::JointWrench,
            "/torque_x_nm",
            meaning::WRENCH_TORQUE_X,
        ),
        (
            MessageKind::JointWrench,
            "/torque_y_nm",
            meaning::WRENCH_TORQUE_Y,
        ),
        (MessageKind::ChainPose, "/joints", meaning::CHAIN_JOINTS),
        (
            MessageKind::ChainPose,
            "/joints/items/properties/position_m",
            meaning::FRAME_POSITION,
        ),
        (
            MessageKind::ChainPose,
            "/joints/items/properties/rotation",
            meaning::FRAME_ROTATION,
        ),
        (MessageKind::ChainPose, "/tip", meaning::CHAIN_TIP),
        (
            MessageKind::ChainPose,
            "/tip/properties/position_m",
            meaning::FRAME_POSITION,
        ),
        (
            MessageKind::FingerShape,
            "/centreline_m",
            meaning::FINGER_CENTRELINE,
        ),
        (MessageKind::FingerShape, "/tip_m", meaning::FINGER_TIP),
        (MessageKind::GraspState, "/size_m", meaning::GRASP_SIZE),
    ];
    for (kind, field, text) in cases {
        let schema = json_schema(kind);
        let pointer = format!("/properties{field}/description");
        // The field's whole doc comment, which opens with its meaning.
        let description = schema.pointer(&pointer).and_then(Value::as_str);
        assert!(
            description.is_some_and(|d| d == text || d.starts_with(&format!("{text}\n\n"))),
            "{} {pointer}: {description:?}",
            kind.schema_name()
        );
    }
    // The chain's joints name the same point as a joint pose's position.
    assert!(meaning::CHAIN_JOINTS.contains("top plate"));
    assert!(meaning::JOINT_POSITION.contains("Top-plate centre"));
}
