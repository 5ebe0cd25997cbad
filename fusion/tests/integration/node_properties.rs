//! Property test of the fusion node over generated traces: one joint of
//! four boards at 100 Hz, synchronous or free-running (each board with its
//! own sampling phase), each sample lost, repeated, delayed (up to 0.5 s),
//! followed by a forged copy stamped an hour ahead or behind, or by a
//! corrupted copy of its frame (truncated or with a trailing byte).
//! Whatever the faults:
//!
//! - every pose marked ok names one or two readings per actuator (two: the
//!   bracket it was interpolated over), the nearer within half a period of
//!   its instant, and equals the model of those readings brought to its
//!   instant (within 1 µm) and so the true chords then (within 0.1 mm);
//! - every cycle whose readings all arrived in time gives its pose;
//! - every sample delivered lands in exactly one of the stream's counters,
//!   every corrupted frame in the node's `undecodable`;
//! - no forged or corrupted message changes any other cycle's output.

use std::collections::HashMap;

use proptest::prelude::*;
use softmesh_fusion::model::joint::{configuration_from_chords, plate_position};
use softmesh_fusion::model::ModelCalibration;
use softmesh_fusion::node::{Arrival, FusionNode, Via};
use softmesh_fusion::{FusedMessage, FusionEngine};
use softmesh_schema::{
    codec, keys, ActuatorSample, InputRef, JointPose, Quality, SampleStatus, SourceId, Stamp,
};

use crate::support::{config, MS, ONE_JOINT_SAMPLE_BY_SAMPLE, T0};

const CYCLES: u64 = 60;
const PERIOD_NS: u64 = 10 * MS;
const HALF_PERIOD_NS: u64 = PERIOD_NS / 2;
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
    /// Followed by its frame cut short (`true`) or with a byte more.
    Corrupted(bool),
}

fn fault() -> impl Strategy<Value = Fault> {
    prop_oneof![
        12 => Just(Fault::None),
        1 => Just(Fault::Lost),
        1 => Just(Fault::Repeated),
        1 => (1u64..=50).prop_map(Fault::Delayed),
        1 => Just(Fault::ForgedAhead),
        1 => Just(Fault::ForgedBehind),
        1 => any::<bool>().prop_map(Fault::Corrupted),
    ]
}

/// The chord of actuator `actuator` at `t_ns`: linear in time, so that a
/// reading brought to an instant between two samples is the chord then.
fn chord_at(actuator: u64, t_ns: u64) -> f32 {
    let t_s = (t_ns as i128 - T0 as i128) as f64 * 1e-9;
    (0.05 + 0.002 * (actuator as f64 - 1.5) + 0.02 * t_s) as f32
}

fn sample(actuator: u64, timestamp_ns: u64, sequence: u64) -> ActuatorSample {
    ActuatorSample {
        stamp: Stamp::new(
            SourceId::new(&format!("board-{actuator}")).unwrap(),
            timestamp_ns,
            sequence,
        ),
        pressure_pa: 20_000.0,
        range_m: chord_at(actuator, timestamp_ns),
        status: SampleStatus::VALID,
    }
}

/// One delivery to the node: its time, the actuator's key, the payload.
struct Delivery {
    at_ns: u64,
    actuator: u64,
    payload: Vec<u8>,
    /// The sample it holds, if the payload is whole.
    sample: Option<ActuatorSample>,
}

fn delivery(at_ns: u64, actuator: u64, sample: ActuatorSample) -> Delivery {
    Delivery {
        at_ns,
        actuator,
        payload: codec::encode(&sample).unwrap(),
        sample: Some(sample),
    }
}

/// A trace of boards sampling at `phases_ns` into their period, with
/// `faults` per (cycle, actuator).
struct Trace {
    phases_ns: [u64; 4],
    deliveries: Vec<Delivery>,
    /// The instant of each cycle whose needed samples all came in time.
    complete: Vec<u64>,
    corrupted: u64,
}

impl Trace {
    fn stamp(phases_ns: &[u64; 4], k: u64, actuator: u64) -> u64 {
        T0 + k * PERIOD_NS + phases_ns[actuator as usize]
    }

