//! Alignment of one joint's actuator samples into sets, one reading per
//! actuator, each at (or brought to) the set's instant.
//!
//! Two ways make a set, the first preferred:
//!
//! - **Picked** (synchronous boards): per actuator the held sample nearest
//!   to the sample just pushed; if all of them lie within the skew limit
//!   ([`SkewLimit`], by default half the measured period) they are the set,
//!   and its instant is their newest stamp. Samples of two cycles of
//!   synchronous boards can never form one set.
//! - **Interpolated** (free-running boards, each sampling with its own
//!   phase, so that nearest samples span more than the skew limit): the set's
//!   instant is a stamp of the reference actuator (the first, in calibration
//!   order), whose sample is used as it is; every other actuator's reading is
//!   brought to that instant linearly between its two consecutive held
//!   samples bracketing it. A bracket is usable only if it spans at most
//!   [`MAX_BRACKET_PERIODS`] of the boards' measured sample period
//!   ([`ActuatorAligner::sample_period_ns`]; so no sample was lost in
//!   between) and its nearer sample lies within the skew limit of the
//!   instant. An actuator without a usable bracket leaves the
//!   instant without a set: a reading is never extrapolated or guessed.
//!
//! A set's readings (in actuator order) name the samples they used: one for
//! a picked reading or one stamped exactly at the instant, both bracket
//! samples (older first) for an interpolated one.
//!
//! Latency: a picked set is complete when its newest sample arrives. An
//! interpolated set also waits for each actuator's first sample after the
//! instant, i.e. up to one sample period (10 ms at 100 Hz) beyond the
//! instant, plus that sample's transport delay. (A reference whose board
//! samples last in the cycle would wait least; the first actuator is taken
//! so that the rule does not depend on the boards' phases.)
//!
//! Set instants strictly increase. A sample stamped at or before the last
//! set's instant is late and never used; per actuator, a set never uses a
//! sample older than the oldest one the previous set used. Of the samples at
//! or before the last instant only the newest stays held, as the possible
//! start of the next bracket.
//!
//! Accounting: every sample pushed ends in exactly one of [`AlignCounts`]
//! `fused` (used in at least one set, counted once even when it is the end
//! of one bracket and the start of the next), `superseded` (dropped unused:
//! pushed out by [`ALIGN_DEPTH`], or left behind a later set), `late`, or
//! still pending ([`ActuatorAligner::pending`]).

use std::collections::VecDeque;

use crate::assembly::{PeriodEstimate, SkewLimit, UNMEASURED_SKEW_NS};

/// Samples held per actuator while waiting for a set to align (1.28 s at
/// 100 Hz: a stream delayed by half a second more than the others still
/// meets their samples, with room for lost cycles and duplicates).
pub const ALIGN_DEPTH: usize = 128;
/// Longest bracket of an interpolated reading, in measured sample periods:
/// one period with room for jitter, never two (a lost sample).
pub const MAX_BRACKET_PERIODS: f64 = 1.5;

/// One accepted sample waiting to be fused.
#[derive(Debug, Clone, PartialEq)]
pub struct Pending<T> {
    pub timestamp_ns: u64,
    pub sample: T,
}

/// One actuator's reading in a set.
#[derive(Debug, Clone, PartialEq)]
pub enum Reading<T> {
    /// A sample used as it is.
    Sampled(Pending<T>),
    /// Brought to the set's instant, linearly between two consecutive
    /// samples stamped before and after it.
    Interpolated {
        before: Pending<T>,
        after: Pending<T>,
    },
}

impl<T> Reading<T> {
    /// The samples the reading used, older first.
    pub fn samples(&self) -> impl Iterator<Item = &Pending<T>> {
        let (first, second) = match self {
            Reading::Sampled(p) => (p, None),
            Reading::Interpolated { before, after } => (before, Some(after)),
        };
        std::iter::once(first).chain(second)
    }

    /// The weight of the later sample at `instant_ns` (0 for a sampled
    /// reading): value = before + weight · (after − before).
    pub fn after_weight(&self, instant_ns: u64) -> f64 {
        match self {
            Reading::Sampled(_) => 0.0,
            Reading::Interpolated { before, after } => {
                let span = after
                    .timestamp_ns
                    .saturating_sub(before.timestamp_ns)
                    .max(1);
                instant_ns.saturating_sub(before.timestamp_ns) as f64 / span as f64
            }
        }
    }
}

