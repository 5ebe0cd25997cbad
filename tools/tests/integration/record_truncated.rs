//! A recording cut off mid-write (power loss, kill -9, full disk) still
//! gives back every message up to the cut, in order, without a panic.

use std::cell::RefCell;
use std::io::{self, Cursor, Seek, SeekFrom, Write};
use std::rc::Rc;

use softmesh_schema::AnyMessage;
use softmesh_tools::record::{read_recording, Recorder, RecordingReadout};

use crate::record_support::{every_kind, record_in_memory};

/// Asserts that `readout` holds a prefix of `sent`, in order, and returns its length.
fn assert_prefix(
    readout: &RecordingReadout,
    sent: &[(String, u64, AnyMessage)],
    what: &str,
) -> usize {
    assert!(
        readout.messages.len() <= sent.len(),
        "{what}: more messages than were written"
    );
    for (i, (got, (topic, received, msg))) in readout.messages.iter().zip(sent).enumerate() {
        assert_eq!(&got.topic, topic, "{what}: message {i}");
        assert_eq!(got.log_time_ns, *received, "{what}: message {i}");
        assert_eq!(&got.message, msg, "{what}: message {i}");
    }
    readout.messages.len()
}

/// End offsets of each chunk of a finished recording, with the log time of
/// its last message.
fn chunk_ends(bytes: &[u8]) -> Vec<(usize, u64)> {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    summary
        .chunk_indexes
        .iter()
        .map(|c| {
            (
                (c.chunk_start_offset + c.chunk_length) as usize,
                c.message_end_time,
            )
        })
        .collect()
}

#[test]
fn a_file_cut_at_half_ninety_percent_and_mid_chunk_yields_every_message_before_the_cut() {
    let sent = every_kind(300);
    let bytes = record_in_memory(&sent);
    let ends = chunk_ends(&bytes);
    assert!(
        ends.len() >= 10,
        "the fixture should span many chunks, got {}",
        ends.len()
    );
    let (third_end, _) = ends[2];
    let (fourth_end, _) = ends[3];
    let cuts = [
        ("50 %", bytes.len() / 2),
        ("90 %", bytes.len() * 9 / 10),
        ("mid chunk", (third_end + fourth_end) / 2),
        ("right after a chunk", third_end),
        ("one byte short of a chunk", fourth_end - 1),
        ("header only", 30),
        ("one byte short of the end", bytes.len() - 1),
    ];
    for (what, cut) in cuts {
        let readout = read_recording(&bytes[..cut]).unwrap();
        assert!(
            readout.truncated,
            "{what}: a cut file is reported as truncated"
        );
        assert_eq!(readout.bad, 0, "{what}: cutting damages no complete record");
        let got = assert_prefix(&readout, &sent, what);
        let complete_before_cut = ends
            .iter()
            .filter(|(end, _)| *end <= cut)
            .map(|(_, last_log)| sent.iter().filter(|(_, t, _)| t <= last_log).count())
            .max()
            .unwrap_or(0);
        assert!(
            got >= complete_before_cut,
            "{what} (byte {cut}): recovered {got}, but {complete_before_cut} lie in complete chunks"
        );
    }
}

#[test]
fn cutting_a_small_recording_at_every_byte_never_panics_and_yields_a_prefix() {
    let sent = every_kind(1);
    let bytes = record_in_memory(&sent);
    let mut last = 0;
    for cut in 0..bytes.len() {
        match read_recording(&bytes[..cut]) {
            Ok(readout) => {
                assert!(readout.truncated, "cut at {cut}");
                let got = assert_prefix(&readout, &sent, &format!("cut at {cut}"));
                assert!(
                    got >= last,
                    "a longer file never yields fewer messages (cut at {cut})"
                );
                last = got;
            }
            Err(_) => assert!(
                cut < mcap::MAGIC.len(),
                "only a cut inside the magic is an error"
            ),
        }
    }
    let whole = read_recording(&bytes).unwrap();
    assert!(!whole.truncated);
    assert_eq!(whole.messages.len(), sent.len());
}

/// An output whose bytes can be looked at while the recorder still writes:
/// the state of the disk at the moment of a crash.
#[derive(Clone, Default)]
struct Disk(Rc<RefCell<Cursor<Vec<u8>>>>);

impl Disk {
    fn snapshot(&self) -> Vec<u8> {
        self.0.borrow().get_ref().clone()
    }
}

impl Write for Disk {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.0.borrow_mut().write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Seek for Disk {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.0.borrow_mut().seek(pos)
    }
}

#[test]
fn a_recording_that_crashes_mid_chunk_replays_everything_flushed_before() {
    let sent = every_kind(40);
    let (flushed, unflushed) = sent.split_at(200);
    let disk = Disk::default();
    let mut recorder = Recorder::new(disk.clone()).unwrap();
    for (i, (topic, received, msg)) in flushed.iter().enumerate() {
        recorder.record(topic, *received, msg).unwrap();
        if i % 25 == 24 {
            recorder.flush().unwrap();
        }
    }
    recorder.flush().unwrap();
    for (topic, received, msg) in &unflushed[..50] {
        recorder.record(topic, *received, msg).unwrap();
    }
    let at_crash = disk.snapshot();
    std::mem::forget(recorder); // the process dies: no finish, no summary
    let readout = read_recording(&at_crash).unwrap();
    assert!(readout.truncated);
    assert_eq!(readout.bad, 0);
    let got = assert_prefix(&readout, &sent, "crash");
    assert!(
        got >= flushed.len(),
        "recovered {got} of the {} flushed messages",
        flushed.len()
    );
}
