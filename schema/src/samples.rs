//! Raw sensor samples as produced by the edge nodes.

use std::fmt;
use std::ops::{BitOr, BitOrAssign};

use schemars::JsonSchema;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::error::SchemaError;
use crate::ids::Stamp;
use crate::keys::{validate_segment, validate_sensor};
use crate::validate::{bounded_field, de_error, each, finite, finite_each, len_within, Validate};

/// Per-sample status flags (one byte on the wire).
///
/// `VALID` (no bits set) means every reading in the sample can be used.
/// Undefined bits are rejected by [`SampleStatus::from_bits`] and on decode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct SampleStatus(u8);

impl SampleStatus {
    /// All readings are good.
    pub const VALID: Self = Self(0);
    /// The pressure reading is unusable.
    pub const INVALID_PRESSURE: Self = Self(1);
    /// The range (laser distance) or resistance reading is unusable.
    pub const INVALID_RANGE: Self = Self(2);
    /// The sensor reported a fault.
    pub const SENSOR_FAULT: Self = Self(4);
    /// Every defined bit.
    pub const ALL: Self = Self(1 | 2 | 4);

    /// Wraps a raw status byte, rejecting undefined bits.
    pub fn from_bits(bits: u8) -> Result<Self, SchemaError> {
        let unknown = bits & !Self::ALL.0;
        if unknown == 0 {
            Ok(Self(bits))
        } else {
            Err(SchemaError::UnknownStatusBits { bits, unknown })
        }
    }

    /// The raw status byte.
    pub const fn bits(self) -> u8 {
        self.0
    }

    /// `true` when no flag is set.
    pub const fn is_valid(self) -> bool {
        self.0 == 0
    }

    /// `true` when every flag in `other` is set in `self`
    /// (always `true` for `other == VALID`).
    pub const fn contains(self, other: Self) -> bool {
        self.0 & other.0 == other.0
    }

    /// Both sets of flags.
    #[must_use]
    pub const fn union(self, other: Self) -> Self {
        Self(self.0 | other.0)
    }
}

impl BitOr for SampleStatus {
    type Output = Self;

    fn bitor(self, rhs: Self) -> Self {
        self.union(rhs)
    }
}

impl BitOrAssign for SampleStatus {
    fn bitor_assign(&mut self, rhs: Self) {
        *self = self.union(rhs);
    }
}

impl TryFrom<u8> for SampleStatus {
    type Error = SchemaError;

    fn try_from(bits: u8) -> Result<Self, SchemaError> {
        Self::from_bits(bits)
    }
}

impl From<SampleStatus> for u8 {
    fn from(status: SampleStatus) -> u8 {
        status.0
    }
}

impl fmt::Display for SampleStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_valid() {
            return f.write_str("VALID");
        }
        let names = [
            (Self::INVALID_PRESSURE, "INVALID_PRESSURE"),
            (Self::INVALID_RANGE, "INVALID_RANGE"),
            (Self::SENSOR_FAULT, "SENSOR_FAULT"),
        ];
        let mut first = true;
        for (flag, name) in names {
            if self.contains(flag) {
                if !first {
                    f.write_str("|")?;
                }
                f.write_str(name)?;
                first = false;
            }
        }
        Ok(())
    }
}

impl JsonSchema for SampleStatus {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "SampleStatus".into()
    }

    fn inline_schema() -> bool {
        true
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "type": "integer",
            "minimum": 0,
            "maximum": Self::ALL.0,
            "description": "status flags: 1 invalid pressure, 2 invalid range or resistance, 4 sensor fault (0: valid)",
        })
    }
}

impl Serialize for SampleStatus {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_u8(self.0)
    }
}

impl<'de> Deserialize<'de> for SampleStatus {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        Self::from_bits(u8::deserialize(deserializer)?).map_err(de_error)
    }
}

/// One reading of a joint actuator: chamber pressure and laser chord.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSample {
    /// Source, time and sequence of the reading.
    pub stamp: Stamp,
    /// Chamber pressure relative to ambient [Pa].
    pub pressure_pa: f32,
    /// Laser chord l_m [m]: the range reading plus the actuator's mounting
    /// offset, calibrated by the edge agent (`range_offset_mm`), so fusion
    /// uses it directly as the chord of MODELS.md.
    pub range_m: f32,
    /// Which readings are usable.
    pub status: SampleStatus,
}

