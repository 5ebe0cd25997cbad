//! The sources' clocks as seen from the fusion process.
//!
//! Samples carry their source's timestamps: the receive time of a live bus,
//! the simulated time of the simulator (which may fall behind the wall
//! clock), the recorded time of a replayed log (years ago). Staleness must
//! be judged on that time base, not on the fusion host's wall clock, or a
//! replay would be stale on arrival. Every source (agent, board, replay)
//! has its own clock, so an agent whose clock lags another's by half a
//! second is judged on its own time base, not the other's.
//!
//! A [`SourceClock`] estimates the offset between the fusion host's clock
//! and one source's: the smallest `received − timestamp` over a sliding
//! window of 2 s, which is the transport delay plus any clock offset. It
//! also checks every stamp against the source's own progress ([`StampCheck`]),
//! whatever rate the source's clock runs at (a replay at speed 10, or as fast
//! as possible): a stamp more than the lead bound beyond the source's newest
//! stamp (plus the host time since that one arrived) is ahead; one more than
//! the lag bound behind it is late. Neither is used, nor moves the clock.
//! Only [`REBASE_AFTER`] consecutive out-of-bound samples of the source that
//! agree with each other (a replay that started again, a board that reset
//! its clock, a log with a gap replayed fast) re-base it. So no single
//! message — a far-future or far-past stamp — can move a source's clock,
//! freeze its streams or make its devices look fresh.
//!
//! [`SourceClocks`] keeps the clocks of at most [`MAX_SOURCES`] sources,
//! the least recently heard one replaced first.

use std::collections::HashMap;

use softmesh_schema::SourceId;

/// Width of one window bucket [ns].
const BUCKET_NS: u64 = 500_000_000;
/// Buckets kept: the window spans 2 s.
const BUCKETS: usize = 4;
/// Consecutive samples agreeing on a new offset that re-base a clock.
pub const REBASE_AFTER: u32 = 8;
/// Most sources whose clocks are kept.
pub const MAX_SOURCES: usize = 256;

/// How far a stamp may stray from its source's clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StampBounds {
    /// Most a stamp may lie beyond the source's newest one plus the host
    /// time since that one arrived [ns].
    pub max_lead_ns: u64,
    /// Most a stamp may lie behind the source's newest one [ns].
    pub max_lag_ns: u64,
}

/// What a stamp is, against its source's clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StampCheck {
    /// Within the bounds: the sample may be used.
    InTime,
    /// The first stamp, or the last of [`REBASE_AFTER`] agreeing on a new
    /// offset: the clock was (re-)based on it. The sample may be used;
    /// the source's sequences and sets start afresh.
    Rebased,
    /// Stamped beyond the source's progress by more than the lead bound
    /// (by this much more).
    Ahead { by_ns: u64 },
    /// Stamped behind the source's newest stamp by more than the lag
    /// bound (by this much more).
    Late { by_ns: u64 },
}

impl StampCheck {
    /// Whether the sample may be used.
    pub fn is_usable(self) -> bool {
        matches!(self, StampCheck::InTime | StampCheck::Rebased)
    }
}

/// Offset between the fusion host's clock and one source's clock, and the
/// source's progress. See the module documentation.
#[derive(Debug, Clone, Default)]
pub struct SourceClock {
    /// (bucket index by receive time, smallest offset seen in it).
    buckets: Vec<(u64, i128)>,
    /// (stamp, receive time) of the newest usable sample.
    frontier: Option<(u64, u64)>,
    /// Consecutive out-of-bound samples that agree with each other: the
    /// last one's (stamp, receive time) and how many.
    candidate: Option<(u64, u64, u32)>,
}

impl SourceClock {
    /// Notes one sample received at `received_ns` (host clock) stamped
    /// `timestamp_ns` (source clock), without any check (tests build
    /// clocks with it).
    #[cfg(test)]
    fn observe(&mut self, received_ns: u64, timestamp_ns: u64) {
        self.accept(received_ns, timestamp_ns);
    }

    /// Checks one sample's stamp against the source's progress and, when
    /// it is usable, notes it. See the module documentation.
    pub fn check(
        &mut self,
        received_ns: u64,
        timestamp_ns: u64,
        bounds: StampBounds,
    ) -> StampCheck {
        let Some((front_ts, front_rx)) = self.frontier else {
            self.accept(received_ns, timestamp_ns);
            return StampCheck::Rebased;
        };
        let verdict = out_of_bounds((front_ts, front_rx), (timestamp_ns, received_ns), bounds);
        let Some(verdict) = verdict else {
            self.candidate = None;
            self.accept(received_ns, timestamp_ns);
            return StampCheck::InTime;
        };
        if self.agrees_on_a_new_base(received_ns, timestamp_ns, bounds) {
            self.buckets.clear();
            self.frontier = None;
            self.candidate = None;
            self.accept(received_ns, timestamp_ns);
            return StampCheck::Rebased;
        }
        verdict
    }

    /// Counts an out-of-bound sample towards a re-base: true once
    /// [`REBASE_AFTER`] consecutive ones each lie within the bounds of the
    /// one before.
    fn agrees_on_a_new_base(
        &mut self,
        received_ns: u64,
        timestamp_ns: u64,
        bounds: StampBounds,
    ) -> bool {
        let count = match self.candidate {
            Some((ts, rx, count))
                if out_of_bounds((ts, rx), (timestamp_ns, received_ns), bounds).is_none() =>
            {
                count + 1
            }
            _ => 1,
        };
        self.candidate = Some((timestamp_ns, received_ns, count));
        count >= REBASE_AFTER
    }

