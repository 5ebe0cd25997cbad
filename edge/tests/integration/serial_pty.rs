//! `SerialBoard` against real pseudo-terminals driven by another process.
//!
//! A `python3` child owns each pty pair: it opens it, puts the slave in raw
//! mode, prints the slave path, writes the board output to the master in
//! uneven chunks and keeps the master open until its stdin is closed.
//! Having the other process own the master (rather than opening the pair
//! here and passing an fd down) means no master fd can leak into other
//! children of this test binary, so closing it really hangs the line up.
//!
//! `SerialBoard` opens the slave through a symlink, which the reconnect
//! test repoints at a fresh pty, as udev would for a re-plugged board.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::time::Duration;

use softmesh_codec::source::{Fault, FaultKind, Source, SourceEvent};
use softmesh_edge::serial::{SerialBoard, SerialConfig, SerialSettings};
use softmesh_schema::ResistanceSample;

const HEADER: &str = "t_ms,a1,a2,a3,b1,b2,b3,pressure";
const RECEIVED_NS: u64 = 7;

/// Opens a pty, prints the slave path, writes `argv[1]` to the master in
/// chunks of 1, 7, 64 and 300 bytes, then holds the master until stdin ends.
const PTY_WRITER: &str = r#"
import os, sys, tty
master, slave = os.openpty()
tty.setraw(slave)
print(os.ttyname(slave), flush=True)
data = open(sys.argv[1], "rb").read()
sizes, at, i = [1, 7, 64, 300], 0, 0
while at < len(data):
    n = sizes[i % len(sizes)]
    os.write(master, data[at:at + n])
    at, i = at + n, i + 1
sys.stdin.buffer.read()
os.close(master)
"#;

/// Like [`PTY_WRITER`], but writes `argv[1]` to the master in one write
/// *before* printing the slave path, so the whole burst is waiting in the
/// slave's input buffer when the board opens it (and is read in one chunk).
const PTY_BURST_WRITER: &str = r#"
import os, sys, tty
master, slave = os.openpty()
tty.setraw(slave)
data = open(sys.argv[1], "rb").read()
assert os.write(master, data) == len(data)
print(os.ttyname(slave), flush=True)
sys.stdin.buffer.read()
os.close(master)
"#;

/// A python3 child owning one pty pair.
struct PtyWriter {
    child: Child,
    stdin: Option<ChildStdin>,
    slave: PathBuf,
}

impl PtyWriter {
    /// Starts the writer with `payload` (staged in `scratch`).
    fn spawn(scratch: &Path, payload: &[u8]) -> Self {
        Self::spawn_script(PTY_WRITER, scratch, payload)
    }

    /// Starts `script` (one of the writers above) with `payload`.
    fn spawn_script(script: &str, scratch: &Path, payload: &[u8]) -> Self {
        let data = scratch.join(format!("payload-{}", rand_suffix()));
        std::fs::write(&data, payload).unwrap();
        let mut child = Command::new("python3")
            .arg("-c")
            .arg(script)
            .arg(&data)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("python3 is needed for the pty tests");
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let slave = PathBuf::from(line.trim());
        assert!(slave.starts_with("/dev/"), "pty writer said {line:?}");
        let stdin = child.stdin.take();
        Self {
            child,
            stdin,
            slave,
        }
    }

    /// Closes the master (the writer exits on end of stdin) and waits.
    fn hang_up(&mut self) {
        drop(self.stdin.take());
        let status = self.child.wait().unwrap();
        assert!(status.success(), "pty writer failed: {status}");
    }
}

