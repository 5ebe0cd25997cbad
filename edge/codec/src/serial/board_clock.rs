//! Sans-I/O mapping of a board's own clock column (`t_ms`) onto the host
//! clock, so every row gets its own stamp.
//!
//! Bytes arrive in chunks: one read may hold several rows (7 rows, 70 ms
//! of board time at 100 Hz, is common; a backlog after a stall holds
//! more), all with the same host receive time. A row's stamp is therefore
//! its **board time mapped onto the host clock**:
//!
//! ```text
//! stamp = board_ns + offset,   offset = min over the window of (received_ns − board_ns)
//! ```
//!
//! The smallest `received − board` over a sliding window of
//! [`WINDOW_NS`] (by receive time) is the board-to-host clock offset plus
//! the smallest transport delay; the window lets the estimate follow the
//! drift of the board's crystal. A stamp is never later than its row's
//! receive time (but for the 1 ns steps below), rows read in one chunk keep their board spacing (10 ms at
//! 100 Hz), and the stamps of one board strictly increase (a stamp that
//! would not is moved to 1 ns after the previous one).
//!
//! Robustness, with `t_ms` the board's `millis()` (a `u32` of ms that wraps
//! after 2³² ms, about 49.7 days):
//!
//! * **wrap** — a step back from the last minute before 2³² ms to the
//!   first minute after 0 that is plausible once [`WRAP_MS`] is added is
//!   a wrap: the board time is unwrapped and the
//!   estimate kept ([`BoardClockStats::wraps`]);
//! * **outlier** — a row whose board time goes back, or is more than
//!   [`MAX_LEAD_NS`] ahead of where the estimate from earlier chunks says
//!   the board is at its receive time, does not move the estimate: the row is **kept and
//!   stamped one board step after the row before it**, at most at its
//!   receive time ([`BoardClock::stamp_rejected`]: its values are good, only
//!   its clock field is suspect, and the stamps of a board keep increasing) and counted ([`BoardClockStats::outliers`]). A row
//!   that is merely late (received after a stall) is not an outlier: it
//!   raises no minimum, so it cannot move the estimate;
//! * **restart** — [`REBASE_ROWS`] outliers in a row that agree with each
//!   other (a new, consistent timeline: the board reset without printing
//!   its header, or a host clock step) re-base the estimate on them
//!   ([`BoardClockStats::rebases`]); one garbage value never does;
//! * a header printed again (the board rebooted) calls
//!   [`BoardClock::restart`]: the estimate starts afresh.
//!
//! A garbage time less than [`MAX_LEAD_NS`] ahead cannot be told from a
//! fast row when it arrives. A row more than [`SUSPECT_LEAD_NS`] ahead is
//! taken on probation: if the next row goes back below it but fits the
//! estimate as it was before it, the suspect row is retracted (the
//! estimate restored, the row counted as an outlier and, when its chunk
//! is still being stamped, stamped like an outlier). A fast row is
//! confirmed by the next row not going back.
//!
//! Rows read in one chunk were buffered together, so only the estimate
//! from earlier chunks bounds how far ahead they may be; during the first
//! [`YOUNG_NS`] of a timeline (a backlog read in several pieces biases the
//! first estimate) rows are bounded only by their order and probation.
//!
//! The first row after a start or restart is taken as it is (nothing to
//! judge it against); if it was garbage, the rows after it are outliers
//! and re-base the estimate after [`REBASE_ROWS`] rows.

