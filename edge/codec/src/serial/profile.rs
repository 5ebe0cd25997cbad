//! Which CSV columns of a board feed which finger, and how each is converted.
//!
//! A profile is read as a [`BoardProfileConfig`] (serde, unknown keys
//! rejected) and validated once into a [`BoardProfile`], which the decoder
//! uses. The default is the two-finger gripper board:
//!
//! ```toml
//! device = "gripper"
//! timestamp_column = "t_ms"
//!
//! [[fingers]]
//! sensor = "finger_a"
//! segments = ["a1", "a2", "a3"]      # base to tip
//! pressure = "pressure"              # shared by both fingers
//!
//! [[fingers]]
//! sensor = "finger_b"
//! segments = ["b1", "b2", "b3"]
//! pressure = "pressure"
//!
//! # Used for every segment / pressure column without its own entry below.
//! # Placeholders of the right order for Ω-range liquid-metal segments
//! # (the ADC spans 1.76-2.50 ohm around the fusion's default R0 of 2 ohm): calibrate.
//! segment_conversion = { kind = "adc_divider", supply_v = 5.0, fixed_resistor_ohm = 10.0, gain = 20.0, offset_v = -15.0 }
//! pressure_conversion = { kind = "kilopascal" }
//!
//! # Per-column overrides, e.g. one channel on a milliohm meter:
//! # [conversions]
//! # b3 = { kind = "milliohm" }
//! ```

use std::collections::{BTreeMap, BTreeSet};

use serde::{Deserialize, Serialize};
use softmesh_schema::{keys, ResistanceSample, SchemaError};
use thiserror::Error;

use super::convert::{AdcDivider, ColumnConversion, ParameterError, Quantity};
use crate::source::{DeviceName, SensorName};

/// Device name of the two-finger gripper.
pub const GRIPPER_DEVICE: &str = "gripper";

/// A board profile as written in configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoardProfileConfig {
    /// Device in the key expression; `gripper` unless set.
    #[serde(default = "default_device")]
    pub device: String,
    /// Column with the board's own clock: `millis()`, milliseconds in a
    /// `u32` that wraps after 2³² ms. Each row's stamp is this time mapped
    /// onto the host clock (see [`super::board_clock`]); without it rows are
    /// stamped with the host time their bytes were read.
    #[serde(default)]
    pub timestamp_column: Option<String>,
    /// One entry per finger.
    pub fingers: Vec<FingerColumnsConfig>,
    /// Conversion of every segment column without its own entry.
    #[serde(default)]
    pub segment_conversion: Option<ColumnConversion>,
    /// Conversion of every pressure column without its own entry.
    #[serde(default)]
    pub pressure_conversion: Option<ColumnConversion>,
    /// Per-column conversions, overriding the two defaults above.
    #[serde(default)]
    pub conversions: BTreeMap<String, ColumnConversion>,
}

/// The columns of one finger, as written in configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FingerColumnsConfig {
    /// Sensor in the key expression, e.g. `finger_a`.
    pub sensor: String,
    /// Segment columns, base to tip.
    pub segments: Vec<String>,
    /// Pressure column; may be shared with other fingers.
    pub pressure: String,
}

fn default_device() -> String {
    GRIPPER_DEVICE.to_owned()
}

impl BoardProfileConfig {
    /// The two-finger gripper board: header `t_ms,a1,a2,a3,b1,b2,b3,pressure`,
    /// segments through [`AdcDivider::GRIPPER_PLACEHOLDER`] (uncalibrated
    /// placeholders), pressure in kPa shared by both fingers.
    pub fn gripper() -> Self {
        let finger = |sensor: &str, prefix: char| FingerColumnsConfig {
            sensor: sensor.to_owned(),
            segments: (1..=3).map(|i| format!("{prefix}{i}")).collect(),
            pressure: "pressure".to_owned(),
        };
        Self {
            device: default_device(),
            timestamp_column: Some("t_ms".to_owned()),
            fingers: vec![finger("finger_a", 'a'), finger("finger_b", 'b')],
            segment_conversion: Some(ColumnConversion::AdcDivider(
                AdcDivider::GRIPPER_PLACEHOLDER,
            )),
            pressure_conversion: Some(ColumnConversion::Kilopascal),
            conversions: BTreeMap::new(),
        }
    }
}

impl Default for BoardProfileConfig {
    /// [`BoardProfileConfig::gripper`].
    fn default() -> Self {
        Self::gripper()
    }
}

