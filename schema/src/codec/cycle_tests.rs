//! Unit tests of the [`ActuatorCycle`] message: the documented example
//! bytes and JSON, and its strictness.

use super::*;
use crate::{ActuatorCycle, CycleEntry};

/// The cycle shown in `WIRE.md`: actuators a1 and a2 of joint j1.
pub(super) fn example_cycle() -> ActuatorCycle {
    let mut a2 = example_actuator_sample();
    a2.stamp.source = SourceId::new("j1.a2").unwrap();
    a2.pressure_pa = 10_000.0;
    a2.range_m = 0.05;
    ActuatorCycle {
        samples: vec![
            CycleEntry {
                sensor: "a1".into(),
                sample: example_actuator_sample(),
            },
            CycleEntry {
                sensor: "a2".into(),
                sample: a2,
            },
        ],
    }
}

/// The exact bytes printed in `WIRE.md`.
pub(super) const CYCLE_BYTES: [u8; 63] = [
    0x03, 0x03, // version 3, kind ActuatorCycle
    0x02, // two entries
    0x02, 0x61, 0x31, // sensor "a1"
    0x05, 0x6a, 0x31, 0x2e, 0x61, 0x31, // stamp.source "j1.a1"
    0x80, 0x80, 0xa8, 0xb1, 0xe3, 0x9f, 0xe7, 0xcb, 0x17, // timestamp_ns
    0xc0, 0xc4, 0x07, // sequence 123456
    0x00, 0x40, 0x9c, 0x46, // pressure_pa 20000.0
    0xf0, 0xa7, 0x46, 0x3d, // range_m 0.0485
    0x00, // status VALID
    0x02, 0x61, 0x32, // sensor "a2"
    0x05, 0x6a, 0x31, 0x2e, 0x61, 0x32, // stamp.source "j1.a2"
    0x80, 0x80, 0xa8, 0xb1, 0xe3, 0x9f, 0xe7, 0xcb, 0x17, // timestamp_ns
    0xc0, 0xc4, 0x07, // sequence 123456
    0x00, 0x40, 0x1c, 0x46, // pressure_pa 10000.0
    0xcd, 0xcc, 0x4c, 0x3d, // range_m 0.05
    0x00, // status VALID
];

/// Offset of the second entry's sensor-name length byte.
const SECOND_ENTRY: usize = 33;

