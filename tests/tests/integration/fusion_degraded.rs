//! Killing one actuator's samples marks its joint degraded; resuming them
//! clears it. The fusion process runs as its own process; this test plays
//! the edge agent, publishing raw samples on Zenoh.
//!
//! Only the order of events is checked here, never how fast they came: the
//! timing (the first Degraded pose in the first poll past `stale_after`,
//! repeats at most every 100 ms, Ok again with the first fresh set) is
//! checked on a virtual clock in fusion/tests/integration/engine_staleness.rs.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use softmesh_schema::codec;
use softmesh_schema::{
    keys, ActuatorSample, FusedKind, JointPose, Quality, SampleStatus, SourceId, Stamp,
};
use softmesh_tests::{endpoint, free_port, spawn_fusion, temp_file, test_session, unique_site};
use softmesh_transport::{now_ns, Publisher, Subscriber, Transport};

fn fusion_config(site: &str, listen: &str) -> String {
    format!(
        r#"
node = "fusion"
ingest = "zenoh"
publish_iceoryx2 = false
[zenoh]
listen = ["{listen}"]
[engine]
site = "{site}"
stale_after_ms = 300
pressure_lag_s = 0.0
[[engine.joints]]
device = "j1"
"#
    )
}

/// Publishes four actuators at 100 Hz; actuator a1 only while `a1_on`.
fn play_edge(
    zenoh: softmesh_transport::ZenohTransport,
    site: String,
    a1_on: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let publishers: Vec<_> = (1..=4)
            .map(|i| {
                let key = keys::raw(&site, "j1", format!("a{i}")).unwrap();
                zenoh.publisher(&key, "test").unwrap()
            })
            .collect();
        let mut seq = 0u64;
        while !stop.load(Ordering::Relaxed) {
            let t = now_ns();
            for (i, p) in publishers.iter().enumerate() {
                if i == 0 && !a1_on.load(Ordering::Relaxed) {
                    continue;
                }
                let sample = ActuatorSample {
                    stamp: Stamp {
                        source: SourceId::new(&format!("ospj-{}", i + 1)).unwrap(),
                        timestamp_ns: t,
                        sequence: seq,
                    },
                    pressure_pa: 10_000.0,
                    range_m: [0.052, 0.050, 0.048, 0.050][i],
                    status: SampleStatus::VALID,
                };
                p.publish(&codec::encode(&sample).unwrap()).unwrap();
            }
            seq += 1;
            std::thread::sleep(Duration::from_millis(10));
        }
    })
}

/// Waits up to `timeout` for a pose of the given quality; returns when it came.
fn wait_for_quality(
    sub: &mut impl Subscriber,
    quality: Quality,
    timeout: Duration,
) -> Option<Duration> {
    let start = Instant::now();
    while start.elapsed() < timeout {
        if let Some(e) = sub.recv_timeout(Duration::from_millis(50)).unwrap() {
            let pose: JointPose = codec::decode(&e.payload).expect("fused pose decodes");
            if pose.quality == quality {
                return Some(start.elapsed());
            }
        }
    }
    None
}

#[test]
fn silencing_one_actuator_degrades_its_joint_and_resuming_clears_it() {
    let site = unique_site("degraded");
    let port = free_port();
    let config = temp_file("fusion.toml", &fusion_config(&site, &endpoint(port)));
    let _fusion = spawn_fusion(&config);
    let zenoh = test_session(&endpoint(port));
    let mut poses = zenoh
        .subscriber(&keys::fused(&site, "j1", FusedKind::Pose).unwrap())
        .unwrap();
    let (a1_on, stop) = (
        Arc::new(AtomicBool::new(true)),
        Arc::new(AtomicBool::new(false)),
    );
    let edge = play_edge(zenoh.clone(), site.clone(), a1_on.clone(), stop.clone());

    // Ends with the first Ok pose: start-up and connection, a second or two
    // here; 60 s is many times that.
    assert!(
        wait_for_quality(&mut poses, Quality::Ok, Duration::from_secs(60)).is_some(),
        "no Ok pose while all four actuators publish"
    );
    a1_on.store(false, Ordering::Relaxed);
    // Ends with the first Degraded pose, due 300 ms (stale_after) after a1's
    // last sample; 10 s is tens of times that. How soon is not checked here
    // (see engine_staleness.rs).
    let degraded = wait_for_quality(&mut poses, Quality::Degraded, Duration::from_secs(10));
    assert!(
        degraded.is_some(),
        "joint not degraded within 10 s of silencing a1"
    );
    a1_on.store(true, Ordering::Relaxed);
    // Ends with the first Ok pose, due with a1's next set (10 ms); 10 s is
    // hundreds of times that.
    let recovered = wait_for_quality(&mut poses, Quality::Ok, Duration::from_secs(10));
    assert!(
        recovered.is_some(),
        "joint not Ok within 10 s of resuming a1"
    );
    stop.store(true, Ordering::Relaxed);
    edge.join().unwrap();
}
