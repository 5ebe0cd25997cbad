//! Causal state estimation of a whole joint: its actuators' chords and
//! pressures filtered in the joint's modes instead of one actuator at a
//! time. Pure: timestamps and readings in, estimates with their covariance
//! out.
//!
//! A constant-curvature joint of n actuators has three degrees of freedom
//! (length and the two components of the bend), and its axial force is the
//! sum over actuators. The readings are turned into an orthonormal set of
//! modes — the mean (what the length and F_z depend on), the two bending
//! modes (what the bend and torque depend on) and, for n > 3, the rest (no
//! motion of a constant-curvature joint moves them: the constraint between
//! opposite actuators) — and each mode is filtered by the filters of
//! [`crate::joint_estimator`] with its own process noise. The mean of a
//! joint's chords moves only as fast as its load and mean pressure change,
//! so it can be smoothed much more than a bend that follows the pressure
//! programme; the rest modes, which hold only each actuator's build
//! spread, even more.
//!
//! With equal process noise in every mode this is exactly the
//! per-actuator filter (the transform is orthonormal and the filters are
//! linear and identical).

use nalgebra::{Matrix2, RowVector2, Vector2};

use crate::joint_estimator::{
    constant_velocity_noise, elapsed_s, ChordFilter, Estimate, PressureFilter, CHORD_RATE_STD_0,
    RESTART_GAP_S,
};
use crate::model::joint::actuator_direction;
use crate::model::EstimatorNoise;

/// Process noise of each kind of mode, as a multiple of the calibration's
/// per-actuator spectral density (`chord_acceleration_psd`,
/// `pressure_acceleration_psd`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeScales {
    /// Of the mean mode (length, F_z).
    pub mean: f64,
    /// Of the two bending modes.
    pub bend: f64,
    /// Of the modes no constant-curvature motion moves (n > 3).
    pub rest: f64,
}

impl ModeScales {
    /// Every mode as one actuator: the per-actuator filter.
    pub const UNIFORM: Self = Self {
        mean: 1.0,
        bend: 1.0,
        rest: 1.0,
    };

    fn of(&self, mode: usize) -> f64 {
        match mode {
            0 => self.mean,
            1 | 2 => self.bend,
            _ => self.rest,
        }
    }
}

/// An orthonormal basis of n actuators' readings: column 0 the mean
/// direction, 1 and 2 the bending directions (cos ψ_i, sin ψ_i), the rest
/// completing it (Gram–Schmidt from the unit vectors). Row-major n × n,
/// `basis[i * n + k]` = weight of actuator i in mode k.
pub fn modal_basis(n: usize) -> Vec<f64> {
    let mut columns: Vec<Vec<f64>> = Vec::with_capacity(n);
    let mut candidates: Vec<Vec<f64>> = vec![
        vec![1.0; n],
        (0..n).map(|i| actuator_direction(i, n).0).collect(),
        (0..n).map(|i| actuator_direction(i, n).1).collect(),
    ];
    candidates.extend((0..n).map(|j| (0..n).map(|i| f64::from(u8::from(i == j))).collect()));
    for mut v in candidates {
        if columns.len() == n {
            break;
        }
        for c in &columns {
            let dot: f64 = v.iter().zip(c).map(|(a, b)| a * b).sum();
            for (x, y) in v.iter_mut().zip(c) {
                *x -= dot * y;
            }
        }
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm > 1e-9 {
            columns.push(v.into_iter().map(|x| x / norm).collect());
        }
    }
    let mut basis = vec![0.0; n * n];
    for (k, c) in columns.iter().enumerate() {
        for (i, &w) in c.iter().enumerate() {
            basis[i * n + k] = w;
        }
    }
    basis
}

/// Most readings a joint filter takes: a joint's actuators.
const MAX: usize = softmesh_schema::JointPose::MAX_ACTUATORS;

/// Up to [`MAX`] numbers held inline (no allocation per update), read as
/// a slice.
#[derive(Clone, Copy, PartialEq)]
pub struct Inline<const N: usize> {
    items: [f64; N],
    len: usize,
}

impl<const N: usize> Inline<N> {
    /// `len` zeros (at most `N`).
    fn zeros(len: usize) -> Self {
        Self {
            items: [0.0; N],
            len: len.min(N),
        }
    }
}

