//! Unit tests of the [`BusCycle`] message: its layout (a device name before
//! each ActuatorCycle body, as `WIRE.md` says) and its strictness.

use super::cycle::{example_cycle, CYCLE_BYTES};
use super::*;
use crate::{ActuatorCycle, BusCycle, DeviceCycle};

fn device_cycle(device: &str) -> DeviceCycle {
    DeviceCycle {
        device: device.into(),
        cycle: example_cycle(),
    }
}

fn bus_of(devices: &[&str]) -> BusCycle {
    BusCycle {
        devices: devices.iter().map(|d| device_cycle(d)).collect(),
    }
}

/// `02 04`, the device count, then per device its name and the
/// ActuatorCycle body (the cycle's bytes without their header).
fn expected_bytes(devices: &[&str]) -> Vec<u8> {
    let mut bytes = vec![0x03, 0x04, devices.len() as u8];
    for device in devices {
        bytes.push(device.len() as u8);
        bytes.extend_from_slice(device.as_bytes());
        bytes.extend_from_slice(&CYCLE_BYTES[HEADER_LEN..]);
    }
    bytes
}

#[test]
fn a_bus_cycle_is_each_device_name_followed_by_its_cycle_body() {
    let one = bus_of(&["j1"]);
    let bytes = encode(&one).unwrap();
    assert_eq!(bytes, expected_bytes(&["j1"]));
    assert_eq!(bytes[..6], [0x03, 0x04, 0x01, 0x02, 0x6a, 0x31]);
    assert_eq!(decode::<BusCycle>(&bytes).unwrap(), one);
    let three = bus_of(&["j1", "j2", "j3"]);
    assert_eq!(encode(&three).unwrap(), expected_bytes(&["j1", "j2", "j3"]));
    assert_eq!(three.sample_count(), 6);
    assert!(include_str!("../../WIRE.md").contains("01 04 01 02 6a 31"));
}

#[test]
fn decode_any_gives_the_bus_cycle_and_its_first_sample_stamp() {
    let bytes = expected_bytes(&["j1", "j2"]);
    let any = decode_any(&bytes).unwrap();
    assert_eq!(any.kind(), MessageKind::BusCycle);
    assert_eq!(any.stamp(), &example_actuator_sample().stamp);
    assert_eq!(any.encode().unwrap(), bytes);
    assert_eq!(
        encoding_name::<BusCycle>(),
        "application/postcard; schema=softmesh.BusCycle; version=3"
    );
    let empty = AnyMessage::BusCycle(BusCycle { devices: vec![] });
    assert_eq!(empty.stamp().timestamp_ns, 0);
    assert!(empty.encode().is_err());
}

#[test]
fn a_bus_cycle_naming_a_device_twice_is_rejected() {
    let err = encode(&bus_of(&["j1", "j1"])).unwrap_err();
    assert!(
        matches!(&err, CodecError::Invalid(SchemaError::Duplicate { field, value })
            if field == "devices[1].device" && value == "j1"),
        "{err:?}"
    );
    let mut bytes = expected_bytes(&["j1", "j2"]);
    let second = 3 + 3 + (CYCLE_BYTES.len() - HEADER_LEN);
    assert_eq!(bytes[second..second + 3], [2, b'j', b'2']);
    bytes[second + 2] = b'1';
    assert!(matches!(
        decode::<BusCycle>(&bytes),
        Err(CodecError::Invalid(SchemaError::Duplicate { .. }))
    ));
}

#[test]
fn a_bad_device_name_or_a_bad_cycle_inside_is_rejected_naming_where() {
    let mut bytes = expected_bytes(&["j1"]);
    bytes[4] = b'/';
    assert!(decode::<BusCycle>(&bytes).is_err());
    let mut inner_empty = bus_of(&["j1"]);
    inner_empty.devices[0].cycle = ActuatorCycle { samples: vec![] };
    match encode(&inner_empty) {
        Err(CodecError::Invalid(e)) => {
            assert_eq!(e.field(), Some("devices[0].cycle.samples"), "{e:?}")
        }
        other => panic!("expected an invalid message, got {other:?}"),
    }
}

#[test]
fn more_devices_than_the_bound_are_refused_before_they_are_read() {
    let names: Vec<String> = (0..=BusCycle::MAX_DEVICES)
        .map(|i| format!("j{i}"))
        .collect();
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    assert!(matches!(
        encode(&bus_of(&refs)),
        Err(CodecError::Invalid(SchemaError::TooLong { .. }))
    ));
    // 65 well-formed device cycles on the wire: refused at the 65th.
    match decode::<BusCycle>(&expected_bytes(&refs)) {
        Err(CodecError::Invalid(SchemaError::TooLong { field, max, actual })) => {
            assert_eq!((field.as_str(), max, actual), ("devices", 64, 65));
        }
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn bus_cycle_trailing_bytes_and_truncation_are_rejected() {
    let good = expected_bytes(&["j1", "j2"]);
    let mut long = good.clone();
    long.push(0);
    assert!(matches!(
        decode::<BusCycle>(&long),
        Err(CodecError::TrailingBytes { count: 1 })
    ));
    for len in 2..good.len() {
        assert!(decode::<BusCycle>(&good[..len]).is_err(), "{len}");
    }
}

#[test]
fn bus_cycle_json_round_trips_and_refuses_unknown_fields() {
    let bus = bus_of(&["j1", "j2"]);
    let json = to_json(&bus).unwrap();
    assert!(
        json.starts_with(r#"{"schema":"softmesh.BusCycle","version":3,"devices":[{"device":"j1","cycle":{"samples":"#),
        "{json}"
    );
    assert_eq!(from_json::<BusCycle>(&json).unwrap(), bus);
    let extra = json.replacen(r#""device":"j1","#, r#""device":"j1","bus":"can0","#, 1);
    assert!(matches!(
        from_json::<BusCycle>(&extra),
        Err(CodecError::Json(_))
    ));
}