/// Width of the sliding window of the offset estimate [ns] (2 s).
pub const WINDOW_NS: u64 = 2_000_000_000;
/// Width of one window bucket [ns]; the window keeps 4.
const BUCKET_NS: u64 = 500_000_000;
/// How far ahead of the estimate a row's board time may be [ns] (100 ms):
/// covers a first read that was slower than the later ones and the drift
/// of a ceramic resonator (0.5 % of the window is 10 ms).
pub const MAX_LEAD_NS: i128 = 100_000_000;
/// A row further ahead than this [ns] (20 ms, twice the gripper's row
/// period) is on probation until the next row confirms it.
pub const SUSPECT_LEAD_NS: i128 = 20_000_000;
/// The step between rows before one is measured [ns] (10 ms: 100 Hz).
const DEFAULT_STEP_NS: u64 = 10_000_000;
/// Consecutive agreeing outliers that re-base the estimate.
pub const REBASE_ROWS: u32 = 3;
/// Period of the board's millisecond counter: `millis()` is a `u32`.
pub const WRAP_MS: u64 = 1 << 32;
const WRAP_NS: i128 = WRAP_MS as i128 * 1_000_000;
/// How long a new timeline is young [ns] (1 s): its rows are bounded only
/// by their order (and probation), not by [`MAX_LEAD_NS`].
pub const YOUNG_NS: u64 = 1_000_000_000;
/// A wrap goes from the last minute before 2³² ms to the first after 0.
const WRAP_MARGIN_NS: i128 = 60_000_000_000;

/// Counters of one board's clock since the decoder was created.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BoardClockStats {
    /// Rows stamped from their board time.
    pub mapped_rows: u64,
    /// Times the counter wrapped past 2³² ms.
    pub wraps: u64,
    /// Rows whose board time was rejected (stamped one step after the row
    /// before them).
    pub outliers: u64,
    /// Times the estimate was re-based on a new timeline.
    pub rebases: u64,
}

/// How one row is to be stamped, decided by [`BoardClock::judge`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RowTime {
    /// Board time [ns], unwrapped, on timeline `epoch`: stamped with
    /// [`BoardClock::stamp`] once the whole chunk has been judged.
    Board { board_ns: i128, epoch: u64 },
    /// Its board time was rejected: stamped with
    /// [`BoardClock::stamp_rejected`].
    Received,
}

/// What judging one row's board time found, besides its [`RowTime`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ClockNote {
    /// Nothing remarkable.
    Steady,
    /// The counter wrapped; the row continues the timeline.
    Wrapped,
    /// The board time was rejected; why.
    Outlier(String),
    /// The estimate was re-based on a new timeline; why.
    Rebased(String),
    /// The previous row taken, at `board_ns` on timeline `epoch`, was
    /// retracted as an outlier (this row went back below it but fits the
    /// estimate before it); why. This row itself is taken.
    Retracted {
        board_ns: i128,
        epoch: u64,
        detail: String,
    },
}

/// The estimate before a row taken on probation.
#[derive(Debug, Clone)]
struct Probation {
    buckets: Vec<(u64, i128)>,
    last_board_ns: Option<i128>,
    suspect_board_ns: i128,
}

/// Outliers that agree with each other: maybe a new timeline.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    last_board_ns: i128,
    min_offset_ns: i128,
    rows: u32,
}

/// The board-to-host offset estimate of one board (see the module docs).
#[derive(Debug, Clone, Default)]
pub struct BoardClock {
    /// (bucket index by receive time, smallest offset seen in it).
    buckets: Vec<(u64, i128)>,
    /// Unwrapped board time of the last row taken [ns].
    last_board_ns: Option<i128>,
    /// Wraps added to the raw board time.
    wraps: i128,
    candidate: Option<Candidate>,
    /// Set while the last row taken is on probation.
    probation: Option<Probation>,
    /// Receive time of the chunk being judged.
    chunk_received_ns: Option<u64>,
    /// The offset as it was before that chunk (none on a fresh timeline).
    chunk_offset_ns: Option<i128>,
    /// Receive time of the first row of the current timeline.
    timeline_start_ns: Option<u64>,
    last_stamp_ns: Option<u64>,
    /// The board time and timeline of the last row stamped from its board
    /// time, and the step from the one before it [ns]: a rejected row is
    /// stamped one step after the row before it.
    last_stamped_board: Option<(i128, u64)>,
    step_ns: Option<u64>,
    /// Timelines started so far (restarts and re-bases).
    epoch: u64,
    /// Final offsets of the last few ended timelines, for rows of a chunk
    /// judged before a re-base but stamped after it.
    ended: Vec<(u64, i128)>,
    stats: BoardClockStats,
}

