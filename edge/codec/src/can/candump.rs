//! candump log files (`candump -L`, python-can's `CanutilsLogWriter`):
//! parsing, and the pace a replay keeps ([`pace_times`]). Sans-I/O: the
//! text comes in as bytes; reading the file and sleeping are the replay's.
//!
//! One frame per line: `(<seconds>.<fraction>) <interface> <frame> [R|T]`
//! where `<frame>` is
//!
//! * `ID#DATA` — data frame, `ID` of up to 3 hex digits for 11-bit ids or
//!   4..=8 digits for 29-bit ids, `DATA` 0..=8 bytes as pairs of hex digits
//!   (optionally `_D` after 8 bytes, candump's raw DLC 9..=F, ignored);
//! * `ID#R` or `ID#R<dlc>` — remote frame;
//! * an 8-digit `ID` with `CAN_ERR_FLAG` (0x20000000) set — error frame;
//! * `ID##<flags><data>` — CAN FD, which the OSPJ bus does not use:
//!   reported as a [`FaultKind::BadFrame`] fault.
//!
//! The trailing `R`/`T` (received/transmitted) is what python-can writes.
//! Malformed lines become [`FaultKind::MalformedLine`] faults with their
//! line number and are skipped; blank lines are ignored.
//!
//! # Why not socketcan's `dump` module
//!
//! socketcan 4.0 (the crate the live CAN source uses) has a candump parser
//! behind its `dump` feature. This one is kept instead, because that one
//! does not pass this module's tests or fit where it runs:
//!
//! * it rejects the `_D` suffix that candump writes for a classical frame
//!   whose raw DLC is above 8 (its docs: "does not yet accept that form"),
//!   and it takes only exactly six fractional digits and 3- or 8-digit
//!   ids, where this parser also reads nanosecond stamps and 29-bit ids
//!   written with 4 to 7 digits (hand-made and converted logs);
//! * its errors are five coarse kinds (`InvalidCanFrame` for a bad id, a
//!   bad payload, an FD frame and an over-long line alike), while a fault
//!   here names what was wrong with the line ([`CandumpError`]) and maps
//!   to a counted [`FaultKind`] (an FD frame is a `BadFrame`, not a
//!   malformed line);
//! * it reads an `io::BufRead` and builds libc `can_frame`s, while this
//!   crate is sans-I/O, parses bytes, and builds without the socketcan
//!   dependency, so the fuzzer (`tests/fuzz`, target `candump`) and every
//!   platform build it.
//!
//! What keeps this parser honest is a log written by independent tools:
//! `edge/tests/integration/candump_independent.rs` (cantools encodes the
//! frames, python-can writes the log, this parser must give back every
//! sample and every malformed line).

use super::bus_error::{CAN_ERR_FLAG, CAN_ERR_MASK};
use super::protocol::{CanFrame, FrameError, MAX_CLASSIC_LEN, MAX_EXTENDED_ID};
use crate::source::FaultKind;

/// Most hex digits of a timestamp's fraction (ns resolution).
const MAX_FRACTION_DIGITS: usize = 9;
/// Most hex digits of an 11-bit id in candump's notation.
const STANDARD_ID_DIGITS: usize = 3;
/// Most hex digits of a 29-bit id.
const EXTENDED_ID_DIGITS: usize = 8;

/// One parsed log line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CandumpRecord {
    /// The interface column (e.g. `can0`).
    pub interface: String,
    /// The frame, stamped with the log's timestamp.
    pub frame: CanFrame,
}

