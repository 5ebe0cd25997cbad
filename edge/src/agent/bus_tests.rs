//! Tests of bus batching: when the held joint cycles go out as one
//! BusCycle.

use std::time::{Duration, Instant};

use softmesh_schema::{
    codec, ActuatorCycle, ActuatorSample, CycleEntry, SampleStatus, SourceId, Stamp,
};

use super::*;

const T0: u64 = 1_700_000_000_000_000_000;

fn ready(device: &str, sequence: u64) -> ReadyCycle {
    ReadyCycle {
        device: device.to_owned(),
        cycle: ActuatorCycle {
            samples: vec![CycleEntry {
                sensor: "a1".into(),
                sample: ActuatorSample {
                    stamp: Stamp::new(
                        SourceId::new(&format!("{device}.a1")).unwrap(),
                        T0,
                        sequence,
                    ),
                    pressure_pa: 10_000.0,
                    range_m: 0.05,
                    status: SampleStatus::VALID,
                },
            }],
        },
    }
}

fn devices(bus: &BusCycle) -> Vec<&str> {
    bus.devices.iter().map(|d| d.device.as_str()).collect()
}

/// A batcher that has seen one bus cycle of `joints`.
fn warmed_up(joints: &[&str], now: Instant) -> BusBatcher {
    let mut batcher = BusBatcher::new();
    let mut out = Vec::new();
    for joint in joints {
        batcher.push(ready(joint, 0), now, &mut out);
    }
    batcher.flush(&mut out);
    batcher
}

#[test]
fn a_bus_cycle_goes_out_when_every_known_joint_has_its_cycle() {
    let now = Instant::now();
    let mut batcher = warmed_up(&["j1", "j2", "j3"], now);
    let mut out = Vec::new();
    batcher.push(ready("j2", 1), now, &mut out);
    batcher.push(ready("j1", 1), now, &mut out);
    assert!(out.is_empty(), "two of three: {out:?}");
    assert_eq!(batcher.held(), 2);
    batcher.push(ready("j3", 1), now, &mut out);
    assert_eq!(out.len(), 1);
    assert_eq!(devices(&out[0]), ["j2", "j1", "j3"], "completion order");
    assert!(codec::encode(&out[0]).is_ok());
    assert_eq!(batcher.held(), 0);
}

#[test]
fn a_repeated_joint_closes_the_held_bus_cycle_and_starts_the_next() {
    let now = Instant::now();
    let mut batcher = warmed_up(&["j1", "j2"], now);
    let mut out = Vec::new();
    batcher.push(ready("j1", 1), now, &mut out);
    batcher.push(ready("j1", 2), now, &mut out);
    assert_eq!(out.len(), 1);
    assert_eq!(devices(&out[0]), ["j1"]);
    assert_eq!(out[0].devices[0].cycle.samples[0].sample.stamp.sequence, 1);
    assert_eq!(
        batcher.held(),
        1,
        "the second cycle starts the next bus cycle"
    );
}

#[test]
fn a_joint_silent_for_longer_than_forget_after_no_longer_holds_the_bus_back() {
    let start = Instant::now();
    let mut batcher = warmed_up(&["j1", "j2"], start);
    let later = start + FORGET_AFTER + Duration::from_millis(1);
    let mut out = Vec::new();
    batcher.push(ready("j1", 1), later, &mut out);
    assert_eq!(out.len(), 1, "j2 was forgotten: j1 alone is complete");
    assert_eq!(devices(&out[0]), ["j1"]);
}

#[test]
fn held_cycles_go_out_after_the_hold_limit_or_on_flush() {
    let now = Instant::now();
    let mut batcher = warmed_up(&["j1", "j2"], now).with_max_hold(Duration::from_millis(5));
    let mut out = Vec::new();
    batcher.push(ready("j1", 1), now, &mut out);
    batcher.flush_expired(now + Duration::from_millis(4), &mut out);
    assert!(out.is_empty());
    batcher.flush_expired(now + Duration::from_millis(5), &mut out);
    assert_eq!(out.len(), 1);
    batcher.flush_expired(now + Duration::from_millis(50), &mut out);
    assert_eq!(out.len(), 1, "nothing held, nothing published");
    batcher.push(ready("j2", 2), now, &mut out);
    batcher.flush(&mut out);
    assert_eq!(out.len(), 2);
    assert_eq!(devices(&out[1]), ["j2"]);
}

#[test]
fn no_bus_cycle_holds_more_than_max_devices() {
    let now = Instant::now();
    let names: Vec<String> = (0..=BusCycle::MAX_DEVICES)
        .map(|i| format!("j{i}"))
        .collect();
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    let mut batcher = warmed_up(&refs, now);
    let mut out = Vec::new();
    for name in &refs {
        batcher.push(ready(name, 1), now, &mut out);
    }
    assert_eq!(out.len(), 1, "the 65th joint closed a full bus cycle");
    batcher.flush(&mut out);
    assert_eq!(
        out.len(),
        2,
        "{} devices in one, the rest in the next",
        BusCycle::MAX_DEVICES
    );
    assert_eq!(out[0].devices.len(), BusCycle::MAX_DEVICES);
    assert!(out.iter().all(|bus| codec::encode(bus).is_ok()));
}
