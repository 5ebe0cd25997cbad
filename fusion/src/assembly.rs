//! Input assembly: duplicate and order checks per source, and alignment of
//! one joint's actuator samples into complete sets.
//!
//! A sample may arrive twice (over Zenoh and over iceoryx2); it is used
//! once. A joint set is fused once, one reading per actuator, and is never
//! assembled from samples older than those of the previous set.
//!
//! The skew limit is, unless configured, half the streams' measured sample
//! period ([`SkewLimit::HalfPeriod`]): a set's readings then all lie within
//! half a period of its instant, so samples of two different cycles of
//! synchronous boards can never form one set, whatever was lost, reordered
//! or delayed before. Free-running boards (each with its own sampling phase)
//! have their readings brought to the set's instant by interpolation between
//! the two samples bracketing it: see [`ActuatorAligner`] (module
//! `aligner`) for both rules, the inputs a set names, the latency and the
//! accounting of every sample.

use std::collections::VecDeque;

use softmesh_schema::SourceId;

pub use crate::aligner::{
    ActuatorAligner, AlignCounts, AlignedSet, Pending, Reading, ALIGN_DEPTH, MAX_BRACKET_PERIODS,
};

/// Sequences remembered behind the newest one, per source.
pub const SEQUENCE_WINDOW: u64 = 64;
/// Sources remembered per stream (a stream normally has exactly one).
pub const SOURCES_PER_STREAM: usize = 4;
/// Sample intervals remembered per stream to measure its period.
pub const PERIOD_WINDOW: usize = 15;
/// Skew limit before any stream's period is measured [ns]: half the
/// 10 ms cycle of the sensor boards.
pub const UNMEASURED_SKEW_NS: u64 = 5_000_000;

/// The largest newest−oldest timestamp spread of one set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SkewLimit {
    /// A configured spread [ns].
    Fixed(u64),
    /// Half the measured sample period (the shortest of the streams',
    /// [`PeriodEstimate`]), or [`UNMEASURED_SKEW_NS`] while any stream's is
    /// not measured yet.
    HalfPeriod,
}

impl SkewLimit {
    /// The limit in force [ns] for streams of these periods.
    pub fn in_force_ns(self, periods: &[PeriodEstimate]) -> u64 {
        match self {
            SkewLimit::Fixed(ns) => ns,
            SkewLimit::HalfPeriod => periods
                .iter()
                .map(|p| p.period_ns().map_or(UNMEASURED_SKEW_NS, |p| p / 2))
                .min()
                .unwrap_or(UNMEASURED_SKEW_NS),
        }
    }
}

/// The sample period of one stream, from the newest [`PERIOD_WINDOW`] + 1
/// distinct stamps it delivered, in stamp order whatever their arrival
/// order: the lower quartile of the intervals between consecutive ones.
/// A late sample fills its gap instead of counting as a step; lost samples
/// (double intervals) move the estimate only once they are most of the
/// window's intervals, and a few stray short ones not at all. Where it errs
/// it errs short, which narrows the skew limit and refuses sets rather than
/// mixing cycles.
#[derive(Debug, Clone, Default)]
pub struct PeriodEstimate {
    /// Ascending, distinct.
    stamps: VecDeque<u64>,
}

impl PeriodEstimate {
    /// Notes a sample stamped `timestamp_ns` (in any order).
    pub fn observe(&mut self, timestamp_ns: u64) {
        let mut at = self.stamps.partition_point(|&s| s < timestamp_ns);
        if self.stamps.get(at) == Some(&timestamp_ns) {
            return;
        }
        if self.stamps.len() == PERIOD_WINDOW + 1 {
            if at == 0 {
                // Older than the whole window.
                return;
            }
            self.stamps.pop_front();
            at -= 1;
        }
        self.stamps.insert(at, timestamp_ns);
    }

    /// The lower-quartile interval, once three are known.
    pub fn period_ns(&self) -> Option<u64> {
        if self.stamps.len() < 4 {
            return None;
        }
        // On the stack: asked for on every sample, it allocates nothing.
        let mut intervals = [0u64; PERIOD_WINDOW];
        let mut n = 0;
        for (slot, (a, b)) in intervals
            .iter_mut()
            .zip(self.stamps.iter().zip(self.stamps.iter().skip(1)))
        {
            *slot = b - a;
            n += 1;
        }
        let intervals = &mut intervals[..n];
        intervals.sort_unstable();
        Some(intervals[n / 4])
    }
}