/// One complete set.
#[derive(Debug, Clone, PartialEq)]
pub struct AlignedSet<T> {
    /// The set's instant [ns]: the newest stamp of a picked set, the
    /// reference actuator's stamp of an interpolated one.
    pub instant_ns: u64,
    /// One reading per actuator, in actuator order.
    pub readings: Vec<Reading<T>>,
}

/// What became of one actuator's samples (the ones still held and unused
/// are [`ActuatorAligner::pending`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AlignCounts {
    /// Used in at least one set.
    pub fused: u64,
    /// Dropped unused: pushed out by [`ALIGN_DEPTH`] or left behind a later
    /// set.
    pub superseded: u64,
    /// Stamped at or before the last set's instant on arrival.
    pub late: u64,
}

#[derive(Debug, Clone)]
struct Held<T> {
    pending: Pending<T>,
    used: bool,
}

/// Which held sample(s) of one actuator a set takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pick {
    Sampled(usize),
    /// Indices of the samples before and after the instant.
    Interpolated(usize, usize),
}

/// Most actuators whose picks stay on the stack (a joint has at most
/// that many); an aligner of more finds no set.
const MAX_PICKS: usize = softmesh_schema::JointPose::MAX_ACTUATORS;

/// Emptied `readings` vectors kept for the next sets (a sample completes
/// one set, rarely two).
const MAX_SPARE_SETS: usize = 4;

/// One pick per actuator, in actuator order, on the stack.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Picks {
    picks: [Pick; MAX_PICKS],
    len: usize,
}

impl Picks {
    fn new() -> Self {
        Self {
            picks: [Pick::Sampled(0); MAX_PICKS],
            len: 0,
        }
    }

    /// Adds a pick; `false` when there is no room.
    fn push(&mut self, pick: Pick) -> bool {
        match self.picks.get_mut(self.len) {
            Some(slot) => {
                *slot = pick;
                self.len += 1;
                true
            }
            None => false,
        }
    }

    fn as_slice(&self) -> &[Pick] {
        &self.picks[..self.len]
    }
}

/// A set found in the held samples, not yet taken.
#[derive(Debug, Clone, PartialEq)]
struct Choice {
    instant_ns: u64,
    picks: Picks,
}

/// Whether one actuator can be brought to an instant.
enum Bracket {
    Found(Pick),
    /// No sample after the instant yet.
    Waiting,
    /// Not from the samples held.
    Unusable,
}

/// Aligns the samples of one joint's actuators into complete sets.
#[derive(Debug, Clone)]
pub struct ActuatorAligner<T> {
    /// Held samples per actuator, oldest first.
    held: Vec<VecDeque<Held<T>>>,
    /// Sample period of each actuator's stream.
    periods: Vec<PeriodEstimate>,
    counts: Vec<AlignCounts>,
    skew: SkewLimit,
    /// Instant of the last set handed out.
    last_set_ns: Option<u64>,
    /// Emptied `readings` of sets given back ([`ActuatorAligner::recycle`]).
    spare: Vec<Vec<Reading<T>>>,
}

impl<T: Clone> ActuatorAligner<T> {
    /// An aligner for `actuators` streams and the given skew limit.
    pub fn new(actuators: usize, skew: SkewLimit) -> Self {
        Self {
            held: vec![VecDeque::new(); actuators],
            periods: vec![PeriodEstimate::default(); actuators],
            counts: vec![AlignCounts::default(); actuators],
            skew,
            last_set_ns: None,
            spare: Vec::new(),
        }
    }

    /// The skew limit in force [ns].
    pub fn max_skew_ns(&self) -> u64 {
        self.skew.in_force_ns(&self.periods)
    }

    /// Forgets actuator `index`'s held samples (unused ones count as
    /// superseded) and the last set, so that stamps earlier than that set
    /// may form sets again: its source's clock was re-based (periods are
    /// kept).
    pub fn restart(&mut self, index: usize) {
        if let Some(queue) = self.held.get_mut(index) {
            let unused = queue.drain(..).filter(|h| !h.used).count() as u64;
            self.counts[index].superseded += unused;
        }
        self.last_set_ns = None;
    }

