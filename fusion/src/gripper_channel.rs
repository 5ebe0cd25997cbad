//! One two-finger gripper inside the engine: each finger's shape and
//! contact from its resistance samples, and the grasp from aligned pairs.
//!
//! A grasp pairs the two fingers of one row. Fingers read by one board
//! (one source) pair by the row's identity, its sequence, whatever their
//! stamps; fingers of two boards pair within the skew limit. The two
//! fingers' streams may be delivered out of step with each other (two
//! iceoryx2 services, or a batch of rows read at once), so each finger
//! keeps its last [`UNPAIRED_DEPTH`] readings not yet paired: a reading
//! pairs with the other finger's reading of its row whenever that one
//! comes. Each stream arrives in order, so when a row pairs, every older
//! reading still unpaired on either side has lost its partner for good
//! and is dropped (counted in [`GripperChannel::unpaired_dropped`]).

use std::collections::VecDeque;

use softmesh_schema::{
    ContactState, FingerShape, GraspState, InputRef, Quality, ResistanceSample, SegmentState,
    ShapeEstimate, Stamp,
};

use crate::assembly::{PeriodEstimate, SkewLimit};
use crate::classify::{features_of, ClassifyError, GraspFeatureSmoother, ShapeClassifier};
use crate::engine_config::{GripperDevice, ResolvedEngineConfig};
use crate::lag::PressureLagCompensator;
use crate::model::finger::{
    averaged_contact, contact_separation, normalised_resistance, sample_centreline, FingerEstimate,
    FingerModel, PlanarPose,
};
use crate::model::{ModelCalibration, ModelError};

/// Readings of one finger kept waiting for the other finger's reading of
/// their row: one stream may run 2.56 s ahead of the other at 100 Hz,
/// 0.26 s at 1 kHz.
pub const UNPAIRED_DEPTH: usize = 256;

/// Time constant of the moving average of each finger's Δκ that places its
/// contact ([`averaged_contact`]) [s]: a few samples at 50 Hz. Chosen on
/// the demo's seeds 1–3 (α = 0.2 to 0.5 per 20 ms sample gave the same).
pub const CONTACT_AVERAGE_S: f64 = 0.06;

/// One estimate of one finger, waiting for its pair.
#[derive(Debug, Clone, PartialEq)]
struct FingerReading {
    input: InputRef,
    ratios: Vec<f64>,
    estimate: FingerEstimate,
}

#[derive(Debug, Clone)]
struct FingerChannel {
    compensator: PressureLagCompensator,
    /// Readings not yet paired into a grasp, oldest first.
    unpaired: VecDeque<FingerReading>,
    /// This finger's calibration (its own segment sensors) and its
    /// constants, worked out once.
    model: FingerModel,
    /// Its Δκ per segment, averaged over [`CONTACT_AVERAGE_S`].
    delta_average: GraspFeatureSmoother,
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
    /// Finger readings that never found their pair (see the module docs).
    pub unpaired_dropped: u64,
    /// The classifier's features averaged over the grasp under way.
    features: GraspFeatureSmoother,
}

