//! Input assembly: duplicate and order checks per source, and alignment of
//! one joint's actuator samples into complete sets.
//!
//! A sample may arrive twice (over Zenoh and over iceoryx2); it is used
//! once. A joint set is fused once, from one fresh sample per actuator whose
//! timestamps lie within the skew limit, and is never assembled from samples
//! older than those of the previous set.
//!
//! The skew limit is, unless configured, half the streams' measured sample
//! period ([`SkewLimit::HalfPeriod`]): a set's readings then all lie within
//! half a period of its instant (its newest stamp), so samples of two
//! different cycles of synchronous boards can never form one set, whatever
//! was lost, reordered or delayed before.

use std::collections::VecDeque;

use softmesh_schema::SourceId;

/// Sequences remembered behind the newest one, per source.
pub const SEQUENCE_WINDOW: u64 = 64;
/// Sources remembered per stream (a stream normally has exactly one).
pub const SOURCES_PER_STREAM: usize = 4;
/// Unused samples kept per actuator while waiting for a set to align.
pub const ALIGN_DEPTH: usize = 32;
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
    /// Half the measured sample period (the median of each stream's last
    /// [`PERIOD_WINDOW`] intervals, the shortest stream's), or
    /// [`UNMEASURED_SKEW_NS`] until one is measured.
    HalfPeriod,
}

impl SkewLimit {
    /// The limit in force [ns] for streams of these periods.
    pub fn in_force_ns(self, periods: &[PeriodEstimate]) -> u64 {
        match self {
            SkewLimit::Fixed(ns) => ns,
            SkewLimit::HalfPeriod => periods
                .iter()
                .filter_map(PeriodEstimate::period_ns)
                .min()
                .map_or(UNMEASURED_SKEW_NS, |p| p / 2),
        }
    }
}

/// The sample period of one stream: the median of its last intervals, so
/// that a lost sample (a double interval) or a burst of reordered ones
/// does not move it.
#[derive(Debug, Clone, Default)]
pub struct PeriodEstimate {
    last_ns: Option<u64>,
    intervals: VecDeque<u64>,
}

impl PeriodEstimate {
    /// Notes a sample stamped `timestamp_ns` (in any order: only forward
    /// steps count as intervals).
    pub fn observe(&mut self, timestamp_ns: u64) {
        if let Some(last) = self.last_ns {
            if timestamp_ns > last {
                if self.intervals.len() == PERIOD_WINDOW {
                    self.intervals.pop_front();
                }
                self.intervals.push_back(timestamp_ns - last);
            }
        }
        self.last_ns = Some(self.last_ns.map_or(timestamp_ns, |l| l.max(timestamp_ns)));
    }

    /// The median interval, once three are known.
    pub fn period_ns(&self) -> Option<u64> {
        if self.intervals.len() < 3 {
            return None;
        }
        let mut sorted: Vec<u64> = self.intervals.iter().copied().collect();
        sorted.sort_unstable();
        Some(sorted[sorted.len() / 2])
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

/// The newest sequence of one source and which of the 63 before it were seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SequenceWindow {
    newest: Option<u64>,
    /// Bit i set: sequence `newest − i` was seen.
    seen: u64,
    /// Latest timestamp of a fresh sample.
    newest_timestamp_ns: u64,
}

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
        let Some(newest) = self.newest else {
            self.newest = Some(sequence);
            self.seen = 1;
            return SequenceVerdict::Fresh;
        };
        if sequence > newest {
            let shift = sequence - newest;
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
        } else if back >= SEQUENCE_WINDOW && timestamp_ns > self.newest_timestamp_ns {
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
}

/// Sequence windows of the few sources one stream carries.
#[derive(Debug, Clone, Default)]
pub struct StreamDedup {
    /// Most recently used last.
    sources: Vec<(SourceId, SequenceWindow)>,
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
                    self.sources.remove(0);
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
}

/// One accepted sample waiting to be fused.
#[derive(Debug, Clone, PartialEq)]
pub struct Pending<T> {
    pub timestamp_ns: u64,
    pub sample: T,
}

/// Aligns the samples of one joint's actuators into complete sets.
#[derive(Debug, Clone)]
pub struct ActuatorAligner<T> {
    /// Unused samples per actuator, oldest first.
    queues: Vec<VecDeque<Pending<T>>>,
    /// Sample period of each actuator's stream.
    periods: Vec<PeriodEstimate>,
    skew: SkewLimit,
    /// Newest timestamp of the last set handed out.
    last_set_ns: Option<u64>,
}

impl<T: Clone> ActuatorAligner<T> {
    /// An aligner for `actuators` streams and the given skew limit.
    pub fn new(actuators: usize, skew: SkewLimit) -> Self {
        Self {
            queues: vec![VecDeque::new(); actuators],
            periods: vec![PeriodEstimate::default(); actuators],
            skew,
            last_set_ns: None,
        }
    }

    /// The skew limit in force [ns].
    pub fn max_skew_ns(&self) -> u64 {
        self.skew.in_force_ns(&self.periods)
    }

    /// Forgets actuator `index`'s waiting samples and the last set, so that
    /// stamps earlier than that set may form sets again (periods are kept).
    pub fn restart(&mut self, index: usize) {
        if let Some(queue) = self.queues.get_mut(index) {
            queue.clear();
        }
        self.last_set_ns = None;
    }

