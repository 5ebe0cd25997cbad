//! The fusion engine's configuration: which devices exist, how their streams
//! are named, and the timing rules of assembly, staleness and lag
//! compensation.
//!
//! TOML (or any serde format), every key optional, unknown keys rejected.
//! Parsed into the raw [`EngineConfig`], then validated against the model
//! calibration into a [`ResolvedEngineConfig`]. Times in the file are in the
//! unit their key names (`_ms`, `_s`); the resolved form holds nanoseconds.
//!
//! ```toml
//! site = "lab"
//! domain = "7"             # default: none (keys softmesh/<site>/...)
//! source = "fusion"
//! max_skew_ms = 4            # default: half the measured sample period
//! stale_after_ms = 300
//! max_stamp_lead_ms = 50
//! pressure_lag_s = 0.45
//!
//! [[joints]]
//! device = "j1"
//! actuators = ["a1", "a2", "a3", "a4"]
//!
//! [[grippers]]
//! device = "gripper"
//! fingers = ["finger_a", "finger_b"]
//!
//! [[chains]]
//! device = "arm"
//! joints = ["j1", "j2"]
//! ```

use std::collections::BTreeSet;

use crate::assembly::SkewLimit;
use crate::clock::StampBounds;
use crate::plausibility::{
    PlausibleRanges, DEFAULT_CHORD_RANGE_MM, DEFAULT_PRESSURE_RANGE_KPA,
    DEFAULT_RESISTANCE_RATIO_RANGE,
};

use serde::{Deserialize, Serialize};
use softmesh_schema::{keys, Mesh, SchemaError, SourceId};

use crate::model::ModelCalibration;

/// Default site: [`keys::DEFAULT_SITE`].
pub const DEFAULT_SITE: &str = keys::DEFAULT_SITE;
/// Default source id of every fused message.
pub const DEFAULT_SOURCE: &str = "fusion";
/// Default silence after which a stream or joint is stale [ms].
pub const DEFAULT_STALE_AFTER_MS: f64 = 300.0;
/// Default time constant of the joint pressure sensors [s].
pub const DEFAULT_PRESSURE_LAG_S: f64 = 0.45;
/// Default time constant of the low-pass on the pressure derivative [s].
pub const DEFAULT_PRESSURE_LAG_FILTER_S: f64 = 0.05;
/// Default time constant of the finger pressure sensors [s] (0: off).
pub const DEFAULT_FINGER_PRESSURE_LAG_S: f64 = 0.0;
/// Default history kept per fused output [s].
pub const DEFAULT_HISTORY_S: f64 = 10.0;
/// Default centreline points per finger segment.
pub const DEFAULT_CENTRELINE_POINTS_PER_SEGMENT: usize = 8;
/// Default most a stamp may lie beyond its source's progress [ms].
pub const DEFAULT_MAX_STAMP_LEAD_MS: f64 = 50.0;
/// Default least interval between Degraded re-emissions of a stale joint [ms].
pub const DEFAULT_DEGRADED_REPEAT_MS: f64 = 100.0;
/// Default finger names of a gripper.
pub const DEFAULT_FINGERS: [&str; 2] = ["finger_a", "finger_b"];

/// Longest `history_s` accepted [s].
pub const MAX_HISTORY_S: f64 = 3600.0;
/// Most devices of each kind (a fusion process carrying 1000 joints is
/// benchmarked by `softmesh bench`).
pub const MAX_DEVICES: usize = 1024;

const NS_PER_MS: f64 = 1e6;
const NS_PER_S: f64 = 1e9;

