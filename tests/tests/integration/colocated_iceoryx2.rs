//! Co-located edge agent and fusion process exchange raw samples over
//! iceoryx2 shared memory: with raw samples kept off Zenoh entirely, fused
//! poses still appear, and the fusion process's health says every sample
//! came in over iceoryx2 — whether the fusion loop waits for iceoryx2
//! events or busy-polls its subscriptions (`ingest_wait = "spin"`).

use std::time::Duration;

use softmesh_schema::codec;
use softmesh_schema::{keys, Health, JointPose};
use softmesh_tests::{
    bin, endpoint, eventually, free_port, joint_poses_and_health, spawn_joint_fusion, test_session,
    unique_site, Proc,
};
use softmesh_transport::{Subscriber, Transport};

#[test]
fn with_raw_samples_off_zenoh_fusion_ingests_them_over_iceoryx2() {
    ingests_over_iceoryx2("event");
}

#[test]
fn a_spinning_fusion_loop_ingests_iceoryx2_samples_too() {
    ingests_over_iceoryx2("spin");
}

fn ingests_over_iceoryx2(ingest_wait: &str) {
    let site = unique_site(&format!("iceoryx-{ingest_wait}"));
    let port = free_port();
    let settings = format!("ingest = \"auto\"\ningest_wait = \"{ingest_wait}\"");
    let fusion = spawn_joint_fusion(&site, port, &settings, "");
    let observer = test_session(&endpoint(port));
    let (mut poses, mut health) = joint_poses_and_health(&observer, &site);
    let mut raw_on_zenoh = observer.subscriber(&keys::raw_all(&site).unwrap()).unwrap();
    let _edge = Proc::spawn(
        "edge",
        &bin("softmesh-edge"),
        &[
            "--sim".into(),
            "joint".into(),
            "--site".into(),
            site.clone(),
            "--no-zenoh-raw".into(),
            "--zenoh-connect".into(),
            endpoint(port),
        ],
    );
    // Ends with the first pose: start-up, connection and liveliness-driven
    // route choice take a few seconds here; 120 s is many times that.
    let pose = eventually(Duration::from_secs(120), || {
        poses
            .recv_timeout(Duration::from_millis(100))
            .unwrap()
            .map(|e| codec::decode::<JointPose>(&e.payload).unwrap())
    })
    .expect("fused poses appear while raw samples travel only over shared memory");
    assert!(pose.length_m > 0.03 && pose.length_m < 0.08, "{pose:?}");
    // Ends with the first health report counting iceoryx2 samples; one is
    // published every second and samples already flow; 30 s is many times that.
    let routes = eventually(Duration::from_secs(30), || {
        let e = health.recv_timeout(Duration::from_millis(200)).unwrap()?;
        let report: Health = codec::decode(&e.payload).unwrap();
        let count = |name: &str| report.stream(name).map(|s| s.good);
        match count("ingest.iceoryx2") {
            Some(n) if n > 0 => Some((n, count("ingest.zenoh").unwrap_or(0))),
            _ => None,
        }
    })
    .expect("fusion health reports samples received over iceoryx2");
    assert_eq!(routes.1, 0, "no raw sample came over Zenoh: {routes:?}");
    assert!(
        raw_on_zenoh.try_recv().unwrap().is_none(),
        "raw samples must not be on Zenoh in this test"
    );
    // The wait mode asked for is the one the fusion loop runs.
    let mode = if ingest_wait == "spin" {
        "Spin"
    } else {
        "Event"
    };
    let log = fusion.log();
    assert!(
        log.contains(&format!("ingest_wait={mode}")),
        "fusion log does not name ingest_wait={mode}:\n{log}"
    );
}