    /// Instant of the last complete set, if any.
    pub fn last_set_ns(&self) -> Option<u64> {
        self.last_set_ns
    }

    /// What became of actuator `index`'s samples so far.
    pub fn counts(&self, index: usize) -> Option<AlignCounts> {
        self.counts.get(index).copied()
    }

    /// Samples of actuator `index` held and not used yet.
    pub fn pending(&self, index: usize) -> Option<usize> {
        let held = self.held.get(index)?;
        Some(held.iter().filter(|h| !h.used).count())
    }

    /// Adds a sample of actuator `index`; returns the sets it completes
    /// (usually none or one; an interpolated reading's later sample may
    /// complete two), in instant order.
    pub fn push(&mut self, index: usize, timestamp_ns: u64, sample: T) -> Vec<AlignedSet<T>> {
        let mut sets = Vec::new();
        self.push_into(index, timestamp_ns, sample, &mut sets);
        sets
    }

    /// [`ActuatorAligner::push`] appending the sets to `sets`: no
    /// allocation once `sets` has room and the sets handed out before were
    /// given back ([`ActuatorAligner::recycle`]).
    pub fn push_into(
        &mut self,
        index: usize,
        timestamp_ns: u64,
        sample: T,
        sets: &mut Vec<AlignedSet<T>>,
    ) {
        let Some(period) = self.periods.get_mut(index) else {
            return;
        };
        period.observe(timestamp_ns);
        if self.last_set_ns.is_some_and(|last| timestamp_ns <= last) {
            self.counts[index].late += 1;
            return;
        }
        self.hold(index, timestamp_ns, sample);
        while let Some(choice) = self.next_choice(timestamp_ns) {
            sets.push(self.take(choice));
        }
    }

    /// Takes back a set handed out, its `readings` vector to serve the
    /// next set.
    pub fn recycle(&mut self, set: AlignedSet<T>) {
        let mut readings = set.readings;
        if self.spare.len() < MAX_SPARE_SETS && readings.capacity() > 0 {
            readings.clear();
            self.spare.push(readings);
        }
    }

    fn hold(&mut self, index: usize, timestamp_ns: u64, sample: T) {
        let queue = &mut self.held[index];
        if queue.len() == ALIGN_DEPTH && queue.pop_front().is_some_and(|h| !h.used) {
            self.counts[index].superseded += 1;
        }
        let at = queue.partition_point(|h| h.pending.timestamp_ns <= timestamp_ns);
        let pending = Pending {
            timestamp_ns,
            sample,
        };
        queue.insert(
            at,
            Held {
                pending,
                used: false,
            },
        );
    }

    /// The picked set around `anchor_ns`, else the first interpolated one.
    fn next_choice(&self, anchor_ns: u64) -> Option<Choice> {
        self.picked_around(anchor_ns)
            .or_else(|| self.first_interpolated())
    }

    /// Per actuator the held sample after the last set nearest to
    /// `anchor_ns`, if they all lie within the skew limit.
    fn picked_around(&self, anchor_ns: u64) -> Option<Choice> {
        if self.held.is_empty() {
            return None;
        }
        let mut picks = Picks::new();
        let (mut oldest, mut newest) = (u64::MAX, 0);
        for queue in &self.held {
            let i = self.nearest_after_last_set(queue, anchor_ns)?;
            let t = queue[i].pending.timestamp_ns;
            (oldest, newest) = (oldest.min(t), newest.max(t));
            if !picks.push(Pick::Sampled(i)) {
                return None;
            }
        }
        (newest - oldest <= self.max_skew_ns()).then_some(Choice {
            instant_ns: newest,
            picks,
        })
    }

    fn nearest_after_last_set(&self, queue: &VecDeque<Held<T>>, anchor_ns: u64) -> Option<usize> {
        let from = self.first_after_last_set(queue);
        (from..queue.len()).min_by_key(|&i| queue[i].pending.timestamp_ns.abs_diff(anchor_ns))
    }

    fn first_after_last_set(&self, queue: &VecDeque<Held<T>>) -> usize {
        match self.last_set_ns {
            Some(last) => queue.partition_point(|h| h.pending.timestamp_ns <= last),
            None => 0,
        }
    }

