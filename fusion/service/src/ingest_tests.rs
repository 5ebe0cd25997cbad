//! Unit tests of [`super::ingest`]: raw payloads by key and kind, cycles
//! included, reach the engine; anything else is undecodable.

use softmesh_fusion::engine_config::parse_engine_config;
use softmesh_fusion::model::ModelCalibration;
use softmesh_fusion::FusedMessage;
use softmesh_schema::{BusCycle, CycleEntry, DeviceCycle, SampleStatus, SourceId, Stamp};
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

/// Joints j1 and j2.
fn two_joint_engine() -> FusionEngine {
    let cal = ModelCalibration::default();
    let config = parse_engine_config(
        "[[joints]]\ndevice = \"j1\"\n[[joints]]\ndevice = \"j2\"\n",
        &cal,
    )
    .unwrap();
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

/// Every device is taken on every route.
fn every(_: &str, _: Route) -> bool {
    true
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
        ingest(
            &mut engine,
            &mut clock,
            &inbound(&cycle_key(), payload),
            every,
        )
        .unwrap();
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
    ingest(
        &mut engine,
        &mut clock,
        &inbound(&cycle_key(), payload),
        every,
    )
    .unwrap();
    assert!(
        poses(&mut engine, T0 + MS).is_empty(),
        "three of four actuators"
    );
    let key = keys::raw("lab", "j1", &last.sensor).unwrap();
    let payload = codec::encode(&last.sample).unwrap();
    ingest(&mut engine, &mut clock, &inbound(&key, payload), every).unwrap();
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
        let err = ingest(
            &mut engine,
            &mut clock,
            &inbound(&cycle_key(), payload),
            every,
        )
        .unwrap_err();
        assert!(!err.is_empty(), "{what}");
    }
    // A cycle on a sensor key, a sample on the cycle key.
    let a1 = keys::raw("lab", "j1", "a1").unwrap();
    assert!(ingest(&mut engine, &mut clock, &inbound(&a1, good.clone()), every).is_err());
    let single = codec::encode(&sample(0, T0, 1)).unwrap();
    assert!(ingest(
        &mut engine,
        &mut clock,
        &inbound(&cycle_key(), single),
        every
    )
    .is_err());
    let health = keys::health("lab", "edge").unwrap();
    assert!(ingest(&mut engine, &mut clock, &inbound(&health, good), every).is_err());
    assert!(poses(&mut engine, T0 + MS).is_empty());
    let stats = engine.stats();
    assert_eq!(stats.streams.iter().map(|s| s.good).sum::<u64>(), 0);
}

/// Joint `device`'s cycle (sources `<device>.a1`..).
fn cycle_of(device: &str, t_ns: u64, sequence: u64) -> ActuatorCycle {
    let mut cycle = cycle(t_ns, sequence);
    for entry in &mut cycle.samples {
        let source = format!("{device}.{}", entry.sensor);
        entry.sample.stamp.source = SourceId::new(&source).unwrap();
    }
    cycle
}

fn bus(devices: &[&str], t_ns: u64, sequence: u64) -> Vec<u8> {
    codec::encode(&BusCycle {
        devices: devices
            .iter()
            .map(|device| DeviceCycle {
                device: (*device).to_owned(),
                cycle: cycle_of(device, t_ns, sequence),
            })
            .collect(),
    })
    .unwrap()
}

fn poses_by_device(engine: &mut FusionEngine, now_ns: u64) -> Vec<String> {
    let mut out = Vec::new();
    engine.poll(now_ns, &mut out);
    out.into_iter()
        .filter(|o| matches!(o.message, FusedMessage::Pose(_)))
        .map(|o| o.device)
        .collect()
}

#[test]
fn a_bus_cycle_feeds_every_joint_it_holds_to_the_engine() {
    let (mut engine, mut clock) = (two_joint_engine(), SourceClock::default());
    let key = keys::bus_cycle("lab", "edge-1").unwrap();
    for k in 0..2u64 {
        let payload = bus(&["j1", "j2"], T0 + k * 10 * MS, k + 1);
        ingest(&mut engine, &mut clock, &inbound(&key, payload), every).unwrap();
    }
    let mut devices = poses_by_device(&mut engine, T0 + 20 * MS);
    devices.sort();
    assert_eq!(
        devices,
        ["j1", "j1", "j2", "j2"],
        "a pose per joint per cycle"
    );
    let good: u64 = engine.stats().streams.iter().map(|s| s.good).sum();
    assert_eq!(good, 16, "every entry of every device counted");
}

#[test]
fn a_bus_cycle_gives_only_the_devices_routed_over_its_transport() {
    let (mut engine, mut clock) = (two_joint_engine(), SourceClock::default());
    let key = keys::bus_cycle("lab", "edge-1").unwrap();
    // j1 is taken over Zenoh (the route of `inbound`), j2 over iceoryx2.
    let routes = |device: &str, route: Route| match device {
        "j1" => route == Route::Zenoh,
        _ => route == Route::Iceoryx2,
    };
    let payload = bus(&["j1", "j2", "j9"], T0, 1);
    ingest(&mut engine, &mut clock, &inbound(&key, payload), routes).unwrap();
    assert_eq!(poses_by_device(&mut engine, T0 + MS), ["j1"]);
    let stats = engine.stats();
    let bad: u64 = stats.streams.iter().map(|s| s.bad).sum();
    assert_eq!(bad, 0, "skipped devices are not bad input: {stats:?}");
}

#[test]
fn undecodable_or_misplaced_bus_cycles_are_errors() {
    let (mut engine, mut clock) = (two_joint_engine(), SourceClock::default());
    let key = keys::bus_cycle("lab", "edge-1").unwrap();
    let good = bus(&["j1"], T0, 1);
    let mut trailing = good.clone();
    trailing.push(0);
    assert!(ingest(&mut engine, &mut clock, &inbound(&key, trailing), every).is_err());
    let cycle_on_bus = codec::encode(&cycle(T0, 1)).unwrap();
    let err = ingest(&mut engine, &mut clock, &inbound(&key, cycle_on_bus), every).unwrap_err();
    assert!(err.contains("expected BusCycle"), "{err}");
    assert!(ingest(&mut engine, &mut clock, &inbound(&cycle_key(), good), every).is_err());
    assert!(poses_by_device(&mut engine, T0 + MS).is_empty());
}
