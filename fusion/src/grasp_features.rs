//! What a shape classifier's feature vectors hold, built from the two
//! fingers' estimates of one grasp, and the causal smoothing of those
//! vectors over a grasp ([`GraspFeatureSmoother`]).
//!
//! Pure: estimates and timestamps in, feature vectors out.

use serde::{Deserialize, Serialize};

use crate::model::finger::FingerEstimate;

/// What a classifier's feature vectors hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FeatureSet {
    /// R̂ per segment, finger a then b ([`features_from_ratios`]): the
    /// papers' 2N features.
    #[default]
    Ratios,
    /// Per finger, the pattern of Δκ along it, the contact position and the
    /// base segment's curvature ([`grasp_features`]).
    Shape,
    /// Per segment, the mean over the two fingers of the measured curvature
    /// κ_r, then of Δκ ([`finger_mean_features`]): 2N features.
    FingerMean,
}

/// Added to Σ|Δκ| in [`grasp_features`]' pattern, so a finger barely held
/// back gives a small pattern, not noise over noise [1/m].
pub const PATTERN_FLOOR_PER_M: f64 = 1e-3;

/// The features of a grasp in `set`, from each finger's R̂ and estimate.
pub fn features_of(
    set: FeatureSet,
    ratios: [&[f64]; 2],
    estimates: [&FingerEstimate; 2],
) -> Vec<f64> {
    match set {
        FeatureSet::Ratios => features_from_ratios(ratios[0], ratios[1]),
        FeatureSet::Shape => grasp_features(estimates[0], estimates[1]),
        FeatureSet::FingerMean => finger_mean_features(estimates[0], estimates[1]),
    }
}

/// The 2N features of a grasp: finger a's R̂ per segment, then finger b's.
pub fn features_from_ratios(finger_a_ratios: &[f64], finger_b_ratios: &[f64]) -> Vec<f64> {
    finger_a_ratios
        .iter()
        .chain(finger_b_ratios)
        .copied()
        .collect()
}

/// Per finger (a, then b): the pattern of Δκ along the finger (each
/// segment's Δκ over Σ|Δκ| + [`PATTERN_FLOOR_PER_M`], so it does not scale
/// with the force), the contact position along the finger [m] (0 with no
/// contact) and the base segment's measured curvature κ_r: 2·(N + 2)
/// features.
pub fn grasp_features(a: &FingerEstimate, b: &FingerEstimate) -> Vec<f64> {
    let finger = |e: &FingerEstimate| {
        let total: f64 = e
            .segments
            .iter()
            .map(|s| s.delta_curvature_per_m.abs())
            .sum::<f64>()
            + PATTERN_FLOOR_PER_M;
        let pattern = e.segments.iter().map(|s| s.delta_curvature_per_m / total);
        let position = e.contact.map_or(0.0, |c| c.position_m);
        let base = e
            .segments
            .first()
            .map_or(0.0, |s| s.resistance.curvature_per_m);
        pattern.chain([position, base]).collect::<Vec<f64>>()
    };
    let mut out = finger(a);
    out.extend(finger(b));
    out
}

/// Per segment (base to tip), the mean over the two fingers of the
/// measured curvature κ_r [1/m], then per segment the mean of Δκ [1/m]:
/// 2N features (N: the shorter finger's segment count).
///
/// The fingers of a two-finger gripper close on an object held between
/// them, so their shapes mirror each other: their mean keeps what the
/// object's shape does to them (how far each segment bends, and how hard
/// it is held back) with half the variance of each finger's own noise.
pub fn finger_mean_features(a: &FingerEstimate, b: &FingerEstimate) -> Vec<f64> {
    let pairs = || a.segments.iter().zip(&b.segments);
    let curvature =
        pairs().map(|(x, y)| 0.5 * (x.resistance.curvature_per_m + y.resistance.curvature_per_m));
    let held_back = pairs().map(|(x, y)| 0.5 * (x.delta_curvature_per_m + y.delta_curvature_per_m));
    curvature.chain(held_back).collect()
}

/// A causal exponential moving average of a grasp's feature vectors with
/// time constant τ, restarted whenever the grasp is interrupted.
///
/// One sample's features carry the sensors' noise; an object held still
/// gives the same features sample after sample, so their average over the
/// last τ or so is the object's with less noise. A new sample at `dt`
/// after the previous one moves the average by α = 1 − exp(−dt/τ) toward
/// itself, so the average does not depend on the sample rate.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GraspFeatureSmoother {
    /// Timestamp of the newest sample [ns] and the average up to it.
    state: Option<(u64, Vec<f64>)>,
}

