use proptest::prelude::*;

use super::*;

const MS: u64 = 1_000_000;

fn noise() -> EstimatorNoise {
    EstimatorNoise::default()
}

/// Deterministic standard normal draws (xorshift and Box–Muller).
struct Gauss(u64);

impl Gauss {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn next(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// A range reading: σ 0.5 mm noise, then 1 mm steps.
fn reading(true_chord_m: f64, g: &mut Gauss) -> f64 {
    ((true_chord_m + 0.0005 * g.next()) * 1e3).round() * 1e-3
}

/// Four chords of a joint at time `t`: mean `mean(t)`, bending ±3 mm
/// around the joint with a 9 s period (what a pressure programme does).
fn chords_at(t: f64, mean: f64) -> [f64; 4] {
    std::array::from_fn(|i| {
        let psi = std::f64::consts::FRAC_PI_2 * i as f64;
        mean + 0.003 * (std::f64::consts::TAU * t / 9.0 - psi).cos()
    })
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

#[test]
fn the_modal_basis_is_orthonormal_with_the_mean_and_bending_modes_first() {
    for n in 3..=8 {
        let b = modal_basis(n);
        for k in 0..n {
            for l in 0..n {
                let dot: f64 = (0..n).map(|i| b[i * n + k] * b[i * n + l]).sum();
                let expected = if k == l { 1.0 } else { 0.0 };
                assert!(
                    (dot - expected).abs() < 1e-12,
                    "n {n}: modes {k}·{l} = {dot}"
                );
            }
        }
        let scale = 1.0 / (n as f64).sqrt();
        for i in 0..n {
            assert!((b[i * n] - scale).abs() < 1e-12, "mode 0 is the mean");
            let (cos, _) = actuator_direction(i, n);
            assert!((b[i * n + 1] - cos * (2.0 / n as f64).sqrt()).abs() < 1e-12);
        }
    }
}

#[test]
fn the_mean_chord_of_a_bending_joint_is_smoothed_far_more_than_one_actuators() {
    // The bend sweeps by ±3 mm while the mean (length, F_z) stays put: the
    // per-actuator filters must follow the bend, so their mean keeps their
    // noise; the joint filter's mean mode, quiet, averages it away. The
    // bend itself is followed by both alike.
    let noises = [noise(); 4];
    let mut joint = ModalChordFilter::for_joint(&noises);
    let mut single: Vec<ChordFilter> = noises.iter().map(ChordFilter::new).collect();
    let mut g = Gauss(0x2545_f491_4f6c_dd1d);
    let (mut joint_err, mut single_err, mut count) = (0.0, 0.0, 0.0);
    for k in 0..3000 {
        let t = k as f64 * 0.01;
        let truth = chords_at(t, 0.052);
        let readings: Vec<f64> = truth.iter().map(|&c| reading(c, &mut g)).collect();
        let j = joint.update(k * 10 * MS, &readings).unwrap();
        let s: Vec<f64> = single
            .iter_mut()
            .zip(&readings)
            .map(|(f, &r)| f.update(k * 10 * MS, r).value)
            .collect();
        if t > 5.0 {
            joint_err += (mean(&j.values) - 0.052).powi(2);
            single_err += (mean(&s) - 0.052).powi(2);
            count += 1.0;
        }
    }
    let (joint_rms, single_rms) = ((joint_err / count).sqrt(), (single_err / count).sqrt());
    assert!(
        joint_rms < 0.75 * single_rms,
        "mean chord error: joint {:.4} mm, per actuator {:.4} mm",
        joint_rms * 1e3,
        single_rms * 1e3
    );
}

#[test]
fn a_load_coming_on_moves_the_mean_chord_without_lag_once_the_filter_switches() {
    // A 20 N load shortens a joint by about 1.8 mm over 0.8 s: the quiet
    // model alone lags it; the switching filter follows it, and widens its
    // deviation while it does.
    let noises = [noise(); 4];
    let mut joint = ModalChordFilter::for_joint(&noises);
    let mut quiet_only = ModalChordFilter::new(
        &noises,
        &ModeScales {
            mean: noise().mean_chord_quiet_psd / noise().chord_acceleration_psd,
            ..ModeScales::UNIFORM
        },
        None,
    );
    let mut g = Gauss(0x9e37_79b9_7f4a_7c15);
    let load_mean = |t: f64| 0.052 - 0.0018 * ((t - 10.0) / 0.8).clamp(0.0, 1.0);
    let (mut joint_err, mut quiet_err) = (0.0, 0.0);
    let (mut std_before, mut std_during) = (0.0f64, 0.0f64);
    for k in 0..1400 {
        let t = k as f64 * 0.01;
        let truth = chords_at(t, load_mean(t));
        let readings: Vec<f64> = truth.iter().map(|&c| reading(c, &mut g)).collect();
        let j = joint.update(k * 10 * MS, &readings).unwrap();
        let q = quiet_only.update(k * 10 * MS, &readings).unwrap();
        let mean_std = |e: &JointEstimate| {
            let n = e.values.len();
            (e.covariance.iter().sum::<f64>() / (n * n) as f64).sqrt()
        };
        if (9.0..10.0).contains(&t) {
            std_before = std_before.max(mean_std(&j));
        }
        if (10.0..11.0).contains(&t) {
            std_during = std_during.max(mean_std(&j));
        }
        if (10.0..12.0).contains(&t) {
            joint_err += (mean(&j.values) - load_mean(t)).powi(2);
            quiet_err += (mean(&q.values) - load_mean(t)).powi(2);
        }
    }
    let (joint_rms, quiet_rms) = ((joint_err / 200.0).sqrt(), (quiet_err / 200.0).sqrt());
    println!("ramp: joint {joint_rms:e} m, quiet only {quiet_rms:e} m; std {std_before:e} → {std_during:e}");
    assert!(
        joint_rms < 0.7 * quiet_rms,
        "through the ramp: joint {:.3} mm, quiet model alone {:.3} mm",
        joint_rms * 1e3,
        quiet_rms * 1e3
    );
    assert!(
        std_during > 1.5 * std_before,
        "the deviation widens while the load comes on: {std_before:e} → {std_during:e}"
    );
}

#[test]
fn the_pressures_predicted_motion_lets_the_quiet_mean_follow_pressure_driven_length() {
    // The mean pressure lengthens the joint by ±1 mm every 4 s under no
    // load change: with that motion as the control input the mean chord
    // stays on it; without it the quiet model lags.
    let noises = [noise(); 4];
    let mut with_input = ModalChordFilter::for_joint(&noises);
    let mut without = ModalChordFilter::for_joint(&noises);
    let mut g = Gauss(0x5851_f42d_4c95_7f2d);
    let length = |t: f64| 0.052 + 0.001 * (std::f64::consts::TAU * t / 4.0).sin();
    let (mut err_with, mut err_without, mut count) = (0.0, 0.0, 0.0);
    for k in 0..2000 {
        let t = k as f64 * 0.01;
        let truth = chords_at(t, length(t));
        let readings: Vec<f64> = truth.iter().map(|&c| reading(c, &mut g)).collect();
        let motion = if k == 0 {
            0.0
        } else {
            length(t) - length(t - 0.01)
        };
        let a = with_input
            .update_with_input(k * 10 * MS, &readings, motion)
            .unwrap();
        let b = without.update(k * 10 * MS, &readings).unwrap();
        if t > 3.0 {
            err_with += (mean(&a.values) - length(t)).powi(2);
            err_without += (mean(&b.values) - length(t)).powi(2);
            count += 1.0;
        }
    }
    let (with_rms, without_rms) = ((err_with / count).sqrt(), (err_without / count).sqrt());
    assert!(
        with_rms < 0.7 * without_rms,
        "mean chord error: with the input {:.4} mm, without {:.4} mm",
        with_rms * 1e3,
        without_rms * 1e3
    );
}

#[test]
fn the_compliance_is_the_area_force_over_the_spring_slope() {
    use crate::model::joint::{effective_area, pressure_compliance};
    use crate::model::ActuatorCalibration;
    let a = ActuatorCalibration::default();
    // At Δl = 0 and β = 0: f(0)·A / c0.
    let expected = a.attenuation_per_deg[0] * effective_area(&a) / (a.stiffness_n_per_mm[0] * 1e3);
    assert!((pressure_compliance(0.0, 0.0, &a) - expected).abs() < 1e-15);
    // A small pressure change moves the force-free length by that much.
    let force = |p: f64, dl: f64| {
        crate::model::joint::actuator_load(p, a.rest_length_m + dl, 0.0, &a)
            .unwrap()
            .force_n
    };
    let dl = 0.002;
    let p = 20_000.0;
    let dp = 10.0;
    let c = pressure_compliance(dl, 0.0, &a);
    let moved = force(p + dp, dl + c * dp);
    assert!(
        (moved - force(p, dl)).abs() < 1e-4,
        "{moved} vs {}",
        force(p, dl)
    );
}

proptest! {
    #[test]
    fn with_equal_process_noise_the_joint_filter_is_the_per_actuator_filter(
        steps in proptest::collection::vec((1u64..40, proptest::array::uniform4(0.03f64..0.07)), 1..60),
    ) {
        let noises = [noise(); 4];
        let mut joint = ModalChordFilter::new(&noises, &ModeScales::UNIFORM, None);
        let mut single: Vec<ChordFilter> = noises.iter().map(ChordFilter::new).collect();
        let mut t = 0;
        for (dt_ms, chords) in steps {
            t += dt_ms * MS;
            let j = joint.update(t, &chords).unwrap();
            for (i, f) in single.iter_mut().enumerate() {
                let s = f.update(t, chords[i]);
                prop_assert!((j.values[i] - s.value).abs() < 1e-12);
                prop_assert!((j.std(i) - s.std).abs() < 1e-9 * s.std.max(1e-9));
            }
        }
    }

    #[test]
    fn the_switching_filter_is_finite_positive_and_causal(
        readings in proptest::collection::vec(0.03f64..0.07, 2..150),
        cut in 1usize..149,
        tail in 0.0f64..0.1,
    ) {
        let n = noise();
        let make = || SwitchingChordFilter::new(
            n.range_variance_m2(),
            n.mean_chord_quiet_psd,
            n.mean_chord_acceleration_psd,
            n.mean_chord_switch_rate_hz,
        );
        let cut = cut.min(readings.len() - 1);
        let (mut a, mut b) = (make(), make());
        for (k, &r) in readings.iter().enumerate() {
            let t = k as u64 * 10 * MS;
            let ea = a.update(t, r);
            // b sees the same past and a different future.
            let eb = b.update(t, if k < cut { r } else { tail });
            prop_assert!(ea.value.is_finite() && ea.std.is_finite());
            prop_assert!(ea.std > 0.0);
            let w = a.moving_weight().unwrap();
            prop_assert!((0.0..=1.0).contains(&w));
            if k < cut {
                prop_assert_eq!(ea, eb);
            }
        }
    }

    #[test]
    fn a_constant_set_of_readings_converges_to_them(
        chords in proptest::array::uniform4(0.03f64..0.07),
        pressures in proptest::array::uniform4(0.0f64..40_000.0),
    ) {
        let noises = [noise(); 4];
        let mut c = ModalChordFilter::for_joint(&noises);
        let mut p = ModalPressureFilter::for_joint(0.45, &noises);
        let (mut first, mut last) = (None, None);
        for k in 0..1500u64 {
            let ce = c.update(k * 10 * MS, &chords).unwrap();
            let pe = p.update(k * 10 * MS, &pressures).unwrap();
            first.get_or_insert(ce.std(0));
            last = Some((ce, pe));
        }
        let (ce, pe) = last.unwrap();
        for i in 0..4 {
            prop_assert!((ce.values[i] - chords[i]).abs() < 1e-7, "{:?}", ce.values);
            prop_assert!((pe.values[i] - pressures[i]).abs() < 1.0, "{:?}", pe.values);
            prop_assert!(ce.std(i) > 0.0 && ce.std(i) < first.unwrap());
            prop_assert!(pe.std(i) > 0.0);
        }
    }
}