impl<const N: usize> std::ops::Deref for Inline<N> {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        &self.items[..self.len]
    }
}

impl<const N: usize> std::ops::DerefMut for Inline<N> {
    fn deref_mut(&mut self) -> &mut [f64] {
        &mut self.items[..self.len]
    }
}

impl<const N: usize> std::fmt::Debug for Inline<N> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

/// Estimates of n readings: values and their n × n covariance (row-major).
#[derive(Debug, Clone, PartialEq)]
pub struct JointEstimate {
    pub values: Inline<MAX>,
    pub covariance: Inline<{ MAX * MAX }>,
}

impl JointEstimate {
    /// The standard deviation of reading `i`.
    pub fn std(&self, i: usize) -> f64 {
        let n = self.values.len();
        self.covariance[i * n + i].max(0.0).sqrt()
    }
}

/// Filters of one joint's chords, mode by mode.
#[derive(Debug, Clone, PartialEq)]
pub struct ModalChordFilter {
    n: usize,
    basis: Vec<f64>,
    modes: Vec<ChordFilter>,
    /// When set, the mean mode is this switching filter instead of
    /// `modes[0]`.
    mean: Option<SwitchingChordFilter>,
}

/// The mean mode's quiet model: its spectral density as a multiple of the
/// mean mode's, and the rate of switching between quiet and moving.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuietMean {
    pub psd_scale: f64,
    pub switch_rate_hz: f64,
}

/// Filters of one joint's pressures, mode by mode.
#[derive(Debug, Clone, PartialEq)]
pub struct ModalPressureFilter {
    n: usize,
    basis: Vec<f64>,
    modes: Vec<PressureFilter>,
}

/// The readings in mode coordinates: yₖ = Σᵢ B[i,k]·xᵢ.
fn to_modes(basis: &[f64], x: &[f64]) -> Inline<MAX> {
    let n = x.len();
    let mut y = Inline::zeros(n);
    for (k, y) in y.iter_mut().enumerate() {
        *y = (0..n).map(|i| basis[i * n + k] * x[i]).sum();
    }
    y
}

/// Each mode's filter fed its coordinate of `y`: the estimates, on the
/// stack, and how many there are.
fn update_modes<F>(
    modes: &mut [F],
    y: &[f64],
    mut update: impl FnMut(&mut F, f64) -> Estimate,
) -> ([Estimate; MAX], usize) {
    let mut estimates = [Estimate {
        value: 0.0,
        std: 0.0,
    }; MAX];
    let n = modes.len().min(y.len()).min(MAX);
    for ((e, f), &y) in estimates.iter_mut().zip(modes.iter_mut()).zip(y) {
        *e = update(f, y);
    }
    (estimates, n)
}

/// Mode estimates back to readings: x = B·y, C = B·diag(var)·Bᵀ (the
/// modes' errors are independent).
fn from_modes(basis: &[f64], modes: &[Estimate]) -> JointEstimate {
    let n = modes.len().min(MAX);
    let mut values = Inline::zeros(n);
    for (i, v) in values.iter_mut().enumerate() {
        *v = (0..n).map(|k| basis[i * n + k] * modes[k].value).sum();
    }
    let mut covariance = Inline::zeros(n * n);
    for i in 0..n {
        for j in 0..n {
            covariance[i * n + j] = (0..n)
                .map(|k| basis[i * n + k] * basis[j * n + k] * modes[k].std * modes[k].std)
                .sum();
        }
    }
    JointEstimate { values, covariance }
}

