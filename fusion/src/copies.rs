//! Recognising the second copy of a sample.
//!
//! A sample can reach the fusion process twice: over iceoryx2 and over
//! Zenoh while its device switches routes, the slower copy up to about a
//! second behind. A copy far behind its source's progress looks like a
//! sample of a new timeline (a replay started again) to the source's clock;
//! a run of them would re-base the clock and make the stream forget its
//! sequences, so that later copies were taken a second time. A stream
//! therefore remembers the identity (sequence and stamp) and receive time
//! of its last [`COPY_MEMORY`] samples that passed the clock, and a sample
//! with a remembered identity received within [`COPY_HORIZON_NS`] of the
//! first is a copy: counted as a duplicate before the clock sees it.
//!
//! The memory outlives a re-base (it is what a re-base must not forget),
//! and the horizon keeps a log replayed again from its start (the same
//! identities, received later by the log's length) from passing for copies.

/// Samples remembered per stream (2.56 s at 100 Hz).
pub const COPY_MEMORY: usize = 256;
/// How long after the first a copy may come [ns] (1 s).
pub const COPY_HORIZON_NS: u64 = 1_000_000_000;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Seen {
    sequence: u64,
    timestamp_ns: u64,
    received_ns: u64,
}

/// The identities of a stream's recent samples, by `sequence % COPY_MEMORY`.
#[derive(Debug, Clone)]
pub struct CopyMemory {
    slots: Box<[Option<Seen>]>,
}

impl Default for CopyMemory {
    fn default() -> Self {
        Self {
            slots: vec![None; COPY_MEMORY].into_boxed_slice(),
        }
    }
}

impl CopyMemory {
    fn slot(sequence: u64) -> usize {
        (sequence % COPY_MEMORY as u64) as usize
    }

    /// Whether the sample (`sequence`, `timestamp_ns`) received at
    /// `received_ns` is a copy of one remembered.
    pub fn is_copy(&self, sequence: u64, timestamp_ns: u64, received_ns: u64) -> bool {
        self.slots[Self::slot(sequence)].is_some_and(|seen| {
            seen.sequence == sequence
                && seen.timestamp_ns == timestamp_ns
                && received_ns.saturating_sub(seen.received_ns) <= COPY_HORIZON_NS
        })
    }

    /// Remembers a sample that is not a copy.
    pub fn remember(&mut self, sequence: u64, timestamp_ns: u64, received_ns: u64) {
        self.slots[Self::slot(sequence)] = Some(Seen {
            sequence,
            timestamp_ns,
            received_ns,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn the_same_identity_within_the_horizon_is_a_copy() {
        let mut m = CopyMemory::default();
        m.remember(7, 1000, 5 * MS);
        assert!(m.is_copy(7, 1000, 5 * MS + 900 * MS));
        assert!(!m.is_copy(7, 1001, 6 * MS), "another stamp: not a copy");
        assert!(!m.is_copy(8, 1000, 6 * MS), "another sequence: not a copy");
        assert!(
            !m.is_copy(7, 1000, 5 * MS + COPY_HORIZON_NS + 1),
            "the same identity much later: the log replayed again"
        );
    }

    #[test]
    fn a_slot_holds_the_newest_sequence_that_maps_to_it() {
        let mut m = CopyMemory::default();
        m.remember(3, 30, 0);
        m.remember(3 + COPY_MEMORY as u64, 40, 0);
        assert!(!m.is_copy(3, 30, 0), "forgotten: too old to remember");
        assert!(m.is_copy(3 + COPY_MEMORY as u64, 40, 0));
    }
}
