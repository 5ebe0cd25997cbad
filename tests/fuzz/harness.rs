//! What each fuzz target does with one input, shared by the cargo-fuzz
//! targets (`tests/fuzz/fuzz_targets/`) and by `cargo test`, which replays
//! the kept corpus and every regression through the same functions
//! (`tests/tests/fuzz_corpus.rs`). Each must return for any input, never
//! panic and never hang; where a parse succeeds, what it gives must hold
//! (an accepted wire message encodes back to the same bytes).

use softmesh_codec::can::candump::parse_candump_log;
use softmesh_codec::can::{CanDecoder, CanMapping};
use softmesh_codec::serial::{BoardLineDecoder, BoardProfile};
use softmesh_schema::codec::decode_any;
use softmesh_schema::SourceId;

/// What a target does with one input.
pub type Target = fn(&[u8]);

/// The targets, by the name of their corpus directory.
pub const TARGETS: [(&str, Target); 6] = [
    ("wire", wire),
    ("candump", candump),
    ("serial_board", serial_board),
    ("state_query", state_query),
    ("calibration_file", calibration_file),
    ("engine_config", engine_config),
];

/// A payload off the wire: decoded strictly; what is accepted encodes back
/// to exactly the bytes it came from (no trailing bytes, one encoding).
pub fn wire(data: &[u8]) {
    if let Ok(message) = decode_any(data) {
        let again = message.encode().expect("a decoded message encodes");
        assert_eq!(
            again, data,
            "accepted bytes are the one encoding of their message"
        );
    }
}

/// A candump log: parsed line by line, its frames decoded as boards 1–4
/// of a joint.
pub fn candump(data: &[u8]) {
    let mapping = CanMapping::joint("j1", &[1, 2, 3, 4]).expect("a valid mapping");
    let mut decoder = CanDecoder::new("fuzz", mapping);
    let mut out = Vec::new();
    for (line, record) in parse_candump_log(data) {
        if let Ok(record) = record {
            decoder.decode(&record.frame, Some(line), &mut out);
        }
    }
}

/// Bytes from a serial gripper board, fed in uneven pieces as a port
/// delivers them.
pub fn serial_board(data: &[u8]) {
    let source = SourceId::new("fuzz").expect("a valid id");
    let mut decoder = BoardLineDecoder::new(BoardProfile::gripper(), source, "fuzz");
    let mut out = Vec::new();
    let mut rest = data;
    let mut received_ns = 0;
    while !rest.is_empty() {
        let piece = 1 + usize::from(rest[0]) % 23;
        let (now, later) = rest.split_at(piece.min(rest.len()));
        decoder.feed(now, received_ns, &mut out);
        received_ns += 1_000_000;
        rest = later;
    }
    decoder.end_of_stream(&mut out);
}

/// The parameters of a query on the fused state (`format=json;at=-0.5`).
pub fn state_query(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let _ = softmesh_fusion::query::parse_state_query(&text, 1_700_000_000_000_000_000);
}

/// A calibration file.
pub fn calibration_file(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = softmesh_fusion::calibration_file::parse_calibration(text);
    }
}

/// The engine part of a fusion config (`[[joints]]`, `[[chains]]`, …).
pub fn engine_config(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let calibration = softmesh_fusion::model::ModelCalibration::default();
        let _ = softmesh_fusion::engine_config::parse_engine_config(text, &calibration);
    }
}
