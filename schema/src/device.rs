//! Device descriptions: what an edge agent says about each device it
//! serves, so a fusion process can fuse it without a device list.
//!
//! An agent answers `softmesh/<site>/device/<device>` with a
//! [`DeviceDescription`] (the codec's bytes, or its JSON form with
//! `?format=json`) and names the description's [`DeviceDescription::tag`]
//! (kind and content hash) in its liveliness token, so a consumer sees a
//! device change its description without asking again.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::error::SchemaError;
use crate::ids::Stamp;
use crate::keys::{validate_segment, validate_sensor, MAX_SEGMENT_LEN};
use crate::validate::{bounded_field, each, in_range, len_within, Validate};

/// Most sensors of one device (a joint's actuators).
pub const MAX_DEVICE_SENSORS: usize = 16;
/// Most sensing segments of a finger.
pub const MAX_FINGER_SEGMENTS: u8 = 16;
/// Largest pitch-circle diameter or plate offset a description may give [m].
pub const MAX_GEOMETRY_M: f64 = 1.0;

/// What a device is.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum DescribedKind {
    /// An origami joint: its sensors are its actuators, in order ψ_1..ψ_n.
    Joint,
    /// A two-finger gripper: its sensors are fingers a and b.
    Gripper,
}

impl DescribedKind {
    /// Its name in tags and logs.
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::Joint => "joint",
            Self::Gripper => "gripper",
        }
    }
}

/// A joint's geometry and its place in a chain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct JointGeometry {
    /// Diameter of the circle the actuators stand on [m], in (0, 1].
    pub pitch_diameter_m: f64,
    /// Thickness of the rigid plate on the joint's top, along its local z,
    /// to the next joint's base (or the tool) [m], in [0, 1].
    pub plate_offset_m: f64,
    /// The joint this one stands on, if any (a device segment, not this
    /// joint itself). A joint with no parent is the base of a chain.
    pub parent: Option<String>,
    /// For a joint with no parent: the name of the chain it is the base of
    /// (a device segment). Absent: `<device>-chain`.
    pub chain: Option<String>,
}

impl Validate for JointGeometry {
    fn validate(&self) -> Result<(), SchemaError> {
        in_range(
            "pitch_diameter_m",
            self.pitch_diameter_m,
            f64::MIN_POSITIVE,
            MAX_GEOMETRY_M,
        )?;
        in_range("plate_offset_m", self.plate_offset_m, 0.0, MAX_GEOMETRY_M)?;
        if let Some(parent) = &self.parent {
            validate_segment("parent", parent)?;
        }
        if let Some(chain) = &self.chain {
            validate_segment("chain", chain)?;
        }
        Ok(())
    }
}

/// A gripper's geometry.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GripperGeometry {
    /// Sensing segments of each finger, 1 to [`MAX_FINGER_SEGMENTS`].
    pub finger_segments: u8,
}

/// One device as its edge agent describes it (on
/// `softmesh/<site>/device/<device>`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DeviceDescription {
    /// The agent (source), when it described the device, and how many
    /// descriptions it has made.
    pub stamp: Stamp,
    /// The device segment of its keys.
    pub device: String,
    /// Joint or gripper.
    pub kind: DescribedKind,
    /// Its sensors in order: a joint's actuators ψ_1..ψ_n (3 to 16), a
    /// gripper's fingers a and b (exactly 2). Each is a sensor segment.
    #[schemars(length(min = 2, max = MAX_DEVICE_SENSORS))]
    #[serde(deserialize_with = "sensors")]
    pub sensors: Vec<String>,
    /// A joint's geometry; present exactly for a joint.
    pub joint: Option<JointGeometry>,
    /// A gripper's geometry; present exactly for a gripper.
    pub gripper: Option<GripperGeometry>,
}

bounded_field!(sensors, "sensors", MAX_DEVICE_SENSORS);

impl DeviceDescription {
    /// `<kind>.<hash>`: the kind and the first 8 hex digits of a 64-bit
    /// FNV-1a hash of the description without its stamp. What the
    /// device's liveliness token carries: two agents (or two runs of one)
    /// describing a device alike give the same tag.
    pub fn tag(&self) -> String {
        let unstamped = (
            &self.device,
            self.kind,
            &self.sensors,
            &self.joint,
            &self.gripper,
        );
        let bytes = postcard::to_allocvec(&unstamped).unwrap_or_default();
        let hash = bytes.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
            (h ^ u64::from(*b)).wrapping_mul(0x0000_0100_0000_01b3)
        });
        format!("{}.{:08x}", self.kind.as_str(), hash >> 32)
    }

    /// The joint's parent, if it is a joint with one.
    pub fn parent(&self) -> Option<&str> {
        self.joint.as_ref().and_then(|j| j.parent.as_deref())
    }
}

