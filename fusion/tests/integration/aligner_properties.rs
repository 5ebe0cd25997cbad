//! Properties of the joint aligner over generated 100 Hz traces of four
//! actuators: synchronous boards and free-running ones (each with its own
//! phase), with samples lost, duplicated, reordered within and across
//! streams and delayed by up to half a second.

use proptest::prelude::*;
use softmesh_fusion::assembly::{
    ActuatorAligner, AlignedSet, Reading, SkewLimit, MAX_BRACKET_PERIODS,
};

const MS: u64 = 1_000_000;
/// The boards' sample period.
const PERIOD_NS: u64 = 10 * MS;
const HALF_PERIOD_NS: u64 = PERIOD_NS / 2;
const MAX_DELAY_NS: u64 = 500 * MS;
const ACTUATORS: usize = 4;
/// Stamp of cycle 0 (a clock that has run a while).
const T0: u64 = 3_600_000 * MS;

/// One generated sample.
#[derive(Debug, Clone, PartialEq)]
struct Sample {
    actuator: usize,
    cycle: u64,
    /// The ground-truth signal at the sample's stamp.
    value: f64,
}

/// Ground truth of actuator `k`: linear in time, so that interpolation
/// between two of its samples is exact.
fn truth(k: usize, t_ns: u64) -> f64 {
    let t_ms = (t_ns - T0) as f64 / MS as f64;
    (k as f64 - 1.5) * 0.37 * t_ms + 40.0 * k as f64
}

#[derive(Debug, Clone)]
struct Trace {
    /// Sampling phase of each board [ns].
    phases_ns: [u64; ACTUATORS],
    cycles: u64,
    /// Percent of samples lost, delayed beyond their stream, duplicated.
    loss_pct: u64,
    reorder_pct: u64,
    duplicate_pct: u64,
    /// Transport delay of each stream [ns].
    stream_delay_ns: [u64; ACTUATORS],
    seed: u64,
}

impl Trace {
    fn stamp(&self, k: usize, cycle: u64) -> u64 {
        T0 + cycle * PERIOD_NS + self.phases_ns[k]
    }
}

/// splitmix64: the per-sample fates of a trace from its seed.
struct Fates(u64);

impl Fates {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn percent(&mut self, pct: u64) -> bool {
        self.next() % 100 < pct
    }

    fn below(&mut self, n: u64) -> u64 {
        self.next() % n.max(1)
    }
}

/// One arrival: a sample of `actuator` stamped `stamp_ns`.
#[derive(Debug, Clone)]
struct Arrival {
    at_ns: u64,
    stamp_ns: u64,
    sample: Sample,
}

/// The arrivals of a trace, in arrival order (a lost sample never arrives;
/// a duplicate arrives twice).
fn arrivals(trace: &Trace) -> Vec<Arrival> {
    let mut fates = Fates(trace.seed);
    let mut out = Vec::new();
    for cycle in 0..trace.cycles {
        for k in 0..ACTUATORS {
            let stamp_ns = trace.stamp(k, cycle);
            let sample = Sample {
                actuator: k,
                cycle,
                value: truth(k, stamp_ns),
            };
            if fates.percent(trace.loss_pct) {
                continue;
            }
            let mut delay = trace.stream_delay_ns[k];
            if fates.percent(trace.reorder_pct) {
                delay += fates.below(MAX_DELAY_NS - delay + 1);
            }
            out.push(Arrival {
                at_ns: stamp_ns + delay,
                stamp_ns,
                sample: sample.clone(),
            });
            if fates.percent(trace.duplicate_pct) {
                out.push(Arrival {
                    at_ns: stamp_ns + fates.below(MAX_DELAY_NS + 1),
                    stamp_ns,
                    sample,
                });
            }
        }
    }
    // Stable: equal arrival times keep generation order.
    out.sort_by_key(|a| a.at_ns);
    out
}

/// A set and the arrival (index) that completed it.
struct Outcome {
    sets: Vec<(usize, AlignedSet<Sample>)>,
    /// First arrival index of each (actuator, cycle).
    first_arrival: std::collections::HashMap<(usize, u64), usize>,
    aligner: ActuatorAligner<Sample>,
    pushed: [u64; ACTUATORS],
}

