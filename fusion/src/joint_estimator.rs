//! Causal state estimation of one joint actuator's chord and chamber
//! pressure: two small Kalman filters, one sample at a time, never looking
//! ahead. Pure: timestamps and readings in, estimates with their standard
//! deviations out.
//!
//! - Chord: a constant-velocity model `[l, l̇]` driven by white acceleration
//!   of spectral density `chord_acceleration_psd` [m²/s³], measured with
//!   the range noise and quantisation of the calibration
//!   (σ² = σ_range² + step²/12).
//! - Pressure: the chamber pressure p follows a constant-rate model
//!   `[p, ṗ]` driven by white pressure acceleration of spectral density
//!   `pressure_acceleration_psd` [Pa²/s⁵]; the sensor reading y lags it as a
//!   first-order system τ·ẏ + y = p (τ = the engine's `pressure_lag_s`,
//!   0.45 s by default) and is the third state. Only y is measured, with
//!   σ = `pressure_noise_pa`. With τ = 0 the reading is the pressure.
//!
//! The filters replace the derivative compensator of [`crate::lag`]
//! (p̂ = y + τ·ŷ'), whose noise grows with τ/filter time and whose step
//! response overshoots several times.

use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

use crate::model::EstimatorNoise;

/// A gap between samples longer than this restarts a filter [s]: the state
/// is too old to predict from.
pub const RESTART_GAP_S: f64 = 1.0;

/// An estimate and its standard deviation, in the reading's unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    pub value: f64,
    pub std: f64,
}

/// Initial rate uncertainty of a chord [m/s].
pub(crate) const CHORD_RATE_STD_0: f64 = 0.05;
/// Initial uncertainty of the chamber pressure around the first reading
/// [Pa] (unknown lag state: the pressure may be anywhere near it).
const PRESSURE_STD_0: f64 = 5_000.0;
/// Initial pressure rate uncertainty [Pa/s].
const PRESSURE_RATE_STD_0: f64 = 20_000.0;

/// Seconds between two sample times, `None` when `now` is not after `then`.
pub(crate) fn elapsed_s(then_ns: u64, now_ns: u64) -> Option<f64> {
    (now_ns > then_ns).then(|| (now_ns - then_ns) as f64 * 1e-9)
}

/// Process noise of a constant-velocity model over `dt` with white
/// acceleration of spectral density `q`.
pub(crate) fn constant_velocity_noise(q: f64, dt: f64) -> Matrix2<f64> {
    let (dt2, dt3) = (dt * dt, dt * dt * dt);
    Matrix2::new(q * dt3 / 3.0, q * dt2 / 2.0, q * dt2 / 2.0, q * dt)
}

/// Kalman filter of one laser chord.
#[derive(Debug, Clone, PartialEq)]
pub struct ChordFilter {
    noise_var: f64,
    acceleration_psd: f64,
    state: Option<(u64, Vector2<f64>, Matrix2<f64>)>,
}

impl ChordFilter {
    pub fn new(noise: &EstimatorNoise) -> Self {
        Self {
            noise_var: noise.range_variance_m2(),
            acceleration_psd: noise.chord_acceleration_psd,
            state: None,
        }
    }

    /// Feeds one chord reading [m] taken at `timestamp_ns`; returns the
    /// filtered chord. A non-finite reading leaves the state alone.
    pub fn update(&mut self, timestamp_ns: u64, chord_m: f64) -> Estimate {
        if !chord_m.is_finite() {
            return self.current().unwrap_or(Estimate {
                value: chord_m,
                std: f64::INFINITY,
            });
        }
        let (x, p) = match self.state {
            Some((then, x, p)) => match elapsed_s(then, timestamp_ns) {
                Some(dt) if dt > RESTART_GAP_S => self.start(chord_m),
                Some(dt) => {
                    let f = Matrix2::new(1.0, dt, 0.0, 1.0);
                    (
                        f * x,
                        f * p * f.transpose() + constant_velocity_noise(self.acceleration_psd, dt),
                    )
                }
                None => (x, p),
            },
            None => self.start(chord_m),
        };
        // Measurement of the first state: scalar innovation.
        let s = p[(0, 0)] + self.noise_var;
        let gain = Vector2::new(p[(0, 0)], p[(1, 0)]) / s;
        let x = x + gain * (chord_m - x[0]);
        let h = nalgebra::RowVector2::new(1.0, 0.0);
        let p = (Matrix2::identity() - gain * h) * p;
        let p = symmetric2(p);
        let then = self
            .state
            .map_or(timestamp_ns, |(t, _, _)| t.max(timestamp_ns));
        self.state = Some((then, x, p));
        self.current().unwrap_or(Estimate {
            value: chord_m,
            std: self.noise_var.sqrt(),
        })
    }

    fn start(&self, chord_m: f64) -> (Vector2<f64>, Matrix2<f64>) {
        (
            Vector2::new(chord_m, 0.0),
            Matrix2::new(
                self.noise_var.max(1e-12),
                0.0,
                0.0,
                CHORD_RATE_STD_0 * CHORD_RATE_STD_0,
            ),
        )
    }

    /// The latest estimate.
    pub fn current(&self) -> Option<Estimate> {
        self.state.map(|(_, x, p)| Estimate {
            value: x[0],
            std: p[(0, 0)].max(0.0).sqrt(),
        })
    }

    /// Forgets the state (after a fault or a clock re-base).
    pub fn reset(&mut self) {
        self.state = None;
    }
}

fn symmetric2(p: Matrix2<f64>) -> Matrix2<f64> {
    (p + p.transpose()) * 0.5
}