    /// The oldest reference instant after the last set at which every
    /// actuator has a reading.
    fn first_interpolated(&self) -> Option<Choice> {
        let (reference, others) = self.held.split_first()?;
        let from = self.first_after_last_set(reference);
        for (candidate, held) in reference.iter().enumerate().skip(from) {
            let instant_ns = held.pending.timestamp_ns;
            let mut picks = Picks::new();
            picks.push(Pick::Sampled(candidate));
            for queue in others {
                match self.bracket(queue, instant_ns) {
                    Bracket::Found(pick) => {
                        if !picks.push(pick) {
                            return None;
                        }
                    }
                    // No actuator gets a later sample for a later instant.
                    Bracket::Waiting => return None,
                    Bracket::Unusable => break,
                }
            }
            if picks.len == self.held.len() {
                return Some(Choice { instant_ns, picks });
            }
        }
        None
    }

    /// The boards' sample period [ns]: the shortest of the streams' (the
    /// boards of a joint share one rate, and a stream whose early samples
    /// were lost or delayed reads long), a stream not measured yet counting
    /// as twice [`UNMEASURED_SKEW_NS`].
    pub fn sample_period_ns(&self) -> u64 {
        self.periods
            .iter()
            .map(|p| p.period_ns().unwrap_or(2 * UNMEASURED_SKEW_NS))
            .min()
            .unwrap_or(2 * UNMEASURED_SKEW_NS)
    }

    /// How an actuator (its held samples `queue`) reads at `instant_ns`.
    fn bracket(&self, queue: &VecDeque<Held<T>>, instant_ns: u64) -> Bracket {
        let after = queue.partition_point(|h| h.pending.timestamp_ns <= instant_ns);
        if after > 0 && queue[after - 1].pending.timestamp_ns == instant_ns {
            return Bracket::Found(Pick::Sampled(after - 1));
        }
        if after == queue.len() {
            return Bracket::Waiting;
        }
        if after == 0 {
            return Bracket::Unusable;
        }
        let (t0, t1) = (
            queue[after - 1].pending.timestamp_ns,
            queue[after].pending.timestamp_ns,
        );
        let period_ns = self.sample_period_ns();
        let spans_one_period = (t1 - t0) as f64 <= MAX_BRACKET_PERIODS * period_ns as f64;
        let nearer_ns = (instant_ns - t0).min(t1 - instant_ns);
        if spans_one_period && nearer_ns <= self.max_skew_ns() {
            Bracket::Found(Pick::Interpolated(after - 1, after))
        } else {
            Bracket::Unusable
        }
    }

    /// Hands out the chosen set, marks its samples used and lets go of the
    /// samples it leaves behind.
    fn take(&mut self, choice: Choice) -> AlignedSet<T> {
        let mut readings = self.spare.pop().unwrap_or_default();
        readings.reserve(choice.picks.len);
        for (k, pick) in choice.picks.as_slice().iter().enumerate() {
            let reading = match *pick {
                Pick::Sampled(i) => Reading::Sampled(self.use_sample(k, i)),
                Pick::Interpolated(b, a) => Reading::Interpolated {
                    before: self.use_sample(k, b),
                    after: self.use_sample(k, a),
                },
            };
            readings.push(reading);
        }
        self.last_set_ns = Some(choice.instant_ns);
        for k in 0..self.held.len() {
            self.release_behind(k, choice.instant_ns);
        }
        AlignedSet {
            instant_ns: choice.instant_ns,
            readings,
        }
    }

    fn use_sample(&mut self, index: usize, at: usize) -> Pending<T> {
        let held = &mut self.held[index][at];
        if !held.used {
            held.used = true;
            self.counts[index].fused += 1;
        }
        held.pending.clone()
    }

    /// Drops actuator `index`'s samples stamped at or before `instant_ns`
    /// but the newest of them.
    fn release_behind(&mut self, index: usize, instant_ns: u64) {
        let queue = &mut self.held[index];
        let behind = queue.partition_point(|h| h.pending.timestamp_ns <= instant_ns);
        for held in queue.drain(..behind.saturating_sub(1)) {
            if !held.used {
                self.counts[index].superseded += 1;
            }
        }
    }
}

#[cfg(test)]
#[path = "aligner_tests.rs"]
mod tests;
