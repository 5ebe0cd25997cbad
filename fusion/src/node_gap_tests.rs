//! Unit tests of [`super::FusionNode`] on outputs missing for lost inputs
//! ([`crate::gaps`]): the fused sequence of every (device, kind) skips the
//! instants that could not be fused, exactly as many as the engine counts
//! unfused, and goes on consecutively when nothing is lost.

use std::collections::{BTreeMap, BTreeSet};

use softmesh_schema::{FusedKind, Quality, SampleStatus, SourceId, Stamp};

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

fn send(node: &mut FusionNode, key: &KeyExpr, payload: &[u8], t_ns: u64) {
    node.handle_payload(Arrival {
        key: key.as_str(),
        payload,
        received_ns: t_ns + 2 * MS,
        via: Via::Zenoh,
    })
    .unwrap();
}

/// What a subscriber of every fused key saw: per (device, kind) the
/// sequences of the messages and their qualities.
#[derive(Default)]
struct Subscriber {
    sequences: BTreeMap<(String, FusedKind), Vec<u64>>,
    qualities: BTreeMap<(String, FusedKind), Vec<Quality>>,
    /// Each chain pose's inputs' timestamps (its joints' poses' stamps).
    chain_inputs: Vec<Vec<u64>>,
}

impl Subscriber {
    fn take(&mut self, node: &mut FusionNode, now_ns: u64) {
        node.handle_timeout(now_ns);
        while let Some(t) = node.poll_transmit() {
            if let crate::output::FusedMessage::Chain(chain) = &t.message {
                let times = chain.inputs.iter().map(|i| i.timestamp_ns).collect();
                self.chain_inputs.push(times);
            }
            let key = (t.device.clone(), t.message.kind());
            self.sequences
                .entry(key.clone())
                .or_default()
                .push(t.message.stamp().sequence);
            self.qualities
                .entry(key)
                .or_default()
                .push(t.message.quality());
        }
    }

    fn of(&self, device: &str, kind: FusedKind) -> &[u64] {
        self.sequences
            .get(&(device.to_owned(), kind))
            .map_or(&[], Vec::as_slice)
    }

    /// The cycle of each chain pose, once it is checked that all its
    /// inputs are of that one cycle.
    fn chain_cycles(&self) -> Vec<u64> {
        self.chain_inputs
            .iter()
            .map(|inputs| {
                assert!(
                    inputs.iter().all(|&t| t == inputs[0]),
                    "a chain pose of one cycle: {inputs:?}"
                );
                (inputs[0] - T0) / (10 * MS)
            })
            .collect()
    }

    /// Per step between two consecutive messages, the outputs missing
    /// before the later one, where any.
    fn gaps(&self, device: &str, kind: FusedKind) -> Vec<u64> {
        let sequences = self.of(device, kind);
        assert!(
            sequences.windows(2).all(|w| w[1] > w[0]),
            "{device} {kind:?}: strictly increasing: {sequences:?}"
        );
        sequences
            .windows(2)
            .map(|w| w[1] - w[0] - 1)
            .filter(|&g| g > 0)
            .collect()
    }
}

fn unfused(node: &FusionNode) -> BTreeMap<String, u64> {
    node.engine().stats().unfused.into_iter().collect()
}

fn actuator(device: &str, i: usize, t_ns: u64, sequence: u64) -> Vec<u8> {
    let sample = ActuatorSample {
        stamp: Stamp::new(
            SourceId::new(&format!("{device}.a{}", i + 1)).unwrap(),
            t_ns,
            sequence,
        ),
        pressure_pa: 10_000.0,
        range_m: CHORDS[i],
        status: SampleStatus::VALID,
    };
    codec::encode(&sample).unwrap()
}

