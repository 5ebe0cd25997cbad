//! Which board node is which actuator, and its calibration.
//!
//! Configuration (TOML, every table `deny_unknown_fields`):
//!
//! ```toml
//! [[board]]
//! node = 1                  # CAN id 0x101
//! device = "j1"             # joint device name
//! actuator = 1              # actuator index 1..=n, published as sensor "a1"
//! range_offset_mm = 12.5    # laser chord = range + offset (default 0)
//! pressure_offset_kpa = 0.2 # subtracted from the reading (default 0)
//! ```
//!
//! [`RawCanMapping`] is the file as written; [`CanMapping`] is validated
//! (nodes in `1..=36` and unique, each `(device, actuator)` once, names
//! valid key segments, offsets finite).

use std::collections::{BTreeMap, BTreeSet};

use serde::Deserialize;
use softmesh_schema::keys;

use super::protocol::MAX_BOARDS;
use crate::source::{DeviceName, SensorName};

/// The mapping as written in the configuration file.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCanMapping {
    /// One entry per board node.
    #[serde(default)]
    pub board: Vec<RawBoardMapping>,
}

/// One `[[board]]` entry as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawBoardMapping {
    pub node: u8,
    pub device: String,
    pub actuator: u8,
    #[serde(default)]
    pub range_offset_mm: Option<f64>,
    #[serde(default)]
    pub pressure_offset_kpa: Option<f64>,
}

/// Per-actuator calibration applied by the decoder.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ActuatorCalibration {
    /// Added to the laser range to give the laser chord [mm].
    pub range_offset_mm: f64,
    /// Subtracted from the pressure reading (sensor zero) [kPa].
    pub pressure_offset_kpa: f64,
}

/// One validated board: where its samples go and how to correct them.
#[derive(Debug, Clone, PartialEq)]
pub struct BoardMapping {
    /// Board node number `1..=36`.
    pub node: u8,
    /// Joint device name, e.g. `j1`.
    pub device: DeviceName,
    /// Actuator index `1..=n` within the joint.
    pub actuator: u8,
    pub calibration: ActuatorCalibration,
}

impl BoardMapping {
    /// The sensor name of this actuator: `a<index>`.
    pub fn sensor(&self) -> SensorName {
        actuator_sensor_name(self.actuator)
    }
}

/// The sensor name of actuator `index`: `a1`, `a2`, ...
pub fn actuator_sensor_name(index: u8) -> SensorName {
    format!("a{index}")
}

/// A validated node → actuator mapping.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CanMapping {
    boards: BTreeMap<u8, BoardMapping>,
}

/// Why a mapping is unusable.
#[derive(Debug, thiserror::Error)]
pub enum MappingError {
    #[error("CAN mapping is not valid TOML: {0}")]
    Parse(#[from] toml::de::Error),
    #[error("board node {node} is outside 1..={MAX_BOARDS}")]
    NodeOutOfRange { node: u8 },
    #[error("board node {node} is mapped twice")]
    DuplicateNode { node: u8 },
    #[error("actuator index must be at least 1 (board node {node})")]
    ActuatorIndex { node: u8 },
    #[error("{device}/a{actuator} is mapped to both node {first} and node {second}")]
    DuplicateActuator {
        device: String,
        actuator: u8,
        first: u8,
        second: u8,
    },
    #[error("board node {node}: {source}")]
    Name {
        node: u8,
        #[source]
        source: softmesh_schema::SchemaError,
    },
    #[error("board node {node}: {field} must be finite, got {value}")]
    NotFinite {
        node: u8,
        field: &'static str,
        value: f64,
    },
}

impl CanMapping {
    /// Validates a list of boards.
    pub fn new(boards: Vec<BoardMapping>) -> Result<Self, MappingError> {
        let mut by_node = BTreeMap::new();
        let mut actuators: BTreeMap<(DeviceName, u8), u8> = BTreeMap::new();
        for board in boards {
            check_board(&board)?;
            let key = (board.device.clone(), board.actuator);
            if let Some(&first) = actuators.get(&key) {
                return Err(MappingError::DuplicateActuator {
                    device: board.device,
                    actuator: board.actuator,
                    first,
                    second: board.node,
                });
            }
            actuators.insert(key, board.node);
            if by_node.insert(board.node, board.clone()).is_some() {
                return Err(MappingError::DuplicateNode { node: board.node });
            }
        }
        Ok(Self { boards: by_node })
    }

    /// Parses and validates a TOML mapping.
    pub fn from_toml_str(text: &str) -> Result<Self, MappingError> {
        let raw: RawCanMapping = toml::from_str(text)?;
        Self::try_from(raw)
    }

    /// Nodes `nodes[k]` → `device`/`a<k+1>`, without calibration offsets.
    pub fn joint(device: &str, nodes: &[u8]) -> Result<Self, MappingError> {
        let boards = nodes
            .iter()
            .zip(1u8..)
            .map(|(&node, actuator)| BoardMapping {
                node,
                device: device.to_owned(),
                actuator,
                calibration: ActuatorCalibration::default(),
            })
            .collect();
        Self::new(boards)
    }

