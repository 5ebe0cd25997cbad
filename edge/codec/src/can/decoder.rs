//! CAN frames → [`SourceEvent`]s: board samples in SI units, faults for bad
//! or unknown frames, bus events for error frames.

use std::collections::HashMap;

use softmesh_schema::{units, ActuatorSample, BusState, SampleStatus, SourceId, Stamp};

use super::bus_error::classify_error_frame;
use super::mapping::{BoardMapping, CanMapping};
use super::protocol::{
    board_node, decode_board_frame, BoardFrame, CanFrame, FrameError, FrameKind,
};
use crate::source::{BusEvent, DeviceName, Fault, FaultKind, FaultOrigin, SensorName, SourceEvent};

/// Extends a board's wrapping 8-bit counter to a u64 sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct SequenceCounter {
    last_raw: u8,
    extended: u64,
}

/// What one more raw counter value means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum SequenceStep {
    /// The next sample (possibly after `lost` missing ones).
    Advance { sequence: u64, lost: u8 },
    /// The same counter value as the previous frame.
    Duplicate,
    /// A frame at most [`LATE_FRAMES`] behind the newest (reordered or
    /// delayed on the way): its own, older sequence; the counter stays.
    Late { sequence: u64 },
}

/// A counter value this far behind the newest (mod 256) is a late frame,
/// not a wrap after 256 − k lost ones: one delayed or reordered frame would
/// otherwise throw the sequence ~256 ahead, and every receiver would count
/// those as lost.
const LATE_FRAMES: u8 = 64;

impl SequenceCounter {
    fn start(raw: u8) -> Self {
        Self {
            last_raw: raw,
            extended: u64::from(raw),
        }
    }

    /// Accounts for `raw`; a step of `k` (mod 256) means `k - 1` lost frames.
    fn step(&mut self, raw: u8) -> SequenceStep {
        let delta = raw.wrapping_sub(self.last_raw);
        if delta == 0 {
            return SequenceStep::Duplicate;
        }
        let behind = self.last_raw.wrapping_sub(raw);
        if behind <= LATE_FRAMES {
            return SequenceStep::Late {
                sequence: self.extended.saturating_sub(u64::from(behind)),
            };
        }
        self.last_raw = raw;
        self.extended += u64::from(delta);
        SequenceStep::Advance {
            sequence: self.extended,
            lost: delta - 1,
        }
    }
}

/// Decodes frames of one CAN stream (an interface or a log file).
///
/// Samples are published per mapped board as `device`/`a<index>` with
/// `stamp.source = "ospj-<node>"`, the frame's receive time, and a per-node
/// sequence extended from the board's 8-bit counter. Units are SI:
///
/// * `pressure_pa = (pressure_kpa − pressure_offset_kpa) · 1000`
/// * `range_m` is the **laser chord**: `(range_mm + range_offset_mm) / 1000`
///   (the reading plus the mounting offset), which the joint model takes
///   as input.
#[derive(Debug, Clone)]
pub struct CanDecoder {
    stream: String,
    mapping: CanMapping,
    counters: HashMap<u8, SequenceCounter>,
    bus_state: BusState,
}

impl CanDecoder {
    /// A decoder for `stream` (interface or file name, used in faults and
    /// bus events).
    pub fn new(stream: impl Into<String>, mapping: CanMapping) -> Self {
        Self {
            stream: stream.into(),
            mapping,
            counters: HashMap::new(),
            bus_state: BusState::Unknown,
        }
    }

    /// The stream name given at construction.
    pub fn stream(&self) -> &str {
        &self.stream
    }

    /// Renames the stream (e.g. to the replayed file's name).
    pub fn set_stream(&mut self, stream: impl Into<String>) {
        self.stream = stream.into();
    }

    /// The mapping in use.
    pub fn mapping(&self) -> &CanMapping {
        &self.mapping
    }

    /// The (device, sensor) pairs this decoder produces samples for.
    pub fn streams(&self) -> Vec<(DeviceName, SensorName)> {
        self.mapping.streams()
    }

    /// The controller state last announced by an error frame
    /// (`Unknown` until one is seen).
    pub fn bus_state(&self) -> BusState {
        self.bus_state
    }

    /// Decodes one frame, appending its events to `out`. `line` is the log
    /// line it came from, if any (used in faults).
    pub fn decode(&mut self, frame: &CanFrame, line: Option<u64>, out: &mut Vec<SourceEvent>) {
        if frame.kind == FrameKind::Error {
            self.decode_error_frame(frame, out);
            return;
        }
        match decode_board_frame(frame) {
            Ok(board) => self.decode_board(frame.timestamp_ns, &board, line, out),
            Err(error) => out.push(self.frame_fault(&error, line)),
        }
    }

