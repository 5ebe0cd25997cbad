//! ActuatorCycle at its bounds and broken in every way the schema names:
//! refused by encode, JSON and decode alike. (Round trips and damaged
//! input of random cycles are in `codec_props.rs` with every other kind.)

use softmesh_schema::codec::{self, CodecError, SCHEMA_VERSION};
use softmesh_schema::*;

fn base_stamp() -> Stamp {
    Stamp::new(SourceId::new(&"s".repeat(64)).unwrap(), u64::MAX, u64::MAX)
}

/// Encodes without validating (to put invalid messages on the wire).
fn raw_encode<M: WireMessage>(msg: &M) -> Vec<u8> {
    let mut out = vec![SCHEMA_VERSION, M::KIND.code()];
    out.extend(postcard::to_allocvec(msg).unwrap());
    out
}

fn cycle_of(sensors: &[&str]) -> ActuatorCycle {
    ActuatorCycle {
        samples: sensors
            .iter()
            .map(|sensor| CycleEntry {
                sensor: (*sensor).to_owned(),
                sample: ActuatorSample {
                    stamp: base_stamp(),
                    pressure_pa: 1.0,
                    range_m: 0.05,
                    status: SampleStatus::VALID,
                },
            })
            .collect(),
    }
}

#[test]
fn a_cycle_at_every_upper_bound_round_trips_and_fits_a_shared_memory_slot() {
    let cycle = ActuatorCycle {
        samples: (0..ActuatorCycle::MAX_ENTRIES)
            .map(|i| CycleEntry {
                sensor: format!("{i:x>64}"),
                sample: ActuatorSample {
                    stamp: base_stamp(),
                    pressure_pa: f32::MAX,
                    range_m: f32::MIN,
                    status: SampleStatus::ALL,
                },
            })
            .collect(),
    };
    let bytes = codec::encode(&cycle).unwrap();
    // The edge's iceoryx2 slots hold 16 KiB.
    assert!(bytes.len() <= 16 * 1024, "{} bytes", bytes.len());
    assert_eq!(codec::decode::<ActuatorCycle>(&bytes).unwrap(), cycle);
    let json = codec::to_json(&cycle).unwrap();
    assert_eq!(codec::from_json::<ActuatorCycle>(&json).unwrap(), cycle);
}

#[test]
fn one_entry_past_the_bound_is_refused_by_encode_and_decode() {
    let names: Vec<String> = (0..=ActuatorCycle::MAX_ENTRIES)
        .map(|i| format!("a{i}"))
        .collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let cycle = cycle_of(&names);
    let too_long = |e: &CodecError| matches!(e, CodecError::Invalid(SchemaError::TooLong { field, max: 64, .. }) if field == "samples");
    let enc = codec::encode(&cycle).unwrap_err();
    assert!(too_long(&enc), "encode: {enc:?}");
    let dec = codec::decode::<ActuatorCycle>(&raw_encode(&cycle)).unwrap_err();
    assert!(too_long(&dec), "decode: {dec:?}");
}

#[test]
fn invalid_cycles_are_refused_by_encode_and_decode() {
    let long = "s".repeat(65);
    for (sensors, why) in [
        (&[][..], "empty"),
        (&["a1", "a2", "a1"][..], "duplicate"),
        (&["a1", "cycle"][..], "reserved"),
        (&["a1", "a 2"][..], "bad character"),
        (&["a1", ""][..], "empty name"),
        (&["a1", long.as_str()][..], "long name"),
    ] {
        let cycle = cycle_of(sensors);
        assert!(codec::encode(&cycle).is_err(), "encode {why}");
        assert!(codec::to_json(&cycle).is_err(), "to_json {why}");
        let err = codec::decode_any(&raw_encode(&cycle)).unwrap_err();
        assert!(
            matches!(err, CodecError::Invalid(_)),
            "decode {why}: {err:?}"
        );
    }
    match codec::encode(&cycle_of(&["a1", "a2", "a3", "a2"])) {
        Err(CodecError::Invalid(SchemaError::Duplicate { field, value })) => {
            assert_eq!(
                (field.as_str(), value.as_str()),
                ("samples[3].sensor", "a2")
            )
        }
        other => panic!("unexpected {other:?}"),
    }
}
