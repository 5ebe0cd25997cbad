//! The sources' clock as seen from the fusion process.
//!
//! Samples carry their source's timestamps: the receive time of a live bus,
//! the simulated time of the simulator (which may fall behind the wall
//! clock), the recorded time of a replayed log (years ago). Staleness must
//! be judged on that time base, not on the fusion host's wall clock, or a
//! replay would be stale on arrival. [`SourceClock`] estimates the offset
//! between the two — the smallest `received − timestamp` over a sliding
//! window, which is the transport delay plus any clock offset — and maps
//! "now" onto the sources' time base.

/// Width of one window bucket [ns].
const BUCKET_NS: u64 = 500_000_000;
/// Buckets kept: the window spans 2 s.
const BUCKETS: usize = 4;

/// Offset between the fusion host's clock and the samples' clock.
#[derive(Debug, Clone, Default)]
pub struct SourceClock {
    /// (bucket index by receive time, smallest offset seen in it).
    buckets: Vec<(u64, i128)>,
}

impl SourceClock {
    /// Notes one sample received at `received_ns` (host clock) stamped
    /// `timestamp_ns` (source clock).
    pub fn observe(&mut self, received_ns: u64, timestamp_ns: u64) {
        let offset = i128::from(received_ns) - i128::from(timestamp_ns);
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

    /// `now_ns` (host clock) on the sources' time base; `now_ns` itself
    /// before the first sample.
    pub fn source_now(&self, now_ns: u64) -> u64 {
        match self.offset_ns() {
            Some(offset) => (i128::from(now_ns) - offset).clamp(0, i128::from(u64::MAX)) as u64,
            None => now_ns,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: u64 = 1_000_000_000;

    #[test]
    fn a_replay_from_years_ago_maps_now_onto_the_log_time() {
        let mut clock = SourceClock::default();
        let (log_start, wall) = (1_702_468_800 * S, 1_797_000_000 * S);
        for i in 0..100 {
            clock.observe(wall + i * 10_000_000 + 300_000, log_start + i * 10_000_000);
        }
        let now = wall + 99 * 10_000_000 + 400_000;
        let source_now = clock.source_now(now);
        assert!(source_now.abs_diff(log_start + 99 * 10_000_000) < 1_000_000);
    }

    #[test]
    fn silence_advances_source_time_with_the_wall_clock() {
        let mut clock = SourceClock::default();
        clock.observe(10 * S, 5 * S);
        assert_eq!(clock.source_now(12 * S), 7 * S);
    }

    #[test]
    fn the_offset_is_the_smallest_delay_in_the_window_and_forgets_old_buckets() {
        let mut clock = SourceClock::default();
        clock.observe(10 * S, 10 * S - 1_000);
        clock.observe(10 * S + 100, 10 * S - 50_000);
        assert_eq!(clock.offset_ns(), Some(1_000));
        // Three seconds later the source clock has jumped back by 1 s: the
        // old, smaller offset leaves the window.
        clock.observe(13 * S, 12 * S);
        clock.observe(13 * S + 1, 12 * S);
        assert_eq!(clock.offset_ns(), Some(S as i128));
    }

    #[test]
    fn before_any_sample_source_time_is_host_time() {
        assert_eq!(SourceClock::default().source_now(42), 42);
    }
}