/// Cycles `0..cycles` of `devices` (in that order each cycle), 10 ms
/// apart, each actuator on its own key; `lost` names the (device,
/// actuator, cycle) samples that never arrive.
fn run_joints(
    node: &mut FusionNode,
    devices: &[&str],
    cycles: u64,
    lost: &[(&str, usize, u64)],
) -> Subscriber {
    let lost: BTreeSet<(&str, usize, u64)> = lost.iter().copied().collect();
    let mut subscriber = Subscriber::default();
    for k in 0..cycles {
        let t = T0 + k * 10 * MS;
        for &device in devices {
            for i in 0..4 {
                if lost.contains(&(device, i, k)) {
                    continue;
                }
                let key = keys::raw("lab", device, format!("a{}", i + 1)).unwrap();
                send(node, &key, &actuator(device, i, t, k + 1), t);
            }
        }
        subscriber.take(node, t + 2 * MS);
    }
    subscriber
}

#[test]
fn a_lost_actuator_sample_makes_the_pose_sequence_skip_exactly_the_unfused_instants() {
    let mut clean = node_of("[[joints]]\ndevice = \"j1\"\n");
    let seen = run_joints(&mut clean, &["j1"], 60, &[]);
    assert_eq!(seen.of("j1", FusedKind::Pose).len(), 60);
    assert_eq!(seen.gaps("j1", FusedKind::Pose), Vec::<u64>::new());
    assert_eq!(seen.gaps("j1", FusedKind::Wrench), Vec::<u64>::new());
    assert!(unfused(&clean).is_empty(), "nothing lost, nothing unfused");

    let mut node = node_of("[[joints]]\ndevice = \"j1\"\n");
    // One sample of a3 (cycle 20); a1, the reference, twice in a row
    // (cycles 40, 41).
    let lost = [("j1", 2, 20), ("j1", 0, 40), ("j1", 0, 41)];
    let seen = run_joints(&mut node, &["j1"], 60, &lost);
    assert_eq!(seen.of("j1", FusedKind::Pose).len(), 57);
    assert_eq!(seen.gaps("j1", FusedKind::Pose), [1, 2]);
    assert_eq!(seen.gaps("j1", FusedKind::Wrench), [1, 2]);
    let poses = seen.of("j1", FusedKind::Pose);
    assert_eq!(
        poses[19] + 2,
        poses[20],
        "cycle 21's pose follows a gap of one"
    );
    assert_eq!(unfused(&node).get("j1"), Some(&3), "{:?}", unfused(&node));
    let stats = node.engine().stats();
    let lost: u64 = stats.streams.iter().map(|s| s.lost).sum();
    assert_eq!(lost, 3, "the inputs are counted lost too");
}

#[test]
fn a_free_running_joints_lost_sample_skips_every_instant_it_leaves_unfused() {
    // Each actuator samples 2.5 ms after the one before: sets are brought
    // to a1's stamps. A lost a3 sample leaves two of a1's instants
    // without a bracket of one period.
    let mut node = node_of("[[joints]]\ndevice = \"j1\"\n");
    let mut seen = Subscriber::default();
    for k in 0..60u64 {
        for i in 0..4 {
            if (i, k) == (2, 30) {
                continue;
            }
            let t = T0 + k * 10 * MS + i as u64 * 2_500_000;
            let key = keys::raw("lab", "j1", format!("a{}", i + 1)).unwrap();
            send(&mut node, &key, &actuator("j1", i, t, k + 1), t);
        }
        seen.take(&mut node, T0 + k * 10 * MS + 10 * MS);
    }
    let gaps = seen.gaps("j1", FusedKind::Pose);
    let unfused = unfused(&node).get("j1").copied().unwrap_or(0);
    assert_eq!(gaps.iter().sum::<u64>(), unfused);
    assert_eq!(unfused, 2, "a1's instants of cycles 30 and 31: {gaps:?}");
}

fn finger(t_ns: u64, sequence: u64) -> Vec<u8> {
    let cal = ModelCalibration::default();
    let sample = ResistanceSample {
        stamp: Stamp::new(SourceId::new("board").unwrap(), t_ns, sequence),
        pressure_pa: 20_000.0,
        resistances_ohm: cal
            .finger
            .segments
            .iter()
            .map(|s| s.r0_ohm as f32 * 1.05)
            .collect(),
        status: SampleStatus::VALID,
    };
    codec::encode(&sample).unwrap()
}