/// `WIRE.md` with every run of whitespace made one space, so examples may
/// wrap lines.
fn wire_md_flat() -> String {
    include_str!("../../WIRE.md")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

fn invalid(bytes: &[u8]) -> SchemaError {
    match decode::<ActuatorCycle>(bytes) {
        Err(CodecError::Invalid(e)) => e,
        other => panic!("expected an invalid message, got {other:?}"),
    }
}

#[test]
fn example_actuator_cycle_encodes_to_the_bytes_documented_in_wire_md() {
    assert_eq!(encode(&example_cycle()).unwrap(), CYCLE_BYTES);
    assert_eq!(
        decode::<ActuatorCycle>(&CYCLE_BYTES).unwrap(),
        example_cycle()
    );
    assert_eq!(CYCLE_BYTES[SECOND_ENTRY..SECOND_ENTRY + 3], [2, b'a', b'2']);
    let hex: Vec<String> = CYCLE_BYTES.iter().map(|b| format!("{b:02x}")).collect();
    assert!(
        wire_md_flat().contains(&hex.join(" ")),
        "WIRE.md must show the cycle example bytes as `{}`",
        hex.join(" ")
    );
}

#[test]
fn cycle_json_form_is_the_one_documented_in_wire_md() {
    let json = to_json(&example_cycle()).unwrap();
    assert!(
        json.starts_with(r#"{"schema":"softmesh.ActuatorCycle","version":3,"samples":[{"sensor":"a1","sample":{"stamp":"#),
        "{json}"
    );
    assert!(wire_md_flat().contains(&json), "WIRE.md must show `{json}`");
    assert_eq!(from_json::<ActuatorCycle>(&json).unwrap(), example_cycle());
    let extra = json.replacen(r#""sensor":"a1","#, r#""sensor":"a1","index":0,"#, 1);
    assert!(matches!(
        from_json::<ActuatorCycle>(&extra),
        Err(CodecError::Json(_))
    ));
    let duplicate = json.replace(r#""sensor":"a2""#, r#""sensor":"a1""#);
    assert!(matches!(
        from_json::<ActuatorCycle>(&duplicate),
        Err(CodecError::Invalid(SchemaError::Duplicate { .. }))
    ));
}

#[test]
fn decode_any_gives_the_cycle_and_its_first_sample_stamp() {
    let any = decode_any(&CYCLE_BYTES).unwrap();
    assert_eq!(any.kind(), MessageKind::ActuatorCycle);
    assert_eq!(any.stamp(), &example_actuator_sample().stamp);
    assert_eq!(any.encode().unwrap(), CYCLE_BYTES);
    assert_eq!(
        encoding_name::<ActuatorCycle>(),
        "application/postcard; schema=softmesh.ActuatorCycle; version=3"
    );
    let empty = AnyMessage::ActuatorCycle(ActuatorCycle { samples: vec![] });
    assert_eq!(empty.stamp().timestamp_ns, 0);
    assert!(empty.encode().is_err());
}

#[test]
fn cycle_trailing_bytes_and_truncation_are_rejected() {
    let mut bytes = CYCLE_BYTES.to_vec();
    bytes.push(0);
    assert!(matches!(
        decode::<ActuatorCycle>(&bytes),
        Err(CodecError::TrailingBytes { count: 1 })
    ));
    for len in 2..CYCLE_BYTES.len() {
        assert!(
            decode::<ActuatorCycle>(&CYCLE_BYTES[..len]).is_err(),
            "{len}"
        );
    }
}

#[test]
fn nan_in_a_cycle_entry_is_rejected_naming_the_entry_and_field() {
    let mut bytes = CYCLE_BYTES;
    let pressure = SECOND_ENTRY + 3 + 6 + 9 + 3;
    bytes[pressure..pressure + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    assert_eq!(
        invalid(&bytes).field(),
        Some("samples[1].sample.pressure_pa")
    );
    let mut cycle = example_cycle();
    cycle.samples[0].sample.range_m = f32::INFINITY;
    match encode(&cycle) {
        Err(CodecError::Invalid(e)) => assert_eq!(e.field(), Some("samples[0].sample.range_m")),
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn empty_and_over_long_cycles_are_refused_before_reading_entries() {
    assert!(matches!(
        invalid(&[SCHEMA_VERSION, 3, 0]),
        SchemaError::TooShort {
            min: 1,
            actual: 0,
            ..
        }
    ));
    assert!(matches!(
        encode(&ActuatorCycle { samples: vec![] }),
        Err(CodecError::Invalid(SchemaError::TooShort { .. }))
    ));
    // 65 entries declared and plenty of bytes behind: the bound fails
    // before any entry is read (with fewer bytes than entries, postcard
    // stops even earlier).
    assert!(matches!(
        decode::<ActuatorCycle>(&[SCHEMA_VERSION, 3, 65]),
        Err(CodecError::Postcard(_))
    ));
    let mut declared = vec![SCHEMA_VERSION, 3, 65];
    declared.extend([0u8; 100]);
    match invalid(&declared) {
        SchemaError::TooLong { field, max, actual } => {
            assert_eq!((field.as_str(), max, actual), ("samples", 64, 65))
        }
        other => panic!("unexpected {other:?}"),
    }
    // A varint of 2^63 entries.
    let mut huge = vec![SCHEMA_VERSION, 3];
    huge.extend([0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x01]);
    assert!(decode::<ActuatorCycle>(&huge).is_err());
}

#[test]
fn cycle_sensor_names_must_be_unique_key_segments_and_not_cycle() {
    let mut cycle = example_cycle();
    cycle.samples[1].sensor = "a1".into();
    match encode(&cycle) {
        Err(CodecError::Invalid(SchemaError::Duplicate { field, value })) => {
            assert_eq!(
                (field.as_str(), value.as_str()),
                ("samples[1].sensor", "a1")
            )
        }
        other => panic!("unexpected {other:?}"),
    }
    let mut bytes = CYCLE_BYTES;
    bytes[SECOND_ENTRY + 2] = b'1';
    assert!(matches!(invalid(&bytes), SchemaError::Duplicate { .. }));
    bytes[SECOND_ENTRY + 2] = b'/';
    assert!(matches!(
        invalid(&bytes),
        SchemaError::InvalidKeySegment { role: "sensor", .. }
    ));
    cycle.samples[1].sensor = crate::keys::CYCLE.into();
    assert!(matches!(
        encode(&cycle),
        Err(CodecError::Invalid(SchemaError::ReservedSegment { .. }))
    ));
    cycle.samples[1].sensor = "s".repeat(65);
    assert!(matches!(
        encode(&cycle),
        Err(CodecError::Invalid(SchemaError::InvalidKeySegment { .. }))
    ));
    cycle.samples[1].sensor = String::new();
    assert!(encode(&cycle).is_err());
    // A sensor name declaring far more bytes than the input holds.
    let mut long = CYCLE_BYTES[..3].to_vec();
    long.extend([0xff, 0xff, 0xff, 0x7f]);
    long.extend(b"a1");
    assert!(matches!(
        decode::<ActuatorCycle>(&long),
        Err(CodecError::Postcard(_))
    ));
}