impl Validate for ActuatorSample {
    fn validate(&self) -> Result<(), SchemaError> {
        finite("pressure_pa", self.pressure_pa.into())?;
        finite("range_m", self.range_m.into())
    }
}

/// One reading of a finger: segment resistances and finger pressure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ResistanceSample {
    /// Source, time and sequence of the reading.
    pub stamp: Stamp,
    /// Resistance of each sensing segment, base to tip [Ω]; 1..=16 entries.
    #[schemars(length(min = 1, max = ResistanceSample::MAX_SEGMENTS))]
    #[serde(deserialize_with = "resistances_ohm")]
    pub resistances_ohm: Vec<f32>,
    /// Finger chamber pressure relative to ambient [Pa].
    pub pressure_pa: f32,
    /// Which readings are usable.
    pub status: SampleStatus,
}

impl ResistanceSample {
    /// Largest number of segments.
    pub const MAX_SEGMENTS: usize = 16;
}

bounded_field!(
    resistances_ohm,
    "resistances_ohm",
    ResistanceSample::MAX_SEGMENTS
);

impl Validate for ResistanceSample {
    fn validate(&self) -> Result<(), SchemaError> {
        len_within(
            "resistances_ohm",
            self.resistances_ohm.len(),
            1,
            Self::MAX_SEGMENTS,
        )?;
        finite_each(
            "resistances_ohm",
            self.resistances_ohm.iter().map(|&r| f64::from(r)),
        )?;
        finite("pressure_pa", self.pressure_pa.into())
    }
}

/// Every actuator sample of one joint in one bus cycle, published as one
/// message on `softmesh/<site>/raw/<device>/cycle`
/// ([`crate::keys::raw_cycle`]) instead of one message per actuator.
///
/// Holds 1..=[`ActuatorCycle::MAX_ENTRIES`] entries with distinct sensor
/// names, in the order the samples arrived. Consumers treat each entry
/// exactly like an [`ActuatorSample`] on `raw/<device>/<sensor>`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ActuatorCycle {
    /// The samples of the cycle, one per actuator.
    #[schemars(length(min = 1, max = ActuatorCycle::MAX_ENTRIES))]
    #[serde(deserialize_with = "cycle_samples")]
    pub samples: Vec<CycleEntry>,
}

/// One actuator's sample within an [`ActuatorCycle`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CycleEntry {
    /// The actuator's sensor name, the `<sensor>` of its raw key
    /// (`a1`, ...): a valid key segment, never `cycle`.
    pub sensor: String,
    /// The actuator's sample, as it would be published alone.
    pub sample: ActuatorSample,
}

impl ActuatorCycle {
    /// Largest number of entries.
    pub const MAX_ENTRIES: usize = 64;

    /// The stamp of the first entry's sample (`None` for an empty cycle,
    /// which is not valid on the wire).
    pub fn stamp(&self) -> Option<&Stamp> {
        self.samples.first().map(|entry| &entry.sample.stamp)
    }
}

bounded_field!(cycle_samples, "samples", ActuatorCycle::MAX_ENTRIES);

impl Validate for CycleEntry {
    fn validate(&self) -> Result<(), SchemaError> {
        validate_sensor(&self.sensor)?;
        self.sample.validate().map_err(|e| e.in_field("sample"))
    }
}

impl Validate for ActuatorCycle {
    fn validate(&self) -> Result<(), SchemaError> {
        len_within("samples", self.samples.len(), 1, Self::MAX_ENTRIES)?;
        each("samples", &self.samples, CycleEntry::validate)?;
        for (i, entry) in self.samples.iter().enumerate() {
            if self.samples[..i].iter().any(|e| e.sensor == entry.sensor) {
                return Err(SchemaError::Duplicate {
                    field: format!("samples[{i}].sensor"),
                    value: entry.sensor.clone(),
                });
            }
        }
        Ok(())
    }
}

