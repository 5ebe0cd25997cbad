//! The OSPJ sensor board frame (`deploy/can/ospj.dbc`) and a plain CAN
//! frame type free of any socket library.
//!
//! Board node `n` in `1..=36` sends one classic 11-bit frame on id
//! `0x100 + n` with DLC 6, little-endian:
//!
//! | bytes | signal         | type | scale        |
//! |-------|----------------|------|--------------|
//! | 0..2  | `pressure_kpa` | i16  | 0.01 kPa/bit |
//! | 2..4  | `range_mm`     | u16  | 0.01 mm/bit  |
//! | 4     | `seq`          | u8   | wrapping     |
//! | 5     | `status`       | u8   | bit field    |

/// Board node `n` sends on id `BOARD_ID_BASE + n`.
pub const BOARD_ID_BASE: u32 = 0x100;
/// Highest board node number (nodes are `1..=MAX_BOARDS`).
pub const MAX_BOARDS: u8 = 36;
/// Payload length of a board frame.
pub const BOARD_FRAME_LEN: u8 = 6;
/// Pressure resolution [kPa per bit].
pub const PRESSURE_KPA_PER_BIT: f64 = 0.01;
/// Range resolution [mm per bit].
pub const RANGE_MM_PER_BIT: f64 = 0.01;
/// Status bits a board may set (invalid pressure, invalid range, sensor fault).
pub const BOARD_STATUS_BITS: u8 = 0b111;
/// Largest classic CAN payload.
pub const MAX_CLASSIC_LEN: usize = 8;
/// Largest 11-bit identifier.
pub const MAX_STANDARD_ID: u32 = 0x7FF;
/// Largest 29-bit identifier.
pub const MAX_EXTENDED_ID: u32 = 0x1FFF_FFFF;

/// What a CAN frame carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FrameKind {
    /// A data frame.
    Data,
    /// A remote transmission request (no payload; `len` is the requested DLC).
    Remote,
    /// A SocketCAN error frame: `id` holds the error-class bits
    /// (`can/error.h`, without `CAN_ERR_FLAG`), `data` the details.
    Error,
}

/// A classic CAN frame as received, with its receive time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct CanFrame {
    /// Receive time, ns since the Unix epoch.
    pub timestamp_ns: u64,
    /// Identifier without flags (11 or 29 bits), or the error class for
    /// error frames.
    pub id: u32,
    /// 29-bit identifier.
    pub extended: bool,
    /// Payload; bytes past `len` are zero.
    pub data: [u8; 8],
    /// Payload length (DLC) 0..=8.
    pub len: u8,
    /// Data, remote or error frame.
    pub kind: FrameKind,
}

impl CanFrame {
    /// A data frame; fails if the id does not fit or `data` is longer than 8.
    pub fn data_frame(
        timestamp_ns: u64,
        id: u32,
        extended: bool,
        data: &[u8],
    ) -> Result<Self, FrameError> {
        check_id(id, extended)?;
        let (data, len) = pad_payload(data)?;
        Ok(Self {
            timestamp_ns,
            id,
            extended,
            data,
            len,
            kind: FrameKind::Data,
        })
    }

    /// A remote frame requesting `len` bytes.
    pub fn remote_frame(
        timestamp_ns: u64,
        id: u32,
        extended: bool,
        len: u8,
    ) -> Result<Self, FrameError> {
        check_id(id, extended)?;
        if usize::from(len) > MAX_CLASSIC_LEN {
            return Err(FrameError::TooMuchData {
                len: usize::from(len),
            });
        }
        Ok(Self {
            timestamp_ns,
            id,
            extended,
            data: [0; 8],
            len,
            kind: FrameKind::Remote,
        })
    }

    /// An error frame with the given error-class bits and detail bytes.
    pub fn error_frame(timestamp_ns: u64, class: u32, data: &[u8]) -> Result<Self, FrameError> {
        let (data, len) = pad_payload(data)?;
        Ok(Self {
            timestamp_ns,
            id: class & MAX_EXTENDED_ID,
            extended: false,
            data,
            len,
            kind: FrameKind::Error,
        })
    }

    /// The payload bytes (`len` of them).
    pub fn payload(&self) -> &[u8] {
        &self.data[..usize::from(self.len).min(MAX_CLASSIC_LEN)]
    }
}

/// One decoded board frame, in the units of the DBC.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardFrame {
    /// Board node number `1..=MAX_BOARDS`.
    pub node: u8,
    /// Chamber pressure relative to ambient [kPa].
    pub pressure_kpa: f64,
    /// Laser range reading without the mounting offset [mm].
    pub range_mm: f64,
    /// Wrapping 8-bit sample counter.
    pub seq: u8,
    /// Raw status bits (see [`BOARD_STATUS_BITS`]).
    pub status: u8,
}