/// Rows `0..rows` of one board reading both fingers; `lost` names the
/// (finger, row) samples that never arrive.
fn run_gripper(node: &mut FusionNode, rows: u64, lost: &[(&str, u64)]) -> Subscriber {
    let mut subscriber = Subscriber::default();
    for k in 0..rows {
        let t = T0 + k * 10 * MS;
        for side in ["finger_a", "finger_b"] {
            if lost.contains(&(side, k)) {
                continue;
            }
            let key = keys::raw("lab", "gripper", side).unwrap();
            send(node, &key, &finger(t, k + 1), t);
        }
        subscriber.take(node, t + 2 * MS);
    }
    subscriber
}

#[test]
fn a_lost_finger_sample_makes_its_shape_and_the_grasp_skip_the_row() {
    let config = "[[grippers]]\ndevice = \"gripper\"\n";
    let mut clean = node_of(config);
    let seen = run_gripper(&mut clean, 40, &[]);
    assert_eq!(seen.of("gripper", FusedKind::Grasp).len(), 40);
    for (device, kind) in [
        ("gripper", FusedKind::Grasp),
        ("gripper.finger_a", FusedKind::Shape),
        ("gripper.finger_b", FusedKind::Contact),
    ] {
        assert_eq!(seen.gaps(device, kind), Vec::<u64>::new(), "{device}");
    }
    assert!(unfused(&clean).is_empty());

    let mut node = node_of(config);
    let lost = [("finger_b", 10), ("finger_a", 20), ("finger_a", 21)];
    let seen = run_gripper(&mut node, 40, &lost);
    assert_eq!(seen.gaps("gripper.finger_b", FusedKind::Shape), [1]);
    assert_eq!(seen.gaps("gripper.finger_b", FusedKind::Contact), [1]);
    assert_eq!(seen.gaps("gripper.finger_a", FusedKind::Shape), [2]);
    assert_eq!(seen.gaps("gripper", FusedKind::Grasp), [1, 2]);
    let expected: BTreeMap<String, u64> = [
        ("gripper".to_owned(), 3),
        ("gripper.finger_a".to_owned(), 2),
        ("gripper.finger_b".to_owned(), 1),
    ]
    .into();
    assert_eq!(unfused(&node), expected);
    let unpaired = node.engine().stats().fused.grasp_unpaired;
    assert_eq!(unpaired, 3, "finger_a's row 10, finger_b's rows 20 and 21");
}

const CHAIN: &str = "[[joints]]\ndevice = \"j1\"\n[[joints]]\ndevice = \"j2\"\n\
                     [[chains]]\ndevice = \"arm\"\njoints = [\"j1\", \"j2\"]\n";

#[test]
fn a_chain_skips_the_rounds_a_joint_left_unfused() {
    let mut clean = node_of(CHAIN);
    let seen = run_joints(&mut clean, &["j2", "j1"], 40, &[]);
    assert_eq!(seen.of("arm", FusedKind::Chain).len(), 40);
    assert_eq!(seen.gaps("arm", FusedKind::Chain), Vec::<u64>::new());

    // j2's pose of cycle 20 comes, j1's cannot: the chain has no pose of
    // cycle 20, and that of cycle 21 follows a gap of one.
    let mut node = node_of(CHAIN);
    let seen = run_joints(&mut node, &["j2", "j1"], 40, &[("j1", 1, 20)]);
    assert_eq!(seen.gaps("arm", FusedKind::Chain), [1]);
    assert_eq!(unfused(&node).get("arm"), Some(&1));
    assert_eq!(unfused(&node).get("j1"), Some(&1));
    let qualities = &seen.qualities[&("arm".to_owned(), FusedKind::Chain)];
    assert!(qualities.iter().all(|&q| q == Quality::Ok), "{qualities:?}");
}

