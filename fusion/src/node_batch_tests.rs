//! Unit tests of [`super::FusionNode::drain_encoded`] and the remembered
//! keys: a batch holds every output of a bus cycle, encoded once to the
//! bytes the codec gives the message [`super::FusionNode::poll_transmit`]
//! hands out; keys from outside are remembered only up to a bound.

use softmesh_schema::{CycleEntry, DeviceCycle, SampleStatus, SourceId, Stamp};

use super::*;
use crate::engine_config::parse_engine_config;
use crate::model::ModelCalibration;

const MS: u64 = 1_000_000;
const T0: u64 = 1_700_000_000_000_000_000;
const CHORDS: [f32; 4] = [0.055, 0.050, 0.045, 0.050];

fn two_joints() -> FusionNode {
    let cal = ModelCalibration::default();
    let config = "site = \"lab\"\n[[joints]]\ndevice = \"j1\"\n[[joints]]\ndevice = \"j2\"\n";
    let config = parse_engine_config(config, &cal).unwrap();
    FusionNode::new(FusionEngine::new(config, cal).unwrap()).unwrap()
}

fn sample(device: &str, i: usize, t_ns: u64, sequence: u64) -> ActuatorSample {
    ActuatorSample {
        stamp: Stamp::new(
            SourceId::new(&format!("{device}.a{}", i + 1)).unwrap(),
            t_ns,
            sequence,
        ),
        pressure_pa: 10_000.0,
        range_m: CHORDS[i],
        status: SampleStatus::VALID,
    }
}

/// One bus cycle of j1 and j2 at `t_ns`, encoded.
fn bus_payload(t_ns: u64, sequence: u64) -> Vec<u8> {
    let devices = ["j1", "j2"]
        .into_iter()
        .map(|device| DeviceCycle {
            device: device.to_owned(),
            cycle: ActuatorCycle {
                samples: (0..4)
                    .map(|i| CycleEntry {
                        sensor: format!("a{}", i + 1),
                        sample: sample(device, i, t_ns, sequence),
                    })
                    .collect(),
            },
        })
        .collect();
    codec::encode(&BusCycle { devices }).unwrap()
}

fn feed(node: &mut FusionNode, k: u64) {
    let key = keys::bus_cycle("lab", "bus0").unwrap();
    let t_ns = T0 + k * 10 * MS;
    node.handle_payload(Arrival {
        key: key.as_str(),
        payload: &bus_payload(t_ns, k + 1),
        received_ns: t_ns + 2 * MS,
        via: Via::Zenoh,
    })
    .unwrap();
}

#[test]
fn a_batch_holds_the_bytes_the_codec_gives_each_transmitted_message() {
    let (mut polled, mut drained) = (two_joints(), two_joints());
    let mut batch = EncodedBatch::new();
    for k in 0..20 {
        feed(&mut polled, k);
        feed(&mut drained, k);
        let transmits: Vec<Transmit> = std::iter::from_fn(|| polled.poll_transmit()).collect();
        batch.clear();
        assert_eq!(drained.drain_encoded(&mut batch), 0, "nothing refused");
        assert_eq!(batch.len(), transmits.len(), "cycle {k}");
        for ((entry, bytes), transmit) in batch.iter().zip(&transmits) {
            assert_eq!(*entry.key, transmit.key);
            assert_eq!(&*entry.device, transmit.device);
            assert_eq!(entry.kind, transmit.message.wire_kind());
            let mut expected = Vec::new();
            transmit.message.encode_into(&mut expected).unwrap();
            assert_eq!(bytes, expected.as_slice(), "cycle {k}: {}", entry.key);
        }
    }
    assert_eq!(drained.counts().unencodable, 0);
}

#[test]
fn a_bus_cycle_s_outputs_come_in_one_batch_in_the_order_they_were_fused() {
    let mut node = two_joints();
    let mut batch = EncodedBatch::new();
    for k in 0..5 {
        feed(&mut node, k);
    }
    // Everything fused since the last drain, oldest first; a drain empties
    // the node.
    node.drain_encoded(&mut batch);
    let order: Vec<String> = batch
        .iter()
        .map(|(e, _)| e.key.as_str().to_owned())
        .collect();
    assert!(batch.len() >= 4, "{order:?}");
    let cycle = [
        "softmesh/lab/fused/j1/pose",
        "softmesh/lab/fused/j1/wrench",
        "softmesh/lab/fused/j2/pose",
        "softmesh/lab/fused/j2/wrench",
    ];
    for (i, key) in order.iter().enumerate() {
        assert_eq!(key, cycle[i % 4], "{order:?}");
    }
    let stamps: Vec<u64> = batch
        .iter()
        .map(|(_, bytes)| codec::decode_any(bytes).unwrap().stamp().timestamp_ns)
        .collect();
    assert!(stamps.windows(2).all(|w| w[0] <= w[1]), "{stamps:?}");
    let before = batch.len();
    node.drain_encoded(&mut batch);
    assert_eq!(batch.len(), before, "a drained node has nothing more");
    assert!(node.poll_transmit().is_none());
}

#[test]
fn keys_from_outside_are_remembered_only_up_to_the_bound() {
    let mut node = two_joints();
    let payload = codec::encode(&sample("x", 0, T0, 1)).unwrap();
    for n in 0..MAX_REMEMBERED_KEYS + 50 {
        let key = format!("softmesh/lab/raw/stranger{n}/a1");
        let arrival = Arrival {
            key: &key,
            payload: &payload,
            received_ns: T0,
            via: Via::Zenoh,
        };
        // Unknown devices: decoded, not fused.
        assert!(node.handle_payload(arrival).is_ok());
    }
    assert_eq!(node.parsed_keys.len(), MAX_REMEMBERED_KEYS);
    // A key not remembered is still parsed, every time.
    let key = format!("softmesh/lab/raw/stranger{}/a1", MAX_REMEMBERED_KEYS + 10);
    let arrival = Arrival {
        key: &key,
        payload: &payload,
        received_ns: T0,
        via: Via::Zenoh,
    };
    assert!(node.handle_payload(arrival).is_ok());
    assert_eq!(node.parsed_keys.len(), MAX_REMEMBERED_KEYS);
    assert_eq!(node.counts().undecodable, 0);
}

#[test]
fn a_bad_key_is_refused_every_time_and_not_remembered() {
    let mut node = two_joints();
    let payload = codec::encode(&sample("j1", 0, T0, 1)).unwrap();
    for _ in 0..2 {
        let bad = Arrival {
            key: "not/a/softmesh/key",
            payload: &payload,
            received_ns: T0,
            via: Via::Zenoh,
        };
        assert!(matches!(
            node.handle_payload(bad),
            Err(PayloadError::Key(_))
        ));
    }
    assert_eq!(node.counts().undecodable, 2);
    assert!(node.parsed_keys.is_empty());
}