/// Why a profile cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ProfileError {
    /// The profile lists no finger.
    #[error("the profile lists no finger")]
    NoFingers,
    /// The device or a sensor name is not a valid key segment.
    #[error(transparent)]
    BadName(#[from] SchemaError),
    /// Two fingers share a sensor name.
    #[error("sensor {0:?} is listed twice")]
    DuplicateSensor(String),
    /// A finger has no segments, or more than a sample can carry.
    #[error("finger {sensor:?} has {count} segments; 1..={max} allowed")]
    SegmentCount {
        /// The finger.
        sensor: String,
        /// Its number of segments.
        count: usize,
        /// Largest allowed number.
        max: usize,
    },
    /// A column name the header could never contain.
    #[error("column name {0:?} must be a letter or `_` followed by letters, digits or `_`")]
    BadColumnName(String),
    /// A column used for two different things (pressure may be shared).
    #[error("column {0:?} is used more than once")]
    ColumnReused(String),
    /// A column with no conversion and no default for its kind.
    #[error("column {column:?} has no conversion and there is no default {quantity} conversion")]
    MissingConversion {
        /// The column.
        column: String,
        /// What it measures.
        quantity: Quantity,
    },
    /// A column whose conversion yields the wrong quantity.
    #[error("column {column:?} needs a {expected} conversion, but its conversion gives {found}")]
    WrongQuantity {
        /// The column.
        column: String,
        /// What the column measures.
        expected: Quantity,
        /// What the conversion produces.
        found: Quantity,
    },
    /// A conversion for a column the profile does not use (likely a typo).
    #[error("conversion given for column {0:?}, which no finger uses")]
    UnusedConversion(String),
    /// A conversion with an unusable parameter.
    #[error("conversion of column {column:?}: {source}")]
    BadParameter {
        /// The column (or `segment_conversion`/`pressure_conversion`).
        column: String,
        /// The parameter at fault.
        #[source]
        source: ParameterError,
    },
}

/// One column and its conversion.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnSpec {
    /// Header name.
    pub name: String,
    /// How its fields become SI.
    pub conversion: ColumnConversion,
}

/// The validated columns of one finger.
#[derive(Debug, Clone, PartialEq)]
pub struct FingerColumns {
    /// Sensor in the key expression.
    pub sensor: SensorName,
    /// Segment columns, base to tip, each converting to Ω.
    pub segments: Vec<ColumnSpec>,
    /// Pressure column, converting to Pa.
    pub pressure: ColumnSpec,
}

/// A validated board profile.
#[derive(Debug, Clone, PartialEq)]
pub struct BoardProfile {
    device: DeviceName,
    timestamp_column: Option<String>,
    fingers: Vec<FingerColumns>,
}

impl BoardProfile {
    /// The validated [`BoardProfileConfig::gripper`].
    pub fn gripper() -> Self {
        Self::try_from(BoardProfileConfig::gripper()).expect("the gripper profile is valid")
    }

    /// Device in the key expression.
    pub fn device(&self) -> &str {
        &self.device
    }

    /// The board clock column (milliseconds), if any.
    pub fn timestamp_column(&self) -> Option<&str> {
        self.timestamp_column.as_deref()
    }

    /// The fingers, in configuration order.
    pub fn fingers(&self) -> &[FingerColumns] {
        &self.fingers
    }

    /// Every column a header must name for this profile.
    pub fn required_columns(&self) -> BTreeSet<&str> {
        let mut columns: BTreeSet<&str> = self
            .fingers
            .iter()
            .flat_map(|finger| {
                finger
                    .segments
                    .iter()
                    .chain(std::iter::once(&finger.pressure))
                    .map(|column| column.name.as_str())
            })
            .collect();
        columns.extend(self.timestamp_column());
        columns
    }
}

impl TryFrom<BoardProfileConfig> for BoardProfile {
    type Error = ProfileError;

    fn try_from(config: BoardProfileConfig) -> Result<Self, ProfileError> {
        keys::validate_segment("device", &config.device)?;
        if config.fingers.is_empty() {
            return Err(ProfileError::NoFingers);
        }
        check_default_conversions(&config)?;
        check_column_usage(&config)?;
        let fingers = config
            .fingers
            .iter()
            .map(|finger| resolve_finger(&config, finger))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            device: config.device,
            timestamp_column: config.timestamp_column,
            fingers,
        })
    }
}

