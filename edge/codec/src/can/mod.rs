//! OSPJ sensor boards on a classic CAN bus, sans-I/O.
//!
//! * [`protocol`] — the board frame of `deploy/can/ospj.dbc` and a plain
//!   [`CanFrame`] type;
//! * [`mapping`] — which board node is which joint actuator, calibration;
//! * [`decoder`] — frames → [`SourceEvent`](crate::source::SourceEvent)s in
//!   SI units, sequence extension, faults and bus events;
//! * [`bus_error`] — SocketCAN error-frame classification;
//! * [`candump`] — candump log parsing and replay pacing.

pub mod bus_error;
pub mod candump;
pub mod decoder;
pub mod mapping;
pub mod protocol;

pub use bus_error::{classify_error_frame, ErrorReport};
pub use candump::{parse_candump_line, parse_candump_log, CandumpError, CandumpRecord};
pub use decoder::{board_source_id, CanDecoder};
pub use mapping::{
    actuator_sensor_name, ActuatorCalibration, BoardMapping, CanMapping, MappingError,
    RawBoardMapping, RawCanMapping,
};
pub use protocol::{
    board_id, board_node, decode_board_frame, encode_board_frame, BoardFrame, CanFrame, FrameError,
    FrameKind, BOARD_ID_BASE, MAX_BOARDS,
};