/// What a sequence number means for a source.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SequenceVerdict {
    /// Not seen before and not older than the newest: use it.
    Fresh,
    /// Seen before: drop it.
    Duplicate,
    /// Older than the newest seen and not a duplicate: drop it.
    OutOfOrder,
    /// Far behind the newest sequence but stamped later than the newest
    /// sample: the source restarted its counter. Use it; the window restarts.
    Restarted,
}

/// A forward jump of the sequence longer than this is a counter that
/// restarted higher, not samples lost (46 h at 100 Hz).
pub const MAX_COUNTED_GAP: u64 = 1 << 24;

/// The newest sequence of one source and which of the 63 before it were seen.
///
/// It also counts the sequences skipped: a jump from `n` to `n + k` misses
/// `k − 1` samples, lost on the way unless they arrive late (within the
/// window), which takes them off the count again. A counter restart starts
/// a new count on top of the old one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SequenceWindow {
    newest: Option<u64>,
    /// Bit i set: sequence `newest − i` was seen.
    seen: u64,
    /// Latest timestamp of a fresh sample.
    newest_timestamp_ns: u64,
    /// Sequences skipped and not (yet) seen late.
    missing: u64,
    /// The source's clock was re-based since the last sample: a sequence
    /// that goes on from the newest keeps counting, one that does not
    /// starts a new window (a log replayed again from its start).
    rebased: bool,
    /// Sequences beyond the newest that arrived but were refused before
    /// the window saw them (for their stamps): not lost when skipped.
    arrived_ahead: [Option<u64>; ARRIVED_AHEAD],
    /// The last sequence its source said it published after the newest
    /// seen, and how many of those were counted lost for it
    /// ([`SequenceWindow::published_up_to`]).
    tail: Option<(u64, u64)>,
}

/// Refused sequences beyond the newest remembered per source.
const ARRIVED_AHEAD: usize = 8;

impl SequenceWindow {
    /// Classifies the sample (`sequence`, `timestamp_ns`) and records it
    /// when fresh.
    pub fn observe(&mut self, sequence: u64, timestamp_ns: u64) -> SequenceVerdict {
        let verdict = self.classify(sequence, timestamp_ns);
        if matches!(verdict, SequenceVerdict::Fresh | SequenceVerdict::Restarted) {
            self.newest_timestamp_ns = self.newest_timestamp_ns.max(timestamp_ns);
        }
        verdict
    }

    fn classify(&mut self, sequence: u64, timestamp_ns: u64) -> SequenceVerdict {
        let rebased = std::mem::take(&mut self.rebased);
        let newest = match self.newest {
            Some(newest) if !(rebased && sequence <= newest) => newest,
            _ => {
                self.tail = None;
                self.newest = Some(sequence);
                self.seen = 1;
                return SequenceVerdict::Fresh;
            }
        };
        if sequence > newest {
            let shift = sequence - newest;
            if shift > MAX_COUNTED_GAP {
                self.tail = None;
                self.newest = Some(sequence);
                self.seen = 1;
                return SequenceVerdict::Restarted;
            }
            // The stream goes on after a tail counted lost: this sample's
            // gap counts what is lost instead.
            if let Some((_, counted)) = self.tail.take() {
                self.missing = self.missing.saturating_sub(counted);
            }
            self.missing += shift - 1;
            for slot in &mut self.arrived_ahead {
                match *slot {
                    Some(s) if s < sequence => {
                        self.missing = self.missing.saturating_sub(1);
                        *slot = None;
                    }
                    Some(s) if s == sequence => *slot = None,
                    _ => {}
                }
            }
            self.seen = if shift >= SEQUENCE_WINDOW {
                0
            } else {
                self.seen << shift
            };
            self.seen |= 1;
            self.newest = Some(sequence);
            return SequenceVerdict::Fresh;
        }
        let back = newest - sequence;
        if back < SEQUENCE_WINDOW && self.seen & (1 << back) != 0 {
            SequenceVerdict::Duplicate
        } else if back < SEQUENCE_WINDOW {
            // Late, into a gap: not lost after all (still not used).
            self.fill(back);
            SequenceVerdict::OutOfOrder
        } else if timestamp_ns > self.newest_timestamp_ns {
            self.tail = None;
            self.newest = Some(sequence);
            self.seen = 1;
            SequenceVerdict::Restarted
        } else {
            // Behind the newest: either genuinely late, or a duplicate too
            // old to remember; it is dropped either way.
            SequenceVerdict::OutOfOrder
        }
    }

