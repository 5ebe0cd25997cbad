use proptest::prelude::*;

use super::*;

const MS: u64 = 1_000_000;
/// The sensor lag of the OSPJ boards' pressure sensors [s].
const LAG_S: f64 = 0.45;

fn noise() -> EstimatorNoise {
    EstimatorNoise::default()
}

/// The reading of a first-order sensor of time constant `tau` sampled every
/// 10 ms while the true value follows `truth`, starting settled.
fn lagged_readings(truth: impl Fn(f64) -> f64, tau: f64, samples: usize) -> Vec<(u64, f64, f64)> {
    let dt = 0.01;
    let mut y = truth(0.0);
    (0..samples)
        .map(|k| {
            let t = k as f64 * dt;
            if k > 0 {
                // Exact for the input held over the step at its new value,
                // integrated finely enough for these tests.
                for sub in 0..10 {
                    let ts = t - dt + (sub as f64 + 0.5) * dt / 10.0;
                    y += (truth(ts) - y) * (1.0 - (-dt / 10.0 / tau).exp());
                }
            }
            (k as u64 * 10 * MS, y, truth(t))
        })
        .collect()
}

#[test]
fn a_constant_chord_converges_to_its_value_with_a_shrinking_deviation() {
    let mut f = ChordFilter::new(&noise());
    let first = f.update(0, 0.052);
    let mut last = first;
    for k in 1..500 {
        last = f.update(k * 10 * MS, 0.052);
    }
    assert!((last.value - 0.052).abs() < 1e-9, "{last:?}");
    assert!(last.std < first.std / 2.0, "{first:?} → {last:?}");
}

#[test]
fn a_constant_pressure_reading_converges_to_that_pressure() {
    let mut f = PressureFilter::new(LAG_S, &noise());
    let first = f.update(0, 18_000.0);
    let mut halfway = first;
    let mut last = first;
    for k in 1..1000 {
        last = f.update(k * 10 * MS, 18_000.0);
        if k == 500 {
            halfway = last;
        }
    }
    assert!((last.value - 18_000.0).abs() < 1e-3, "{last:?}");
    assert!(last.std < first.std / 10.0, "{first:?} → {last:?}");
    assert!(
        (last.std - halfway.std).abs() < 0.01 * last.std,
        "the deviation settles: {halfway:?} → {last:?}"
    );
}

#[test]
fn the_lag_is_undone_on_a_ramp() {
    // True pressure rises 5 kPa/s; the sensor reads τ·5 kPa = 2.25 kPa low
    // once settled. The estimate follows the truth, not the reading (with
    // a process noise that lets the rate settle in 3 s; the default, tuned
    // for the joints' slow programmes, leaves ~160 Pa on this ramp).
    let readings = lagged_readings(|t| 10_000.0 + 5_000.0 * t, LAG_S, 600);
    let fast = EstimatorNoise {
        pressure_acceleration_psd: 1e7,
        ..noise()
    };
    let mut f = PressureFilter::new(LAG_S, &fast);
    let mut worst = 0.0f64;
    for (k, &(t, y, truth)) in readings.iter().enumerate() {
        let e = f.update(t, y);
        if k > 300 {
            worst = worst.max((e.value - truth).abs());
            assert!(truth - y > 2_000.0, "the reading lags");
        }
    }
    assert!(worst < 100.0, "worst error after 3 s: {worst} Pa");
}

#[test]
fn a_pressure_step_does_not_overshoot_beyond_a_small_bound() {
    // Chamber pressure steps 0 → 20 kPa at 1 s; the sensor lags it: the
    // estimate overshoots by less than half the step (a causal inverse of
    // the lag cannot know the step ended). A step of the reading itself
    // stays under 4× the step, where the derivative compensator (the
    // engine's earlier default) gives 8.5×.
    let step = 20_000.0;
    let readings = lagged_readings(|t| if t < 1.0 { 0.0 } else { step }, LAG_S, 600);
    let mut f = PressureFilter::new(LAG_S, &noise());
    let peak = readings
        .iter()
        .map(|&(t, y, _)| f.update(t, y).value)
        .fold(f64::MIN, f64::max);
    let final_value = f.current().unwrap().value;
    assert!((final_value - step).abs() < 200.0, "settles: {final_value}");
    assert!(
        peak <= 1.5 * step,
        "overshoot: peak {peak} for a {step} step"
    );
    let mut derivative = crate::lag::PressureLagCompensator::new(LAG_S, 0.05);
    let derivative_peak = readings
        .iter()
        .map(|&(t, y, _)| derivative.update(t, y))
        .fold(f64::MIN, f64::max);
    assert!(derivative_peak >= step, "{derivative_peak}");
    // A step of the reading itself (a sensor re-zeroed, a jump): the
    // derivative compensator answers τ/filter times the step at once.
    let mut f = PressureFilter::new(LAG_S, &noise());
    let mut derivative = crate::lag::PressureLagCompensator::new(LAG_S, 0.05);
    let (mut peak, mut derivative_peak) = (f64::MIN, f64::MIN);
    for k in 0..600u64 {
        let y = if k < 100 { 0.0 } else { step };
        peak = peak.max(f.update(k * 10 * MS, y).value);
        derivative_peak = derivative_peak.max(derivative.update(k * 10 * MS, y));
    }
    assert!(peak <= 4.0 * step, "reading step: peak {peak}");
    assert!(
        derivative_peak >= 7.0 * step,
        "the old compensator: {derivative_peak}"
    );
}