/// Why a candump line does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CandumpError {
    #[error("line does not start with a '(' timestamp")]
    MissingOpenParen,
    #[error("timestamp has no closing ')'")]
    MissingCloseParen,
    #[error("timestamp is empty")]
    EmptyTimestamp,
    #[error("timestamp {0:?} is not <seconds>.<fraction>")]
    BadTimestamp(String),
    #[error("no interface name after the timestamp")]
    MissingInterface,
    #[error("no frame after the interface name")]
    MissingFrame,
    #[error("frame {0:?} has no '#' between id and data")]
    MissingHash(String),
    #[error("id {0:?} is not 1..=8 hex digits")]
    BadId(String),
    #[error("id {id:#x} is out of range for a {} id", if *extended { "29-bit" } else { "11-bit" })]
    IdOutOfRange { id: u32, extended: bool },
    #[error("data {0:?} is not hexadecimal")]
    BadHex(String),
    #[error("data {0:?} has an odd number of hex digits")]
    OddHexLength(String),
    #[error("{0} data bytes, a classic CAN frame has at most 8")]
    TooManyBytes(usize),
    #[error("remote frame length {0:?} is not one digit 0..=8")]
    BadRemoteLength(String),
    #[error("raw DLC suffix {0:?} is not _9.._F after 8 data bytes")]
    BadRawDlc(String),
    #[error("unexpected text {0:?} after the frame")]
    TrailingText(String),
    #[error("line is not valid UTF-8")]
    NotUtf8,
    #[error("CAN FD frame {0:?} is not supported (OSPJ boards send classic CAN)")]
    CanFdUnsupported(String),
}

impl CandumpError {
    /// The fault kind this error is counted as.
    pub fn fault_kind(&self) -> FaultKind {
        match self {
            CandumpError::CanFdUnsupported(_) => FaultKind::BadFrame,
            _ => FaultKind::MalformedLine,
        }
    }
}

/// Parses one line; `Ok(None)` for a blank line.
pub fn parse_candump_line(line: &str) -> Result<Option<CandumpRecord>, CandumpError> {
    let line = line.trim();
    if line.is_empty() {
        return Ok(None);
    }
    let (timestamp_ns, rest) = parse_timestamp(line)?;
    let mut fields = rest.split_whitespace();
    let interface = fields.next().ok_or(CandumpError::MissingInterface)?;
    let frame_text = fields.next().ok_or(CandumpError::MissingFrame)?;
    match fields.next() {
        None | Some("R") | Some("T") => {}
        Some(other) => return Err(CandumpError::TrailingText(other.to_owned())),
    }
    if let Some(extra) = fields.next() {
        return Err(CandumpError::TrailingText(extra.to_owned()));
    }
    let frame = parse_frame(timestamp_ns, frame_text)?;
    Ok(Some(CandumpRecord {
        interface: interface.to_owned(),
        frame,
    }))
}

/// Parses a whole log: every non-blank line with its 1-based number.
pub fn parse_candump_log(bytes: &[u8]) -> Vec<(u64, Result<CandumpRecord, CandumpError>)> {
    bytes
        .split(|&b| b == b'\n')
        .zip(1u64..)
        .filter_map(|(raw, number)| {
            let parsed = match std::str::from_utf8(raw) {
                Ok(text) => parse_candump_line(text).transpose(),
                Err(_) => Some(Err(CandumpError::NotUtf8)),
            };
            parsed.map(|result| (number, result))
        })
        .collect()
}

/// `(<seconds>.<fraction>)` → ns since the epoch, and the rest of the line.
fn parse_timestamp(line: &str) -> Result<(u64, &str), CandumpError> {
    let inner = line
        .strip_prefix('(')
        .ok_or(CandumpError::MissingOpenParen)?;
    let (stamp, rest) = inner
        .split_once(')')
        .ok_or(CandumpError::MissingCloseParen)?;
    if stamp.trim().is_empty() {
        return Err(CandumpError::EmptyTimestamp);
    }
    let bad = || CandumpError::BadTimestamp(stamp.to_owned());
    let (seconds, fraction) = stamp.split_once('.').unwrap_or((stamp, ""));
    let all_digits = |s: &str| s.bytes().all(|b| b.is_ascii_digit());
    if seconds.is_empty()
        || !all_digits(seconds)
        || !all_digits(fraction)
        || fraction.len() > MAX_FRACTION_DIGITS
    {
        return Err(bad());
    }
    let seconds: u64 = seconds.parse().map_err(|_| bad())?;
    let nanos: u64 = if fraction.is_empty() {
        0
    } else {
        let scale = 10u64.pow((MAX_FRACTION_DIGITS - fraction.len()) as u32);
        fraction.parse::<u64>().map_err(|_| bad())? * scale
    };
    let ns = seconds
        .checked_mul(1_000_000_000)
        .and_then(|s| s.checked_add(nanos))
        .ok_or_else(bad)?;
    Ok((ns, rest))
}