    /// The newest sequence seen.
    pub fn newest(&self) -> Option<u64> {
        self.newest
    }

    /// Sequences skipped and not seen since.
    pub fn missing(&self) -> u64 {
        self.missing
    }

    /// The source's clock was re-based: the next sample starts a new
    /// window unless its sequence goes on from the newest.
    pub fn rebase(&mut self) {
        self.rebased = true;
    }

    /// Marks `sequence` seen if it lies in a gap of the window, without
    /// moving the window (a sample refused for other reasons still
    /// arrived: it is not lost).
    pub fn fill_gap(&mut self, sequence: u64) {
        let Some(newest) = self.newest else {
            return;
        };
        match newest.checked_sub(sequence) {
            Some(back) if back < SEQUENCE_WINDOW && self.seen & (1 << back) == 0 => {
                self.fill(back);
            }
            Some(_) => {}
            None if sequence - newest <= MAX_COUNTED_GAP
                && !self.arrived_ahead.contains(&Some(sequence)) =>
            {
                // The oldest remembered gives way.
                self.arrived_ahead.sort_unstable();
                self.arrived_ahead.rotate_left(1);
                self.arrived_ahead[ARRIVED_AHEAD - 1] = Some(sequence);
            }
            None => {}
        }
    }

    /// The source says `last` was its newest sequence published, and
    /// nothing came after the newest seen for a while: the sequences in
    /// between are counted lost (the gap a later sample would have
    /// revealed), once. The window itself stays: should they come after
    /// all (a backlog, a recovery from a publisher cache), they are taken
    /// as usual and the count is replaced by the gaps they leave. Returns
    /// how many more were counted (0 when `last` is not ahead of what was
    /// counted, or ahead by more than [`MAX_COUNTED_GAP`]).
    pub fn published_up_to(&mut self, last: u64) -> u64 {
        let Some(newest) = self.newest else {
            return 0;
        };
        let (from, before) = self.tail.unwrap_or((newest, 0));
        let shift = match last.checked_sub(from) {
            Some(shift) if (1..=MAX_COUNTED_GAP).contains(&shift) => shift,
            _ => return 0,
        };
        let arrived = self
            .arrived_ahead
            .iter()
            .flatten()
            .filter(|&&s| s > from && s <= last)
            .count() as u64;
        let lost = shift.saturating_sub(arrived);
        self.missing += lost;
        self.tail = Some((last, before + lost));
        lost
    }

    fn fill(&mut self, back: u64) {
        self.seen |= 1 << back;
        self.missing = self.missing.saturating_sub(1);
    }
}

/// Sequence windows of the few sources one stream carries.
#[derive(Debug, Clone, Default)]
pub struct StreamDedup {
    /// Most recently used last.
    sources: Vec<(SourceId, SequenceWindow)>,
    /// What sources no longer remembered had missing.
    evicted_missing: u64,
}

impl StreamDedup {
    /// Classifies the sample (`source`, `sequence`) and records it when fresh.
    pub fn observe(
        &mut self,
        source: &SourceId,
        sequence: u64,
        timestamp_ns: u64,
    ) -> SequenceVerdict {
        let index = match self.sources.iter().position(|(s, _)| s == source) {
            Some(index) => index,
            None => {
                if self.sources.len() == SOURCES_PER_STREAM {
                    let (_, evicted) = self.sources.remove(0);
                    self.evicted_missing += evicted.missing();
                }
                self.sources
                    .push((source.clone(), SequenceWindow::default()));
                self.sources.len() - 1
            }
        };
        let entry = self.sources.remove(index);
        self.sources.push(entry);
        let last = self.sources.len() - 1;
        self.sources[last].1.observe(sequence, timestamp_ns)
    }

    /// Marks a sample that arrived but was refused before its sequence was
    /// checked (for its stamp) as not lost.
    pub fn fill_gap(&mut self, source: &SourceId, sequence: u64) {
        if let Some((_, window)) = self.sources.iter_mut().find(|(s, _)| s == source) {
            window.fill_gap(sequence);
        }
    }

    /// The clock of the stream's sources was re-based ([`SequenceWindow::rebase`]).
    pub fn rebase(&mut self) {
        for (_, window) in &mut self.sources {
            window.rebase();
        }
    }

    /// [`SequenceWindow::published_up_to`] for the source heard last.
    pub fn published_up_to(&mut self, last: u64) -> u64 {
        self.sources
            .last_mut()
            .map_or(0, |(_, window)| window.published_up_to(last))
    }

