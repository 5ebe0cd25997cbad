//! Reconnect logic of [`SerialBoard`] driven by scripted ports.

use std::collections::VecDeque;
use std::pin::Pin;
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::Duration;

use tokio::io::ReadBuf;
use tokio::time::Instant;

use super::*;
use crate::serial::config::SerialConfig;

const HEADER: &str = "t_ms,a1,a2,a3,b1,b2,b3,pressure\n";
const INTERVAL: Duration = Duration::from_millis(5);

/// What a scripted port does on each read.
enum Step {
    Bytes(&'static [u8]),
    Fail(io::ErrorKind),
    Eof,
    Hang,
}

struct ScriptedPort {
    steps: VecDeque<Step>,
}

impl AsyncRead for ScriptedPort {
    fn poll_read(
        mut self: Pin<&mut Self>,
        _cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        match self.steps.pop_front().unwrap_or(Step::Hang) {
            Step::Bytes(bytes) => {
                buf.put_slice(bytes);
                Poll::Ready(Ok(()))
            }
            Step::Fail(kind) => Poll::Ready(Err(io::Error::new(kind, "scripted failure"))),
            Step::Eof => Poll::Ready(Ok(())),
            Step::Hang => {
                self.steps.push_front(Step::Hang);
                Poll::Pending
            }
        }
    }
}

/// Hands out scripted ports (or failures) in order and records when each
/// open was attempted.
struct ScriptedOpener {
    outcomes: VecDeque<Option<Vec<Step>>>,
    attempts: Arc<Mutex<Vec<Instant>>>,
}

impl PortOpener for ScriptedOpener {
    type Port = ScriptedPort;

