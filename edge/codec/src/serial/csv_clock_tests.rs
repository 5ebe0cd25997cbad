//! Tests of the decoder's stamps from the board clock column (`t_ms`):
//! rows of one chunk, outliers and restarts, profiles without the column,
//! and both fingers of a row sharing stamp, source and sequence.

use softmesh_schema::SourceId;

use super::tests::{
    decoder, faults, feed_text, pressures, row, samples, HEADER, RECEIVED_NS, STREAM,
};
use super::*;
use crate::serial::profile::BoardProfileConfig;

#[test]
fn board_clock_going_back_without_a_header_is_kept_reported_and_re_based() {
    let mut decoder = decoder();
    let text = format!(
        "{HEADER}\n{}\n{}\n{}\n{}\n",
        row(5000, [500; 6], 1),
        row(10, [500; 6], 2),
        row(20, [500; 6], 3),
        row(30, [500; 6], 4)
    );
    let events = feed_text(&mut decoder, &text);
    assert_eq!(
        faults(&events),
        [
            (FaultKind::ClockOutlier, Some(3)),
            (FaultKind::ClockOutlier, Some(4)),
            (FaultKind::ClockRebase, Some(5))
        ]
    );
    assert_eq!(pressures(&events).len(), 8, "no row is lost");
    let stamps: Vec<u64> = samples(&events)
        .iter()
        .map(|(_, s)| s.stamp.timestamp_ns)
        .collect();
    // The rows before the re-base: the old timeline, then one step after
    // the row before, at most the receive time, so 1 ns apart here: a
    // board's stamps strictly increase, the fingers of a row share one.
    assert_eq!(stamps[0], RECEIVED_NS);
    assert_eq!(
        &stamps[2..6],
        [
            RECEIVED_NS + 1,
            RECEIVED_NS + 1,
            RECEIVED_NS + 2,
            RECEIVED_NS + 2
        ]
    );
    // The row that completed the new timeline is on it (its t_ms 30 is
    // the latest, so it maps to the receive time, then after the others).
    assert_eq!(stamps[6], RECEIVED_NS + 3);
    let clock = decoder.stats().board_clock;
    assert_eq!((clock.outliers, clock.rebases), (2, 1));
}

#[test]
fn a_t_ms_slightly_ahead_is_retracted_by_the_row_after_it_and_stamped_one_step_after_the_row_before(
) {
    let mut decoder = decoder();
    let text = format!(
        "{HEADER}\n{}\n{}\n{}\n{}\n",
        row(5000, [500; 6], 1),
        row(5010, [500; 6], 2),
        row(5100, [500; 6], 3),
        row(5020, [500; 6], 4)
    );
    let events = feed_text(&mut decoder, &text);
    assert_eq!(faults(&events), [(FaultKind::ClockOutlier, Some(5))]);
    let stamps: Vec<(f32, u64)> = samples(&events)
        .iter()
        .step_by(2)
        .map(|(_, s)| (s.pressure_pa, s.stamp.timestamp_ns))
        .collect();
    let ms = 1_000_000;
    assert_eq!(
        stamps,
        [
            (1000.0, RECEIVED_NS - 20 * ms),
            (2000.0, RECEIVED_NS - 10 * ms),
            // One step (10 ms) after the row before, which is its receive
            // time; the row after it maps there too and goes 1 ns later.
            (3000.0, RECEIVED_NS),
            (4000.0, RECEIVED_NS + 1)
        ]
    );
    let clock = decoder.stats().board_clock;
    assert_eq!(
        (clock.outliers, clock.rebases, clock.mapped_rows),
        (1, 0, 3)
    );
}

#[test]
fn rows_of_one_chunk_are_stamped_from_their_board_times() {
    let mut decoder = decoder();
    let rows: Vec<String> = (0..7)
        .map(|k| row(1000 + 10 * k, [500; 6], k as u32))
        .collect();
    let events = feed_text(&mut decoder, &format!("{HEADER}\n{}\n", rows.join("\n")));
    let got = samples(&events);
    assert_eq!(got.len(), 14);
    for (k, pair) in got.chunks(2).enumerate() {
        let expected = RECEIVED_NS - (60 - 10 * k as u64) * 1_000_000;
        assert_eq!(pair[0].1.stamp.timestamp_ns, expected, "row {k}");
        assert_eq!(pair[0].1.stamp, pair[1].1.stamp, "both fingers of row {k}");
    }
    assert_eq!(decoder.stats().board_clock.mapped_rows, 7);
}

