//! Tests of [`BoardLineDecoder`]: framing, header handling, faults by kind
//! and line, and that no good row is ever lost.

use proptest::prelude::*;
use softmesh_schema::{ResistanceSample, SourceId, Validate};

use super::*;
use crate::serial::convert::AdcDivider;
use crate::serial::profile::{BoardProfileConfig, FingerColumnsConfig};

pub(super) const HEADER: &str = "t_ms,a1,a2,a3,b1,b2,b3,pressure";
pub(super) const STREAM: &str = "/dev/ttyACM0";
pub(super) const RECEIVED_NS: u64 = 1_700_000_000_123_456_789;

pub(super) fn decoder() -> BoardLineDecoder {
    BoardLineDecoder::new(
        BoardProfile::gripper(),
        SourceId::new("serial-ttyACM0").unwrap(),
        STREAM,
    )
}

pub(super) fn row(t_ms: u64, counts: [u32; 6], kpa: u32) -> String {
    let counts: Vec<String> = counts.iter().map(u32::to_string).collect();
    format!("{t_ms},{},{kpa}", counts.join(","))
}

pub(super) fn feed_text(decoder: &mut BoardLineDecoder, text: &str) -> Vec<SourceEvent> {
    feed_text_at(decoder, text, RECEIVED_NS)
}

/// Feeds `text` as one chunk read at `received_ns`.
pub(super) fn feed_text_at(
    decoder: &mut BoardLineDecoder,
    text: &str,
    received_ns: u64,
) -> Vec<SourceEvent> {
    let mut out = Vec::new();
    decoder.feed(text.as_bytes(), received_ns, &mut out);
    out
}

pub(super) fn samples(events: &[SourceEvent]) -> Vec<(&str, &ResistanceSample)> {
    events
        .iter()
        .filter_map(|event| match event {
            SourceEvent::Resistance { sensor, sample, .. } => Some((sensor.as_str(), sample)),
            _ => None,
        })
        .collect()
}

pub(super) fn faults(events: &[SourceEvent]) -> Vec<(FaultKind, Option<u64>)> {
    events
        .iter()
        .filter_map(|event| match event {
            SourceEvent::Fault(fault) => Some((fault.kind, fault.line)),
            _ => None,
        })
        .collect()
}

fn only_fault(events: &[SourceEvent]) -> &Fault {
    let all: Vec<&Fault> = events
        .iter()
        .filter_map(|event| match event {
            SourceEvent::Fault(fault) => Some(fault),
            _ => None,
        })
        .collect();
    assert_eq!(all.len(), 1, "{events:?}");
    all[0]
}

/// Resistance of the placeholder divider for `counts`, computed by hand
/// with the formula of `convert` (independent of the decoder).
fn placeholder_ohm(counts: u32) -> f32 {
    let sensor_v = (f64::from(counts) / 1023.0 * 5.0 + 15.0) / 20.0;
    (10.0 * sensor_v / (5.0 - sensor_v)) as f32
}

/// Pressure [Pa] of each sample, used to identify rows.
pub(super) fn pressures(events: &[SourceEvent]) -> Vec<(String, f32)> {
    samples(events)
        .into_iter()
        .map(|(sensor, sample)| (sensor.to_owned(), sample.pressure_pa))
        .collect()
}