/// Every joint's [`ActuatorCycle`] of one bus cycle of an edge agent,
/// published as one message on `softmesh/<site>/bus/<node>`
/// ([`crate::keys::bus_cycle`]) instead of one message per joint.
///
/// Holds 1..=[`BusCycle::MAX_DEVICES`] device cycles with distinct device
/// names, in the order they completed. Consumers treat each device's cycle
/// exactly like an [`ActuatorCycle`] on `raw/<device>/cycle`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BusCycle {
    /// One cycle per device.
    #[schemars(length(min = 1, max = BusCycle::MAX_DEVICES))]
    #[serde(deserialize_with = "bus_devices")]
    pub devices: Vec<DeviceCycle>,
}

/// One device's cycle within a [`BusCycle`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DeviceCycle {
    /// The device, the `<device>` of its raw keys: a valid key segment.
    pub device: String,
    /// Its actuators' samples, as they would be published alone.
    pub cycle: ActuatorCycle,
}

impl BusCycle {
    /// Largest number of device cycles (a CAN bus carries at most 36
    /// boards, nine four-actuator joints; an agent may read several).
    pub const MAX_DEVICES: usize = 64;

    /// The stamp of the first device's first sample (`None` when empty,
    /// which is not valid on the wire).
    pub fn stamp(&self) -> Option<&Stamp> {
        self.devices.first().and_then(|d| d.cycle.stamp())
    }

    /// Actuator samples in all, every device.
    pub fn sample_count(&self) -> usize {
        self.devices.iter().map(|d| d.cycle.samples.len()).sum()
    }
}

bounded_field!(bus_devices, "devices", BusCycle::MAX_DEVICES);

impl Validate for DeviceCycle {
    fn validate(&self) -> Result<(), SchemaError> {
        validate_segment("device", &self.device).map_err(|e| e.in_field("device"))?;
        self.cycle.validate().map_err(|e| e.in_field("cycle"))
    }
}

impl Validate for BusCycle {
    fn validate(&self) -> Result<(), SchemaError> {
        len_within("devices", self.devices.len(), 1, Self::MAX_DEVICES)?;
        each("devices", &self.devices, DeviceCycle::validate)?;
        for (i, cycle) in self.devices.iter().enumerate() {
            if self.devices[..i].iter().any(|d| d.device == cycle.device) {
                return Err(SchemaError::Duplicate {
                    field: format!("devices[{i}].device"),
                    value: cycle.device.clone(),
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_valid_is_zero_and_contains_nothing_else() {
        assert!(SampleStatus::VALID.is_valid());
        assert_eq!(SampleStatus::VALID.bits(), 0);
        assert!(!SampleStatus::VALID.contains(SampleStatus::SENSOR_FAULT));
        assert!(SampleStatus::SENSOR_FAULT.contains(SampleStatus::VALID));
    }

    #[test]
    fn status_union_combines_flags() {
        let s = SampleStatus::INVALID_PRESSURE.union(SampleStatus::SENSOR_FAULT);
        assert_eq!(s.bits(), 5);
        assert!(s.contains(SampleStatus::INVALID_PRESSURE));
        assert!(s.contains(SampleStatus::SENSOR_FAULT));
        assert!(!s.contains(SampleStatus::INVALID_RANGE));
        assert!(!s.is_valid());
        assert_eq!(
            s,
            SampleStatus::INVALID_PRESSURE | SampleStatus::SENSOR_FAULT
        );
        assert_eq!(s.to_string(), "INVALID_PRESSURE|SENSOR_FAULT");
    }

    #[test]
    fn status_rejects_unknown_bits() {
        for bits in 0..=u8::MAX {
            let ok = SampleStatus::from_bits(bits).is_ok();
            assert_eq!(ok, bits <= 7, "bits {bits:#x}");
        }
        assert_eq!(
            SampleStatus::from_bits(0x18),
            Err(SchemaError::UnknownStatusBits {
                bits: 0x18,
                unknown: 0x18
            })
        );
        assert!(serde_json::from_str::<SampleStatus>("8").is_err());
        assert_eq!(
            serde_json::from_str::<SampleStatus>("6").unwrap(),
            SampleStatus::INVALID_RANGE | SampleStatus::SENSOR_FAULT
        );
    }
}
