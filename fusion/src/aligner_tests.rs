use super::*;

const MS: u64 = 1_000_000;

/// The samples of a set whose readings are all sampled (picked).
fn picked<T: Clone + std::fmt::Debug>(set: &AlignedSet<T>) -> Vec<T> {
    set.readings
        .iter()
        .map(|r| match r {
            Reading::Sampled(p) => p.sample.clone(),
            other => panic!("interpolated reading in a picked set: {other:?}"),
        })
        .collect()
}

/// The one set a push completed.
fn only<T: std::fmt::Debug>(mut sets: Vec<AlignedSet<T>>) -> AlignedSet<T> {
    assert_eq!(sets.len(), 1, "{sets:?}");
    sets.remove(0)
}

#[test]
fn aligner_completes_a_set_on_the_last_actuator() {
    let mut a = ActuatorAligner::new(3, SkewLimit::Fixed(20));
    assert!(a.push(0, 100, 'a').is_empty());
    assert!(a.push(1, 105, 'b').is_empty());
    let set = only(a.push(2, 110, 'c'));
    assert_eq!(picked(&set).into_iter().collect::<String>(), "abc");
    assert_eq!(set.instant_ns, 110);
    assert_eq!(a.last_set_ns(), Some(110));
    assert!(a.push(0, 90, 'x').is_empty(), "older than the fused set");
    assert_eq!(
        a.counts(0),
        Some(AlignCounts {
            fused: 1,
            superseded: 0,
            late: 1
        })
    );
}

#[test]
fn aligner_never_fuses_beyond_skew() {
    let mut a = ActuatorAligner::new(2, SkewLimit::Fixed(20));
    a.push(0, 100, 0);
    assert!(a.push(1, 150, 1).is_empty());
    // A late stream catches up with a sample near the other's.
    assert_eq!(picked(&only(a.push(0, 149, 2))), [2, 1]);
    // The sample at 100 was left behind the set.
    assert_eq!(a.counts(0).unwrap().superseded, 1);
    assert_eq!(a.pending(0), Some(0));
}

#[test]
fn half_period_skew_never_mixes_cycles_after_a_lost_sample() {
    // Synchronous boards at 10 ms; a4's cycle-5 sample is lost and a3's
    // cycle-6 sample arrives after a4's.
    let mut a = ActuatorAligner::new(4, SkewLimit::HalfPeriod);
    let mut sets = Vec::new();
    for cycle in 0..10u64 {
        let t = cycle * 10 * MS;
        let order: &[usize] = if cycle == 6 {
            &[0, 1, 3, 2]
        } else {
            &[0, 1, 2, 3]
        };
        for &i in order {
            if cycle == 5 && i == 3 {
                continue;
            }
            for set in a.push(i, t, cycle) {
                sets.push(picked(&set));
            }
        }
    }
    assert_eq!(a.max_skew_ns(), 5 * MS);
    for set in &sets {
        assert!(set.iter().all(|&c| c == set[0]), "mixed cycles: {sets:?}");
    }
    let cycles: Vec<u64> = sets.iter().map(|s| s[0]).collect();
    assert_eq!(cycles, [0, 1, 2, 3, 4, 6, 7, 8, 9]);
}

#[test]
fn aligner_pairs_a_delayed_stream_with_matching_samples() {
    let mut a = ActuatorAligner::new(2, SkewLimit::Fixed(5));
    for t in [100, 110, 120, 130] {
        assert!(a.push(0, t, t).is_empty());
    }
    assert_eq!(picked(&only(a.push(1, 111, 111)))[0], 110);
    assert_eq!(picked(&only(a.push(1, 121, 121)))[0], 120);
}

/// Free-running boards at 10 ms with phases 0, 3, 6 and 9 ms; each sample's
/// value is its stamp in ms plus 1000 × its actuator.
fn free_running(a: &mut ActuatorAligner<f64>, cycles: u64) -> Vec<AlignedSet<f64>> {
    let mut sets = Vec::new();
    for cycle in 0..cycles {
        for k in 0..4u64 {
            let t = cycle * 10 * MS + 3 * k * MS;
            sets.extend(a.push(k as usize, t, (t / MS + 1000 * k) as f64));
        }
    }
    sets
}

#[test]
fn nearest_samples_of_free_running_boards_never_lie_within_half_a_period() {
    // What picking alone would do: the nearest samples span 9 ms or more.
    let mut a = ActuatorAligner::new(4, SkewLimit::HalfPeriod);
    let sets = free_running(&mut a, 10);
    assert!(a.picked_around(93 * MS).is_none());
    assert!(sets.iter().all(|s| s.readings[1..]
        .iter()
        .all(|r| matches!(r, Reading::Interpolated { .. }))));
}