/// Why an engine configuration was refused.
#[derive(Debug, thiserror::Error)]
pub enum EngineConfigError {
    /// Not TOML, an unknown key, or a value of the wrong type.
    #[error("engine configuration is not valid TOML: {0}")]
    Syntax(#[from] toml::de::Error),
    /// A name is not a valid key segment or source id.
    #[error("engine configuration: {0}")]
    Name(#[from] SchemaError),
    /// Two devices share a name.
    #[error("engine configuration: device name {0:?} is used twice")]
    DuplicateDevice(String),
    /// A device lists the same sensor twice.
    #[error("engine configuration: device {device:?} lists sensor {sensor:?} twice")]
    DuplicateSensor { device: String, sensor: String },
    /// A joint's actuator list does not match the calibration.
    #[error(
        "engine configuration: joint {device:?} has {got} actuators; it needs 3 to 16 and \
         exactly as many as the calibration's joint.actuators = {expected}"
    )]
    ActuatorCount {
        device: String,
        expected: usize,
        got: usize,
    },
    /// A gripper does not have exactly two fingers.
    #[error("engine configuration: gripper {device:?} has {got} fingers; exactly 2 are supported")]
    FingerCount { device: String, got: usize },
    /// A chain names a joint that is not configured.
    #[error(
        "engine configuration: chain {chain:?} names joint {joint:?}, which is not configured"
    )]
    UnknownChainJoint { chain: String, joint: String },
    /// A chain's joint count does not match the calibration's chain geometry.
    #[error(
        "engine configuration: chain {chain:?} has {got} joints but the calibration's chain \
         has {expected} plate offsets"
    )]
    ChainLength {
        chain: String,
        expected: usize,
        got: usize,
    },
    /// A number is outside its range.
    #[error("engine configuration: {key} = {value} is out of range: {rule}")]
    Range {
        key: &'static str,
        value: f64,
        rule: &'static str,
    },
    /// Too many devices of one kind.
    #[error("engine configuration: {got} {what} configured, at most {max} supported")]
    TooMany {
        what: &'static str,
        max: usize,
        got: usize,
    },
}

/// The configuration as written: every key optional (defaults documented
/// on each field).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EngineConfig {
    /// Site segment of every key. Default `"lab"`.
    pub site: Option<String>,
    /// Domain of the mesh (like `ROS_DOMAIN_ID`): with one, every key is
    /// `softmesh.<domain>/<site>/...` (see [`softmesh_schema::mesh`]).
    /// Default: none. (The fusion process falls back to `$SOFTMESH_DOMAIN`.)
    pub domain: Option<String>,
    /// Source id stamped on every fused message. Default `"fusion"`.
    pub source: Option<String>,
    /// Joints. Default: none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub joints: Vec<RawJointDevice>,
    /// Grippers. Default: none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub grippers: Vec<RawGripperDevice>,
    /// Chains of stacked joints. Default: none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub chains: Vec<RawChainDevice>,
    /// Largest newest−oldest timestamp spread of the samples fused together
    /// (a joint's actuator set; the two fingers of a gripper read by two
    /// boards) [ms]. Default: half the streams' measured sample period (5 ms
    /// until measured), so that no set mixes two cycles.
    pub max_skew_ms: Option<f64>,
    /// A stream (or a joint) with no sample (or no fused update) for this
    /// long is stale [ms]. Default 300.
    pub stale_after_ms: Option<f64>,
    /// First-order time constant τ of the joint pressure sensors [s]; 0
    /// disables the lag compensation. Default 0.45.
    pub pressure_lag_s: Option<f64>,
    /// Time constant of the low-pass on the pressure derivative [s], for
    /// fingers, and for joints with `joint_estimator = "derivative"`.
    /// Default 0.05.
    pub pressure_lag_filter_s: Option<f64>,
    /// How each joint actuator's chord and pressure are estimated:
    /// `"kalman"` (default; a causal Kalman filter with the pressure lag as
    /// a state and the calibration's noise levels, which also gives the
    /// published standard deviations) or `"derivative"` (sample by sample,
    /// p̂ = y + τ·ẏ with a low-passed derivative; no uncertainty).
    pub joint_estimator: Option<JointEstimatorKind>,
    /// First-order time constant of the finger pressure sensors [s].
    /// Default 0 (no compensation).
    pub finger_pressure_lag_s: Option<f64>,
    /// History kept per fused output, relative to its newest entry [s].
    /// Default 10.
    pub history_s: Option<f64>,
    /// Centreline points per finger segment in a `FingerShape`. Default 8.
    pub centreline_points_per_segment: Option<usize>,
    /// Least interval between Degraded re-emissions of a degraded device's
    /// last outputs [ms]. Default 100.
    pub degraded_repeat_ms: Option<f64>,
    /// Most a sample's stamp may lie beyond its source's newest stamp plus
    /// the host time since that one arrived [ms]: a stamp further ahead is
    /// refused (counted `ahead`) and moves no clock. (Stamps further than
    /// `stale_after_ms` behind their source's newest are refused as `late`.)
    /// Default 50.
    pub max_stamp_lead_ms: Option<f64>,
    /// Physical range of a pressure relative to ambient, `[low, high]`
    /// [kPa]; a sample outside it is refused. Default [-101.325, 1000].
    pub pressure_range_kpa: Option<[f64; 2]>,
    /// Physical range of a laser chord (range + offset), `[low, high]`
    /// [mm]; a sample outside it is refused. Default [0, 500].
    pub chord_range_mm: Option<[f64; 2]>,
    /// Range of a finger segment's R/R0, `[low, high]`; outside it the
    /// sensor is shorted or open and the sample is refused. Default [0.5, 5].
    pub resistance_ratio_range: Option<[f64; 2]>,
}