fn segment_states(estimate: &FingerEstimate) -> Vec<SegmentState> {
    estimate
        .segments
        .iter()
        .map(|s| SegmentState {
            pressure_curvature_per_m: s.pressure.curvature_per_m,
            resistance_curvature_per_m: s.resistance.curvature_per_m,
            delta_curvature_per_m: s.delta_curvature_per_m,
            held_back: s.held_back,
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
                unpaired: VecDeque::new(),
                model: FingerModel::new(&calibration.finger_for(&device.fingers[side]))?,
                delta_average: GraspFeatureSmoother::new(),
            })
        };
        Ok(Self {
            finger_devices: [device.finger_device(0), device.finger_device(1)],
            fingers: [finger(0)?, finger(1)?],
            device,
            points_per_segment: config.centreline_points_per_segment,
            skew: config.max_skew,
            periods: Default::default(),
            unpaired_dropped: 0,
            features: GraspFeatureSmoother::new(),
        })
    }

    /// Takes `calibration` from the next sample on: each finger's model
    /// anew, and no reading fused with the old one waits for its pair (so
    /// no grasp mixes two calibrations).
    pub fn recalibrate(&mut self, calibration: &ModelCalibration) -> Result<(), ModelError> {
        let models = [
            FingerModel::new(&calibration.finger_for(&self.device.fingers[0]))?,
            FingerModel::new(&calibration.finger_for(&self.device.fingers[1]))?,
        ];
        for (finger, model) in self.fingers.iter_mut().zip(models) {
            finger.model = model;
            finger.unpaired.clear();
            finger.delta_average.reset();
        }
        self.features.reset();
        Ok(())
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
        // Whether it touches from this sample, where from the average.
        let deltas = estimate
            .segments
            .iter()
            .map(|s| s.delta_curvature_per_m)
            .collect();
        let averaged = finger.delta_average.update(t, deltas, CONTACT_AVERAGE_S);
        let contact = averaged_contact(&estimate, &averaged, finger.model.calibration().length_m);
        let input = InputRef::from(&sample.stamp);
        let centreline = sample_centreline(
            PlanarPose::default(),
            &estimate.measured_arcs(),
            self.points_per_segment,
        );
        let update = FingerUpdate {
            shape: FingerShape {
                calibration: softmesh_schema::CalibrationId::NONE,
                stamp: stamp.clone(),
                inputs: vec![input.clone()],
                quality: Quality::Ok,
                segments: segment_states(&estimate),
                centreline_m: centreline,
                tip_m: [estimate.tip.x_m, estimate.tip.y_m],
            },
            contact: ContactState {
                calibration: softmesh_schema::CalibrationId::NONE,
                stamp,
                inputs: vec![input.clone()],
                quality: Quality::Ok,
                segments_held_back: estimate.segments.iter().map(|s| s.held_back).collect(),
                delta_curvature_per_m: estimate
                    .segments
                    .iter()
                    .map(|s| s.delta_curvature_per_m)
                    .collect(),
                // At most 16 segments (checked by the caller).
                contact_segment: contact.map(|c| c.segment as u8),
                contact_position_m: contact.map(|c| c.position_m),
            },
        };
        if finger.unpaired.len() == UNPAIRED_DEPTH {
            finger.unpaired.pop_front();
            self.unpaired_dropped += 1;
        }
        finger.unpaired.push_back(FingerReading {
            input,
            ratios,
            estimate,
        });
        Ok(update)
    }

    /// The grasp of finger `side`'s newest reading and the other finger's
    /// reading of the same row, if that has come (see the module docs).
    /// `stamp` builds the stamp from the pair's newest timestamp.
    pub fn take_grasp(
        &mut self,
        side: usize,
        calibration: &ModelCalibration,
        classifier: Option<&ShapeClassifier>,
        stamp: impl FnOnce(u64) -> Stamp,
    ) -> Option<GraspUpdate> {
        let newest = self.fingers[side].unpaired.len().checked_sub(1)?;
        let other = 1 - side;
        let partner = self.partner_of(&self.fingers[side].unpaired[newest].input, other)?;
        let mine = self.take_paired(side, newest);
        let theirs = self.take_paired(other, partner);
        let (a, b) = if side == 0 {
            (&mine, &theirs)
        } else {
            (&theirs, &mine)
        };
        let (ta, tb) = (a.input.timestamp_ns, b.input.timestamp_ns);
        let contact = [a.estimate.in_contact(), b.estimate.in_contact()];
        let both = contact[0] && contact[1];
        // Classified while both fingers touch, on the features averaged
        // over the grasp so far (as the classifier was trained).
        let (shape, classify_error) = match classifier.filter(|_| both) {
            Some(model) => {
                let features = self.features.update(
                    ta.max(tb),
                    features_of(
                        model.feature_set(),
                        [&a.ratios, &b.ratios],
                        [&a.estimate, &b.estimate],
                    ),
                    model.feature_smoothing_s(),
                );
                split(model.predict(&features))
            }
            None => {
                self.features.reset();
                (None, None)
            }
        };
        let cals = [
            self.fingers[0].model.calibration(),
            self.fingers[1].model.calibration(),
        ];
        let separation = contact_separation(&a.estimate, &b.estimate, cals, &calibration.gripper);
        let size_m = match (classifier, shape) {
            (Some(model), Some(estimate)) => {
                separation.map(|s| model.size_from_separation(estimate.class, s))
            }
            _ => separation,
        };
        let grasp = GraspState {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp: stamp(ta.max(tb)),
            inputs: vec![a.input.clone(), b.input.clone()],
            quality: Quality::Ok,
            contact: both,
            fingers_in_contact: contact.to_vec(),
            size_m,
            shape,
        };
        Some(GraspUpdate {
            grasp,
            classify_error,
        })
    }

    /// Where in finger `other`'s unpaired readings the one of `input`'s row
    /// is: the same sequence from the same board, else the nearest in time
    /// within the skew limit.
    fn partner_of(&self, input: &InputRef, other: usize) -> Option<usize> {
        let queue = &self.fingers[other].unpaired;
        if let Some(found) = queue
            .iter()
            .position(|r| r.input.source == input.source && r.input.sequence == input.sequence)
        {
            return Some(found);
        }
        let skew = self.skew.in_force_ns(&self.periods);
        queue
            .iter()
            .enumerate()
            .filter(|(_, r)| r.input.source != input.source)
            .map(|(i, r)| (i, r.input.timestamp_ns.abs_diff(input.timestamp_ns)))
            .filter(|&(_, gap)| gap <= skew)
            .min_by_key(|&(_, gap)| gap)
            .map(|(i, _)| i)
    }

    /// Takes reading `at` of finger `side` for a grasp, dropping the older
    /// ones still unpaired: their partners can no longer come.
    fn take_paired(&mut self, side: usize, at: usize) -> FingerReading {
        let queue = &mut self.fingers[side].unpaired;
        self.unpaired_dropped += at as u64;
        queue.drain(..at);
        queue
            .pop_front()
            .expect("the paired reading is in the queue")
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
