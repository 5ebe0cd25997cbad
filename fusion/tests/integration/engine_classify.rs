//! The KNN shape classifier, its cross-validation, model file and the
//! Wilson interval.

use softmesh_fusion::classify::{
    cross_validate, wilson_interval, ClassifyError, ShapeClassifier, MAX_MODEL_JSON_BYTES,
};
use softmesh_schema::ShapeClass;

/// A tiny deterministic generator (xorshift) for reproducible clusters.
struct Rng(u64);

impl Rng {
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

/// Three clusters in 6 features with very different feature scales,
/// listed class by class.
fn clusters(per_class: usize, spread: f64, seed: u64) -> Vec<(Vec<f64>, ShapeClass)> {
    let mut rng = Rng(seed);
    let centres = [
        (ShapeClass::Circle, [1.00, 1.02, 1.04, 1.00, 1.02, 1.04]),
        (ShapeClass::Triangle, [1.10, 1.00, 1.10, 1.10, 1.00, 1.10]),
        (ShapeClass::Square, [1.05, 1.08, 1.00, 1.05, 1.08, 1.00]),
    ];
    let mut out = Vec::new();
    for (class, centre) in centres {
        for _ in 0..per_class {
            let f = centre.iter().map(|c| c + spread * rng.unit()).collect();
            out.push((f, class));
        }
    }
    out
}

#[test]
fn separable_synthetic_clusters_classify_perfectly() {
    let train = clusters(20, 0.01, 1);
    let test = clusters(15, 0.01, 2);
    for k in [1, 3, 5] {
        let model = ShapeClassifier::train(&train, k).unwrap();
        for (f, class) in &test {
            let est = model.predict(f).unwrap();
            assert_eq!(est.class, *class, "k = {k}");
            assert_eq!(est.confidence, 1.0);
        }
    }
}

#[test]
fn standardisation_keeps_a_large_scale_feature_from_dominating() {
    // Feature 0 separates the classes; feature 1 is large-scale noise.
    let mut rng = Rng(7);
    let mut samples = Vec::new();
    for i in 0..40 {
        let class = if i % 2 == 0 {
            ShapeClass::Circle
        } else {
            ShapeClass::Square
        };
        let x = if i % 2 == 0 { 0.0 } else { 1.0 } + 0.05 * rng.unit();
        samples.push((vec![x, 1_000.0 * rng.unit()], class));
    }
    let cv = cross_validate(&samples, &[1, 3, 5], 5).unwrap();
    assert!(cv.accuracy.iter().all(|&(_, a)| a >= 0.95), "{cv:?}");
}

#[test]
fn cross_validation_picks_a_sensible_k() {
    // Overlapping clusters: k = 1 overfits the noise, larger k votes it away.
    let samples = clusters(30, 0.09, 3);
    let ks = [1, 3, 5, 7, 9, 15];
    let cv = cross_validate(&samples, &ks, 5).unwrap();
    assert_eq!(cv.accuracy.len(), ks.len());
    assert!(ks.contains(&cv.best_k));
    let best = cv.accuracy.iter().find(|(k, _)| *k == cv.best_k).unwrap().1;
    assert!(cv.accuracy.iter().all(|&(_, a)| a <= best));
    assert!(best > 0.8, "{cv:?}");
    // Deterministic.
    assert_eq!(cross_validate(&samples, &ks, 5).unwrap(), cv);
    // Separable data: every k is perfect, and the smallest wins the tie.
    let easy = cross_validate(&clusters(10, 0.01, 4), &[5, 3, 1], 3).unwrap();
    assert_eq!(easy.best_k, 1);
    assert!(easy.accuracy.iter().all(|&(_, a)| a == 1.0));
}

#[test]
fn model_json_round_trip_predicts_the_same() {
    let train = clusters(10, 0.05, 5);
    let model = ShapeClassifier::train(&train, 3).unwrap();
    let json = model.to_json().unwrap();
    assert!(json.contains("\"format\": \"softmesh-knn\""));
    assert!(json.contains("\"version\": 1"));
    let back = ShapeClassifier::from_json(&json).unwrap();
    assert_eq!(back, model);
    for (f, _) in clusters(5, 0.08, 6) {
        assert_eq!(back.predict(&f).unwrap(), model.predict(&f).unwrap());
    }
}

#[test]
fn bad_or_oversized_json_is_an_error_not_a_panic() {
    let good = ShapeClassifier::train(&clusters(3, 0.01, 8), 1)
        .unwrap()
        .to_json()
        .unwrap();
    let cases = [
        "".to_owned(),
        "{".to_owned(),
        "[]".to_owned(),
        good.replace("softmesh-knn", "other"),
        good.replace("\"version\": 1", "\"version\": 2"),
        good.replace("\"k\": 1", "\"k\": 0"),
        good.replace("\"k\": 1", "\"k\": 99"),
        good.replace("\"format\"", "\"extra\": 1, \"format\""),
        r#"{"format":"softmesh-knn","version":1,"k":1,"mean":[0],"std":[1],"samples":[]}"#.to_owned(),
        r#"{"format":"softmesh-knn","version":1,"k":1,"mean":[0],"std":[0],"samples":[{"features":[1],"class":"circle"}]}"#.to_owned(),
        r#"{"format":"softmesh-knn","version":1,"k":1,"mean":[0,0],"std":[1,1],"samples":[{"features":[1],"class":"circle"}]}"#.to_owned(),
        r#"{"format":"softmesh-knn","version":1,"k":1,"mean":[0],"std":[1],"samples":[{"features":[1],"class":"hexagon"}]}"#.to_owned(),
    ];
    for text in &cases {
        assert!(
            ShapeClassifier::from_json(text).is_err(),
            "accepted: {text:.200}"
        );
    }
    let huge = " ".repeat(MAX_MODEL_JSON_BYTES + 1);
    assert!(matches!(
        ShapeClassifier::from_json(&huge),
        Err(ClassifyError::ModelTooLarge { .. })
    ));
}

#[test]
fn training_and_prediction_reject_bad_input() {
    assert!(matches!(
        ShapeClassifier::train(&[], 1),
        Err(ClassifyError::NoSamples)
    ));
    let s = clusters(2, 0.01, 9);
    assert!(matches!(
        ShapeClassifier::train(&s, 0),
        Err(ClassifyError::BadK { .. })
    ));
    assert!(matches!(
        ShapeClassifier::train(&s, 7),
        Err(ClassifyError::BadK { .. })
    ));
    let mut ragged = s.clone();
    ragged[1].0.pop();
    assert!(matches!(
        ShapeClassifier::train(&ragged, 1),
        Err(ClassifyError::FeatureMismatch { index: 1, .. })
    ));
    let model = ShapeClassifier::train(&s, 1).unwrap();
    assert!(model.predict(&[1.0]).is_err());
    assert!(model.predict(&[f64::NAN; 6]).is_err());
    assert!(cross_validate(&s, &[1], 1).is_err());
    assert!(cross_validate(&s, &[], 2).is_err());
}

#[test]
fn wilson_interval_of_42_of_45_is_about_82_to_98_percent() {
    let (lo, hi) = wilson_interval(42, 45, 1.96);
    assert!((lo - 0.82).abs() < 0.005, "{lo}");
    assert!((hi - 0.98).abs() < 0.005, "{hi}");
    let (lo, hi) = wilson_interval(0, 20, 1.96);
    assert_eq!(lo, 0.0);
    assert!((hi - 0.1611).abs() < 1e-3, "{hi}");
}