/// `[[joints]]`: one origami joint.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawJointDevice {
    /// Device segment of the joint's keys, e.g. `"j1"`. Required.
    pub device: String,
    /// Sensor names in actuator order ψ_1..ψ_n. Default `a1..an` with n the
    /// calibration's `joint.actuators`.
    pub actuators: Option<Vec<String>>,
}

/// `[[grippers]]`: one two-finger gripper.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGripperDevice {
    /// Device segment of the gripper's keys, e.g. `"gripper"`. Required.
    pub device: String,
    /// Sensor names of fingers a and b. Default `["finger_a", "finger_b"]`.
    pub fingers: Option<Vec<String>>,
}

/// `[[chains]]`: joints stacked base to tip.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawChainDevice {
    /// Device segment of the chain's keys, e.g. `"arm"`. Required.
    pub device: String,
    /// Configured joint devices, base to tip. Required.
    pub joints: Vec<String>,
}

/// A validated joint.
#[derive(Debug, Clone, PartialEq)]
pub struct JointDevice {
    pub device: String,
    /// Sensor names in actuator order.
    pub actuators: Vec<String>,
}

/// A validated gripper.
#[derive(Debug, Clone, PartialEq)]
pub struct GripperDevice {
    pub device: String,
    /// Sensor names of fingers a and b.
    pub fingers: [String; 2],
}

impl GripperDevice {
    /// Device name of one finger's outputs: `<gripper>.<finger>`.
    pub fn finger_device(&self, finger: usize) -> String {
        finger_device(&self.device, &self.fingers[finger])
    }
}

/// Device name of a finger's shape and contact outputs: `<gripper>.<finger>`.
pub fn finger_device(gripper: &str, finger: &str) -> String {
    format!("{gripper}.{finger}")
}

/// A validated chain.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainDevice {
    pub device: String,
    /// Joint devices, base to tip.
    pub joints: Vec<String>,
    /// Its own plate offsets, one per joint (a chain assembled from its
    /// joints' descriptions); `None`: the calibration's chain geometry
    /// (a configured chain).
    pub geometry: Option<crate::model::ChainGeometry>,
}

/// The configuration with every default filled in and every rule checked.
/// How a joint's actuator readings are estimated (`joint_estimator`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointEstimatorKind {
    /// [`crate::joint_estimator`]: Kalman filters of chords and pressures.
    #[default]
    Kalman,
    /// [`crate::lag`]: unfiltered chords, derivative lag compensation.
    Derivative,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ResolvedEngineConfig {
    /// The mesh (site and domain) every fused key is scoped by.
    pub mesh: Mesh,
    pub source: SourceId,
    pub joints: Vec<JointDevice>,
    pub grippers: Vec<GripperDevice>,
    pub chains: Vec<ChainDevice>,
    pub max_skew: SkewLimit,
    pub stale_after_ns: u64,
    pub pressure_lag_s: f64,
    pub pressure_lag_filter_s: f64,
    pub joint_estimator: JointEstimatorKind,
    pub finger_pressure_lag_s: f64,
    pub history_ns: u64,
    pub centreline_points_per_segment: usize,
    pub degraded_repeat_ns: u64,
    /// How far a stamp may stray from its source's clock
    /// ([`crate::clock`]); the lag bound is `stale_after_ns`.
    pub stamp_bounds: StampBounds,
    pub plausible: PlausibleRanges,
}