    /// A fault for a stream-level problem (e.g. a malformed log line).
    pub fn fault(&self, kind: FaultKind, line: Option<u64>, detail: String) -> SourceEvent {
        self.fault_from(FaultOrigin::Stream, kind, line, detail)
    }

    fn fault_from(
        &self,
        origin: FaultOrigin,
        kind: FaultKind,
        line: Option<u64>,
        detail: String,
    ) -> SourceEvent {
        SourceEvent::Fault(Fault {
            stream: self.stream.clone(),
            origin,
            kind,
            line,
            detail,
        })
    }

    /// What a fault of board `node` concerns: its mapped stream
    /// (`<device>/a<index>`), else the board on this bus (`node<N>`).
    fn node_origin(&self, node: u8) -> FaultOrigin {
        match self.mapping.board(node) {
            Some(board) => FaultOrigin::Sensors(vec![(board.device.clone(), board.sensor())]),
            None => FaultOrigin::Board(format!("node{node}")),
        }
    }

    fn decode_board(
        &mut self,
        timestamp_ns: u64,
        board: &BoardFrame,
        line: Option<u64>,
        out: &mut Vec<SourceEvent>,
    ) {
        let Some(mapping) = self.mapping.board(board.node) else {
            let detail = format!("board node {} is not in the CAN mapping", board.node);
            let origin = self.node_origin(board.node);
            out.push(self.fault_from(origin, FaultKind::UnknownFrameId, line, detail));
            return;
        };
        let mapping = mapping.clone();
        let sequence = match self.next_sequence(board, line, out) {
            Some(sequence) => sequence,
            None => return,
        };
        match actuator_sample(&mapping, board, timestamp_ns, sequence) {
            Ok(sample) => out.push(SourceEvent::Actuator {
                device: mapping.device.clone(),
                sensor: mapping.sensor(),
                sample,
            }),
            Err(detail) => {
                let origin = self.node_origin(board.node);
                out.push(self.fault_from(origin, FaultKind::InvalidValue, line, detail));
            }
        }
    }

    /// The extended sequence of `board`, or `None` for a duplicate (which
    /// is reported and dropped). A gap is reported and the sample kept.
    fn next_sequence(
        &mut self,
        board: &BoardFrame,
        line: Option<u64>,
        out: &mut Vec<SourceEvent>,
    ) -> Option<u64> {
        let Some(counter) = self.counters.get_mut(&board.node) else {
            self.counters
                .insert(board.node, SequenceCounter::start(board.seq));
            return Some(u64::from(board.seq));
        };
        let previous = counter.last_raw;
        match counter.step(board.seq) {
            SequenceStep::Duplicate => {
                let detail = format!(
                    "duplicate: board node {} repeated seq {}, frame dropped",
                    board.node, board.seq
                );
                let origin = self.node_origin(board.node);
                out.push(self.fault_from(origin, FaultKind::InvalidValue, line, detail));
                None
            }
            SequenceStep::Late { sequence } => Some(sequence),
            SequenceStep::Advance { sequence, lost } => {
                if lost > 0 {
                    let detail = format!(
                        "board node {}: seq {} -> {}, {} frame(s) lost",
                        board.node, previous, board.seq, lost
                    );
                    let origin = self.node_origin(board.node);
                    out.push(self.fault_from(origin, FaultKind::SequenceGap, line, detail));
                }
                Some(sequence)
            }
        }
    }

    fn decode_error_frame(&mut self, frame: &CanFrame, out: &mut Vec<SourceEvent>) {
        let report = classify_error_frame(frame.id, frame.payload());
        for kind in report.kinds {
            out.push(SourceEvent::Bus(BusEvent::ErrorFrame {
                interface: self.stream.clone(),
                kind,
            }));
        }
        for state in report.states {
            if state != self.bus_state {
                self.bus_state = state;
                out.push(SourceEvent::Bus(BusEvent::State {
                    interface: self.stream.clone(),
                    state,
                }));
            }
        }
    }

    fn frame_fault(&self, error: &FrameError, line: Option<u64>) -> SourceEvent {
        let kind = match error {
            FrameError::UnknownId { .. } | FrameError::ExtendedId { .. } => {
                FaultKind::UnknownFrameId
            }
            _ => FaultKind::BadFrame,
        };
        let node = match *error {
            FrameError::WrongLength { id, .. } | FrameError::RemoteFrame { id } => board_node(id),
            FrameError::UnknownStatusBits { node, .. } => Some(node),
            _ => None,
        };
        let origin = node.map_or(FaultOrigin::Stream, |node| self.node_origin(node));
        self.fault_from(origin, kind, line, error.to_string())
    }
}

