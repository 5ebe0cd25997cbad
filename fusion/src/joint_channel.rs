//! One joint inside the engine: alignment of its actuator samples, state
//! estimation of its chords and pressures (the joint-level filters of
//! [`crate::joint_estimator_modes`] on each complete set, or the
//! per-sample derivative lag compensator of [`crate::lag`]), and the pose
//! and wrench of each set with their standard deviations (its ageing is
//! the engine's, as for every device: [`crate::aging`]).
//!
//! A set of free-running boards is fused from each actuator's chord and
//! lag-compensated pressure brought to the set's instant
//! ([`crate::assembly::ActuatorAligner`]); its `inputs` then name both
//! samples of every interpolated reading, older first, in actuator order.

use softmesh_schema::{InputRef, JointPose, JointWrench, Quality, Stamp};

use crate::assembly::{ActuatorAligner, AlignCounts, AlignedSet, Pending, Reading};
use crate::engine_config::{JointDevice, JointEstimatorKind, ResolvedEngineConfig};
use crate::joint_estimator::Estimate;
use crate::joint_estimator_modes::{JointEstimate, ModalChordFilter, ModalPressureFilter};
use crate::joint_uncertainty::{propagate, propagate_covariance, ActuatorSpread};
use crate::lag::PressureLagCompensator;
use crate::model::joint::{
    configuration_from_chords_into, joint_wrench_of_actuators, plate_position, plate_rotation,
    pressure_compliance, within_workspace, JointConfiguration,
};
use crate::model::{ActuatorCalibration, ActuatorUnit, ModelCalibration, ModelError};
use crate::recycle::Recycled;

/// One actuator reading ready for fusion.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ActuatorInput {
    /// The sample read; for a reading brought to a set's instant, the
    /// sample before that instant.
    pub input: InputRef,
    /// For a reading brought to a set's instant: the sample after it.
    pub after: Option<InputRef>,
    /// Laser chord l_m = range + offset [m] (the edge applies the offset,
    /// the calibration's per-actuator correction is added here): the
    /// reading, filtered with the joint's other chords when the set is
    /// fused.
    pub chord_m: f64,
    /// Its standard deviation [m].
    pub chord_std_m: f64,
    /// Chamber pressure and its standard deviation [Pa]: the reading
    /// (filtered when the set is fused), or with the derivative estimator
    /// the lag-compensated pressure; `None` when the board flagged the
    /// pressure alone (the pose needs only the chord; no wrench then).
    pub pressure_pa: Option<Estimate>,
}

/// How one actuator's readings become estimates.
#[derive(Debug, Clone)]
enum ActuatorEstimator {
    /// The readings pass to the set as they are: the joint's filters
    /// ([`JointFilters`]) estimate them together.
    Joint {
        chord_std_m: f64,
        pressure_std_pa: f64,
    },
    Derivative {
        compensator: PressureLagCompensator,
        chord_std_m: f64,
        pressure_std_pa: f64,
    },
}

impl ActuatorEstimator {
    fn new(kind: JointEstimatorKind, config: &ResolvedEngineConfig, unit: &ActuatorUnit) -> Self {
        match kind {
            JointEstimatorKind::Kalman => Self::Joint {
                chord_std_m: unit.noise.range_variance_m2().sqrt(),
                pressure_std_pa: unit.noise.pressure_noise_pa,
            },
            JointEstimatorKind::Derivative => Self::Derivative {
                compensator: PressureLagCompensator::new(
                    config.pressure_lag_s,
                    config.pressure_lag_filter_s,
                ),
                chord_std_m: unit.noise.range_variance_m2().sqrt(),
                pressure_std_pa: unit.noise.pressure_noise_pa,
            },
        }
    }

    fn chord(&self, chord_m: f64) -> Estimate {
        match self {
            Self::Joint { chord_std_m, .. } | Self::Derivative { chord_std_m, .. } => Estimate {
                value: chord_m,
                std: *chord_std_m,
            },
        }
    }

