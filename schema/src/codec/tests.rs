//! Unit tests pinning down the codec's header handling, strictness and the
//! documented example bytes.

use super::*;
use crate::{
    ActuatorSample, BusHealth, BusState, ChainPose, GraspState, Health, InputRef, JointFrame,
    JointPose, Quality, ResistanceSample, SampleStatus, ShapeClass, ShapeEstimate, SourceId, Stamp,
    StreamHealth,
};

fn stamp(source: &str) -> Stamp {
    Stamp::new(
        SourceId::new(source).unwrap(),
        1_700_000_000_000_000_000,
        123_456,
    )
}

/// The sample shown in `WIRE.md`.
fn example_actuator_sample() -> ActuatorSample {
    ActuatorSample {
        stamp: stamp("j1.a1"),
        pressure_pa: 20_000.0,
        range_m: 0.0485,
        status: SampleStatus::VALID,
    }
}

/// The exact bytes printed in `WIRE.md`.
const EXAMPLE_BYTES: [u8; 29] = [
    0x03, 0x01, // version 3, kind ActuatorSample
    0x05, 0x6a, 0x31, 0x2e, 0x61, 0x31, // source "j1.a1"
    0x80, 0x80, 0xa8, 0xb1, 0xe3, 0x9f, 0xe7, 0xcb, 0x17, // timestamp_ns
    0xc0, 0xc4, 0x07, // sequence 123456
    0x00, 0x40, 0x9c, 0x46, // pressure_pa 20000.0
    0xf0, 0xa7, 0x46, 0x3d, // range_m 0.0485
    0x00, // status VALID
];

fn resistance_sample(n: usize) -> ResistanceSample {
    ResistanceSample {
        stamp: stamp("finger-left"),
        resistances_ohm: vec![120.5; n],
        pressure_pa: 15_000.0,
        status: SampleStatus::VALID,
    }
}

fn joint_pose() -> JointPose {
    JointPose {
        calibration: crate::CalibrationId::NONE,
        stamp: stamp("j1"),
        inputs: vec![InputRef::from(&stamp("j1.a1"))],
        quality: Quality::Ok,
        length_m: 0.05,
        curvature_per_m: 3.4493,
        bend_rad: 0.17246,
        direction_rad: std::f64::consts::PI,
        position_m: [-0.004301, 0.0, 0.0497525],
        position_std_m: [0.0; 3],
        rotation: JointFrame::IDENTITY.rotation,
        arc_lengths_m: vec![0.055, 0.05, 0.045, 0.05],
    }
}

#[test]
fn example_actuator_sample_encodes_to_the_bytes_documented_in_wire_md() {
    assert_eq!(encode(&example_actuator_sample()).unwrap(), EXAMPLE_BYTES);
    assert_eq!(
        decode::<ActuatorSample>(&EXAMPLE_BYTES).unwrap(),
        example_actuator_sample()
    );
    let wire_md = include_str!("../../WIRE.md");
    let hex: Vec<String> = EXAMPLE_BYTES.iter().map(|b| format!("{b:02x}")).collect();
    assert!(
        wire_md.contains(&hex.join(" ")),
        "WIRE.md must show the example bytes as `{}`",
        hex.join(" ")
    );
}

#[test]
fn realistic_actuator_sample_fits_in_32_bytes_with_header() {
    let bytes = encode(&example_actuator_sample()).unwrap();
    assert!(bytes.len() <= 32, "{} bytes", bytes.len());
    // Fixed part: header 2 + timestamp 9 + sequence 3 + floats 8 + status 1,
    // plus 1 length byte and the source id itself.
    for len in 1..=8 {
        let mut s = example_actuator_sample();
        s.stamp.source = SourceId::new(&"a".repeat(len)).unwrap();
        assert_eq!(encode(&s).unwrap().len(), 24 + len);
    }
}

