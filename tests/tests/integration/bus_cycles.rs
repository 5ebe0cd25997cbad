//! An edge agent batching per bus (`--batching bus`: one BusCycle per bus
//! cycle on `softmesh/<site>/bus/<node>`) feeds a fusion process: over
//! iceoryx2 when co-located (found through the agent's liveliness tokens,
//! with raw samples kept off Zenoh), and over Zenoh when the fusion process
//! takes raw samples from Zenoh only. Fused poses appear either way, and
//! the fusion process's health counts what came in on the route.

use std::time::Duration;

use softmesh_schema::codec;
use softmesh_schema::{keys, BusCycle, FusedKind, Health, JointPose};
use softmesh_tests::{
    bin, endpoint, eventually, free_port, spawn_joint_fusion, test_session, unique_site, Proc,
};
use softmesh_transport::{Subscriber, Transport, ZenohTransport};

/// A fusion process for joint j1 with `ingest` and `ingest_wait`.
fn fusion(site: &str, port: u16, ingest: &str, ingest_wait: &str) -> Proc {
    let settings = format!("ingest = \"{ingest}\"\ningest_wait = \"{ingest_wait}\"");
    spawn_joint_fusion(site, port, &settings, "")
}

/// The simulated joint j1, batched per bus, with `extra` arguments.
fn batching_edge(site: &str, port: u16, extra: &[&str]) -> Proc {
    let mut args: Vec<String> = [
        "--sim",
        "joint",
        "--site",
        site,
        "--node",
        "edge-bus",
        "--batching",
        "bus",
        "--zenoh-connect",
    ]
    .iter()
    .map(|s| (*s).to_owned())
    .collect();
    args.push(endpoint(port));
    args.extend(extra.iter().map(|s| (*s).to_owned()));
    Proc::spawn("edge", &bin("softmesh-edge"), &args)
}

fn first_pose(observer: &ZenohTransport, site: &str) -> JointPose {
    let mut poses = observer
        .subscriber(&keys::fused(site, "j1", FusedKind::Pose).unwrap())
        .unwrap();
    // Ends with the first pose: start-up, connection and liveliness-driven
    // route choice take a few seconds here; 120 s is many times that.
    eventually(Duration::from_secs(120), || {
        poses
            .recv_timeout(Duration::from_millis(100))
            .unwrap()
            .map(|e| codec::decode::<JointPose>(&e.payload).unwrap())
    })
    .expect("fused poses appear from bus cycles")
}

/// `(ingest.iceoryx2, ingest.zenoh)` of the first health report with any.
fn ingest_routes(observer: &ZenohTransport, site: &str) -> (u64, u64) {
    let mut health = observer
        .subscriber(&keys::health(site, "fusion").unwrap())
        .unwrap();
    // Ends with the first health report with counts; one is published every
    // second and messages already flow; 30 s is many times that.
    eventually(Duration::from_secs(30), || {
        let e = health.recv_timeout(Duration::from_millis(200)).unwrap()?;
        let report: Health = codec::decode(&e.payload).unwrap();
        let count = |name: &str| report.stream(name).map_or(0, |s| s.good);
        let routes = (count("ingest.iceoryx2"), count("ingest.zenoh"));
        (routes.0 + routes.1 > 0).then_some(routes)
    })
    .expect("fusion health reports ingested messages")
}

#[test]
fn a_co_located_fusion_process_takes_bus_cycles_over_iceoryx2() {
    let site = unique_site("bus-shm");
    let port = free_port();
    let fusion = fusion(&site, port, "auto", "spin");
    let observer = test_session(&endpoint(port));
    let mut raw_on_zenoh = observer.subscriber(&keys::raw_all(&site).unwrap()).unwrap();
    let mut bus_on_zenoh = observer.subscriber(&keys::bus_all(&site).unwrap()).unwrap();
    let _edge = batching_edge(&site, port, &["--no-zenoh-raw"]);
    let pose = first_pose(&observer, &site);
    assert!(pose.length_m > 0.03 && pose.length_m < 0.08, "{pose:?}");
    let (shm, zenoh) = ingest_routes(&observer, &site);
    assert!(shm > 0 && zenoh == 0, "iceoryx2 {shm}, zenoh {zenoh}");
    assert!(raw_on_zenoh.try_recv().unwrap().is_none());
    assert!(bus_on_zenoh.try_recv().unwrap().is_none());
    let log = fusion.log();
    assert!(
        log.contains("ingesting bus cycles over iceoryx2") && log.contains("edge-bus"),
        "the fusion process subscribed to the agent's bus key:\n{log}"
    );
}

#[test]
fn a_zenoh_only_fusion_process_takes_bus_cycles_over_zenoh() {
    let site = unique_site("bus-zenoh");
    let port = free_port();
    let _fusion = fusion(&site, port, "zenoh", "event");
    let observer = test_session(&endpoint(port));
    let mut bus_on_zenoh = observer
        .subscriber(&keys::bus_cycle(&site, "edge-bus").unwrap())
        .unwrap();
    let mut per_joint = observer
        .subscriber(&keys::raw_cycle(&site, "j1").unwrap())
        .unwrap();
    let _edge = batching_edge(&site, port, &["--no-iceoryx2"]);
    let pose = first_pose(&observer, &site);
    assert!(pose.length_m > 0.03 && pose.length_m < 0.08, "{pose:?}");
    let (shm, zenoh) = ingest_routes(&observer, &site);
    assert!(zenoh > 0 && shm == 0, "iceoryx2 {shm}, zenoh {zenoh}");
    // Ends with the first BusCycle this observer hears (the subscription
    // predates the edge; it needs the peers to have met); 60 s is many times that.
    let bus: BusCycle = eventually(Duration::from_secs(60), || {
        bus_on_zenoh
            .recv_timeout(Duration::from_millis(100))
            .unwrap()
            .map(|e| codec::decode(&e.payload).unwrap())
    })
    .expect("the agent publishes BusCycles on its bus key");
    assert_eq!(bus.devices[0].device, "j1");
    assert_eq!(bus.devices[0].cycle.samples.len(), 4);
    assert!(
        per_joint.try_recv().unwrap().is_none(),
        "nothing on the per-joint cycle key"
    );
}