#[test]
fn header_then_row_yields_one_sample_per_finger_with_converted_values() {
    let mut decoder = decoder();
    let events = feed_text(
        &mut decoder,
        &format!("{HEADER}\n1234,512,498,530,505,511,520,87\n"),
    );
    let got = samples(&events);
    assert_eq!(got.len(), 2, "{events:?}");
    let (sensor_a, a) = got[0];
    let (sensor_b, b) = got[1];
    assert_eq!((sensor_a, sensor_b), ("finger_a", "finger_b"));
    // 512 counts: V_adc 2.502444 V, V_sensor 0.875122 V, R = 2.121571 Ω.
    assert!((a.resistances_ohm[0] - 2.121_571).abs() < 1e-6);
    assert_eq!(
        a.resistances_ohm,
        [
            placeholder_ohm(512),
            placeholder_ohm(498),
            placeholder_ohm(530)
        ]
    );
    assert_eq!(
        b.resistances_ohm,
        [
            placeholder_ohm(505),
            placeholder_ohm(511),
            placeholder_ohm(520)
        ]
    );
    assert_eq!((a.pressure_pa, b.pressure_pa), (87_000.0, 87_000.0));
    assert_eq!(a.stamp.source.as_str(), "serial-ttyACM0");
    assert_eq!((a.stamp.timestamp_ns, a.stamp.sequence), (RECEIVED_NS, 0));
    assert!(a.status.is_valid());
    a.validate().unwrap();
    assert!(matches!(&events[0], SourceEvent::Resistance { device, .. } if device == "gripper"));
}

#[test]
fn sequence_counts_good_rows_per_finger_and_skips_bad_rows() {
    let mut decoder = decoder();
    let text = format!(
        "{HEADER}\n{}\n1,2,3\n{}\n",
        row(1, [500; 6], 1),
        row(2, [500; 6], 2)
    );
    let events = feed_text(&mut decoder, &text);
    let sequences: Vec<(&str, u64)> = samples(&events)
        .into_iter()
        .map(|(sensor, s)| (sensor, s.stamp.sequence))
        .collect();
    assert_eq!(
        sequences,
        [
            ("finger_a", 0),
            ("finger_b", 0),
            ("finger_a", 1),
            ("finger_b", 1)
        ]
    );
    assert_eq!(decoder.stats().good_rows, 2);
}

#[test]
fn rows_before_the_header_are_missing_header_faults_with_line_numbers() {
    let mut decoder = decoder();
    let text = format!(
        "{}\n{}\n{HEADER}\n{}\n",
        row(1, [500; 6], 1),
        row(2, [500; 6], 2),
        row(3, [500; 6], 3)
    );
    let events = feed_text(&mut decoder, &text);
    assert_eq!(
        faults(&events),
        [
            (FaultKind::MissingHeader, Some(1)),
            (FaultKind::MissingHeader, Some(2))
        ]
    );
    assert_eq!(pressures(&events).len(), 2);
}

#[test]
fn header_lacking_columns_is_rejected_naming_the_missing_ones() {
    let mut decoder = decoder();
    let events = feed_text(&mut decoder, "t_ms,a1,a2,a3,b1,pressure\n");
    let fault = only_fault(&events);
    assert_eq!(
        (fault.kind, fault.line),
        (FaultKind::MissingHeader, Some(1))
    );
    assert!(fault.detail.contains("b2, b3"), "{}", fault.detail);
    assert_eq!(decoder.header(), None);
}

#[test]
fn header_naming_a_column_twice_is_rejected() {
    let mut decoder = decoder();
    let events = feed_text(&mut decoder, &format!("{HEADER},a1\n"));
    let fault = only_fault(&events);
    assert_eq!(fault.kind, FaultKind::MissingHeader);
    assert!(fault.detail.contains("a1 twice"), "{}", fault.detail);
}

#[test]
fn wrong_column_count_is_reported_with_line_number_and_next_row_decodes() {
    let mut decoder = decoder();
    let text = format!(
        "{HEADER}\n1,2,3\n{},9\n{}\n",
        row(1, [500; 6], 1),
        row(2, [500; 6], 2)
    );
    let events = feed_text(&mut decoder, &text);
    assert_eq!(
        faults(&events),
        [
            (FaultKind::ColumnCount, Some(2)),
            (FaultKind::ColumnCount, Some(3))
        ]
    );
    assert_eq!(pressures(&events).len(), 2);
}

