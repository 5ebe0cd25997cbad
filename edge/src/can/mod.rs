//! The CAN side of the edge agent: OSPJ sensor boards on a classic CAN bus.
//!
//! * [`protocol`] — the board frame of `deploy/can/ospj.dbc` and a plain
//!   [`CanFrame`] type;
//! * [`mapping`] — which board node is which joint actuator, calibration;
//! * [`decoder`] — frames → [`SourceEvent`](crate::source::SourceEvent)s in
//!   SI units, sequence extension, faults and bus events;
//! * [`bus_error`] — SocketCAN error-frame classification;
//! * [`candump`] — candump log parsing;
//! * [`replay`] — [`CandumpReplay`] of a candump log file;
//! * [`memory`] — [`MemoryFrameSource`] over a channel of frames;
//! * [`live`] — [`LiveCan`] on a SocketCAN interface.

pub mod bus_error;
pub mod candump;
pub mod decoder;
pub mod live;
pub mod mapping;
pub mod memory;
pub mod protocol;
pub mod replay;

pub use bus_error::{classify_error_frame, ErrorReport};
pub use candump::{parse_candump_line, parse_candump_log, CandumpError, CandumpRecord};
pub use decoder::{board_source_id, CanDecoder};
pub use live::{socketcan_available, LiveCan};
pub use mapping::{
    actuator_sensor_name, ActuatorCalibration, BoardMapping, CanMapping, MappingError,
    RawBoardMapping, RawCanMapping,
};
pub use memory::MemoryFrameSource;
pub use protocol::{
    board_id, board_node, decode_board_frame, encode_board_frame, BoardFrame, CanFrame, FrameError,
    FrameKind, BOARD_ID_BASE, MAX_BOARDS,
};
pub use replay::{CandumpReplay, ReplayPace};
