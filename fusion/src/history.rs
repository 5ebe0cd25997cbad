//! Bounded, time-keyed history of one fused output, with lookup at any time.

use std::collections::VecDeque;

use crate::history_pack::{pack_into, unpack, SourceTable};
use crate::history_ring::{PackedRing, Slot};
use crate::interpolate::interpolate;
use crate::output::FusedMessage;

/// Most entries one history holds, whatever its time window.
pub const MAX_HISTORY_ENTRIES: usize = 16_384;

/// Why a history has no answer for a time.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum HistoryError {
    /// Nothing has been recorded yet.
    #[error("no {kind} has been fused for device {device:?} yet")]
    Empty { device: String, kind: String },
    /// The time is before the oldest entry still kept.
    #[error(
        "time {t_ns} ns is before the oldest {kind} of {device:?} still kept ({oldest_ns} ns); \
         the history covers only the last history_s"
    )]
    BeforeOldest {
        device: String,
        kind: String,
        t_ns: u64,
        oldest_ns: u64,
    },
    /// A kept entry could not be read back (a softmesh bug: please report).
    #[error("the {kind} of {device:?} kept at {t_ns} ns could not be read back")]
    Unreadable {
        device: String,
        kind: String,
        t_ns: u64,
    },
}

/// Where one kept message is.
#[derive(Debug, Clone)]
enum Kept {
    /// Packed on the history's ring.
    Packed(Slot),
    /// Whole: its sources did not fit the table, or it arrived out of order
    /// (the ring only grows at its newest end).
    Whole(Box<FusedMessage>),
}

/// Fused messages of one (device, kind), ordered by timestamp.
///
/// Messages arriving in time order (almost all) are packed (see
/// [`crate::history_pack`]) back to back onto a [`PackedRing`]: about 200
/// bytes for a pose instead of 600 and no allocation per message, so ten
/// seconds of a 100-joint robot fit in tens of MiB.
#[derive(Debug, Clone)]
pub struct History {
    device: String,
    kind: String,
    window_ns: u64,
    max_entries: usize,
    sources: SourceTable,
    entries: VecDeque<(u64, Kept)>,
    ring: PackedRing,
    /// Reused by [`History::record`] while packing.
    scratch: Vec<u8>,
    /// The newest instant recorded again (a degraded repeat of the newest
    /// output): what is believed now, while the entry keeps what was
    /// fused then. Cleared by a newer entry.
    restated: Option<FusedMessage>,
}

impl History {
    /// A history keeping entries no older than `window_ns` before the newest,
    /// and at most `max_entries` of them (at least 1).
    pub fn new(device: &str, kind: &str, window_ns: u64, max_entries: usize) -> Self {
        Self {
            device: device.to_owned(),
            kind: kind.to_owned(),
            window_ns,
            max_entries: max_entries.max(1),
            sources: SourceTable::default(),
            entries: VecDeque::new(),
            ring: PackedRing::default(),
            scratch: Vec::new(),
            restated: None,
        }
    }

    /// Number of entries kept.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether nothing is kept.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Timestamp of the oldest entry kept.
    pub fn oldest_ns(&self) -> Option<u64> {
        self.entries.front().map(|(t, _)| *t)
    }

    /// Records a message at its stamp's timestamp (replacing one at the same
    /// time), then drops what fell out of the window or over the bound.
    pub fn record(&mut self, message: &FusedMessage) {
        let t = message.stamp().timestamp_ns;
        // Almost always the newest: append without searching.
        if self.entries.back().is_none_or(|(newest, _)| *newest < t) {
            let kept = self.pack_onto_ring(message);
            self.entries.push_back((t, kept));
            self.restated = None;
            self.trim();
            return;
        }
        let at = self.entries.partition_point(|(e, _)| *e < t);
        match self.entries.get(at) {
            // An instant already held keeps what was fused then; a
            // re-statement of the newest one is what is believed now.
            Some(entry) if entry.0 == t => {
                if at + 1 == self.entries.len() {
                    self.restated = Some(message.clone());
                }
            }
            _ => {
                let kept = Kept::Whole(Box::new(message.clone()));
                self.entries.insert(at, (t, kept));
            }
        }
        self.trim();
    }

