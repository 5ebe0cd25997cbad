use super::*;

const MS: u64 = 1_000_000;
const S: u64 = 1_000_000_000;
const BOUNDS: StampBounds = StampBounds {
    max_lead_ns: 50 * MS,
    max_lag_ns: 300 * MS,
};

fn id(name: &str) -> SourceId {
    SourceId::new(name).unwrap()
}

#[test]
fn a_replay_from_years_ago_maps_now_onto_the_log_time() {
    let mut clock = SourceClock::default();
    let (log_start, wall) = (1_702_468_800 * S, 1_797_000_000 * S);
    for i in 0..100 {
        let check = clock.check(
            wall + i * 10 * MS + 300_000,
            log_start + i * 10 * MS,
            BOUNDS,
        );
        assert!(check.is_usable(), "{i}: {check:?}");
    }
    let now = wall + 99 * 10 * MS + 400_000;
    assert!(clock.source_now(now).abs_diff(log_start + 99 * 10 * MS) < MS);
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
    clock.observe(13 * S, 12 * S);
    clock.observe(13 * S + 1, 12 * S);
    assert_eq!(clock.offset_ns(), Some(S as i128));
}

#[test]
fn before_any_sample_source_time_is_host_time() {
    assert_eq!(SourceClock::default().source_now(42), 42);
}

/// A live source: stamped 0.2 ms before receipt, every 10 ms.
fn live(clock: &mut SourceClock, from: u64, count: u64) {
    for i in from..from + count {
        let t = 100 * S + i * 10 * MS;
        assert!(clock.check(t + 200_000, t, BOUNDS).is_usable(), "{i}");
    }
}

#[test]
fn one_far_future_stamp_is_ahead_and_moves_nothing() {
    let mut clock = SourceClock::default();
    live(&mut clock, 0, 10);
    let before = clock.source_now(100 * S + 95 * MS);
    let received = 100 * S + 95 * MS;
    let forged = clock.check(received, u64::MAX / 2, BOUNDS);
    assert!(matches!(forged, StampCheck::Ahead { .. }), "{forged:?}");
    assert_eq!(clock.source_now(100 * S + 95 * MS), before);
    live(&mut clock, 10, 10);
}

#[test]
fn a_stamp_just_past_the_lead_bound_is_ahead_and_one_within_is_not() {
    let mut clock = SourceClock::default();
    live(&mut clock, 0, 1);
    let (t0, rx0) = (100 * S, 100 * S + 200_000);
    // 20 ms of host time later, the stamp may be up to 20 + 50 ms ahead.
    let rx = rx0 + 20 * MS;
    assert_eq!(clock.check(rx, t0 + 69 * MS, BOUNDS), StampCheck::InTime);
    let mut clock = SourceClock::default();
    live(&mut clock, 0, 1);
    assert_eq!(
        clock.check(rx, t0 + 71 * MS, BOUNDS),
        StampCheck::Ahead { by_ns: MS }
    );
}

#[test]
fn one_far_past_stamp_is_late_and_moves_nothing() {
    let mut clock = SourceClock::default();
    live(&mut clock, 0, 10);
    let late = clock.check(100 * S + 100 * MS, 1, BOUNDS);
    assert!(matches!(late, StampCheck::Late { .. }), "{late:?}");
    live(&mut clock, 10, 10);
}

#[test]
fn a_replay_faster_than_real_time_stays_in_bounds() {
    // As fast as possible: 10 ms of log time every 0.1 ms of host time.
    let mut clock = SourceClock::default();
    for i in 0..10_000u64 {
        let check = clock.check(5 * S + i * 100_000, 50 * S + i * 10 * MS, BOUNDS);
        assert!(check.is_usable(), "{i}: {check:?}");
    }
}

#[test]
fn a_source_that_starts_again_is_rebased_after_agreeing_samples() {
    let mut clock = SourceClock::default();
    live(&mut clock, 0, 50);
    // The replay starts again from its beginning, 0.5 s of log time back.
    let rx = 100 * S + 600 * MS;
    let verdicts: Vec<StampCheck> = (0..REBASE_AFTER as u64)
        .map(|i| clock.check(rx + i * 10 * MS, 100 * S + i * 10 * MS, BOUNDS))
        .collect();
    assert!(verdicts[..verdicts.len() - 1]
        .iter()
        .all(|v| matches!(v, StampCheck::Late { .. })));
    assert_eq!(verdicts.last(), Some(&StampCheck::Rebased));
    let next = rx + REBASE_AFTER as u64 * 10 * MS;
    assert_eq!(
        clock.check(next, 100 * S + REBASE_AFTER as u64 * 10 * MS, BOUNDS),
        StampCheck::InTime
    );
    assert!(clock.source_now(next).abs_diff(100 * S + 80 * MS) < MS);
}

#[test]
fn scattered_forged_stamps_never_rebase_a_live_source() {
    let mut clock = SourceClock::default();
    for i in 0..200u64 {
        let t = 100 * S + i * 10 * MS;
        assert!(clock.check(t + 200_000, t, BOUNDS).is_usable());
        let forged = clock.check(t + 300_000, t + 3_600 * S + i * 10 * MS, BOUNDS);
        assert!(
            matches!(forged, StampCheck::Ahead { .. }),
            "{i}: {forged:?}"
        );
    }
}

#[test]
fn each_source_keeps_its_own_time_base() {
    let mut clocks = SourceClocks::new(BOUNDS);
    let (fast, slow) = (id("agent-a"), id("agent-b"));
    let (mut a, mut b) = (0, 0);
    for i in 0..20u64 {
        let rx = 50 * S + i * 10 * MS;
        a = clocks.check(&fast, rx, rx - 100_000).0;
        // b's clock lags by half a second.
        b = clocks.check(&slow, rx, rx - 500 * MS).0;
    }
    let now = 50 * S + 200 * MS;
    assert_eq!(clocks.source_now(a, now), now - 100_000);
    assert_eq!(clocks.source_now(b, now), now - 500 * MS);
    assert_eq!(clocks.source(b), Some(&slow));
}

#[test]
fn the_number_of_clocks_is_bounded_and_the_least_recent_goes_first() {
    let mut clocks = SourceClocks::new(BOUNDS);
    for i in 0..MAX_SOURCES as u64 + 10 {
        clocks.check(&id(&format!("s{i}")), i * MS, i * MS);
    }
    assert_eq!(clocks.len(), MAX_SOURCES);
    assert_eq!(clocks.evicted, 10);
    assert!(clocks.source(0).is_some_and(|s| s.as_str() == "s256"));
}