#[test]
fn encoding_names_tag_schema_and_version() {
    assert_eq!(
        encoding_name::<ActuatorSample>(),
        "application/postcard; schema=softmesh.ActuatorSample; version=3"
    );
    assert_eq!(
        json_encoding_name::<Health>(),
        "application/json; schema=softmesh.Health; version=3"
    );
    assert_eq!(JSON_ENCODING, "application/json");
}

#[test]
fn wire_message_constants_match_message_kind_table() {
    fn check<M: WireMessage>() {
        assert_eq!(M::SCHEMA_NAME, M::KIND.schema_name());
    }
    check::<ActuatorSample>();
    check::<ResistanceSample>();
    check::<crate::ActuatorCycle>();
    check::<JointPose>();
    check::<crate::JointWrench>();
    check::<crate::FingerShape>();
    check::<crate::ContactState>();
    check::<GraspState>();
    check::<ChainPose>();
    check::<Health>();
    assert_eq!(ActuatorSample::SCHEMA_NAME, "softmesh.ActuatorSample");
}

#[test]
fn empty_and_one_byte_inputs_are_rejected() {
    assert!(matches!(
        decode::<ActuatorSample>(&[]),
        Err(CodecError::Empty)
    ));
    assert!(matches!(
        decode::<ActuatorSample>(&[SCHEMA_VERSION]),
        Err(CodecError::ShortHeader { len: 1 })
    ));
    assert!(matches!(peek_kind(&[]), Err(CodecError::Empty)));
}

#[test]
fn header_only_input_is_a_malformed_body() {
    assert!(matches!(
        decode::<ActuatorSample>(&EXAMPLE_BYTES[..2]),
        Err(CodecError::Postcard(
            postcard::Error::DeserializeUnexpectedEnd
        ))
    ));
}

#[test]
fn version_2_and_4_are_rejected_naming_seen_and_supported_versions() {
    let mut older = EXAMPLE_BYTES;
    older[0] = 2;
    assert!(matches!(
        decode::<ActuatorSample>(&older),
        Err(CodecError::UnsupportedVersion {
            found: 2,
            supported: 3
        })
    ));
    let mut bytes = EXAMPLE_BYTES;
    bytes[0] = 4;
    let err = decode::<ActuatorSample>(&bytes).unwrap_err();
    assert!(matches!(
        err,
        CodecError::UnsupportedVersion {
            found: 4,
            supported: SCHEMA_VERSION
        }
    ));
    let text = err.to_string();
    assert!(
        text.contains("version 4") && text.contains("version 3"),
        "{text}"
    );
    assert!(matches!(
        decode_any(&bytes),
        Err(CodecError::UnsupportedVersion { found: 4, .. })
    ));
}

#[test]
fn unknown_kind_code_is_rejected() {
    let mut bytes = EXAMPLE_BYTES;
    bytes[1] = 5;
    assert!(matches!(
        decode::<ActuatorSample>(&bytes),
        Err(CodecError::UnknownKind { code: 5 })
    ));
    assert!(matches!(
        peek_kind(&bytes),
        Err(CodecError::UnknownKind { code: 5 })
    ));
}

#[test]
fn decoding_as_the_wrong_type_is_a_kind_mismatch() {
    assert!(matches!(
        decode::<ResistanceSample>(&EXAMPLE_BYTES),
        Err(CodecError::KindMismatch {
            expected: MessageKind::ResistanceSample,
            found: MessageKind::ActuatorSample
        })
    ));
    assert_eq!(
        peek_kind(&EXAMPLE_BYTES).unwrap(),
        MessageKind::ActuatorSample
    );
}

#[test]
fn trailing_bytes_are_counted_and_rejected() {
    let mut bytes = EXAMPLE_BYTES.to_vec();
    bytes.push(0);
    assert!(matches!(
        decode::<ActuatorSample>(&bytes),
        Err(CodecError::TrailingBytes { count: 1 })
    ));
    bytes.extend([1, 2, 3]);
    assert!(matches!(
        decode_any(&bytes),
        Err(CodecError::TrailingBytes { count: 4 })
    ));
}