impl EngineConfig {
    /// Parses TOML text, rejecting unknown keys.
    pub fn from_toml_str(text: &str) -> Result<Self, EngineConfigError> {
        Ok(toml::from_str(text)?)
    }

    /// Fills defaults and checks every rule against the calibration.
    pub fn resolve(
        &self,
        calibration: &ModelCalibration,
    ) -> Result<ResolvedEngineConfig, EngineConfigError> {
        let site = self.site.as_deref().unwrap_or(DEFAULT_SITE);
        let mesh = Mesh::new(site, self.domain.as_deref())?;
        let source = SourceId::new(self.source.as_deref().unwrap_or(DEFAULT_SOURCE))?;
        let joints = resolve_joints(&self.joints, calibration.joint.actuators)?;
        let grippers = resolve_grippers(&self.grippers)?;
        let chains = resolve_chains(&self.chains, &joints, calibration.chain.joint_count())?;
        check_unique_devices(&joints, &grippers, &chains)?;
        Ok(ResolvedEngineConfig {
            mesh,
            source,
            joints,
            grippers,
            chains,
            max_skew: match self.max_skew_ms {
                None => SkewLimit::HalfPeriod,
                Some(ms) => SkewLimit::Fixed(duration_ns("max_skew_ms", Some(ms), 0.0, NS_PER_MS)?),
            },
            stale_after_ns: positive_ns(
                "stale_after_ms",
                self.stale_after_ms,
                DEFAULT_STALE_AFTER_MS,
                NS_PER_MS,
            )?,
            pressure_lag_s: seconds(
                "pressure_lag_s",
                self.pressure_lag_s,
                DEFAULT_PRESSURE_LAG_S,
            )?,
            pressure_lag_filter_s: seconds(
                "pressure_lag_filter_s",
                self.pressure_lag_filter_s,
                DEFAULT_PRESSURE_LAG_FILTER_S,
            )?,
            joint_estimator: self.joint_estimator.unwrap_or_default(),
            finger_pressure_lag_s: seconds(
                "finger_pressure_lag_s",
                self.finger_pressure_lag_s,
                DEFAULT_FINGER_PRESSURE_LAG_S,
            )?,
            history_ns: positive_ns("history_s", self.history_s, DEFAULT_HISTORY_S, NS_PER_S)?,
            centreline_points_per_segment: centreline_points(self.centreline_points_per_segment)?,
            degraded_repeat_ns: duration_ns(
                "degraded_repeat_ms",
                self.degraded_repeat_ms,
                DEFAULT_DEGRADED_REPEAT_MS,
                NS_PER_MS,
            )?,
            stamp_bounds: StampBounds {
                max_lead_ns: duration_ns(
                    "max_stamp_lead_ms",
                    self.max_stamp_lead_ms,
                    DEFAULT_MAX_STAMP_LEAD_MS,
                    NS_PER_MS,
                )?,
                max_lag_ns: positive_ns(
                    "stale_after_ms",
                    self.stale_after_ms,
                    DEFAULT_STALE_AFTER_MS,
                    NS_PER_MS,
                )?,
            },
            plausible: PlausibleRanges {
                pressure_pa: range(
                    "pressure_range_kpa",
                    self.pressure_range_kpa,
                    DEFAULT_PRESSURE_RANGE_KPA,
                    1e3,
                )?,
                chord_m: range(
                    "chord_range_mm",
                    self.chord_range_mm,
                    DEFAULT_CHORD_RANGE_MM,
                    1e-3,
                )?,
                resistance_ratio: range(
                    "resistance_ratio_range",
                    self.resistance_ratio_range,
                    DEFAULT_RESISTANCE_RATIO_RANGE,
                    1.0,
                )?,
            },
        })
    }
}

/// Parses and resolves in one step.
pub fn parse_engine_config(
    text: &str,
    calibration: &ModelCalibration,
) -> Result<ResolvedEngineConfig, EngineConfigError> {
    EngineConfig::from_toml_str(text)?.resolve(calibration)
}

fn check_count(what: &'static str, got: usize) -> Result<(), EngineConfigError> {
    if got > MAX_DEVICES {
        Err(EngineConfigError::TooMany {
            what,
            max: MAX_DEVICES,
            got,
        })
    } else {
        Ok(())
    }
}

