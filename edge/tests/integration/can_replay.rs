//! candump replay through the `Source` interface.

use std::time::{Duration, Instant};

use softmesh_codec::can::{encode_board_frame, BoardFrame, CanDecoder, CanMapping};
use softmesh_codec::source::{FaultKind, Source, SourceEvent};
use softmesh_edge::can::{CandumpReplay, ReplayPace};

const T0_NS: u64 = 1_702_468_800_000_000_000;

fn decoder() -> CanDecoder {
    CanDecoder::new("test.log", CanMapping::joint("j1", &[1, 2]).unwrap())
}

/// A candump line for board `node` at `T0 + offset_us`.
fn board_line(offset_us: u64, node: u8, seq: u8) -> String {
    let frame = encode_board_frame(&BoardFrame {
        node,
        pressure_kpa: f64::from(seq) / 10.0,
        range_mm: 50.0,
        seq,
        status: 0,
    });
    let hex: String = frame.payload().iter().map(|b| format!("{b:02X}")).collect();
    let t_ns = T0_NS + offset_us * 1_000;
    format!(
        "({}.{:06}) can0 {:03X}#{hex} R",
        t_ns / 1_000_000_000,
        t_ns % 1_000_000_000 / 1_000,
        frame.id
    )
}

/// `n` frames alternating nodes 1 and 2, `step_us` apart.
fn good_log(n: usize, step_us: u64) -> Vec<String> {
    (0..n)
        .map(|i| board_line(i as u64 * step_us, 1 + (i % 2) as u8, (i / 2) as u8))
        .collect()
}

async fn drain(source: &mut impl Source) -> Vec<SourceEvent> {
    let mut out = Vec::new();
    while source.next_events(&mut out).await.unwrap() {}
    out
}

fn samples(events: &[SourceEvent]) -> Vec<(String, u64, u64)> {
    events
        .iter()
        .filter_map(|e| match e {
            SourceEvent::Actuator { sensor, sample, .. } => Some((
                sensor.clone(),
                sample.stamp.timestamp_ns,
                sample.stamp.sequence,
            )),
            _ => None,
        })
        .collect()
}

fn faults(events: &[SourceEvent]) -> Vec<(FaultKind, Option<u64>)> {
    events
        .iter()
        .filter_map(|e| match e {
            SourceEvent::Fault(f) => Some((f.kind, f.line)),
            _ => None,
        })
        .collect()
}

#[tokio::test]
async fn replay_as_fast_as_possible_yields_every_frame_in_order_with_log_timestamps() {
    let log = good_log(50, 10_000).join("\n");
    let mut replay = CandumpReplay::from_bytes(
        "mem",
        log.as_bytes(),
        decoder(),
        ReplayPace::AsFastAsPossible,
    )
    .unwrap();
    assert_eq!(
        replay.info().actuator_streams,
        vec![("j1".into(), "a1".into()), ("j1".into(), "a2".into())]
    );
    let events = drain(&mut replay).await;
    let got = samples(&events);
    assert_eq!(got.len(), 50);
    for (i, (sensor, ts, seq)) in got.iter().enumerate() {
        assert_eq!(sensor, &format!("a{}", 1 + i % 2));
        assert_eq!(*ts, T0_NS + i as u64 * 10_000_000);
        assert_eq!(*seq, (i / 2) as u64);
    }
    assert!(faults(&events).is_empty());
    // Ended for good.
    let mut more = Vec::new();
    assert!(!replay.next_events(&mut more).await.unwrap());
    assert!(more.is_empty());
}

#[tokio::test]
async fn replay_at_recorded_pace_and_speed_10_takes_about_the_log_time_over_10() {
    // 20 frames 20 ms apart: 380 ms of log, 38 ms at speed 10.
    let log = good_log(20, 20_000).join("\n");
    let pace = ReplayPace::Recorded { speed: 10.0 };
    let mut replay = CandumpReplay::from_bytes("mem", log.as_bytes(), decoder(), pace).unwrap();
    let started = Instant::now();
    let events = drain(&mut replay).await;
    let elapsed = started.elapsed();
    let got = samples(&events);
    assert_eq!(got.len(), 20);
    assert!(got.windows(2).all(|w| w[0].1 < w[1].1), "in log order");
    let expected = Duration::from_millis(38);
    assert!(
        elapsed >= expected / 2,
        "replay took {elapsed:?}, expected about {expected:?}"
    );
}

#[tokio::test]
async fn malformed_lines_are_counted_with_line_numbers_while_good_lines_decode() {
    let good = good_log(8, 1_000);
    let bad = [
        "1702468800.000100) can0 101#000000000000", // missing paren
        "(1702468800.000200) can0 101#0000XX000000", // bad hex
        "(1702468800.000300) can0 101#00000",       // odd hex length
        "(1702468800.000400) can0 101#000000000000000000", // > 8 data bytes
        "(1702468800.000500) can0 FFF#000000000000", // id out of range
        "%%% garbage %%%",
        "() can0 101#000000000000",                    // empty timestamp
        "(1702468800.000600) can0 101##1000000000000", // CAN FD
    ];
    // Interleave: good, bad, good, bad, ... and one blank line.
    let mut lines = Vec::new();
    for (i, g) in good.iter().enumerate() {
        lines.push(g.clone());
        if let Some(b) = bad.get(i) {
            lines.push((*b).to_owned());
        }
    }
    lines.insert(3, String::new());
    let log = lines.join("\n");
    let mut replay = CandumpReplay::from_bytes(
        "mem",
        log.as_bytes(),
        decoder(),
        ReplayPace::AsFastAsPossible,
    )
    .unwrap();
    let events = drain(&mut replay).await;

    assert_eq!(samples(&events).len(), 8, "every good line decodes");
    let expected_lines: Vec<u64> = bad
        .iter()
        .map(|b| 1 + lines.iter().position(|l| l == b).unwrap() as u64)
        .collect();
    let got = faults(&events);
    let got_lines: Vec<u64> = got.iter().map(|(_, line)| line.unwrap()).collect();
    assert_eq!(got_lines, expected_lines);
    let kinds: Vec<FaultKind> = got.iter().map(|(kind, _)| *kind).collect();
    let mut want = vec![FaultKind::MalformedLine; 7];
    want.push(FaultKind::BadFrame);
    assert_eq!(kinds, want);
    for event in &events {
        if let SourceEvent::Fault(f) = event {
            assert_eq!(f.stream, "test.log");
            assert!(!f.detail.is_empty());
        }
    }
}

#[tokio::test]
async fn replay_of_a_missing_file_is_an_io_error() {
    let result = CandumpReplay::open(
        "/nonexistent/softmesh.log",
        decoder(),
        ReplayPace::AsFastAsPossible,
    );
    assert!(matches!(
        result,
        Err(softmesh_codec::source::SourceError::Io { .. })
    ));
}