/// One noise per mode: the mean of the actuators' measurement noise (a
/// mode is an orthonormal mix of them) with the mode's process noise.
fn mode_noises(noise: &[EstimatorNoise], scales: &ModeScales, chord: bool) -> Vec<EstimatorNoise> {
    let n = noise.len().max(1) as f64;
    let mean = |f: fn(&EstimatorNoise) -> f64| noise.iter().map(f).sum::<f64>() / n;
    let mut base = noise.first().copied().unwrap_or_default();
    base.range_noise_m = mean(|e| e.range_noise_m * e.range_noise_m).sqrt();
    base.range_resolution_m = mean(|e| e.range_resolution_m * e.range_resolution_m).sqrt();
    base.pressure_noise_pa = mean(|e| e.pressure_noise_pa * e.pressure_noise_pa).sqrt();
    base.chord_acceleration_psd = mean(|e| e.chord_acceleration_psd);
    base.pressure_acceleration_psd = mean(|e| e.pressure_acceleration_psd);
    (0..noise.len())
        .map(|k| {
            let mut m = base;
            if chord {
                m.chord_acceleration_psd *= scales.of(k);
            } else {
                m.pressure_acceleration_psd *= scales.of(k);
            }
            m
        })
        .collect()
}

impl ModalChordFilter {
    /// Filters for the actuators of `noise` (one per actuator, in order).
    pub fn new(noise: &[EstimatorNoise], scales: &ModeScales, quiet: Option<QuietMean>) -> Self {
        let n = noise.len();
        let noises = mode_noises(noise, scales, true);
        let mean = quiet.zip(noises.first()).map(|(q, m)| {
            SwitchingChordFilter::new(
                m.range_variance_m2(),
                m.chord_acceleration_psd * q.psd_scale,
                m.chord_acceleration_psd,
                q.switch_rate_hz,
            )
        });
        Self {
            n,
            basis: modal_basis(n),
            modes: noises.iter().map(ChordFilter::new).collect(),
            mean,
        }
    }

    /// Feeds one set of chord readings [m] taken at `timestamp_ns`, one per
    /// actuator; `None` when their number is not the joint's or one is not
    /// finite (the state is left alone).
    pub fn update(&mut self, timestamp_ns: u64, chords_m: &[f64]) -> Option<JointEstimate> {
        self.update_with_input(timestamp_ns, chords_m, 0.0)
    }

    /// [`Self::update`] with the mean chord's known motion since the last
    /// set [m] (the same change of every chord: what the change of the
    /// mean pressure moves them by under an unchanged load); only the
    /// switching mean mode takes it.
    pub fn update_with_input(
        &mut self,
        timestamp_ns: u64,
        chords_m: &[f64],
        mean_motion_m: f64,
    ) -> Option<JointEstimate> {
        if chords_m.len() != self.n || chords_m.iter().any(|c| !c.is_finite()) {
            return None;
        }
        let y = to_modes(&self.basis, chords_m);
        let (mut estimates, n) =
            update_modes(&mut self.modes, &y, |f, y| f.update(timestamp_ns, y));
        let estimates = &mut estimates[..n];
        if let (Some(mean), Some(first)) = (self.mean.as_mut(), estimates.first_mut()) {
            // Mode 0 is Σ chords / √n: a motion of every chord moves it √n times.
            let input = mean_motion_m * (self.n as f64).sqrt();
            *first = mean.update_with_input(timestamp_ns, y[0], input);
        }
        Some(from_modes(&self.basis, estimates))
    }

    /// The joint filter the calibration's noise describes: the bending
    /// and rest modes at `chord_acceleration_psd`, the mean mode switching
    /// between `mean_chord_quiet_psd` and `mean_chord_acceleration_psd`.
    pub fn for_joint(noise: &[EstimatorNoise]) -> Self {
        let n = noise.len().max(1) as f64;
        let mean = |f: fn(&EstimatorNoise) -> f64| noise.iter().map(f).sum::<f64>() / n;
        let base = mean(|e| e.chord_acceleration_psd);
        let moving = mean(|e| e.mean_chord_acceleration_psd);
        let scales = ModeScales {
            mean: moving / base,
            ..ModeScales::UNIFORM
        };
        let quiet = QuietMean {
            psd_scale: mean(|e| e.mean_chord_quiet_psd) / moving,
            switch_rate_hz: mean(|e| e.mean_chord_switch_rate_hz),
        };
        Self::new(noise, &scales, Some(quiet))
    }

    /// The weight of the mean mode's moving model (`None` without one).
    pub fn moving_weight(&self) -> Option<f64> {
        self.mean
            .as_ref()
            .and_then(SwitchingChordFilter::moving_weight)
    }

    pub fn reset(&mut self) {
        self.modes.iter_mut().for_each(ChordFilter::reset);
        if let Some(mean) = self.mean.as_mut() {
            mean.reset();
        }
    }
}

