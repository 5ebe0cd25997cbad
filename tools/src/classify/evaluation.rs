//! Scoring the shape classifier: predictions (held-out or on a data set),
//! the confusion matrix, accuracy and its Wilson score interval.

use serde::Serialize;
use softmesh_fusion::classify::ClassifyError;
use softmesh_fusion::{wilson_interval, ShapeClassifier};
use softmesh_schema::ShapeClass;

use super::data::{class_name, CLASSES};

/// Normal quantile of a two-sided 95 % interval.
const Z_95: f64 = 1.96;

/// Counts of (true, predicted) classes; rows true, columns predicted, both
/// in [`CLASSES`] order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ConfusionMatrix {
    pub counts: [[u64; 3]; 3],
}

fn class_index(class: ShapeClass) -> usize {
    CLASSES
        .iter()
        .position(|&c| c == class)
        .expect("CLASSES lists every ShapeClass")
}

impl ConfusionMatrix {
    /// Tallies (true, predicted) pairs.
    pub fn from_pairs(pairs: impl IntoIterator<Item = (ShapeClass, ShapeClass)>) -> Self {
        let mut counts = [[0; 3]; 3];
        for (truth, predicted) in pairs {
            counts[class_index(truth)][class_index(predicted)] += 1;
        }
        Self { counts }
    }

    pub fn total(&self) -> u64 {
        self.counts.iter().flatten().sum()
    }

    /// The diagonal's sum.
    pub fn correct(&self) -> u64 {
        (0..3).map(|i| self.counts[i][i]).sum()
    }
}

/// Accuracy of a set of predictions.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    pub samples: u64,
    pub correct: u64,
    pub accuracy: f64,
    /// Wilson score 95 % interval of the accuracy.
    pub wilson_95: WilsonInterval,
    pub confusion: ConfusionReport,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WilsonInterval {
    pub low: f64,
    pub high: f64,
}

/// The confusion matrix as written out.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConfusionReport {
    /// Row and column labels.
    pub classes: [&'static str; 3],
    /// counts[true][predicted].
    pub counts: [[u64; 3]; 3],
}

impl Evaluation {
    /// Scores `predicted` against the samples' true classes.
    pub fn of_predictions(samples: &[(Vec<f64>, ShapeClass)], predicted: &[ShapeClass]) -> Self {
        let confusion = ConfusionMatrix::from_pairs(
            samples
                .iter()
                .map(|(_, truth)| *truth)
                .zip(predicted.iter().copied()),
        );
        let (n, correct) = (confusion.total(), confusion.correct());
        let (low, high) = wilson_interval(correct, n, Z_95);
        Evaluation {
            samples: n,
            correct,
            accuracy: if n == 0 {
                0.0
            } else {
                correct as f64 / n as f64
            },
            wilson_95: WilsonInterval { low, high },
            confusion: ConfusionReport {
                classes: CLASSES.map(class_name),
                counts: confusion.counts,
            },
        }
    }
}

/// The model's class for every sample.
pub fn predict_all(
    model: &ShapeClassifier,
    samples: &[(Vec<f64>, ShapeClass)],
) -> Result<Vec<ShapeClass>, ClassifyError> {
    samples
        .iter()
        .map(|(features, _)| Ok(model.predict(features)?.class))
        .collect()
}

/// Each sample's class predicted by a model trained without its fold, with
/// the folds of [`softmesh_fusion::cross_validate`] (sample i in fold
/// i mod `folds`), so the accuracy equals the one it reports for `k`.
pub fn cross_validated_predictions(
    samples: &[(Vec<f64>, ShapeClass)],
    k: usize,
    folds: usize,
) -> Result<Vec<ShapeClass>, ClassifyError> {
    let mut predicted = vec![ShapeClass::Circle; samples.len()];
    for fold in 0..folds {
        let training: Vec<(Vec<f64>, ShapeClass)> = samples
            .iter()
            .enumerate()
            .filter(|(i, _)| i % folds != fold)
            .map(|(_, s)| s.clone())
            .collect();
        let model = ShapeClassifier::train(&training, k)?;
        for (i, (features, _)) in samples
            .iter()
            .enumerate()
            .filter(|(i, _)| i % folds == fold)
        {
            predicted[i] = model.predict(features)?.class;
        }
    }
    Ok(predicted)
}

#[cfg(test)]
mod tests {
    use super::*;
    use softmesh_fusion::cross_validate;
    use ShapeClass::*;

    /// Three overlapping clusters in 2-D, listed class by class.
    fn samples() -> Vec<(Vec<f64>, ShapeClass)> {
        let mut out = Vec::new();
        for (c, class) in CLASSES.into_iter().enumerate() {
            for i in 0..12 {
                let t = i as f64 * 0.9 + c as f64;
                out.push((
                    vec![
                        c as f64 + 0.8 * t.sin(),
                        0.5 * c as f64 + 0.7 * (1.7 * t).cos(),
                    ],
                    class,
                ));
            }
        }
        out
    }

    #[test]
    fn held_out_predictions_match_cross_validate_accuracy() {
        let samples = samples();
        let ks = [1, 3, 5];
        let cv = cross_validate(&samples, &ks, 4).unwrap();
        for (k, accuracy) in cv.accuracy {
            let predicted = cross_validated_predictions(&samples, k, 4).unwrap();
            let evaluation = Evaluation::of_predictions(&samples, &predicted);
            assert_eq!(evaluation.accuracy, accuracy, "k = {k}");
            assert_eq!(evaluation.samples, samples.len() as u64);
        }
    }

    #[test]
    fn confusion_rows_are_true_columns_predicted() {
        let samples = vec![
            (vec![0.0], Circle),
            (vec![0.0], Circle),
            (vec![0.0], Triangle),
            (vec![0.0], Square),
        ];
        let e = Evaluation::of_predictions(&samples, &[Circle, Square, Square, Square]);
        assert_eq!(e.confusion.counts, [[1, 0, 1], [0, 0, 1], [0, 0, 1]]);
        assert_eq!((e.correct, e.samples, e.accuracy), (2, 4, 0.5));
        assert_eq!(e.confusion.classes, ["circle", "triangle", "square"]);
        let (low, high) = wilson_interval(2, 4, 1.96);
        assert_eq!(e.wilson_95, WilsonInterval { low, high });
    }
}