#[test]
fn after_a_missing_joint_pose_every_chain_pose_joins_poses_of_one_cycle() {
    // Whichever joint comes first in each cycle and whichever loses its
    // pose of cycle 20: when j1's comes first and is missing, its pose of
    // cycle 21 meets j2's of cycle 20, which is let go (it was built from
    // two cycles, then stayed a cycle off for the rest of the run).
    for order in [["j1", "j2"], ["j2", "j1"]] {
        for missing in ["j1", "j2"] {
            let mut node = node_of(CHAIN);
            let seen = run_joints(&mut node, &order, 40, &[(missing, 1, 20)]);
            let case = format!("order {order:?}, {missing}'s pose of cycle 20 missing");
            assert_eq!(seen.of("arm", FusedKind::Chain).len(), 39, "{case}");
            assert_eq!(seen.gaps("arm", FusedKind::Chain), [1], "{case}");
            assert_eq!(unfused(&node).get("arm"), Some(&1), "{case}");
            let cycles = seen.chain_cycles();
            let expected: Vec<u64> = (0..40).filter(|&k| k != 20).collect();
            assert_eq!(cycles, expected, "{case}");
            let qualities = &seen.qualities[&("arm".to_owned(), FusedKind::Chain)];
            assert!(
                qualities.iter().all(|&q| q == Quality::Ok),
                "{case}: {qualities:?}"
            );
        }
    }
}

/// An edge agent's health report naming the last sequence of `streams`.
fn agent_health(streams: &[(&str, u64)]) -> Vec<u8> {
    let health = softmesh_schema::Health {
        stamp: Stamp::new(SourceId::new("edge-1").unwrap(), T0, 1),
        node: "edge-1".into(),
        uptime_s: 1.0,
        streams: streams
            .iter()
            .map(|&(stream, last)| softmesh_schema::StreamHealth {
                name: format!("{}{stream}", softmesh_schema::health::LAST_SEQUENCE),
                rate_hz: 0.0,
                good: last,
                bad: 0,
            })
            .collect(),
        buses: Vec::new(),
    };
    codec::encode(&health).unwrap()
}

fn lost(node: &FusionNode, sensor: &str) -> u64 {
    let stats = node.engine().stats();
    stats
        .streams
        .iter()
        .find(|s| s.device == "j1" && s.sensor == sensor)
        .map_or(0, |s| s.lost)
}

#[test]
fn a_lost_tail_is_counted_once_its_stream_is_silent_and_its_agent_names_the_last_sequence() {
    let mut node = node_of("[[joints]]\ndevice = \"j1\"\n");
    // 30 cycles; a2's last 5 samples (sequences 26..=30) never arrive.
    let tail: Vec<(&str, usize, u64)> = (25..30).map(|k| ("j1", 1, k)).collect();
    run_joints(&mut node, &["j1"], 30, &tail);
    let last_received = T0 + 29 * 10 * MS + 2 * MS;
    let report = agent_health(&[("j1/a1", 30), ("j1/a2", 30), ("j9/a1", 7)]);
    assert_eq!(
        node.handle_agent_health(last_received + 10 * MS, &report)
            .unwrap(),
        0,
        "not silent for stale_after yet: the tail may still be on its way"
    );
    assert_eq!(lost(&node, "a2"), 0, "no later sample revealed the gap");
    let silent = T0 + 25 * 10 * MS + 2 * MS + 301 * MS;
    assert_eq!(node.handle_agent_health(silent, &report).unwrap(), 5);
    assert_eq!(lost(&node, "a2"), 5, "exactly the tail");
    assert_eq!(lost(&node, "a1"), 0, "a1's last sample came");
    assert_eq!(
        node.handle_agent_health(silent + 500 * MS, &report)
            .unwrap(),
        0
    );
    assert_eq!(lost(&node, "a2"), 5, "counted once");
    // They come after all (a backlog): taken as usual, no longer lost.
    let key = keys::raw("lab", "j1", "a2").unwrap();
    for k in 25..30u64 {
        let payload = actuator("j1", 1, T0 + k * 10 * MS, k + 1);
        let ingested = node.handle_payload(Arrival {
            key: key.as_str(),
            payload: &payload,
            received_ns: silent + 600 * MS,
            via: Via::Zenoh,
        });
        assert!(ingested.is_ok());
    }
    assert_eq!(lost(&node, "a2"), 0, "the backlog arrived");
    let a2 = node.engine().stats().streams[1].clone();
    assert_eq!((a2.sensor.as_str(), a2.good), ("a2", 30), "{a2:?}");
    assert!(node.handle_agent_health(silent, b"garbage").is_err());
    assert_eq!(node.counts().undecodable, 1);
}