    fn pressure(&mut self, t: u64, pressure_pa: f64) -> Estimate {
        match self {
            Self::Joint {
                pressure_std_pa, ..
            } => Estimate {
                value: pressure_pa,
                std: *pressure_std_pa,
            },
            Self::Derivative {
                compensator,
                pressure_std_pa,
                ..
            } => Estimate {
                value: compensator.update(t, pressure_pa),
                std: *pressure_std_pa,
            },
        }
    }

    fn reset(&mut self) {
        match self {
            Self::Joint { .. } => {}
            Self::Derivative { compensator, .. } => compensator.reset(),
        }
    }
}

/// The Kalman estimator of a whole joint: its chords' and pressures'
/// filters, run on each complete set at the set's instant.
#[derive(Debug, Clone)]
struct JointFilters {
    chords: ModalChordFilter,
    pressures: ModalPressureFilter,
    /// Of the last fused set: mean estimated pressure [Pa], the mean
    /// compliance of its actuators there [m/Pa].
    last: Option<(f64, f64)>,
}

impl JointFilters {
    fn new(
        kind: JointEstimatorKind,
        config: &ResolvedEngineConfig,
        units: &[ActuatorUnit],
    ) -> Option<Self> {
        let noise: Vec<_> = units.iter().map(|u| u.noise).collect();
        (kind == JointEstimatorKind::Kalman).then(|| Self {
            chords: ModalChordFilter::for_joint(&noise),
            pressures: ModalPressureFilter::for_joint(config.pressure_lag_s, &noise),
            last: None,
        })
    }

    fn reset(&mut self) {
        self.chords.reset();
        self.pressures.reset();
        self.last = None;
    }

    /// Filters one set at `instant_ns`: the pressures first, then the
    /// chords with the mean pressure's change since the last set as the
    /// mean chord's control input (what it moves them by under an
    /// unchanged load), so the quiet model need not follow pressure-driven
    /// motion by itself.
    fn update(
        &mut self,
        instant_ns: u64,
        chords: &[f64],
        pressures: Option<&[f64]>,
    ) -> Option<(JointEstimate, Option<JointEstimate>)> {
        let p = pressures.and_then(|p| self.pressures.update(instant_ns, p));
        let mean_p = p
            .as_ref()
            .map(|p| p.values.iter().sum::<f64>() / p.values.len().max(1) as f64);
        let motion = match (self.last, mean_p) {
            (Some((last_p, compliance)), Some(p)) => compliance * (p - last_p),
            _ => 0.0,
        };
        let c = self.chords.update_with_input(instant_ns, chords, motion)?;
        Some((c, p))
    }
}

/// The pose and wrench of one complete set.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct JointUpdate {
    pub pose: JointPose,
    /// `Err` when the force model refused the set (the pose is still good);
    /// `None` when a reading's pressure was flagged (no wrench without it).
    pub wrench: Option<Result<JointWrench, ModelError>>,
}

#[derive(Debug, Clone)]
pub(crate) struct JointChannel {
    pub device: JointDevice,
    aligner: ActuatorAligner<ActuatorInput>,
    estimators: Vec<ActuatorEstimator>,
    /// With the Kalman estimator: the joint's filters.
    filters: Option<JointFilters>,
    /// Each actuator's own calibration, in actuator order.
    units: Vec<ActuatorUnit>,
    /// The sets of the sample being accepted, before they are read out.
    aligned: Vec<AlignedSet<ActuatorInput>>,
}

/// A `JointPose` of a configuration (the emitter sets source and sequence).
fn pose_message(
    config: &JointConfiguration,
    arcs: Vec<f64>,
    position_std_m: [f64; 3],
    stamp: Stamp,
    inputs: Vec<InputRef>,
    quality: Quality,
) -> JointPose {
    let rotation = plate_rotation(config);
    let m = rotation.matrix();
    JointPose {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp,
        inputs,
        quality,
        length_m: config.length_m,
        curvature_per_m: config.curvature_per_m,
        bend_rad: config.bend_rad,
        direction_rad: config.direction_rad,
        position_m: plate_position(config).into(),
        position_std_m,
        rotation: std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)])),
        arc_lengths_m: arcs,
    }
}