impl Drop for PtyWriter {
    fn drop(&mut self) {
        if let Some(mut stdin) = self.stdin.take() {
            let _ = stdin.flush();
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn rand_suffix() -> u128 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos()
}

/// A fresh scratch directory for one test.
fn scratch_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "softmesh-serial-pty-{}-{test}-{}",
        std::process::id(),
        rand_suffix()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Points `link` at `target`, atomically replacing an existing link.
fn point_link(link: &Path, target: &Path) {
    let staged = link.with_extension("new");
    let _ = std::fs::remove_file(&staged);
    std::os::unix::fs::symlink(target, &staged).unwrap();
    std::fs::rename(&staged, link).unwrap();
}

/// A board on `path` stamping rows with a fixed receive time: its profile
/// ignores the `t_ms` column (no timestamp column), so these tests check
/// framing, decoding and reconnects whatever the board clock says. The
/// board-clock stamps have their own test below.
fn board_on(path: &Path) -> SerialBoard {
    let mut config = SerialConfig::new(path.to_str().unwrap());
    config.reconnect_interval_ms = 20;
    config.profile.timestamp_column = None;
    SerialBoard::new(SerialSettings::try_from(config).unwrap()).with_clock(|| RECEIVED_NS)
}

/// Polls `board` until `done` holds for the collected events (20 s limit).
async fn collect_until(
    board: &mut SerialBoard,
    out: &mut Vec<SourceEvent>,
    done: impl Fn(&[SourceEvent]) -> bool,
) {
    let wait = async {
        while !done(out) {
            assert!(board.next_events(out).await.unwrap());
        }
    };
    tokio::time::timeout(Duration::from_secs(20), wait)
        .await
        .unwrap_or_else(|_| panic!("timed out; got {out:#?}"));
}

fn samples(events: &[SourceEvent]) -> Vec<(&str, &ResistanceSample)> {
    events
        .iter()
        .filter_map(|event| match event {
            SourceEvent::Resistance { sensor, sample, .. } => Some((sensor.as_str(), sample)),
            _ => None,
        })
        .collect()
}

fn faults(events: &[SourceEvent]) -> Vec<&Fault> {
    events
        .iter()
        .filter_map(|event| match event {
            SourceEvent::Fault(fault) => Some(fault),
            _ => None,
        })
        .collect()
}

fn has_fault(events: &[SourceEvent], kind: FaultKind) -> bool {
    faults(events).iter().any(|fault| fault.kind == kind)
}

/// Counts of good row `index`: distinct per row and segment, all physical.
fn counts_of(index: usize) -> [u32; 6] {
    std::array::from_fn(|segment| 100 + ((index * 37 + segment * 101) % 900) as u32)
}

fn good_row(index: usize) -> String {
    let counts: Vec<String> = counts_of(index).iter().map(u32::to_string).collect();
    format!("{},{},{}", index * 10, counts.join(","), index)
}

/// Ω of the placeholder divider (5 V, 10 Ω, gain 20, 5 V/1023 ADC), by hand.
fn expected_ohm(counts: u32) -> f32 {
    let sensor_v = (f64::from(counts) / 1023.0 * 5.0 + 15.0) / 20.0;
    (10.0 * sensor_v / (5.0 - sensor_v)) as f32
}

/// Checks that good row `index` arrived as the `sequence`-th sample pair.
fn assert_row(pair: &[(&str, &ResistanceSample)], index: usize, sequence: u64) {
    let counts = counts_of(index);
    let (a, b) = (pair[0], pair[1]);
    assert_eq!((a.0, b.0), ("finger_a", "finger_b"));
    let ohm: Vec<f32> = counts.iter().map(|&c| expected_ohm(c)).collect();
    assert_eq!(a.1.resistances_ohm, ohm[..3], "row {index}");
    assert_eq!(b.1.resistances_ohm, ohm[3..], "row {index}");
    assert_eq!(a.1.pressure_pa, index as f32 * 1000.0);
    assert_eq!(
        (a.1.stamp.sequence, b.1.stamp.sequence),
        (sequence, sequence)
    );
    assert_eq!(a.1.stamp.timestamp_ns, RECEIVED_NS);
}

#[tokio::test]
async fn serial_rows_written_to_a_pty_by_another_process_arrive_as_samples() {
    const GOOD_ROWS: usize = 60;
    let bad_lines: [(&[u8], FaultKind); 8] = [
        (b"hello world!", FaultKind::ColumnCount),
        (b"1234,51", FaultKind::ColumnCount),
        (b"1,500,500,500,500,500,500,1,1", FaultKind::ColumnCount),
        (b"1,500,abc,500,500,500,500,1", FaultKind::InvalidValue),
        (b"1,500,500,NaN,500,500,500,1", FaultKind::InvalidValue),
        (b"1,500,500,500,500,1024,500,1", FaultKind::InvalidValue),
        (&[b'9'; 2000], FaultKind::MalformedLine),
        (b"\xff\xfe\x00\x01junk", FaultKind::MalformedLine),
    ];
    // Line 1: a row before the header; line 2: the header; then good rows
    // with a bad line after every sixth.
    let mut payload = format!("{}\r\n{HEADER}\r\n", good_row(999)).into_bytes();
    let mut expected_faults = vec![(FaultKind::MissingHeader, Some(1))];
    let mut line = 2;
    for index in 0..GOOD_ROWS {
        payload.extend_from_slice(good_row(index).as_bytes());
        payload.extend_from_slice(b"\r\n");
        line += 1;
        if index % 6 == 5 {
            let (bad, kind) = bad_lines[(index / 6) % bad_lines.len()];
            payload.extend_from_slice(bad);
            payload.extend_from_slice(b"\n");
            line += 1;
            expected_faults.push((kind, Some(line)));
        }
    }
    let scratch = scratch_dir("rows");
    let writer = PtyWriter::spawn(&scratch, &payload);
    let mut board = board_on(&writer.slave);

    let mut out = Vec::new();
    let want = 2 * GOOD_ROWS + expected_faults.len();
    collect_until(&mut board, &mut out, |events| events.len() >= want).await;

    let got = samples(&out);
    assert_eq!(got.len(), 2 * GOOD_ROWS);
    for (index, pair) in got.chunks(2).enumerate() {
        assert_row(pair, index, index as u64);
    }
    let got_faults: Vec<(FaultKind, Option<u64>)> =
        faults(&out).iter().map(|f| (f.kind, f.line)).collect();
    assert_eq!(got_faults, expected_faults);
    let stats = board.decoder_stats();
    assert_eq!(stats.good_rows, GOOD_ROWS as u64);
    for kind in [
        FaultKind::MissingHeader,
        FaultKind::ColumnCount,
        FaultKind::InvalidValue,
        FaultKind::MalformedLine,
    ] {
        let expected = expected_faults.iter().filter(|(k, _)| *k == kind).count();
        assert!(expected > 0, "every kind is exercised");
        assert_eq!(stats.faults_of(kind), expected as u64, "{kind:?}");
    }
    assert!(board.is_connected());
    drop(writer);
    let _ = std::fs::remove_dir_all(scratch);
}

#[tokio::test]
async fn pty_hang_up_reports_disconnected_and_a_new_pty_at_the_same_path_reconnects() {
    let scratch = scratch_dir("reconnect");
    let link = scratch.join("ttyBOARD");
    let first_payload = format!(
        "{HEADER}\n{}\n{}\n{}\n",
        good_row(0),
        good_row(1),
        good_row(2)
    );
    let mut first = PtyWriter::spawn(&scratch, first_payload.as_bytes());
    point_link(&link, &first.slave);
    let mut board = board_on(&link);
    assert_eq!(board.settings().source.as_str(), "serial-ttyBOARD");

    let mut out = Vec::new();
    collect_until(&mut board, &mut out, |events| samples(events).len() == 6).await;
    assert!(faults(&out).is_empty(), "{out:?}");

    first.hang_up();
    collect_until(&mut board, &mut out, |events| {
        has_fault(events, FaultKind::Disconnected)
    })
    .await;
    assert!(!board.is_connected());

    // The board comes back on a new pty, reboots and prints its header again.
    let second_payload = format!(
        "{HEADER}\n{}\n{}\n{}\n",
        good_row(3),
        good_row(4),
        good_row(5)
    );
    let second = PtyWriter::spawn(&scratch, second_payload.as_bytes());
    point_link(&link, &second.slave);
    collect_until(&mut board, &mut out, |events| samples(events).len() == 12).await;

    let kinds: Vec<FaultKind> = faults(&out).iter().map(|f| f.kind).collect();
    assert_eq!(kinds, [FaultKind::Disconnected, FaultKind::Reconnected]);
    for (index, pair) in samples(&out).chunks(2).enumerate() {
        assert_row(pair, index, index as u64);
    }
    assert_eq!(board.reconnects(), 1);
    assert_eq!(board.decoder_stats().header_repeats, 1);
    drop(second);
    let _ = std::fs::remove_dir_all(scratch);
}

#[tokio::test]
async fn rows_written_in_one_burst_get_their_own_stamps_10_ms_apart_from_t_ms() {
    const ROWS: usize = 7;
    let rows: Vec<String> = (0..ROWS)
        .map(|index| {
            let counts: Vec<String> = counts_of(index).iter().map(u32::to_string).collect();
            format!("{},{},{}", 5_000 + index * 10, counts.join(","), index)
        })
        .collect();
    let payload = format!("{HEADER}\r\n{}\r\n", rows.join("\r\n"));
    let scratch = scratch_dir("burst");
    let writer = PtyWriter::spawn_script(PTY_BURST_WRITER, &scratch, payload.as_bytes());
    let config = SerialConfig::new(writer.slave.to_str().unwrap());
    // The default profile (t_ms is the board clock) and the host's clock.
    let mut board = SerialBoard::new(SerialSettings::try_from(config).unwrap());
    let before = softmesh_edge::serial::port::system_time_ns();

    let mut out = Vec::new();
    collect_until(&mut board, &mut out, |events| {
        samples(events).len() >= 2 * ROWS
    })
    .await;
    let after = softmesh_edge::serial::port::system_time_ns();

    assert!(faults(&out).is_empty(), "{out:?}");
    let got = samples(&out);
    assert_eq!(got.len(), 2 * ROWS);
    let stamps: Vec<u64> = got
        .chunks(2)
        .map(|pair| {
            assert_eq!(pair[0].1.stamp, pair[1].1.stamp, "both fingers of a row");
            pair[0].1.stamp.timestamp_ns
        })
        .collect();
    for (index, pair) in stamps.windows(2).enumerate() {
        assert_eq!(
            pair[1] - pair[0],
            10_000_000,
            "rows {index} and {}: {stamps:?}",
            index + 1
        );
    }
    // The last row maps to when the burst was read; none is in the future.
    assert!(
        stamps[ROWS - 1] >= before && stamps[ROWS - 1] <= after,
        "{stamps:?}"
    );
    assert_eq!(board.decoder_stats().board_clock.mapped_rows, ROWS as u64);
    drop(writer);
    let _ = std::fs::remove_dir_all(scratch);
}