    fn generate(phases_ns: [u64; 4], faults: &[Fault]) -> Self {
        let synchronous = phases_ns.iter().all(|&p| p < HALF_PERIOD_NS / 2);
        let mut deliveries = Vec::new();
        let mut in_time = vec![[true; 4]; CYCLES as usize];
        let mut corrupted = 0;
        for k in 0..CYCLES {
            for a in 0..4u64 {
                let t = Self::stamp(&phases_ns, k, a);
                let s = sample(a, t, k + 1);
                match faults[(k * 4 + a) as usize] {
                    Fault::None => deliveries.push(delivery(t, a, s)),
                    Fault::Lost => in_time[k as usize][a as usize] = false,
                    Fault::Repeated => {
                        deliveries.push(delivery(t, a, s.clone()));
                        deliveries.push(delivery(t, a, s));
                    }
                    Fault::Delayed(cycles) => {
                        in_time[k as usize][a as usize] = false;
                        deliveries.push(delivery(t + cycles * PERIOD_NS + 1, a, s));
                    }
                    Fault::ForgedAhead => {
                        deliveries.push(delivery(t, a, s));
                        let forged = sample(a, t + HOUR, k + 1_000_000);
                        deliveries.push(delivery(t, a, forged));
                    }
                    Fault::ForgedBehind => {
                        deliveries.push(delivery(t, a, s));
                        let forged = sample(a, t - HOUR, k + 2_000_000);
                        deliveries.push(delivery(t, a, forged));
                    }
                    Fault::Corrupted(cut) => {
                        let mut bytes = codec::encode(&s).unwrap();
                        if cut {
                            bytes.pop();
                        } else {
                            bytes.push(0);
                        }
                        deliveries.push(delivery(t, a, s));
                        deliveries.push(Delivery {
                            at_ns: t,
                            actuator: a,
                            payload: bytes,
                            sample: None,
                        });
                        corrupted += 1;
                    }
                }
            }
        }
        // Synchronous: the cycle's four samples. Free-running: the first
        // actuator's sample, each other's bracket (its samples of the cycle
        // before and of this one: their phases lie after the first's).
        let needed = |k: u64| -> Vec<(u64, u64)> {
            let mut out = vec![(k, 0)];
            for a in 1..4 {
                if !synchronous {
                    out.push((k - 1, a));
                }
                out.push((k, a));
            }
            out
        };
        let first = u64::from(!synchronous);
        let complete = (first..CYCLES)
            .filter(|&k| {
                needed(k)
                    .iter()
                    .all(|&(c, a)| in_time[c as usize][a as usize])
            })
            .map(|k| {
                let reference = if synchronous { 3 } else { 0 };
                Self::stamp(&phases_ns, k, reference)
            })
            .collect();
        deliveries.sort_by_key(|d| d.at_ns);
        Trace {
            phases_ns,
            deliveries,
            complete,
            corrupted,
        }
    }
}

/// The readings of one actuator a pose names, brought to its instant.
fn chord_brought_to(
    instant_ns: u64,
    inputs: &[&InputRef],
    chords: &HashMap<(String, u64), f32>,
) -> f64 {
    let chord = |i: &InputRef| f64::from(chords[&(i.source.as_str().to_owned(), i.timestamp_ns)]);
    match inputs {
        [one] => chord(one),
        [before, after] => {
            let (tb, ta) = (before.timestamp_ns as f64, after.timestamp_ns as f64);
            let w = (instant_ns as f64 - tb) / (ta - tb);
            chord(before) + w * (chord(after) - chord(before))
        }
        other => panic!("{} readings of one actuator", other.len()),
    }
}

