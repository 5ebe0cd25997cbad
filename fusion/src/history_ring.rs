//! The byte store behind a history: packed messages back to back in
//! fixed-size chunks, appended at the newest end and released from the
//! oldest. No allocation per message, and at most about one chunk per
//! history beyond what its kept messages take.

use std::collections::VecDeque;

/// Bytes per chunk (a larger message gets a chunk of its own size).
pub const CHUNK_BYTES: usize = 8 * 1024;

/// Where one message's bytes are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Slot {
    /// Absolute chunk number (counting every chunk ever opened).
    pub chunk: u64,
    offset: u32,
    len: u32,
}

/// Chunks of packed messages; a message never spans two chunks.
#[derive(Debug, Clone, Default)]
pub struct PackedRing {
    chunks: VecDeque<Vec<u8>>,
    /// Absolute number of `chunks[0]`.
    first_chunk: u64,
    /// A released chunk kept for the next one opened.
    spare: Option<Vec<u8>>,
}

impl PackedRing {
    /// Appends `bytes`, opening a chunk when the newest has no room.
    /// `None` for a message over 4 GiB.
    pub fn push(&mut self, bytes: &[u8]) -> Option<Slot> {
        let len = u32::try_from(bytes.len()).ok()?;
        let fits = self
            .chunks
            .back()
            .is_some_and(|c| c.capacity() - c.len() >= bytes.len());
        if !fits {
            let mut chunk = self.spare.take().unwrap_or_default();
            chunk.clear();
            chunk.reserve_exact(CHUNK_BYTES.max(bytes.len()));
            self.chunks.push_back(chunk);
        }
        let chunk_index = self.chunks.len() - 1;
        let chunk = &mut self.chunks[chunk_index];
        let offset = u32::try_from(chunk.len()).ok()?;
        chunk.extend_from_slice(bytes);
        Some(Slot {
            chunk: self.first_chunk + chunk_index as u64,
            offset,
            len,
        })
    }

    /// The bytes at `slot`, if they are still kept.
    pub fn get(&self, slot: Slot) -> Option<&[u8]> {
        let index = usize::try_from(slot.chunk.checked_sub(self.first_chunk)?).ok()?;
        let from = usize::try_from(slot.offset).ok()?;
        let to = from.checked_add(usize::try_from(slot.len).ok()?)?;
        self.chunks.get(index)?.get(from..to)
    }

    /// Releases every chunk numbered below `chunk` (all of them for
    /// `u64::MAX`).
    pub fn release_before(&mut self, chunk: u64) {
        while self.first_chunk < chunk {
            let Some(released) = self.chunks.pop_front() else {
                break;
            };
            self.first_chunk += 1;
            if self.spare.is_none() && released.capacity() == CHUNK_BYTES {
                self.spare = Some(released);
            }
        }
    }

    /// Bytes held by chunks (capacity, in use or not).
    #[cfg(test)]
    pub fn capacity_bytes(&self) -> usize {
        self.chunks.iter().map(Vec::capacity).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_read_back_until_their_chunk_is_released() {
        let mut ring = PackedRing::default();
        let slots: Vec<Slot> = (0..100u8)
            .map(|i| ring.push(&[i; 200]).expect("fits"))
            .collect();
        for (i, slot) in slots.iter().enumerate() {
            assert_eq!(ring.get(*slot), Some(&[i as u8; 200][..]));
        }
        // 200-byte messages: 40 to an 8 KiB chunk, none split.
        assert_eq!(slots[39].chunk, 0);
        assert_eq!(slots[40].chunk, 1);
        ring.release_before(slots[50].chunk);
        assert_eq!(ring.get(slots[0]), None);
        assert_eq!(ring.get(slots[50]), Some(&[50u8; 200][..]));
        assert_eq!(ring.get(slots[99]), Some(&[99u8; 200][..]));
        ring.release_before(u64::MAX);
        assert_eq!(ring.get(slots[99]), None);
        assert_eq!(ring.capacity_bytes(), 0);
    }

    #[test]
    fn a_message_larger_than_a_chunk_gets_its_own() {
        let mut ring = PackedRing::default();
        let small = ring.push(&[1; 10]).unwrap();
        let big = ring.push(&[2; CHUNK_BYTES + 1]).unwrap();
        assert_ne!(small.chunk, big.chunk);
        assert_eq!(ring.get(big).map(<[u8]>::len), Some(CHUNK_BYTES + 1));
    }

    #[test]
    fn a_long_run_holds_only_the_chunks_of_what_is_kept() {
        let mut ring = PackedRing::default();
        let mut kept = VecDeque::new();
        for i in 0..100_000u32 {
            kept.push_back(ring.push(&i.to_le_bytes().repeat(50)).unwrap());
            if kept.len() > 1_000 {
                kept.pop_front();
                ring.release_before(kept[0].chunk);
            }
        }
        // 1000 messages of 200 bytes: 25 chunks, plus the one being filled.
        assert!(
            ring.capacity_bytes() <= 27 * CHUNK_BYTES,
            "{}",
            ring.capacity_bytes()
        );
        assert_eq!(
            ring.get(kept[999]),
            Some(&99_999u32.to_le_bytes().repeat(50)[..])
        );
    }
}