/// `true` for names a header may contain: `[A-Za-z_][A-Za-z0-9_]*`.
pub fn is_column_name(name: &str) -> bool {
    let mut chars = name.chars();
    chars
        .next()
        .is_some_and(|first| first.is_ascii_alphabetic() || first == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn check_default_conversions(config: &BoardProfileConfig) -> Result<(), ProfileError> {
    let defaults = [
        (
            "segment_conversion",
            &config.segment_conversion,
            Quantity::Resistance,
        ),
        (
            "pressure_conversion",
            &config.pressure_conversion,
            Quantity::Pressure,
        ),
    ];
    for (key, conversion, expected) in defaults {
        if let Some(conversion) = conversion {
            check_conversion(key, conversion, expected)?;
        }
    }
    Ok(())
}

/// Names are well-formed, segment and clock columns are used once, sensors
/// are unique, and every per-column conversion is for a used column.
fn check_column_usage(config: &BoardProfileConfig) -> Result<(), ProfileError> {
    let mut sensors = BTreeSet::new();
    let mut exclusive = BTreeSet::new();
    let mut pressures = BTreeSet::new();
    let mut claim = |column: &str| -> Result<(), ProfileError> {
        if !is_column_name(column) {
            return Err(ProfileError::BadColumnName(column.to_owned()));
        }
        if exclusive.insert(column.to_owned()) {
            Ok(())
        } else {
            Err(ProfileError::ColumnReused(column.to_owned()))
        }
    };
    if let Some(clock) = &config.timestamp_column {
        claim(clock)?;
    }
    for finger in &config.fingers {
        keys::validate_segment("sensor", &finger.sensor)?;
        if !sensors.insert(finger.sensor.as_str()) {
            return Err(ProfileError::DuplicateSensor(finger.sensor.clone()));
        }
        check_segment_count(finger)?;
        for segment in &finger.segments {
            claim(segment)?;
        }
        if !is_column_name(&finger.pressure) {
            return Err(ProfileError::BadColumnName(finger.pressure.clone()));
        }
        pressures.insert(finger.pressure.clone());
    }
    if let Some(shared) = pressures.iter().find(|p| exclusive.contains(*p)) {
        return Err(ProfileError::ColumnReused(shared.clone()));
    }
    let used = |column: &String| exclusive.contains(column) || pressures.contains(column);
    match config.conversions.keys().find(|column| !used(column)) {
        Some(unused) => Err(ProfileError::UnusedConversion(unused.clone())),
        None => Ok(()),
    }
}

fn check_segment_count(finger: &FingerColumnsConfig) -> Result<(), ProfileError> {
    let count = finger.segments.len();
    if (1..=ResistanceSample::MAX_SEGMENTS).contains(&count) {
        Ok(())
    } else {
        Err(ProfileError::SegmentCount {
            sensor: finger.sensor.clone(),
            count,
            max: ResistanceSample::MAX_SEGMENTS,
        })
    }
}

fn resolve_finger(
    config: &BoardProfileConfig,
    finger: &FingerColumnsConfig,
) -> Result<FingerColumns, ProfileError> {
    let segments = finger
        .segments
        .iter()
        .map(|column| resolve_column(config, column, Quantity::Resistance))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(FingerColumns {
        sensor: finger.sensor.clone(),
        segments,
        pressure: resolve_column(config, &finger.pressure, Quantity::Pressure)?,
    })
}

fn resolve_column(
    config: &BoardProfileConfig,
    column: &str,
    quantity: Quantity,
) -> Result<ColumnSpec, ProfileError> {
    let fallback = match quantity {
        Quantity::Resistance => &config.segment_conversion,
        Quantity::Pressure => &config.pressure_conversion,
    };
    let conversion = config
        .conversions
        .get(column)
        .or(fallback.as_ref())
        .ok_or_else(|| ProfileError::MissingConversion {
            column: column.to_owned(),
            quantity,
        })?;
    check_conversion(column, conversion, quantity)?;
    Ok(ColumnSpec {
        name: column.to_owned(),
        conversion: conversion.clone(),
    })
}

fn check_conversion(
    column: &str,
    conversion: &ColumnConversion,
    expected: Quantity,
) -> Result<(), ProfileError> {
    let found = conversion.quantity();
    if found != expected {
        return Err(ProfileError::WrongQuantity {
            column: column.to_owned(),
            expected,
            found,
        });
    }
    conversion
        .check_parameters()
        .map_err(|source| ProfileError::BadParameter {
            column: column.to_owned(),
            source,
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    const GRIPPER_TOML: &str = r#"
device = "gripper"
timestamp_column = "t_ms"
segment_conversion = { kind = "adc_divider", supply_v = 5.0, fixed_resistor_ohm = 10.0, gain = 20.0, offset_v = -15.0 }
pressure_conversion = { kind = "kilopascal" }

[[fingers]]
sensor = "finger_a"
segments = ["a1", "a2", "a3"]
pressure = "pressure"

[[fingers]]
sensor = "finger_b"
segments = ["b1", "b2", "b3"]
pressure = "pressure"
"#;

    fn gripper_with(
        edit: impl FnOnce(&mut BoardProfileConfig),
    ) -> Result<BoardProfile, ProfileError> {
        let mut config = BoardProfileConfig::gripper();
        edit(&mut config);
        BoardProfile::try_from(config)
    }

    #[test]
    fn documented_gripper_toml_equals_the_default_profile() {
        let parsed: BoardProfileConfig = toml::from_str(GRIPPER_TOML).unwrap();
        assert_eq!(parsed, BoardProfileConfig::gripper());
        let profile = BoardProfile::gripper();
        assert_eq!(profile.device(), "gripper");
        assert_eq!(
            profile.required_columns().into_iter().collect::<Vec<_>>(),
            ["a1", "a2", "a3", "b1", "b2", "b3", "pressure", "t_ms"]
        );
        let names: Vec<_> = profile.fingers()[1]
            .segments
            .iter()
            .map(|c| c.name.as_str())
            .collect();
        assert_eq!(names, ["b1", "b2", "b3"]);
    }

    #[test]
    fn unknown_profile_keys_are_rejected() {
        let typo = GRIPPER_TOML.replace("timestamp_column", "timestamp_col");
        assert!(toml::from_str::<BoardProfileConfig>(&typo).is_err());
        let finger_typo = GRIPPER_TOML.replacen("pressure = \"pressure\"", "presure = \"p\"", 1);
        assert!(toml::from_str::<BoardProfileConfig>(&finger_typo).is_err());
    }

    #[test]
    fn per_column_conversion_overrides_the_default() {
        let profile = gripper_with(|c| {
            c.conversions
                .insert("b3".to_owned(), ColumnConversion::Milliohm);
        })
        .unwrap();
        assert_eq!(
            profile.fingers()[1].segments[2].conversion,
            ColumnConversion::Milliohm
        );
        assert!(matches!(
            profile.fingers()[1].segments[1].conversion,
            ColumnConversion::AdcDivider(_)
        ));
    }

    #[test]
    fn one_pressure_column_per_finger_is_allowed() {
        let profile = gripper_with(|c| c.fingers[1].pressure = "pressure_b".to_owned()).unwrap();
        assert!(profile.required_columns().contains("pressure_b"));
    }

    #[test]
    fn reused_segment_or_clock_columns_are_rejected() {
        let twice = gripper_with(|c| c.fingers[1].segments[0] = "a1".to_owned());
        assert_eq!(twice, Err(ProfileError::ColumnReused("a1".to_owned())));
        let clock_as_pressure = gripper_with(|c| c.fingers[0].pressure = "t_ms".to_owned());
        assert_eq!(
            clock_as_pressure,
            Err(ProfileError::ColumnReused("t_ms".to_owned()))
        );
    }

    #[test]
    fn missing_wrong_and_unused_conversions_are_rejected() {
        let missing = gripper_with(|c| c.segment_conversion = None);
        assert!(matches!(
            missing,
            Err(ProfileError::MissingConversion {
                quantity: Quantity::Resistance,
                ..
            })
        ));
        let wrong = gripper_with(|c| {
            c.conversions
                .insert("pressure".to_owned(), ColumnConversion::Ohm);
        });
        assert!(matches!(wrong, Err(ProfileError::WrongQuantity { .. })));
        let unused = gripper_with(|c| {
            c.conversions.insert("c1".to_owned(), ColumnConversion::Ohm);
        });
        assert_eq!(unused, Err(ProfileError::UnusedConversion("c1".to_owned())));
    }

    #[test]
    fn bad_names_and_segment_counts_are_rejected() {
        assert!(matches!(
            gripper_with(|c| c.device = "grip/per".to_owned()),
            Err(ProfileError::BadName(_))
        ));
        assert_eq!(
            gripper_with(|c| c.fingers[1].sensor = "finger_a".to_owned()),
            Err(ProfileError::DuplicateSensor("finger_a".to_owned()))
        );
        assert_eq!(
            gripper_with(|c| c.fingers[0].segments[0] = "1a".to_owned()),
            Err(ProfileError::BadColumnName("1a".to_owned()))
        );
        assert!(matches!(
            gripper_with(|c| c.fingers[0].segments.clear()),
            Err(ProfileError::SegmentCount { count: 0, .. })
        ));
        assert_eq!(
            gripper_with(|c| c.fingers.clear()),
            Err(ProfileError::NoFingers)
        );
    }

    #[test]
    fn column_names_follow_identifier_rule() {
        for good in ["a1", "_x", "pressure", "t_ms"] {
            assert!(is_column_name(good), "{good}");
        }
        for bad in ["", "1a", "a-b", "a b", "é"] {
            assert!(!is_column_name(bad), "{bad}");
        }
    }
}