/// Runs the trace through a node; checks every ok pose, the complete
/// cycles and the counters.
fn check_trace(trace: &Trace) -> Result<(), TestCaseError> {
    let calibration = ModelCalibration::default();
    let engine =
        FusionEngine::new(config(ONE_JOINT_SAMPLE_BY_SAMPLE), calibration.clone()).unwrap();
    let mut node = FusionNode::new(engine).unwrap();
    let mut delivered = [0u64; 4];
    let mut poses: Vec<JointPose> = Vec::new();
    for d in &trace.deliveries {
        let key = keys::raw("lab", "j1", format!("a{}", d.actuator + 1)).unwrap();
        let result = node.handle_payload(Arrival {
            key: key.as_str(),
            payload: &d.payload,
            received_ns: d.at_ns + MS,
            via: Via::Zenoh,
        });
        prop_assert_eq!(
            result.is_ok(),
            d.sample.is_some(),
            "only whole frames decode"
        );
        if d.sample.is_some() {
            delivered[d.actuator as usize] += 1;
        }
        node.handle_timeout(d.at_ns + MS);
        while let Some(t) = node.poll_transmit() {
            if let FusedMessage::Pose(p) = t.message {
                poses.push(p);
            }
        }
    }
    let chords: HashMap<(String, u64), f32> = trace
        .deliveries
        .iter()
        .filter_map(|d| d.sample.as_ref())
        .map(|s| {
            (
                (s.stamp.source.as_str().to_owned(), s.stamp.timestamp_ns),
                s.range_m,
            )
        })
        .collect();
    let mut fused_at = Vec::new();
    for pose in poses.iter().filter(|p| p.quality == Quality::Ok) {
        let instant = pose.stamp.timestamp_ns;
        let mut readings = Vec::new();
        for a in 0..4u64 {
            let source = format!("board-{a}");
            let mut inputs: Vec<&InputRef> = pose
                .inputs
                .iter()
                .filter(|i| i.source.as_str() == source)
                .collect();
            inputs.sort_by_key(|i| i.timestamp_ns);
            prop_assert!(
                !inputs.is_empty() && inputs.len() <= 2,
                "actuator {}: {:?}",
                a,
                pose
            );
            let nearest = inputs
                .iter()
                .map(|i| i.timestamp_ns.abs_diff(instant))
                .min()
                .unwrap();
            prop_assert!(
                nearest <= HALF_PERIOD_NS,
                "nearer reading within half a period: {:?}",
                pose
            );
            for input in &inputs {
                prop_assert!(input.timestamp_ns < T0 + HOUR / 2, "no forged stamp used");
            }
            if let [before, after] = inputs[..] {
                prop_assert!(before.timestamp_ns < instant && instant < after.timestamp_ns);
                prop_assert!(
                    after.timestamp_ns - before.timestamp_ns <= PERIOD_NS + MS,
                    "one bracket"
                );
            }
            readings.push(chord_brought_to(instant, &inputs, &chords));
        }
        let named: usize = (0..4u64)
            .map(|a| {
                pose.inputs
                    .iter()
                    .filter(|i| i.source.as_str() == format!("board-{a}"))
                    .count()
            })
            .sum();
        prop_assert_eq!(
            named,
            pose.inputs.len(),
            "every input is one of an actuator's: {:?}",
            pose
        );
        let (model, _) = configuration_from_chords(&readings, &calibration.joint).unwrap();
        let want = plate_position(&model);
        for axis in 0..3 {
            prop_assert!(
                (pose.position_m[axis] - want[axis]).abs() < 1e-6,
                "the model of its readings at its instant: {:?} vs {:?}",
                pose.position_m,
                want
            );
        }
        // And the chords the design brings to the instant are the true
        // chords then (0.1 mm of position at most).
        let truth: Vec<f64> = (0..4u64).map(|a| f64::from(chord_at(a, instant))).collect();
        let (true_model, _) = configuration_from_chords(&truth, &calibration.joint).unwrap();
        let true_position = plate_position(&true_model);
        for axis in 0..3 {
            prop_assert!((pose.position_m[axis] - true_position[axis]).abs() < 1e-4);
        }
        fused_at.push(instant);
    }
    for t in &trace.complete {
        prop_assert!(
            fused_at.contains(t),
            "the complete cycle at {} gave no pose (phases {:?})",
            t,
            trace.phases_ns
        );
    }
    prop_assert_eq!(node.counts().undecodable, trace.corrupted);
    let stats = node.engine().stats();
    for (i, s) in stats.streams.iter().enumerate() {
        let refused = s.bad + s.duplicates + s.out_of_order + s.late + s.ahead;
        prop_assert_eq!(s.good + refused, delivered[i], "{:?}", s);
        prop_assert_eq!(
            s.good,
            s.fused + s.superseded + s.behind_set + s.pending,
            "{:?}",
            s
        );
    }
    Ok(())
}

/// Synchronous phases: the boards sample within 1 ms of each other.
fn synchronous_phases() -> impl Strategy<Value = [u64; 4]> {
    prop::array::uniform4(0..MS).prop_map(|mut p| {
        p.sort_unstable();
        p
    })
}

/// Free-running phases no half period holds: the first board at 0, the
/// others spread over the period after it.
fn free_running_phases() -> impl Strategy<Value = [u64; 4]> {
    prop::array::uniform3(MS / 10..PERIOD_NS - MS / 10)
        .prop_map(|[a, b, c]| [0, a, b, c])
        .prop_filter("a half period holds all phases", |p| {
            let mut sorted = *p;
            sorted.sort_unstable();
            let wrap = sorted[0] + PERIOD_NS - sorted[3];
            let widest = sorted
                .windows(2)
                .map(|w| w[1] - w[0])
                .max()
                .unwrap()
                .max(wrap);
            PERIOD_NS - widest > HALF_PERIOD_NS + MS / 10
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn synchronous_boards_give_exact_ok_poses_and_every_complete_cycle_whatever_the_faults(
        phases in synchronous_phases(),
        faults in proptest::collection::vec(fault(), (CYCLES * 4) as usize)
    ) {
        check_trace(&Trace::generate(phases, &faults))?;
    }

    #[test]
    fn free_running_boards_give_ok_poses_brought_to_their_instant_whatever_the_faults(
        phases in free_running_phases(),
        faults in proptest::collection::vec(fault(), (CYCLES * 4) as usize)
    ) {
        check_trace(&Trace::generate(phases, &faults))?;
    }
}
