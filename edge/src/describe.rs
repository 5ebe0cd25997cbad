//! What the agent says about each device it serves
//! ([`softmesh_schema::DeviceDescription`]): its kind and sensors from its
//! source, its geometry and place in a chain from the simulator's scenario
//! and the config's `[[device]]` tables (these win), else the MODELS.md
//! defaults.

use std::collections::BTreeMap;

use serde::Deserialize;
use softmesh_codec::source::SourceInfo;
use softmesh_schema::{
    keys, DescribedKind, DeviceDescription, GripperGeometry, JointGeometry, SchemaError, SourceId,
    Stamp, Validate,
};
use softmesh_sim::scenario::Scenario;

/// Pitch-circle diameter of a joint no scenario or table describes: √2 ·
/// 41 mm (MODELS.md, the calibration's default) [m].
pub const DEFAULT_PITCH_DIAMETER_M: f64 = std::f64::consts::SQRT_2 * 0.041;
/// Plate offset of a joint no scenario or table describes [m].
pub const DEFAULT_PLATE_OFFSET_M: f64 = 0.010;
/// Sensing segments of a finger no scenario or table describes.
pub const DEFAULT_FINGER_SEGMENTS: u8 = 3;

/// `[[device]]`: what the config says about one device; every key but
/// `device` optional, a key given wins over the scenario's.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeviceProfile {
    /// The device segment (required).
    pub device: String,
    /// For a joint: the joint it stands on (e.g. `parent = "j1"`).
    pub parent: Option<String>,
    /// For a joint with no parent: the name of the chain it is the base
    /// of. Default `<device>-chain` (the simulator's: its manipulator's
    /// device, `arm`).
    pub chain: Option<String>,
    /// For a joint: the actuators' pitch-circle diameter [mm].
    pub pitch_diameter_mm: Option<f64>,
    /// For a joint: its top plate's thickness to the next joint [mm].
    pub plate_offset_mm: Option<f64>,
    /// For a gripper: sensing segments per finger.
    pub finger_segments: Option<u8>,
}

impl DeviceProfile {
    fn named(device: &str) -> Self {
        Self {
            device: device.to_owned(),
            ..Self::default()
        }
    }

    /// `other`'s keys where given, this one's elsewhere.
    fn overridden_by(self, other: &DeviceProfile) -> Self {
        Self {
            device: self.device,
            parent: other.parent.clone().or(self.parent),
            chain: other.chain.clone().or(self.chain),
            pitch_diameter_mm: other.pitch_diameter_mm.or(self.pitch_diameter_mm),
            plate_offset_mm: other.plate_offset_mm.or(self.plate_offset_mm),
            finger_segments: other.finger_segments.or(self.finger_segments),
        }
    }
}

/// Why the devices could not be described.
#[derive(Debug, thiserror::Error)]
pub enum DescribeError {
    /// A `[[device]]` table names a device no source serves.
    #[error("[[device]] {0:?}: no source serves this device")]
    Unserved(String),
    /// Two `[[device]]` tables name one device.
    #[error("[[device]] {0:?} is given twice")]
    Twice(String),
    /// A device is both a joint and a gripper, or has a sensor count its
    /// kind cannot have.
    #[error("device {device:?}: {reason}")]
    Shape { device: String, reason: String },
    /// The description breaks a schema rule (a parent that is no valid
    /// name, a diameter out of range, ...).
    #[error("device {device:?}: {source}")]
    Invalid {
        device: String,
        #[source]
        source: SchemaError,
    },
}

/// What a scenario says about its devices: each joint's pitch circle,
/// the manipulator's plate offset, each joint's parent (the one before it,
/// base to tip), the base joint's chain (the manipulator's device), the
/// gripper's finger segments.
pub fn scenario_profiles(scenario: &Scenario) -> Vec<DeviceProfile> {
    let mut profiles = Vec::new();
    if let Some(arm) = &scenario.manipulator {
        let mut parent: Option<&str> = None;
        for joint in &arm.joints {
            profiles.push(DeviceProfile {
                parent: parent.map(str::to_owned),
                chain: parent.is_none().then(|| arm.device.clone()),
                pitch_diameter_mm: Some(joint.pitch_diameter_m * 1e3),
                plate_offset_mm: Some(arm.plate_offset_m * 1e3),
                ..DeviceProfile::named(&joint.device)
            });
            parent = Some(&joint.device);
        }
    }
    if let Some(gripper) = &scenario.gripper {
        profiles.push(DeviceProfile {
            finger_segments: u8::try_from(gripper.finger.segments).ok(),
            ..DeviceProfile::named(&gripper.device)
        });
    }
    profiles
}

