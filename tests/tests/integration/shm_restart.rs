//! An edge agent killed with SIGKILL in the middle of a run leaves its
//! iceoryx2 node, ports and data segments behind. Started again on the
//! same host, site and node name, with nobody cleaning up by hand, it
//! removes what its dead predecessor left and the fused output resumes
//! over shared memory.

use std::time::{Duration, Instant};

use softmesh_schema::codec;
use softmesh_schema::{keys, FusedKind, JointPose, Quality};
use softmesh_tests::{
    bin, endpoint, eventually, free_port, spawn_joint_fusion, test_session, unique_site, Proc,
};
use softmesh_transport::{Subscriber, Transport};

fn edge(site: &str, port: u16) -> Proc {
    Proc::spawn(
        "edge",
        &bin("softmesh-edge"),
        &[
            "--sim".into(),
            "joint".into(),
            "--site".into(),
            site.to_owned(),
            "--node".into(),
            "edge-restart".into(),
            // Raw samples only over shared memory: fused poses then prove
            // the iceoryx2 path works.
            "--no-zenoh-raw".into(),
            "--zenoh-connect".into(),
            endpoint(port),
        ],
    )
}

/// The next pose of `quality`, waiting at most `patience`.
fn pose_of(poses: &mut impl Subscriber, quality: Quality, patience: Duration) -> Option<JointPose> {
    eventually(patience, || {
        let e = poses.recv_timeout(Duration::from_millis(100)).unwrap()?;
        let pose: JointPose = codec::decode(&e.payload).unwrap();
        (pose.quality == quality).then_some(pose)
    })
}

#[test]
fn an_edge_agent_killed_mid_run_comes_back_over_shared_memory_without_manual_cleanup() {
    let site = unique_site("shm-restart");
    let port = free_port();
    let fusion = spawn_joint_fusion(&site, port, "ingest = \"auto\"", "");
    let observer = test_session(&endpoint(port));
    let mut poses = observer
        .subscriber(&keys::fused(&site, "j1", FusedKind::Pose).unwrap())
        .unwrap();

    let mut first = edge(&site, port);
    // Start-up, connection and route choice take a few seconds; 120 s is
    // many times that.
    pose_of(&mut poses, Quality::Ok, Duration::from_secs(120))
        .expect("fused poses appear over shared memory");
    let fusion_rss_before = fusion.rss_kib();
    first.kill(); // SIGKILL: nothing of its iceoryx2 resources is released
                  // The fusion process notices: the joint's repeats turn degraded (after
                  // 300 ms without fresh samples), so an Ok pose from now on is fresh.
    pose_of(&mut poses, Quality::Degraded, Duration::from_secs(60))
        .expect("the joint goes degraded once its agent is gone");

    let restarted_at = Instant::now();
    let mut second = edge(&site, port);
    let pose = pose_of(&mut poses, Quality::Ok, Duration::from_secs(120))
        .expect("fused poses resume once the agent is back, with no manual cleanup");
    eprintln!(
        "first fresh pose {:.2} s after the restart",
        restarted_at.elapsed().as_secs_f64()
    );
    std::thread::sleep(Duration::from_secs(1));
    eprintln!(
        "edge agent killed: fusion RSS {:?} KiB before, {:?} KiB 1 s after the agent is back",
        fusion_rss_before,
        fusion.rss_kib()
    );
    assert!(pose.length_m > 0.03 && pose.length_m < 0.08, "{pose:?}");
    let logs = format!("{}\n{}", second.log(), fusion.log());
    assert!(
        logs.contains("removed the stale resources of a dead node"),
        "the dead agent's iceoryx2 node is removed and the removal logged:\n{logs}"
    );
    assert!(
        !logs.contains("could not be opened after cleanup"),
        "every iceoryx2 service opened:\n{logs}"
    );
    assert!(
        second.wait(Duration::ZERO).is_none(),
        "the restarted agent keeps running"
    );
}

#[test]
fn a_fusion_process_killed_mid_run_comes_back_over_shared_memory_without_manual_cleanup() {
    let site = unique_site("shm-fusion-restart");
    let port = free_port();
    let mut first = spawn_joint_fusion(&site, port, "ingest = \"auto\"", "");
    let observer = test_session(&endpoint(port));
    let mut poses = observer
        .subscriber(&keys::fused(&site, "j1", FusedKind::Pose).unwrap())
        .unwrap();
    let mut agent = edge(&site, port);
    pose_of(&mut poses, Quality::Ok, Duration::from_secs(120))
        .expect("fused poses appear over shared memory");
    let agent_rss_before = agent.rss_kib();
    first.kill(); // SIGKILL: its iceoryx2 subscribers and node stay behind
                  // What was received so far came from the first process.
    while poses.try_recv().unwrap().is_some() {}

    let restarted_at = Instant::now();
    let second = spawn_joint_fusion(&site, port, "ingest = \"auto\"", "");
    let pose = pose_of(&mut poses, Quality::Ok, Duration::from_secs(120))
        .expect("fused poses resume from the new fusion process, with no manual cleanup");
    eprintln!(
        "first fresh pose {:.2} s after the fusion process restarted",
        restarted_at.elapsed().as_secs_f64()
    );
    std::thread::sleep(Duration::from_secs(1));
    eprintln!(
        "fusion process killed: agent RSS {:?} KiB before, {:?} KiB 1 s after fusion is back",
        agent_rss_before,
        agent.rss_kib()
    );
    assert!(pose.length_m > 0.03 && pose.length_m < 0.08, "{pose:?}");
    let logs = format!("{}\n{}", second.log(), agent.log());
    assert!(
        logs.contains("removed the stale resources of a dead node"),
        "the dead fusion process's iceoryx2 node is removed and the removal logged:\n{logs}"
    );
    let mut health = observer
        .subscriber(&keys::health(&site, "fusion").unwrap())
        .unwrap();
    let over_shm = eventually(Duration::from_secs(60), || {
        let e = health.recv_timeout(Duration::from_millis(200)).unwrap()?;
        let report: softmesh_schema::Health = codec::decode(&e.payload).unwrap();
        let good = |name: &str| report.stream(name).map_or(0, |s| s.good);
        (good("route.j1.iceoryx2") == 1 && good("ingest.iceoryx2") > 0).then_some(())
    });
    assert!(
        over_shm.is_some(),
        "the new process ingests the co-located agent over shared memory:\n{}",
        second.log()
    );
    assert!(
        agent.wait(Duration::ZERO).is_none(),
        "the agent kept running through the fusion process's death"
    );
}