/// Ended timelines whose offsets are kept.
const ENDED_KEPT: usize = 4;

impl BoardClock {
    /// A clock with no estimate yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Counters since creation.
    pub fn stats(&self) -> BoardClockStats {
        self.stats
    }

    /// The current offset (host − board) [ns], if any row was taken.
    pub fn offset_ns(&self) -> Option<i128> {
        self.buckets.iter().map(|(_, offset)| *offset).min()
    }

    /// Forgets the estimate (the board rebooted and said so).
    pub fn restart(&mut self) {
        self.end_timeline();
        self.buckets.clear();
        self.last_board_ns = None;
        self.wraps = 0;
        self.candidate = None;
        self.probation = None;
        self.chunk_offset_ns = None;
    }

    /// Freezes the offset of the current timeline and starts the next.
    fn end_timeline(&mut self) {
        if let Some(offset) = self.offset_ns() {
            if self.ended.len() == ENDED_KEPT {
                self.ended.remove(0);
            }
            self.ended.push((self.epoch, offset));
        }
        self.epoch += 1;
    }

    fn board(&self, board_ns: i128) -> RowTime {
        RowTime::Board {
            board_ns,
            epoch: self.epoch,
        }
    }

    /// Judges the board time `t_ms` of a row received at `received_ns` and,
    /// when it is taken, adds it to the estimate. Rows must be judged in
    /// the order they arrived; stamp them with [`BoardClock::stamp`] after
    /// the last row of their chunk was judged.
    pub fn judge(&mut self, received_ns: u64, t_ms: f64) -> (RowTime, ClockNote) {
        let raw_ns = ms_to_ns(t_ms);
        if self.chunk_received_ns != Some(received_ns) {
            self.chunk_received_ns = Some(received_ns);
            self.chunk_offset_ns = self.offset_ns();
        }
        let Some(last) = self.last_board_ns else {
            self.timeline_start_ns = Some(received_ns);
            self.take(received_ns, raw_ns);
            return (self.board(raw_ns), ClockNote::Steady);
        };
        let board_ns = raw_ns + self.wraps * WRAP_NS;
        let lead = self.lead_ns(received_ns, board_ns);
        if board_ns >= last && self.plausible(received_ns, board_ns) {
            let probation = (lead > SUSPECT_LEAD_NS).then(|| Probation {
                buckets: self.buckets.clone(),
                last_board_ns: self.last_board_ns,
                suspect_board_ns: board_ns,
            });
            self.take(received_ns, board_ns);
            self.probation = probation;
            return (self.board(board_ns), ClockNote::Steady);
        }
        if board_ns < last {
            if let Some(note) = self.retract_suspect(received_ns, board_ns, t_ms) {
                return (self.board(board_ns), note);
            }
        }
        let wrapped = board_ns + WRAP_NS;
        let near_wrap =
            raw_ns < WRAP_MARGIN_NS && last - self.wraps * WRAP_NS > WRAP_NS - WRAP_MARGIN_NS;
        if board_ns < last && wrapped >= last && near_wrap && self.plausible(received_ns, wrapped) {
            self.wraps += 1;
            self.stats.wraps += 1;
            self.take(received_ns, wrapped);
            return (self.board(wrapped), ClockNote::Wrapped);
        }
        self.reject(received_ns, t_ms, raw_ns, last)
    }