/// Every device the sources serve, described: kind and sensors (in the
/// source's order) from the sources, the rest from `scenario` profiles
/// overridden by `tables`, else the defaults. `node` is the stamp's
/// source, `now_ns` its time.
pub fn describe_devices(
    infos: &[SourceInfo],
    scenario: &[DeviceProfile],
    tables: &[DeviceProfile],
    node: &str,
    now_ns: u64,
) -> Result<Vec<DeviceDescription>, DescribeError> {
    let mut sensors: BTreeMap<&str, (Vec<String>, Vec<String>)> = BTreeMap::new();
    for info in infos {
        for (device, sensor) in &info.actuator_streams {
            sensors.entry(device).or_default().0.push(sensor.clone());
        }
        for (device, sensor) in &info.finger_streams {
            sensors.entry(device).or_default().1.push(sensor.clone());
        }
    }
    let mut given: BTreeMap<&str, &DeviceProfile> = BTreeMap::new();
    for table in tables {
        if !sensors.contains_key(table.device.as_str()) {
            return Err(DescribeError::Unserved(table.device.clone()));
        }
        if given.insert(&table.device, table).is_some() {
            return Err(DescribeError::Twice(table.device.clone()));
        }
    }
    let source =
        SourceId::new(&keys::to_segment(node)).map_err(|source| DescribeError::Invalid {
            device: String::new(),
            source,
        })?;
    sensors
        .into_iter()
        .map(|(device, (actuators, fingers))| {
            let mut profile = scenario
                .iter()
                .find(|p| p.device == device)
                .cloned()
                .unwrap_or_else(|| DeviceProfile::named(device));
            if let Some(table) = given.get(device) {
                profile = profile.overridden_by(table);
            }
            let stamp = Stamp::new(source.clone(), now_ns, 1);
            let description = describe(stamp, device, actuators, fingers, &profile)?;
            description
                .validate()
                .map_err(|source| DescribeError::Invalid {
                    device: device.to_owned(),
                    source,
                })?;
            Ok(description)
        })
        .collect()
}

