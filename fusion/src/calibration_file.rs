//! The calibration file: TOML, every key optional with `MODELS.md`'s
//! defaults, unknown keys rejected. Parsed from a string (this library does
//! no I/O) into the raw [`CalibrationFile`], then validated into a
//! [`ModelCalibration`]. `deploy/calibration.toml` documents every key.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

use std::collections::BTreeMap;

use crate::model::{
    ActuatorCalibration, ActuatorUnit, ChainGeometry, EstimatorNoise, FingerCalibration,
    GripperGeometry, JointGeometry, JointWorkspace, ModelCalibration, ModelError,
    SegmentCalibration,
};

/// Why a calibration file was refused.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationFileError {
    /// Not TOML, or a key that does not exist, or a value of the wrong type.
    #[error("calibration file is not valid: {0}")]
    Syntax(#[from] toml::de::Error),
    /// Well-formed, but a value is outside its physical range.
    #[error(transparent)]
    Range(#[from] ModelError),
    /// A value could not be written back out.
    #[error("calibration could not be written: {0}")]
    Write(#[from] toml::ser::Error),
}

/// The file as written: every key optional.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationFile {
    /// The recording(s) the calibration was fitted from (`softmesh
    /// calibrate` writes it); served with the calibration, not part of its
    /// content hash.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fitted_from: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub finger: Option<RawFinger>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gripper: Option<RawGripper>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint: Option<RawJoint>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actuator: Option<RawActuator>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chain: Option<RawChain>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimator: Option<RawEstimator>,
}

/// `[estimator]`: sensor noise and motion model of the joint state
/// estimator, for every actuator not listed in `[[actuator.joint]]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawEstimator {
    pub range_noise_m: Option<f64>,
    pub range_resolution_m: Option<f64>,
    pub pressure_noise_pa: Option<f64>,
    pub chord_acceleration_psd: Option<f64>,
    pub mean_chord_acceleration_psd: Option<f64>,
    pub mean_chord_quiet_psd: Option<f64>,
    pub mean_chord_switch_rate_hz: Option<f64>,
    pub pressure_acceleration_psd: Option<f64>,
    pub pressure_rate_decay_s: Option<f64>,
}

/// `[[actuator.joint]]`: one joint's own actuators, each list in actuator
/// order (one value per actuator); a missing list takes `[actuator]`'s and
/// `[estimator]`'s values.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawJointActuators {
    /// The joint's device name, e.g. `j1`.
    pub device: String,
    pub stiffness_n_per_mm: Option<Vec<[f64; 3]>>,
    pub stiffness_std_fraction: Option<Vec<f64>>,
    pub effective_area_m2: Option<Vec<f64>>,
    pub range_offset_m: Option<Vec<f64>>,
    pub range_noise_m: Option<Vec<f64>>,
    pub pressure_noise_pa: Option<Vec<f64>>,
}

/// `[finger]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFinger {
    pub length_m: Option<f64>,
    pub constraint_thickness_m: Option<f64>,
    pub centreline_offset_m: Option<f64>,
    pub c10_pa: Option<f64>,
    pub c01_pa: Option<f64>,
    pub max_pressure_pa: Option<f64>,
    pub axial_strain_per_pa: Option<f64>,
    pub held_back_sigmas: Option<f64>,
    pub resistance_noise_ohm: Option<f64>,
    pub pressure_noise_pa: Option<f64>,
    pub free_bending_error: Option<f64>,
    /// Number of segments when `segment` tables are not given.
    pub segments: Option<usize>,
    /// Defaults for every segment.
    pub r0_ohm: Option<f64>,
    pub lead_ohm: Option<f64>,
    pub gamma: Option<f64>,
    /// Per-segment values, base to tip; missing keys take the defaults above.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub segment: Vec<RawSegment>,
    /// The segment sensors of individual fingers (`[[finger.sensor]]`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sensor: Vec<RawFingerSensors>,
}