    /// Newest timestamp of the last complete set, if any.
    pub fn last_set_ns(&self) -> Option<u64> {
        self.last_set_ns
    }

    /// Adds a sample of actuator `index`; returns the complete set (one
    /// sample per actuator, in actuator order) when this sample completes an
    /// aligned one.
    pub fn push(&mut self, index: usize, timestamp_ns: u64, sample: T) -> Option<Vec<Pending<T>>> {
        self.periods.get_mut(index)?.observe(timestamp_ns);
        let queue = self.queues.get_mut(index)?;
        if self.last_set_ns.is_some_and(|last| timestamp_ns <= last) {
            // Never fuse a sample older than the set already fused.
            return None;
        }
        if queue.len() == ALIGN_DEPTH {
            queue.pop_front();
        }
        let at = queue.partition_point(|p| p.timestamp_ns <= timestamp_ns);
        queue.insert(
            at,
            Pending {
                timestamp_ns,
                sample,
            },
        );
        self.take_set_around(timestamp_ns)
    }

    /// Picks, per actuator, the unused sample nearest to `anchor_ns`; hands
    /// out the set if it lies within the skew limit.
    fn take_set_around(&mut self, anchor_ns: u64) -> Option<Vec<Pending<T>>> {
        let picks: Vec<usize> = self
            .queues
            .iter()
            .map(|q| nearest(q, anchor_ns))
            .collect::<Option<_>>()?;
        let stamps = picks
            .iter()
            .zip(&self.queues)
            .map(|(&i, q)| q[i].timestamp_ns);
        let (oldest, newest) = stamps.fold((u64::MAX, 0), |(lo, hi), t| (lo.min(t), hi.max(t)));
        if newest - oldest > self.max_skew_ns() {
            return None;
        }
        let set = picks
            .iter()
            .zip(&mut self.queues)
            .map(|(&i, q)| {
                let taken = q[i].clone();
                q.drain(..=i);
                taken
            })
            .collect();
        // Samples not newer than this set can never join a later one.
        for q in &mut self.queues {
            while q.front().is_some_and(|p| p.timestamp_ns <= newest) {
                q.pop_front();
            }
        }
        self.last_set_ns = Some(newest);
        Some(set)
    }
}

fn nearest<T>(queue: &VecDeque<Pending<T>>, anchor_ns: u64) -> Option<usize> {
    (0..queue.len()).min_by_key(|&i| queue[i].timestamp_ns.abs_diff(anchor_ns))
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
    fn aligner_completes_a_set_on_the_last_actuator() {
        let mut a = ActuatorAligner::new(3, SkewLimit::Fixed(20));
        assert!(a.push(0, 100, 'a').is_none());
        assert!(a.push(1, 105, 'b').is_none());
        let set = a.push(2, 110, 'c').unwrap();
        assert_eq!(set.iter().map(|p| p.sample).collect::<String>(), "abc");
        assert_eq!(a.last_set_ns(), Some(110));
        assert!(a.push(0, 90, 'x').is_none(), "older than the fused set");
    }

    #[test]
    fn aligner_never_fuses_beyond_skew() {
        let mut a = ActuatorAligner::new(2, SkewLimit::Fixed(20));
        a.push(0, 100, 0);
        assert!(a.push(1, 150, 1).is_none());
        // A late stream catches up with a sample near the other's.
        assert!(a.push(0, 149, 2).is_some());
    }

    #[test]
    fn the_period_is_the_median_interval_whatever_was_lost_or_reordered() {
        let mut p = PeriodEstimate::default();
        assert_eq!(p.period_ns(), None);
        for t in [0, 10, 20, 40, 50, 45, 60, 70, 100, 110] {
            p.observe(t);
        }
        assert_eq!(p.period_ns(), Some(10));
    }

    #[test]
    fn half_period_skew_never_mixes_cycles_after_a_lost_sample() {
        // Synchronous boards at 10 ms; a4's cycle-5 sample is lost and a3's
        // cycle-6 sample arrives after a4's.
        let mut a = ActuatorAligner::new(4, SkewLimit::HalfPeriod);
        let mut sets = Vec::new();
        for cycle in 0..10u64 {
            let t = cycle * 10_000_000;
            let order: &[usize] = if cycle == 6 {
                &[0, 1, 3, 2]
            } else {
                &[0, 1, 2, 3]
            };
            for &i in order {
                if cycle == 5 && i == 3 {
                    continue;
                }
                if let Some(set) = a.push(i, t, cycle) {
                    sets.push(set.iter().map(|p| p.sample).collect::<Vec<_>>());
                }
            }
        }
        assert_eq!(a.max_skew_ns(), 5_000_000);
        for set in &sets {
            assert!(set.iter().all(|&c| c == set[0]), "mixed cycles: {sets:?}");
        }
        let cycles: Vec<u64> = sets.iter().map(|s| s[0]).collect();
        assert_eq!(cycles, [0, 1, 2, 3, 4, 6, 7, 8, 9]);
    }

    #[test]
    fn aligner_pairs_a_delayed_stream_with_matching_samples() {
        let mut a = ActuatorAligner::new(2, SkewLimit::Fixed(5));
        for t in [100, 110, 120, 130] {
            assert!(a.push(0, t, t).is_none());
        }
        let set = a.push(1, 111, 111).unwrap();
        assert_eq!(set[0].sample, 110);
        assert_eq!(a.push(1, 121, 121).unwrap()[0].sample, 120);
    }
}