impl Validate for DeviceDescription {
    fn validate(&self) -> Result<(), SchemaError> {
        validate_segment("device", &self.device)?;
        let (min, max) = match self.kind {
            DescribedKind::Joint => (3, MAX_DEVICE_SENSORS),
            DescribedKind::Gripper => (2, 2),
        };
        len_within("sensors", self.sensors.len(), min, max)?;
        each("sensors", &self.sensors, |s| validate_sensor(s))?;
        for (i, sensor) in self.sensors.iter().enumerate() {
            if self.sensors[..i].contains(sensor) {
                return Err(SchemaError::Duplicate {
                    field: format!("sensors[{i}]"),
                    value: sensor.clone(),
                });
            }
        }
        let want_joint = self.kind == DescribedKind::Joint;
        if self.joint.is_some() != want_joint {
            return Err(SchemaError::LengthMismatch {
                field: "joint".into(),
                expected: usize::from(want_joint),
                actual: usize::from(self.joint.is_some()),
            });
        }
        if self.gripper.is_some() == want_joint {
            return Err(SchemaError::LengthMismatch {
                field: "gripper".into(),
                expected: usize::from(!want_joint),
                actual: usize::from(self.gripper.is_some()),
            });
        }
        if let Some(joint) = &self.joint {
            joint.validate().map_err(|e| e.in_field("joint"))?;
            if joint.parent.as_deref() == Some(self.device.as_str()) {
                return Err(SchemaError::Duplicate {
                    field: "joint.parent".into(),
                    value: self.device.clone(),
                });
            }
        }
        if let Some(gripper) = &self.gripper {
            in_range(
                "gripper.finger_segments",
                f64::from(gripper.finger_segments),
                1.0,
                f64::from(MAX_FINGER_SEGMENTS),
            )?;
        }
        Ok(())
    }
}

/// Longest [`DeviceDescription::tag`], in bytes (`gripper.` and 8 hex
/// digits), well within a key segment.
pub const MAX_TAG_LEN: usize = 16;
const _: () = assert!(MAX_TAG_LEN <= MAX_SEGMENT_LEN);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ids::SourceId;

    pub(crate) fn joint(device: &str, parent: Option<&str>) -> DeviceDescription {
        DeviceDescription {
            stamp: Stamp::new(SourceId::new("edge").unwrap(), 1, 1),
            device: device.into(),
            kind: DescribedKind::Joint,
            sensors: ["a1", "a2", "a3", "a4"].map(String::from).to_vec(),
            joint: Some(JointGeometry {
                pitch_diameter_m: 0.058,
                plate_offset_m: 0.01,
                parent: parent.map(String::from),
                chain: None,
            }),
            gripper: None,
        }
    }

    #[test]
    fn the_tag_names_the_kind_and_ignores_the_stamp() {
        let a = joint("j1", None);
        let mut b = a.clone();
        b.stamp.sequence = 9;
        assert_eq!(a.tag(), b.tag());
        assert!(a.tag().starts_with("joint."), "{}", a.tag());
        assert!(a.tag().len() <= MAX_TAG_LEN);
        validate_segment("tag", &a.tag()).unwrap();
        assert_ne!(a.tag(), joint("j1", Some("j0")).tag());
    }

    #[test]
    fn a_description_must_be_consistent_with_its_kind() {
        joint("j1", Some("j0")).validate().unwrap();
        let mut bad = joint("j1", None);
        bad.gripper = Some(GripperGeometry { finger_segments: 3 });
        assert!(bad.validate().is_err(), "a joint with a gripper geometry");
        let mut bad = joint("j1", None);
        bad.kind = DescribedKind::Gripper;
        assert!(bad.validate().is_err(), "a gripper with four sensors");
        let bad = joint("j1", Some("j1"));
        assert!(bad.validate().is_err(), "its own parent");
        let mut bad = joint("j1", None);
        bad.sensors[3] = "a1".into();
        assert!(bad.validate().is_err(), "a sensor twice");
        let mut bad = joint("j1", None);
        bad.sensors[0] = "cycle".into();
        assert!(bad.validate().is_err(), "the reserved sensor name");
        let mut bad = joint("j1", None);
        bad.joint.as_mut().unwrap().pitch_diameter_m = 0.0;
        assert!(bad.validate().is_err(), "no pitch circle");
    }
}
