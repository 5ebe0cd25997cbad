//! Unit tests of [`super::ingest`]: raw payloads by key and kind, cycles
//! included, reach the engine; anything else is undecodable.

use softmesh_fusion::engine_config::parse_engine_config;
use softmesh_fusion::model::ModelCalibration;
use softmesh_fusion::FusedMessage;
use softmesh_schema::{CycleEntry, SampleStatus, SourceId, Stamp};
use softmesh_transport::Envelope;

use super::*;

const MS: u64 = 1_000_000;
const T0: u64 = 1_700_000_000_000_000_000;
const CHORDS: [f32; 4] = [0.055, 0.050, 0.045, 0.050];

fn engine() -> FusionEngine {
    let cal = ModelCalibration::default();
    let config = parse_engine_config("[[joints]]\ndevice = \"j1\"\n", &cal).unwrap();
    FusionEngine::new(config, cal).unwrap()
}

fn sample(i: usize, t_ns: u64, sequence: u64) -> ActuatorSample {
    ActuatorSample {
        stamp: Stamp::new(
            SourceId::new(&format!("j1.a{}", i + 1)).unwrap(),
            t_ns,
            sequence,
        ),
        pressure_pa: 10_000.0,
        range_m: CHORDS[i],
        status: SampleStatus::VALID,
    }
}

fn cycle(t_ns: u64, sequence: u64) -> ActuatorCycle {
    ActuatorCycle {
        samples: (0..4)
            .map(|i| CycleEntry {
                sensor: format!("a{}", i + 1),
                sample: sample(i, t_ns, sequence),
            })
            .collect(),
    }
}

fn inbound(key: &KeyExpr, payload: Vec<u8>) -> Inbound {
    Inbound {
        envelope: Envelope {
            key: key.as_str().to_owned(),
            payload,
            received_ns: T0 + 2 * MS,
        },
        route: Route::Zenoh,
    }
}

fn cycle_key() -> KeyExpr {
    keys::raw_cycle("lab", "j1").unwrap()
}

fn poses(engine: &mut FusionEngine, now_ns: u64) -> Vec<softmesh_schema::JointPose> {
    let mut out = Vec::new();
    engine.poll(now_ns, &mut out);
    out.into_iter()
        .filter(|o| o.device == "j1")
        .filter_map(|o| match o.message {
            FusedMessage::Pose(p) => Some(p),
            _ => None,
        })
        .collect()
}

#[test]
fn a_cycle_feeds_every_entry_to_the_engine_and_the_joint_is_fused() {
    let (mut engine, mut clock) = (engine(), SourceClock::default());
    for k in 0..3u64 {
        let payload = codec::encode(&cycle(T0 + k * 10 * MS, k + 1)).unwrap();
        ingest(&mut engine, &mut clock, &inbound(&cycle_key(), payload)).unwrap();
    }
    let poses = poses(&mut engine, T0 + 30 * MS);
    assert_eq!(poses.len(), 3, "one pose per complete cycle");
    assert_eq!(poses[2].stamp.timestamp_ns, T0 + 20 * MS);
    assert_eq!(poses[2].inputs.len(), 4);
    assert_eq!(poses[2].inputs[3].source.as_str(), "j1.a4");
    let stats = engine.stats();
    let good: u64 = stats.streams.iter().map(|s| s.good).sum();
    assert_eq!(good, 12, "every entry counted as a sample: {stats:?}");
    assert!(clock.offset_ns().is_some(), "the clock observed the cycle");
}

#[test]
fn a_cycle_and_single_samples_of_one_joint_fuse_together() {
    let (mut engine, mut clock) = (engine(), SourceClock::default());
    let mut partial = cycle(T0, 1);
    let last = partial.samples.pop().unwrap();
    let payload = codec::encode(&partial).unwrap();
    ingest(&mut engine, &mut clock, &inbound(&cycle_key(), payload)).unwrap();
    assert!(
        poses(&mut engine, T0 + MS).is_empty(),
        "three of four actuators"
    );
    let key = keys::raw("lab", "j1", &last.sensor).unwrap();
    let payload = codec::encode(&last.sample).unwrap();
    ingest(&mut engine, &mut clock, &inbound(&key, payload)).unwrap();
    assert_eq!(poses(&mut engine, T0 + MS).len(), 1);
}

#[test]
fn undecodable_or_misplaced_cycles_are_errors() {
    let (mut engine, mut clock) = (engine(), SourceClock::default());
    let good = codec::encode(&cycle(T0, 1)).unwrap();
    let mut truncated = good.clone();
    truncated.pop();
    let mut trailing = good.clone();
    trailing.push(0);
    let mut nan = good.clone();
    // Entry 0: count 1, sensor 3, source 6, timestamp 9, sequence 1.
    let pressure = 2 + 1 + 3 + 6 + 9 + 1;
    nan[pressure..pressure + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    for (payload, what) in [
        (truncated, "truncated"),
        (trailing, "trailing"),
        (nan, "NaN"),
    ] {
        let err = ingest(&mut engine, &mut clock, &inbound(&cycle_key(), payload)).unwrap_err();
        assert!(!err.is_empty(), "{what}");
    }
    // A cycle on a sensor key, a sample on the cycle key.
    let a1 = keys::raw("lab", "j1", "a1").unwrap();
    assert!(ingest(&mut engine, &mut clock, &inbound(&a1, good.clone())).is_err());
    let single = codec::encode(&sample(0, T0, 1)).unwrap();
    assert!(ingest(&mut engine, &mut clock, &inbound(&cycle_key(), single)).is_err());
    let health = keys::health("lab", "edge").unwrap();
    assert!(ingest(&mut engine, &mut clock, &inbound(&health, good)).is_err());
    assert!(poses(&mut engine, T0 + MS).is_empty());
    let stats = engine.stats();
    assert_eq!(stats.streams.iter().map(|s| s.good).sum::<u64>(), 0);
}