/// `ID#DATA`, `ID#R[len]`, error frames; CAN FD is refused.
fn parse_frame(timestamp_ns: u64, text: &str) -> Result<CanFrame, CandumpError> {
    let (id_text, payload) = text
        .split_once('#')
        .ok_or_else(|| CandumpError::MissingHash(text.to_owned()))?;
    if payload.starts_with('#') {
        return Err(CandumpError::CanFdUnsupported(text.to_owned()));
    }
    let (id, extended) = parse_id(id_text)?;
    if extended && id & CAN_ERR_FLAG != 0 {
        let data = parse_data(payload)?;
        return CanFrame::error_frame(timestamp_ns, id & CAN_ERR_MASK, &data).map_err(frame_error);
    }
    if let Some(len) = payload.strip_prefix(['R', 'r']) {
        let len = parse_remote_len(len)?;
        return CanFrame::remote_frame(timestamp_ns, id, extended, len).map_err(frame_error);
    }
    let data = parse_data(payload)?;
    CanFrame::data_frame(timestamp_ns, id, extended, &data).map_err(frame_error)
}

/// Up to 3 hex digits: 11-bit id; 4..=8: 29-bit id (or an error frame).
fn parse_id(text: &str) -> Result<(u32, bool), CandumpError> {
    let bad = || CandumpError::BadId(text.to_owned());
    if text.is_empty() || text.len() > EXTENDED_ID_DIGITS {
        return Err(bad());
    }
    if !text.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(bad());
    }
    let id = u32::from_str_radix(text, 16).map_err(|_| bad())?;
    let extended = text.len() > STANDARD_ID_DIGITS;
    let limit = if extended {
        MAX_EXTENDED_ID
    } else {
        super::protocol::MAX_STANDARD_ID
    };
    if id > limit && !(extended && id & !CAN_ERR_MASK == CAN_ERR_FLAG) {
        return Err(CandumpError::IdOutOfRange { id, extended });
    }
    Ok((id, extended))
}

fn parse_remote_len(text: &str) -> Result<u8, CandumpError> {
    if text.is_empty() {
        return Ok(0);
    }
    match text.parse::<u8>() {
        Ok(len) if text.len() == 1 && usize::from(len) <= MAX_CLASSIC_LEN => Ok(len),
        _ => Err(CandumpError::BadRemoteLength(text.to_owned())),
    }
}

/// Hex pairs, optionally followed by candump's `_<raw dlc>` suffix.
fn parse_data(text: &str) -> Result<Vec<u8>, CandumpError> {
    let (hex, raw_dlc) = match text.split_once('_') {
        Some((hex, dlc)) => (hex, Some(dlc)),
        None => (text, None),
    };
    if !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(CandumpError::BadHex(text.to_owned()));
    }
    if hex.len() % 2 != 0 {
        return Err(CandumpError::OddHexLength(text.to_owned()));
    }
    let len = hex.len() / 2;
    if len > MAX_CLASSIC_LEN {
        return Err(CandumpError::TooManyBytes(len));
    }
    if let Some(dlc) = raw_dlc {
        check_raw_dlc(dlc, len)?;
    }
    Ok((0..len)
        .map(|i| u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).expect("checked hex digits"))
        .collect())
}

fn check_raw_dlc(dlc: &str, len: usize) -> Result<(), CandumpError> {
    let ok = len == MAX_CLASSIC_LEN
        && dlc.len() == 1
        && matches!(u8::from_str_radix(dlc, 16), Ok(9..=15));
    if ok {
        Ok(())
    } else {
        Err(CandumpError::BadRawDlc(dlc.to_owned()))
    }
}

