//! Tests of [`BoardClock`]: per-row stamps from the board clock, wraps,
//! restarts and outliers.

use super::*;

const MS: u64 = 1_000_000;
/// Host time when the board's clock read 0 [ns].
const HOST_AT_BOARD_ZERO: u64 = 1_700_000_000_000_000_000;

/// Judges a chunk of rows (board times in ms) received at `received_ns`
/// and stamps them, as the decoder does: `None` for a row stamped with its
/// receive time.
fn chunk(clock: &mut BoardClock, received_ns: u64, t_ms: &[f64]) -> Vec<(Option<u64>, ClockNote)> {
    let mut judged: Vec<(RowTime, ClockNote)> = Vec::new();
    for &t in t_ms {
        let (time, note) = clock.judge(received_ns, t);
        // A retracted row of this chunk keeps its receive time.
        if let ClockNote::Retracted {
            board_ns, epoch, ..
        } = note
        {
            let retracted = RowTime::Board { board_ns, epoch };
            if let Some(row) = judged.iter_mut().rev().find(|(time, _)| *time == retracted) {
                row.0 = RowTime::Received;
            }
        }
        judged.push((time, note));
    }
    judged
        .into_iter()
        .map(|(time, note)| match time {
            RowTime::Board { board_ns, epoch } => (Some(clock.stamp(board_ns, epoch)), note),
            RowTime::Received => (None, note),
        })
        .collect()
}

fn stamps(rows: &[(Option<u64>, ClockNote)]) -> Vec<u64> {
    rows.iter()
        .map(|(stamp, _)| stamp.expect("mapped"))
        .collect()
}

/// Host time of board time `t_ms` plus a transport delay of `delay_ms`.
fn host(t_ms: u64, delay_ms: u64) -> u64 {
    HOST_AT_BOARD_ZERO + (t_ms + delay_ms) * MS
}

#[test]
fn rows_of_one_chunk_get_stamps_as_far_apart_as_their_board_times() {
    let mut clock = BoardClock::new();
    // Seven rows of 10 ms, read at once 2 ms after the last was printed.
    let rows = chunk(
        &mut clock,
        host(1060, 2),
        &[1000., 1010., 1020., 1030., 1040., 1050., 1060.],
    );
    let got = stamps(&rows);
    let expected: Vec<u64> = (0..7).map(|k| host(1000 + 10 * k, 2)).collect();
    assert_eq!(got, expected);
    assert!(rows.iter().all(|(_, note)| *note == ClockNote::Steady));
    assert_eq!(clock.stats().mapped_rows, 7);
}

#[test]
fn jittery_chunks_map_every_row_within_the_jitter_of_its_true_time() {
    let mut clock = BoardClock::new();
    let mut last = 0;
    for chunk_index in 0..50u64 {
        let t: Vec<u64> = (0..7).map(|k| chunk_index * 70 + k * 10).collect();
        // Delay of the chunk's last row: 1 to 5 ms, changing every chunk.
        let delay = 1 + (chunk_index * 7) % 5;
        let received = host(*t.last().unwrap(), delay);
        let t_ms: Vec<f64> = t.iter().map(|&t| t as f64).collect();
        let got = stamps(&chunk(&mut clock, received, &t_ms));
        for (stamp, &t) in got.iter().zip(&t) {
            assert!(*stamp > last, "stamps strictly increase");
            last = *stamp;
            if chunk_index > 0 {
                // The smallest delay seen (1 ms) is the one kept.
                let ideal = host(t, 1);
                assert!(stamp.abs_diff(ideal) < MS, "row {t}: {stamp} vs {ideal}");
            }
        }
        assert_eq!(got[1] - got[0], 10 * MS);
    }
}

#[test]
fn a_backlog_read_at_once_keeps_its_spacing_and_ends_at_the_receive_time() {
    let mut clock = BoardClock::new();
    let t_ms: Vec<f64> = (0..100).map(|k| f64::from(k) * 10.0).collect();
    let received = host(990, 0);
    let got = stamps(&chunk(&mut clock, received, &t_ms));
    assert_eq!(*got.last().unwrap(), received);
    assert_eq!(got[0], host(0, 0));
    assert!(got.windows(2).all(|w| w[1] - w[0] == 10 * MS));
}

#[test]
fn late_rows_after_a_stall_do_not_move_the_estimate() {
    let mut clock = BoardClock::new();
    chunk(&mut clock, host(100, 1), &[90., 100.]);
    let offset = clock.offset_ns();
    // The host stalled: rows printed at 110..=150 ms are read 300 ms late.
    let late = chunk(&mut clock, host(150, 300), &[110., 120., 130., 140., 150.]);
    assert_eq!(
        stamps(&late),
        vec![
            host(110, 1),
            host(120, 1),
            host(130, 1),
            host(140, 1),
            host(150, 1)
        ]
    );
    assert_eq!(clock.offset_ns(), offset);
    assert_eq!(clock.stats().outliers, 0);
}

