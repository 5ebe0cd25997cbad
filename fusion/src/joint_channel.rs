//! One joint inside the engine: state estimation of its chords and
//! pressures ([`crate::joint_estimator`], or the derivative lag compensator
//! of [`crate::lag`]), alignment of its actuator samples, and the pose and
//! wrench of each complete set with their standard deviations (its ageing is
//! the engine's, as for every device: [`crate::aging`]).
//!
//! A set of free-running boards is fused from each actuator's chord and
//! lag-compensated pressure brought to the set's instant
//! ([`crate::assembly::ActuatorAligner`]); its `inputs` then name both
//! samples of every interpolated reading, older first, in actuator order.

use softmesh_schema::{InputRef, JointPose, JointWrench, Quality, Stamp};

use crate::assembly::{ActuatorAligner, AlignCounts, AlignedSet, Pending, Reading};
use crate::engine_config::{JointDevice, JointEstimatorKind, ResolvedEngineConfig};
use crate::joint_estimator::{ChordFilter, Estimate, PressureFilter};
use crate::joint_uncertainty::{propagate, ActuatorSpread};
use crate::lag::PressureLagCompensator;
use crate::model::joint::{
    configuration_from_chords_into, joint_wrench_of_actuators, plate_position, plate_rotation,
    within_workspace, JointConfiguration,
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
    /// Estimated laser chord l_m = range + offset [m] (the edge applies the
    /// offset, the calibration's per-actuator correction is added here).
    pub chord_m: f64,
    /// Its standard deviation [m].
    pub chord_std_m: f64,
    /// Estimated (lag-compensated) chamber pressure and its standard
    /// deviation [Pa]; `None` when the board flagged the pressure alone
    /// (the pose needs only the chord; no wrench then).
    pub pressure_pa: Option<Estimate>,
}

/// How one actuator's readings become estimates.
#[derive(Debug, Clone)]
enum ActuatorEstimator {
    Kalman {
        chord: ChordFilter,
        pressure: PressureFilter,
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
            JointEstimatorKind::Kalman => Self::Kalman {
                chord: ChordFilter::new(&unit.noise),
                pressure: PressureFilter::new(config.pressure_lag_s, &unit.noise),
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

    fn chord(&mut self, t: u64, chord_m: f64) -> Estimate {
        match self {
            Self::Kalman { chord, .. } => chord.update(t, chord_m),
            Self::Derivative { chord_std_m, .. } => Estimate {
                value: chord_m,
                std: *chord_std_m,
            },
        }
    }

    fn pressure(&mut self, t: u64, pressure_pa: f64) -> Estimate {
        match self {
            Self::Kalman { pressure, .. } => pressure.update(t, pressure_pa),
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
            Self::Kalman { chord, pressure } => {
                chord.reset();
                pressure.reset();
            }
            Self::Derivative { compensator, .. } => compensator.reset(),
        }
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
        let chord = estimator.chord(t, chord_m + offset);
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
        let (chords, pressures) = (&chords[..n], &pressures[..n]);
        let (spread, actuators) = (&spread[..n], &actuators[..n]);
        let mut arcs = [0.0; MAX];
        let config = configuration_from_chords_into(chords, &calibration.joint, &mut arcs)?;
        let arcs = &arcs[..n];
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
        let std = propagate(
            chords,
            every_pressure.then_some(pressures),
            spread,
            &calibration.joint,
            actuators,
        );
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