/// `[[finger.sensor]]`: one finger's own segment sensors, base to tip.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFingerSensors {
    /// The finger's sensor name, e.g. `finger_a`.
    pub name: String,
    /// R0 per segment [Ω]; default: the finger defaults.
    pub r0_ohm: Option<Vec<f64>>,
    /// R_lead per segment [Ω].
    pub lead_ohm: Option<Vec<f64>>,
    /// γ per segment.
    pub gamma: Option<Vec<f64>>,
    /// Free-bending gain per segment (κ_free = gain · κ_p + quadratic · κ_p·|κ_p|).
    pub free_bend_gain: Option<Vec<f64>>,
    /// Free-bending quadratic term per segment [m].
    pub free_bend_quadratic_m: Option<Vec<f64>>,
}

/// `[[finger.segment]]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSegment {
    pub r0_ohm: Option<f64>,
    pub lead_ohm: Option<f64>,
    pub gamma: Option<f64>,
    pub free_bend_gain: Option<f64>,
    pub free_bend_quadratic_m: Option<f64>,
}

/// `[gripper]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGripper {
    pub palm_gap_m: Option<f64>,
    pub inclination_rad: Option<f64>,
    pub pad_thickness_m: Option<f64>,
}

/// `[joint]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawJoint {
    pub actuators: Option<usize>,
    pub pitch_diameter_m: Option<f64>,
    pub max_bend_rad: Option<f64>,
    pub workspace_max_bend_rad: Option<f64>,
    pub axial_travel_m: Option<f64>,
}

/// `[actuator]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawActuator {
    pub short_edge_m: Option<f64>,
    pub long_edge_m: Option<f64>,
    pub rest_length_m: Option<f64>,
    pub diameter_m: Option<f64>,
    pub stiffness_n_per_mm: Option<[f64; 3]>,
    pub attenuation_per_deg: Option<[f64; 2]>,
    /// Effective area [m²]; absent: the geometric value of the edges.
    pub effective_area_m2: Option<f64>,
    /// Actuators of individual joints (`[[actuator.joint]]`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub joint: Vec<RawJointActuators>,
}

/// `[chain]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawChain {
    /// Number of stacked joints when `plate` tables are not given.
    pub joints: Option<usize>,
    /// Plate thickness along z between joints when `plate` tables are not given.
    pub plate_thickness_m: Option<f64>,
    /// Explicit plate offsets, one per joint, base to tip.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub plate: Vec<RawPlate>,
}

/// `[[chain.plate]]`: translation then roll-pitch-yaw (fixed axes x, y, z).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPlate {
    pub translation_m: [f64; 3],
    #[serde(default)]
    pub rpy_rad: [f64; 3],
}

impl CalibrationFile {
    /// Parses TOML text, rejecting unknown keys.
    pub fn from_toml_str(text: &str) -> Result<Self, CalibrationFileError> {
        Ok(toml::from_str(text)?)
    }

    /// Writes the file back as TOML.
    pub fn to_toml_string(&self) -> Result<String, CalibrationFileError> {
        Ok(toml::to_string_pretty(self)?)
    }