impl JointChannel {
    pub fn new(
        device: JointDevice,
        config: &ResolvedEngineConfig,
        calibration: &ModelCalibration,
    ) -> Self {
        let n = device.actuators.len();
        let mut units = calibration.actuators_for(&device.device).into_owned();
        units.resize(n, units.last().copied().unwrap_or_default());
        Self {
            aligner: ActuatorAligner::new(n, config.max_skew),
            estimators: units
                .iter()
                .map(|unit| ActuatorEstimator::new(config.joint_estimator, config, unit))
                .collect(),
            filters: JointFilters::new(config.joint_estimator, config, &units),
            units,
            device,
            aligned: Vec::new(),
        }
    }

    /// Takes `calibration` from the next sample on: each actuator's own
    /// calibration and a fresh filter, and no sample read with the old one
    /// waits for a set (so no set mixes two calibrations).
    pub fn recalibrate(&mut self, config: &ResolvedEngineConfig, calibration: &ModelCalibration) {
        let n = self.device.actuators.len();
        let mut units = calibration.actuators_for(&self.device.device).into_owned();
        units.resize(n, units.last().copied().unwrap_or_default());
        self.estimators = units
            .iter()
            .map(|unit| ActuatorEstimator::new(config.joint_estimator, config, unit))
            .collect();
        self.filters = JointFilters::new(config.joint_estimator, config, &units);
        self.units = units;
        for index in 0..n {
            self.aligner.restart(index);
        }
    }

    /// Forgets actuator `index`'s waiting samples, the last set and its
    /// filter state: its source's clock was re-based, so earlier stamps are
    /// current again.
    pub fn restart_alignment(&mut self, index: usize) {
        self.aligner.restart(index);
        if let Some(estimator) = self.estimators.get_mut(index) {
            estimator.reset();
        }
        if let Some(filters) = self.filters.as_mut() {
            filters.reset();
        }
    }

    /// Takes a good sample of actuator `index`; returns the sets it
    /// completes (usually none or one), in time order, each with one reading
    /// per actuator stamped at its time or at the set's instant.
    #[cfg(test)]
    pub fn accept(
        &mut self,
        index: usize,
        input: InputRef,
        pressure_pa: Option<f64>,
        chord_m: f64,
    ) -> Vec<Vec<Pending<ActuatorInput>>> {
        let mut ready = ReadySets::default();
        self.accept_into(index, input, pressure_pa, chord_m, &mut ready);
        (0..ready.len()).map(|i| ready.get(i).to_vec()).collect()
    }

    /// [`JointChannel::accept`] with the sets written into `ready`
    /// (emptied first): no allocation once its vectors have room.
    pub fn accept_into(
        &mut self,
        index: usize,
        input: InputRef,
        pressure_pa: Option<f64>,
        chord_m: f64,
        ready: &mut ReadySets,
    ) {
        ready.clear();
        let t = input.timestamp_ns;
        let Some(estimator) = self.estimators.get_mut(index) else {
            return;
        };
        let offset = self.units.get(index).map_or(0.0, |u| u.range_offset_m);
        let chord = estimator.chord(chord_m + offset);
        let pressure_pa = pressure_pa.map(|p| estimator.pressure(t, p));
        let reading = ActuatorInput {
            input,
            after: None,
            chord_m: chord.value,
            chord_std_m: chord.std,
            pressure_pa,
        };
        let mut aligned = std::mem::take(&mut self.aligned);
        self.aligner.push_into(index, t, reading, &mut aligned);
        for set in aligned.drain(..) {
            readings_at_instant(&set, ready.next());
            self.aligner.recycle(set);
        }
        self.aligned = aligned;
    }

    /// What became of actuator `index`'s samples in the alignment.
    pub fn align_counts(&self, index: usize) -> Option<AlignCounts> {
        self.aligner.counts(index)
    }