/// Why a frame is not a valid board frame (or not a valid CAN frame).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    /// The 11-bit id is not a board id (`0x101..=0x124`).
    #[error("id {id:#05x} is not a board id (0x101..=0x124)")]
    UnknownId { id: u32 },
    /// Boards only send 11-bit ids.
    #[error("extended id {id:#010x} is not a board id (boards send 11-bit ids)")]
    ExtendedId { id: u32 },
    /// A board frame has exactly 6 data bytes.
    #[error("board frame {id:#05x} has {len} data bytes, expected 6")]
    WrongLength { id: u32, len: u8 },
    /// A remote request on a board id.
    #[error("remote frame on board id {id:#05x}")]
    RemoteFrame { id: u32 },
    /// An error frame is not a board frame.
    #[error("error frame (class {class:#x}) is not a board frame")]
    ErrorFrame { class: u32 },
    /// Status bits outside `BOARD_STATUS_BITS`.
    #[error("board node {node} sent unknown status bits {bits:#04x}")]
    UnknownStatusBits { node: u8, bits: u8 },
    /// The identifier does not fit in 11 (or 29) bits.
    #[error("id {id:#x} does not fit in {} bits", if *extended { 29 } else { 11 })]
    IdOutOfRange { id: u32, extended: bool },
    /// More than 8 payload bytes.
    #[error("{len} data bytes, a classic CAN frame has at most 8")]
    TooMuchData { len: usize },
}

/// The CAN id of board `node`.
pub fn board_id(node: u8) -> u32 {
    BOARD_ID_BASE + u32::from(node)
}

/// The board node sending on 11-bit id `id`, if it is a board id.
pub fn board_node(id: u32) -> Option<u8> {
    let node = id.checked_sub(BOARD_ID_BASE)?;
    match u8::try_from(node) {
        Ok(node @ 1..=MAX_BOARDS) => Some(node),
        _ => None,
    }
}

/// Decodes a board frame, checking id, type, length and status bits.
pub fn decode_board_frame(frame: &CanFrame) -> Result<BoardFrame, FrameError> {
    let node = board_node_of(frame)?;
    match frame.kind {
        FrameKind::Data => {}
        FrameKind::Remote => return Err(FrameError::RemoteFrame { id: frame.id }),
        FrameKind::Error => unreachable!("board_node_of rejects error frames"),
    }
    if frame.len != BOARD_FRAME_LEN {
        return Err(FrameError::WrongLength {
            id: frame.id,
            len: frame.len,
        });
    }
    let d = &frame.data;
    let status = d[5];
    if status & !BOARD_STATUS_BITS != 0 {
        return Err(FrameError::UnknownStatusBits { node, bits: status });
    }
    Ok(BoardFrame {
        node,
        pressure_kpa: f64::from(i16::from_le_bytes([d[0], d[1]])) * PRESSURE_KPA_PER_BIT,
        range_mm: f64::from(u16::from_le_bytes([d[2], d[3]])) * RANGE_MM_PER_BIT,
        seq: d[4],
        status,
    })
}

/// Encodes a board frame (timestamp 0; the sender sets it).
///
/// Values are rounded to the nearest bit and saturate at the signal range
/// (pressure ±327.67 kPa, range 0..=655.35 mm; NaN encodes as 0). The id is
/// `BOARD_ID_BASE + node` even for a node outside `1..=MAX_BOARDS`, which
/// [`decode_board_frame`] then rejects — handy for fault-injection tests.
pub fn encode_board_frame(board: &BoardFrame) -> CanFrame {
    // `as` from f64 saturates at the integer range and maps NaN to 0.
    let pressure = (board.pressure_kpa / PRESSURE_KPA_PER_BIT).round() as i16;
    let range = (board.range_mm / RANGE_MM_PER_BIT).round() as u16;
    let mut data = [0u8; 8];
    data[0..2].copy_from_slice(&pressure.to_le_bytes());
    data[2..4].copy_from_slice(&range.to_le_bytes());
    data[4] = board.seq;
    data[5] = board.status;
    CanFrame {
        timestamp_ns: 0,
        id: board_id(board.node),
        extended: false,
        data,
        len: BOARD_FRAME_LEN,
        kind: FrameKind::Data,
    }
}

/// The board node of a frame's id, or why the id is not a board's.
fn board_node_of(frame: &CanFrame) -> Result<u8, FrameError> {
    if frame.kind == FrameKind::Error {
        return Err(FrameError::ErrorFrame { class: frame.id });
    }
    if frame.extended {
        return Err(FrameError::ExtendedId { id: frame.id });
    }
    board_node(frame.id).ok_or(FrameError::UnknownId { id: frame.id })
}