#[test]
fn a_profile_without_a_clock_column_stamps_rows_with_their_receive_time() {
    let mut config = BoardProfileConfig::gripper();
    config.timestamp_column = None;
    let mut decoder = BoardLineDecoder::new(
        BoardProfile::try_from(config).unwrap(),
        SourceId::new("serial-ttyACM0").unwrap(),
        STREAM,
    );
    let text = "a1,a2,a3,b1,b2,b3,pressure\n500,500,500,500,500,500,1\n500,500,500,500,500,500,2\n";
    let events = feed_text(&mut decoder, text);
    let stamps: Vec<u64> = samples(&events)
        .iter()
        .map(|(_, s)| s.stamp.timestamp_ns)
        .collect();
    assert_eq!(stamps, [RECEIVED_NS; 4]);
    assert_eq!(decoder.stats().board_clock.mapped_rows, 0);
}

#[test]
fn both_fingers_of_a_row_carry_the_same_source_and_sequence_whatever_comes_between() {
    let mut decoder = decoder();
    let mut text = format!("{HEADER}\n");
    // Good rows, bad rows, a clock outlier, a repeated header, a header
    // change and a board reset interleaved.
    text += &format!("{}\n1,2\n{}\n", row(0, [500; 6], 1), row(10, [500; 6], 2));
    text += &format!("{}\n{}\n", row(999_999, [500; 6], 3), row(20, [500; 6], 4));
    text += &format!(
        "0,500,1023,500,500,500,500,1\n{HEADER}\n{}\n",
        row(0, [500; 6], 5)
    );
    text += &format!(
        "t_ms,a1,a2,a3,b1,b2,b3,pressure,extra\n{},9\n",
        row(10, [500; 6], 6)
    );
    let events = feed_text(&mut decoder, &text);
    let got = samples(&events);
    assert_eq!(got.len(), 12, "{events:?}");
    for (k, pair) in got.chunks(2).enumerate() {
        let (a, b) = (pair[0].1, pair[1].1);
        assert_eq!((pair[0].0, pair[1].0), ("finger_a", "finger_b"));
        assert_eq!(a.stamp.source, b.stamp.source);
        assert_eq!(a.stamp.sequence, k as u64);
        assert_eq!(b.stamp.sequence, k as u64);
        assert_eq!(a.stamp.timestamp_ns, b.stamp.timestamp_ns);
    }
}

#[test]
fn a_garbage_t_ms_in_a_backlog_is_stamped_between_its_neighbours_not_at_the_read() {
    // Rows 10 ms apart read 200 ms late in one chunk, the third with an
    // hour-ahead t_ms: it sits one board step after the second row, and
    // the board's stamps keep increasing.
    let mut decoder = decoder();
    let first = format!("{HEADER}\n{}\n", row(1000, [500; 6], 1));
    feed_text(&mut decoder, &first);
    let late = RECEIVED_NS + 220 * 1_000_000;
    let text = format!(
        "{}\n{}\n{}\n{}\n",
        row(1010, [500; 6], 2),
        row(1020, [500; 6], 3),
        row(3_601_030, [500; 6], 4),
        row(1040, [500; 6], 5)
    );
    let events = super::tests::feed_text_at(&mut decoder, &text, late);
    // Young timeline: the suspect is retracted by the row after it (line 6).
    assert_eq!(faults(&events), [(FaultKind::ClockOutlier, Some(6))]);
    let stamps: Vec<u64> = samples(&events)
        .iter()
        .step_by(2)
        .map(|(_, s)| s.stamp.timestamp_ns)
        .collect();
    let ms = 1_000_000;
    assert_eq!(
        stamps,
        [
            RECEIVED_NS + 10 * ms,
            RECEIVED_NS + 20 * ms,
            RECEIVED_NS + 30 * ms,
            RECEIVED_NS + 40 * ms
        ],
        "not at the read, {} ms later",
        (late - RECEIVED_NS) / ms
    );
}
