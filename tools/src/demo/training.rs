//! What the demo does before the run, as one would with new hardware: tare
//! the finger sensors (their R0 at zero pressure) and train the shape
//! classifier on labelled grasps — of the same simulated robot (its build
//! seed) with other noise and object jitter (another run seed), so the run
//! it is scored on is unseen.

use softmesh_codec::source::{SourceEvent, TruthMessage};
use softmesh_edge::config::RawSim;
use softmesh_fusion::classify::{
    cross_validate_grouped, finger_mean_features, fit_size_scales, FeatureSet,
    GraspFeatureSmoother, ShapeClassifier,
};
use softmesh_fusion::model::finger::{
    contact_separation, fit_free_bending, free_curvature, normalised_resistance, pressure_arc,
    resistance_arc, FingerEstimate, FingerModel,
};
use softmesh_sim::{SimOptions, SimRobot};
use std::collections::BTreeMap;

use softmesh_fusion::model::{ModelCalibration, SegmentCalibration};
use softmesh_schema::ShapeClass;

use super::Proportion;
use crate::ToolError;

/// A trained classifier and how it was chosen.
pub struct TrainedClassifier {
    pub model: ShapeClassifier,
    pub samples: usize,
    /// Grasps the samples come from.
    pub grasps: usize,
    pub best_k: usize,
    /// Held-out grasps classified right (by the majority of their samples)
    /// at `best_k`, over the grasps of the training run.
    pub cv_grasps: Proportion,
}

/// One labelled feature vector every this many hold samples.
const SUBSAMPLE: usize = 5;
/// What the classifier's feature vectors hold.
const FEATURES: FeatureSet = FeatureSet::FingerMean;
/// Time constant of the features' moving average over a grasp [s]: one
/// sample's features carry the sensors' noise, an object held still gives
/// the same ones for the whole hold. Chosen on seeds 1–3 (of 0.09, 0.2 and
/// 0.4 s, all 21 of their grasps right; 0.2 s most samples right), not on
/// the seeds the README reports.
const FEATURE_SMOOTHING_S: f64 = 0.2;

/// The simulated gripper of robot `seed`, run `run_seed`, as fast as possible.
fn gripper_robot(seed: u64, run_seed: u64, duration_s: f64) -> Result<SimRobot, ToolError> {
    gripper_robot_with(seed, run_seed, duration_s, false)
}

/// [`gripper_robot`]; with `no_objects`, every object is out of reach so
/// the gripper opens and closes on nothing (free motion).
fn gripper_robot_with(
    seed: u64,
    run_seed: u64,
    duration_s: f64,
    no_objects: bool,
) -> Result<SimRobot, ToolError> {
    let sim = RawSim {
        preset: Some("gripper".into()),
        seed: Some(seed),
        run_seed: Some(run_seed),
        duration_s: Some(duration_s),
        ..RawSim::default()
    };
    let mut scenario = sim
        .scenario(std::path::Path::new("."))
        .map_err(|e| ToolError::Failed(format!("simulated gripper: {e}")))?;
    if no_objects {
        for grasp in scenario
            .gripper
            .iter_mut()
            .flat_map(|g| g.grasps.iter_mut())
        {
            // Far above the fingertips: never touched.
            grasp.centre_m = [0.0, OUT_OF_REACH_M];
        }
    }
    let options = SimOptions { start_ns: 0 };
    SimRobot::new(scenario, options).map_err(|e| ToolError::Failed(e.to_string()))
}

/// Time the tare averages over: the gripper starts open at zero pressure.
const TARE_S: f64 = 0.3;
/// Height of an object no finger reaches (its fingers are 0.1 m long) [m].
const OUT_OF_REACH_M: f64 = 0.45;
/// Free motion the free-bending curves are fitted on: two cycles of the
/// gripper closing on nothing [s].
const FREE_MOTION_S: f64 = 9.0;
/// Free-motion readings below this pressure carry no bend to fit [Pa].
const FREE_FIT_ABOVE_PA: f64 = 2_000.0;
/// Smallest resistance noise σ the tare reports [Ω] (quantisation can hide it).
const MIN_RESISTANCE_NOISE_OHM: f64 = 1e-5;

/// Running mean and variance of one segment's resistance.
#[derive(Debug, Clone, Copy, Default)]
struct Moments {
    n: u32,
    sum: f64,
    sum_sq: f64,
}

impl Moments {
    fn add(&mut self, v: f64) {
        self.n += 1;
        self.sum += v;
        self.sum_sq += v * v;
    }
    fn mean(&self) -> f64 {
        self.sum / f64::from(self.n.max(1))
    }
    fn std(&self) -> f64 {
        let n = f64::from(self.n.max(1));
        (self.sum_sq / n - self.mean().powi(2)).max(0.0).sqrt()
    }
}