fn check_id(id: u32, extended: bool) -> Result<(), FrameError> {
    let max = if extended {
        MAX_EXTENDED_ID
    } else {
        MAX_STANDARD_ID
    };
    if id > max {
        return Err(FrameError::IdOutOfRange { id, extended });
    }
    Ok(())
}

fn pad_payload(data: &[u8]) -> Result<([u8; 8], u8), FrameError> {
    if data.len() > MAX_CLASSIC_LEN {
        return Err(FrameError::TooMuchData { len: data.len() });
    }
    let mut padded = [0u8; 8];
    padded[..data.len()].copy_from_slice(data);
    // At most 8, checked above.
    Ok((padded, data.len() as u8))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn board(node: u8, pressure_kpa: f64, range_mm: f64, seq: u8, status: u8) -> BoardFrame {
        BoardFrame {
            node,
            pressure_kpa,
            range_mm,
            seq,
            status,
        }
    }

    #[test]
    fn board_frame_round_trips_at_the_bit_resolution() {
        let sent = board(7, -12.34, 48.5, 200, 5);
        let frame = encode_board_frame(&sent);
        assert_eq!(frame.id, 0x107);
        assert_eq!(frame.payload(), &[0x2e, 0xfb, 0xf2, 0x12, 0xc8, 0x05]);
        let got = decode_board_frame(&frame).unwrap();
        assert_eq!(got.node, 7);
        assert!((got.pressure_kpa - sent.pressure_kpa).abs() < 1e-9);
        assert!((got.range_mm - sent.range_mm).abs() < 1e-9);
        assert_eq!((got.seq, got.status), (200, 5));
    }

    #[test]
    fn board_ids_cover_nodes_1_to_36_only() {
        assert_eq!(board_node(0x100), None);
        assert_eq!(board_node(0x101), Some(1));
        assert_eq!(board_node(0x124), Some(36));
        assert_eq!(board_node(0x125), None);
        assert_eq!(board_node(0x7FF), None);
        assert_eq!(board_node(0x5), None);
    }

    #[test]
    fn decode_rejects_every_kind_of_non_board_frame() {
        let good = encode_board_frame(&board(1, 1.0, 2.0, 3, 0));
        let unknown = CanFrame { id: 0x125, ..good };
        assert_eq!(
            decode_board_frame(&unknown),
            Err(FrameError::UnknownId { id: 0x125 })
        );
        let extended = CanFrame {
            extended: true,
            ..good
        };
        assert_eq!(
            decode_board_frame(&extended),
            Err(FrameError::ExtendedId { id: 0x101 })
        );
        let short = CanFrame { len: 5, ..good };
        assert_eq!(
            decode_board_frame(&short),
            Err(FrameError::WrongLength { id: 0x101, len: 5 })
        );
        let remote = CanFrame::remote_frame(0, 0x101, false, 6).unwrap();
        assert_eq!(
            decode_board_frame(&remote),
            Err(FrameError::RemoteFrame { id: 0x101 })
        );
        let mut bad_status = good;
        bad_status.data[5] = 0x09;
        assert_eq!(
            decode_board_frame(&bad_status),
            Err(FrameError::UnknownStatusBits {
                node: 1,
                bits: 0x09
            })
        );
        let error = CanFrame::error_frame(0, 0x40, &[0; 8]).unwrap();
        assert_eq!(
            decode_board_frame(&error),
            Err(FrameError::ErrorFrame { class: 0x40 })
        );
    }

    #[test]
    fn encode_saturates_out_of_range_values() {
        let frame = encode_board_frame(&board(2, 1e6, -5.0, 0, 0));
        let got = decode_board_frame(&frame).unwrap();
        assert!((got.pressure_kpa - 327.67).abs() < 1e-9);
        assert_eq!(got.range_mm, 0.0);
    }

    #[test]
    fn frame_constructors_check_id_width_and_payload_length() {
        assert!(CanFrame::data_frame(0, 0x7FF, false, &[1, 2]).is_ok());
        assert_eq!(
            CanFrame::data_frame(0, 0x800, false, &[]),
            Err(FrameError::IdOutOfRange {
                id: 0x800,
                extended: false
            })
        );
        assert!(CanFrame::data_frame(0, 0x1FFF_FFFF, true, &[]).is_ok());
        assert_eq!(
            CanFrame::data_frame(0, 1, false, &[0; 9]),
            Err(FrameError::TooMuchData { len: 9 })
        );
        let f = CanFrame::data_frame(5, 0x10, false, &[9, 8, 7]).unwrap();
        assert_eq!(f.payload(), &[9, 8, 7]);
        assert_eq!(f.data[3..], [0; 5]);
    }
}