fn run(trace: &Trace) -> Outcome {
    let mut aligner = ActuatorAligner::new(ACTUATORS, SkewLimit::HalfPeriod);
    let mut sets = Vec::new();
    let mut first_arrival = std::collections::HashMap::new();
    let mut pushed = [0; ACTUATORS];
    for (i, a) in arrivals(trace).into_iter().enumerate() {
        let k = a.sample.actuator;
        first_arrival.entry((k, a.sample.cycle)).or_insert(i);
        pushed[k] += 1;
        for set in aligner.push(k, a.stamp_ns, a.sample) {
            sets.push((i, set));
        }
    }
    Outcome {
        sets,
        first_arrival,
        aligner,
        pushed,
    }
}

fn value_at(reading: &Reading<Sample>, instant_ns: u64) -> f64 {
    let w = reading.after_weight(instant_ns);
    match reading {
        Reading::Sampled(p) => p.sample.value,
        Reading::Interpolated { before, after } => {
            before.sample.value + w * (after.sample.value - before.sample.value)
        }
    }
}

/// Every set: one reading per actuator from that actuator, each sampled
/// within half a period of the instant or interpolated over one period
/// (two consecutive samples) whose nearer end lies within half a period;
/// equal to the ground truth at the instant; instants strictly increasing;
/// per actuator never older than what the previous set used.
fn check_sets(o: &Outcome) -> Result<(), TestCaseError> {
    let mut last_instant = None;
    let mut oldest_used = [0u64; ACTUATORS];
    for (_, set) in &o.sets {
        let t = set.instant_ns;
        prop_assert!(last_instant.is_none_or(|l| t > l), "instants increase");
        last_instant = Some(t);
        prop_assert_eq!(set.readings.len(), ACTUATORS);
        for (k, reading) in set.readings.iter().enumerate() {
            prop_assert!(reading.samples().all(|p| p.sample.actuator == k));
            match reading {
                Reading::Sampled(p) => {
                    prop_assert!(p.timestamp_ns <= t && t - p.timestamp_ns <= HALF_PERIOD_NS);
                }
                Reading::Interpolated { before, after } => {
                    let (b, a) = (before.timestamp_ns, after.timestamp_ns);
                    prop_assert!(b < t && t < a, "{b} < {t} < {a}");
                    prop_assert!((a - b) as f64 <= MAX_BRACKET_PERIODS * PERIOD_NS as f64);
                    prop_assert_eq!(after.sample.cycle, before.sample.cycle + 1, "consecutive");
                    prop_assert!((t - b).min(a - t) <= HALF_PERIOD_NS);
                }
            }
            // A picked reading is its sample's, one brought to the instant
            // the signal's at the instant.
            let value = value_at(reading, t);
            let expected = match reading {
                Reading::Sampled(p) => truth(k, p.timestamp_ns),
                Reading::Interpolated { .. } => truth(k, t),
            };
            prop_assert!(
                (value - expected).abs() <= 1e-9 * expected.abs().max(1.0),
                "actuator {} at {}: {} vs truth {}",
                k,
                t,
                value,
                expected
            );
            let oldest = reading.samples().map(|p| p.timestamp_ns).min().unwrap();
            prop_assert!(oldest >= oldest_used[k], "actuator {k} went back");
            oldest_used[k] = oldest;
        }
    }
    Ok(())
}

/// Every sample pushed was fused, superseded, late or is still pending.
fn check_accounting(o: &Outcome) -> Result<(), TestCaseError> {
    for k in 0..ACTUATORS {
        let c = o.aligner.counts(k).unwrap();
        let pending = o.aligner.pending(k).unwrap() as u64;
        prop_assert_eq!(
            o.pushed[k],
            c.fused + c.superseded + c.late + pending,
            "actuator {}: {:?}, {} pending",
            k,
            c,
            pending
        );
    }
    Ok(())
}

/// The samples (actuator, cycle) the set of `cycle` needs: one per
/// actuator for synchronous boards; the reference's and each other's
/// bracket for free-running ones (phases in (0, period) behind the
/// reference's).
fn needed(trace: &Trace, cycle: u64, synchronous: bool) -> Vec<(usize, u64)> {
    let mut out = vec![(0, cycle)];
    for k in 1..ACTUATORS {
        if !synchronous {
            out.push((k, cycle - 1));
        }
        out.push((k, cycle));
    }
    debug_assert!(synchronous || trace.phases_ns[1..].iter().all(|&p| p > 0));
    out
}