/// Calibration of the demo's fingers as one would do it on new hardware:
/// each segment's R0 tared (the mean resistance of the open gripper at zero
/// pressure, where R̂ = 1 by definition) with the resistance noise measured
/// over the same samples, then each segment's free-bending curve fitted on
/// the gripper closing on nothing.
pub fn tare_calibration(seed: u64, run_seed: u64) -> Result<ModelCalibration, ToolError> {
    let mut robot = gripper_robot(seed, run_seed, TARE_S)?;
    let mut sums: BTreeMap<String, Vec<Moments>> = BTreeMap::new();
    let mut events = Vec::new();
    while robot
        .step(&mut events)
        .map_err(|e| ToolError::Failed(e.to_string()))?
    {
        for event in events.drain(..) {
            if let SourceEvent::Resistance { sensor, sample, .. } = event {
                let finger = sums.entry(sensor).or_default();
                finger.resize(sample.resistances_ohm.len(), Moments::default());
                for (m, &r) in finger.iter_mut().zip(&sample.resistances_ohm) {
                    m.add(f64::from(r));
                }
            }
        }
    }
    let mut calibration = ModelCalibration::default();
    let mut noise = MIN_RESISTANCE_NOISE_OHM;
    for (sensor, segments) in sums {
        let tared = calibration
            .finger
            .segments
            .iter()
            .zip(&segments)
            .map(|(default, m)| SegmentCalibration {
                r0_ohm: m.mean(),
                ..*default
            })
            .collect();
        noise = segments.iter().map(Moments::std).fold(noise, f64::max);
        calibration.finger_sensors.insert(sensor, tared);
    }
    calibration.finger.resistance_noise_ohm = noise;
    fit_free_bending_curves(seed, run_seed, &mut calibration)?;
    calibration
        .validate()
        .map_err(|e| ToolError::Failed(format!("tared calibration: {e}")))?;
    Ok(calibration)
}

/// Fits each finger segment's free-bending curve (see
/// [`softmesh_fusion::model::finger::fit_free_bending`]) on the gripper
/// closing on nothing, keeping the default where a fit fails.
fn fit_free_bending_curves(
    seed: u64,
    run_seed: u64,
    calibration: &mut ModelCalibration,
) -> Result<(), ToolError> {
    let mut robot = gripper_robot_with(seed, run_seed, FREE_MOTION_S, true)?;
    let mut readings: BTreeMap<String, Vec<Vec<(f64, f64)>>> = BTreeMap::new();
    let mut events = Vec::new();
    while robot
        .step(&mut events)
        .map_err(|e| ToolError::Failed(e.to_string()))?
    {
        for event in events.drain(..) {
            let SourceEvent::Resistance { sensor, sample, .. } = event else {
                continue;
            };
            let p = f64::from(sample.pressure_pa);
            if p < FREE_FIT_ABOVE_PA {
                continue;
            }
            let finger = calibration.finger_for(&sensor);
            let Ok(kappa_p) = pressure_arc(p, &finger).map(|a| a.curvature_per_m) else {
                continue;
            };
            let per_segment = readings.entry(sensor).or_default();
            per_segment.resize(sample.resistances_ohm.len(), Vec::new());
            for (i, (&r, points)) in sample
                .resistances_ohm
                .iter()
                .zip(per_segment.iter_mut())
                .enumerate()
            {
                let measured = normalised_resistance(f64::from(r), i, &finger)
                    .and_then(|ratio| resistance_arc(ratio, i, p, &finger));
                if let Ok(arc) = measured {
                    points.push((kappa_p, arc.curvature_per_m));
                }
            }
        }
    }
    // The relative misfit of the fitted curves: what is left of the
    // free-bending model's error.
    let (mut misfit_sq, mut reference_sq) = (0.0, 0.0);
    for (sensor, per_segment) in readings {
        let mut segments = calibration.finger_for(&sensor).segments.clone();
        for (seg, points) in segments.iter_mut().zip(&per_segment) {
            if let Some((gain, quadratic)) = fit_free_bending(points) {
                seg.free_bend_gain = gain;
                seg.free_bend_quadratic_m = quadratic;
                for &(kappa_p, kappa_r) in points {
                    misfit_sq += (free_curvature(kappa_p, seg) - kappa_r).powi(2);
                    reference_sq += kappa_r * kappa_r;
                }
            }
        }
        calibration.finger_sensors.insert(sensor, segments);
    }
    if reference_sq > 0.0 {
        calibration.finger.free_bending_error = (misfit_sq / reference_sq)
            .sqrt()
            .max(MIN_FREE_BENDING_ERROR);
    }
    Ok(())
}

