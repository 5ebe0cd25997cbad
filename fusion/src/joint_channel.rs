//! One joint inside the engine: lag compensation of its pressures, alignment
//! of its actuator samples, and the pose and wrench of each complete set
//! (its ageing is the engine's, as for every device: [`crate::aging`]).
//!
//! A set of free-running boards is fused from each actuator's chord and
//! lag-compensated pressure brought to the set's instant
//! ([`crate::assembly::ActuatorAligner`]); its `inputs` then name both
//! samples of every interpolated reading, older first, in actuator order.

use softmesh_schema::{InputRef, JointPose, JointWrench, Quality, Stamp};

use crate::assembly::{ActuatorAligner, AlignCounts, AlignedSet, Pending, Reading};
use crate::engine_config::{JointDevice, ResolvedEngineConfig};
use crate::lag::PressureLagCompensator;
use crate::model::joint::{
    configuration_from_chords, joint_wrench, plate_position, plate_rotation, within_workspace,
    JointConfiguration,
};
use crate::model::{ModelCalibration, ModelError};

/// One actuator reading ready for fusion.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ActuatorInput {
    /// The sample read; for a reading brought to a set's instant, the
    /// sample before that instant.
    pub input: InputRef,
    /// For a reading brought to a set's instant: the sample after it.
    pub after: Option<InputRef>,
    /// Laser chord l_m = range + offset [m] (the edge applies the offset).
    pub chord_m: f64,
    /// Lag-compensated pressure [Pa]; `None` when the board flagged the
    /// pressure alone (the pose needs only the chord; no wrench then).
    pub pressure_pa: Option<f64>,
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
    compensators: Vec<PressureLagCompensator>,
}

/// A `JointPose` of a configuration (the emitter sets source and sequence).
fn pose_message(
    config: &JointConfiguration,
    arcs: Vec<f64>,
    stamp: Stamp,
    inputs: Vec<InputRef>,
    quality: Quality,
) -> JointPose {
    let rotation = plate_rotation(config);
    let m = rotation.matrix();
    JointPose {
        stamp,
        inputs,
        quality,
        length_m: config.length_m,
        curvature_per_m: config.curvature_per_m,
        bend_rad: config.bend_rad,
        direction_rad: config.direction_rad,
        position_m: plate_position(config).into(),
        rotation: std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)])),
        arc_lengths_m: arcs,
    }
}

impl JointChannel {
    pub fn new(device: JointDevice, config: &ResolvedEngineConfig) -> Self {
        let n = device.actuators.len();
        Self {
            aligner: ActuatorAligner::new(n, config.max_skew),
            compensators: vec![
                PressureLagCompensator::new(
                    config.pressure_lag_s,
                    config.pressure_lag_filter_s
                );
                n
            ],
            device,
        }
    }

    /// Forgets actuator `index`'s waiting samples and the last set: its
    /// source's clock was re-based, so earlier stamps are current again.
    pub fn restart_alignment(&mut self, index: usize) {
        self.aligner.restart(index);
    }

    /// Takes a good sample of actuator `index`; returns the sets it
    /// completes (usually none or one), in time order, each with one reading
    /// per actuator stamped at its time or at the set's instant.
    pub fn accept(
        &mut self,
        index: usize,
        input: InputRef,
        pressure_pa: Option<f64>,
        chord_m: f64,
    ) -> Vec<Vec<Pending<ActuatorInput>>> {
        let t = input.timestamp_ns;
        let pressure_pa = pressure_pa.map(|p| self.compensators[index].update(t, p));
        let reading = ActuatorInput {
            input,
            after: None,
            chord_m,
            pressure_pa,
        };
        let sets = self.aligner.push(index, t, reading);
        sets.into_iter().map(readings_at_instant).collect()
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
    /// of its readings' times).
    /// `faulted`: some stream of the joint currently has status bits.
    pub fn fuse(
        &mut self,
        set: &[Pending<ActuatorInput>],
        calibration: &ModelCalibration,
        stamp: Stamp,
        faulted: bool,
    ) -> Result<JointUpdate, ModelError> {
        // A joint has at most `JointPose::MAX_ACTUATORS` actuators (the
        // calibration checks it): chords and pressures stay on the stack.
        let n = set.len().min(JointPose::MAX_ACTUATORS);
        let mut chords = [0.0; JointPose::MAX_ACTUATORS];
        let mut pressures = [0.0; JointPose::MAX_ACTUATORS];
        let mut every_pressure = true;
        for (i, p) in set.iter().take(n).enumerate() {
            chords[i] = p.sample.chord_m;
            match p.sample.pressure_pa {
                Some(pressure) => pressures[i] = pressure,
                None => every_pressure = false,
            }
        }
        let (chords, pressures) = (&chords[..n], &pressures[..n]);
        let inputs: Vec<InputRef> = set
            .iter()
            .flat_map(|p| std::iter::once(&p.sample.input).chain(&p.sample.after))
            .cloned()
            .collect();
        let (config, arcs) = configuration_from_chords(chords, &calibration.joint)?;
        let quality = if !within_workspace(&config, &calibration.actuator, &calibration.workspace) {
            Quality::Invalid
        } else if faulted {
            Quality::Degraded
        } else {
            Quality::Ok
        };
        let wrench = every_pressure.then(|| {
            joint_wrench(
                &config,
                &arcs,
                pressures,
                &calibration.joint,
                &calibration.actuator,
            )
        });
        let wrench = wrench.map(|w| {
            w.map(|w| JointWrench {
                stamp: stamp.clone(),
                inputs: inputs.clone(),
                quality,
                force_z_n: w.force_z_n,
                torque_x_nm: w.torque_x_nm,
                torque_y_nm: w.torque_y_nm,
            })
        });
        let pose = pose_message(&config, arcs, stamp, inputs, quality);
        Ok(JointUpdate { pose, wrench })
    }
}

/// The readings of a set, each at its sample's time or, interpolated, at
/// the set's instant.
fn readings_at_instant(set: AlignedSet<ActuatorInput>) -> Vec<Pending<ActuatorInput>> {
    let instant_ns = set.instant_ns;
    set.readings
        .into_iter()
        .map(|reading| {
            let w = reading.after_weight(instant_ns);
            match reading {
                Reading::Sampled(p) => p,
                Reading::Interpolated { before, after } => {
                    let (b, a) = (before.sample, after.sample);
                    Pending {
                        timestamp_ns: instant_ns,
                        sample: ActuatorInput {
                            chord_m: b.chord_m + w * (a.chord_m - b.chord_m),
                            pressure_pa: b
                                .pressure_pa
                                .zip(a.pressure_pa)
                                .map(|(b, a)| b + w * (a - b)),
                            input: b.input,
                            after: Some(a.input),
                        },
                    }
                }
            }
        })
        .collect()
}

#[cfg(test)]
#[path = "joint_channel_tests.rs"]
mod tests;