#[test]
fn a_tail_announced_before_its_stream_fell_silent_is_counted_by_the_sweep() {
    let mut node = node_of("[[joints]]\ndevice = \"j1\"\n");
    // a2's last 5 samples never arrive, and the agent's last report (it
    // stops for good) comes while a2 is not silent yet.
    let tail: Vec<(&str, usize, u64)> = (25..30).map(|k| ("j1", 1, k)).collect();
    run_joints(&mut node, &["j1"], 30, &tail);
    let last_received = T0 + 29 * 10 * MS + 2 * MS;
    let report = agent_health(&[("j1/a1", 30), ("j1/a2", 30)]);
    assert_eq!(
        node.handle_agent_health(last_received + 10 * MS, &report)
            .unwrap(),
        0
    );
    node.handle_timeout(last_received + 20 * MS);
    assert_eq!(lost(&node, "a2"), 0, "not silent for stale_after yet");
    let silent = T0 + 25 * 10 * MS + 2 * MS + 301 * MS;
    node.handle_timeout(silent);
    assert_eq!(lost(&node, "a2"), 5, "the sweep counted the announced tail");
    node.handle_timeout(silent + 500 * MS);
    assert_eq!(lost(&node, "a2"), 5, "counted once");
    assert_eq!(lost(&node, "a1"), 0, "a1's last sample came");
}

#[test]
fn a_joint_whose_poses_come_two_cycles_after_the_others_still_joins_its_own_cycle() {
    // j2's samples reach the fusion process 20 ms after j1's of the same
    // cycle (another agent, a slower link): when j2's pose of cycle k
    // comes, j1's newest is of cycle k + 2.
    let mut node = node_of(CHAIN);
    let mut seen = Subscriber::default();
    for k in 0..42u64 {
        let now = T0 + k * 10 * MS;
        for (device, cycle) in [("j1", Some(k)), ("j2", k.checked_sub(2))] {
            let Some(cycle) = cycle.filter(|&c| c < 40) else {
                continue;
            };
            let t = T0 + cycle * 10 * MS;
            for i in 0..4 {
                let key = keys::raw("lab", device, format!("a{}", i + 1)).unwrap();
                send(&mut node, &key, &actuator(device, i, t, cycle + 1), now);
            }
        }
        seen.take(&mut node, now + 2 * MS);
    }
    let cycles = seen.chain_cycles();
    // The first chain pose pairs j1's pose nearest in time to j2's newest
    // (no counts yet): from then on every cycle once.
    assert_eq!(cycles.len(), 40, "{cycles:?}");
    assert_eq!(cycles, (0..40).collect::<Vec<u64>>());
    let qualities = &seen.qualities[&("arm".to_owned(), FusedKind::Chain)];
    assert!(qualities.iter().all(|&q| q == Quality::Ok), "{qualities:?}");
}

#[test]
fn a_chain_whose_joints_counts_stop_agreeing_starts_them_afresh_within_eight_cycles() {
    // From cycle 20 on j2's sequences are 100 ahead (its agent skipped
    // them): j2's count jumps by 100 instants, j1's does not, so no cycle
    // is common to the two counts any more.
    let mut node = node_of(CHAIN);
    let mut seen = Subscriber::default();
    for k in 0..60u64 {
        let t = T0 + k * 10 * MS;
        for device in ["j1", "j2"] {
            let sequence = if device == "j2" && k >= 20 {
                k + 101
            } else {
                k + 1
            };
            for i in 0..4 {
                let key = keys::raw("lab", device, format!("a{}", i + 1)).unwrap();
                send(&mut node, &key, &actuator(device, i, t, sequence), t);
            }
        }
        seen.take(&mut node, t + 2 * MS);
    }
    let cycles = seen.chain_cycles();
    let after: Vec<u64> = cycles.iter().copied().filter(|&k| k >= 20).collect();
    assert!(
        after.first().is_some_and(|&k| k <= 28),
        "chain poses again within 8 cycles: {cycles:?}"
    );
    let first = after[0];
    assert_eq!(after, (first..60).collect::<Vec<u64>>(), "then every cycle");
}
