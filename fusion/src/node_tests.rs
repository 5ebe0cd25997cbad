//! Unit tests of [`super::FusionNode`]: raw payloads by key and kind,
//! cycles included, reach the engine with their receive times; anything
//! else is undecodable; no single message moves a clock or silences a
//! stream.

use softmesh_schema::{CycleEntry, SampleStatus, SourceId, Stamp};

use super::*;
use crate::engine_config::parse_engine_config;
use crate::model::ModelCalibration;

const MS: u64 = 1_000_000;
const T0: u64 = 1_700_000_000_000_000_000;
const CHORDS: [f32; 4] = [0.055, 0.050, 0.045, 0.050];

fn node_of(config: &str) -> FusionNode {
    let cal = ModelCalibration::default();
    let config = parse_engine_config(config, &cal).unwrap();
    FusionNode::new(FusionEngine::new(config, cal).unwrap()).unwrap()
}

fn engine() -> FusionNode {
    node_of("[[joints]]\ndevice = \"j1\"\n")
}

/// Joints j1 and j2.
fn two_joint_engine() -> FusionNode {
    node_of("[[joints]]\ndevice = \"j1\"\n[[joints]]\ndevice = \"j2\"\n")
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

/// Hands `payload` on `key` to the node over Zenoh, received 2 ms after
/// its cycle's stamp `t_ns`.
fn send(
    node: &mut FusionNode,
    key: &KeyExpr,
    payload: &[u8],
    t_ns: u64,
) -> Result<(), PayloadError> {
    node.handle_payload(Arrival {
        key: key.as_str(),
        payload,
        received_ns: t_ns + 2 * MS,
        via: Via::Zenoh,
    })
}

/// Every message the node hands out after applying `now_ns` (host clock).
fn transmitted(node: &mut FusionNode, now_ns: u64) -> Vec<Transmit> {
    node.handle_timeout(now_ns);
    std::iter::from_fn(|| node.poll_transmit()).collect()
}

fn cycle_key() -> KeyExpr {
    keys::raw_cycle("lab", "j1").unwrap()
}

fn poses(node: &mut FusionNode, now_ns: u64) -> Vec<softmesh_schema::JointPose> {
    transmitted(node, now_ns)
        .into_iter()
        .filter(|o| o.device == "j1")
        .filter_map(|o| match o.message {
            FusedMessage::Pose(p) => Some(p),
            _ => None,
        })
        .collect()
}

#[test]
fn a_cycle_feeds_every_entry_to_the_engine_and_the_joint_is_fused() {
    let mut node = engine();
    for k in 0..3u64 {
        let t = T0 + k * 10 * MS;
        let payload = codec::encode(&cycle(t, k + 1)).unwrap();
        send(&mut node, &cycle_key(), &payload, t).unwrap();
    }
    let poses = poses(&mut node, T0 + 30 * MS);
    assert_eq!(poses.len(), 3, "one pose per complete cycle");
    assert_eq!(poses[2].stamp.timestamp_ns, T0 + 20 * MS);
    assert_eq!(poses[2].inputs.len(), 4);
    assert_eq!(poses[2].inputs[3].source.as_str(), "j1.a4");
    let stats = node.engine().stats();
    let good: u64 = stats.streams.iter().map(|s| s.good).sum();
    assert_eq!(good, 12, "every entry counted as a sample: {stats:?}");
}

#[test]
fn a_cycle_and_single_samples_of_one_joint_fuse_together() {
    let mut node = engine();
    let mut partial = cycle(T0, 1);
    let last = partial.samples.pop().unwrap();
    let payload = codec::encode(&partial).unwrap();
    send(&mut node, &cycle_key(), &payload, T0).unwrap();
    assert!(
        poses(&mut node, T0 + MS).is_empty(),
        "three of four actuators"
    );
    let key = keys::raw("lab", "j1", &last.sensor).unwrap();
    let payload = codec::encode(&last.sample).unwrap();
    send(&mut node, &key, &payload, T0).unwrap();
    assert_eq!(poses(&mut node, T0 + MS).len(), 1);
}

#[test]
fn undecodable_or_misplaced_cycles_are_errors_and_counted() {
    let mut node = engine();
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
        let err = send(&mut node, &cycle_key(), &payload, T0).unwrap_err();
        assert!(matches!(err, PayloadError::Codec(_)), "{what}: {err}");
    }
    // A cycle on a sensor key, a sample on the cycle key, a non-raw key.
    let a1 = keys::raw("lab", "j1", "a1").unwrap();
    assert!(matches!(
        send(&mut node, &a1, &good, T0),
        Err(PayloadError::WrongKind { .. })
    ));
    let single = codec::encode(&sample(0, T0, 1)).unwrap();
    assert!(send(&mut node, &cycle_key(), &single, T0).is_err());
    let health = keys::health("lab", "edge").unwrap();
    assert!(matches!(
        send(&mut node, &health, &good, T0),
        Err(PayloadError::NotRaw(_))
    ));
    let bad_key = node.handle_payload(Arrival {
        key: "softmesh/lab/raw/j1/a1/extra/**",
        payload: &single,
        received_ns: T0,
        via: Via::Zenoh,
    });
    assert!(matches!(bad_key, Err(PayloadError::Key(_))), "{bad_key:?}");
    assert!(poses(&mut node, T0 + MS).is_empty());
    assert_eq!(node.counts().undecodable, 7);
    assert_eq!(node.counts().received, [7, 0]);
    let stats = node.engine().stats();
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

fn poses_by_device(node: &mut FusionNode, now_ns: u64) -> Vec<String> {
    transmitted(node, now_ns)
        .into_iter()
        .filter(|o| matches!(o.message, FusedMessage::Pose(_)))
        .map(|o| o.device)
        .collect()
}

#[test]
fn a_bus_cycle_feeds_every_joint_it_holds_to_the_engine() {
    let mut node = two_joint_engine();
    let key = keys::bus_cycle("lab", "edge-1").unwrap();
    for k in 0..2u64 {
        let t = T0 + k * 10 * MS;
        send(&mut node, &key, &bus(&["j1", "j2"], t, k + 1), t).unwrap();
    }
    let mut devices = poses_by_device(&mut node, T0 + 20 * MS);
    devices.sort();
    assert_eq!(
        devices,
        ["j1", "j1", "j2", "j2"],
        "a pose per joint per cycle"
    );
    let good: u64 = node.engine().stats().streams.iter().map(|s| s.good).sum();
    assert_eq!(good, 16, "every entry of every device counted");
}

#[test]
fn a_bus_cycle_gives_only_the_devices_routed_over_its_transport() {
    let mut node = two_joint_engine();
    let key = keys::bus_cycle("lab", "edge-1").unwrap();
    // j1 is taken over Zenoh (the transport of `send`), j2 over iceoryx2.
    node.set_route("j1", Some(Via::Zenoh));
    node.set_route("j2", Some(Via::Iceoryx2));
    send(&mut node, &key, &bus(&["j1", "j2", "j9"], T0, 1), T0).unwrap();
    assert_eq!(poses_by_device(&mut node, T0 + MS), ["j1"]);
    let stats = node.engine().stats();
    let bad: u64 = stats.streams.iter().map(|s| s.bad).sum();
    assert_eq!(bad, 0, "skipped devices are not bad input: {stats:?}");
    assert_eq!(node.counts().other_route, 1, "j2's copy over Zenoh");
    assert_eq!(node.counts().not_ours, 1, "j9");
}

#[test]
fn undecodable_or_misplaced_bus_cycles_are_errors() {
    let mut node = two_joint_engine();
    let key = keys::bus_cycle("lab", "edge-1").unwrap();
    let good = bus(&["j1"], T0, 1);
    let mut trailing = good.clone();
    trailing.push(0);
    assert!(send(&mut node, &key, &trailing, T0).is_err());
    let cycle_on_bus = codec::encode(&cycle(T0, 1)).unwrap();
    let err = send(&mut node, &key, &cycle_on_bus, T0).unwrap_err();
    assert!(err.to_string().contains("expected BusCycle"), "{err}");
    assert!(send(&mut node, &cycle_key(), &good, T0).is_err());
    assert!(poses_by_device(&mut node, T0 + MS).is_empty());
}

/// Sends cycles `from..to` of j1 (10 ms apart from T0), each received 2 ms
/// after its stamp; returns the stamps of the poses fused meanwhile.
fn run_cycles(node: &mut FusionNode, from: u64, to: u64) -> Vec<u64> {
    let mut stamps = Vec::new();
    for k in from..to {
        let t = T0 + k * 10 * MS;
        let payload = codec::encode(&cycle(t, k + 1)).unwrap();
        send(node, &cycle_key(), &payload, t).unwrap();
        stamps.extend(poses(node, t + 2 * MS).iter().map(|p| p.stamp.timestamp_ns));
    }
    stamps
}

#[test]
fn one_far_future_sample_is_refused_and_freezes_nothing() {
    let mut node = engine();
    assert_eq!(run_cycles(&mut node, 0, 10).len(), 10);
    // a1's own source, the next sequence, stamped an hour ahead.
    let forged = sample(0, T0 + 3_600_000 * MS, 11);
    let key = keys::raw("lab", "j1", "a1").unwrap();
    send(
        &mut node,
        &key,
        &codec::encode(&forged).unwrap(),
        T0 + 100 * MS,
    )
    .unwrap();
    let after = run_cycles(&mut node, 10, 30);
    assert_eq!(after.len(), 20, "every later cycle fused: {after:?}");
    let a1 = &node.engine().stats().streams[0];
    assert_eq!((a1.ahead, a1.good), (1, 30), "{a1:?}");
    let answers = node
        .handle_query(T0 + 302 * MS, "", |k| k.as_str().ends_with("/pose"))
        .unwrap();
    let (pose, age) = answers[0].found.clone().unwrap();
    assert_eq!(
        pose.stamp().timestamp_ns,
        T0 + 290 * MS,
        "not the forged time"
    );
    // Ages are on the source's time base: the least transport delay (2 ms
    // here) is part of the clock offset, not of the age.
    assert_eq!(age, 10 * MS, "the true age");
}

#[test]
fn one_far_past_sample_is_refused_as_late() {
    let mut node = engine();
    run_cycles(&mut node, 0, 10);
    let key = keys::raw("lab", "j1", "a2").unwrap();
    let old = codec::encode(&sample(1, T0 - 3_600_000 * MS, 11)).unwrap();
    send(&mut node, &key, &old, T0 + 100 * MS).unwrap();
    assert_eq!(run_cycles(&mut node, 10, 20).len(), 10);
    assert_eq!(node.engine().stats().streams[1].late, 1);
}

#[test]
fn a_jumped_sequence_does_not_silence_its_stream() {
    let mut node = engine();
    run_cycles(&mut node, 0, 10);
    let key = keys::raw("lab", "j1", "a3").unwrap();
    let jumped = codec::encode(&sample(2, T0 + 95 * MS, 1 << 62)).unwrap();
    send(&mut node, &key, &jumped, T0 + 95 * MS).unwrap();
    let after = run_cycles(&mut node, 10, 30);
    assert_eq!(after.len(), 20, "every later cycle fused: {after:?}");
}

#[test]
fn a_replay_started_again_is_fused_again_after_its_clock_rebases() {
    let mut node = engine();
    // A log longer than the copy horizon (1.28 s): when it starts again,
    // its first samples are not taken for copies of the first run's.
    let cycles = 128;
    run_cycles(&mut node, 0, cycles);
    // The same log again: stamps and sequences from the start, received
    // from 0.1 s after its end on.
    let again = T0 + (cycles * 10 + 100) * MS;
    let mut fused = Vec::new();
    for k in 0..cycles {
        let t = T0 + k * 10 * MS;
        let payload = codec::encode(&cycle(t, k + 1)).unwrap();
        node.handle_payload(Arrival {
            key: cycle_key().as_str(),
            payload: &payload,
            received_ns: again + k * 10 * MS,
            via: Via::Zenoh,
        })
        .unwrap();
        fused.extend(poses(&mut node, again + k * 10 * MS));
    }
    // Per actuator the first REBASE_AFTER − 1 samples are late; the
    // (REBASE_AFTER)th re-bases its source's clock.
    let skipped = u64::from(crate::clock::REBASE_AFTER) - 1;
    assert_eq!(fused.len() as u64, cycles - skipped, "{:?}", fused.len());
    assert_eq!(fused[0].stamp.timestamp_ns, T0 + skipped * 10 * MS);
}

#[test]
fn copies_over_a_lagging_second_route_are_duplicates_and_never_rebase_the_clock() {
    let mut node = engine();
    // Every cycle comes twice: over iceoryx2 on time, and over Zenoh 0.7 s
    // later (behind the source's progress by more than `stale_after_ms`,
    // and by more sequences than the duplicate window holds), ten cycles
    // at a time, as during a route switch under load.
    let lag = 70u64;
    let mut fused = Vec::new();
    for k in 0..300u64 {
        let t = T0 + k * 10 * MS;
        let payload = codec::encode(&cycle(t, k + 1)).unwrap();
        node.handle_payload(Arrival {
            key: cycle_key().as_str(),
            payload: &payload,
            received_ns: t + 2 * MS,
            via: Via::Iceoryx2,
        })
        .unwrap();
        if k >= lag && k % 10 == 9 {
            for c in k - lag - 9..=k - lag {
                let copy = codec::encode(&cycle(T0 + c * 10 * MS, c + 1)).unwrap();
                node.handle_payload(Arrival {
                    key: cycle_key().as_str(),
                    payload: &copy,
                    received_ns: t + 3 * MS,
                    via: Via::Zenoh,
                })
                .unwrap();
            }
        }
        fused.extend(poses(&mut node, t + 4 * MS));
    }
    assert_eq!(fused.len(), 300, "every cycle fused once");
    let stamps: Vec<u64> = fused.iter().map(|p| p.stamp.timestamp_ns).collect();
    assert!(stamps.windows(2).all(|w| w[0] < w[1]), "{stamps:?}");
    for stream in &node.engine().stats().streams {
        assert_eq!(
            (stream.good, stream.duplicates, stream.late, stream.restarts),
            (300, 230, 0, 0),
            "each copy a duplicate, none late, the clock never re-based: {stream:?}"
        );
    }
}

#[test]
fn an_agent_whose_clock_lags_ages_on_its_own_time_base() {
    let mut node = two_joint_engine();
    let key = keys::bus_cycle("lab", "edge-1").unwrap();
    let mut degraded = 0;
    for k in 0..100u64 {
        let rx = T0 + k * 10 * MS;
        // j1's boards run on the host's time, j2's 0.5 s behind.
        send(&mut node, &key, &bus(&["j1"], rx, k + 1), rx).unwrap();
        send(&mut node, &key, &bus(&["j2"], rx - 500 * MS, k + 1), rx).unwrap();
        degraded += transmitted(&mut node, rx + 2 * MS)
            .iter()
            .filter(|t| t.message.quality() != softmesh_schema::Quality::Ok)
            .count();
    }
    assert_eq!(degraded, 0, "neither joint is stale");
    assert!(node.engine().stats().stale_devices.is_empty());
}

#[test]
fn queries_answer_the_true_age_and_relative_times_never_wrap() {
    let mut node = engine();
    run_cycles(&mut node, 0, 10);
    let pose = |k: &KeyExpr| k.as_str().ends_with("/pose");
    let now = T0 + 92 * MS + 500 * MS;
    let answers = node.handle_query(now, "", pose).unwrap();
    assert_eq!(answers[0].found.as_ref().unwrap().1, 500 * MS);
    let answers = node.handle_query(now, "at=-1e308", pose).unwrap();
    assert!(answers[0].found.is_err(), "before the history: {answers:?}");
    assert!(node.handle_query(now, "at=soon", pose).is_err());
}

#[test]
fn a_silent_serial_board_turns_its_fingers_and_grasp_degraded() {
    let mut node = node_of("[[grippers]]\ndevice = \"gripper\"\n");
    let cal = ModelCalibration::default();
    let mut quality = std::collections::BTreeMap::new();
    for k in 0..20u64 {
        let t = T0 + k * 10 * MS;
        for finger in ["finger_a", "finger_b"] {
            let sample = ResistanceSample {
                stamp: Stamp::new(SourceId::new("board").unwrap(), t, k + 1),
                pressure_pa: 20_000.0,
                resistances_ohm: cal
                    .finger
                    .segments
                    .iter()
                    .map(|s| s.r0_ohm as f32 * 1.05)
                    .collect(),
                status: SampleStatus::VALID,
            };
            let key = keys::raw("lab", "gripper", finger).unwrap();
            send(&mut node, &key, &codec::encode(&sample).unwrap(), t).unwrap();
        }
        transmitted(&mut node, t + 2 * MS);
    }
    // Silence: 0.3 s (stale_after) after the last row, every device is degraded.
    let last = T0 + 190 * MS + 2 * MS;
    for t in transmitted(&mut node, last + 301 * MS) {
        quality.insert(t.device.clone(), t.message.quality());
    }
    for device in ["gripper", "gripper.finger_a", "gripper.finger_b"] {
        assert_eq!(
            quality.get(device),
            Some(&softmesh_schema::Quality::Degraded),
            "{device}: {quality:?}"
        );
    }
    let answers = node
        .handle_query(last + 400 * MS, "", |k| k.as_str().ends_with("/shape"))
        .unwrap();
    for answer in answers {
        let (message, age) = answer.found.unwrap();
        assert_eq!(message.quality(), softmesh_schema::Quality::Degraded);
        assert_eq!(age, 400 * MS, "{}", answer.key);
    }
}

#[test]
fn samples_that_never_arrive_are_counted_lost_and_late_ones_are_not() {
    let mut node = engine();
    let key = keys::raw("lab", "j1", "a1").unwrap();
    let mut late_by_stamp = None;
    for k in 0..100u64 {
        let t = T0 + k * 10 * MS;
        match k % 10 {
            // Never sent.
            3 => continue,
            // Sent two cycles late: out of order, not lost.
            5 => {}
            7 => {
                let s5 = sample(0, t - 20 * MS, k - 1);
                send(&mut node, &key, &codec::encode(&s5).unwrap(), t).unwrap();
            }
            _ => {}
        }
        if k % 10 == 5 {
            continue;
        }
        if k == 50 {
            // Its own copy stamped an hour back first: late, and then the
            // genuine one: neither is lost.
            let old = sample(0, t - 3_600_000 * MS, k + 1);
            late_by_stamp = Some(old.clone());
            send(&mut node, &key, &codec::encode(&old).unwrap(), t).unwrap();
        }
        let s = sample(0, t, k + 1);
        send(&mut node, &key, &codec::encode(&s).unwrap(), t).unwrap();
    }
    assert!(late_by_stamp.is_some());
    let a1 = &node.engine().stats().streams[0];
    assert_eq!(a1.lost, 10, "one in ten never sent: {a1:?}");
    assert_eq!((a1.out_of_order, a1.late), (10, 1), "{a1:?}");
}

#[test]
fn a_sample_refused_as_too_late_fills_its_gap() {
    let mut node = engine();
    let key = keys::raw("lab", "j1", "a1").unwrap();
    for k in (0..20u64).filter(|&k| k != 9) {
        let t = T0 + k * 10 * MS;
        send(
            &mut node,
            &key,
            &codec::encode(&sample(0, t, k + 1)).unwrap(),
            t,
        )
        .unwrap();
    }
    assert_eq!(node.engine().stats().streams[0].lost, 1);
    // Sequence 10 (cycle 9) arrives stamped an hour back: refused as late,
    // but it did arrive.
    let late = sample(0, T0 - 3_600_000 * MS, 10);
    send(
        &mut node,
        &key,
        &codec::encode(&late).unwrap(),
        T0 + 200 * MS,
    )
    .unwrap();
    let a1 = &node.engine().stats().streams[0];
    assert_eq!((a1.late, a1.lost), (1, 0), "{a1:?}");
}

#[test]
fn every_sample_lands_in_exactly_one_counter() {
    let mut node = engine();
    let mut sent = [0u64; 4];
    let mut send_one = |node: &mut FusionNode, i: usize, sample: &ActuatorSample, rx: u64| {
        let key = keys::raw("lab", "j1", format!("a{}", i + 1)).unwrap();
        send(node, &key, &codec::encode(sample).unwrap(), rx - 2 * MS).unwrap();
        sent[i] += 1;
    };
    // The cycles each stream never got: lost when sent cycles surround them.
    let mut never_sent: Vec<(usize, u64)> = Vec::new();
    for k in 0..200u64 {
        let t = T0 + k * 10 * MS;
        for i in 0..4 {
            let s = sample(i, t, k + 1);
            match (k * 7 + i as u64) % 23 {
                0 => {
                    never_sent.push((i, k));
                    continue;
                }
                1 => send_one(&mut node, i, &s, t + 2 * MS), // repeated below
                2 => send_one(&mut node, i, &sample(i, t + 3_600_000 * MS, k + 1), t), // ahead
                3 => send_one(&mut node, i, &sample(i, t - 3_600_000 * MS, k + 1), t), // late
                4 => {
                    let mut bad = s.clone();
                    bad.status = SampleStatus::INVALID_RANGE;
                    send_one(&mut node, i, &bad, t + 2 * MS);
                    continue;
                }
                _ => {}
            }
            send_one(&mut node, i, &s, t + 2 * MS);
        }
        node.handle_timeout(t + 3 * MS);
        while node.poll_transmit().is_some() {}
    }
    let stats = node.engine().stats();
    for (i, s) in stats.streams.iter().enumerate() {
        let refused = s.bad + s.duplicates + s.out_of_order + s.late + s.ahead;
        assert_eq!(
            s.good + refused,
            sent[i],
            "a{}: every sample counted once: {s:?}",
            i + 1
        );
        assert_eq!(
            s.good,
            s.fused + s.superseded + s.behind_set + s.pending,
            "a{}: every accepted sample fused, dropped by the aligner or waiting: {s:?}",
            i + 1
        );
        assert!(
            s.duplicates > 0 && s.ahead > 0 && s.late > 0 && s.bad > 0,
            "{s:?}"
        );
        assert!(
            s.superseded > 0,
            "lost partners leave samples behind: {s:?}"
        );
        // Forged stamps re-base the clock now and then: the sequences go
        // on, and so does the count.
        let surrounded = never_sent
            .iter()
            .filter(|&&(stream, k)| stream == i && k > 0 && k < 199)
            .count();
        assert_eq!(
            s.lost,
            surrounded as u64,
            "a{}: exactly the samples never sent counted lost: {s:?}",
            i + 1
        );
    }
}

#[test]
fn a_reading_whose_pressure_alone_is_flagged_still_gives_the_pose_but_no_wrench() {
    let mut node = engine();
    let mut fused = Vec::new();
    for (k, status) in [
        SampleStatus::VALID,
        SampleStatus::INVALID_PRESSURE,
        SampleStatus::INVALID_RANGE,
        SampleStatus::INVALID_PRESSURE | SampleStatus::SENSOR_FAULT,
    ]
    .into_iter()
    .enumerate()
    {
        let t = T0 + k as u64 * 10 * MS;
        let mut cycle = cycle(t, k as u64 + 1);
        cycle.samples[2].sample.status = status;
        if status == SampleStatus::INVALID_PRESSURE {
            // A flagged pressure may read anything: it is not used.
            cycle.samples[2].sample.pressure_pa = -1e9;
        }
        send(&mut node, &cycle_key(), &codec::encode(&cycle).unwrap(), t).unwrap();
        fused.extend(
            transmitted(&mut node, t + 2 * MS)
                .into_iter()
                .map(|t| (k, t.message.kind(), t.message.quality())),
        );
    }
    use softmesh_schema::Quality::Ok as OK;
    assert_eq!(
        fused,
        [
            (0, FusedKind::Pose, OK),
            (0, FusedKind::Wrench, OK),
            (1, FusedKind::Pose, OK),
        ],
        "a pressure flag costs the wrench only; a range flag or a fault costs the set"
    );
    let stats = node.engine().stats();
    assert_eq!(stats.streams[2].pressure_flagged, 1);
    assert_eq!(
        stats.streams[2].bad, 2,
        "the range flag and the fault refused"
    );
    assert_eq!(stats.fused.wrench_without_pressure, 1);
}

#[test]
fn samples_lost_in_a_backlog_are_counted_once_the_source_is_heard_again() {
    let mut node = engine();
    let key = keys::raw("lab", "j1", "a1").unwrap();
    // 200 samples stamped 1 ms apart arrive ever later (a backlog building
    // up), then 100 are dropped, then samples stamped on time again.
    for k in 0..200u64 {
        let t = T0 + k * MS;
        send(
            &mut node,
            &key,
            &codec::encode(&sample(0, t, k + 1)).unwrap(),
            t + k * 5 * MS,
        )
        .unwrap();
    }
    let resumed = T0 + 200 * 5 * MS + 500 * MS;
    for j in 0..12u64 {
        let t = resumed + j * 100 * MS;
        send(
            &mut node,
            &key,
            &codec::encode(&sample(0, t, 301 + j)).unwrap(),
            t,
        )
        .unwrap();
    }
    let a1 = &node.engine().stats().streams[0];
    assert_eq!(a1.lost, 100, "{a1:?}");
}

mod calibration_push {
    use super::*;

    /// Sends cycles at 10 ms from cycle `from` to `to` (exclusive) and
    /// returns the poses handed out.
    fn run_cycles(node: &mut FusionNode, from: u64, to: u64) -> Vec<Transmit> {
        let mut out = Vec::new();
        for n in from..to {
            let t = T0 + n * 10 * MS;
            send(node, &cycle_key(), &codec::encode(&cycle(t, n)).unwrap(), t).unwrap();
            out.extend(transmitted(node, t + 2 * MS));
        }
        out
    }

    #[test]
    fn a_pushed_calibration_marks_every_output_from_the_next_cycle_on_and_the_past_keeps_the_old_id(
    ) {
        let mut node = engine();
        let old = node.calibration().id;
        let before = run_cycles(&mut node, 0, 20);
        assert!(before.len() >= 20);
        assert!(before.iter().all(|t| t.message.calibration() == old));

        let new = node
            .push_calibration(b"[joint]\npitch_diameter_m = 0.06\n")
            .unwrap();
        assert_ne!(new, old);
        assert_eq!(node.calibration().id, old, "staged, not yet in force");
        let after = run_cycles(&mut node, 20, 40);
        assert!(after.len() >= 19, "{} outputs", after.len());
        assert!(
            after.iter().all(|t| t.message.calibration() == new),
            "every output after the boundary carries the new id"
        );
        assert_eq!(node.calibration().id, new);
        let in_force = node.calibrations.len();
        node.push_calibration(b"[joint]\npitch_diameter_m = 0.06\n")
            .unwrap();
        run_cycles(&mut node, 40, 42);
        assert_eq!(
            node.calibrations.len(),
            in_force,
            "a repeated push changes nothing"
        );

        // The state and the calibration of the past answer with the old id.
        let past = T0 + 100 * MS;
        let answers = node
            .handle_query(T0 + 400 * MS, &format!("at={past}"), |_| true)
            .unwrap();
        let (pose, _) = answers[0].found.as_ref().unwrap();
        assert_eq!(pose.calibration(), old);
        let switch_host = T0 + 200 * MS + 2 * MS;
        assert_eq!(node.calibration_at(switch_host - 1).id, old);
        assert_eq!(node.calibration_at(switch_host).id, new);
        let answer = node
            .handle_calibration_query(T0 + 400 * MS, &format!("at={past};format=toml"))
            .unwrap();
        assert_eq!(answer.calibration.id, old);
        assert_eq!(answer.format, crate::query::CalibrationFormat::Toml);
        let now = node.handle_calibration_query(T0 + 400 * MS, "").unwrap();
        assert_eq!(
            now.calibration.toml.as_deref(),
            Some("[joint]\npitch_diameter_m = 0.06\n")
        );
    }

    #[test]
    fn a_source_faster_than_the_cycle_gap_still_gets_the_new_calibration() {
        let mut node = engine();
        let new = node
            .push_calibration(b"[joint]\npitch_diameter_m = 0.06\n")
            .unwrap();
        let mut ids = Vec::new();
        for n in 0..(MAX_STAGED_SAMPLES / 4 + 20) {
            let t = T0 + n * MS;
            send(
                &mut node,
                &cycle_key(),
                &codec::encode(&cycle(t, n)).unwrap(),
                t,
            )
            .unwrap();
            ids.extend(
                transmitted(&mut node, t)
                    .iter()
                    .map(|t| t.message.calibration()),
            );
        }
        assert_eq!(
            node.calibration().id,
            new,
            "1 kHz cycles: put in force all the same"
        );
        let first_new = ids.iter().position(|&id| id == new).unwrap();
        assert!(ids[first_new..].iter().all(|&id| id == new));
    }

    #[test]
    fn a_calibration_that_does_not_fit_is_refused_and_the_old_one_stays() {
        let mut node = engine();
        let old = node.calibration().id;
        for bad in [
            &b"[joint]\nactuators = 3\n"[..],
            b"[joint]\npitch_diameter_m = -1\n",
            b"not toml at all [",
            b"\xff\xfe",
        ] {
            assert!(node.push_calibration(bad).is_err(), "{bad:?}");
        }
        let out = run_cycles(&mut node, 0, 5);
        assert!(out.iter().all(|t| t.message.calibration() == old));
        assert_eq!(node.calibration().id, old);
    }
}