#[test]
fn non_numeric_nan_and_out_of_range_fields_drop_the_row_and_name_the_column() {
    let cases = [
        ("1,500,abc,500,500,500,500,1", "a2"),
        ("1,500,500,500,NaN,500,500,1", "b1"),
        ("1,500,500,500,500,500,500,inf", "pressure"),
        ("1,500,500,500,500,500,1024,1", "b3"),
        ("1,-1,500,500,500,500,500,1", "a1"),
        ("1,0,500,500,500,500,500,1", "a1"),
        ("x1,500,500,500,500,500,500,1", "t_ms"),
        ("1,500,,500,500,500,500,1", "a2"),
    ];
    for (bad, column) in cases {
        let mut decoder = decoder();
        let events = feed_text(
            &mut decoder,
            &format!("{HEADER}\n{bad}\n{}\n", row(2, [500; 6], 2)),
        );
        assert_eq!(
            faults(&events),
            [(FaultKind::InvalidValue, Some(2))],
            "{bad}"
        );
        let fault = only_fault(&events);
        assert!(
            fault.detail.contains(&format!("{column}:")),
            "{bad}: {}",
            fault.detail
        );
        assert_eq!(pressures(&events).len(), 2, "{bad}");
    }
}

#[test]
fn header_change_mid_stream_is_reported_and_the_new_layout_is_used() {
    let mut decoder = decoder();
    let text = format!(
        "{HEADER}\n{}\npressure,b3,b2,b1,a3,a2,a1,t_ms,extra\n7,100,200,300,400,500,600,9,0\n",
        row(1, [500; 6], 1)
    );
    let events = feed_text(&mut decoder, &text);
    assert_eq!(faults(&events), [(FaultKind::HeaderChange, Some(3))]);
    let got = samples(&events);
    assert_eq!(got.len(), 4);
    assert_eq!(
        got[2].1.resistances_ohm,
        [
            placeholder_ohm(600),
            placeholder_ohm(500),
            placeholder_ohm(400)
        ]
    );
    assert_eq!(got[3].1.resistances_ohm[0], placeholder_ohm(300));
    assert_eq!(got[3].1.pressure_pa, 7_000.0);
    assert_eq!(decoder.header().unwrap().len(), 9);
}

#[test]
fn repeated_header_is_noted_as_a_reboot_not_a_fault() {
    let mut decoder = decoder();
    let text = format!(
        "{HEADER}\n{}\n{HEADER}\n{}\n",
        row(5, [500; 6], 1),
        row(1, [500; 6], 2)
    );
    let events = feed_text(&mut decoder, &text);
    assert_eq!(faults(&events), []);
    assert_eq!(decoder.stats().header_repeats, 1);
    let clock = decoder.stats().board_clock;
    assert_eq!(
        (clock.outliers, clock.rebases),
        (0, 0),
        "a header restarts the clock"
    );
    assert_eq!(pressures(&events).len(), 4);
}

#[test]
fn overlong_line_is_malformed_and_decoding_resyncs_at_the_next_newline() {
    let mut decoder = decoder();
    let huge = "9".repeat(3000);
    let text = format!("{HEADER}\n{huge}\n{}\n", row(1, [500; 6], 1));
    let mut out = Vec::new();
    for chunk in text.as_bytes().chunks(100) {
        decoder.feed(chunk, RECEIVED_NS, &mut out);
    }
    assert_eq!(faults(&out), [(FaultKind::MalformedLine, Some(2))]);
    assert_eq!(pressures(&out).len(), 2);
}

#[test]
fn non_utf8_line_is_malformed() {
    let mut decoder = decoder();
    let mut bytes = format!("{HEADER}\n").into_bytes();
    bytes.extend_from_slice(b"12,\xff\xfe,3\n");
    bytes.extend_from_slice(row(1, [500; 6], 1).as_bytes());
    bytes.push(b'\n');
    let mut out = Vec::new();
    decoder.feed(&bytes, RECEIVED_NS, &mut out);
    assert_eq!(faults(&out), [(FaultKind::MalformedLine, Some(2))]);
    assert_eq!(pressures(&out).len(), 2);
}

