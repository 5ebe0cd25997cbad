//! The default `ingest = "auto"` routes each device by where its agent
//! runs: an agent announcing another host (with shared memory off, as a
//! remote machine would be) is ingested over Zenoh, a co-located agent over
//! iceoryx2, both into one fusion process, and the fusion process's own
//! liveliness tokens never count as a co-located agent. Health names each
//! device's route.

use std::time::Duration;

use softmesh_schema::codec;
use softmesh_schema::{keys, FusedKind, Health, JointPose};
use softmesh_tests::{
    bin, endpoint, eventually, free_port, spawn_fusion, temp_file, test_session, unique_site, Proc,
};
use softmesh_transport::{Subscriber, Transport};

fn edge_config(site: &str, port: u16, node: &str, host: Option<&str>, preset: &str) -> String {
    let host_line = host.map_or(String::new(), |h| format!("host = \"{h}\"\n"));
    let iceoryx2 = host.is_none();
    format!(
        "site = \"{site}\"\nnode = \"{node}\"\n{host_line}iceoryx2 = {iceoryx2}\n\
         [zenoh]\nconnect = [\"{}\"]\n[sim]\npreset = \"{preset}\"\n",
        endpoint(port)
    )
}

#[test]
fn a_remote_agent_comes_over_zenoh_and_a_co_located_one_over_iceoryx2_by_default() {
    let site = unique_site("routingauto");
    let port = free_port();
    let fusion_config = temp_file(
        "fusion.toml",
        &format!(
            "[zenoh]\nlisten = [\"{}\"]\n[engine]\nsite = \"{site}\"\n\
             [[engine.joints]]\ndevice = \"j1\"\n[[engine.grippers]]\ndevice = \"gripper\"\n",
            endpoint(port)
        ),
    );
    let _fusion = spawn_fusion(&fusion_config);
    let observer = test_session(&endpoint(port));
    let mut poses = observer
        .subscriber(&keys::fused(&site, "j1", FusedKind::Pose).unwrap())
        .unwrap();
    let mut health = observer
        .subscriber(&keys::health(&site, "fusion").unwrap())
        .unwrap();
    let remote = temp_file(
        "remote.toml",
        &edge_config(&site, port, "edge-remote", Some("robot-pc"), "joint"),
    );
    let local = temp_file(
        "local.toml",
        &edge_config(&site, port, "edge-local", None, "gripper"),
    );
    let _remote = Proc::spawn(
        "edge-remote",
        &bin("softmesh-edge"),
        &["--config".into(), remote.display().to_string()],
    );
    let _local = Proc::spawn(
        "edge-local",
        &bin("softmesh-edge"),
        &["--config".into(), local.display().to_string()],
    );
    // Ends with the first pose of the remote joint: start-up, connection
    // and the route choice take seconds here; 120 s is many times that.
    let pose = eventually(Duration::from_secs(120), || {
        poses
            .recv_timeout(Duration::from_millis(100))
            .unwrap()
            .map(|e| codec::decode::<JointPose>(&e.payload).unwrap())
    })
    .expect("the remote agent's joint is fused (over Zenoh)");
    assert!(pose.length_m > 0.03 && pose.length_m < 0.08, "{pose:?}");
    // Ends with the first report in which both devices are routed as
    // their agents' hosts say and both have samples in; reports come every
    // second once that holds, so 120 s only runs out when routing is wrong.
    let mut last = None;
    let report = eventually(Duration::from_secs(120), || {
        let e = health.recv_timeout(Duration::from_millis(200)).unwrap()?;
        let report: Health = codec::decode(&e.payload).unwrap();
        let good = |name: &str| report.stream(name).map_or(0, |s| s.good);
        let routed = good("route.j1.zenoh") == 1 && good("route.gripper.iceoryx2") == 1;
        let fed = good("in.j1/a1") > 0 && good("in.gripper/finger_a") > 0;
        let done = routed && fed && good("ingest.iceoryx2") > 0 && good("ingest.zenoh") > 0;
        last = Some(report.clone());
        done.then_some(report)
    });
    let report = report.unwrap_or_else(|| panic!("routes never settled: {last:#?}"));
    for wrong in ["route.j1.iceoryx2", "route.gripper.zenoh"] {
        assert!(report.stream(wrong).is_none(), "{wrong}: {report:#?}");
    }
    assert_eq!(report.stream("route.fallback").map(|s| s.bad), Some(0));
}