    fn open(&mut self, _path: &str, baud: u32) -> io::Result<ScriptedPort> {
        assert_eq!(baud, 115_200);
        self.attempts.lock().unwrap().push(Instant::now());
        match self.outcomes.pop_front().flatten() {
            Some(steps) => Ok(ScriptedPort {
                steps: steps.into(),
            }),
            None => Err(io::Error::new(io::ErrorKind::NotFound, "no such device")),
        }
    }
}

fn board(
    outcomes: Vec<Option<Vec<Step>>>,
) -> (SerialBoard<ScriptedOpener>, Arc<Mutex<Vec<Instant>>>) {
    let attempts = Arc::new(Mutex::new(Vec::new()));
    let mut config = SerialConfig::new("/dev/ttyACM0");
    config.reconnect_interval_ms = INTERVAL.as_millis() as u64;
    let settings = SerialSettings::try_from(config).unwrap();
    let opener = ScriptedOpener {
        outcomes: outcomes.into(),
        attempts: Arc::clone(&attempts),
    };
    (
        SerialBoard::with_opener(settings, opener).with_clock(|| 42),
        attempts,
    )
}

/// Polls until `count` events arrived (or fails after 5 s).
async fn collect(board: &mut SerialBoard<ScriptedOpener>, count: usize) -> Vec<SourceEvent> {
    let mut out = Vec::new();
    tokio::time::timeout(Duration::from_secs(5), async {
        while out.len() < count {
            assert!(board.next_events(&mut out).await.unwrap());
        }
    })
    .await
    .expect("events in time");
    out
}

/// A compact view: `R:<sensor>:<sequence>` or `F:<kind>:<line>`.
fn summary(events: &[SourceEvent]) -> Vec<String> {
    events
        .iter()
        .map(|event| match event {
            SourceEvent::Resistance { sensor, sample, .. } => {
                format!("R:{sensor}:{}", sample.stamp.sequence)
            }
            SourceEvent::Fault(fault) => format!("F:{}:{:?}", fault.kind.as_str(), fault.line),
            other => format!("{other:?}"),
        })
        .collect()
}

#[tokio::test]
async fn eof_mid_line_reports_partial_line_and_disconnected_then_reconnects_and_rows_continue() {
    let (mut board, attempts) = board(vec![
        Some(vec![
            Step::Bytes(HEADER.as_bytes()),
            Step::Bytes(b"1,500,500,500,500,500,500,10\n1,50"),
            Step::Eof,
        ]),
        None,
        None,
        Some(vec![Step::Bytes(b"2,500,500,500,500,500,500,20\n")]),
    ]);
    let events = collect(&mut board, 7).await;
    assert_eq!(
        summary(&events),
        [
            "R:finger_a:0",
            "R:finger_b:0",
            "F:malformed_line:Some(3)",
            "F:disconnected:None",
            "F:reconnected:None",
            "R:finger_a:1",
            "R:finger_b:1",
        ]
    );
    let attempts = attempts.lock().unwrap();
    assert_eq!(attempts.len(), 4);
    for pair in attempts[1..].windows(2) {
        assert!(pair[1] - pair[0] >= INTERVAL, "retries wait the interval");
    }
    assert!(board.is_connected());
    assert_eq!(board.reconnects(), 1);
    assert_eq!(board.decoder_stats().partial_lines_discarded, 1);
}

#[tokio::test]
async fn read_error_is_reported_as_disconnected_and_the_port_is_reopened() {
    let (mut board, attempts) = board(vec![
        Some(vec![
            Step::Bytes(HEADER.as_bytes()),
            Step::Fail(io::ErrorKind::Interrupted),
            Step::Fail(io::ErrorKind::Other),
        ]),
        Some(vec![Step::Bytes(b"2,500,500,500,500,500,500,20\n")]),
    ]);
    let events = collect(&mut board, 4).await;
    assert_eq!(
        summary(&events),
        [
            "F:disconnected:None",
            "F:reconnected:None",
            "R:finger_a:0",
            "R:finger_b:0"
        ]
    );
    assert_eq!(attempts.lock().unwrap().len(), 2);
}

#[tokio::test]
async fn port_missing_at_start_is_reported_once_and_retried_until_it_appears() {
    let (mut board, attempts) = board(vec![
        None,
        None,
        None,
        Some(vec![
            Step::Bytes(HEADER.as_bytes()),
            Step::Bytes(b"2,500,500,500,500,500,500,20\n"),
        ]),
    ]);
    let events = collect(&mut board, 4).await;
    assert_eq!(
        summary(&events),
        [
            "F:disconnected:None",
            "F:reconnected:None",
            "R:finger_a:0",
            "R:finger_b:0"
        ]
    );
    assert_eq!(attempts.lock().unwrap().len(), 4);
    assert!(board.decoder_stats().faults.is_empty());
}

#[tokio::test]
async fn samples_carry_the_injected_receive_clock_and_the_path_source_id() {
    let (mut board, _) = board(vec![Some(vec![Step::Bytes(
        b"t_ms,a1,a2,a3,b1,b2,b3,pressure\n2,500,500,500,500,500,500,20\n",
    )])]);
    let events = collect(&mut board, 2).await;
    let SourceEvent::Resistance { sample, device, .. } = &events[0] else {
        panic!("{events:?}")
    };
    assert_eq!(device, "gripper");
    assert_eq!(sample.stamp.timestamp_ns, 42);
    assert_eq!(sample.stamp.source.as_str(), "serial-ttyACM0");
}

#[test]
fn info_names_the_port_and_both_fingers_as_finger_streams() {
    let (board, _) = board(vec![]);
    let info = board.info();
    assert_eq!(info.name, "serial /dev/ttyACM0");
    assert!(info.actuator_streams.is_empty());
    assert_eq!(
        info.finger_streams,
        [
            ("gripper".to_owned(), "finger_a".to_owned()),
            ("gripper".to_owned(), "finger_b".to_owned())
        ]
    );
}

#[tokio::test]
async fn rows_read_in_one_chunk_are_stamped_from_the_board_clock_10_ms_apart() {
    use std::sync::atomic::{AtomicU64, Ordering};
    const MS: u64 = 1_000_000;
    const START: u64 = 1_700_000_000_000_000_000;
    // Each read happens 70 ms after the previous one, 2 ms after the
    // chunk's last row was printed.
    static NOW: AtomicU64 = AtomicU64::new(START + 62 * MS);
    let (board, _) = board(vec![Some(vec![
        Step::Bytes(
            b"t_ms,a1,a2,a3,b1,b2,b3,pressure\n0,500,500,500,500,500,500,1\n10,500,500,500,500,500,500,1\n\
20,500,500,500,500,500,500,1\n30,500,500,500,500,500,500,1\n40,500,500,500,500,500,500,1\n\
50,500,500,500,500,500,500,1\n60,500,500,500,500,500,500,1\n",
        ),
        Step::Bytes(
            b"70,500,500,500,500,500,500,1\n80,500,500,500,500,500,500,1\n90,500,500,500,500,500,500,1\n\
100,500,500,500,500,500,500,1\n110,500,500,500,500,500,500,1\n120,500,500,500,500,500,500,1\n\
130,500,500,500,500,500,500,1\n",
        ),
    ])]);
    let mut board = board.with_clock(|| NOW.fetch_add(70 * MS, Ordering::SeqCst));
    let events = collect(&mut board, 28).await;
    let stamps: Vec<u64> = events
        .iter()
        .filter_map(|event| match event {
            SourceEvent::Resistance { sample, .. } => Some(sample.stamp.timestamp_ns),
            _ => None,
        })
        .collect();
    let expected: Vec<u64> = (0..14u64)
        .flat_map(|row| [START + (10 * row + 2) * MS; 2])
        .collect();
    assert_eq!(stamps, expected);
}