impl ModalPressureFilter {
    /// Filters for the actuators of `noise`, whose pressure sensors lag by
    /// the first-order time constant `lag_s`.
    pub fn new(lag_s: f64, noise: &[EstimatorNoise], scales: &ModeScales) -> Self {
        let n = noise.len();
        Self {
            n,
            basis: modal_basis(n),
            modes: mode_noises(noise, scales, false)
                .iter()
                .map(|m| PressureFilter::new(lag_s, m))
                .collect(),
        }
    }

    /// The joint filter the calibration's noise describes: every mode at
    /// `pressure_acceleration_psd` (a lower one for the mean did not help:
    /// measured offline, seeds 1–3), which is the per-actuator filter with
    /// the modes' covariance.
    pub fn for_joint(lag_s: f64, noise: &[EstimatorNoise]) -> Self {
        Self::new(lag_s, noise, &ModeScales::UNIFORM)
    }

    /// Feeds one set of pressure readings [Pa]; as [`ModalChordFilter::update`].
    pub fn update(&mut self, timestamp_ns: u64, readings_pa: &[f64]) -> Option<JointEstimate> {
        if readings_pa.len() != self.n || readings_pa.iter().any(|c| !c.is_finite()) {
            return None;
        }
        let y = to_modes(&self.basis, readings_pa);
        let (estimates, n) = update_modes(&mut self.modes, &y, |f, y| f.update(timestamp_ns, y));
        Some(from_modes(&self.basis, &estimates[..n]))
    }

    pub fn reset(&mut self) {
        self.modes.iter_mut().for_each(PressureFilter::reset);
    }
}

/// One constant-velocity Kalman filter `[x, ẋ]` of an IMM.
#[derive(Debug, Clone, Copy, PartialEq)]
struct CvModel {
    x: Vector2<f64>,
    p: Matrix2<f64>,
}

/// Two constant-velocity models of one mode, mixed by how well each
/// explains the readings (an interacting multiple-model filter): a quiet
/// one of spectral density `quiet_psd` for a joint at rest or moving
/// smoothly, a moving one of `moving_psd` for a load coming on or off.
/// The estimate and its variance are the models' mixture, so a switch
/// widens the published uncertainty while the two disagree.
#[derive(Debug, Clone, PartialEq)]
pub struct SwitchingChordFilter {
    noise_var: f64,
    psd: [f64; 2],
    /// Probability per second of leaving each model.
    switch_rate_hz: f64,
    state: Option<(u64, [CvModel; 2], [f64; 2])>,
}

/// Share of the weight no model falls below: the other model stays ready.
const MIN_MODEL_WEIGHT: f64 = 1e-4;

impl SwitchingChordFilter {
    /// `noise_var` [m²] is the reading's variance.
    pub fn new(noise_var: f64, quiet_psd: f64, moving_psd: f64, switch_rate_hz: f64) -> Self {
        Self {
            noise_var,
            psd: [quiet_psd, moving_psd],
            switch_rate_hz,
            state: None,
        }
    }

    fn start(&self, value: f64) -> ([CvModel; 2], [f64; 2]) {
        let model = CvModel {
            x: Vector2::new(value, 0.0),
            p: Matrix2::new(
                self.noise_var.max(1e-12),
                0.0,
                0.0,
                CHORD_RATE_STD_0 * CHORD_RATE_STD_0,
            ),
        };
        ([model; 2], [0.5, 0.5])
    }

    /// Feeds one reading taken at `timestamp_ns`; returns the estimate. A
    /// non-finite reading leaves the state alone.
    pub fn update(&mut self, timestamp_ns: u64, value: f64) -> Estimate {
        self.update_with_input(timestamp_ns, value, 0.0)
    }

