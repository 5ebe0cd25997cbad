//! Object shape classification: k-nearest neighbours on the 2N segment
//! features of a two-finger grasp, with per-feature standardisation; its
//! cross-validation, a JSON model file, and the Wilson score interval used
//! to report accuracy.

use serde::{Deserialize, Serialize};
use softmesh_schema::{ShapeClass, ShapeEstimate};

pub use crate::grasp_features::{
    features_from_ratios, features_of, finger_mean_features, grasp_features, FeatureSet,
    GraspFeatureSmoother, PATTERN_FLOOR_PER_M,
};

/// `format` of a model file.
pub const MODEL_FORMAT: &str = "softmesh-knn";
/// `version` of a model file this code reads and writes.
pub const MODEL_VERSION: u32 = 1;
/// Most features per sample (2 fingers × 16 segments, with room to spare).
pub const MAX_FEATURES: usize = 64;
/// Most training samples in a model.
pub const MAX_SAMPLES: usize = 100_000;
/// Longest model file accepted [bytes].
pub const MAX_MODEL_JSON_BYTES: usize = 32 * 1024 * 1024;

/// Why a classifier could not be trained, loaded or asked.
#[derive(Debug, thiserror::Error)]
pub enum ClassifyError {
    #[error("no training samples")]
    NoSamples,
    #[error("k must be 1 to the number of training samples ({samples}), got {k}")]
    BadK { k: usize, samples: usize },
    #[error("feature vectors need 1 to {MAX_FEATURES} values, got {got}")]
    FeatureCount { got: usize },
    #[error("sample {index} has {got} features, expected {expected}")]
    FeatureMismatch {
        index: usize,
        expected: usize,
        got: usize,
    },
    #[error("feature {index} is not a finite number")]
    NonFinite { index: usize },
    #[error("too many training samples: {got}, at most {MAX_SAMPLES}")]
    TooManySamples { got: usize },
    #[error("cross-validation needs 2 to {samples} folds, got {folds}")]
    BadFolds { folds: usize, samples: usize },
    #[error("no k values to cross-validate")]
    NoKs,
    #[error("model file is {got} bytes, at most {MAX_MODEL_JSON_BYTES} accepted")]
    ModelTooLarge { got: usize },
    #[error("model file is not valid JSON: {0}")]
    Json(#[from] serde_json::Error),
    #[error("model file has format {format:?} version {version}, expected {MODEL_FORMAT:?} version {MODEL_VERSION}")]
    WrongFormat { format: String, version: u32 },
    #[error("model file is inconsistent: {0}")]
    Inconsistent(&'static str),
}

/// A trained k-nearest-neighbour shape classifier.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapeClassifier {
    k: usize,
    mean: Vec<f64>,
    scale: Vec<f64>,
    /// Standardised training features and their classes.
    points: Vec<(Vec<f64>, ShapeClass)>,
    /// Raw training features, kept for the model file.
    raw: Vec<Vec<f64>>,
    /// True size over contact separation, per class (see
    /// [`ShapeClassifier::size_from_separation`]).
    size_scales: Vec<(ShapeClass, f64)>,
    /// What its feature vectors hold.
    features: FeatureSet,
    /// Time constant of the moving average its feature vectors are taken
    /// over during a grasp [s] (0: each sample's own; see
    /// [`GraspFeatureSmoother`]).
    smoothing_s: f64,
}

/// Accuracy of each k tried and the best k.
#[derive(Debug, Clone, PartialEq)]
pub struct CrossValidation {
    /// Highest accuracy over groups (then over samples); the smallest such
    /// k on a tie.
    pub best_k: usize,
    /// (k, fraction of held-out samples classified correctly), in the order given.
    pub accuracy: Vec<(usize, f64)>,
    /// (k, groups whose majority verdict was right, groups), in the order
    /// given: the trials to put a Wilson interval on, since the samples of
    /// one grasp are not independent.
    pub group_accuracy: Vec<(usize, u64, u64)>,
}

/// The model file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    format: String,
    version: u32,
    k: usize,
    mean: Vec<f64>,
    std: Vec<f64>,
    samples: Vec<ModelSample>,
    /// True size over contact separation per class; absent: 1.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    size_scales: Vec<SizeScale>,
    /// What the feature vectors hold; absent: `ratios`.
    #[serde(default)]
    features: FeatureSet,
    /// Time constant of the features' moving average over a grasp [s];
    /// absent: 0 (each sample's own).
    #[serde(default, skip_serializing_if = "is_zero")]
    feature_smoothing_s: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SizeScale {
    class: ShapeClass,
    scale: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelSample {
    features: Vec<f64>,
    class: ShapeClass,
}

/// Wilson score interval of a binomial proportion `successes / n` at normal
/// quantile `z` (1.96 for 95 %). `n = 0` gives the uninformative (0, 1).
pub fn wilson_interval(successes: u64, n: u64, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let n_f = n as f64;
    let p = successes.min(n) as f64 / n_f;
    let z2 = z * z;
    let denominator = 1.0 + z2 / n_f;
    let centre = (p + z2 / (2.0 * n_f)) / denominator;
    let half = z * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt() / denominator;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

fn check_samples(samples: &[(Vec<f64>, ShapeClass)]) -> Result<usize, ClassifyError> {
    let first = samples.first().ok_or(ClassifyError::NoSamples)?;
    if samples.len() > MAX_SAMPLES {
        return Err(ClassifyError::TooManySamples { got: samples.len() });
    }
    let dims = first.0.len();
    if dims == 0 || dims > MAX_FEATURES {
        return Err(ClassifyError::FeatureCount { got: dims });
    }
    for (index, (features, _)) in samples.iter().enumerate() {
        if features.len() != dims {
            return Err(ClassifyError::FeatureMismatch {
                index,
                expected: dims,
                got: features.len(),
            });
        }
        if let Some(i) = features.iter().position(|v| !v.is_finite()) {
            return Err(ClassifyError::NonFinite { index: i });
        }
    }
    Ok(dims)
}

/// Per-feature mean and population standard deviation (0 replaced by 1).
fn standardisation(samples: &[(Vec<f64>, ShapeClass)], dims: usize) -> (Vec<f64>, Vec<f64>) {
    let n = samples.len() as f64;
    let mean: Vec<f64> = (0..dims)
        .map(|d| samples.iter().map(|(f, _)| f[d]).sum::<f64>() / n)
        .collect();
    let scale = (0..dims)
        .map(|d| {
            let var = samples
                .iter()
                .map(|(f, _)| (f[d] - mean[d]).powi(2))
                .sum::<f64>()
                / n;
            let std = var.sqrt();
            if std > 0.0 && std.is_finite() {
                std
            } else {
                1.0
            }
        })
        .collect();
    (mean, scale)
}

impl ShapeClassifier {
    /// Trains on labelled feature vectors (all of one length) with `k` neighbours.
    pub fn train(samples: &[(Vec<f64>, ShapeClass)], k: usize) -> Result<Self, ClassifyError> {
        let dims = check_samples(samples)?;
        if k == 0 || k > samples.len() {
            return Err(ClassifyError::BadK {
                k,
                samples: samples.len(),
            });
        }
        let (mean, scale) = standardisation(samples, dims);
        Ok(Self::from_parts(k, mean, scale, samples))
    }

    fn from_parts(
        k: usize,
        mean: Vec<f64>,
        scale: Vec<f64>,
        samples: &[(Vec<f64>, ShapeClass)],
    ) -> Self {
        let standardise = |f: &[f64]| -> Vec<f64> {
            f.iter()
                .zip(mean.iter().zip(&scale))
                .map(|(v, (m, s))| (v - m) / s)
                .collect()
        };
        let points = samples.iter().map(|(f, c)| (standardise(f), *c)).collect();
        let raw = samples.iter().map(|(f, _)| f.clone()).collect();
        Self {
            k,
            mean,
            scale,
            points,
            raw,
            size_scales: Vec::new(),
            features: FeatureSet::Ratios,
            smoothing_s: 0.0,
        }
    }

    /// The classifier, its feature vectors holding `set`.
    pub fn with_features(mut self, set: FeatureSet) -> Self {
        self.features = set;
        self
    }

    /// What its feature vectors hold.
    pub fn feature_set(&self) -> FeatureSet {
        self.features
    }

    /// The classifier, its feature vectors taken as a moving average over
    /// the grasp with time constant `tau_s` (0: each sample's own), as its
    /// training samples were. `tau_s` must be finite and ≥ 0.
    pub fn with_feature_smoothing(mut self, tau_s: f64) -> Result<Self, ClassifyError> {
        if !(tau_s.is_finite() && tau_s >= 0.0) {
            return Err(ClassifyError::Inconsistent(
                "feature smoothing must be a finite time constant ≥ 0",
            ));
        }
        self.smoothing_s = tau_s;
        Ok(self)
    }

    /// Time constant of the moving average its feature vectors are taken
    /// over during a grasp [s]; 0: each sample's own.
    pub fn feature_smoothing_s(&self) -> f64 {
        self.smoothing_s
    }

    /// The classifier with per-class size scales (true size over the
    /// fingers' contact separation, from labelled grasps: see
    /// [`fit_size_scales`]). Scales must be finite and positive.
    pub fn with_size_scales(
        mut self,
        scales: Vec<(ShapeClass, f64)>,
    ) -> Result<Self, ClassifyError> {
        if !scales.iter().all(|(_, s)| s.is_finite() && *s > 0.0) {
            return Err(ClassifyError::Inconsistent(
                "size scales must be finite and positive",
            ));
        }
        self.size_scales = scales;
        Ok(self)
    }

    /// Object size of class `class` whose contact points are `separation_m`
    /// apart: the fingers touch each shape at its own height, so the
    /// separation is a shape-dependent share of the size. Without a scale
    /// for the class, the separation itself.
    pub fn size_from_separation(&self, class: ShapeClass, separation_m: f64) -> f64 {
        self.size_scales
            .iter()
            .find(|(c, _)| *c == class)
            .map_or(separation_m, |(_, s)| s * separation_m)
    }

    /// Number of neighbours voting.
    pub fn k(&self) -> usize {
        self.k
    }

    /// Length of the feature vectors it expects.
    pub fn feature_count(&self) -> usize {
        self.mean.len()
    }

    /// Majority class of the k nearest training samples (Euclidean distance
    /// in standardised space); a tie goes to the tied class with the nearest
    /// member. Confidence = votes / k.
    pub fn predict(&self, features: &[f64]) -> Result<ShapeEstimate, ClassifyError> {
        if features.len() != self.feature_count() {
            return Err(ClassifyError::FeatureMismatch {
                index: 0,
                expected: self.feature_count(),
                got: features.len(),
            });
        }
        if let Some(index) = features.iter().position(|v| !v.is_finite()) {
            return Err(ClassifyError::NonFinite { index });
        }
        let query: Vec<f64> = features
            .iter()
            .zip(self.mean.iter().zip(&self.scale))
            .map(|(v, (m, s))| (v - m) / s)
            .collect();
        let neighbours = self.nearest(&query);
        Ok(vote(&neighbours, self.k))
    }

    /// Classes of the k nearest points, nearest first (index breaks ties).
    fn nearest(&self, query: &[f64]) -> Vec<ShapeClass> {
        let mut ranked: Vec<(f64, usize)> = self
            .points
            .iter()
            .enumerate()
            .map(|(i, (p, _))| (squared_distance(p, query), i))
            .collect();
        // The order is total (distance, then index), so partitioning off the
        // k nearest and sorting only those gives the same k, in the same order,
        // as sorting everything.
        let order = |a: &(f64, usize), b: &(f64, usize)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
        let k = self.k.min(ranked.len());
        if k > 0 && k < ranked.len() {
            ranked.select_nth_unstable_by(k - 1, order);
        }
        ranked[..k].sort_by(order);
        ranked
            .iter()
            .take(self.k)
            .map(|&(_, i)| self.points[i].1)
            .collect()
    }

    /// Writes the model file.
    pub fn to_json(&self) -> Result<String, ClassifyError> {
        let file = ModelFile {
            format: MODEL_FORMAT.to_owned(),
            version: MODEL_VERSION,
            k: self.k,
            mean: self.mean.clone(),
            std: self.scale.clone(),
            samples: self
                .raw
                .iter()
                .zip(&self.points)
                .map(|(f, (_, c))| ModelSample {
                    features: f.clone(),
                    class: *c,
                })
                .collect(),
            size_scales: self
                .size_scales
                .iter()
                .map(|&(class, scale)| SizeScale { class, scale })
                .collect(),
            features: self.features,
            feature_smoothing_s: self.smoothing_s,
        };
        Ok(serde_json::to_string_pretty(&file)?)
    }

    /// Reads a model file, checking its header, sizes and values.
    pub fn from_json(text: &str) -> Result<Self, ClassifyError> {
        if text.len() > MAX_MODEL_JSON_BYTES {
            return Err(ClassifyError::ModelTooLarge { got: text.len() });
        }
        let file: ModelFile = serde_json::from_str(text)?;
        if file.format != MODEL_FORMAT || file.version != MODEL_VERSION {
            return Err(ClassifyError::WrongFormat {
                format: file.format,
                version: file.version,
            });
        }
        let samples: Vec<(Vec<f64>, ShapeClass)> = file
            .samples
            .into_iter()
            .map(|s| (s.features, s.class))
            .collect();
        let dims = check_samples(&samples)?;
        if file.k == 0 || file.k > samples.len() {
            return Err(ClassifyError::BadK {
                k: file.k,
                samples: samples.len(),
            });
        }
        if file.mean.len() != dims || file.std.len() != dims {
            return Err(ClassifyError::Inconsistent(
                "mean and std need one value per feature",
            ));
        }
        if !file.mean.iter().all(|v| v.is_finite())
            || !file.std.iter().all(|v| v.is_finite() && *v > 0.0)
        {
            return Err(ClassifyError::Inconsistent(
                "mean must be finite and std finite and positive",
            ));
        }
        Self::from_parts(file.k, file.mean, file.std, &samples)
            .with_features(file.features)
            .with_feature_smoothing(file.feature_smoothing_s)?
            .with_size_scales(
                file.size_scales
                    .into_iter()
                    .map(|s| (s.class, s.scale))
                    .collect(),
            )
    }
}

fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum()
}

/// Majority vote over neighbours (nearest first); ties go to the tied class
/// that appears first, i.e. has the nearest member.
fn vote(neighbours: &[ShapeClass], k: usize) -> ShapeEstimate {
    let mut tally: Vec<(ShapeClass, usize, usize)> = Vec::new(); // class, votes, first rank
    for (rank, class) in neighbours.iter().enumerate() {
        match tally.iter_mut().find(|(c, _, _)| c == class) {
            Some(entry) => entry.1 += 1,
            None => tally.push((*class, 1, rank)),
        }
    }
    let (class, votes, _) = tally
        .into_iter()
        .max_by(|a, b| a.1.cmp(&b.1).then(b.2.cmp(&a.2)))
        .expect("k ≥ 1 neighbours");
    ShapeEstimate {
        class,
        confidence: votes as f64 / k as f64,
    }
}

/// Per-class size scales from labelled grasps: for each class, the
/// least-squares factor through the origin from contact separation to true
/// size, Σ s·t / Σ s², over `(class, separation, true size)` triples.
pub fn fit_size_scales(grasps: &[(ShapeClass, f64, f64)]) -> Vec<(ShapeClass, f64)> {
    let mut sums: Vec<(ShapeClass, f64, f64)> = Vec::new();
    for &(class, separation, size) in grasps {
        if !(separation.is_finite() && size.is_finite() && separation > 0.0) {
            continue;
        }
        match sums.iter_mut().find(|(c, _, _)| *c == class) {
            Some(entry) => {
                entry.1 += separation * size;
                entry.2 += separation * separation;
            }
            None => sums.push((class, separation * size, separation * separation)),
        }
    }
    sums.into_iter()
        .filter(|(_, _, ss)| *ss > 0.0)
        .map(|(c, st, ss)| (c, st / ss))
        .filter(|(_, scale)| scale.is_finite() && *scale > 0.0)
        .collect()
}

/// Accuracy of each k under `folds`-fold cross-validation with every sample
/// its own group (sample i held out in fold i mod `folds`). Samples of one
/// grasp are alike, so this over-states accuracy on new grasps: use
/// [`cross_validate_grouped`] with the grasp of each sample.
pub fn cross_validate(
    samples: &[(Vec<f64>, ShapeClass)],
    ks: &[usize],
    folds: usize,
) -> Result<CrossValidation, ClassifyError> {
    let groups: Vec<u64> = (0..samples.len() as u64).collect();
    cross_validate_grouped(samples, &groups, ks, folds)
}

/// Accuracy of each k under `folds`-fold cross-validation grouped by
/// `groups[i]` (e.g. the grasp sample i came from): group g is held out in
/// fold (g's rank among the distinct groups) mod `folds`, so no model is
/// tested on a group it was trained on. A group's verdict is the majority
/// of its samples' predictions (ties to the class predicted first).
pub fn cross_validate_grouped(
    samples: &[(Vec<f64>, ShapeClass)],
    groups: &[u64],
    ks: &[usize],
    folds: usize,
) -> Result<CrossValidation, ClassifyError> {
    check_samples(samples)?;
    if ks.is_empty() {
        return Err(ClassifyError::NoKs);
    }
    if groups.len() != samples.len() {
        return Err(ClassifyError::FeatureMismatch {
            index: 0,
            expected: samples.len(),
            got: groups.len(),
        });
    }
    let mut distinct: Vec<u64> = groups.to_vec();
    distinct.sort_unstable();
    distinct.dedup();
    if folds < 2 || folds > distinct.len() {
        return Err(ClassifyError::BadFolds {
            folds,
            samples: distinct.len(),
        });
    }
    let fold_of: Vec<usize> = groups
        .iter()
        .map(|g| distinct.binary_search(g).unwrap_or(0) % folds)
        .collect();
    let mut accuracy = Vec::with_capacity(ks.len());
    let mut group_accuracy = Vec::with_capacity(ks.len());
    for &k in ks {
        let predicted = held_out_predictions(samples, &fold_of, k, folds)?;
        let correct = predicted
            .iter()
            .zip(samples)
            .filter(|(p, (_, c))| *p == c)
            .count();
        accuracy.push((k, correct as f64 / samples.len() as f64));
        let (right, total) = group_verdicts(samples, groups, &predicted, &distinct);
        group_accuracy.push((k, right, total));
    }
    let score = |i: usize| {
        let (_, right, total) = group_accuracy[i];
        (right as f64 / total.max(1) as f64, accuracy[i].1)
    };
    let best = (0..ks.len())
        .max_by(|&a, &b| {
            let (ga, sa) = score(a);
            let (gb, sb) = score(b);
            ga.total_cmp(&gb)
                .then(sa.total_cmp(&sb))
                .then(ks[b].cmp(&ks[a]))
        })
        .expect("ks is not empty");
    Ok(CrossValidation {
        best_k: ks[best],
        accuracy,
        group_accuracy,
    })
}

/// The class predicted for every sample by the model trained without its fold.
fn held_out_predictions(
    samples: &[(Vec<f64>, ShapeClass)],
    fold_of: &[usize],
    k: usize,
    folds: usize,
) -> Result<Vec<ShapeClass>, ClassifyError> {
    let mut predicted = vec![ShapeClass::Circle; samples.len()];
    for fold in 0..folds {
        let train: Vec<(Vec<f64>, ShapeClass)> = samples
            .iter()
            .zip(fold_of)
            .filter(|(_, &f)| f != fold)
            .map(|(s, _)| s.clone())
            .collect();
        let model = ShapeClassifier::train(&train, k.min(train.len()))?;
        for (i, (features, _)) in samples.iter().enumerate() {
            if fold_of[i] == fold {
                predicted[i] = model.predict(features)?.class;
            }
        }
    }
    Ok(predicted)
}

/// Groups whose majority prediction equals their (first sample's) class,
/// and the number of groups.
fn group_verdicts(
    samples: &[(Vec<f64>, ShapeClass)],
    groups: &[u64],
    predicted: &[ShapeClass],
    distinct: &[u64],
) -> (u64, u64) {
    let mut right = 0;
    for &group in distinct {
        let members: Vec<usize> = (0..samples.len()).filter(|&i| groups[i] == group).collect();
        let votes: Vec<ShapeClass> = members.iter().map(|&i| predicted[i]).collect();
        if majority(&votes) == Some(samples[members[0]].1) {
            right += 1;
        }
    }
    (right, distinct.len() as u64)
}

/// The most frequent class (ties to the one seen first); `None` if empty.
pub fn majority(classes: &[ShapeClass]) -> Option<ShapeClass> {
    let mut tally: Vec<(ShapeClass, usize, usize)> = Vec::new();
    for (rank, class) in classes.iter().enumerate() {
        match tally.iter_mut().find(|(c, _, _)| c == class) {
            Some(entry) => entry.1 += 1,
            None => tally.push((*class, 1, rank)),
        }
    }
    tally
        .into_iter()
        .max_by(|a, b| a.1.cmp(&b.1).then(b.2.cmp(&a.2)))
        .map(|(c, _, _)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cross_validation_grouped_by_grasp_never_tests_a_grasp_it_trained_on() {
        use ShapeClass::*;
        // Each grasp is a tight cluster of its own; the two grasps of a class
        // lie far apart, so only a model that saw the same grasp gets its
        // samples right with k = 1.
        let mut samples = Vec::new();
        let mut groups = Vec::new();
        for (g, (class, centre)) in [
            (Circle, 0.0),
            (Circle, 10.0),
            (Square, 5.0),
            (Square, 15.0),
            (Triangle, 20.0),
            (Triangle, 2.5),
        ]
        .into_iter()
        .enumerate()
        {
            for i in 0..5 {
                samples.push((vec![centre + 0.01 * f64::from(i)], class));
                groups.push(g as u64);
            }
        }
        let leaky = cross_validate(&samples, &[1], 3).unwrap();
        assert_eq!(
            leaky.accuracy[0].1, 1.0,
            "interleaved folds test grasps they trained on"
        );
        let grouped = cross_validate_grouped(&samples, &groups, &[1], 3).unwrap();
        assert!(grouped.accuracy[0].1 < 0.5, "{grouped:?}");
        assert_eq!(grouped.group_accuracy[0].2, 6, "one trial per grasp");
        assert!(cross_validate_grouped(&samples, &groups[..3], &[1], 3).is_err());
    }

    #[test]
    fn size_scales_map_each_class_separation_to_its_size() {
        use ShapeClass::*;
        let scales = fit_size_scales(&[
            (Circle, 0.05, 0.055),
            (Circle, 0.06, 0.066),
            (Square, 0.04, 0.04),
            (Square, f64::NAN, 1.0),
        ]);
        let c = ShapeClassifier::train(&[(vec![0.0], Circle)], 1)
            .unwrap()
            .with_size_scales(scales)
            .unwrap();
        assert!((c.size_from_separation(Circle, 0.05) - 0.055).abs() < 1e-12);
        assert!((c.size_from_separation(Square, 0.05) - 0.05).abs() < 1e-12);
        assert_eq!(c.size_from_separation(Triangle, 0.05), 0.05);
        let back = ShapeClassifier::from_json(&c.to_json().unwrap()).unwrap();
        assert_eq!(back, c);
        assert!(c.clone().with_size_scales(vec![(Circle, -1.0)]).is_err());
    }

    #[test]
    fn the_model_file_keeps_the_feature_set_and_smoothing_it_was_trained_with() {
        use ShapeClass::*;
        let c = ShapeClassifier::train(&[(vec![0.0, 1.0], Circle), (vec![1.0, 0.0], Square)], 1)
            .unwrap()
            .with_features(FeatureSet::FingerMean)
            .with_feature_smoothing(0.2)
            .unwrap();
        let back = ShapeClassifier::from_json(&c.to_json().unwrap()).unwrap();
        assert_eq!(back.feature_set(), FeatureSet::FingerMean);
        assert_eq!(back.feature_smoothing_s(), 0.2);
        // An older file without the key: each sample's own features.
        let plain = ShapeClassifier::train(&[(vec![0.0], Circle)], 1).unwrap();
        let json = plain.to_json().unwrap();
        assert!(!json.contains("feature_smoothing_s"), "{json}");
        let back = ShapeClassifier::from_json(&json).unwrap();
        assert_eq!(back.feature_smoothing_s(), 0.0);
        // A negative time constant is refused, in code and in a file.
        assert!(plain.clone().with_feature_smoothing(-1.0).is_err());
        let bad = c.to_json().unwrap().replace("0.2", "-0.2");
        assert!(ShapeClassifier::from_json(&bad).is_err());
    }

    #[test]
    fn wilson_matches_the_papers_interval() {
        let (lo, hi) = wilson_interval(42, 45, 1.96);
        assert!((lo - 0.8215).abs() < 5e-4, "lo = {lo}");
        assert!((hi - 0.9771).abs() < 5e-4, "hi = {hi}");
        assert_eq!(wilson_interval(0, 0, 1.96), (0.0, 1.0));
        let (lo, hi) = wilson_interval(10, 10, 1.96);
        assert!(lo > 0.69 && (hi - 1.0).abs() < 1e-12);
    }

    #[test]
    fn tie_goes_to_the_class_of_the_nearest_neighbour() {
        use ShapeClass::*;
        let est = vote(&[Square, Circle, Circle, Square], 4);
        assert_eq!(est.class, Square);
        assert_eq!(est.confidence, 0.5);
        let est = vote(&[Triangle, Circle, Circle], 3);
        assert_eq!(est.class, Circle);
    }

    #[test]
    fn constant_feature_gets_unit_scale() {
        let samples = vec![
            (vec![1.0, 5.0], ShapeClass::Circle),
            (vec![3.0, 5.0], ShapeClass::Square),
        ];
        let c = ShapeClassifier::train(&samples, 1).unwrap();
        assert_eq!(c.scale, vec![1.0, 1.0]);
        assert_eq!(c.predict(&[2.9, 100.0]).unwrap().class, ShapeClass::Square);
    }

    #[test]
    fn features_concatenate_finger_a_then_b() {
        assert_eq!(
            features_from_ratios(&[1.0, 2.0], &[3.0]),
            vec![1.0, 2.0, 3.0]
        );
    }
}