fn check_sensors(device: &str, sensors: &[String]) -> Result<(), EngineConfigError> {
    let mut seen = BTreeSet::new();
    for sensor in sensors {
        keys::validate_segment("sensor", sensor)?;
        if !seen.insert(sensor.as_str()) {
            return Err(EngineConfigError::DuplicateSensor {
                device: device.to_owned(),
                sensor: sensor.clone(),
            });
        }
    }
    Ok(())
}

fn resolve_joints(
    raw: &[RawJointDevice],
    calibrated_actuators: usize,
) -> Result<Vec<JointDevice>, EngineConfigError> {
    check_count("joints", raw.len())?;
    raw.iter()
        .map(|joint| {
            keys::validate_segment("device", &joint.device)?;
            let actuators = joint.actuators.clone().unwrap_or_else(|| {
                (1..=calibrated_actuators)
                    .map(|i| format!("a{i}"))
                    .collect()
            });
            let n = actuators.len();
            if !(3..=16).contains(&n) || n != calibrated_actuators {
                return Err(EngineConfigError::ActuatorCount {
                    device: joint.device.clone(),
                    expected: calibrated_actuators,
                    got: n,
                });
            }
            check_sensors(&joint.device, &actuators)?;
            Ok(JointDevice {
                device: joint.device.clone(),
                actuators,
            })
        })
        .collect()
}

fn resolve_grippers(raw: &[RawGripperDevice]) -> Result<Vec<GripperDevice>, EngineConfigError> {
    check_count("grippers", raw.len())?;
    raw.iter()
        .map(|gripper| {
            keys::validate_segment("device", &gripper.device)?;
            let fingers = gripper
                .fingers
                .clone()
                .unwrap_or_else(|| DEFAULT_FINGERS.map(String::from).to_vec());
            check_sensors(&gripper.device, &fingers)?;
            let fingers: [String; 2] =
                fingers
                    .try_into()
                    .map_err(|f: Vec<String>| EngineConfigError::FingerCount {
                        device: gripper.device.clone(),
                        got: f.len(),
                    })?;
            for finger in &fingers {
                keys::validate_segment("device", &finger_device(&gripper.device, finger))?;
            }
            Ok(GripperDevice {
                device: gripper.device.clone(),
                fingers,
            })
        })
        .collect()
}

fn resolve_chains(
    raw: &[RawChainDevice],
    joints: &[JointDevice],
    calibrated_joints: usize,
) -> Result<Vec<ChainDevice>, EngineConfigError> {
    check_count("chains", raw.len())?;
    raw.iter()
        .map(|chain| {
            keys::validate_segment("device", &chain.device)?;
            if let Some(missing) = chain
                .joints
                .iter()
                .find(|j| !joints.iter().any(|d| &d.device == *j))
            {
                return Err(EngineConfigError::UnknownChainJoint {
                    chain: chain.device.clone(),
                    joint: missing.clone(),
                });
            }
            if chain.joints.len() != calibrated_joints {
                return Err(EngineConfigError::ChainLength {
                    chain: chain.device.clone(),
                    expected: calibrated_joints,
                    got: chain.joints.len(),
                });
            }
            Ok(ChainDevice {
                device: chain.device.clone(),
                joints: chain.joints.clone(),
                geometry: None,
            })
        })
        .collect()
}

/// Every output device name (joints, grippers, fingers, chains) is unique.
pub(crate) fn check_unique_devices(
    joints: &[JointDevice],
    grippers: &[GripperDevice],
    chains: &[ChainDevice],
) -> Result<(), EngineConfigError> {
    let fingers = grippers
        .iter()
        .flat_map(|g| (0..2).map(move |i| g.finger_device(i)));
    let names = joints
        .iter()
        .map(|j| j.device.clone())
        .chain(grippers.iter().map(|g| g.device.clone()))
        .chain(fingers)
        .chain(chains.iter().map(|c| c.device.clone()));
    let mut seen = BTreeSet::new();
    for name in names {
        if !seen.insert(name.clone()) {
            return Err(EngineConfigError::DuplicateDevice(name));
        }
    }
    Ok(())
}

