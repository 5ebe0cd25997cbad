//! Seeded randomness and the small signal blocks every simulated sensor
//! shares: independent random streams, Gaussian noise, first-order lags
//! and quantisation.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// The random stream of one part of the simulation.
///
/// Every part (a joint's manufacturing spread, a board's noise, the grasp
/// jitter) draws from its own ChaCha stream of the scenario seed, so adding
/// or reordering draws in one part never changes another part.
pub(crate) fn stream_rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// Stream numbers, one block per kind of part.
pub(crate) mod streams {
    /// Manufacturing spread of joint `j`.
    pub const JOINT_BUILD: u64 = 0x100;
    /// Sensor noise of joint `j`.
    pub const JOINT_NOISE: u64 = 0x200;
    /// Manufacturing spread of finger `f`.
    pub const FINGER_BUILD: u64 = 0x300;
    /// Sensor noise of the gripper board.
    pub const GRIPPER_NOISE: u64 = 0x400;
    /// Object placement jitter of the grasp cycle.
    pub const GRASP_JITTER: u64 = 0x500;
}

/// A zero-mean Gaussian draw with standard deviation `sigma` (0 → 0).
pub(crate) fn gaussian(rng: &mut ChaCha8Rng, sigma: f64) -> f64 {
    if sigma <= 0.0 {
        return 0.0;
    }
    // `sigma` is finite and positive (scenario validation), so this cannot fail.
    match Normal::new(0.0, sigma) {
        Ok(normal) => normal.sample(rng),
        Err(_) => 0.0,
    }
}

/// A uniform draw in `[-spread, spread]` (0 → 0).
pub(crate) fn symmetric(rng: &mut ChaCha8Rng, spread: f64) -> f64 {
    if spread <= 0.0 {
        return 0.0;
    }
    rng.random_range(-spread..=spread)
}

/// Rounds `value` to the nearest multiple of `step` (`step <= 0` → unchanged).
pub(crate) fn quantize(value: f64, step: f64) -> f64 {
    if step <= 0.0 {
        value
    } else {
        (value / step).round() * step
    }
}

/// A first-order lag `τ·ẏ + y = x`, discretised exactly for an input held
/// constant between updates. The first update starts the output at the input.
#[derive(Debug, Clone)]
pub(crate) struct FirstOrderLag {
    tau_s: f64,
    state: Option<(f64, f64)>,
}

impl FirstOrderLag {
    /// A lag with time constant `tau_s` (≤ 0: no lag).
    pub(crate) fn new(tau_s: f64) -> Self {
        Self { tau_s, state: None }
    }

    /// Advances to time `t_s` with input `input` and returns the output.
    pub(crate) fn update(&mut self, t_s: f64, input: f64) -> f64 {
        let output = match self.state {
            None => input,
            Some(_) if self.tau_s <= 0.0 => input,
            Some((last_t, last_y)) => {
                let dt = (t_s - last_t).max(0.0);
                let alpha = 1.0 - (-dt / self.tau_s).exp();
                last_y + alpha * (input - last_y)
            }
        };
        self.state = Some((t_s, output));
        output
    }
}

/// A smooth seeded profile on `u ∈ [0, 1]` with values in `[-1, 1]`: a few
/// low cosine modes with random amplitudes and phases, scaled so that its
/// largest magnitude on the grid is exactly 1.
#[derive(Debug, Clone)]
pub(crate) struct SmoothProfile {
    modes: Vec<(f64, f64)>,
    scale: f64,
}

impl SmoothProfile {
    /// Number of grid points used to find the scale.
    const GRID: usize = 256;

    /// Draws `modes` cosine modes (mode k has wavelength 2/k of the length).
    pub(crate) fn draw(rng: &mut ChaCha8Rng, modes: usize) -> Self {
        let modes: Vec<(f64, f64)> = (0..modes)
            .map(|_| {
                let amplitude = rng.random_range(0.3..=1.0);
                let phase = rng.random_range(0.0..std::f64::consts::TAU);
                (amplitude, phase)
            })
            .collect();
        let mut profile = Self { modes, scale: 1.0 };
        let peak = (0..=Self::GRID)
            .map(|i| profile.raw(i as f64 / Self::GRID as f64).abs())
            .fold(0.0, f64::max);
        profile.scale = if peak > 0.0 { 1.0 / peak } else { 0.0 };
        profile
    }

    fn raw(&self, u: f64) -> f64 {
        self.modes
            .iter()
            .enumerate()
            .map(|(k, &(amplitude, phase))| {
                amplitude * (std::f64::consts::PI * (k as f64 + 1.0) * u + phase).cos()
            })
            .sum()
    }

    /// The profile at `u`.
    pub(crate) fn at(&self, u: f64) -> f64 {
        self.raw(u) * self.scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lag_reaches_63_percent_after_one_time_constant() {
        let mut lag = FirstOrderLag::new(0.5);
        assert_eq!(lag.update(0.0, 0.0), 0.0);
        let mut y = 0.0;
        for k in 1..=50 {
            y = lag.update(k as f64 * 0.01, 1.0);
        }
        assert!((y - (1.0 - (-1.0f64).exp())).abs() < 1e-12, "{y}");
    }

    #[test]
    fn streams_of_one_seed_are_independent_and_repeatable() {
        let a: u64 = stream_rng(7, 1).random();
        let b: u64 = stream_rng(7, 2).random();
        let a_again: u64 = stream_rng(7, 1).random();
        assert_ne!(a, b);
        assert_eq!(a, a_again);
    }

    #[test]
    fn smooth_profile_peaks_at_one() {
        let profile = SmoothProfile::draw(&mut stream_rng(3, 0), 3);
        let peak = (0..=256)
            .map(|i| profile.at(i as f64 / 256.0).abs())
            .fold(0.0, f64::max);
        assert!((peak - 1.0).abs() < 1e-12);
    }
}