    fn accept(&mut self, received_ns: u64, timestamp_ns: u64) {
        let newer = self.frontier.is_none_or(|(ts, _)| timestamp_ns >= ts);
        if newer {
            self.frontier = Some((timestamp_ns, received_ns));
        }
        self.note(
            received_ns,
            i128::from(received_ns) - i128::from(timestamp_ns),
        );
    }

    fn note(&mut self, received_ns: u64, offset: i128) {
        let bucket = received_ns / BUCKET_NS;
        match self.buckets.last_mut() {
            Some((b, min)) if *b == bucket => *min = (*min).min(offset),
            _ => self.buckets.push((bucket, offset)),
        }
        let oldest = bucket.saturating_sub(BUCKETS as u64 - 1);
        self.buckets.retain(|(b, _)| *b >= oldest);
    }

    /// The offset estimate, if any sample was seen.
    pub fn offset_ns(&self) -> Option<i128> {
        self.buckets.iter().map(|(_, o)| *o).min()
    }

    /// `now_ns` (host clock) on the source's time base; `now_ns` itself
    /// before the first sample.
    pub fn source_now(&self, now_ns: u64) -> u64 {
        match self.offset_ns() {
            Some(offset) => (i128::from(now_ns) - offset).clamp(0, i128::from(u64::MAX)) as u64,
            None => now_ns,
        }
    }
}

/// Whether `sample` (stamp, receive time) strays from `reference` (the
/// newest usable one) beyond the bounds: ahead of the reference's stamp
/// plus the host time since it arrived plus the lead bound, or behind it
/// by more than the lag bound.
fn out_of_bounds(
    (ref_ts, ref_rx): (u64, u64),
    (ts, rx): (u64, u64),
    bounds: StampBounds,
) -> Option<StampCheck> {
    let allowed_ahead = rx.saturating_sub(ref_rx).saturating_add(bounds.max_lead_ns);
    if ts > ref_ts.saturating_add(allowed_ahead) {
        return Some(StampCheck::Ahead {
            by_ns: ts - ref_ts.saturating_add(allowed_ahead),
        });
    }
    if ts < ref_ts.saturating_sub(bounds.max_lag_ns) {
        return Some(StampCheck::Late {
            by_ns: ref_ts.saturating_sub(bounds.max_lag_ns) - ts,
        });
    }
    None
}

/// Index of a source in [`SourceClocks`].
pub type SourceIndex = u16;

/// The clocks of the sources heard, by source id. See the module
/// documentation.
#[derive(Debug, Clone)]
pub struct SourceClocks {
    bounds: StampBounds,
    /// (source, clock, last heard by receive time).
    sources: Vec<(SourceId, SourceClock, u64)>,
    /// Where each source's clock is in `sources` (a lookup per sample).
    index: HashMap<SourceId, SourceIndex>,
    /// Clocks that were replaced to make room (a source then starts afresh).
    pub evicted: u64,
}

impl SourceClocks {
    /// No clock yet; stamps are checked against `bounds`.
    pub fn new(bounds: StampBounds) -> Self {
        Self {
            bounds,
            sources: Vec::new(),
            index: HashMap::new(),
            evicted: 0,
        }
    }

    /// Checks a sample of `source` received at `received_ns` stamped
    /// `timestamp_ns`; returns the source's index and the verdict.
    pub fn check(
        &mut self,
        source: &SourceId,
        received_ns: u64,
        timestamp_ns: u64,
    ) -> (SourceIndex, StampCheck) {
        let index = self.index_of(source, received_ns);
        let (_, clock, heard) = &mut self.sources[usize::from(index)];
        *heard = (*heard).max(received_ns);
        (index, clock.check(received_ns, timestamp_ns, self.bounds))
    }

    fn index_of(&mut self, source: &SourceId, received_ns: u64) -> SourceIndex {
        if let Some(&i) = self.index.get(source) {
            return i;
        }
        let fresh = (source.clone(), SourceClock::default(), received_ns);
        let slot = if self.sources.len() < MAX_SOURCES {
            self.sources.push(fresh);
            self.sources.len() - 1
        } else {
            // Full: the least recently heard source makes room (a scan,
            // only when a new source appears).
            let oldest = (0..self.sources.len())
                .min_by_key(|&i| self.sources[i].2)
                .unwrap_or(0);
            let (gone, _, _) = std::mem::replace(&mut self.sources[oldest], fresh);
            self.index.remove(&gone);
            self.evicted += 1;
            oldest
        };
        let slot = slot as SourceIndex;
        self.index.insert(source.clone(), slot);
        slot
    }

    /// `now_ns` (host clock) on the time base of source `index`; `now_ns`
    /// itself for a source never heard.
    pub fn source_now(&self, index: SourceIndex, now_ns: u64) -> u64 {
        self.sources
            .get(usize::from(index))
            .map_or(now_ns, |(_, clock, _)| clock.source_now(now_ns))
    }

    /// The source at `index`, if heard.
    pub fn source(&self, index: SourceIndex) -> Option<&SourceId> {
        self.sources.get(usize::from(index)).map(|(s, _, _)| s)
    }

    /// Offset estimate of source `index` [ns], if heard.
    pub fn offset_ns(&self, index: SourceIndex) -> Option<i128> {
        self.sources
            .get(usize::from(index))
            .and_then(|(_, clock, _)| clock.offset_ns())
    }

    /// How many sources have a clock.
    pub fn len(&self) -> usize {
        self.sources.len()
    }

    /// Whether no source was heard.
    pub fn is_empty(&self) -> bool {
        self.sources.is_empty()
    }
}

#[cfg(test)]
#[path = "clock_tests.rs"]
mod tests;