    /// Fills defaults and checks every value.
    pub fn resolve(&self) -> Result<ModelCalibration, CalibrationFileError> {
        let defaults = ModelCalibration::default();
        let joint = self.joint.clone().unwrap_or_default();
        let raw_finger = self.finger.clone().unwrap_or_default();
        let finger = resolve_finger(raw_finger.clone())?;
        let raw_actuator = self.actuator.clone().unwrap_or_default();
        let estimator = resolve_estimator(self.estimator.clone().unwrap_or_default());
        let resolved = ModelCalibration {
            finger_sensors: resolve_finger_sensors(&raw_finger.sensor, &finger)?,
            finger,
            gripper: resolve_gripper(self.gripper.clone().unwrap_or_default()),
            joint: JointGeometry {
                actuators: joint.actuators.unwrap_or(defaults.joint.actuators),
                pitch_diameter_m: joint
                    .pitch_diameter_m
                    .unwrap_or(defaults.joint.pitch_diameter_m),
                max_bend_rad: joint.max_bend_rad.unwrap_or(defaults.joint.max_bend_rad),
            },
            workspace: JointWorkspace {
                max_bend_rad: joint
                    .workspace_max_bend_rad
                    .unwrap_or(defaults.workspace.max_bend_rad),
                axial_travel_m: joint
                    .axial_travel_m
                    .unwrap_or(defaults.workspace.axial_travel_m),
            },
            actuator: resolve_actuator(raw_actuator.clone()),
            estimator,
            joint_actuators: resolve_joint_actuators(
                &raw_actuator.joint,
                &resolve_actuator(raw_actuator.clone()),
                &estimator,
                joint.actuators.unwrap_or(defaults.joint.actuators),
            )?,
            chain: resolve_chain(self.chain.clone().unwrap_or_default())?,
        };
        resolved.validate()?;
        Ok(resolved)
    }
}

/// Parses and resolves in one step.
pub fn parse_calibration(text: &str) -> Result<ModelCalibration, CalibrationFileError> {
    CalibrationFile::from_toml_str(text)?.resolve()
}

fn resolve_finger(raw: RawFinger) -> Result<FingerCalibration, ModelError> {
    let d = FingerCalibration::default();
    let base = SegmentCalibration {
        r0_ohm: raw.r0_ohm.unwrap_or(d.segments[0].r0_ohm),
        lead_ohm: raw.lead_ohm.unwrap_or(d.segments[0].lead_ohm),
        gamma: raw.gamma.unwrap_or(d.segments[0].gamma),
        ..d.segments[0]
    };
    let segments = if raw.segment.is_empty() {
        vec![base; raw.segments.unwrap_or(d.segments.len())]
    } else {
        if let Some(count) = raw.segments.filter(|&c| c != raw.segment.len()) {
            return Err(ModelError::InvalidCalibration(format!(
                "finger.segments = {count} but {} [[finger.segment]] tables are given",
                raw.segment.len()
            )));
        }
        raw.segment
            .iter()
            .map(|s| SegmentCalibration {
                r0_ohm: s.r0_ohm.unwrap_or(base.r0_ohm),
                lead_ohm: s.lead_ohm.unwrap_or(base.lead_ohm),
                gamma: s.gamma.unwrap_or(base.gamma),
                free_bend_gain: s.free_bend_gain.unwrap_or(base.free_bend_gain),
                free_bend_quadratic_m: s
                    .free_bend_quadratic_m
                    .unwrap_or(base.free_bend_quadratic_m),
            })
            .collect()
    };
    Ok(FingerCalibration {
        length_m: raw.length_m.unwrap_or(d.length_m),
        constraint_thickness_m: raw
            .constraint_thickness_m
            .unwrap_or(d.constraint_thickness_m),
        centreline_offset_m: raw.centreline_offset_m.unwrap_or(d.centreline_offset_m),
        c10_pa: raw.c10_pa.unwrap_or(d.c10_pa),
        c01_pa: raw.c01_pa.unwrap_or(d.c01_pa),
        max_pressure_pa: raw.max_pressure_pa.unwrap_or(d.max_pressure_pa),
        axial_strain_per_pa: raw.axial_strain_per_pa.unwrap_or(d.axial_strain_per_pa),
        held_back_sigmas: raw.held_back_sigmas.unwrap_or(d.held_back_sigmas),
        resistance_noise_ohm: raw.resistance_noise_ohm.unwrap_or(d.resistance_noise_ohm),
        pressure_noise_pa: raw.pressure_noise_pa.unwrap_or(d.pressure_noise_pa),
        free_bending_error: raw.free_bending_error.unwrap_or(d.free_bending_error),
        segments,
    })
}