#[test]
fn a_chord_step_does_not_overshoot_beyond_a_small_bound() {
    let mut f = ChordFilter::new(&noise());
    let (low, high) = (0.050, 0.055);
    let mut peak = f64::MIN;
    for k in 0..600u64 {
        let z = if k < 100 { low } else { high };
        peak = peak.max(f.update(k * 10 * MS, z).value);
    }
    assert!((f.current().unwrap().value - high).abs() < 1e-6);
    assert!(
        peak - high <= 0.25 * (high - low),
        "overshoot {} mm of a 5 mm step",
        (peak - high) * 1e3
    );
}

#[test]
fn filtering_beats_the_raw_noise_and_the_deviation_covers_the_error() {
    // A slow sinusoid measured with the default noise and quantisation:
    // the filtered chord is closer to the truth than the readings, and
    // about 68 % of its errors lie within its own 1σ.
    use std::f64::consts::TAU;
    let n = noise();
    let mut f = ChordFilter::new(&n);
    // A deterministic pseudo-random sequence (no rand dependency here).
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut gauss = || {
        let mut u = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (a, b) = (u().max(1e-300), u());
        (-2.0 * a.ln()).sqrt() * (TAU * b).cos()
    };
    let (mut raw_sq, mut est_sq, mut within, mut count) = (0.0, 0.0, 0, 0);
    for k in 0..6000u64 {
        let t = k as f64 * 0.01;
        let truth = 0.050 + 0.006 * (TAU * t / 9.0).sin();
        let reading = ((truth + n.range_noise_m * gauss()) / n.range_resolution_m).round()
            * n.range_resolution_m;
        let e = f.update(k * 10 * MS, reading);
        if k > 200 {
            raw_sq += (reading - truth).powi(2);
            est_sq += (e.value - truth).powi(2);
            within += usize::from((e.value - truth).abs() <= e.std);
            count += 1;
        }
    }
    let (raw, est) = (
        (raw_sq / count as f64).sqrt(),
        (est_sq / count as f64).sqrt(),
    );
    assert!(est < 0.6 * raw, "filtered {est} vs raw {raw}");
    let coverage = within as f64 / count as f64;
    assert!(
        (0.55..=0.85).contains(&coverage),
        "1σ holds {coverage} of the errors"
    );
}

#[test]
fn without_lag_the_reading_is_the_pressure() {
    let mut f = PressureFilter::new(0.0, &noise());
    let mut last = f.update(0, 5_000.0);
    for k in 1..200 {
        last = f.update(k * 10 * MS, 5_000.0);
    }
    assert!((last.value - 5_000.0).abs() < 1e-6);
}

#[test]
fn a_long_gap_restarts_from_the_new_reading() {
    let mut f = ChordFilter::new(&noise());
    for k in 0..100 {
        f.update(k * 10 * MS, 0.05);
    }
    let e = f.update(100 * 10 * MS + 2_000 * MS, 0.06);
    assert_eq!(e.value, 0.06, "no prediction across a 2 s gap");
}

proptest! {
    #[test]
    fn outputs_stay_finite_for_any_readings(
        steps in proptest::collection::vec((0u64..2_000_000_000, -1e6f64..1e6, 0.0f64..1.0), 1..200),
        lag in 0.0f64..2.0,
    ) {
        let mut chord = ChordFilter::new(&noise());
        let mut pressure = PressureFilter::new(lag, &noise());
        let mut t = 0u64;
        for (dt, p, c) in steps {
            t = t.saturating_add(dt / 100);
            let e = pressure.update(t, p);
            prop_assert!(e.value.is_finite() && e.std.is_finite() && e.std >= 0.0, "{e:?}");
            let e = chord.update(t, c);
            prop_assert!(e.value.is_finite() && e.std.is_finite() && e.std >= 0.0, "{e:?}");
        }
    }

    #[test]
    fn a_constant_pressure_converges_for_any_lag_and_level(
        level in -50_000.0f64..200_000.0,
        lag in 0.0f64..1.5,
    ) {
        let mut f = PressureFilter::new(lag, &noise());
        let mut last = f.update(0, level);
        for k in 1..1500u64 {
            last = f.update(k * 10 * MS, level);
        }
        prop_assert!((last.value - level).abs() < 1e-3 * level.abs().max(1.0), "{last:?}");
    }
}
