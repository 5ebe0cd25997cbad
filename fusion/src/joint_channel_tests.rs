use softmesh_schema::{SourceId, Stamp};

use super::*;
use crate::assembly::AlignCounts;
use crate::engine_config::parse_engine_config;
use crate::model::ModelCalibration;

const MS: u64 = 1_000_000;

fn channel(config_text: &str) -> JointChannel {
    let config = parse_engine_config(config_text, &ModelCalibration::default()).unwrap();
    JointChannel::new(config.joints[0].clone(), &config)
}

/// Chord of actuator `k` at `t_ms`: linear in time, so interpolation is
/// exact.
fn chord_m(k: usize, t_ms: f64) -> f64 {
    0.045 + 0.002 * k as f64 + 1e-5 * t_ms
}

/// Pressure of actuator `k` at `t_ms` [Pa].
fn pressure_pa(k: usize, t_ms: f64) -> f64 {
    10_000.0 + 1_000.0 * k as f64 + 50.0 * t_ms
}

/// Feeds free-running boards (actuator k at phase 3k ms) for `cycles` cycles
/// of 10 ms; returns the sets.
fn feed_free_running(j: &mut JointChannel, cycles: u64) -> Vec<Vec<Pending<ActuatorInput>>> {
    let mut sets = Vec::new();
    for cycle in 0..cycles {
        for k in 0..4 {
            let t_ms = cycle * 10 + 3 * k as u64;
            let source = SourceId::new(&format!("j1.a{}", k + 1)).unwrap();
            let input = InputRef::from(&Stamp::new(source, t_ms * MS, cycle));
            let (p, c) = (pressure_pa(k, t_ms as f64), chord_m(k, t_ms as f64));
            sets.extend(j.accept(k, input, Some(p), c));
        }
    }
    sets
}

#[test]
fn free_running_readings_are_brought_to_the_set_instant_and_name_both_samples() {
    let mut j = channel("pressure_lag_s = 0\n[[joints]]\ndevice = \"j1\"\n");
    let sets = feed_free_running(&mut j, 6);
    assert_eq!(sets.len(), 5, "10, 20, 30, 40, 50 ms");
    for set in &sets {
        let t = set[0].timestamp_ns;
        let t_ms = t as f64 / MS as f64;
        for (k, p) in set.iter().enumerate() {
            assert_eq!(p.timestamp_ns, t, "brought to the instant");
            assert!((p.sample.chord_m - chord_m(k, t_ms)).abs() < 1e-12);
            assert!((p.sample.pressure_pa.unwrap() - pressure_pa(k, t_ms)).abs() < 1e-6);
            let expected_after = (k > 0).then(|| p.sample.input.timestamp_ns + 10 * MS);
            assert_eq!(
                p.sample.after.as_ref().map(|a| a.timestamp_ns),
                expected_after
            );
        }
        let update = j
            .fuse(
                set,
                &ModelCalibration::default(),
                Stamp::new(SourceId::new("fusion").unwrap(), t, 1),
                false,
            )
            .unwrap();
        let inputs: Vec<(String, u64)> = update
            .pose
            .inputs
            .iter()
            .map(|i| (i.source.as_str().to_owned(), i.timestamp_ns / MS))
            .collect();
        let t_ms = t / MS;
        let expected: Vec<(String, u64)> = [
            ("j1.a1", t_ms),
            ("j1.a2", t_ms - 7),
            ("j1.a2", t_ms + 3),
            ("j1.a3", t_ms - 4),
            ("j1.a3", t_ms + 6),
            ("j1.a4", t_ms - 1),
            ("j1.a4", t_ms + 9),
        ]
        .iter()
        .map(|&(s, t)| (s.to_owned(), t))
        .collect();
        assert_eq!(
            inputs, expected,
            "both samples of each interpolated reading"
        );
        assert_eq!(update.wrench.unwrap().unwrap().inputs, update.pose.inputs);
    }
}

#[test]
fn the_interpolated_pressure_is_the_lag_compensated_one() {
    // With lag compensation on (unfiltered), a ramp reads ahead by τ·slope
    // from each stream's second sample on; the interpolated pressure is that
    // compensated ramp at the instant.
    let mut j =
        channel("pressure_lag_s = 0.02\npressure_lag_filter_s = 0\n[[joints]]\ndevice = \"j1\"\n");
    let sets = feed_free_running(&mut j, 6);
    let set = sets.last().unwrap();
    let t_ms = set[0].timestamp_ns as f64 / MS as f64;
    for (k, p) in set.iter().enumerate() {
        let ahead = pressure_pa(k, t_ms) + 0.02 * 50.0 * 1_000.0;
        assert!(
            (p.sample.pressure_pa.unwrap() - ahead).abs() < 1e-6,
            "actuator {k}: {:?} vs {ahead}",
            p.sample.pressure_pa
        );
    }
}

#[test]
fn every_sample_is_counted_once() {
    let mut j = channel("[[joints]]\ndevice = \"j1\"\n");
    feed_free_running(&mut j, 6);
    // Sets at 10..50 ms: a1's sample at 0 ms has no earlier sample of the
    // others and is left behind; each of a2's samples (3..53 ms) ends one
    // bracket or starts one, or both.
    assert_eq!(
        j.align_counts(0),
        Some(AlignCounts {
            fused: 5,
            superseded: 1,
            late: 0
        })
    );
    assert_eq!(j.pending(0), Some(0));
    assert_eq!(j.align_counts(1).map(|c| c.fused), Some(6));
    assert_eq!(j.pending(1), Some(0));
    assert_eq!(j.align_counts(4), None);
}