fn resolve_finger_sensors(
    raw: &[RawFingerSensors],
    finger: &FingerCalibration,
) -> Result<std::collections::BTreeMap<String, Vec<SegmentCalibration>>, ModelError> {
    let mut sensors = std::collections::BTreeMap::new();
    for entry in raw {
        let n = finger.segments.len();
        let pick = |what: &str, values: &Option<Vec<f64>>, i: usize, default: f64| match values {
            Some(v) if v.len() != n => Err(ModelError::InvalidCalibration(format!(
                "finger.sensor {}: {what} has {} values for {n} segments",
                entry.name,
                v.len()
            ))),
            Some(v) => Ok(v[i]),
            None => Ok(default),
        };
        let segments = (0..n)
            .map(|i| {
                let d = finger.segments[i];
                Ok(SegmentCalibration {
                    r0_ohm: pick("r0_ohm", &entry.r0_ohm, i, d.r0_ohm)?,
                    lead_ohm: pick("lead_ohm", &entry.lead_ohm, i, d.lead_ohm)?,
                    gamma: pick("gamma", &entry.gamma, i, d.gamma)?,
                    free_bend_gain: pick(
                        "free_bend_gain",
                        &entry.free_bend_gain,
                        i,
                        d.free_bend_gain,
                    )?,
                    free_bend_quadratic_m: pick(
                        "free_bend_quadratic_m",
                        &entry.free_bend_quadratic_m,
                        i,
                        d.free_bend_quadratic_m,
                    )?,
                })
            })
            .collect::<Result<Vec<_>, ModelError>>()?;
        if sensors.insert(entry.name.clone(), segments).is_some() {
            return Err(ModelError::InvalidCalibration(format!(
                "finger.sensor {} is listed twice",
                entry.name
            )));
        }
    }
    Ok(sensors)
}

fn resolve_gripper(raw: RawGripper) -> GripperGeometry {
    let d = GripperGeometry::default();
    GripperGeometry {
        palm_gap_m: raw.palm_gap_m.unwrap_or(d.palm_gap_m),
        inclination_rad: raw.inclination_rad.unwrap_or(d.inclination_rad),
        pad_thickness_m: raw.pad_thickness_m.unwrap_or(d.pad_thickness_m),
    }
}

fn resolve_actuator(raw: RawActuator) -> ActuatorCalibration {
    let d = ActuatorCalibration::default();
    ActuatorCalibration {
        short_edge_m: raw.short_edge_m.unwrap_or(d.short_edge_m),
        long_edge_m: raw.long_edge_m.unwrap_or(d.long_edge_m),
        rest_length_m: raw.rest_length_m.unwrap_or(d.rest_length_m),
        diameter_m: raw.diameter_m.unwrap_or(d.diameter_m),
        stiffness_n_per_mm: raw.stiffness_n_per_mm.unwrap_or(d.stiffness_n_per_mm),
        attenuation_per_deg: raw.attenuation_per_deg.unwrap_or(d.attenuation_per_deg),
        effective_area_m2: raw.effective_area_m2,
    }
}

fn resolve_estimator(raw: RawEstimator) -> EstimatorNoise {
    let d = EstimatorNoise::default();
    EstimatorNoise {
        range_noise_m: raw.range_noise_m.unwrap_or(d.range_noise_m),
        range_resolution_m: raw.range_resolution_m.unwrap_or(d.range_resolution_m),
        pressure_noise_pa: raw.pressure_noise_pa.unwrap_or(d.pressure_noise_pa),
        chord_acceleration_psd: raw
            .chord_acceleration_psd
            .unwrap_or(d.chord_acceleration_psd),
        mean_chord_acceleration_psd: raw
            .mean_chord_acceleration_psd
            .unwrap_or(d.mean_chord_acceleration_psd),
        mean_chord_quiet_psd: raw.mean_chord_quiet_psd.unwrap_or(d.mean_chord_quiet_psd),
        mean_chord_switch_rate_hz: raw
            .mean_chord_switch_rate_hz
            .unwrap_or(d.mean_chord_switch_rate_hz),
        pressure_acceleration_psd: raw
            .pressure_acceleration_psd
            .unwrap_or(d.pressure_acceleration_psd),

        pressure_rate_decay_s: raw.pressure_rate_decay_s.unwrap_or(d.pressure_rate_decay_s),
    }
}