/// Builds the SI sample of a mapped board (see [`CanDecoder`]).
fn actuator_sample(
    mapping: &BoardMapping,
    board: &BoardFrame,
    timestamp_ns: u64,
    sequence: u64,
) -> Result<ActuatorSample, String> {
    let cal = mapping.calibration;
    let source = board_source_id(board.node);
    let status = SampleStatus::from_bits(board.status).map_err(|e| e.to_string())?;
    let pressure_pa = units::kpa_to_pa(board.pressure_kpa - cal.pressure_offset_kpa);
    let chord_m = units::mm_to_m(board.range_mm + cal.range_offset_mm);
    Ok(ActuatorSample {
        stamp: Stamp::new(source, timestamp_ns, sequence),
        pressure_pa: pressure_pa as f32,
        range_m: chord_m as f32,
        status,
    })
}

/// The source id of board `node`: `ospj-<node>`.
pub fn board_source_id(node: u8) -> SourceId {
    SourceId::new(&format!("ospj-{node}")).expect("ospj-<u8> is a valid source id")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::can::mapping::ActuatorCalibration;
    use crate::can::protocol::encode_board_frame;
    use crate::source::CanErrorKind;

    fn decoder() -> CanDecoder {
        let mut boards: Vec<BoardMapping> = CanMapping::joint("j1", &[1, 2])
            .unwrap()
            .boards()
            .cloned()
            .collect();
        boards[1].calibration = ActuatorCalibration {
            range_offset_mm: 10.0,
            pressure_offset_kpa: 0.5,
        };
        CanDecoder::new("can0", CanMapping::new(boards).unwrap())
    }

    fn frame(node: u8, seq: u8, ts: u64) -> CanFrame {
        let mut f = encode_board_frame(&BoardFrame {
            node,
            pressure_kpa: 20.5,
            range_mm: 40.0,
            seq,
            status: 0,
        });
        f.timestamp_ns = ts;
        f
    }

    fn decode_all(d: &mut CanDecoder, frames: &[CanFrame]) -> Vec<SourceEvent> {
        let mut out = Vec::new();
        for f in frames {
            d.decode(f, None, &mut out);
        }
        out
    }

    fn sequences(events: &[SourceEvent]) -> Vec<u64> {
        events
            .iter()
            .filter_map(|e| match e {
                SourceEvent::Actuator { sample, .. } => Some(sample.stamp.sequence),
                _ => None,
            })
            .collect()
    }

    fn faults(events: &[SourceEvent]) -> Vec<FaultKind> {
        events
            .iter()
            .filter_map(|e| match e {
                SourceEvent::Fault(f) => Some(f.kind),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn sample_is_si_with_calibration_and_chord() {
        let mut d = decoder();
        let out = decode_all(&mut d, &[frame(2, 9, 123)]);
        let SourceEvent::Actuator {
            device,
            sensor,
            sample,
        } = &out[0]
        else {
            panic!("{out:?}")
        };
        assert_eq!((device.as_str(), sensor.as_str()), ("j1", "a2"));
        assert_eq!(sample.stamp.source.as_str(), "ospj-2");
        assert_eq!(sample.stamp.timestamp_ns, 123);
        assert_eq!(sample.stamp.sequence, 9);
        assert!((sample.pressure_pa - 20_000.0).abs() < 0.01);
        assert!((sample.range_m - 0.050).abs() < 1e-6);
        assert!(sample.status.is_valid());
    }

    #[test]
    fn sequence_extends_across_the_255_to_0_wrap() {
        let mut d = decoder();
        let frames: Vec<_> = [254u8, 255, 0, 1].iter().map(|&s| frame(1, s, 0)).collect();
        let out = decode_all(&mut d, &frames);
        assert_eq!(sequences(&out), vec![254, 255, 256, 257]);
        assert!(faults(&out).is_empty());
        let twice: Vec<_> = (0..600u32).map(|i| frame(1, (i % 256) as u8, 0)).collect();
        let mut d = decoder();
        let seqs = sequences(&decode_all(&mut d, &twice));
        assert_eq!(seqs, (0..600).collect::<Vec<u64>>());
    }

    #[test]
    fn sequence_gap_is_reported_and_the_sample_kept() {
        let mut d = decoder();
        let out = decode_all(&mut d, &[frame(1, 250, 0), frame(1, 3, 0)]);
        assert_eq!(sequences(&out), vec![250, 259]);
        assert_eq!(faults(&out), vec![FaultKind::SequenceGap]);
        let SourceEvent::Fault(f) = &out[1] else {
            panic!()
        };
        assert!(f.detail.contains("8 frame(s) lost"), "{}", f.detail);
    }

    #[test]
    fn a_late_frame_keeps_its_own_sequence_and_moves_nothing() {
        let mut d = decoder();
        // 11 comes after 12 (reordered), 254 half a second late after 0.
        // 13 -> 200 is 186 lost (69 behind would be too far for a late one).
        let raw = [10u8, 12, 11, 13, 200, 255, 0, 254, 1];
        let frames: Vec<_> = raw.iter().map(|&s| frame(1, s, 0)).collect();
        let out = decode_all(&mut d, &frames);
        assert_eq!(
            sequences(&out),
            vec![10, 12, 11, 13, 200, 255, 256, 254, 257]
        );
        let gaps = faults(&out)
            .into_iter()
            .filter(|k| *k == FaultKind::SequenceGap)
            .count();
        assert_eq!(gaps, 3, "10 -> 12, 13 -> 200 and 200 -> 255 skipped frames");
    }

    #[test]
    fn duplicate_seq_is_dropped_and_counted() {
        let mut d = decoder();
        let out = decode_all(&mut d, &[frame(1, 5, 0), frame(1, 5, 1), frame(1, 6, 2)]);
        assert_eq!(sequences(&out), vec![5, 6]);
        assert_eq!(faults(&out), vec![FaultKind::InvalidValue]);
        let SourceEvent::Fault(f) = &out[1] else {
            panic!()
        };
        assert!(f.detail.contains("duplicate"));
    }

    #[test]
    fn nodes_count_their_sequences_independently() {
        let mut d = decoder();
        let out = decode_all(&mut d, &[frame(1, 7, 0), frame(2, 100, 0), frame(1, 8, 0)]);
        assert_eq!(sequences(&out), vec![7, 100, 8]);
        assert!(faults(&out).is_empty());
    }

    #[test]
    fn unknown_and_bad_frames_become_faults() {
        let mut d = decoder();
        let unmapped = frame(3, 0, 0);
        let foreign = CanFrame::data_frame(0, 0x200, false, &[0; 6]).unwrap();
        let extended = CanFrame::data_frame(0, 0x101, true, &[0; 6]).unwrap();
        let short = CanFrame::data_frame(0, 0x101, false, &[0; 5]).unwrap();
        let remote = CanFrame::remote_frame(0, 0x101, false, 6).unwrap();
        let mut bad_status = frame(1, 0, 0);
        bad_status.data[5] = 0x80;
        let out = decode_all(
            &mut d,
            &[unmapped, foreign, extended, short, remote, bad_status],
        );
        use FaultKind::*;
        assert_eq!(
            faults(&out),
            vec![
                UnknownFrameId,
                UnknownFrameId,
                UnknownFrameId,
                BadFrame,
                BadFrame,
                BadFrame
            ]
        );
        assert!(sequences(&out).is_empty());
    }

    #[test]
    fn error_frames_yield_bus_events_and_state_transitions() {
        use super::super::bus_error::*;
        let mut d = decoder();
        let passive = CanFrame::error_frame(
            0,
            CAN_ERR_CRTL,
            &[0, CAN_ERR_CRTL_RX_PASSIVE, 0, 0, 0, 0, 0, 0],
        )
        .unwrap();
        let bus_off = CanFrame::error_frame(0, CAN_ERR_BUSOFF | CAN_ERR_LOSTARB, &[0; 8]).unwrap();
        let restarted = CanFrame::error_frame(0, CAN_ERR_RESTARTED, &[0; 8]).unwrap();
        let out = decode_all(&mut d, &[passive, passive, bus_off, restarted]);
        let bus = |kind| {
            SourceEvent::Bus(BusEvent::ErrorFrame {
                interface: "can0".into(),
                kind,
            })
        };
        let state = |state| {
            SourceEvent::Bus(BusEvent::State {
                interface: "can0".into(),
                state,
            })
        };
        assert_eq!(
            out,
            vec![
                bus(CanErrorKind::ErrorPassive),
                state(BusState::ErrorPassive),
                bus(CanErrorKind::ErrorPassive),
                bus(CanErrorKind::LostArbitration),
                bus(CanErrorKind::BusOff),
                state(BusState::BusOff),
                state(BusState::ErrorActive),
            ]
        );
        assert_eq!(d.bus_state(), BusState::ErrorActive);
    }
}