fn symmetric3(p: Matrix3<f64>) -> Matrix3<f64> {
    (p + p.transpose()) * 0.5
}

/// Kalman filter of one chamber pressure seen through a lagging sensor.
///
/// The pressure rate is a Singer process: it decays toward 0 with time
/// constant `pressure_rate_decay_s` between kicks, so a step in pressure is
/// not extrapolated forever. Inverting a 450 ms lag causally, an ideal
/// step still overshoots by about 40 % for a few hundred milliseconds (the
/// derivative compensator: several times the step).
#[derive(Debug, Clone, PartialEq)]
pub struct PressureFilter {
    lag_s: f64,
    rate_decay_s: f64,
    noise_var: f64,
    acceleration_psd: f64,
    /// Time, state `[p, ṗ, y]` and covariance.
    state: Option<(u64, Vector3<f64>, Matrix3<f64>)>,
}

impl PressureFilter {
    /// A filter for a sensor of first-order time constant `lag_s` [s]
    /// (negative or non-finite: 0, no lag).
    pub fn new(lag_s: f64, noise: &EstimatorNoise) -> Self {
        Self {
            lag_s: if lag_s.is_finite() && lag_s > 0.0 {
                lag_s
            } else {
                0.0
            },
            rate_decay_s: noise.pressure_rate_decay_s,
            noise_var: noise.pressure_noise_pa * noise.pressure_noise_pa,
            acceleration_psd: noise.pressure_acceleration_psd,
            state: None,
        }
    }

    /// Transition over `dt` of `[p, ṗ, y]`: p and ṗ at constant rate, y the
    /// exact response of the lag to that ramp.
    fn transition(&self, dt: f64) -> Matrix3<f64> {
        let e = if self.lag_s > 0.0 {
            (-dt / self.lag_s).exp()
        } else {
            0.0
        };
        let ramp = dt - self.lag_s * (1.0 - e);
        let decay = (-dt / self.rate_decay_s).exp();
        let advance = self.rate_decay_s * (1.0 - decay);
        Matrix3::new(1.0, advance, 0.0, 0.0, decay, 0.0, 1.0 - e, ramp, e)
    }

    /// Process noise over `dt`: the constant-rate block of p, carried into
    /// y by the lag's share of the interval (an approximation that keeps
    /// the matrix positive semi-definite; y's share is small at 100 Hz).
    fn process_noise(&self, dt: f64, f: &Matrix3<f64>) -> Matrix3<f64> {
        let q2 = constant_velocity_noise(self.acceleration_psd, dt);
        let g = nalgebra::Matrix3x2::new(1.0, 0.0, 0.0, 1.0, f[(2, 0)], f[(2, 1)]);
        symmetric3(g * q2 * g.transpose())
    }

    /// Feeds one sensor reading [Pa] taken at `timestamp_ns`; returns the
    /// estimated chamber pressure. A non-finite reading leaves the state alone.
    pub fn update(&mut self, timestamp_ns: u64, reading_pa: f64) -> Estimate {
        if !reading_pa.is_finite() {
            return self.current().unwrap_or(Estimate {
                value: reading_pa,
                std: f64::INFINITY,
            });
        }
        let (x, p) = match self.state {
            Some((then, x, p)) => match elapsed_s(then, timestamp_ns) {
                Some(dt) if dt > RESTART_GAP_S => self.start(reading_pa),
                Some(dt) => {
                    let f = self.transition(dt);
                    let q = self.process_noise(dt, &f);
                    (f * x, symmetric3(f * p * f.transpose() + q))
                }
                None => (x, p),
            },
            None => self.start(reading_pa),
        };
        // With no lag the reading measures p itself.
        let measured = if self.lag_s > 0.0 { 2 } else { 0 };
        let s = p[(measured, measured)] + self.noise_var;
        let gain = p.column(measured) / s;
        let innovation = reading_pa - x[measured];
        let x = x + gain * innovation;
        let mut h = nalgebra::RowVector3::zeros();
        h[measured] = 1.0;
        let i_kh = Matrix3::identity() - gain * h;
        // Joseph form: stays positive semi-definite in floating point.
        let p = symmetric3(i_kh * p * i_kh.transpose() + gain * gain.transpose() * self.noise_var);
        let then = self
            .state
            .map_or(timestamp_ns, |(t, _, _)| t.max(timestamp_ns));
        self.state = Some((then, x, p));
        self.current().unwrap_or(Estimate {
            value: reading_pa,
            std: self.noise_var.sqrt(),
        })
    }

    fn start(&self, reading_pa: f64) -> (Vector3<f64>, Matrix3<f64>) {
        let p0 = if self.lag_s > 0.0 {
            PRESSURE_STD_0 * PRESSURE_STD_0
        } else {
            self.noise_var.max(1e-6)
        };
        (
            Vector3::new(reading_pa, 0.0, reading_pa),
            Matrix3::from_diagonal(&Vector3::new(
                p0,
                PRESSURE_RATE_STD_0 * PRESSURE_RATE_STD_0,
                self.noise_var.max(1e-6),
            )),
        )
    }

    /// The latest estimate of the chamber pressure.
    pub fn current(&self) -> Option<Estimate> {
        self.state.map(|(_, x, p)| Estimate {
            value: x[0],
            std: p[(0, 0)].max(0.0).sqrt(),
        })
    }

    /// Forgets the state (after a fault or a clock re-base).
    pub fn reset(&mut self) {
        self.state = None;
    }
}

#[cfg(test)]
#[path = "joint_estimator_tests.rs"]
mod tests;
