use softmesh_schema::{SourceId, Stamp};

use super::*;
use crate::assembly::AlignCounts;
use crate::engine_config::parse_engine_config;
use crate::model::ModelCalibration;

const MS: u64 = 1_000_000;

fn channel(config_text: &str) -> JointChannel {
    let config = parse_engine_config(config_text, &ModelCalibration::default()).unwrap();
    JointChannel::new(
        config.joints[0].clone(),
        &config,
        &ModelCalibration::default(),
    )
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
    let mut j = channel(
        "pressure_lag_s = 0\njoint_estimator = \"derivative\"\n[[joints]]\ndevice = \"j1\"\n",
    );
    let sets = feed_free_running(&mut j, 6);
    assert_eq!(sets.len(), 5, "10, 20, 30, 40, 50 ms");
    for set in &sets {
        let t = set[0].timestamp_ns;
        let t_ms = t as f64 / MS as f64;
        for (k, p) in set.iter().enumerate() {
            assert_eq!(p.timestamp_ns, t, "brought to the instant");
            assert!((p.sample.chord_m - chord_m(k, t_ms)).abs() < 1e-12);
            assert!((p.sample.pressure_pa.unwrap().value - pressure_pa(k, t_ms)).abs() < 1e-6);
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
    let mut j = channel(
        "pressure_lag_s = 0.02\npressure_lag_filter_s = 0\njoint_estimator = \"derivative\"\n\
         [[joints]]\ndevice = \"j1\"\n",
    );
    let sets = feed_free_running(&mut j, 6);
    let set = sets.last().unwrap();
    let t_ms = set[0].timestamp_ns as f64 / MS as f64;
    for (k, p) in set.iter().enumerate() {
        let ahead = pressure_pa(k, t_ms) + 0.02 * 50.0 * 1_000.0;
        assert!(
            (p.sample.pressure_pa.unwrap().value - ahead).abs() < 1e-6,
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

/// Feeds every actuator the same constant chord and pressure at 100 Hz
/// (synchronous boards) for `cycles`; returns the last update.
fn feed_constant(
    j: &mut JointChannel,
    chords: [f64; 4],
    pressures: [f64; 4],
    cycles: u64,
) -> JointUpdate {
    let mut last = None;
    for cycle in 0..cycles {
        for k in 0..4 {
            let source = SourceId::new(&format!("j1.a{}", k + 1)).unwrap();
            let input = InputRef::from(&Stamp::new(source, cycle * 10 * MS, cycle));
            for set in j.accept(k, input, Some(pressures[k]), chords[k]) {
                let stamp =
                    Stamp::new(SourceId::new("fusion").unwrap(), set[0].timestamp_ns, cycle);
                last = Some(
                    j.fuse(&set, &ModelCalibration::default(), stamp, false)
                        .unwrap(),
                );
            }
        }
    }
    last.expect("sets were fused")
}

#[test]
fn constant_readings_converge_to_the_static_models_answer_with_its_deviations() {
    use crate::model::joint::{configuration_from_chords, joint_wrench, plate_position};
    let chords = [0.054, 0.051, 0.049, 0.052];
    let pressures = [24_000.0, 18_000.0, 15_000.0, 21_000.0];
    let mut j = channel("[[joints]]\ndevice = \"j1\"\n");
    let update = feed_constant(&mut j, chords, pressures, 1500);
    let cal = ModelCalibration::default();
    let (config, arcs) = configuration_from_chords(&chords, &cal.joint).unwrap();
    let want = joint_wrench(&config, &arcs, &pressures, &cal.joint, &cal.actuator).unwrap();
    let position: [f64; 3] = plate_position(&config).into();
    for (k, want) in position.iter().enumerate() {
        assert!(
            (update.pose.position_m[k] - want).abs() < 1e-7,
            "{:?}",
            update.pose
        );
        assert!(
            update.pose.position_std_m[k] > 0.0,
            "a deviation is published"
        );
    }
    let wrench = update.wrench.unwrap().unwrap();
    assert!(
        (wrench.force_z_n - want.force_z_n).abs() < 1e-3,
        "{wrench:?} vs {want:?}"
    );
    assert!((wrench.torque_x_nm - want.torque_x_nm).abs() < 1e-4);
    assert!((wrench.torque_y_nm - want.torque_y_nm).abs() < 1e-4);
    assert!(wrench.force_z_std_n > 0.0 && wrench.torque_x_std_nm > 0.0);
}

#[test]
fn the_kalman_estimator_is_the_default_and_filters_the_chords() {
    // One noisy chord sample among constant ones: the derivative estimator
    // passes it through to the pose; the default, the joint's filters run
    // on the set, moves it a fraction of it.
    let chords = [0.050; 4];
    let pressures = [20_000.0; 4];
    let run = |text: &str| {
        let mut j = channel(text);
        feed_constant(&mut j, chords, pressures, 200);
        let mut last = None;
        for k in 0..4 {
            let source = SourceId::new(&format!("j1.a{}", k + 1)).unwrap();
            let input = InputRef::from(&Stamp::new(source, 2_000 * MS, 200));
            let chord = if k == 0 { 0.053 } else { 0.050 };
            for set in j.accept(k, input, Some(20_000.0), chord) {
                let stamp = Stamp::new(SourceId::new("fusion").unwrap(), set[0].timestamp_ns, 200);
                let update = j.fuse(&set, &ModelCalibration::default(), stamp, false);
                last = Some(update.unwrap().pose.arc_lengths_m[0]);
            }
        }
        last.expect("the set was fused")
    };
    let filtered = run("[[joints]]\ndevice = \"j1\"\n");
    let raw = run("joint_estimator = \"derivative\"\n[[joints]]\ndevice = \"j1\"\n");
    assert!(
        raw > 0.0525,
        "the derivative estimator keeps the outlier: {raw}"
    );
    assert!(
        filtered < 0.0505,
        "a 3 mm outlier moves the filtered arc {filtered}"
    );
}

#[test]
fn each_actuators_own_calibration_is_used_for_the_wrench_and_the_chord() {
    use crate::calibration_file::parse_calibration;
    use crate::model::joint::{configuration_from_chords, joint_wrench_of_actuators};
    let cal = parse_calibration(
        "[[actuator.joint]]\ndevice = \"j1\"\n\
         stiffness_n_per_mm = [[2.0, 0.05, 0.0005], [2.5, 0.05, 0.0005], [3.0, 0.05, 0.0005], [3.5, 0.05, 0.0005]]\n\
         range_offset_m = [0.001, 0.0, 0.0, 0.0]\n",
    )
    .unwrap();
    let config = parse_engine_config(
        "joint_estimator = \"derivative\"\npressure_lag_s = 0\n[[joints]]\ndevice = \"j1\"\n",
        &cal,
    )
    .unwrap();
    let mut j = JointChannel::new(config.joints[0].clone(), &config, &cal);
    let chords = [0.054, 0.051, 0.049, 0.052];
    let pressures = [24_000.0, 18_000.0, 15_000.0, 21_000.0];
    let mut update = None;
    for k in 0..4 {
        let source = SourceId::new(&format!("j1.a{}", k + 1)).unwrap();
        let input = InputRef::from(&Stamp::new(source, 0, 0));
        for set in j.accept(k, input, Some(pressures[k]), chords[k]) {
            let stamp = Stamp::new(SourceId::new("fusion").unwrap(), 0, 0);
            update = Some(j.fuse(&set, &cal, stamp, false).unwrap());
        }
    }
    let corrected = [0.055, 0.051, 0.049, 0.052];
    let (c, arcs) = configuration_from_chords(&corrected, &cal.joint).unwrap();
    let units = cal.actuators_for("j1");
    let actuators: Vec<_> = units.iter().map(|u| u.actuator).collect();
    let want = joint_wrench_of_actuators(&c, &arcs, &pressures, &cal.joint, &actuators).unwrap();
    let got = update.unwrap().wrench.unwrap().unwrap();
    assert!(
        (got.force_z_n - want.force_z_n).abs() < 1e-9,
        "{got:?} vs {want:?}"
    );
    assert!((got.torque_x_nm - want.torque_x_nm).abs() < 1e-12);
}
