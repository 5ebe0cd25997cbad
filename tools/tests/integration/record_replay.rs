//! Replay pacing and selection: messages come out in receive-time order, at
//! the recorded pace divided by --speed (or at once with speed 0), and only
//! on topics the --keys filters select.

use std::time::Duration;

use softmesh_schema::{KeyExpr, MessageKind};
use softmesh_tools::record::{check_speed, due_after, playlist, read_recording, selected};

use crate::record_support::{every_kind, record_in_memory, topic};

#[test]
fn replay_is_due_at_the_recorded_offset_divided_by_the_speed() {
    let t0 = 1_000_000_000;
    assert_eq!(due_after(t0, t0, 1.0), Some(Duration::ZERO));
    assert_eq!(
        due_after(t0, t0 + 500_000_000, 1.0),
        Some(Duration::from_millis(500))
    );
    assert_eq!(
        due_after(t0, t0 + 500_000_000, 2.0),
        Some(Duration::from_millis(250))
    );
    assert_eq!(
        due_after(t0, t0 + 500_000_000, 0.5),
        Some(Duration::from_secs(1))
    );
    assert_eq!(
        due_after(t0, t0 - 5, 1.0),
        Some(Duration::ZERO),
        "earlier than the first: due now"
    );
    assert_eq!(
        due_after(t0, t0 + 500_000_000, 0.0),
        None,
        "speed 0: as fast as possible"
    );
}

#[test]
fn speed_must_be_finite_and_not_negative() {
    assert_eq!(check_speed(0.0).unwrap(), 0.0);
    assert_eq!(check_speed(4.0).unwrap(), 4.0);
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        assert!(check_speed(bad).is_err(), "{bad}");
    }
}

#[test]
fn key_filters_select_topics_with_zenoh_wildcards() {
    let fused = KeyExpr::from_user("softmesh/lab/fused/**").unwrap();
    let one_raw = KeyExpr::from_user("softmesh/lab/raw/j1/*").unwrap();
    assert!(selected(
        "softmesh/lab/fused/j1/pose",
        std::slice::from_ref(&fused)
    ));
    assert!(!selected(
        "softmesh/lab/raw/j1/a1",
        std::slice::from_ref(&fused)
    ));
    assert!(selected(
        "softmesh/lab/raw/j1/a1",
        &[fused, one_raw.clone()]
    ));
    assert!(!selected("softmesh/lab/raw/j2/a1", &[one_raw]));
    assert!(
        selected("softmesh/lab/health/edge-1", &[]),
        "no filter selects everything"
    );
    assert!(
        !selected("not a key expr/**/x*", &[]),
        "a topic that is no key is never replayed"
    );
}

#[test]
fn the_playlist_keeps_selected_topics_in_receive_time_order() {
    let mut sent = every_kind(3);
    sent.reverse(); // recorded out of order: replay still goes by log time
    let readout = read_recording(&record_in_memory(&sent)).unwrap();
    let filter = KeyExpr::from_user("softmesh/lab/fused/**").unwrap();
    let list = playlist(&readout.messages, &[filter]);
    assert_eq!(list.len(), 3 * 6, "six fused kinds, three rounds");
    assert!(list
        .windows(2)
        .all(|w| w[0].log_time_ns <= w[1].log_time_ns));
    assert!(list.iter().all(|m| m.topic.contains("/fused/")));
    assert!(!list.iter().any(|m| m.topic == topic(MessageKind::Health)));
}
