//! One two-finger gripper inside the engine: each finger's shape and
//! contact from its resistance samples, and the grasp from aligned pairs.

use softmesh_schema::{
    ContactState, FingerShape, GraspState, InputRef, Quality, ResistanceSample, SegmentState,
    ShapeEstimate, Stamp,
};

use crate::assembly::{PeriodEstimate, SkewLimit};
use crate::classify::{features_from_ratios, ClassifyError, ShapeClassifier};
use crate::engine_config::{GripperDevice, ResolvedEngineConfig};
use crate::lag::PressureLagCompensator;
use crate::model::finger::{
    grasp_size, normalised_resistance, sample_centreline, FingerEstimate, FingerModel, PlanarPose,
};
use crate::model::{ModelCalibration, ModelError};

/// The newest estimate of one finger.
#[derive(Debug, Clone, PartialEq)]
struct FingerReading {
    input: InputRef,
    ratios: Vec<f64>,
    estimate: FingerEstimate,
    /// Not yet paired into a grasp.
    unpaired: bool,
}

#[derive(Debug, Clone)]
struct FingerChannel {
    compensator: PressureLagCompensator,
    latest: Option<FingerReading>,
    /// This finger's calibration (its own segment sensors) and its
    /// constants, worked out once.
    model: FingerModel,
}

/// Shape and contact of one finger sample.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct FingerUpdate {
    pub shape: FingerShape,
    pub contact: ContactState,
}

/// A grasp and whether classifying it failed.
#[derive(Debug)]
pub(crate) struct GraspUpdate {
    pub grasp: GraspState,
    pub classify_error: Option<ClassifyError>,
}

#[derive(Debug, Clone)]
pub(crate) struct GripperChannel {
    pub device: GripperDevice,
    /// Output device of each finger: `<gripper>.<finger>`.
    pub finger_devices: [String; 2],
    fingers: [FingerChannel; 2],
    points_per_segment: usize,
    skew: SkewLimit,
    /// Sample period of each finger's stream.
    periods: [PeriodEstimate; 2],
}

fn segment_states(estimate: &FingerEstimate) -> Vec<SegmentState> {
    estimate
        .segments
        .iter()
        .map(|s| SegmentState {
            pressure_curvature_per_m: s.pressure.curvature_per_m,
            resistance_curvature_per_m: s.resistance.curvature_per_m,
            delta_curvature_per_m: s.delta_curvature_per_m,
            contact: s.contact,
        })
        .collect()
}

impl GripperChannel {
    pub fn new(
        device: GripperDevice,
        config: &ResolvedEngineConfig,
        calibration: &ModelCalibration,
    ) -> Result<Self, ModelError> {
        let finger = |side: usize| -> Result<FingerChannel, ModelError> {
            Ok(FingerChannel {
                compensator: PressureLagCompensator::new(
                    config.finger_pressure_lag_s,
                    config.pressure_lag_filter_s,
                ),
                latest: None,
                model: FingerModel::new(&calibration.finger_for(&device.fingers[side]))?,
            })
        };
        Ok(Self {
            finger_devices: [device.finger_device(0), device.finger_device(1)],
            fingers: [finger(0)?, finger(1)?],
            device,
            points_per_segment: config.centreline_points_per_segment,
            skew: config.max_skew,
            periods: Default::default(),
        })
    }

    /// The calibration of finger `side`'s segment sensors.
    pub fn finger_calibration(&self, side: usize) -> &crate::model::FingerCalibration {
        self.fingers[side].model.calibration()
    }

    /// Shape and contact of finger `side` from one good sample (segment
    /// count already checked), stamped with `stamp`.
    pub fn fuse_finger(
        &mut self,
        side: usize,
        sample: &ResistanceSample,
        stamp: Stamp,
    ) -> Result<FingerUpdate, ModelError> {
        let finger = &mut self.fingers[side];
        let cal = finger.model.calibration();
        let ratios = sample
            .resistances_ohm
            .iter()
            .enumerate()
            .map(|(i, &r)| normalised_resistance(f64::from(r), i, cal))
            .collect::<Result<Vec<f64>, ModelError>>()?;
        let t = sample.stamp.timestamp_ns;
        self.periods[side].observe(t);
        let pressure = finger.compensator.update(t, f64::from(sample.pressure_pa));
        let estimate = finger.model.estimate(pressure, &ratios)?;
        let input = InputRef::from(&sample.stamp);
        let centreline = sample_centreline(
            PlanarPose::default(),
            &estimate.measured_arcs(),
            self.points_per_segment,
        );
        let update = FingerUpdate {
            shape: FingerShape {
                stamp: stamp.clone(),
                inputs: vec![input.clone()],
                quality: Quality::Ok,
                segments: segment_states(&estimate),
                centreline_m: centreline,
                tip_m: [estimate.tip.x_m, estimate.tip.y_m],
            },
            contact: ContactState {
                stamp,
                inputs: vec![input.clone()],
                quality: Quality::Ok,
                segments_in_contact: estimate.segments.iter().map(|s| s.contact).collect(),
                delta_curvature_per_m: estimate
                    .segments
                    .iter()
                    .map(|s| s.delta_curvature_per_m)
                    .collect(),
            },
        };
        finger.latest = Some(FingerReading {
            input,
            ratios,
            estimate,
            unpaired: true,
        });
        Ok(update)
    }

    /// The grasp of the two newest finger estimates, once per pair, when
    /// both are unpaired and of one row: fingers read by one board (one
    /// source) pair by sequence, the row's identity, whatever their stamps;
    /// fingers of two boards pair within the skew limit. `stamp` builds the
    /// stamp from the pair's newest timestamp.
    pub fn take_grasp(
        &mut self,
        calibration: &ModelCalibration,
        classifier: Option<&ShapeClassifier>,
        stamp: impl FnOnce(u64) -> Stamp,
    ) -> Option<GraspUpdate> {
        let [a, b] = [&self.fingers[0].latest, &self.fingers[1].latest];
        let (a, b) = (a.as_ref()?, b.as_ref()?);
        if !(a.unpaired && b.unpaired) {
            return None;
        }
        let (ta, tb) = (a.input.timestamp_ns, b.input.timestamp_ns);
        let one_row = if a.input.source == b.input.source {
            a.input.sequence == b.input.sequence
        } else {
            ta.abs_diff(tb) <= self.skew.in_force_ns(&self.periods)
        };
        if !one_row {
            return None;
        }
        let contact = [a.estimate.in_contact(), b.estimate.in_contact()];
        let both = contact[0] && contact[1];
        let (shape, classify_error) = match classifier.filter(|_| both) {
            Some(model) => split(model.predict(&features_from_ratios(&a.ratios, &b.ratios))),
            None => (None, None),
        };
        let grasp = GraspState {
            stamp: stamp(ta.max(tb)),
            inputs: vec![a.input.clone(), b.input.clone()],
            quality: Quality::Ok,
            contact: both,
            fingers_in_contact: contact.to_vec(),
            size_m: grasp_size(&a.estimate, &b.estimate, &calibration.gripper),
            shape,
        };
        for finger in &mut self.fingers {
            if let Some(reading) = &mut finger.latest {
                reading.unpaired = false;
            }
        }
        Some(GraspUpdate {
            grasp,
            classify_error,
        })
    }
}

fn split(
    result: Result<ShapeEstimate, ClassifyError>,
) -> (Option<ShapeEstimate>, Option<ClassifyError>) {
    match result {
        Ok(estimate) => (Some(estimate), None),
        Err(error) => (None, Some(error)),
    }
}