/// Smallest relative free-bending error the fit reports: the fit is made
/// at one set of conditions, the run at others.
const MIN_FREE_BENDING_ERROR: f64 = 0.01;

/// Labelled grasp samples from a simulated run of the gripper.
#[derive(Debug, Clone, Default)]
pub struct GraspSamples {
    /// Features ([`FEATURES`], averaged over the grasp as the fusion engine
    /// does) and class, while the truth and the estimates say both fingers
    /// touch an object.
    pub samples: Vec<(Vec<f64>, ShapeClass)>,
    /// The grasp each sample came from (counted from 0 as objects come
    /// into place), for cross-validation grouped by grasp.
    pub grasps: Vec<u64>,
    /// (class, contact separation, true size) where both fingers' contact
    /// points are estimated.
    pub sizes: Vec<(ShapeClass, f64, f64)>,
}

/// One finger's newest estimate in a training run.
fn finger_estimate(
    calibration: &ModelCalibration,
    sensor: &str,
    sample: &softmesh_schema::ResistanceSample,
) -> Result<FingerEstimate, ToolError> {
    let finger = calibration.finger_for(sensor);
    let ratios: Result<Vec<f64>, _> = sample
        .resistances_ohm
        .iter()
        .enumerate()
        .map(|(i, &r)| normalised_resistance(f64::from(r), i, &finger))
        .collect();
    let ratios = ratios.map_err(|e| ToolError::Failed(e.to_string()))?;
    FingerModel::new(&finger)
        .and_then(|m| m.estimate(f64::from(sample.pressure_pa), &ratios))
        .map_err(|e| ToolError::Failed(e.to_string()))
}

/// The features the fusion engine classifies the grasp sample of `a` and
/// `b` at `t_ns` on: while both fingers' estimates touch, their
/// [`FEATURES`] averaged since they began to; `None` (and the average
/// forgotten) while either is free, when the engine does not classify.
fn classified_features(
    smoother: &mut GraspFeatureSmoother,
    t_ns: u64,
    a: &FingerEstimate,
    b: &FingerEstimate,
) -> Option<Vec<f64>> {
    if !(a.in_contact() && b.in_contact()) {
        smoother.reset();
        return None;
    }
    Some(smoother.update(t_ns, finger_mean_features(a, b), FEATURE_SMOOTHING_S))
}

/// Labelled grasp samples (one every [`SUBSAMPLE`] held samples) from a
/// simulated run of the gripper, estimated with `calibration`.
pub fn simulated_grasp_features(
    seed: u64,
    run_seed: u64,
    duration_s: f64,
    calibration: &ModelCalibration,
) -> Result<GraspSamples, ToolError> {
    let mut robot = gripper_robot(seed, run_seed, duration_s)?;
    let mut fingers: [Option<FingerEstimate>; 2] = [None, None];
    let mut out = GraspSamples::default();
    let (mut grasp, mut in_place, mut held) = (0u64, false, 0usize);
    let mut smoother = GraspFeatureSmoother::new();
    let mut events = Vec::new();
    let cals = [
        calibration.finger_for("finger_a").into_owned(),
        calibration.finger_for("finger_b").into_owned(),
    ];
    while robot
        .step(&mut events)
        .map_err(|e| ToolError::Failed(e.to_string()))?
    {
        for event in events.drain(..) {
            match event {
                SourceEvent::Resistance { sensor, sample, .. } => {
                    let side = usize::from(!sensor.ends_with('a'));
                    fingers[side] = Some(finger_estimate(calibration, &sensor, &sample)?);
                }
                SourceEvent::Truth(truth) => {
                    let TruthMessage::Grasp(state) = truth.message else {
                        continue;
                    };
                    let object = state.shape.map(|s| s.class).zip(state.size_m);
                    if object.is_some() && !in_place {
                        grasp += 1;
                    }
                    in_place = object.is_some();
                    let [Some(a), Some(b)] = &fingers else {
                        continue;
                    };
                    let Some(features) =
                        classified_features(&mut smoother, state.stamp.timestamp_ns, a, b)
                    else {
                        continue;
                    };
                    let (Some((class, size)), true) = (object, state.contact) else {
                        continue;
                    };
                    held += 1;
                    if !held.is_multiple_of(SUBSAMPLE) {
                        continue;
                    }
                    out.samples.push((features, class));
                    out.grasps.push(grasp);
                    if let Some(separation) =
                        contact_separation(a, b, [&cals[0], &cals[1]], &calibration.gripper)
                    {
                        out.sizes.push((class, separation, size));
                    }
                }
                _ => {}
            }
        }
    }
    Ok(out)
}