    /// [`Self::update`] with a known motion since the last reading (a
    /// control input, added to the predicted value: what the pressures'
    /// change moves the chords by under an unchanged load).
    pub fn update_with_input(&mut self, timestamp_ns: u64, value: f64, input: f64) -> Estimate {
        let input = if input.is_finite() { input } else { 0.0 };
        if !value.is_finite() {
            return self.current().unwrap_or(Estimate {
                value,
                std: f64::INFINITY,
            });
        }
        let (then, models, weights) = match self.state {
            Some((then, models, weights)) => match elapsed_s(then, timestamp_ns) {
                Some(dt) if dt > RESTART_GAP_S => {
                    let (m, w) = self.start(value);
                    (timestamp_ns, m, w)
                }
                Some(dt) => {
                    let (m, w) = self.step(models, weights, dt, value, input);
                    (timestamp_ns, m, w)
                }
                None => {
                    let (m, w) = self.step(models, weights, 0.0, value, input);
                    (then, m, w)
                }
            },
            None => {
                let (m, w) = self.start(value);
                (timestamp_ns, m, w)
            }
        };
        self.state = Some((then, models, weights));
        self.current().unwrap_or(Estimate {
            value,
            std: self.noise_var.sqrt(),
        })
    }

    fn step(
        &self,
        models: [CvModel; 2],
        weights: [f64; 2],
        dt: f64,
        value: f64,
        input: f64,
    ) -> ([CvModel; 2], [f64; 2]) {
        let leave = (self.switch_rate_hz * dt).clamp(0.0, 0.5);
        let pi = [[1.0 - leave, leave], [leave, 1.0 - leave]];
        let mut out = models;
        let mut likelihood = [0.0; 2];
        let mut predicted = [0.0; 2];
        for j in 0..2 {
            // Mixing: model j starts from the blend of both, weighted by
            // how likely each was to turn into j.
            predicted[j] = pi[0][j] * weights[0] + pi[1][j] * weights[1];
            let mix = [
                pi[0][j] * weights[0] / predicted[j],
                pi[1][j] * weights[1] / predicted[j],
            ];
            let x0 = models[0].x * mix[0] + models[1].x * mix[1];
            let mut p0 = Matrix2::zeros();
            for i in 0..2 {
                let d = models[i].x - x0;
                p0 += (models[i].p + d * d.transpose()) * mix[i];
            }
            let f = Matrix2::new(1.0, dt, 0.0, 1.0);
            let x = f * x0 + Vector2::new(input, 0.0);
            let p = f * p0 * f.transpose() + constant_velocity_noise(self.psd[j], dt);
            let s = p[(0, 0)] + self.noise_var;
            let innovation = value - x[0];
            likelihood[j] =
                (-0.5 * innovation * innovation / s).exp() / (std::f64::consts::TAU * s).sqrt();
            let gain = Vector2::new(p[(0, 0)], p[(1, 0)]) / s;
            let h = RowVector2::new(1.0, 0.0);
            let i_kh = Matrix2::identity() - gain * h;
            let p = i_kh * p * i_kh.transpose() + gain * gain.transpose() * self.noise_var;
            out[j] = CvModel {
                x: x + gain * innovation,
                p: (p + p.transpose()) * 0.5,
            };
        }
        let total = predicted[0] * likelihood[0] + predicted[1] * likelihood[1];
        let mut w = if total.is_finite() && total > 0.0 {
            [
                predicted[0] * likelihood[0] / total,
                predicted[1] * likelihood[1] / total,
            ]
        } else {
            predicted
        };
        for weight in &mut w {
            *weight = weight.clamp(MIN_MODEL_WEIGHT, 1.0 - MIN_MODEL_WEIGHT);
        }
        (out, w)
    }

    /// The latest estimate: the models' mixture.
    pub fn current(&self) -> Option<Estimate> {
        self.state.map(|(_, models, w)| {
            let mean = models[0].x[0] * w[0] + models[1].x[0] * w[1];
            let var: f64 = (0..2)
                .map(|i| w[i] * (models[i].p[(0, 0)] + (models[i].x[0] - mean).powi(2)))
                .sum();
            Estimate {
                value: mean,
                std: var.max(0.0).sqrt(),
            }
        })
    }

    /// The weight of the moving model, in [0, 1].
    pub fn moving_weight(&self) -> Option<f64> {
        self.state.map(|(_, _, w)| w[1])
    }

    pub fn reset(&mut self) {
        self.state = None;
    }
}

#[cfg(test)]
#[path = "joint_estimator_modes_tests.rs"]
mod tests;