/// A `[low, high]` range, finite with low < high, scaled to SI units.
fn range(
    key: &'static str,
    value: Option<[f64; 2]>,
    default: [f64; 2],
    to_si: f64,
) -> Result<[f64; 2], EngineConfigError> {
    let [lo, hi] = value.unwrap_or(default);
    for v in [lo, hi] {
        if !v.is_finite() {
            return Err(EngineConfigError::Range {
                key,
                value: v,
                rule: "must be finite",
            });
        }
    }
    if lo >= hi {
        return Err(EngineConfigError::Range {
            key,
            value: hi,
            rule: "must be [low, high] with low < high",
        });
    }
    Ok([lo * to_si, hi * to_si])
}

fn non_negative(key: &'static str, value: f64) -> Result<f64, EngineConfigError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(EngineConfigError::Range {
            key,
            value,
            rule: "must be a finite number ≥ 0",
        })
    }
}

fn seconds(key: &'static str, value: Option<f64>, default: f64) -> Result<f64, EngineConfigError> {
    let value = non_negative(key, value.unwrap_or(default))?;
    if value > MAX_HISTORY_S {
        return Err(EngineConfigError::Range {
            key,
            value,
            rule: "must be at most 3600 s",
        });
    }
    Ok(value)
}

fn duration_ns(
    key: &'static str,
    value: Option<f64>,
    default: f64,
    ns_per_unit: f64,
) -> Result<u64, EngineConfigError> {
    let value = non_negative(key, value.unwrap_or(default))?;
    let ns = value * ns_per_unit;
    if ns > MAX_HISTORY_S * NS_PER_S {
        return Err(EngineConfigError::Range {
            key,
            value,
            rule: "must be at most one hour",
        });
    }
    Ok(ns.round() as u64)
}

fn positive_ns(
    key: &'static str,
    value: Option<f64>,
    default: f64,
    ns_per_unit: f64,
) -> Result<u64, EngineConfigError> {
    let ns = duration_ns(key, value, default, ns_per_unit)?;
    if ns == 0 {
        return Err(EngineConfigError::Range {
            key,
            value: value.unwrap_or(default),
            rule: "must be positive",
        });
    }
    Ok(ns)
}