impl GraspFeatureSmoother {
    /// An empty smoother.
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets the average: the next sample starts anew (the fingers let go).
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// The average with `features` (of the sample at `t_ns`) in, with time
    /// constant `tau_s`. A sample with a non-finite feature, or τ ≤ 0 (or
    /// not finite), is returned as it is and leaves the average alone; the
    /// first sample, a sample no later than the previous one or one with
    /// another length restarts the average.
    pub fn update(&mut self, t_ns: u64, features: Vec<f64>, tau_s: f64) -> Vec<f64> {
        if !(tau_s.is_finite() && tau_s > 0.0) || features.iter().any(|v| !v.is_finite()) {
            return features;
        }
        match &mut self.state {
            Some((last, mean)) if *last < t_ns && mean.len() == features.len() => {
                let dt_s = (t_ns - *last) as f64 * 1e-9;
                let alpha = 1.0 - (-dt_s / tau_s).exp();
                for (m, v) in mean.iter_mut().zip(&features) {
                    *m += alpha * (v - *m);
                }
                *last = t_ns;
                mean.clone()
            }
            _ => {
                self.state = Some((t_ns, features.clone()));
                features
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::finger::{SegmentArc, SegmentEstimate};

    fn finger(curvatures: &[f64], deltas: &[f64]) -> FingerEstimate {
        let arc = |k: f64| SegmentArc {
            bend_rad: 0.0,
            length_m: 0.03,
            curvature_per_m: k,
        };
        FingerEstimate {
            segments: curvatures
                .iter()
                .zip(deltas)
                .map(|(&k, &d)| SegmentEstimate {
                    pressure: arc(k + d),
                    resistance: arc(k),
                    delta_curvature_per_m: d,
                    delta_sigma_per_m: 0.1,
                    held_back: d > 0.3,
                })
                .collect(),
            tip: Default::default(),
            contact: None,
        }
    }

    #[test]
    fn finger_mean_features_are_each_segments_mean_curvature_then_mean_delta() {
        let a = finger(&[1.0, 2.0, 3.0], &[0.5, 0.25, 0.0]);
        let b = finger(&[3.0, 2.0, 1.0], &[1.5, 0.75, 0.5]);
        assert_eq!(
            finger_mean_features(&a, &b),
            vec![2.0, 2.0, 2.0, 1.0, 0.5, 0.25]
        );
        assert_eq!(
            features_of(FeatureSet::FingerMean, [&[], &[]], [&a, &b]),
            finger_mean_features(&a, &b)
        );
    }

    const MS: u64 = 1_000_000;

    #[test]
    fn the_smoothed_features_follow_a_step_with_the_time_constant() {
        let mut s = GraspFeatureSmoother::new();
        assert_eq!(s.update(0, vec![0.0, 10.0], 0.2), vec![0.0, 10.0]);
        // 20 ms steps for one time constant: 1 − 1/e of the step.
        let mut out = Vec::new();
        for i in 1..=10 {
            out = s.update(i * 20 * MS, vec![1.0, 10.0], 0.2);
        }
        assert!((out[0] - (1.0 - (-1.0f64).exp())).abs() < 1e-9, "{out:?}");
        assert!((out[1] - 10.0).abs() < 1e-12);
        // The same time at another sample rate gives the same average.
        let mut fine = GraspFeatureSmoother::new();
        fine.update(0, vec![0.0, 10.0], 0.2);
        let mut fine_out = Vec::new();
        for i in 1..=40 {
            fine_out = fine.update(i * 5 * MS, vec![1.0, 10.0], 0.2);
        }
        assert!((fine_out[0] - out[0]).abs() < 1e-9);
    }

    #[test]
    fn an_outlier_moves_the_average_a_little_and_a_release_forgets_it() {
        let mut s = GraspFeatureSmoother::new();
        for i in 0..50 {
            s.update(i * 20 * MS, vec![1.0], 0.2);
        }
        let after_outlier = s.update(50 * 20 * MS, vec![5.0], 0.2);
        assert!(
            after_outlier[0] > 1.0 && after_outlier[0] < 1.5,
            "{after_outlier:?}"
        );
        s.reset();
        assert_eq!(s.update(51 * 20 * MS, vec![5.0], 0.2), vec![5.0]);
    }

    #[test]
    fn bad_samples_pass_through_and_leave_the_average_alone() {
        let mut s = GraspFeatureSmoother::new();
        s.update(0, vec![1.0], 0.2);
        let nan = s.update(20 * MS, vec![f64::NAN], 0.2);
        assert!(nan[0].is_nan());
        // No smoothing asked: as given.
        assert_eq!(s.update(40 * MS, vec![3.0], 0.0), vec![3.0]);
        // The average is still 1, so a sample 20 ms later moves it from there.
        let next = s.update(60 * MS, vec![1.0], 0.2);
        assert_eq!(next, vec![1.0]);
        // Time going back restarts it; so does another length.
        assert_eq!(s.update(10 * MS, vec![7.0], 0.2), vec![7.0]);
        assert_eq!(s.update(80 * MS, vec![2.0, 2.0], 0.2), vec![2.0, 2.0]);
    }
}