#[test]
fn nan_pressure_on_the_wire_is_rejected_naming_the_field() {
    let mut bytes = EXAMPLE_BYTES;
    bytes[20..24].copy_from_slice(&f32::NAN.to_le_bytes());
    match decode::<ActuatorSample>(&bytes) {
        Err(CodecError::Invalid(SchemaError::NonFinite { field })) => {
            assert_eq!(field, "pressure_pa")
        }
        other => panic!("unexpected {other:?}"),
    }
    bytes[20..24].copy_from_slice(&20_000f32.to_le_bytes());
    bytes[24..28].copy_from_slice(&f32::INFINITY.to_le_bytes());
    let err = decode::<ActuatorSample>(&bytes).unwrap_err();
    assert!(err.to_string().contains("range_m"), "{err}");
}

#[test]
fn encode_refuses_non_finite_values_naming_the_field() {
    let mut pose = joint_pose();
    pose.rotation[1][2] = f64::NAN;
    match encode(&pose) {
        Err(CodecError::Invalid(SchemaError::NonFinite { field })) => {
            assert_eq!(field, "rotation[1][2]")
        }
        other => panic!("unexpected {other:?}"),
    }
    assert!(to_json(&pose).is_err());
    let mut chain = ChainPose {
        calibration: crate::CalibrationId::NONE,
        stamp: stamp("arm"),
        inputs: vec![],
        quality: Quality::Degraded,
        joints: vec![JointFrame::IDENTITY; 3],
        tip: JointFrame::IDENTITY,
    };
    chain.joints[2].position_m[0] = f64::INFINITY;
    match encode(&chain) {
        Err(CodecError::Invalid(SchemaError::NonFinite { field })) => {
            assert_eq!(field, "joints[2].position_m[0]")
        }
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn negative_or_non_finite_standard_deviations_are_refused() {
    let mut pose = joint_pose();
    pose.position_std_m = [0.001, 0.001, 0.0005];
    assert_eq!(decode::<JointPose>(&encode(&pose).unwrap()).unwrap(), pose);
    pose.position_std_m[1] = -1e-6;
    assert!(matches!(
        encode(&pose),
        Err(CodecError::Invalid(SchemaError::OutOfRange { field, .. })) if field == "position_std_m"
    ));
    let mut wrench = crate::JointWrench {
        calibration: crate::CalibrationId::NONE,
        stamp: stamp("j1"),
        inputs: vec![],
        quality: Quality::Ok,
        force_z_n: 1.0,
        torque_x_nm: 0.0,
        torque_y_nm: 0.0,
        force_z_std_n: 0.4,
        torque_x_std_nm: 0.01,
        torque_y_std_nm: 0.01,
    };
    let json = to_json(&wrench).unwrap();
    assert!(json.contains(r#""force_z_std_n":0.4"#), "{json}");
    assert_eq!(from_json::<crate::JointWrench>(&json).unwrap(), wrench);
    wrench.torque_y_std_nm = f64::NAN;
    assert!(encode(&wrench).is_err());
}

#[test]
fn encode_refuses_out_of_bound_collections_and_ranges() {
    let mut pose = joint_pose();
    pose.arc_lengths_m.truncate(2);
    assert!(matches!(
        encode(&pose),
        Err(CodecError::Invalid(SchemaError::TooShort {
            min: 3,
            actual: 2,
            ..
        }))
    ));
    assert!(matches!(
        encode(&resistance_sample(17)),
        Err(CodecError::Invalid(SchemaError::TooLong {
            max: 16,
            actual: 17,
            ..
        }))
    ));
    let grasp = GraspState {
        calibration: crate::CalibrationId::NONE,
        stamp: stamp("gripper"),
        inputs: vec![],
        quality: Quality::Ok,
        contact: true,
        fingers_in_contact: vec![true, true],
        size_m: Some(0.04),
        shape: Some(ShapeEstimate {
            class: ShapeClass::Square,
            confidence: 1.5,
        }),
    };
    match encode(&grasp) {
        Err(CodecError::Invalid(SchemaError::OutOfRange { field, .. })) => {
            assert_eq!(field, "shape.confidence")
        }
        other => panic!("unexpected {other:?}"),
    }
    let mut health = Health {
        stamp: stamp("edge0"),
        node: "edge0".into(),
        uptime_s: 12.5,
        streams: vec![],
        buses: vec![],
    };
    health.node = "n".repeat(65);
    assert!(matches!(
        encode(&health),
        Err(CodecError::Invalid(SchemaError::TooLong {
            max: 64,
            actual: 65,
            ..
        }))
    ));
}

#[test]
fn encode_into_appends_and_leaves_buffer_untouched_on_error() {
    let mut buf = vec![0xaa];
    encode_into(&example_actuator_sample(), &mut buf).unwrap();
    assert_eq!(buf[0], 0xaa);
    assert_eq!(&buf[1..], EXAMPLE_BYTES);
    let mut bad = example_actuator_sample();
    bad.range_m = f32::NAN;
    assert!(encode_into(&bad, &mut buf).is_err());
    assert_eq!(buf.len(), 1 + EXAMPLE_BYTES.len());
}

/// Header + stamp for a ResistanceSample, then a raw length prefix.
fn resistance_prefix(len_varint: &[u8]) -> Vec<u8> {
    let mut bytes = encode(&resistance_sample(1)).unwrap();
    // Body: stamp, then the resistances length (1 byte, value 1) ...
    let stamp_len = postcard::to_allocvec(&resistance_sample(1).stamp)
        .unwrap()
        .len();
    let at = HEADER_LEN + stamp_len;
    assert_eq!(bytes[at], 1);
    bytes.truncate(at);
    bytes.extend_from_slice(len_varint);
    bytes
}

#[test]
fn huge_declared_vec_length_fails_cleanly_without_allocating() {
    // 2^63 elements declared, only a few bytes follow.
    let mut bytes =
        resistance_prefix(&[0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x01]);
    bytes.extend_from_slice(&[0u8; 16]);
    let err = decode::<ResistanceSample>(&bytes).unwrap_err();
    assert!(
        matches!(
            err,
            CodecError::Invalid(SchemaError::TooLong { .. }) | CodecError::Postcard(_)
        ),
        "{err:?}"
    );
    // usize::MAX elements declared followed by plenty of floats: the bound
    // stops decoding after MAX_SEGMENTS + 1 elements.
    let mut bytes =
        resistance_prefix(&[0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x01]);
    bytes.extend(std::iter::repeat_n(0u8, 4 * 100));
    match decode::<ResistanceSample>(&bytes) {
        Err(CodecError::Invalid(SchemaError::TooLong { field, max, actual })) => {
            assert_eq!((field.as_str(), max, actual), ("resistances_ohm", 16, 17));
        }
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn declared_vec_length_above_bound_is_rejected_with_bound_and_length() {
    let mut bytes = resistance_prefix(&[17]);
    bytes.extend(std::iter::repeat_n(0u8, 4 * 17 + 4 + 1));
    match decode::<ResistanceSample>(&bytes) {
        Err(CodecError::Invalid(SchemaError::TooLong { field, max, actual })) => {
            assert_eq!((field.as_str(), max, actual), ("resistances_ohm", 16, 17));
        }
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn huge_declared_string_length_fails_cleanly() {
    let mut bytes = vec![SCHEMA_VERSION, MessageKind::ActuatorSample.code()];
    bytes.extend_from_slice(&[0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x7f]);
    bytes.extend_from_slice(b"j1.a1");
    assert!(matches!(
        decode::<ActuatorSample>(&bytes),
        Err(CodecError::Postcard(
            postcard::Error::DeserializeUnexpectedEnd
        ))
    ));
}

#[test]
fn non_canonical_varint_is_rejected() {
    // Sequence 123456 = c0 c4 07; pad it to c0 c4 87 00.
    let mut bytes = EXAMPLE_BYTES[..19].to_vec();
    bytes.extend_from_slice(&[0x87, 0x00]);
    bytes.extend_from_slice(&EXAMPLE_BYTES[20..]);
    assert!(matches!(
        decode::<ActuatorSample>(&bytes),
        Err(CodecError::NonCanonical)
    ));
}

#[test]
fn unknown_status_bits_on_the_wire_are_rejected() {
    let mut bytes = EXAMPLE_BYTES;
    bytes[28] = 0x08;
    assert!(matches!(
        decode::<ActuatorSample>(&bytes),
        Err(CodecError::Invalid(SchemaError::UnknownStatusBits {
            bits: 8,
            unknown: 8
        }))
    ));
    bytes[28] = 0x05;
    let sample = decode::<ActuatorSample>(&bytes).unwrap();
    assert!(sample.status.contains(SampleStatus::SENSOR_FAULT));
}

#[test]
fn invalid_source_id_on_the_wire_is_rejected() {
    let mut bytes = EXAMPLE_BYTES;
    bytes[4] = b'/';
    assert!(matches!(
        decode::<ActuatorSample>(&bytes),
        Err(CodecError::Invalid(SchemaError::InvalidSourceId { .. }))
    ));
}

#[test]
fn decode_any_dispatches_on_the_kind_byte() {
    let any = decode_any(&EXAMPLE_BYTES).unwrap();
    assert_eq!(any.kind(), MessageKind::ActuatorSample);
    assert_eq!(any.stamp().source.as_str(), "j1.a1");
    assert_eq!(any.encode().unwrap(), EXAMPLE_BYTES);
    let pose_bytes = encode(&joint_pose()).unwrap();
    assert_eq!(
        decode_any(&pose_bytes).unwrap(),
        AnyMessage::JointPose(joint_pose())
    );
}

#[test]
fn json_form_has_schema_and_version_then_flat_fields() {
    let json = to_json(&example_actuator_sample()).unwrap();
    assert_eq!(
        json,
        r#"{"schema":"softmesh.ActuatorSample","version":3,"stamp":{"source":"j1.a1","timestamp_ns":1700000000000000000,"sequence":123456},"pressure_pa":20000.0,"range_m":0.0485,"status":0}"#
    );
    assert_eq!(
        from_json::<ActuatorSample>(&json).unwrap(),
        example_actuator_sample()
    );
    assert_eq!(
        from_json_any(&json).unwrap(),
        AnyMessage::ActuatorSample(example_actuator_sample())
    );
}

#[test]
fn json_enums_are_snake_case() {
    let health = Health {
        stamp: stamp("edge0"),
        node: "edge0".into(),
        uptime_s: 1.0,
        streams: vec![StreamHealth {
            name: "j1.a1".into(),
            rate_hz: 100.0,
            good: 10,
            bad: 0,
        }],
        buses: vec![BusHealth {
            interface: "can0".into(),
            state: BusState::ErrorPassive,
            error_frames: 1,
            bus_off: 0,
            error_passive: 1,
            arbitration_lost: 0,
            controller_overflow: 0,
        }],
    };
    let json = to_json(&health).unwrap();
    assert!(json.contains(r#""state":"error_passive""#), "{json}");
    assert_eq!(from_json::<Health>(&json).unwrap(), health);
    let json = to_json(&joint_pose()).unwrap();
    assert!(json.contains(r#""quality":"ok""#), "{json}");
}

#[test]
fn a_fused_messages_calibration_id_is_a_u64_on_the_wire_and_16_hex_digits_in_json() {
    let mut pose = joint_pose();
    pose.calibration = crate::CalibrationId(0x00ab_cdef_0123_4567);
    let bytes = encode(&pose).unwrap();
    let without = {
        let mut p = pose.clone();
        p.calibration = crate::CalibrationId::NONE;
        encode(&p).unwrap()
    };
    // The id is the last field: the encodings differ only in their tail.
    let common = bytes
        .iter()
        .zip(&without)
        .take_while(|(a, b)| a == b)
        .count();
    assert_eq!(common, without.len() - 1, "NONE is one varint byte, last");
    assert_eq!(decode::<JointPose>(&bytes).unwrap(), pose);
    let json = to_json(&pose).unwrap();
    assert!(
        json.ends_with(r#","calibration":"00abcdef01234567"}"#),
        "{json}"
    );
    assert_eq!(from_json::<JointPose>(&json).unwrap(), pose);
    for bad in [
        r#""00ABCDEF01234567""#,
        r#""abcdef01234567""#,
        "48413335709787495",
    ] {
        let text = json.replace(r#""00abcdef01234567""#, bad);
        assert!(from_json::<JointPose>(&text).is_err(), "{text}");
    }
}

#[test]
fn json_envelope_is_checked() {
    let json = to_json(&example_actuator_sample()).unwrap();
    let v1 = json.replace(r#""version":3"#, r#""version":1"#);
    assert!(matches!(
        from_json::<ActuatorSample>(&v1),
        Err(CodecError::UnsupportedVersion {
            found: 1,
            supported: 3
        })
    ));
    assert!(matches!(
        from_json::<ResistanceSample>(&json),
        Err(CodecError::SchemaMismatch { .. })
    ));
    let unknown = json.replace("softmesh.ActuatorSample", "softmesh.Nope");
    assert!(matches!(
        from_json_any(&unknown),
        Err(CodecError::SchemaMismatch { .. })
    ));
    let no_schema = json.replace(r#""schema":"softmesh.ActuatorSample","#, "");
    assert!(matches!(
        from_json::<ActuatorSample>(&no_schema),
        Err(CodecError::MissingEnvelopeField { field: "schema" })
    ));
    let no_version = json.replace(r#""version":3,"#, "");
    assert!(matches!(
        from_json::<ActuatorSample>(&no_version),
        Err(CodecError::MissingEnvelopeField { field: "version" })
    ));
    let text_version = json.replace(r#""version":3"#, r#""version":"3""#);
    assert!(matches!(
        from_json::<ActuatorSample>(&text_version),
        Err(CodecError::InvalidEnvelopeField {
            field: "version",
            ..
        })
    ));
    assert!(matches!(
        from_json::<ActuatorSample>("[1,2]"),
        Err(CodecError::JsonNotObject)
    ));
}

#[test]
fn json_body_is_strict_and_validated() {
    let json = to_json(&example_actuator_sample()).unwrap();
    let extra = json.replace(r#""status":0"#, r#""status":0,"pressure_kpa":20"#);
    assert!(matches!(
        from_json::<ActuatorSample>(&extra),
        Err(CodecError::Json(_))
    ));
    let null = json.replace("20000.0", "null");
    assert!(matches!(
        from_json::<ActuatorSample>(&null),
        Err(CodecError::Json(_))
    ));
    let huge = json.replace("20000.0", "1e39");
    match from_json::<ActuatorSample>(&huge) {
        Err(CodecError::Invalid(SchemaError::NonFinite { field })) => {
            assert_eq!(field, "pressure_pa")
        }
        Err(CodecError::Json(_)) => {}
        other => panic!("unexpected {other:?}"),
    }
    let bad_id = json.replace(r#""j1.a1""#, r#""j1/a1""#);
    assert!(matches!(
        from_json::<ActuatorSample>(&bad_id),
        Err(CodecError::Invalid(SchemaError::InvalidSourceId { .. }))
    ));
    let bad_status = json.replace(r#""status":0"#, r#""status":16"#);
    assert!(matches!(
        from_json::<ActuatorSample>(&bad_status),
        Err(CodecError::Invalid(SchemaError::UnknownStatusBits { .. }))
    ));
    let sample = resistance_sample(1);
    let long = to_json(&sample)
        .unwrap()
        .replace("[120.5]", &format!("[{}]", vec!["1.0"; 17].join(",")));
    assert!(matches!(
        from_json::<ResistanceSample>(&long),
        Err(CodecError::Invalid(SchemaError::TooLong {
            max: 16,
            actual: 17,
            ..
        }))
    ));
}

#[path = "cycle_tests.rs"]
mod cycle;

#[path = "bus_cycle_tests.rs"]
mod bus_cycle;