    /// Sequences skipped and not seen since, over the sources remembered.
    pub fn missing(&self) -> u64 {
        self.evicted_missing + self.sources.iter().map(|(_, w)| w.missing()).sum::<u64>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_flags_duplicates_and_late_samples() {
        let mut w = SequenceWindow::default();
        assert_eq!(w.observe(10, 0), SequenceVerdict::Fresh);
        assert_eq!(w.observe(10, 0), SequenceVerdict::Duplicate);
        assert_eq!(w.observe(12, 0), SequenceVerdict::Fresh);
        assert_eq!(w.observe(11, 0), SequenceVerdict::OutOfOrder);
        assert_eq!(w.observe(10, 0), SequenceVerdict::Duplicate);
        assert_eq!(w.observe(12, 0), SequenceVerdict::Duplicate);
        assert_eq!(w.observe(200, 0), SequenceVerdict::Fresh);
        assert_eq!(w.observe(12, 0), SequenceVerdict::OutOfOrder);
        assert_eq!(w.newest(), Some(200));
    }

    #[test]
    fn a_counter_restart_is_recognised_by_its_later_timestamp() {
        let mut w = SequenceWindow::default();
        for s in 1000..1010 {
            w.observe(s, s);
        }
        assert_eq!(
            w.observe(3, 500),
            SequenceVerdict::OutOfOrder,
            "older: late"
        );
        assert_eq!(w.observe(1005, 2000), SequenceVerdict::Duplicate);
        assert_eq!(w.observe(0, 2000), SequenceVerdict::Restarted);
        assert_eq!(w.observe(1, 2010), SequenceVerdict::Fresh);
        assert_eq!(w.observe(0, 2000), SequenceVerdict::Duplicate);
    }

    #[test]
    fn window_remembers_the_last_64_sequences() {
        let mut w = SequenceWindow::default();
        for s in 0..100 {
            assert_eq!(w.observe(s, 0), SequenceVerdict::Fresh);
        }
        assert_eq!(w.observe(99 - 63, 0), SequenceVerdict::Duplicate);
        assert_eq!(w.observe(99 - 64, 0), SequenceVerdict::OutOfOrder);
    }

    #[test]
    fn skipped_sequences_count_as_missing_until_they_arrive_late() {
        let mut w = SequenceWindow::default();
        for s in [0, 1, 2, 6, 7] {
            assert_eq!(w.observe(s, s), SequenceVerdict::Fresh);
        }
        assert_eq!(w.missing(), 3, "3, 4 and 5 skipped");
        assert_eq!(w.observe(4, 4), SequenceVerdict::OutOfOrder);
        assert_eq!(w.missing(), 2, "4 came late: not lost");
        assert_eq!(w.observe(4, 4), SequenceVerdict::Duplicate, "and only once");
        assert_eq!(w.missing(), 2);
        w.fill_gap(5);
        w.fill_gap(5);
        w.fill_gap(100);
        assert_eq!(
            w.missing(),
            1,
            "5 arrived (refused later); 100 is not a gap yet"
        );
        assert_eq!(w.observe(200, 200), SequenceVerdict::Fresh);
        assert_eq!(
            w.missing(),
            1 + 192 - 1,
            "100 arrived before it was skipped"
        );
        w.fill_gap(202);
        assert_eq!(
            w.observe(202, 202),
            SequenceVerdict::Fresh,
            "itself again: used"
        );
        assert_eq!(w.observe(203, 203), SequenceVerdict::Fresh);
        assert_eq!(w.missing(), 1 + 192 - 1 + 1, "201 lost; 202 is not");
    }

    #[test]
    fn after_a_rebase_a_continuing_sequence_keeps_counting_and_a_replay_starts_afresh() {
        let mut w = SequenceWindow::default();
        for s in [1, 2, 3] {
            w.observe(s, s * 10);
        }
        w.rebase();
        assert_eq!(w.observe(6, 60), SequenceVerdict::Fresh);
        assert_eq!(w.missing(), 2, "4 and 5 lost across the re-base");
        assert_eq!(w.observe(3, 30), SequenceVerdict::Duplicate);
        w.rebase();
        // The log again from its start: a new window, nothing lost.
        for s in [1, 2, 3] {
            assert_eq!(w.observe(s, s * 10), SequenceVerdict::Fresh);
        }
        assert_eq!(w.missing(), 2);
    }

    #[test]
    fn a_huge_forward_jump_is_a_restart_not_a_loss() {
        let mut w = SequenceWindow::default();
        w.observe(5, 0);
        let far = 5 + MAX_COUNTED_GAP + 1;
        assert_eq!(w.observe(far, 10), SequenceVerdict::Restarted);
        assert_eq!(w.missing(), 0);
        assert_eq!(w.observe(far + 2, 20), SequenceVerdict::Fresh);
        assert_eq!(w.missing(), 1);
    }

    #[test]
    fn a_stream_keeps_the_missing_count_of_sources_it_forgot() {
        let mut d = StreamDedup::default();
        let ids: Vec<SourceId> = (0..=SOURCES_PER_STREAM)
            .map(|i| SourceId::new(&format!("s{i}")).unwrap())
            .collect();
        d.observe(&ids[0], 1, 0);
        d.observe(&ids[0], 4, 0);
        for id in &ids[1..] {
            d.observe(id, 1, 0);
        }
        assert_eq!(d.missing(), 2, "s0 is forgotten, its two lost are not");
        d.fill_gap(&ids[1], 0);
        assert_eq!(d.missing(), 2);
    }

    #[test]
    fn a_lost_tail_is_counted_once_and_samples_arriving_after_all_are_taken() {
        let mut w = SequenceWindow::default();
        assert_eq!(w.published_up_to(5), 0, "nothing heard: no source known");
        for s in 1..=10 {
            w.observe(s, s);
        }
        assert_eq!(w.published_up_to(10), 0, "nothing after the newest");
        assert_eq!(w.published_up_to(9), 0);
        assert_eq!(w.published_up_to(13), 3);
        assert_eq!(w.published_up_to(13), 0, "counted once");
        assert_eq!(w.missing(), 3);
        assert_eq!(w.observe(12, 12), SequenceVerdict::Fresh, "taken after all");
        assert_eq!(w.missing(), 1, "11 is still missing");
        assert_eq!(w.published_up_to(13), 1);
        assert_eq!(w.missing(), 2, "11 and 13");
        assert_eq!(w.observe(14, 14), SequenceVerdict::Fresh);
        assert_eq!(w.missing(), 2, "still 11 and 13, counted once");
        assert_eq!(w.published_up_to(14 + MAX_COUNTED_GAP + 1), 0, "a jump");
    }

    #[test]
    fn dedup_keeps_sources_apart_and_bounded() {
        let mut d = StreamDedup::default();
        let ids: Vec<SourceId> = (0..6)
            .map(|i| SourceId::new(&format!("s{i}")).unwrap())
            .collect();
        for id in &ids {
            assert_eq!(d.observe(id, 1, 0), SequenceVerdict::Fresh);
        }
        assert_eq!(d.sources.len(), SOURCES_PER_STREAM);
        assert_eq!(d.observe(&ids[5], 1, 0), SequenceVerdict::Duplicate);
    }

    #[test]
    fn the_period_is_the_lower_quartile_interval_whatever_was_lost_or_reordered() {
        let mut p = PeriodEstimate::default();
        assert_eq!(p.period_ns(), None);
        for t in [0, 10, 20, 40, 50, 45, 60, 70, 100, 110] {
            p.observe(t);
        }
        assert_eq!(p.period_ns(), Some(10));
    }

    #[test]
    fn late_samples_fill_their_gaps_in_the_period() {
        // Every other sample of a 10 ms stream arrives half a second late:
        // in arrival order only 20 ms steps, in stamp order 10 ms ones.
        let mut p = PeriodEstimate::default();
        for t in [0, 20, 40, 60, 10, 80, 30, 100, 50, 70] {
            p.observe(t);
        }
        assert_eq!(p.period_ns(), Some(10));
        let mut lost = PeriodEstimate::default();
        for t in [0, 20, 40, 60, 80] {
            lost.observe(t);
        }
        assert_eq!(
            lost.period_ns(),
            Some(20),
            "nothing to tell it from a 20 ms stream"
        );
    }

    #[test]
    fn the_half_period_limit_waits_for_every_stream() {
        let mut measured = PeriodEstimate::default();
        for t in [0, 40, 80, 120] {
            measured.observe(t * 1_000_000);
        }
        let unmeasured = PeriodEstimate::default();
        assert_eq!(
            SkewLimit::HalfPeriod.in_force_ns(&[measured.clone(), unmeasured]),
            UNMEASURED_SKEW_NS
        );
        assert_eq!(SkewLimit::HalfPeriod.in_force_ns(&[measured]), 20_000_000);
    }
}