#[test]
fn crlf_and_lf_both_end_lines_and_blank_lines_are_ignored() {
    let mut decoder = decoder();
    let text = format!(
        "{HEADER}\r\n\r\n{}\r\n\n{}\n",
        row(1, [500; 6], 1),
        row(2, [500; 6], 2)
    );
    let events = feed_text(&mut decoder, &text);
    assert_eq!(faults(&events), []);
    assert_eq!(pressures(&events).len(), 4);
    // Blank lines still count: the next bad line is line 6.
    let events = feed_text(&mut decoder, "oops!\n");
    assert_eq!(faults(&events), [(FaultKind::ColumnCount, Some(6))]);
}

#[test]
fn end_of_stream_reports_the_partial_line_restarts_numbering_and_keeps_the_layout() {
    let mut decoder = decoder();
    let mut out = feed_text(&mut decoder, &format!("{HEADER}\n1,500,5"));
    decoder.end_of_stream(&mut out);
    assert_eq!(faults(&out), [(FaultKind::MalformedLine, Some(2))]);
    assert_eq!(decoder.stats().partial_lines_discarded, 1);
    // New stream: no header needed again, numbering from 1.
    let events = feed_text(&mut decoder, &format!("{}\nbad row\n", row(1, [500; 6], 1)));
    assert_eq!(pressures(&events).len(), 2);
    assert_eq!(faults(&events), [(FaultKind::ColumnCount, Some(2))]);
    let mut none = Vec::new();
    decoder.end_of_stream(&mut none);
    assert!(none.is_empty());
}

#[test]
fn one_pressure_column_per_finger_feeds_each_finger() {
    let mut config = BoardProfileConfig::gripper();
    config.fingers[0].pressure = "p_a".to_owned();
    config.fingers[1].pressure = "p_b".to_owned();
    config.timestamp_column = None;
    let profile = BoardProfile::try_from(config).unwrap();
    let mut decoder = BoardLineDecoder::new(profile, SourceId::new("board").unwrap(), "pty");
    let events = feed_text(
        &mut decoder,
        "a1,a2,a3,b1,b2,b3,p_a,p_b\n500,500,500,500,500,500,10,20\n",
    );
    assert_eq!(
        pressures(&events),
        [
            ("finger_a".to_owned(), 10_000.0),
            ("finger_b".to_owned(), 20_000.0)
        ]
    );
}

#[test]
fn milliohm_module_rows_convert_to_ohm() {
    let config = BoardProfileConfig {
        device: "gripper".to_owned(),
        timestamp_column: None,
        fingers: vec![FingerColumnsConfig {
            sensor: "finger_a".to_owned(),
            segments: vec!["r1".to_owned(), "r2".to_owned()],
            pressure: "kpa".to_owned(),
        }],
        segment_conversion: Some(ColumnConversion::Milliohm),
        pressure_conversion: Some(ColumnConversion::Kilopascal),
        conversions: Default::default(),
    };
    let profile = BoardProfile::try_from(config).unwrap();
    let mut decoder = BoardLineDecoder::new(profile, SourceId::new("module").unwrap(), "module");
    let events = feed_text(&mut decoder, "r1,r2,kpa\n256.7,1500.0,12.5\n");
    let got = samples(&events);
    assert_eq!(got.len(), 1);
    assert_eq!(got[0].1.resistances_ohm, [0.2567, 1.5]);
    assert_eq!(got[0].1.pressure_pa, 12_500.0);
}

#[test]
fn default_profile_uses_the_placeholder_divider() {
    let profile = BoardProfile::gripper();
    assert_eq!(
        profile.fingers()[0].segments[0].conversion,
        ColumnConversion::AdcDivider(AdcDivider::GRIPPER_PLACEHOLDER)
    );
}

// ---- property tests -------------------------------------------------------

