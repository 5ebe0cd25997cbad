//! The wire data the simulated boards send, and the decoders that turn it
//! back into samples — the same ones real input goes through.
//!
//! OSPJ boards: [`softmesh_codec::can::protocol`] frames (classic id `0x100 + node`,
//! DLC 6: pressure i16 × 0.01 kPa, range u16 × 0.01 mm, seq, status),
//! decoded by [`CanDecoder`]. Gripper board: CSV lines
//! `t_ms,a1,a2,a3,b1,b2,b3,pressure` (segments in ADC counts, pressure in
//! kPa at 0.1 kPa), decoded by [`BoardLineDecoder`].

use std::collections::BTreeMap;

use softmesh_schema::SourceId;

use super::gripper::GripperSample;
use super::manipulator::BoardReading;
use super::scenario::{GripperScenario, ManipulatorScenario};
use softmesh_codec::can::mapping::{ActuatorCalibration, BoardMapping, CanMapping, MappingError};
use softmesh_codec::can::protocol::{encode_board_frame, BoardFrame, CanFrame};
use softmesh_codec::can::CanDecoder;
use softmesh_codec::serial::convert::{AdcDivider, ColumnConversion};
use softmesh_codec::serial::profile::{
    BoardProfile, BoardProfileConfig, FingerColumnsConfig, ProfileError,
};
use softmesh_codec::serial::BoardLineDecoder;

/// Resolution to which the simulated calibration knows each laser offset [mm].
pub const OFFSET_CALIBRATION_MM: f64 = 0.1;
/// Stream name of the simulated CAN bus (in faults and bus events).
pub const CAN_STREAM: &str = "sim-can";

/// Why the simulated wire cannot be decoded.
#[derive(Debug, thiserror::Error)]
pub enum WireError {
    #[error("simulated CAN mapping: {0}")]
    Mapping(#[from] MappingError),
    #[error("simulated gripper board profile: {0}")]
    Profile(#[from] ProfileError),
    #[error("simulated source id: {0}")]
    Schema(#[from] softmesh_schema::SchemaError),
}

/// The CAN mapping of a manipulator's boards, calibrated with each
/// actuator's laser offset measured to [`OFFSET_CALIBRATION_MM`].
pub fn can_mapping(
    scenario: &ManipulatorScenario,
    offsets_m: &[[f64; 4]],
) -> Result<CanMapping, WireError> {
    let boards = scenario
        .joints
        .iter()
        .zip(offsets_m)
        .flat_map(|(joint, offsets)| {
            offsets
                .iter()
                .enumerate()
                .map(move |(i, &offset_m)| BoardMapping {
                    node: joint.first_node + i as u8,
                    device: joint.device.clone(),
                    actuator: i as u8 + 1,
                    calibration: ActuatorCalibration {
                        range_offset_mm: super::noise::quantize(
                            offset_m * 1000.0,
                            OFFSET_CALIBRATION_MM,
                        ),
                        pressure_offset_kpa: 0.0,
                    },
                })
        })
        .collect();
    Ok(CanMapping::new(boards)?)
}

/// A CAN decoder for the simulated bus.
pub fn can_decoder(mapping: CanMapping) -> CanDecoder {
    CanDecoder::new(CAN_STREAM, mapping)
}

/// The frame board `reading.node` sends with counter `seq` at `timestamp_ns`.
pub fn board_frame(reading: &BoardReading, seq: u8, timestamp_ns: u64) -> CanFrame {
    let frame = encode_board_frame(&BoardFrame {
        node: reading.node,
        pressure_kpa: reading.pressure_kpa,
        range_mm: reading.range_mm,
        seq,
        status: 0,
    });
    CanFrame {
        timestamp_ns,
        ..frame
    }
}

/// The board profile of the simulated gripper (its columns, divider and
/// amplifier exactly as simulated).
pub fn board_profile(scenario: &GripperScenario) -> Result<BoardProfile, WireError> {
    let segments = scenario.finger.segments;
    let fingers = ["a", "b"]
        .iter()
        .zip(&scenario.fingers)
        .map(|(prefix, sensor)| FingerColumnsConfig {
            sensor: sensor.clone(),
            segments: (1..=segments).map(|s| format!("{prefix}{s}")).collect(),
            pressure: "pressure".to_owned(),
        })
        .collect();
    let s = &scenario.sensors;
    let config = BoardProfileConfig {
        device: scenario.device.clone(),
        timestamp_column: Some("t_ms".to_owned()),
        fingers,
        segment_conversion: Some(ColumnConversion::AdcDivider(AdcDivider {
            supply_v: s.supply_v,
            fixed_resistor_ohm: s.divider_ohm,
            gain: s.gain,
            offset_v: s.offset_v,
            adc_ref_v: s.adc_reference_v,
            adc_max_count: u32::from(super::gripper::ADC_MAX_COUNTS),
        })),
        pressure_conversion: Some(ColumnConversion::Kilopascal),
        conversions: BTreeMap::new(),
    };
    Ok(BoardProfile::try_from(config)?)
}

/// A line decoder for the simulated gripper board.
pub fn line_decoder(scenario: &GripperScenario) -> Result<BoardLineDecoder, WireError> {
    let source = SourceId::new(&format!("{}-board", scenario.device))?;
    Ok(BoardLineDecoder::new(
        board_profile(scenario)?,
        source,
        format!("sim-{}", scenario.device),
    ))
}

/// The CSV header for `segments` segments per finger.
pub fn csv_header(segments: usize) -> String {
    let mut columns = vec!["t_ms".to_owned()];
    for finger in ["a", "b"] {
        columns.extend((1..=segments).map(|s| format!("{finger}{s}")));
    }
    columns.push("pressure".to_owned());
    columns.join(",")
}

/// One CSV row of a gripper sample.
pub fn csv_line(sample: &GripperSample) -> String {
    let mut fields = vec![sample.t_ms.to_string()];
    for counts in &sample.counts {
        fields.extend(counts.iter().map(u16::to_string));
    }
    fields.push(format!("{:.1}", sample.pressure_kpa));
    fields.join(",")
}