    /// The board mapped to `node`, if any.
    pub fn board(&self, node: u8) -> Option<&BoardMapping> {
        self.boards.get(&node)
    }

    /// Every mapped board, by node number.
    pub fn boards(&self) -> impl Iterator<Item = &BoardMapping> {
        self.boards.values()
    }

    /// The (device, sensor) streams the mapping produces, sorted.
    pub fn streams(&self) -> Vec<(DeviceName, SensorName)> {
        let set: BTreeSet<_> = self
            .boards
            .values()
            .map(|b| (b.device.clone(), b.sensor()))
            .collect();
        set.into_iter().collect()
    }
}

impl TryFrom<RawCanMapping> for CanMapping {
    type Error = MappingError;

    fn try_from(raw: RawCanMapping) -> Result<Self, MappingError> {
        let boards = raw
            .board
            .into_iter()
            .map(|b| BoardMapping {
                node: b.node,
                device: b.device,
                actuator: b.actuator,
                calibration: ActuatorCalibration {
                    range_offset_mm: b.range_offset_mm.unwrap_or(0.0),
                    pressure_offset_kpa: b.pressure_offset_kpa.unwrap_or(0.0),
                },
            })
            .collect();
        Self::new(boards)
    }
}

fn check_board(board: &BoardMapping) -> Result<(), MappingError> {
    let node = board.node;
    if !(1..=MAX_BOARDS).contains(&node) {
        return Err(MappingError::NodeOutOfRange { node });
    }
    if board.actuator == 0 {
        return Err(MappingError::ActuatorIndex { node });
    }
    keys::validate_segment("device", &board.device)
        .map_err(|source| MappingError::Name { node, source })?;
    let cal = board.calibration;
    check_finite(node, "range_offset_mm", cal.range_offset_mm)?;
    check_finite(node, "pressure_offset_kpa", cal.pressure_offset_kpa)
}

fn check_finite(node: u8, field: &'static str, value: f64) -> Result<(), MappingError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(MappingError::NotFinite { node, field, value })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXAMPLE: &str = r#"
        [[board]]
        node = 1
        device = "j1"
        actuator = 1
        range_offset_mm = 12.5
        pressure_offset_kpa = 0.25

        [[board]]
        node = 2
        device = "j1"
        actuator = 2
    "#;

    #[test]
    fn toml_mapping_parses_with_default_offsets() {
        let m = CanMapping::from_toml_str(EXAMPLE).unwrap();
        let b1 = m.board(1).unwrap();
        assert_eq!((b1.device.as_str(), b1.sensor().as_str()), ("j1", "a1"));
        assert_eq!(b1.calibration.range_offset_mm, 12.5);
        assert_eq!(b1.calibration.pressure_offset_kpa, 0.25);
        assert_eq!(
            m.board(2).unwrap().calibration,
            ActuatorCalibration::default()
        );
        assert!(m.board(3).is_none());
        assert_eq!(
            m.streams(),
            vec![("j1".into(), "a1".into()), ("j1".into(), "a2".into())]
        );
    }

    #[test]
    fn toml_mapping_rejects_unknown_keys() {
        let text = "[[board]]\nnode = 1\ndevice = \"j1\"\nactuator = 1\nrange_offset = 3.0\n";
        assert!(matches!(
            CanMapping::from_toml_str(text),
            Err(MappingError::Parse(_))
        ));
    }

    #[test]
    fn mapping_rejects_bad_nodes_names_and_duplicates() {
        assert!(matches!(
            CanMapping::joint("j1", &[0]),
            Err(MappingError::NodeOutOfRange { node: 0 })
        ));
        assert!(matches!(
            CanMapping::joint("j1", &[37]),
            Err(MappingError::NodeOutOfRange { node: 37 })
        ));
        assert!(matches!(
            CanMapping::joint("j1", &[3, 3]),
            Err(MappingError::DuplicateNode { node: 3 })
        ));
        assert!(matches!(
            CanMapping::joint("j/1", &[1]),
            Err(MappingError::Name { node: 1, .. })
        ));
        let twice = "[[board]]\nnode = 1\ndevice = \"j1\"\nactuator = 1\n\
                     [[board]]\nnode = 2\ndevice = \"j1\"\nactuator = 1\n";
        assert!(matches!(
            CanMapping::from_toml_str(twice),
            Err(MappingError::DuplicateActuator {
                first: 1,
                second: 2,
                ..
            })
        ));
        let zero = "[[board]]\nnode = 1\ndevice = \"j1\"\nactuator = 0\n";
        assert!(matches!(
            CanMapping::from_toml_str(zero),
            Err(MappingError::ActuatorIndex { node: 1 })
        ));
        let nan = "[[board]]\nnode = 1\ndevice = \"j1\"\nactuator = 1\nrange_offset_mm = nan\n";
        assert!(matches!(
            CanMapping::from_toml_str(nan),
            Err(MappingError::NotFinite {
                field: "range_offset_mm",
                ..
            })
        ));
    }
}
