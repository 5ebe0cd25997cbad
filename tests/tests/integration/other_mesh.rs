//! A second mesh on the same names is reported, not mixed in. Here it is a
//! publisher in this test process on an agent's shared-memory key, as a
//! second mesh with the same site and no domain on this host would have:
//! the edge agent warns naming the key and the remedy and counts it
//! (`shm.other_mesh`), and the fusion process counts it too and takes the
//! device over Zenoh from then on, where the other mesh's samples are not.

use std::time::Duration;

use softmesh_schema::codec;
use softmesh_schema::{keys, Health, JointPose};
use softmesh_tests::{
    bin, endpoint, eventually, free_port, joint_poses_and_health, spawn_joint_fusion, test_session,
    unique_site, Proc,
};
use softmesh_transport::shm::{IceoryxTransport, ShmLimits};
use softmesh_transport::{Subscriber, Transport};

/// The next health report of `subscriber` that `check` accepts.
fn health_where(
    subscriber: &mut impl Subscriber,
    check: impl Fn(&Health) -> bool,
) -> Option<Health> {
    // One report a second; 60 s is many times what the change takes.
    eventually(Duration::from_secs(60), || {
        let e = subscriber.recv_timeout(Duration::from_millis(200)).ok()??;
        let report: Health = codec::decode(&e.payload).ok()?;
        check(&report).then_some(report)
    })
}

fn has(report: &Health, name: &str) -> bool {
    report.stream(name).is_some()
}

#[test]
fn a_second_publisher_on_an_agents_shared_memory_key_is_reported_and_not_fused() {
    let site = unique_site("othermesh");
    let port = free_port();
    let mut fusion = spawn_joint_fusion(&site, port, "ingest = \"auto\"", "");
    let observer = test_session(&endpoint(port));
    let (mut poses, mut fusion_health) = joint_poses_and_health(&observer, &site);
    let mut edge_health = observer
        .subscriber(&keys::health(&site, "edge").unwrap())
        .unwrap();
    let mut edge = Proc::spawn(
        "edge",
        &bin("softmesh-edge"),
        &[
            "--sim".into(),
            "joint".into(),
            "--site".into(),
            site.clone(),
            "--zenoh-connect".into(),
            endpoint(port),
        ],
    );
    let on_shm = health_where(&mut fusion_health, |r| has(r, "route.j1.iceoryx2"));
    assert!(
        on_shm.is_some(),
        "j1 comes over iceoryx2 first:\n{}",
        fusion.log()
    );
    assert!(
        !has(on_shm.as_ref().unwrap(), "shm.other_mesh"),
        "nothing to report while one mesh is here: {on_shm:?}"
    );

    let key = keys::raw(&site, "j1", "a1").unwrap();
    let other_mesh = IceoryxTransport::open(ShmLimits::default()).unwrap();
    let _their_publisher = other_mesh.publisher(&key, "ActuatorSample").unwrap();

    let report = health_where(&mut fusion_health, |r| {
        has(r, "route.j1.zenoh") && r.stream("shm.other_mesh").is_some_and(|s| s.bad >= 1)
    });
    assert!(
        report.is_some(),
        "the fusion process counts the second mesh and takes j1 over Zenoh:\n{}",
        fusion.log()
    );
    let report = health_where(&mut edge_health, |r| {
        r.stream("shm.other_mesh").is_some_and(|s| s.bad >= 1)
    });
    assert!(report.is_some(), "the agent counts it:\n{}", edge.log());
    for (name, log) in [("edge", edge.log()), ("fusion", fusion.log())] {
        let warning = log
            .lines()
            .find(|l| l.contains("second mesh publishes") && l.contains(key.as_str()));
        assert!(
            warning.is_some_and(|w| w.contains("domain")),
            "{name} warns naming the key and the remedy:\n{log}"
        );
    }
    // The device goes on, over Zenoh: a pose fused after the switch.
    while poses.try_recv().unwrap().is_some() {}
    let pose = eventually(Duration::from_secs(60), || {
        poses
            .recv_timeout(Duration::from_millis(100))
            .ok()?
            .and_then(|e| codec::decode::<JointPose>(&e.payload).ok())
    });
    assert!(pose.is_some(), "poses go on:\n{}", fusion.log());
    assert!(
        edge.wait(Duration::from_millis(100)).is_none(),
        "the agent keeps running"
    );
    assert!(
        fusion.wait(Duration::from_millis(100)).is_none(),
        "the fusion process keeps running"
    );
}
