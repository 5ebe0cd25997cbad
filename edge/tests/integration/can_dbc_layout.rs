//! The DBC file and the Rust decoder describe the same frame.
//!
//! The test reads `deploy/can/ospj.dbc` itself (a tiny `BO_`/`SG_` parser),
//! packs random physical values bit by bit per the DBC's layout, and
//! decodes the bytes with `decode_board_frame`.

use std::path::PathBuf;

use proptest::prelude::*;
use softmesh_codec::can::{decode_board_frame, BoardFrame, CanFrame, BOARD_ID_BASE, MAX_BOARDS};

/// One `SG_` line: `SG_ name : start|len@order sign (factor,offset) [min|max] "unit" rx`.
#[derive(Debug, Clone, PartialEq)]
struct DbcSignal {
    name: String,
    start: u32,
    len: u32,
    little_endian: bool,
    signed: bool,
    factor: f64,
    offset: f64,
    min: f64,
    max: f64,
}

/// The `BO_` message and its signals.
#[derive(Debug, Clone)]
struct DbcMessage {
    id: u32,
    dlc: u8,
    signals: Vec<DbcSignal>,
}

fn dbc_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../deploy/can/ospj.dbc")
}

fn between(text: &str, open: char, close: char) -> &str {
    let start = text.find(open).expect("opening delimiter") + 1;
    let end = start + text[start..].find(close).expect("closing delimiter");
    &text[start..end]
}

fn parse_signal(line: &str) -> DbcSignal {
    let rest = line.trim().strip_prefix("SG_").unwrap().trim();
    let (name, rest) = rest.split_once(':').unwrap();
    let layout = rest.split_whitespace().next().unwrap();
    let (start, rest_layout) = layout.split_once('|').unwrap();
    let (len, order_sign) = rest_layout.split_once('@').unwrap();
    let (order, sign) = order_sign.split_at(1);
    let (factor, offset) = between(rest, '(', ')').split_once(',').unwrap();
    let (min, max) = between(rest, '[', ']').split_once('|').unwrap();
    DbcSignal {
        name: name.trim().to_owned(),
        start: start.parse().unwrap(),
        len: len.parse().unwrap(),
        little_endian: order == "1",
        signed: sign == "-",
        factor: factor.parse().unwrap(),
        offset: offset.parse().unwrap(),
        min: min.parse().unwrap(),
        max: max.parse().unwrap(),
    }
}

fn parse_message(text: &str, name: &str) -> DbcMessage {
    let mut lines = text
        .lines()
        .skip_while(|l| !(l.starts_with("BO_ ") && l.contains(&format!(" {name}:"))));
    let header = lines
        .next()
        .unwrap_or_else(|| panic!("no BO_ {name} in the DBC"));
    let fields: Vec<&str> = header.split_whitespace().collect();
    let signals = lines
        .take_while(|l| l.trim_start().starts_with("SG_"))
        .map(parse_signal)
        .collect();
    DbcMessage {
        id: fields[1].parse().unwrap(),
        dlc: fields[3].parse().unwrap(),
        signals,
    }
}

fn ospj_message() -> DbcMessage {
    let text = std::fs::read_to_string(dbc_path()).expect("deploy/can/ospj.dbc is readable");
    parse_message(&text, "ActuatorSample")
}

/// Packs `physical` into `data` per the signal's Intel layout, bit by bit.
fn pack(signal: &DbcSignal, physical: f64, data: &mut [u8; 8]) {
    assert!(
        signal.little_endian,
        "{} is not Intel byte order",
        signal.name
    );
    let raw = ((physical - signal.offset) / signal.factor).round() as i64;
    let bits = raw as u64 & ((1u64 << signal.len) - 1);
    for i in 0..signal.len {
        let pos = signal.start + i;
        if bits >> i & 1 == 1 {
            data[(pos / 8) as usize] |= 1 << (pos % 8);
        }
    }
}

fn signal<'a>(message: &'a DbcMessage, name: &str) -> &'a DbcSignal {
    message
        .signals
        .iter()
        .find(|s| s.name == name)
        .unwrap_or_else(|| panic!("no signal {name} in the DBC"))
}

fn value(board: &BoardFrame, name: &str) -> f64 {
    match name {
        "pressure_kpa" => board.pressure_kpa,
        "range_mm" => board.range_mm,
        "seq" => f64::from(board.seq),
        "status" => f64::from(board.status),
        other => panic!("decoder has no signal {other}"),
    }
}

#[test]
fn dbc_describes_the_board_frame_the_decoder_expects() {
    let message = ospj_message();
    assert_eq!(message.id, BOARD_ID_BASE + 1, "BO_ is board node 1 (0x101)");
    assert_eq!(message.dlc, 6);
    let names: Vec<&str> = message.signals.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["pressure_kpa", "range_mm", "seq", "status"]);
    let pressure = signal(&message, "pressure_kpa");
    assert!(pressure.signed && pressure.len == 16 && pressure.factor == 0.01);
    let range = signal(&message, "range_mm");
    assert!(!range.signed && range.len == 16 && range.factor == 0.01);
    assert!(message.signals.iter().all(|s| s.little_endian));
}

proptest! {
    #[test]
    fn dbc_layout_agrees_with_decoder(
        node in 1..=MAX_BOARDS,
        fractions in prop::collection::vec(0.0f64..=1.0, 4),
        status in 0u8..=7,
    ) {
        let message = ospj_message();
        let mut data = [0u8; 8];
        let mut sent = Vec::new();
        for (signal, fraction) in message.signals.iter().zip(&fractions) {
            let physical = if signal.name == "status" {
                f64::from(status)
            } else {
                signal.min + fraction * (signal.max - signal.min)
            };
            pack(signal, physical, &mut data);
            sent.push((signal, physical));
        }
        // Board node n uses id 0x100 + n with the layout of node 1.
        let id = message.id - 1 + u32::from(node);
        let frame = CanFrame::data_frame(7, id, false, &data[..usize::from(message.dlc)]).unwrap();
        let board = decode_board_frame(&frame).unwrap();
        prop_assert_eq!(board.node, node);
        for (signal, physical) in sent {
            let got = value(&board, &signal.name);
            let tolerance = signal.factor / 2.0 + 1e-9;
            prop_assert!(
                (got - physical).abs() <= tolerance,
                "{}: sent {} decoded {}", signal.name, physical, got
            );
        }
    }
}
