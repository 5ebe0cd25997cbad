//! The demo's shape classifier, trained before the run on grasps of a
//! simulated gripper (its own seed, so the run it is scored on is unseen).

use softmesh_edge::config::RawSim;
use softmesh_edge::sim::{Pacing, SimOptions, SimRobot};
use softmesh_edge::source::{SourceEvent, TruthMessage};
use softmesh_fusion::classify::{cross_validate, features_from_ratios, ShapeClassifier};
use softmesh_fusion::model::finger::normalised_resistance;
use softmesh_fusion::model::FingerCalibration;
use softmesh_schema::ShapeClass;

use crate::ToolError;

/// A trained classifier and how it was chosen.
pub struct TrainedClassifier {
    pub model: ShapeClassifier,
    pub samples: usize,
    pub best_k: usize,
    pub cv_accuracy: f64,
}

/// One labelled feature vector every this many hold samples.
const SUBSAMPLE: usize = 5;

/// Labelled six-segment features from a simulated run of the gripper:
/// R̂ of both fingers while the truth says both touch an object.
pub fn simulated_grasp_features(
    seed: u64,
    duration_s: f64,
    calibration: &FingerCalibration,
) -> Result<Vec<(Vec<f64>, ShapeClass)>, ToolError> {
    let sim = RawSim {
        preset: Some("gripper".into()),
        seed: Some(seed),
        duration_s: Some(duration_s),
        ..RawSim::default()
    };
    let scenario = sim
        .scenario(std::path::Path::new("."))
        .map_err(|e| ToolError::Failed(format!("training scenario: {e}")))?;
    let options = SimOptions {
        start_ns: Some(0),
        pacing: Pacing::AsFastAsPossible,
    };
    let mut robot = SimRobot::new(scenario, options).map_err(|e| ToolError::Failed(e.to_string()))?;
    let (mut ratios_a, mut ratios_b): (Option<Vec<f64>>, Option<Vec<f64>>) = (None, None);
    let mut data = Vec::new();
    let mut held = 0usize;
    let mut events = Vec::new();
    while robot.step(&mut events).map_err(|e| ToolError::Failed(e.to_string()))? {
        for event in events.drain(..) {
            match event {
                SourceEvent::Resistance { sensor, sample, .. } => {
                    let ratios: Result<Vec<f64>, _> = sample
                        .resistances_ohm
                        .iter()
                        .enumerate()
                        .map(|(i, &r)| normalised_resistance(f64::from(r), i, calibration))
                        .collect();
                    let ratios = ratios.map_err(|e| ToolError::Failed(e.to_string()))?;
                    if sensor.ends_with('a') {
                        ratios_a = Some(ratios);
                    } else {
                        ratios_b = Some(ratios);
                    }
                }
                SourceEvent::Truth(truth) => {
                    let TruthMessage::Grasp(grasp) = truth.message else { continue };
                    let (Some(class), true) = (grasp.shape.map(|s| s.class), grasp.contact) else {
                        continue;
                    };
                    if let (Some(a), Some(b)) = (&ratios_a, &ratios_b) {
                        held += 1;
                        if held % SUBSAMPLE == 0 {
                            data.push((features_from_ratios(a, b), class));
                        }
                    }
                }
                _ => {}
            }
        }
    }
    Ok(data)
}

/// Trains with k chosen by 5-fold cross-validation over 1, 3, 5, 7, 9.
pub fn train_classifier(
    seed: u64,
    duration_s: f64,
    calibration: &FingerCalibration,
) -> Result<TrainedClassifier, ToolError> {
    let data = simulated_grasp_features(seed, duration_s, calibration)?;
    if data.len() < 10 {
        return Err(ToolError::Failed(format!(
            "the training run produced only {} held grasps",
            data.len()
        )));
    }
    let cv = cross_validate(&data, &[1, 3, 5, 7, 9], 5).map_err(|e| ToolError::Failed(e.to_string()))?;
    let cv_accuracy = cv
        .accuracy
        .iter()
        .find(|(k, _)| *k == cv.best_k)
        .map(|(_, a)| *a)
        .unwrap_or(0.0);
    let model = ShapeClassifier::train(&data, cv.best_k).map_err(|e| ToolError::Failed(e.to_string()))?;
    Ok(TrainedClassifier {
        model,
        samples: data.len(),
        best_k: cv.best_k,
        cv_accuracy,
    })
}
