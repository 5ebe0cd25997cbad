//! Causal compensation of a first-order pressure sensor.
//!
//! The sensor reading y follows the true pressure p as y' = (p − y)/τ, so
//! p = y + τ·y'. The compensator estimates y' from the readings seen so far
//! (a finite difference over the samples' own timestamps, low-passed by a
//! first-order filter of time constant `filter_s`) and returns
//! p̂ = y + τ·ŷ'. It takes one sample at a time and never looks ahead.

/// Inverse of a first-order sensor lag, one stream's worth of state.
#[derive(Debug, Clone, PartialEq)]
pub struct PressureLagCompensator {
    tau_s: f64,
    filter_s: f64,
    last: Option<Reading>,
    rate_per_s: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Reading {
    timestamp_ns: u64,
    value: f64,
}

impl PressureLagCompensator {
    /// A compensator for a sensor of time constant `tau_s` [s] with a
    /// derivative low-pass of `filter_s` [s]. Negative or non-finite values
    /// are treated as 0 (`tau_s` = 0 passes readings through).
    pub fn new(tau_s: f64, filter_s: f64) -> Self {
        let clean = |v: f64| if v.is_finite() && v > 0.0 { v } else { 0.0 };
        Self {
            tau_s: clean(tau_s),
            filter_s: clean(filter_s),
            last: None,
            rate_per_s: 0.0,
        }
    }

    /// The sensor time constant τ [s].
    pub fn tau_s(&self) -> f64 {
        self.tau_s
    }

    /// The current filtered derivative of the reading [unit/s].
    pub fn rate_per_s(&self) -> f64 {
        self.rate_per_s
    }

    /// Feeds one reading and returns the compensated value p̂ = y + τ·ŷ'.
    ///
    /// The first reading has no derivative (p̂ = y). A reading whose
    /// timestamp is not after the previous one leaves the derivative alone.
    pub fn update(&mut self, timestamp_ns: u64, reading: f64) -> f64 {
        if self.tau_s == 0.0 || !reading.is_finite() {
            return reading;
        }
        self.update_rate(timestamp_ns, reading);
        reading + self.tau_s * self.rate_per_s
    }

    /// Forgets the history (after a gap or a sensor fault).
    pub fn reset(&mut self) {
        self.last = None;
        self.rate_per_s = 0.0;
    }

    fn update_rate(&mut self, timestamp_ns: u64, reading: f64) {
        let current = Reading {
            timestamp_ns,
            value: reading,
        };
        let Some(previous) = self.last else {
            self.last = Some(current);
            return;
        };
        if timestamp_ns <= previous.timestamp_ns {
            return;
        }
        let dt = (timestamp_ns - previous.timestamp_ns) as f64 * 1e-9;
        let raw_rate = (reading - previous.value) / dt;
        // Backward-Euler first-order low-pass: exact for any dt, and a pure
        // finite difference when filter_s = 0.
        let alpha = dt / (self.filter_s + dt);
        self.rate_per_s += alpha * (raw_rate - self.rate_per_s);
        self.last = Some(current);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_tau_passes_through() {
        let mut c = PressureLagCompensator::new(0.0, 0.05);
        assert_eq!(c.update(0, 5.0), 5.0);
        assert_eq!(c.update(10_000_000, 7.0), 7.0);
    }

    #[test]
    fn first_sample_has_no_derivative() {
        let mut c = PressureLagCompensator::new(0.45, 0.05);
        assert_eq!(c.update(1_000, 3.0), 3.0);
    }

    #[test]
    fn non_increasing_timestamps_keep_the_derivative() {
        let mut c = PressureLagCompensator::new(1.0, 0.0);
        c.update(0, 0.0);
        let a = c.update(1_000_000_000, 1.0);
        assert!((a - 2.0).abs() < 1e-12);
        let b = c.update(1_000_000_000, 5.0);
        assert!(
            (b - 6.0).abs() < 1e-12,
            "same timestamp: rate unchanged, got {b}"
        );
        let r = c.update(500_000_000, 5.0);
        assert!((r - 6.0).abs() < 1e-12);
    }

    #[test]
    fn reset_forgets_the_rate() {
        let mut c = PressureLagCompensator::new(1.0, 0.0);
        c.update(0, 0.0);
        c.update(1_000_000_000, 1.0);
        c.reset();
        assert_eq!(c.rate_per_s(), 0.0);
        assert_eq!(c.update(2_000_000_000, 4.0), 4.0);
    }
}