    /// Packs `message` at the ring's end, or keeps it whole when its sources
    /// do not fit the table.
    fn pack_onto_ring(&mut self, message: &FusedMessage) -> Kept {
        self.scratch.clear();
        pack_into(message, &mut self.sources, &mut self.scratch)
            .and_then(|()| self.ring.push(&self.scratch))
            .map_or_else(|| Kept::Whole(Box::new(message.clone())), Kept::Packed)
    }

    fn trim(&mut self) {
        let Some(newest) = self.entries.back().map(|(t, _)| *t) else {
            return;
        };
        let horizon = newest.saturating_sub(self.window_ns);
        while self.entries.front().is_some_and(|(t, _)| *t < horizon)
            || self.entries.len() > self.max_entries
        {
            self.entries.pop_front();
        }
        // Packed entries lie on the ring in entry order: every chunk before
        // the first one still kept is free.
        let first_kept = self
            .entries
            .iter()
            .find_map(|(_, kept)| match kept {
                Kept::Packed(slot) => Some(slot.chunk),
                Kept::Whole(_) => None,
            })
            .unwrap_or(u64::MAX);
        self.ring.release_before(first_kept);
    }

    /// The newest message, as believed now (a degraded repeat of it, if
    /// one was recorded).
    pub fn latest(&self) -> Option<FusedMessage> {
        if let Some(restated) = &self.restated {
            return Some(restated.clone());
        }
        self.entries
            .len()
            .checked_sub(1)
            .and_then(|i| self.entry(i).ok())
            .map(|(_, m)| m)
    }

    /// The entry at `index`, whole.
    fn entry(&self, index: usize) -> Result<(u64, FusedMessage), HistoryError> {
        let (t, kept) = &self.entries[index];
        let message = match kept {
            Kept::Whole(message) => Some((**message).clone()),
            Kept::Packed(slot) => self
                .ring
                .get(*slot)
                .and_then(|bytes| unpack(bytes, *t, &self.sources)),
        };
        message
            .map(|m| (*t, m))
            .ok_or_else(|| HistoryError::Unreadable {
                device: self.device.clone(),
                kind: self.kind.clone(),
                t_ns: *t,
            })
    }

    /// The message at `t_ns` and its age: the entry at exactly `t_ns` (what
    /// was fused then, even if since repeated as degraded), interpolated
    /// between the two entries around it (age: time since the older one),
    /// the newest as believed now with its age after it, an error before
    /// the oldest.
    pub fn at(&self, t_ns: u64) -> Result<(FusedMessage, u64), HistoryError> {
        let (Some(oldest), Some(newest_ns)) = (
            self.entries.front().map(|(t, _)| *t),
            self.entries.back().map(|(t, _)| *t),
        ) else {
            return Err(HistoryError::Empty {
                device: self.device.clone(),
                kind: self.kind.clone(),
            });
        };
        if t_ns < oldest {
            return Err(HistoryError::BeforeOldest {
                device: self.device.clone(),
                kind: self.kind.clone(),
                t_ns,
                oldest_ns: oldest,
            });
        }
        // At an instant with several entries (a fresh output and the
        // degraded repeats of it), the first: what was fused then.
        let first_at = self.entries.partition_point(|(t, _)| *t < t_ns);
        if self.entries.get(first_at).is_some_and(|(t, _)| *t == t_ns) {
            return Ok((self.entry(first_at)?.1, 0));
        }
        if t_ns > newest_ns {
            let newest = match self.latest() {
                Some(message) => message,
                None => self.entry(self.entries.len() - 1)?.1,
            };
            return Ok((newest, t_ns - newest_ns));
        }
        let after = self.entries.partition_point(|(t, _)| *t <= t_ns);
        let (ta, a) = self.entry(after - 1)?;
        let (tb, b) = self.entry(after)?;
        Ok((interpolate(&a, ta, &b, tb, t_ns), t_ns - ta))
    }
}