/// Frame construction errors left after the checks above.
fn frame_error(error: FrameError) -> CandumpError {
    match error {
        FrameError::IdOutOfRange { id, extended } => CandumpError::IdOutOfRange { id, extended },
        FrameError::TooMuchData { len } => CandumpError::TooManyBytes(len),
        other => unreachable!("frame constructors only fail on id or length: {other}"),
    }
}

/// Frames looked ahead when pacing a replay: a run of up to this many
/// frames stamped far beyond the frames after them is replayed at the pace
/// of those (a corrupted or forged stamp cannot stall the replay), while a
/// real gap in the log (every later frame is later too) is kept.
pub const PACE_LOOKAHEAD: usize = 4;

/// The log time each frame (stamped `stamps`, in log order) is paced by:
/// never earlier than the frame before's, and never later than any of the
/// next [`PACE_LOOKAHEAD`] frames' stamps — so frames stamped out of order
/// are replayed at once, a short run of far-future stamps does not make the
/// replay sleep, and a real gap is kept.
pub fn pace_times(stamps: &[u64]) -> Vec<u64> {
    let mut paced = Vec::with_capacity(stamps.len());
    let mut previous = 0;
    for i in 0..stamps.len() {
        let ahead = &stamps[i..stamps.len().min(i + PACE_LOOKAHEAD + 1)];
        let soonest = ahead.iter().copied().min().unwrap_or(stamps[i]);
        previous = soonest.max(previous);
        paced.push(previous);
    }
    paced
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::can::protocol::FrameKind;

    fn parse(line: &str) -> Result<Option<CandumpRecord>, CandumpError> {
        parse_candump_line(line)
    }

    fn frame(line: &str) -> CanFrame {
        parse(line).unwrap().unwrap().frame
    }

    #[test]
    fn data_line_parses_with_nanosecond_timestamp() {
        let rec = parse("(1702468800.123456) can0 101#0A1B2C3D0400")
            .unwrap()
            .unwrap();
        assert_eq!(rec.interface, "can0");
        let f = rec.frame;
        assert_eq!(f.timestamp_ns, 1_702_468_800_123_456_000);
        assert_eq!((f.id, f.extended, f.kind), (0x101, false, FrameKind::Data));
        assert_eq!(f.payload(), &[0x0A, 0x1B, 0x2C, 0x3D, 0x04, 0x00]);
    }

    #[test]
    fn python_can_direction_suffix_and_other_forms_parse() {
        assert_eq!(frame("(1.5) vcan0 101#00 R").payload(), &[0]);
        assert_eq!(frame("(2) can0 7FF# T").len, 0);
        let ext = frame("(0.000001) can1 1ABCDEF0#DEADBEEF");
        assert_eq!((ext.id, ext.extended), (0x1ABC_DEF0, true));
        assert_eq!(ext.timestamp_ns, 1_000);
        let remote = frame("(3.0) can0 101#R");
        assert_eq!((remote.kind, remote.len), (FrameKind::Remote, 0));
        assert_eq!(frame("(3.0) can0 101#R6 R").len, 6);
        let err = frame("(4.0) can0 20000040#0000000000000000");
        assert_eq!((err.kind, err.id), (FrameKind::Error, 0x40));
        assert_eq!(frame("(5.0) can0 123#1122334455667788_C").len, 8);
        assert_eq!(parse("   ").unwrap(), None);
    }

    #[test]
    fn every_malformed_variety_is_a_typed_error() {
        use CandumpError::*;
        type Expect = fn(&CandumpError) -> bool;
        let cases: &[(&str, Expect)] = &[
            ("1702468800.1) can0 101#00", |e| {
                matches!(e, MissingOpenParen)
            }),
            ("(1702468800.1 can0 101#00", |e| {
                matches!(e, MissingCloseParen)
            }),
            ("() can0 101#00", |e| matches!(e, EmptyTimestamp)),
            ("(12a.5) can0 101#00", |e| matches!(e, BadTimestamp(_))),
            ("(1.5)", |e| matches!(e, MissingInterface)),
            ("(1.5) can0", |e| matches!(e, MissingFrame)),
            ("(1.5) can0 10100", |e| matches!(e, MissingHash(_))),
            ("(1.5) can0 1G1#00", |e| matches!(e, BadId(_))),
            ("(1.5) can0 #00", |e| matches!(e, BadId(_))),
            ("(1.5) can0 800#00", |e| {
                matches!(
                    e,
                    IdOutOfRange {
                        extended: false,
                        ..
                    }
                )
            }),
            ("(1.5) can0 40000000#00", |e| {
                matches!(e, IdOutOfRange { extended: true, .. })
            }),
            ("(1.5) can0 101#0G", |e| matches!(e, BadHex(_))),
            ("(1.5) can0 101#ABC", |e| matches!(e, OddHexLength(_))),
            ("(1.5) can0 101#001122334455667788", |e| {
                matches!(e, TooManyBytes(9))
            }),
            ("(1.5) can0 101#R9", |e| matches!(e, BadRemoteLength(_))),
            ("(1.5) can0 101#00_C", |e| matches!(e, BadRawDlc(_))),
            ("(1.5) can0 101#00 X", |e| matches!(e, TrailingText(_))),
            ("(1.5) can0 101##100", |e| matches!(e, CanFdUnsupported(_))),
            ("garbage", |e| matches!(e, MissingOpenParen)),
        ];
        for (line, expected) in cases {
            let error = parse(line).expect_err(line);
            assert!(expected(&error), "{line:?} gave {error:?}");
        }
        assert_eq!(
            parse("(1.5) can0 101##100").unwrap_err().fault_kind(),
            FaultKind::BadFrame
        );
        assert_eq!(
            parse("garbage").unwrap_err().fault_kind(),
            FaultKind::MalformedLine
        );
    }

    #[test]
    fn log_keeps_line_numbers_and_skips_blank_lines() {
        let log = b"(1.0) can0 101#00\n\n(2.0) can0 xyz\n\xff\xfe\n(3.0) can0 102#01\n";
        let parsed = parse_candump_log(log);
        let numbers: Vec<u64> = parsed.iter().map(|(n, _)| *n).collect();
        assert_eq!(numbers, vec![1, 3, 4, 5]);
        assert!(parsed[0].1.is_ok());
        assert!(matches!(parsed[1].1, Err(CandumpError::MissingHash(_))));
        assert_eq!(parsed[2].1, Err(CandumpError::NotUtf8));
        assert!(parsed[3].1.is_ok());
    }

    #[test]
    fn a_run_of_far_future_stamps_is_paced_by_the_frames_after_it() {
        const MS: u64 = 1_000_000;
        let far = 3_600_000 * MS;
        let stamps = [
            0,
            10 * MS,
            far,
            far + 1,
            20 * MS,
            30 * MS,
            40 * MS,
            50 * MS,
            60 * MS,
        ];
        assert_eq!(
            pace_times(&stamps),
            [
                0,
                10 * MS,
                20 * MS,
                20 * MS,
                20 * MS,
                30 * MS,
                40 * MS,
                50 * MS,
                60 * MS
            ]
        );
    }

    #[test]
    fn a_real_gap_in_the_log_is_kept_and_late_frames_go_at_once() {
        const MS: u64 = 1_000_000;
        let stamps = [0, 10 * MS, 5_000 * MS, 5_010 * MS, 4_000 * MS, 5_020 * MS];
        assert_eq!(
            pace_times(&stamps),
            [0, 10 * MS, 4_000 * MS, 4_000 * MS, 4_000 * MS, 5_020 * MS],
            "a frame stamped before its neighbours is paced as soon as they allow"
        );
        let gap = [0, 10 * MS, 5_000 * MS, 5_010 * MS, 5_020 * MS];
        assert_eq!(pace_times(&gap), gap);
    }
}