#[test]
fn free_running_boards_are_brought_to_the_reference_instant() {
    let mut a = ActuatorAligner::new(4, SkewLimit::HalfPeriod);
    let sets = free_running(&mut a, 10);
    // Instants: every reference sample from the second cycle on (the first
    // has no earlier sample of the others).
    let instants: Vec<u64> = sets.iter().map(|s| s.instant_ns / MS).collect();
    assert_eq!(instants, [10, 20, 30, 40, 50, 60, 70, 80, 90]);
    for set in &sets {
        let t = set.instant_ns;
        for (k, reading) in set.readings.iter().enumerate() {
            let w = reading.after_weight(t);
            let value = match reading {
                Reading::Sampled(p) => p.sample,
                Reading::Interpolated { before, after } => {
                    assert_eq!(after.timestamp_ns - before.timestamp_ns, 10 * MS);
                    assert!(before.timestamp_ns < t && t < after.timestamp_ns);
                    before.sample + w * (after.sample - before.sample)
                }
            };
            let truth = (t / MS + 1000 * k as u64) as f64;
            assert!((value - truth).abs() < 1e-9, "actuator {k} at {t}");
        }
    }
    // Reference samples are used once, the others' twice (once as the
    // later end of a bracket, once as the earlier) but counted once.
    assert_eq!(a.counts(0).unwrap().fused, 9);
    assert_eq!(a.counts(1).unwrap().fused, 10);
}

#[test]
fn a_lost_sample_leaves_the_instants_it_brackets_without_a_set() {
    let mut a = ActuatorAligner::new(4, SkewLimit::HalfPeriod);
    let mut sets = Vec::new();
    for cycle in 0..12u64 {
        for k in 0..4u64 {
            if cycle == 6 && k == 2 {
                continue;
            }
            let t = cycle * 10 * MS + 3 * k * MS;
            sets.extend(a.push(k as usize, t, t as f64));
        }
    }
    // a2's sample at 66 ms is lost: the instants 60 and 70 ms, which only
    // it could bracket (56..66, 66..76), get no set; 56..76 spans two periods.
    let instants: Vec<u64> = sets.iter().map(|s| s.instant_ns / MS).collect();
    assert_eq!(instants, [10, 20, 30, 40, 50, 80, 90, 100, 110]);
    assert_eq!(a.counts(0).unwrap().superseded, 3, "a0 at 0, 60 and 70 ms");
}

/// Pushes the samples of free-running boards (phases 0, 3, 6, 9 ms) stamped
/// up to `until_ms`, but a1's at 23 ms; returns the instants of the sets.
fn all_but_a1_at_23_ms(a: &mut ActuatorAligner<()>, until_ms: u64) -> Vec<u64> {
    let mut instants = Vec::new();
    for cycle in 0..=until_ms / 10 {
        for k in 0..4u64 {
            let t_ms = cycle * 10 + 3 * k;
            if t_ms <= until_ms && t_ms != 23 {
                instants.extend(
                    a.push(k as usize, t_ms * MS, ())
                        .iter()
                        .map(|s| s.instant_ns / MS),
                );
            }
        }
    }
    instants
}

#[test]
fn a_reordered_middle_sample_completes_its_set_when_it_arrives() {
    let mut a = ActuatorAligner::new(4, SkewLimit::HalfPeriod);
    assert_eq!(all_but_a1_at_23_ms(&mut a, 33), [10]);
    // 20 ms has no usable bracket of a1 (13..33 spans two periods) until
    // a1's 23 ms sample arrives; 30 ms still waits for a2's 36 ms one.
    let sets = a.push(1, 23 * MS, ());
    let instants: Vec<u64> = sets.iter().map(|s| s.instant_ns / MS).collect();
    assert_eq!(instants, [20]);
}

#[test]
fn one_sample_may_complete_two_sets() {
    let mut a = ActuatorAligner::new(4, SkewLimit::HalfPeriod);
    assert_eq!(all_but_a1_at_23_ms(&mut a, 39), [10]);
    // a1 at 23 ms ends the bracket of 20 ms and starts that of 30 ms.
    let sets = a.push(1, 23 * MS, ());
    let instants: Vec<u64> = sets.iter().map(|s| s.instant_ns / MS).collect();
    assert_eq!(instants, [20, 30]);
    assert_eq!(a.counts(1).unwrap().fused, 4, "3, 13, 23, 33 ms, once each");
}

#[test]
fn a_bracket_across_a_lost_sample_is_refused_while_its_stream_reads_long() {
    // a3 loses every other sample until 100 ms: its own period reads 20 ms,
    // but the boards' is the others' 10 ms, and its 20 ms brackets span a
    // lost sample. Sets start once a3 delivers every sample again.
    let mut a = ActuatorAligner::new(4, SkewLimit::HalfPeriod);
    let mut instants = Vec::new();
    for cycle in 0..=15u64 {
        for k in 0..4u64 {
            if k == 3 && cycle % 2 == 1 && cycle < 10 {
                continue;
            }
            let t = cycle * 10 * MS + 3 * k * MS;
            instants.extend(a.push(k as usize, t, ()).iter().map(|s| s.instant_ns / MS));
        }
    }
    assert_eq!(a.sample_period_ns(), 10 * MS);
    assert_eq!(instants, [110, 120, 130, 140, 150]);
}

#[test]
fn samples_pushed_out_by_the_depth_are_superseded() {
    let mut a = ActuatorAligner::new(2, SkewLimit::HalfPeriod);
    for t in 0..(ALIGN_DEPTH as u64 + 5) {
        a.push(0, t * 10 * MS, ());
    }
    assert_eq!(a.counts(0).unwrap().superseded, 5);
    assert_eq!(a.pending(0), Some(ALIGN_DEPTH));
    assert_eq!(a.counts(7), None);
    assert!(a.push(7, 0, ()).is_empty(), "no such actuator");
}