    /// Samples of actuator `index` waiting for a set.
    pub fn pending(&self, index: usize) -> Option<usize> {
        self.aligner.pending(index)
    }

    /// Pose and wrench of a complete set, stamped at its instant (the newest
    /// of its readings' times), with the standard deviations its readings'
    /// and calibration's uncertainty give them.
    /// `faulted`: some stream of the joint currently has status bits.
    #[cfg(test)]
    pub fn fuse(
        &mut self,
        set: &[Pending<ActuatorInput>],
        calibration: &ModelCalibration,
        stamp: Stamp,
        faulted: bool,
    ) -> Result<JointUpdate, ModelError> {
        self.fuse_into(set, calibration, stamp, faulted, &mut Recycled::default())
    }

    /// [`JointChannel::fuse`] with the messages' vectors taken from
    /// `recycled`: no allocation once it holds the vectors of messages
    /// handed out.
    pub fn fuse_into(
        &mut self,
        set: &[Pending<ActuatorInput>],
        calibration: &ModelCalibration,
        stamp: Stamp,
        faulted: bool,
        recycled: &mut Recycled,
    ) -> Result<JointUpdate, ModelError> {
        // A joint has at most `JointPose::MAX_ACTUATORS` actuators (the
        // calibration checks it): the readings stay on the stack.
        const MAX: usize = JointPose::MAX_ACTUATORS;
        let n = set.len().min(MAX).min(self.units.len());
        let mut chords = [0.0; MAX];
        let mut pressures = [0.0; MAX];
        let mut spread = [ActuatorSpread::default(); MAX];
        let mut actuators = [ActuatorCalibration::default(); MAX];
        let mut every_pressure = true;
        for (i, p) in set.iter().take(n).enumerate() {
            chords[i] = p.sample.chord_m;
            spread[i].chord_std_m = p.sample.chord_std_m;
            spread[i].stiffness_std_fraction = self.units[i].stiffness_std_fraction;
            actuators[i] = self.units[i].actuator;
            match p.sample.pressure_pa {
                Some(pressure) => {
                    pressures[i] = pressure.value;
                    spread[i].pressure_std_pa = pressure.std;
                }
                None => every_pressure = false,
            }
        }
        let (mut chords, mut pressures) = (&chords[..n], &pressures[..n]);
        let (spread, actuators) = (&spread[..n], &actuators[..n]);
        // The joint's filters, at the set's instant.
        let instant_ns = set.iter().map(|p| p.timestamp_ns).max().unwrap_or(0);
        let mut filtered: Option<(JointEstimate, Option<JointEstimate>)> = None;
        if let Some(filters) = self.filters.as_mut() {
            filtered = filters.update(instant_ns, chords, every_pressure.then_some(pressures));
        }
        if let Some((c, p)) = &filtered {
            chords = &c.values[..];
            if let Some(p) = p {
                pressures = &p.values[..];
            }
        }
        let mut arcs = [0.0; MAX];
        let config = configuration_from_chords_into(chords, &calibration.joint, &mut arcs)?;
        let arcs = &arcs[..n];
        if let (Some(filters), Some((_, Some(p)))) = (self.filters.as_mut(), &filtered) {
            let compliance = arcs
                .iter()
                .zip(actuators)
                .map(|(l, a)| pressure_compliance(l - a.rest_length_m, config.bend_rad, a))
                .sum::<f64>()
                / n.max(1) as f64;
            let mean_p = p.values.iter().sum::<f64>() / n.max(1) as f64;
            filters.last = Some((mean_p, compliance));
        }
        let mut inputs = recycled.inputs();
        inputs.extend(
            set.iter()
                .flat_map(|p| std::iter::once(&p.sample.input).chain(&p.sample.after))
                .cloned(),
        );
        let quality = if !within_workspace(&config, &actuators[0], &calibration.workspace) {
            Quality::Invalid
        } else if faulted {
            Quality::Degraded
        } else {
            Quality::Ok
        };
        let wrench = every_pressure.then(|| {
            joint_wrench_of_actuators(&config, arcs, pressures, &calibration.joint, actuators)
        });
        let std = match &filtered {
            Some((c, p)) => {
                let mut fractions = [0.0; MAX];
                for (f, s) in fractions.iter_mut().zip(spread) {
                    *f = s.stiffness_std_fraction;
                }
                let fractions = &fractions[..n];
                propagate_covariance(
                    chords,
                    &c.covariance,
                    p.as_ref().map(|p| (pressures, &p.covariance[..])),
                    fractions,
                    &calibration.joint,
                    actuators,
                )
            }
            None => propagate(
                chords,
                every_pressure.then_some(pressures),
                spread,
                &calibration.joint,
                actuators,
            ),
        };
        let wrench = wrench.map(|w| {
            let mut wrench_inputs = recycled.inputs();
            wrench_inputs.extend_from_slice(&inputs);
            w.map(|w| JointWrench {
                calibration: softmesh_schema::CalibrationId::NONE,
                stamp: stamp.clone(),
                inputs: wrench_inputs,
                quality,
                force_z_n: w.force_z_n,
                torque_x_nm: w.torque_x_nm,
                torque_y_nm: w.torque_y_nm,
                force_z_std_n: std.force_z_n,
                torque_x_std_nm: std.torque_x_nm,
                torque_y_std_nm: std.torque_y_nm,
            })
        });
        let mut arc_lengths_m = recycled.floats();
        arc_lengths_m.extend_from_slice(arcs);
        let pose = pose_message(
            &config,
            arc_lengths_m,
            std.position_m,
            stamp,
            inputs,
            quality,
        );
        Ok(JointUpdate { pose, wrench })
    }
}