#[test]
fn the_u32_millisecond_wrap_continues_the_timeline() {
    let mut clock = BoardClock::new();
    let top = (WRAP_MS - 20) as f64;
    let before = stamps(&chunk(&mut clock, host(0, 2), &[top - 10.0, top]));
    // 20 ms later the counter passed 2^32 and reads 0, then 10.
    let after = chunk(&mut clock, host(30, 2), &[top + 10.0, 0.0, 10.0]);
    assert_eq!(after[1].1, ClockNote::Wrapped);
    let after = stamps(&after);
    let all: Vec<u64> = before.into_iter().chain(after).collect();
    assert!(all.windows(2).all(|w| w[1] - w[0] == 10 * MS), "{all:?}");
    let stats = clock.stats();
    assert_eq!((stats.wraps, stats.outliers, stats.rebases), (1, 0, 0));
    // The unwrapped timeline goes on: the next row is not another wrap.
    let next = stamps(&chunk(&mut clock, host(40, 2), &[20.0]));
    assert_eq!(next[0] - all[all.len() - 1], 10 * MS);
}

#[test]
fn one_garbage_board_time_is_an_outlier_stamped_at_receive_time_and_moves_nothing() {
    for garbage in [99_999_999.0, 0.0, -5.0, 1e300, 6_000.0, 5_025.0] {
        let mut clock = BoardClock::new();
        // Past its first second: the 100 ms bound applies.
        chunk(&mut clock, host(3_000, 2), &[3_000.0]);
        let before = stamps(&chunk(
            &mut clock,
            host(5_020, 2),
            &[5_000.0, 5_010.0, 5_020.0],
        ));
        let offset = clock.offset_ns();
        let rows = chunk(
            &mut clock,
            host(5_050, 2),
            &[5_030.0, garbage, 5_040.0, 5_050.0],
        );
        assert_eq!(rows[1].0, None, "garbage {garbage} stamped by receive time");
        assert!(
            matches!(rows[1].1, ClockNote::Outlier(_)),
            "{:?}",
            rows[1].1
        );
        let good: Vec<u64> = [&rows[0], &rows[2], &rows[3]]
            .iter()
            .map(|(stamp, _)| stamp.unwrap())
            .collect();
        assert_eq!(
            good,
            vec![host(5_030, 2), host(5_040, 2), host(5_050, 2)],
            "garbage {garbage}"
        );
        assert_eq!(before[2], host(5_020, 2));
        assert_eq!(clock.offset_ns(), offset);
        let stats = clock.stats();
        assert_eq!((stats.outliers, stats.rebases), (1, 0), "garbage {garbage}");
    }
}

#[test]
fn a_board_reset_without_a_header_re_bases_after_agreeing_rows() {
    let mut clock = BoardClock::new();
    chunk(&mut clock, host(60_000, 2), &[59_990.0, 60_000.0]);
    // The board reset: its clock restarts at 0 while the host goes on.
    let new_zero = host(60_050, 0);
    let rows = chunk(
        &mut clock,
        new_zero + 42 * MS,
        &[0.0, 10.0, 20.0, 30.0, 40.0],
    );
    assert_eq!(rows[0].0, None);
    assert_eq!(rows[1].0, None);
    assert!(
        matches!(rows[2].1, ClockNote::Rebased(_)),
        "{:?}",
        rows[2].1
    );
    let mapped: Vec<u64> = rows[2..].iter().map(|(s, _)| s.unwrap()).collect();
    assert_eq!(
        mapped,
        vec![new_zero + 22 * MS, new_zero + 32 * MS, new_zero + 42 * MS]
    );
    let stats = clock.stats();
    assert_eq!((stats.outliers, stats.rebases), (2, 1));
    // The new timeline holds for later chunks.
    let next = stamps(&chunk(&mut clock, new_zero + 53 * MS, &[50.0]));
    assert_eq!(next, vec![new_zero + 52 * MS]);
}

#[test]
fn rows_judged_before_a_re_base_keep_the_old_timeline() {
    let mut clock = BoardClock::new();
    chunk(&mut clock, host(1_000, 2), &[990.0, 1_000.0]);
    // One chunk: a row of the old timeline, then the board resets.
    let rows = chunk(&mut clock, host(1_050, 2), &[1_010.0, 0.0, 10.0, 20.0]);
    assert_eq!(rows[0].0, Some(host(1_010, 2)));
    assert!(matches!(rows[3].1, ClockNote::Rebased(_)));
    assert_eq!(rows[3].0, Some(host(1_050, 2)));
}

