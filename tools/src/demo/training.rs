//! What the demo does before the run, as one would with new hardware: tare
//! the finger sensors (their R0 at zero pressure) and train the shape
//! classifier on labelled grasps — of the same simulated robot (its build
//! seed) with other noise and object jitter (another run seed), so the run
//! it is scored on is unseen.

use softmesh_codec::source::{SourceEvent, TruthMessage};
use softmesh_edge::config::RawSim;
use softmesh_fusion::classify::{cross_validate, features_from_ratios, ShapeClassifier};
use softmesh_fusion::model::finger::normalised_resistance;
use softmesh_sim::{SimOptions, SimRobot};
use std::collections::BTreeMap;

use softmesh_fusion::model::{ModelCalibration, SegmentCalibration};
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

/// The simulated gripper of robot `seed`, run `run_seed`, as fast as possible.
fn gripper_robot(seed: u64, run_seed: u64, duration_s: f64) -> Result<SimRobot, ToolError> {
    let sim = RawSim {
        preset: Some("gripper".into()),
        seed: Some(seed),
        run_seed: Some(run_seed),
        duration_s: Some(duration_s),
        ..RawSim::default()
    };
    let scenario = sim
        .scenario(std::path::Path::new("."))
        .map_err(|e| ToolError::Failed(format!("simulated gripper: {e}")))?;
    let options = SimOptions { start_ns: 0 };
    SimRobot::new(scenario, options).map_err(|e| ToolError::Failed(e.to_string()))
}

/// Time the tare averages over: the gripper starts open at zero pressure.
const TARE_S: f64 = 0.3;

/// Calibration with each finger's segment R0 tared: the mean resistance of
/// the open gripper at zero pressure (where R̂ = 1 by definition).
pub fn tare_calibration(seed: u64, run_seed: u64) -> Result<ModelCalibration, ToolError> {
    let mut robot = gripper_robot(seed, run_seed, TARE_S)?;
    let mut sums: BTreeMap<String, Vec<(f64, u32)>> = BTreeMap::new();
    let mut events = Vec::new();
    while robot
        .step(&mut events)
        .map_err(|e| ToolError::Failed(e.to_string()))?
    {
        for event in events.drain(..) {
            if let SourceEvent::Resistance { sensor, sample, .. } = event {
                let finger = sums.entry(sensor).or_default();
                finger.resize(sample.resistances_ohm.len(), (0.0, 0));
                for (sum, &r) in finger.iter_mut().zip(&sample.resistances_ohm) {
                    sum.0 += f64::from(r);
                    sum.1 += 1;
                }
            }
        }
    }
    let mut calibration = ModelCalibration::default();
    for (sensor, segments) in sums {
        let tared = calibration
            .finger
            .segments
            .iter()
            .zip(&segments)
            .map(|(default, &(sum, n))| SegmentCalibration {
                r0_ohm: sum / f64::from(n.max(1)),
                ..*default
            })
            .collect();
        calibration.finger_sensors.insert(sensor, tared);
    }
    calibration
        .validate()
        .map_err(|e| ToolError::Failed(format!("tared calibration: {e}")))?;
    Ok(calibration)
}

/// Labelled six-segment features from a simulated run of the gripper:
/// R̂ of both fingers while the truth says both touch an object.
pub fn simulated_grasp_features(
    seed: u64,
    run_seed: u64,
    duration_s: f64,
    calibration: &ModelCalibration,
) -> Result<Vec<(Vec<f64>, ShapeClass)>, ToolError> {
    let mut robot = gripper_robot(seed, run_seed, duration_s)?;
    let (mut ratios_a, mut ratios_b): (Option<Vec<f64>>, Option<Vec<f64>>) = (None, None);
    let mut data = Vec::new();
    let mut held = 0usize;
    let mut events = Vec::new();
    while robot
        .step(&mut events)
        .map_err(|e| ToolError::Failed(e.to_string()))?
    {
        for event in events.drain(..) {
            match event {
                SourceEvent::Resistance { sensor, sample, .. } => {
                    let finger = calibration.finger_for(&sensor);
                    let ratios: Result<Vec<f64>, _> = sample
                        .resistances_ohm
                        .iter()
                        .enumerate()
                        .map(|(i, &r)| normalised_resistance(f64::from(r), i, &finger))
                        .collect();
                    let ratios = ratios.map_err(|e| ToolError::Failed(e.to_string()))?;
                    if sensor.ends_with('a') {
                        ratios_a = Some(ratios);
                    } else {
                        ratios_b = Some(ratios);
                    }
                }
                SourceEvent::Truth(truth) => {
                    let TruthMessage::Grasp(grasp) = truth.message else {
                        continue;
                    };
                    let (Some(class), true) = (grasp.shape.map(|s| s.class), grasp.contact) else {
                        continue;
                    };
                    if let (Some(a), Some(b)) = (&ratios_a, &ratios_b) {
                        held += 1;
                        if held.is_multiple_of(SUBSAMPLE) {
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
    run_seed: u64,
    duration_s: f64,
    calibration: &ModelCalibration,
) -> Result<TrainedClassifier, ToolError> {
    let data = simulated_grasp_features(seed, run_seed, duration_s, calibration)?;
    if data.len() < 10 {
        return Err(ToolError::Failed(format!(
            "the training run produced only {} held grasps",
            data.len()
        )));
    }
    let cv =
        cross_validate(&data, &[1, 3, 5, 7, 9], 5).map_err(|e| ToolError::Failed(e.to_string()))?;
    let cv_accuracy = cv
        .accuracy
        .iter()
        .find(|(k, _)| *k == cv.best_k)
        .map(|(_, a)| *a)
        .unwrap_or(0.0);
    let model =
        ShapeClassifier::train(&data, cv.best_k).map_err(|e| ToolError::Failed(e.to_string()))?;
    Ok(TrainedClassifier {
        model,
        samples: data.len(),
        best_k: cv.best_k,
        cv_accuracy,
    })
}