fn resolve_joint_actuators(
    raw: &[RawJointActuators],
    shared: &ActuatorCalibration,
    noise: &EstimatorNoise,
    n: usize,
) -> Result<BTreeMap<String, Vec<ActuatorUnit>>, ModelError> {
    let mut joints = BTreeMap::new();
    for entry in raw {
        let length = |what: &str, len: Option<usize>| match len {
            Some(len) if len != n => Err(ModelError::InvalidCalibration(format!(
                "actuator.joint {}: {what} has {len} values for {n} actuators",
                entry.device
            ))),
            _ => Ok(()),
        };
        length(
            "stiffness_n_per_mm",
            entry.stiffness_n_per_mm.as_ref().map(Vec::len),
        )?;
        for (what, list) in [
            ("stiffness_std_fraction", &entry.stiffness_std_fraction),
            ("effective_area_m2", &entry.effective_area_m2),
            ("range_offset_m", &entry.range_offset_m),
            ("range_noise_m", &entry.range_noise_m),
            ("pressure_noise_pa", &entry.pressure_noise_pa),
        ] {
            length(what, list.as_ref().map(Vec::len))?;
        }
        let at = |list: &Option<Vec<f64>>, i: usize| list.as_ref().map(|v| v[i]);
        let units = (0..n)
            .map(|i| ActuatorUnit {
                actuator: ActuatorCalibration {
                    stiffness_n_per_mm: entry
                        .stiffness_n_per_mm
                        .as_ref()
                        .map_or(shared.stiffness_n_per_mm, |v| v[i]),
                    effective_area_m2: at(&entry.effective_area_m2, i).or(shared.effective_area_m2),
                    ..*shared
                },
                range_offset_m: at(&entry.range_offset_m, i).unwrap_or(0.0),
                noise: EstimatorNoise {
                    range_noise_m: at(&entry.range_noise_m, i).unwrap_or(noise.range_noise_m),
                    pressure_noise_pa: at(&entry.pressure_noise_pa, i)
                        .unwrap_or(noise.pressure_noise_pa),
                    ..*noise
                },
                stiffness_std_fraction: at(&entry.stiffness_std_fraction, i).unwrap_or(0.0),
            })
            .collect();
        if joints.insert(entry.device.clone(), units).is_some() {
            return Err(ModelError::InvalidCalibration(format!(
                "actuator.joint {} is listed twice",
                entry.device
            )));
        }
    }
    Ok(joints)
}

fn resolve_chain(raw: RawChain) -> Result<ChainGeometry, ModelError> {
    if raw.plate.is_empty() {
        let d = ChainGeometry::default();
        let thickness = raw
            .plate_thickness_m
            .unwrap_or(d.plate_offsets[0].translation.z);
        return Ok(ChainGeometry::uniform(
            raw.joints.unwrap_or(d.joint_count()),
            thickness,
        ));
    }
    if let Some(count) = raw.joints.filter(|&c| c != raw.plate.len()) {
        return Err(ModelError::InvalidCalibration(format!(
            "chain.joints = {count} but {} [[chain.plate]] tables are given",
            raw.plate.len()
        )));
    }
    Ok(ChainGeometry {
        plate_offsets: raw
            .plate
            .iter()
            .map(|p| {
                let [x, y, z] = p.translation_m;
                let [r, pi, ya] = p.rpy_rad;
                Isometry3::from_parts(
                    Translation3::new(x, y, z),
                    UnitQuaternion::from_euler_angles(r, pi, ya),
                )
            })
            .collect(),
    })
}