/// One generated good row: six counts (all physical: off the rails 0 and
/// 1023) and a pressure that identifies the row.
fn good_row_text(index: usize, counts: [u32; 6]) -> String {
    row(index as u64 * 10, counts, index as u32)
}

fn counts_strategy() -> impl Strategy<Value = [u32; 6]> {
    prop::array::uniform6(1u32..=1022)
}

/// Splits `bytes` at the given cut points (taken modulo the length).
fn chunked(bytes: &[u8], cuts: &[usize]) -> Vec<Vec<u8>> {
    let mut points: Vec<usize> = cuts.iter().map(|c| c % (bytes.len() + 1)).collect();
    points.push(0);
    points.push(bytes.len());
    points.sort_unstable();
    points
        .windows(2)
        .map(|w| bytes[w[0]..w[1]].to_vec())
        .collect()
}

fn feed_chunks(decoder: &mut BoardLineDecoder, bytes: &[u8], cuts: &[usize]) -> Vec<SourceEvent> {
    let mut out = Vec::new();
    for (index, chunk) in chunked(bytes, cuts).iter().enumerate() {
        decoder.feed(chunk, index as u64, &mut out);
    }
    out
}

/// Expected (sensor, pressure) pairs of good rows identified by index.
fn expected_pressures(indices: &[usize]) -> Vec<(String, f32)> {
    indices
        .iter()
        .flat_map(|&i| {
            let pa = i as f32 * 1000.0;
            [("finger_a".to_owned(), pa), ("finger_b".to_owned(), pa)]
        })
        .collect()
}

/// A bad line and the fault kind it must produce.
#[derive(Debug, Clone)]
enum BadLine {
    Garbage(String),
    Partial {
        counts: [u32; 6],
        keep_fields: usize,
        keep_chars: usize,
    },
    ExtraColumns {
        counts: [u32; 6],
        extra: usize,
    },
    NonNumeric {
        counts: [u32; 6],
        column: usize,
        text: &'static str,
    },
    NonFinite {
        counts: [u32; 6],
        column: usize,
        text: &'static str,
    },
    OutOfRange {
        counts: [u32; 6],
        segment: usize,
        text: &'static str,
    },
    Huge(usize),
    Binary(Vec<u8>),
}

impl BadLine {
    fn kind(&self) -> FaultKind {
        match self {
            BadLine::Garbage(_) | BadLine::Partial { .. } | BadLine::ExtraColumns { .. } => {
                FaultKind::ColumnCount
            }
            BadLine::NonNumeric { .. } | BadLine::NonFinite { .. } | BadLine::OutOfRange { .. } => {
                FaultKind::InvalidValue
            }
            BadLine::Huge(_) | BadLine::Binary(_) => FaultKind::MalformedLine,
        }
    }

    fn bytes(&self) -> Vec<u8> {
        let replaced = |counts: &[u32; 6], column: usize, text: &str| {
            let mut fields: Vec<String> = good_row_text(0, *counts)
                .split(',')
                .map(str::to_owned)
                .collect();
            fields[column] = text.to_owned();
            fields.join(",").into_bytes()
        };
        match self {
            BadLine::Garbage(text) => text.clone().into_bytes(),
            BadLine::Partial {
                counts,
                keep_fields,
                keep_chars,
            } => {
                // Whole fields 0..keep_fields, then part of the next one:
                // always fewer than 8 fields.
                let text = good_row_text(0, *counts);
                let fields: Vec<&str> = text.split(',').collect();
                let mut partial = fields[..*keep_fields].join(",");
                let next = fields[*keep_fields];
                if *keep_fields > 0 {
                    partial.push(',');
                }
                partial.push_str(&next[..(*keep_chars).min(next.len())]);
                if partial.is_empty() || partial.ends_with(',') {
                    partial.push('1');
                }
                partial.into_bytes()
            }
            BadLine::ExtraColumns { counts, extra } => {
                let mut text = good_row_text(0, *counts);
                for _ in 0..*extra {
                    text.push_str(",1");
                }
                text.into_bytes()
            }
            BadLine::NonNumeric {
                counts,
                column,
                text,
            }
            | BadLine::NonFinite {
                counts,
                column,
                text,
            } => replaced(counts, *column, text),
            BadLine::OutOfRange {
                counts,
                segment,
                text,
            } => replaced(counts, 1 + *segment, text),
            BadLine::Huge(len) => vec![b'7'; *len],
            BadLine::Binary(junk) => junk.clone(),
        }
    }
}

