//! Files that are not (or no longer) good recordings give an error or a
//! count of bad records, never a panic.

use softmesh_tools::record::{read_recording, RecordingError};

use crate::record_support::{every_kind, record_in_memory};

/// xorshift64*: deterministic bytes without a dependency.
struct Noise(u64);

impl Noise {
    fn bytes(&mut self, n: usize) -> Vec<u8> {
        (0..n)
            .map(|_| {
                self.0 ^= self.0 >> 12;
                self.0 ^= self.0 << 25;
                self.0 ^= self.0 >> 27;
                (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 56) as u8
            })
            .collect()
    }
}

#[test]
fn random_garbage_is_a_not_mcap_error_not_a_panic() {
    let mut noise = Noise(0x5eed);
    for len in [0, 1, 7, 8, 9, 100, 4096, 1 << 16] {
        let garbage = noise.bytes(len);
        assert!(
            matches!(read_recording(&garbage), Err(RecordingError::NotMcap(_))),
            "{len} random bytes"
        );
    }
}

#[test]
fn garbage_after_a_valid_magic_is_read_without_a_panic() {
    let mut noise = Noise(42);
    for len in [0, 1, 9, 100, 4096, 1 << 16] {
        let mut file = mcap::MAGIC.to_vec();
        file.extend(noise.bytes(len));
        let readout = read_recording(&file).expect("a file with the magic is read, not refused");
        assert!(
            readout.messages.is_empty(),
            "{len} bytes of noise hold no message"
        );
    }
}

#[test]
fn flipped_bytes_are_skipped_as_bad_records_and_never_invent_messages() {
    let sent = every_kind(30);
    let bytes = record_in_memory(&sent);
    let mut noise = Noise(7);
    let positions: Vec<usize> = noise
        .bytes(400)
        .chunks(4)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize % bytes.len())
        .collect();
    let mut damaged_chunks_seen = 0;
    for position in positions {
        let mut damaged = bytes.clone();
        damaged[position] ^= 0x5a;
        let Ok(readout) = read_recording(&damaged) else {
            assert!(
                position < mcap::MAGIC.len(),
                "only a damaged magic is refused"
            );
            continue;
        };
        if readout.bad > 0 {
            damaged_chunks_seen += 1;
        }
        for got in &readout.messages {
            assert!(
                sent.iter().any(|(topic, t, m)| *topic == got.topic
                    && *t == got.log_time_ns
                    && *m == got.message),
                "byte {position} flipped: a message that was never recorded came back"
            );
        }
    }
    assert!(
        damaged_chunks_seen > 0,
        "some flips land in chunk data and are counted as bad"
    );
}
