//! Property test of the fusion node over generated traces: one joint of
//! four synchronous boards at 100 Hz, each sample lost, repeated, delayed
//! (up to 0.5 s), or followed by a forged copy stamped an hour ahead or
//! behind. Whatever the faults:
//!
//! - every pose marked ok names one reading per actuator, all within half
//!   a period of its instant, and equals the model of those readings;
//! - every cycle whose four readings all arrived in time gives its pose;
//! - every sample delivered lands in exactly one of the stream's counters;
//! - no forged message changes any other cycle's output.

use std::collections::HashMap;

use proptest::prelude::*;
use softmesh_fusion::model::joint::{configuration_from_chords, plate_position};
use softmesh_fusion::model::ModelCalibration;
use softmesh_fusion::node::{Arrival, FusionNode, Via};
use softmesh_fusion::{FusedMessage, FusionEngine};
use softmesh_schema::{codec, keys, ActuatorSample, Quality, SampleStatus, SourceId, Stamp};

use crate::support::{config, MS, ONE_JOINT, T0};

const CYCLES: u64 = 60;
const HOUR: u64 = 3_600_000 * MS;

/// What happens to one board sample.
#[derive(Debug, Clone, Copy)]
enum Fault {
    None,
    Lost,
    Repeated,
    /// Delivered this many cycles late (1..=50: up to 0.5 s).
    Delayed(u64),
    ForgedAhead,
    ForgedBehind,
}

fn fault() -> impl Strategy<Value = Fault> {
    prop_oneof![
        12 => Just(Fault::None),
        1 => Just(Fault::Lost),
        1 => Just(Fault::Repeated),
        1 => (1u64..=50).prop_map(Fault::Delayed),
        1 => Just(Fault::ForgedAhead),
        1 => Just(Fault::ForgedBehind),
    ]
}

fn chord(k: u64, actuator: u64) -> f32 {
    (0.05 + 0.004 * ((k as f64) * 0.3 + actuator as f64 * 1.7).sin()) as f32
}

fn sample(k: u64, actuator: u64, timestamp_ns: u64, sequence: u64) -> ActuatorSample {
    ActuatorSample {
        stamp: Stamp::new(
            SourceId::new(&format!("board-{actuator}")).unwrap(),
            timestamp_ns,
            sequence,
        ),
        pressure_pa: 20_000.0,
        range_m: chord(k, actuator),
        status: SampleStatus::VALID,
    }
}

/// The board's stamp of cycle `k`.
fn stamp(k: u64, actuator: u64) -> u64 {
    T0 + k * 10 * MS + actuator * 100_000
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn ok_poses_are_exact_and_complete_cycles_are_fused_whatever_the_faults(
        faults in proptest::collection::vec(fault(), (CYCLES * 4) as usize)
    ) {
        // (delivery time, actuator, sample)
        let mut deliveries: Vec<(u64, u64, ActuatorSample)> = Vec::new();
        let mut complete = Vec::new();
        for k in 0..CYCLES {
            let mut in_time = true;
            for a in 0..4u64 {
                let t = stamp(k, a);
                let s = sample(k, a, t, k + 1);
                match faults[(k * 4 + a) as usize] {
                    Fault::None => deliveries.push((t, a, s)),
                    Fault::Lost => in_time = false,
                    Fault::Repeated => {
                        deliveries.push((t, a, s.clone()));
                        deliveries.push((t, a, s));
                    }
                    Fault::Delayed(cycles) => {
                        in_time = false;
                        deliveries.push((t + cycles * 10 * MS + 1, a, s));
                    }
                    Fault::ForgedAhead => {
                        deliveries.push((t, a, s));
                        deliveries.push((t, a, sample(k, a, t + HOUR, k + 1_000_000)));
                    }
                    Fault::ForgedBehind => {
                        deliveries.push((t, a, s));
                        deliveries.push((t, a, sample(k, a, t - HOUR, k + 2_000_000)));
                    }
                }
            }
            if in_time {
                complete.push(stamp(k, 3));
            }
        }
        deliveries.sort_by_key(|(at, _, _)| *at);
        let calibration = ModelCalibration::default();
        let engine = FusionEngine::new(config(ONE_JOINT), calibration.clone()).unwrap();
        let mut node = FusionNode::new(engine).unwrap();
        let mut delivered = [0u64; 4];
        let mut poses = Vec::new();
        for (at, a, s) in &deliveries {
            let key = keys::raw("lab", "j1", format!("a{}", a + 1)).unwrap();
            let payload = codec::encode(s).unwrap();
            node.handle_payload(Arrival {
                key: key.as_str(),
                payload: &payload,
                received_ns: at + MS,
                via: Via::Zenoh,
            })
            .unwrap();
            delivered[*a as usize] += 1;
            node.handle_timeout(at + MS);
            while let Some(t) = node.poll_transmit() {
                if let FusedMessage::Pose(p) = t.message {
                    poses.push(p);
                }
            }
        }
        // Chord of each reading by (source, stamp).
        let chords: HashMap<(String, u64), f32> = deliveries
            .iter()
            .map(|(_, _, s)| ((s.stamp.source.as_str().to_owned(), s.stamp.timestamp_ns), s.range_m))
            .collect();
        let mut fused_at = Vec::new();
        for pose in poses.iter().filter(|p| p.quality == Quality::Ok) {
            prop_assert_eq!(pose.inputs.len(), 4, "{:?}", pose);
            let mut inputs = pose.inputs.clone();
            inputs.sort_by_key(|i| i.source.as_str().to_owned());
            inputs.dedup_by_key(|i| i.source.clone());
            prop_assert_eq!(inputs.len(), 4, "one reading per actuator: {:?}", pose);
            for input in &inputs {
                prop_assert!(input.timestamp_ns.abs_diff(pose.stamp.timestamp_ns) <= 5 * MS);
                prop_assert!(input.timestamp_ns < T0 + HOUR / 2, "no forged stamp used");
            }
            let readings: Vec<f64> = inputs
                .iter()
                .map(|i| f64::from(chords[&(i.source.as_str().to_owned(), i.timestamp_ns)]))
                .collect();
            let (model, _) = configuration_from_chords(&readings, &calibration.joint).unwrap();
            let want = plate_position(&model);
            for axis in 0..3 {
                prop_assert!((pose.position_m[axis] - want[axis]).abs() < 1e-12);
            }
            fused_at.push(pose.stamp.timestamp_ns);
        }
        for t in &complete {
            prop_assert!(fused_at.contains(t), "the complete cycle at {} gave no pose", t);
        }
        let stats = node.engine().stats();
        for (i, s) in stats.streams.iter().enumerate() {
            let refused = s.bad + s.duplicates + s.out_of_order + s.late + s.ahead;
            prop_assert_eq!(s.good + refused, delivered[i], "{:?}", s);
            prop_assert_eq!(s.good, s.fused + s.superseded + s.behind_set + s.pending, "{:?}", s);
        }
    }
}