/// Trains with k chosen by 5-fold cross-validation grouped by grasp over
/// [`KS`], and fits the per-class size scales on the same grasps.
pub fn train_classifier(
    seed: u64,
    run_seed: u64,
    duration_s: f64,
    calibration: &ModelCalibration,
) -> Result<TrainedClassifier, ToolError> {
    let data = simulated_grasp_features(seed, run_seed, duration_s, calibration)?;
    if data.samples.len() < 10 {
        return Err(ToolError::Failed(format!(
            "the training run produced only {} held grasp samples",
            data.samples.len()
        )));
    }
    let failed = |e: softmesh_fusion::classify::ClassifyError| ToolError::Failed(e.to_string());
    let mut grasps = data.grasps.clone();
    grasps.dedup();
    // A short training run holds few grasps: as many folds as it has, and
    // k = 1 without cross-validation when it has one.
    let folds = FOLDS.min(grasps.len());
    let (best_k, cv_grasps) = if folds >= 2 {
        let cv = cross_validate_grouped(&data.samples, &data.grasps, KS, folds).map_err(failed)?;
        let (_, right, total) = cv
            .group_accuracy
            .iter()
            .copied()
            .find(|(k, _, _)| *k == cv.best_k)
            .unwrap_or((cv.best_k, 0, 0));
        let p = Proportion {
            successes: right,
            trials: total,
        };
        (cv.best_k, p)
    } else {
        (1, Proportion::default())
    };
    let model = ShapeClassifier::train(&data.samples, best_k.min(data.samples.len()))
        .map_err(failed)?
        .with_features(FEATURES)
        .with_feature_smoothing(FEATURE_SMOOTHING_S)
        .map_err(failed)?
        .with_size_scales(fit_size_scales(&data.sizes))
        .map_err(failed)?;
    Ok(TrainedClassifier {
        model,
        samples: data.samples.len(),
        grasps: grasps.len(),
        best_k,
        cv_grasps,
    })
}

/// The k values cross-validation chooses from.
const KS: &[usize] = &[1, 3, 5, 7, 9, 15];
/// Folds of the cross-validation.
const FOLDS: usize = 5;

#[cfg(test)]
mod tests {
    use super::*;
    use softmesh_fusion::model::finger::{ContactLocation, SegmentArc, SegmentEstimate};

    /// A finger whose every segment has curvature `k` and Δκ `delta`,
    /// touching at its tip or free.
    fn finger(k: f64, delta: f64, touching: bool) -> FingerEstimate {
        let arc = SegmentArc {
            bend_rad: 0.0,
            length_m: 0.033,
            curvature_per_m: k,
        };
        let segment = SegmentEstimate {
            pressure: arc,
            resistance: arc,
            delta_curvature_per_m: delta,
            delta_sigma_per_m: 0.05,
            held_back: touching,
        };
        FingerEstimate {
            segments: vec![segment; 3],
            tip: Default::default(),
            contact: touching.then_some(ContactLocation {
                segment: 2,
                position_m: 0.1,
            }),
        }
    }

    #[test]
    fn training_features_are_the_engines_averaged_over_the_grasp_and_only_while_both_touch() {
        const MS: u64 = 1_000_000;
        let mut smoother = GraspFeatureSmoother::new();
        let held = finger(2.0, 1.0, true);
        let first = classified_features(&mut smoother, 0, &held, &held).unwrap();
        assert_eq!(first, finger_mean_features(&held, &held));
        // One odd sample 20 ms later moves the average by 1 − exp(−0.02/τ).
        let odd = finger(4.0, 1.0, true);
        let second = classified_features(&mut smoother, 20 * MS, &odd, &odd).unwrap();
        let alpha = 1.0 - (-0.02 / FEATURE_SMOOTHING_S).exp();
        assert!(
            (second[0] - (2.0 + 2.0 * alpha)).abs() < 1e-12,
            "{second:?}"
        );
        // A free finger: no sample, and the next grasp starts anew.
        let free = finger(2.0, 0.0, false);
        assert_eq!(
            classified_features(&mut smoother, 40 * MS, &held, &free),
            None
        );
        let next = classified_features(&mut smoother, 60 * MS, &odd, &odd).unwrap();
        assert_eq!(next, finger_mean_features(&odd, &odd));
    }
}