/// The readings of a set, each at its sample's time or, interpolated, at
/// the set's instant, appended to `out`.
fn readings_at_instant(set: &AlignedSet<ActuatorInput>, out: &mut Vec<Pending<ActuatorInput>>) {
    let instant_ns = set.instant_ns;
    out.extend(set.readings.iter().map(|reading| {
        let w = reading.after_weight(instant_ns);
        match reading {
            Reading::Sampled(p) => p.clone(),
            Reading::Interpolated { before, after } => {
                let (b, a) = (&before.sample, &after.sample);
                Pending {
                    timestamp_ns: instant_ns,
                    sample: ActuatorInput {
                        chord_m: b.chord_m + w * (a.chord_m - b.chord_m),
                        chord_std_m: b.chord_std_m + w * (a.chord_std_m - b.chord_std_m),
                        pressure_pa: b.pressure_pa.zip(a.pressure_pa).map(|(b, a)| Estimate {
                            value: b.value + w * (a.value - b.value),
                            std: b.std + w * (a.std - b.std),
                        }),
                        input: b.input.clone(),
                        after: Some(a.input.clone()),
                    },
                }
            }
        }
    }));
}

/// The sets one sample completed, each one reading per actuator; reused
/// from sample to sample (its vectors keep their room).
#[derive(Debug, Default)]
pub(crate) struct ReadySets {
    sets: Vec<Vec<Pending<ActuatorInput>>>,
    len: usize,
}

impl ReadySets {
    /// Sets held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Set `i`'s readings (empty past the end).
    pub fn get(&self, i: usize) -> &[Pending<ActuatorInput>] {
        match self.sets.get(i) {
            Some(set) if i < self.len => set.as_slice(),
            _ => &[],
        }
    }

    fn clear(&mut self) {
        for set in &mut self.sets[..self.len] {
            set.clear();
        }
        self.len = 0;
    }

    /// An empty vector for the next set.
    fn next(&mut self) -> &mut Vec<Pending<ActuatorInput>> {
        if self.len == self.sets.len() {
            self.sets.push(Vec::new());
        }
        self.len += 1;
        &mut self.sets[self.len - 1]
    }
}

#[cfg(test)]
#[path = "joint_channel_tests.rs"]
mod tests;