/// Every cycle whose samples all arrived before the samples of any later
/// cycle did produces its set (at the reference's stamp).
fn check_complete(trace: &Trace, o: &Outcome, synchronous: bool) -> Result<(), TestCaseError> {
    let first = u64::from(!synchronous);
    let done: Vec<Option<usize>> = (first..trace.cycles)
        .map(|c| {
            needed(trace, c, synchronous)
                .iter()
                .map(|key| o.first_arrival.get(key).copied())
                .collect::<Option<Vec<_>>>()
                .map(|at| at.into_iter().max().unwrap())
        })
        .collect();
    let instants: std::collections::HashSet<u64> =
        o.sets.iter().map(|(_, s)| s.instant_ns).collect();
    for (i, d) in done.iter().enumerate() {
        let Some(d) = d else { continue };
        let in_time = done[i + 1..].iter().flatten().all(|later| later > d);
        let cycle = first + i as u64;
        if in_time {
            prop_assert!(
                instants.contains(&trace.stamp(0, cycle)),
                "cycle {} (all samples by arrival {}) has no set",
                cycle,
                d
            );
        }
    }
    Ok(())
}

fn rates() -> impl Strategy<Value = (u64, u64, u64, [u64; ACTUATORS], u64)> {
    (
        0u64..=10,
        0u64..=30,
        0u64..=10,
        prop::array::uniform4(0..=MAX_DELAY_NS),
        any::<u64>(),
    )
}

fn trace(phases: impl Strategy<Value = [u64; ACTUATORS]>) -> impl Strategy<Value = Trace> {
    (phases, 40u64..=120, rates()).prop_map(
        |(phases_ns, cycles, (loss_pct, reorder_pct, duplicate_pct, stream_delay_ns, seed))| {
            Trace {
                phases_ns,
                cycles,
                loss_pct,
                reorder_pct,
                duplicate_pct,
                stream_delay_ns,
                seed,
            }
        },
    )
}

/// The shortest arc of the period holding all phases [ns].
fn covering_arc_ns(phases: &[u64; ACTUATORS]) -> u64 {
    let mut sorted = *phases;
    sorted.sort_unstable();
    let wrap = sorted[0] + PERIOD_NS - sorted[ACTUATORS - 1];
    let widest_gap = sorted
        .windows(2)
        .map(|w| w[1] - w[0])
        .max()
        .unwrap()
        .max(wrap);
    PERIOD_NS - widest_gap
}

/// Free-running phases no half period holds (so nearest samples never
/// form a set): the reference at 0, the others within the period.
fn spread_phases() -> impl Strategy<Value = [u64; ACTUATORS]> {
    prop::array::uniform3(MS / 10..PERIOD_NS)
        .prop_map(|[a, b, c]| [0, a, b, c])
        .prop_filter("a half period holds all phases", |p| {
            covering_arc_ns(p) > HALF_PERIOD_NS + MS / 10
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Synchronous boards: sets never mix cycles, and every cycle whose four
    /// samples arrived in time has its set.
    #[test]
    fn synchronous_boards_fuse_whole_cycles(t in trace(Just([0; ACTUATORS]))) {
        let o = run(&t);
        check_sets(&o)?;
        check_accounting(&o)?;
        for (_, set) in &o.sets {
            let cycles: Vec<u64> = set
                .readings
                .iter()
                .map(|r| match r {
                    Reading::Sampled(p) => Ok(p.sample.cycle),
                    Reading::Interpolated { .. } => Err(()),
                })
                .collect::<Result<_, _>>()
                .map_err(|()| TestCaseError::fail("interpolated synchronous reading"))?;
            prop_assert!(cycles.iter().all(|&c| c == cycles[0]), "mixed cycles {cycles:?}");
        }
        check_complete(&t, &o, true)?;
    }

    /// Free-running boards: readings are brought to the reference's stamps,
    /// and every instant whose brackets arrived in time has its set.
    #[test]
    fn free_running_boards_fuse_interpolated_sets(t in trace(spread_phases())) {
        let o = run(&t);
        check_sets(&o)?;
        check_accounting(&o)?;
        check_complete(&t, &o, false)?;
    }

    /// Any phases at all (some near-synchronous, some not): the set rules
    /// and the accounting hold.
    #[test]
    fn any_phases_keep_the_set_rules(t in trace(prop::array::uniform4(0..PERIOD_NS))) {
        let o = run(&t);
        check_sets(&o)?;
        check_accounting(&o)?;
    }
}
