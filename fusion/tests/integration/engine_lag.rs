//! Pressure lag compensation: faster convergence than the raw reading of a
//! first-order sensor, and strictly causal.

use proptest::prelude::*;
use softmesh_fusion::PressureLagCompensator;

/// Irregular sample times: steps of 5..=15 ms from a pseudo-random walk.
fn sample_times(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed | 1;
    let mut t = 0.0;
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            t += 0.005 + 0.010 * ((s >> 11) as f64 / (1u64 << 53) as f64);
            t
        })
        .collect()
}

fn ns(t_s: f64) -> u64 {
    (t_s * 1e9).round() as u64
}

/// First time after which |value − truth| stays within `tol` to the end.
fn settle_time(times: &[f64], values: &[f64], truth: impl Fn(f64) -> f64, tol: f64) -> f64 {
    let last_bad = times
        .iter()
        .zip(values)
        .rposition(|(&t, &v)| (v - truth(t)).abs() > tol);
    last_bad.map_or(times[0], |i| {
        times.get(i + 1).copied().unwrap_or(f64::INFINITY)
    })
}

proptest! {
    #[test]
    fn compensated_step_converges_much_faster_than_the_raw_reading(
        tau in 0.1f64..1.0,
        filter_share in 0.0f64..0.1,
        amplitude in 1_000.0f64..30_000.0,
        seed in any::<u64>(),
    ) {
        // The derivative filter is meant to be much faster than the sensor.
        let filter = filter_share * tau;
        let times = sample_times(800, seed);
        // Exact first-order response to a step at t = 0.
        let raw: Vec<f64> = times.iter().map(|t| amplitude * (1.0 - (-t / tau).exp())).collect();
        let mut c = PressureLagCompensator::new(tau, filter);
        let out: Vec<f64> = times.iter().zip(&raw).map(|(&t, &y)| c.update(ns(t), y)).collect();
        let tol = 0.05 * amplitude;
        let raw_settle = settle_time(&times, &raw, |_| amplitude, tol);
        let comp_settle = settle_time(&times, &out, |_| amplitude, tol);
        prop_assert!(raw_settle > 2.9 * tau, "raw {raw_settle}");
        prop_assert!(comp_settle < raw_settle / 2.0, "compensated {comp_settle}, raw {raw_settle}");
        // One time constant after the step the raw reading is still 37 % off.
        let i = times.iter().position(|&t| t >= tau).unwrap();
        let (raw_error, comp_error) = ((raw[i] - amplitude).abs(), (out[i] - amplitude).abs());
        prop_assert!(comp_error < 0.3 * raw_error, "at t = tau: compensated {comp_error}, raw {raw_error}");
    }

    #[test]
    fn compensated_ramp_converges_while_the_raw_reading_lags(
        tau in 0.1f64..1.0,
        filter in 0.005f64..0.05,
        rate in 1_000.0f64..20_000.0,
        seed in any::<u64>(),
    ) {
        let times = sample_times(800, seed);
        // First-order response to p = rate·t: y = rate·(t − τ(1 − e^(−t/τ))).
        let raw: Vec<f64> = times
            .iter()
            .map(|&t| rate * (t - tau * (1.0 - (-t / tau).exp())))
            .collect();
        let mut c = PressureLagCompensator::new(tau, filter);
        let out: Vec<f64> = times.iter().zip(&raw).map(|(&t, &y)| c.update(ns(t), y)).collect();
        let end = times.len() - 1;
        let raw_error = (raw[end] - rate * times[end]).abs();
        let comp_error = (out[end] - rate * times[end]).abs();
        prop_assert!(raw_error > 0.9 * rate * tau);
        prop_assert!(comp_error < 0.02 * raw_error, "compensated {comp_error}, raw {raw_error}");
    }

    #[test]
    fn the_compensator_never_looks_at_future_samples(
        prefix in proptest::collection::vec(-50_000.0f64..50_000.0, 1..50),
        tail_a in proptest::collection::vec(-50_000.0f64..50_000.0, 1..20),
        tail_b in proptest::collection::vec(-50_000.0f64..50_000.0, 1..20),
        seed in any::<u64>(),
    ) {
        let times = sample_times(prefix.len() + 20, seed);
        let run = |tail: &[f64]| {
            let mut c = PressureLagCompensator::new(0.45, 0.05);
            prefix
                .iter()
                .chain(tail)
                .zip(&times)
                .map(|(&y, &t)| c.update(ns(t), y))
                .collect::<Vec<f64>>()
        };
        let (a, b) = (run(&tail_a), run(&tail_b));
        prop_assert_eq!(&a[..prefix.len()], &b[..prefix.len()]);
    }

    #[test]
    fn zero_tau_passes_every_reading_through(
        values in proptest::collection::vec(-50_000.0f64..50_000.0, 1..50),
    ) {
        let mut c = PressureLagCompensator::new(0.0, 0.05);
        for (i, &v) in values.iter().enumerate() {
            prop_assert_eq!(c.update(i as u64 * 10_000_000, v), v);
        }
    }
}