#[test]
fn restart_takes_the_next_row_as_it_is() {
    let mut clock = BoardClock::new();
    chunk(&mut clock, host(10_000, 2), &[10_000.0]);
    clock.restart();
    let new_zero = host(10_500, 0);
    let rows = chunk(&mut clock, new_zero + 12 * MS, &[0.0, 10.0]);
    assert_eq!(stamps(&rows), vec![new_zero + 2 * MS, new_zero + 12 * MS]);
    assert_eq!(clock.stats().outliers, 0);
}

#[test]
fn stamps_never_go_back_when_the_estimate_improves() {
    let mut clock = BoardClock::new();
    // First read slow (60 ms), the next fast (1 ms): the offset drops by
    // 59 ms, more than the 10 ms between the rows.
    let first = stamps(&chunk(&mut clock, host(0, 60), &[0.0]));
    let second = stamps(&chunk(&mut clock, host(10, 1), &[10.0]));
    assert_eq!(first, vec![host(0, 60)]);
    assert_eq!(second, vec![host(0, 60) + 1]);
    // Once the board time has passed the early stamps, rows map freely.
    let third = stamps(&chunk(&mut clock, host(100, 1), &[100.0]));
    assert_eq!(third, vec![host(100, 1)]);
}

#[test]
fn a_garbage_time_slightly_ahead_is_retracted_when_the_next_row_goes_back() {
    for (split, garbage) in [(false, 5_100.0), (true, 5_100.0), (false, 5_080.0)] {
        let mut clock = BoardClock::new();
        chunk(&mut clock, host(5_020, 2), &[5_000.0, 5_010.0, 5_020.0]);
        let offset = clock.offset_ns();
        // The garbage row ends its chunk (split) or sits inside one.
        let rows = if split {
            let mut first = chunk(&mut clock, host(5_030, 2), &[5_030.0, garbage]);
            first.extend(chunk(&mut clock, host(5_050, 2), &[5_040.0, 5_050.0]));
            first
        } else {
            chunk(
                &mut clock,
                host(5_050, 2),
                &[5_030.0, garbage, 5_040.0, 5_050.0],
            )
        };
        assert!(
            matches!(rows[2].1, ClockNote::Retracted { .. }),
            "garbage {garbage}, split {split}: {rows:?}"
        );
        let good: Vec<u64> = [&rows[0], &rows[2], &rows[3]]
            .iter()
            .map(|(stamp, _)| stamp.unwrap())
            .collect();
        assert_eq!(good, vec![host(5_030, 2), host(5_040, 2), host(5_050, 2)]);
        if split {
            // Already stamped with its chunk: the garbage row was that
            // chunk's newest, so it sits at its receive time (1 ns after
            // its chunk-mate read at the same time: stamps strictly increase).
            assert_eq!(rows[1].0, Some(host(5_030, 2) + 1));
        } else {
            assert_eq!(rows[1].0, None, "stamped with its receive time");
        }
        assert_eq!(clock.offset_ns(), offset);
        let stats = clock.stats();
        assert_eq!((stats.outliers, stats.rebases), (1, 0));
    }
}

#[test]
fn a_fast_row_ahead_of_a_slow_first_read_is_confirmed_by_the_next() {
    let mut clock = BoardClock::new();
    chunk(&mut clock, host(0, 60), &[0.0]);
    chunk(&mut clock, host(10, 1), &[10.0]);
    let rows = chunk(&mut clock, host(20, 1), &[20.0]);
    assert_eq!(rows[0].1, ClockNote::Steady);
    assert_eq!(clock.stats().outliers, 0);
    // The faster delay (1 ms) is the estimate now.
    assert_eq!(clock.offset_ns(), Some(i128::from(host(0, 1))));
}

#[test]
fn a_young_timeline_takes_a_backlog_read_in_pieces() {
    let mut clock = BoardClock::new();
    // 400 ms of rows buffered before the port was opened, read in four
    // pieces a microsecond apart: later pieces lead the first estimate.
    let now = host(390, 1);
    let mut all = Vec::new();
    for piece in 0..4u64 {
        let t: Vec<f64> = (0..10).map(|k| ((piece * 10 + k) * 10) as f64).collect();
        all.extend(chunk(&mut clock, now + piece * 1_000, &t));
    }
    assert!(all
        .iter()
        .all(|(stamp, note)| stamp.is_some() && *note == ClockNote::Steady));
    assert_eq!(clock.stats().outliers, 0);
}

#[test]
fn past_its_first_second_a_timeline_bounds_rows_by_the_earlier_estimate() {
    let mut clock = BoardClock::new();
    for k in 0..=110u64 {
        chunk(&mut clock, host(k * 10, 1), &[(k * 10) as f64]);
    }
    // 150 ms ahead of where the board can be: an outlier, even though it
    // is the only row of its chunk.
    let rows = chunk(&mut clock, host(1_110, 1), &[1_260.0]);
    assert_eq!(rows[0].0, None);
    assert!(matches!(rows[0].1, ClockNote::Outlier(_)));
}