    /// The stamp of a row judged [`RowTime::Board`]: its board time on the
    /// host clock with the offset of its timeline as of now (leaving out a
    /// row on probation), strictly after the previous stamp. Call in row
    /// order.
    pub fn stamp(&mut self, board_ns: i128, epoch: u64) -> u64 {
        let offset = if epoch == self.epoch {
            self.offset_for(board_ns)
        } else {
            self.ended
                .iter()
                .find(|(ended, _)| *ended == epoch)
                .map(|(_, offset)| *offset)
        }
        .unwrap_or(0);
        let mapped = (board_ns + offset).clamp(0, i128::from(u64::MAX)) as u64;
        let stamp = match self.last_stamp_ns {
            Some(last) if mapped <= last => last.saturating_add(1),
            _ => mapped,
        };
        self.last_stamp_ns = Some(stamp);
        if let Some((last_board_ns, last_epoch)) = self.last_stamped_board {
            let step = board_ns - last_board_ns;
            if last_epoch == epoch && step > 0 && step <= MAX_LEAD_NS {
                self.step_ns = Some(step as u64);
            }
        }
        self.last_stamped_board = Some((board_ns, epoch));
        self.stats.mapped_rows += 1;
        stamp
    }

    /// The stamp of a row whose board time was rejected (an outlier, or a
    /// suspect retracted): one board step (the last one seen between two
    /// rows, 10 ms until one is) after the previous stamp, but not later
    /// than its receive time, and strictly after the previous stamp. So the
    /// stamps of a board keep increasing and such a row sits where its
    /// board time should have put it, not at the end of its chunk's read.
    /// Call in row order with [`BoardClock::stamp`].
    pub fn stamp_rejected(&mut self, received_ns: u64) -> u64 {
        let stamp = match self.last_stamp_ns {
            Some(last) => last
                .saturating_add(self.step_ns.unwrap_or(DEFAULT_STEP_NS))
                .min(received_ns)
                .max(last.saturating_add(1)),
            None => received_ns,
        };
        self.last_stamp_ns = Some(stamp);
        stamp
    }

    /// The offset a row of the current timeline is stamped with: while a
    /// row is on probation, the estimate from before it for every other
    /// row, so a suspect row cannot drag its chunk-mates' stamps earlier.
    fn offset_for(&self, board_ns: i128) -> Option<i128> {
        match &self.probation {
            Some(probation) if board_ns != probation.suspect_board_ns => probation
                .buckets
                .iter()
                .map(|(_, offset)| *offset)
                .min()
                .or_else(|| self.offset_ns()),
            _ => self.offset_ns(),
        }
    }

    /// `true` unless `board_ns` is more than [`MAX_LEAD_NS`] ahead of the
    /// board time the estimate from before this chunk predicts at
    /// `received_ns`. Rows of one chunk were buffered together: only the
    /// estimate from earlier chunks bounds them (a gap of lost rows inside
    /// the chunk is no lead). During the first [`YOUNG_NS`] of a timeline
    /// (a backlog read in several pieces biases the first estimate) every
    /// row is plausible.
    fn plausible(&self, received_ns: u64, board_ns: i128) -> bool {
        let young = self
            .timeline_start_ns
            .is_none_or(|start| received_ns.saturating_sub(start) < YOUNG_NS);
        young
            || self
                .chunk_offset_ns
                .is_none_or(|offset| board_ns - (i128::from(received_ns) - offset) <= MAX_LEAD_NS)
    }

    /// How far `board_ns` is ahead of the board time the running estimate
    /// (including this chunk's rows) predicts at `received_ns` [ns]
    /// (negative: behind, i.e. received late).
    fn lead_ns(&self, received_ns: u64, board_ns: i128) -> i128 {
        match self.offset_ns() {
            Some(offset) => board_ns - (i128::from(received_ns) - offset),
            None => 0,
        }
    }

    /// Retracts the row on probation when `board_ns`, below it, fits the
    /// estimate from before it; then takes `board_ns`.
    fn retract_suspect(
        &mut self,
        received_ns: u64,
        board_ns: i128,
        t_ms: f64,
    ) -> Option<ClockNote> {
        let probation = self.probation.take()?;
        let fits_before = probation.last_board_ns.is_none_or(|last| board_ns >= last)
            && self.plausible(received_ns, board_ns);
        if !fits_before {
            return None;
        }
        self.buckets = probation.buckets;
        self.last_board_ns = probation.last_board_ns;
        self.stats.outliers += 1;
        self.take(received_ns, board_ns);
        let suspect_ms = probation.suspect_board_ns as f64 * 1e-6;
        Some(ClockNote::Retracted {
            board_ns: probation.suspect_board_ns,
            epoch: self.epoch,
            detail: format!(
                "the row before, t_ms {suspect_ms:.0}, was ahead of the board clock: t_ms {t_ms} \
                 went back below it; that row is an outlier, the estimate restored"
            ),
        })
    }

