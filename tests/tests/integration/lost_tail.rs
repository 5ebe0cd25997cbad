//! A stream whose last samples are lost in transit and whose agent then
//! stops for good: no later sample reveals the gap, so the fusion process
//! counts the tail from the agent's last health report
//! (`last_sequence.<stream>`), once the stream has been silent
//! `stale_after`, even when that report came before the silence (the
//! agent never reports again).
//!
//! The test is the agent: it publishes joint j1's four streams at 100 Hz
//! over Zenoh, leaves out a2's last ten samples, then publishes one health
//! report naming each stream's last sequence and stops.

use std::time::{Duration, Instant};

use softmesh_schema::{codec, health::LAST_SEQUENCE, keys, Health, SourceId, Stamp, StreamHealth};
use softmesh_tests::{
    endpoint, eventually, free_port, joint_poses_and_health, publish_actuator_sample,
    spawn_joint_fusion, test_session, unique_site, ActuatorStreams,
};
use softmesh_transport::{Publisher, Subscriber, Transport};

const SETS: u64 = 100;
const LOST_TAIL: u64 = 10;

#[test]
fn a_tail_lost_before_its_agent_stopped_is_counted_from_the_agents_last_report() {
    let site = unique_site("tail");
    let port = free_port();
    let _fusion = spawn_joint_fusion(&site, port, "", "");
    let observer = test_session(&endpoint(port));
    let (_poses, mut health) = joint_poses_and_health(&observer, &site);
    let ActuatorStreams {
        publishers,
        sources,
    } = ActuatorStreams::new(&observer, &site, "j1", "tail");
    // Until the fusion process takes them (its subscription is made once
    // the session connects), the first sets may be missed: they would be
    // counted lost too, so wait for a first accepted sample first.
    let in_count = |report: &Health, stream: &str| {
        report
            .stream(&format!("in.j1/{stream}"))
            .map_or(0, |s| s.good)
    };
    let start = Instant::now();
    let mut sequence = 0u64;
    let publish_set = |sequence: u64, skip_a2: bool| {
        for (i, (publisher, source)) in publishers.iter().zip(&sources).enumerate() {
            if skip_a2 && i == 1 {
                continue;
            }
            publish_actuator_sample(publisher, source, sequence);
        }
    };
    eventually(Duration::from_secs(60), || {
        sequence += 1;
        publish_set(sequence, false);
        std::thread::sleep(Duration::from_millis(10));
        let e = health.try_recv().unwrap()?;
        let report: Health = codec::decode(&e.payload).unwrap();
        (in_count(&report, "a1") > 0).then_some(())
    })
    .expect("the fusion process takes the streams");
    let first_counted = sequence;
    for _ in 0..SETS {
        sequence += 1;
        publish_set(sequence, sequence > first_counted + SETS - LOST_TAIL);
        std::thread::sleep(Duration::from_millis(10));
    }
    // The agent's last report, at once (a2 is not silent yet), then no more.
    let report = Health {
        stamp: Stamp::new(
            SourceId::new("tail-agent").unwrap(),
            softmesh_transport::now_ns(),
            1,
        ),
        node: "tail-agent".into(),
        uptime_s: start.elapsed().as_secs_f64(),
        streams: (1..=4)
            .map(|i| StreamHealth {
                name: format!("{LAST_SEQUENCE}j1/a{i}"),
                rate_hz: 100.0,
                good: sequence,
                bad: 0,
            })
            .collect(),
        buses: Vec::new(),
    };
    observer
        .publisher(&keys::health(&site, "tail-agent").unwrap(), "Health")
        .unwrap()
        .publish(&codec::encode(&report).unwrap())
        .unwrap();
    let reported = Instant::now();
    let lost = |report: &Health, stream: &str| {
        report
            .stream(&format!("lost.j1/{stream}"))
            .map_or(0, |s| s.bad)
    };
    let last = eventually(Duration::from_secs(30), || {
        let e = health.try_recv().unwrap()?;
        let report: Health = codec::decode(&e.payload).unwrap();
        (lost(&report, "a2") >= LOST_TAIL).then_some(report)
    });
    let last = last.expect("a2's tail counted lost");
    eprintln!(
        "lost tail: {LOST_TAIL} of a2's samples counted lost {:.2} s after the agent's last report",
        reported.elapsed().as_secs_f64()
    );
    assert_eq!(lost(&last, "a2"), LOST_TAIL, "exactly the tail: {last:#?}");
    // The four streams' subscription is one, so they start at one set.
    let taken = in_count(&last, "a1");
    assert!(taken >= SETS, "{last:#?}");
    for stream in ["a1", "a3", "a4"] {
        assert_eq!(lost(&last, stream), 0, "{stream} lost nothing: {last:#?}");
        assert_eq!(in_count(&last, stream), taken, "{stream}: {last:#?}");
    }
    assert_eq!(in_count(&last, "a2"), taken - LOST_TAIL, "{last:#?}");
}
