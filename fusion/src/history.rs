//! Bounded, time-keyed history of one fused output, with lookup at any time.

use std::collections::VecDeque;

use crate::history_pack::{pack, unpack, SourceTable};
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

/// One kept message: packed, or whole when its sources did not fit the
/// history's table.
#[derive(Debug, Clone)]
enum Kept {
    Packed(Box<[u8]>),
    Whole(Box<FusedMessage>),
}

/// Fused messages of one (device, kind), ordered by timestamp.
///
/// Entries are kept packed (see [`crate::history_pack`]): about 200 bytes
/// for a pose instead of 600, so ten seconds of a 100-joint robot fit in
/// tens of MiB. The newest message is also kept whole for [`History::latest`].
#[derive(Debug, Clone)]
pub struct History {
    device: String,
    kind: String,
    window_ns: u64,
    max_entries: usize,
    sources: SourceTable,
    entries: VecDeque<(u64, Kept)>,
    newest: Option<FusedMessage>,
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
            newest: None,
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
    pub fn record(&mut self, message: FusedMessage) {
        let t = message.stamp().timestamp_ns;
        let kept = match pack(&message, &mut self.sources) {
            Some(bytes) => Kept::Packed(bytes),
            None => Kept::Whole(Box::new(message.clone())),
        };
        // Almost always the newest: append without searching.
        if self.entries.back().is_none_or(|(newest, _)| *newest < t) {
            self.entries.push_back((t, kept));
            self.newest = Some(message);
            self.trim();
            return;
        }
        let at = self.entries.partition_point(|(e, _)| *e < t);
        match self.entries.get_mut(at) {
            Some(entry) if entry.0 == t => entry.1 = kept,
            _ => self.entries.insert(at, (t, kept)),
        }
        if at + 1 == self.entries.len() {
            self.newest = Some(message);
        }
        self.trim();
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
    }

    /// The newest message.
    pub fn latest(&self) -> Option<&FusedMessage> {
        self.newest.as_ref()
    }

    /// The entry at `index`, whole.
    fn entry(&self, index: usize) -> Result<(u64, FusedMessage), HistoryError> {
        let (t, kept) = &self.entries[index];
        let message = match kept {
            Kept::Whole(message) => Some((**message).clone()),
            Kept::Packed(bytes) => unpack(bytes, *t, &self.sources),
        };
        message
            .map(|m| (*t, m))
            .ok_or_else(|| HistoryError::Unreadable {
                device: self.device.clone(),
                kind: self.kind.clone(),
                t_ns: *t,
            })
    }

    /// The message at `t_ns` and its age: interpolated between the two
    /// entries around it (age: time since the older one), the newest with
    /// its age after it, an error before the oldest.
    pub fn at(&self, t_ns: u64) -> Result<(FusedMessage, u64), HistoryError> {
        let (oldest, newest) = match (self.entries.front(), &self.newest) {
            (Some(o), Some(n)) => (o.0, n),
            _ => {
                return Err(HistoryError::Empty {
                    device: self.device.clone(),
                    kind: self.kind.clone(),
                })
            }
        };
        if t_ns < oldest {
            return Err(HistoryError::BeforeOldest {
                device: self.device.clone(),
                kind: self.kind.clone(),
                t_ns,
                oldest_ns: oldest,
            });
        }
        let newest_ns = newest.stamp().timestamp_ns;
        if t_ns >= newest_ns {
            return Ok((newest.clone(), t_ns - newest_ns));
        }
        let after = self.entries.partition_point(|(t, _)| *t <= t_ns);
        let (ta, a) = self.entry(after - 1)?;
        if ta == t_ns {
            return Ok((a, 0));
        }
        let (tb, b) = self.entry(after)?;
        Ok((interpolate(&a, ta, &b, tb, t_ns), t_ns - ta))
    }
}