fn describe(
    stamp: Stamp,
    device: &str,
    actuators: Vec<String>,
    fingers: Vec<String>,
    profile: &DeviceProfile,
) -> Result<DeviceDescription, DescribeError> {
    let shape = |reason: &str| DescribeError::Shape {
        device: device.to_owned(),
        reason: reason.to_owned(),
    };
    match (actuators.is_empty(), fingers.is_empty()) {
        (false, true) => Ok(DeviceDescription {
            stamp,
            device: device.to_owned(),
            kind: DescribedKind::Joint,
            sensors: actuators,
            joint: Some(JointGeometry {
                pitch_diameter_m: profile
                    .pitch_diameter_mm
                    .map_or(DEFAULT_PITCH_DIAMETER_M, |mm| mm * 1e-3),
                plate_offset_m: profile
                    .plate_offset_mm
                    .map_or(DEFAULT_PLATE_OFFSET_M, |mm| mm * 1e-3),
                parent: profile.parent.clone(),
                chain: profile.chain.clone(),
            }),
            gripper: None,
        }),
        (true, false) => {
            if profile.parent.is_some() || profile.chain.is_some() {
                return Err(shape("a gripper has no parent or chain"));
            }
            Ok(DeviceDescription {
                stamp,
                device: device.to_owned(),
                kind: DescribedKind::Gripper,
                sensors: fingers,
                joint: None,
                gripper: Some(GripperGeometry {
                    finger_segments: profile.finger_segments.unwrap_or(DEFAULT_FINGER_SEGMENTS),
                }),
            })
        }
        _ => Err(shape("it has both actuator and finger streams")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info(actuators: &[(&str, &str)], fingers: &[(&str, &str)]) -> SourceInfo {
        let pairs = |list: &[(&str, &str)]| {
            list.iter()
                .map(|(d, s)| ((*d).to_owned(), (*s).to_owned()))
                .collect()
        };
        SourceInfo {
            name: "test".into(),
            actuator_streams: pairs(actuators),
            finger_streams: pairs(fingers),
        }
    }

    fn joint_streams(device: &str) -> Vec<(&str, &str)> {
        ["a1", "a2", "a3", "a4"].map(|s| (device, s)).to_vec()
    }

    #[test]
    fn the_demo_scenario_describes_a_chain_of_two_joints_and_a_gripper() {
        let scenario = softmesh_sim::presets::preset("demo").unwrap();
        let robot =
            softmesh_sim::SimRobot::new(scenario.clone(), softmesh_sim::SimOptions { start_ns: 1 })
                .unwrap();
        let described = describe_devices(
            &[robot.info()],
            &scenario_profiles(&scenario),
            &[],
            "edge",
            5,
        )
        .unwrap();
        let by_name: BTreeMap<&str, &DeviceDescription> =
            described.iter().map(|d| (d.device.as_str(), d)).collect();
        assert_eq!(
            by_name.keys().copied().collect::<Vec<_>>(),
            ["gripper", "j1", "j2"]
        );
        let j1 = by_name["j1"].joint.as_ref().unwrap();
        assert_eq!(
            (j1.parent.as_deref(), j1.chain.as_deref()),
            (None, Some("arm"))
        );
        assert_eq!(by_name["j2"].parent(), Some("j1"));
        assert_eq!(by_name["j2"].sensors, ["a1", "a2", "a3", "a4"]);
        assert_eq!(by_name["gripper"].kind, DescribedKind::Gripper);
        assert_eq!(by_name["gripper"].sensors, ["finger_a", "finger_b"]);
        assert_eq!(by_name["gripper"].stamp.timestamp_ns, 5);
    }

    #[test]
    fn a_device_table_wins_over_the_scenario_and_the_defaults_fill_the_rest() {
        let scenario = [DeviceProfile {
            parent: None,
            chain: Some("arm".into()),
            plate_offset_mm: Some(12.0),
            ..DeviceProfile::named("j3")
        }];
        let tables = [DeviceProfile {
            parent: Some("j2".into()),
            ..DeviceProfile::named("j3")
        }];
        let described = describe_devices(
            &[info(&joint_streams("j3"), &[])],
            &scenario,
            &tables,
            "edge",
            1,
        )
        .unwrap();
        let joint = described[0].joint.as_ref().unwrap();
        assert_eq!(joint.parent.as_deref(), Some("j2"));
        assert_eq!(joint.plate_offset_m, 0.012);
        assert_eq!(joint.pitch_diameter_m, DEFAULT_PITCH_DIAMETER_M);
    }

    #[test]
    fn tables_must_name_served_devices_once_and_kinds_must_be_whole() {
        let joint = [info(&joint_streams("j1"), &[])];
        let table = |d: &str| DeviceProfile::named(d);
        assert!(matches!(
            describe_devices(&joint, &[], &[table("j9")], "edge", 1),
            Err(DescribeError::Unserved(_))
        ));
        assert!(matches!(
            describe_devices(&joint, &[], &[table("j1"), table("j1")], "edge", 1),
            Err(DescribeError::Twice(_))
        ));
        let mixed = [info(&joint_streams("j1"), &[("j1", "finger_a")])];
        assert!(matches!(
            describe_devices(&mixed, &[], &[], "edge", 1),
            Err(DescribeError::Shape { .. })
        ));
        let own_parent = DeviceProfile {
            parent: Some("j1".into()),
            ..table("j1")
        };
        assert!(matches!(
            describe_devices(&joint, &[], &[own_parent], "edge", 1),
            Err(DescribeError::Invalid { .. })
        ));
    }
}