fn bad_line_strategy() -> impl Strategy<Value = BadLine> {
    prop_oneof![
        "[a-z ]{0,12}#[!-+\\--~]{0,20}".prop_map(BadLine::Garbage),
        (counts_strategy(), 0usize..7, 0usize..5).prop_map(|(counts, keep_fields, keep_chars)| {
            BadLine::Partial {
                counts,
                keep_fields,
                keep_chars,
            }
        }),
        (counts_strategy(), 1usize..5)
            .prop_map(|(counts, extra)| BadLine::ExtraColumns { counts, extra }),
        (
            counts_strategy(),
            0usize..8,
            prop::sample::select(vec!["abc", "12a", "", "0x10", "1.2.3"])
        )
            .prop_map(|(counts, column, text)| BadLine::NonNumeric {
                counts,
                column,
                text
            }),
        (
            counts_strategy(),
            0usize..8,
            prop::sample::select(vec!["NaN", "nan", "inf", "-inf", "1e999"])
        )
            .prop_map(|(counts, column, text)| BadLine::NonFinite {
                counts,
                column,
                text
            }),
        (
            counts_strategy(),
            0usize..6,
            prop::sample::select(vec!["1024", "-1", "0", "5000"])
        )
            .prop_map(|(counts, segment, text)| BadLine::OutOfRange {
                counts,
                segment,
                text
            }),
        (1025usize..4000).prop_map(BadLine::Huge),
        prop::collection::vec(
            any::<u8>().prop_filter("no newline", |b| *b != b'\n'),
            0..200
        )
        .prop_map(|mut junk| {
            junk.insert(0, 0xff);
            BadLine::Binary(junk)
        }),
    ]
}

#[derive(Debug, Clone)]
enum Item {
    Good([u32; 6]),
    Bad(BadLine),
}

fn item_strategy() -> impl Strategy<Value = Item> {
    prop_oneof![
        3 => counts_strategy().prop_map(Item::Good),
        2 => bad_line_strategy().prop_map(Item::Bad),
    ]
}