fn centreline_points(value: Option<usize>) -> Result<usize, EngineConfigError> {
    let points = value.unwrap_or(DEFAULT_CENTRELINE_POINTS_PER_SEGMENT);
    // 16 segments × 15 points + the base stays within the schema's 256.
    if (1..=15).contains(&points) {
        Ok(points)
    } else {
        Err(EngineConfigError::Range {
            key: "centreline_points_per_segment",
            value: points as f64,
            rule: "must be 1 to 15 (a FingerShape holds at most 256 points)",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn resolve(text: &str) -> Result<ResolvedEngineConfig, EngineConfigError> {
        parse_engine_config(text, &ModelCalibration::default())
    }

    #[test]
    fn empty_config_takes_every_default() {
        let c = resolve("").unwrap();
        assert_eq!(c.mesh, Mesh::default());
        assert_eq!(c.source.as_str(), "fusion");
        assert_eq!(c.max_skew, SkewLimit::HalfPeriod);
        assert_eq!(c.stale_after_ns, 300_000_000);
        assert_eq!(c.pressure_lag_s, 0.45);
        assert_eq!(c.pressure_lag_filter_s, 0.05);
        assert_eq!(c.finger_pressure_lag_s, 0.0);
        assert_eq!(c.history_ns, 10_000_000_000);
        assert_eq!(c.centreline_points_per_segment, 8);
        assert_eq!(c.degraded_repeat_ns, 100_000_000);
        assert!(c.joints.is_empty() && c.grippers.is_empty() && c.chains.is_empty());
    }

    #[test]
    fn device_lists_resolve_with_default_sensor_names() {
        let c = resolve(
            "[[joints]]\ndevice = \"j1\"\n[[joints]]\ndevice = \"j2\"\n\
             [[grippers]]\ndevice = \"gripper\"\n\
             [[chains]]\ndevice = \"arm\"\njoints = [\"j1\", \"j2\"]\n",
        )
        .unwrap();
        assert_eq!(c.joints[0].actuators, ["a1", "a2", "a3", "a4"]);
        assert_eq!(c.grippers[0].fingers, ["finger_a", "finger_b"]);
        assert_eq!(c.grippers[0].finger_device(1), "gripper.finger_b");
        assert_eq!(c.chains[0].joints, ["j1", "j2"]);
    }

    #[test]
    fn plausible_ranges_default_and_are_checked() {
        let c = resolve("").unwrap();
        assert_eq!(c.plausible, PlausibleRanges::default());
        assert_eq!(c.plausible.pressure_pa, [-101_325.0, 1_000_000.0]);
        let c = resolve("chord_range_mm = [20, 80]").unwrap();
        assert_eq!(c.plausible.chord_m, [0.02, 0.08]);
        for bad in [
            "pressure_range_kpa = [10, 5]",
            "chord_range_mm = [1, 1]",
            "resistance_ratio_range = [0.5, inf]",
        ] {
            let err = resolve(bad).unwrap_err().to_string();
            assert!(err.contains(bad.split(' ').next().unwrap()), "{bad}: {err}");
        }
    }

    #[test]
    fn unknown_keys_are_rejected() {
        assert!(matches!(
            resolve("max_skew = 3"),
            Err(EngineConfigError::Syntax(_))
        ));
        assert!(matches!(
            resolve("[[joints]]\ndevice = \"j1\"\nsensors = []"),
            Err(EngineConfigError::Syntax(_))
        ));
    }

    #[test]
    fn duplicate_devices_are_rejected_across_kinds() {
        let err =
            resolve("[[joints]]\ndevice = \"x\"\n[[grippers]]\ndevice = \"x\"\n").unwrap_err();
        assert!(matches!(err, EngineConfigError::DuplicateDevice(ref d) if d == "x"));
        let err = resolve("[[joints]]\ndevice = \"g.finger_a\"\n[[grippers]]\ndevice = \"g\"\n")
            .unwrap_err();
        assert!(matches!(err, EngineConfigError::DuplicateDevice(_)));
    }

    #[test]
    fn actuator_count_must_match_calibration() {
        let err = resolve("[[joints]]\ndevice = \"j1\"\nactuators = [\"a\", \"b\", \"c\"]\n")
            .unwrap_err();
        assert!(matches!(
            err,
            EngineConfigError::ActuatorCount {
                expected: 4,
                got: 3,
                ..
            }
        ));
        let err =
            resolve("[[joints]]\ndevice = \"j1\"\nactuators = [\"a\", \"a\", \"c\", \"d\"]\n")
                .unwrap_err();
        assert!(matches!(err, EngineConfigError::DuplicateSensor { .. }));
    }

    #[test]
    fn chain_joints_must_exist_and_match_calibration() {
        let err = resolve("[[joints]]\ndevice = \"j1\"\n[[chains]]\ndevice = \"arm\"\njoints = [\"j1\", \"j9\"]\n")
            .unwrap_err();
        assert!(matches!(err, EngineConfigError::UnknownChainJoint { .. }));
        let err = resolve(
            "[[joints]]\ndevice = \"j1\"\n[[chains]]\ndevice = \"arm\"\njoints = [\"j1\"]\n",
        )
        .unwrap_err();
        assert!(matches!(
            err,
            EngineConfigError::ChainLength {
                expected: 2,
                got: 1,
                ..
            }
        ));
    }

    #[test]
    fn bad_names_and_numbers_are_rejected() {
        assert!(matches!(
            resolve("site = \"a/b\""),
            Err(EngineConfigError::Name(_))
        ));
        assert!(matches!(
            resolve("domain = \"a b\""),
            Err(EngineConfigError::Name(_))
        ));
        assert_eq!(
            resolve("site = \"s\"\ndomain = \"7\"").unwrap().mesh,
            Mesh::new("s", Some("7")).unwrap()
        );
        assert!(matches!(
            resolve("[[grippers]]\ndevice = \"g\"\nfingers = [\"a\"]\n"),
            Err(EngineConfigError::FingerCount { got: 1, .. })
        ));
        assert!(matches!(
            resolve("max_skew_ms = -1"),
            Err(EngineConfigError::Range { .. })
        ));
        assert!(matches!(
            resolve("stale_after_ms = 0"),
            Err(EngineConfigError::Range { .. })
        ));
        assert!(matches!(
            resolve("centreline_points_per_segment = 0"),
            Err(EngineConfigError::Range { .. })
        ));
    }
}