    /// Adds a taken row to the window (dropping buckets older than it).
    fn take(&mut self, received_ns: u64, board_ns: i128) {
        self.candidate = None;
        self.probation = None;
        self.last_board_ns = Some(board_ns);
        let offset = i128::from(received_ns) - board_ns;
        let bucket = received_ns / BUCKET_NS;
        match self.buckets.last_mut() {
            Some((b, min)) if *b == bucket => *min = (*min).min(offset),
            _ => self.buckets.push((bucket, offset)),
        }
        let oldest = bucket.saturating_sub(WINDOW_NS / BUCKET_NS - 1);
        self.buckets.retain(|(b, _)| *b >= oldest);
    }

    /// A row the estimate rejects: an outlier, or the row that completes
    /// a new timeline.
    fn reject(
        &mut self,
        received_ns: u64,
        t_ms: f64,
        raw_ns: i128,
        last: i128,
    ) -> (RowTime, ClockNote) {
        let offset = i128::from(received_ns) - raw_ns;
        let candidate = match self.candidate {
            Some(c)
                if raw_ns >= c.last_board_ns
                    && raw_ns - (i128::from(received_ns) - c.min_offset_ns) <= MAX_LEAD_NS =>
            {
                Candidate {
                    last_board_ns: raw_ns,
                    min_offset_ns: c.min_offset_ns.min(offset),
                    rows: c.rows + 1,
                }
            }
            _ => Candidate {
                last_board_ns: raw_ns,
                min_offset_ns: offset,
                rows: 1,
            },
        };
        if candidate.rows >= REBASE_ROWS {
            let previous = last as f64 * 1e-6;
            self.rebase(received_ns, candidate);
            let row = self.board(raw_ns);
            let detail = format!(
                "board clock restarted: t_ms {t_ms} after {previous:.0} ms on the old timeline \
                 ({REBASE_ROWS} rows agree); offset estimate re-based"
            );
            return (row, ClockNote::Rebased(detail));
        }
        self.candidate = Some(candidate);
        self.stats.outliers += 1;
        let detail = match self.offset_ns() {
            Some(offset) => {
                let predicted = (i128::from(received_ns) - offset) as f64 * 1e-6;
                format!(
                    "t_ms {t_ms} is far from the board time expected at its arrival \
                     ({predicted:.0} ms, last {:.0} ms): row stamped one board step after the row before it",
                    last as f64 * 1e-6
                )
            }
            None => {
                format!("t_ms {t_ms} rejected: row stamped one board step after the row before it")
            }
        };
        (RowTime::Received, ClockNote::Outlier(detail))
    }

    /// Starts a new timeline from the agreeing outliers of `candidate`.
    fn rebase(&mut self, received_ns: u64, candidate: Candidate) {
        self.stats.rebases += 1;
        self.end_timeline();
        self.wraps = 0;
        self.chunk_offset_ns = None;
        self.timeline_start_ns = Some(received_ns);
        self.buckets = vec![(received_ns / BUCKET_NS, candidate.min_offset_ns)];
        self.take(received_ns, candidate.last_board_ns);
    }
}

/// Largest board time magnitude kept [ns] (about 146 years): garbage stays
/// garbage, and the arithmetic on it cannot overflow.
const BOARD_NS_LIMIT: i128 = 1 << 62;

/// Board milliseconds to nanoseconds, clamped to ±[`BOARD_NS_LIMIT`].
fn ms_to_ns(t_ms: f64) -> i128 {
    ((t_ms * 1e6).round() as i128).clamp(-BOARD_NS_LIMIT, BOARD_NS_LIMIT)
}

#[cfg(test)]
#[path = "board_clock_tests.rs"]
mod tests;