proptest! {
    #[test]
    fn good_rows_split_at_random_chunk_boundaries_all_arrive_exactly_once_in_order(
        rows in prop::collection::vec((counts_strategy(), any::<bool>()), 1..40),
        cuts in prop::collection::vec(any::<usize>(), 0..60),
    ) {
        let mut text = format!("{HEADER}\r\n");
        for (index, (counts, crlf)) in rows.iter().enumerate() {
            text.push_str(&good_row_text(index, *counts));
            text.push_str(if *crlf { "\r\n" } else { "\n" });
        }
        let mut decoder = decoder();
        let events = feed_chunks(&mut decoder, text.as_bytes(), &cuts);
        prop_assert_eq!(faults(&events), vec![]);
        let indices: Vec<usize> = (0..rows.len()).collect();
        prop_assert_eq!(pressures(&events), expected_pressures(&indices));
        for (index, pair) in samples(&events).chunks(2).enumerate() {
            let counts = rows[index].0;
            let expected_a: Vec<f32> = counts[..3].iter().map(|&c| placeholder_ohm(c)).collect();
            let expected_b: Vec<f32> = counts[3..].iter().map(|&c| placeholder_ohm(c)).collect();
            prop_assert_eq!(&pair[0].1.resistances_ohm, &expected_a);
            prop_assert_eq!(&pair[1].1.resistances_ohm, &expected_b);
            prop_assert_eq!(pair[0].1.stamp.sequence, index as u64);
            prop_assert_eq!(pair[1].1.stamp.sequence, index as u64);
        }
    }

    #[test]
    fn injected_bad_lines_are_counted_by_kind_with_line_numbers_and_good_rows_around_them_arrive(
        items in prop::collection::vec(item_strategy(), 1..40),
        cuts in prop::collection::vec(any::<usize>(), 0..60),
    ) {
        let mut bytes = format!("{HEADER}\n").into_bytes();
        let mut expected_faults = Vec::new();
        let mut good_indices = Vec::new();
        for (index, item) in items.iter().enumerate() {
            let line = index as u64 + 2;
            match item {
                Item::Good(counts) => {
                    bytes.extend_from_slice(good_row_text(index, *counts).as_bytes());
                    good_indices.push(index);
                }
                Item::Bad(bad) => {
                    bytes.extend_from_slice(&bad.bytes());
                    expected_faults.push((bad.kind(), Some(line)));
                }
            }
            bytes.push(b'\n');
        }
        let mut decoder = decoder();
        let events = feed_chunks(&mut decoder, &bytes, &cuts);
        prop_assert_eq!(faults(&events), expected_faults.clone());
        prop_assert_eq!(pressures(&events), expected_pressures(&good_indices));
        prop_assert_eq!(decoder.stats().good_rows, good_indices.len() as u64);
        for kind in [FaultKind::ColumnCount, FaultKind::InvalidValue, FaultKind::MalformedLine] {
            let expected = expected_faults.iter().filter(|(k, _)| *k == kind).count() as u64;
            prop_assert_eq!(decoder.stats().faults_of(kind), expected);
        }
    }

    #[test]
    fn header_change_mid_stream_switches_to_the_new_column_order_without_losing_rows(
        before in prop::collection::vec(counts_strategy(), 0..10),
        after in prop::collection::vec(counts_strategy(), 1..10),
        order in Just((0..8).collect::<Vec<usize>>()).prop_shuffle(),
        cuts in prop::collection::vec(any::<usize>(), 0..30),
    ) {
        let columns: Vec<&str> = HEADER.split(',').collect();
        let permuted = |fields: &[String]| -> String {
            order.iter().map(|&i| fields[i].as_str()).collect::<Vec<_>>().join(",")
        };
        let mut text = format!("{HEADER}\n");
        for (index, counts) in before.iter().enumerate() {
            text.push_str(&good_row_text(index, *counts));
            text.push('\n');
        }
        let header: Vec<String> = columns.iter().map(|c| (*c).to_owned()).collect();
        text.push_str(&permuted(&header));
        text.push('\n');
        for (offset, counts) in after.iter().enumerate() {
            let fields: Vec<String> = good_row_text(before.len() + offset, *counts)
                .split(',')
                .map(str::to_owned)
                .collect();
            text.push_str(&permuted(&fields));
            text.push('\n');
        }
        let mut decoder = decoder();
        let events = feed_chunks(&mut decoder, text.as_bytes(), &cuts);
        let identity = order.iter().enumerate().all(|(i, &o)| i == o);
        let header_line = before.len() as u64 + 2;
        let expected_faults = if identity { vec![] } else { vec![(FaultKind::HeaderChange, Some(header_line))] };
        prop_assert_eq!(faults(&events), expected_faults);
        let indices: Vec<usize> = (0..before.len() + after.len()).collect();
        prop_assert_eq!(pressures(&events), expected_pressures(&indices));
        let all: Vec<[u32; 6]> = before.iter().chain(&after).copied().collect();
        for (pair, counts) in samples(&events).chunks(2).zip(&all) {
            let expected_a: Vec<f32> = counts[..3].iter().map(|&c| placeholder_ohm(c)).collect();
            prop_assert_eq!(&pair[0].1.resistances_ohm, &expected_a);
        }
    }
}
