//! An edge agent stalled for 2 s (SIGSTOP, then SIGCONT) beside its fusion
//! process, on the defaults (co-located: raw samples over iceoryx2). While
//! it is stopped the joint turns degraded; once it runs again fused poses
//! come back (first of what its boards measured meanwhile), and every
//! sample it published is received once or
//! counted lost (received − copies + lost = published, where a copy more
//! than a second late counts as out of order; what a full shared-memory
//! buffer overwrote is among the lost, never beyond them).

use std::process::Command;
use std::time::{Duration, Instant};

use softmesh_schema::{codec, JointPose, Quality};
use softmesh_tests::fusion_health::{once_counted, received};
use softmesh_tests::{
    agent_samples_published, bin, endpoint, eventually, free_port, joint_poses_and_health,
    spawn_joint_fusion, temp_file, test_session, unique_site, Proc,
};
use softmesh_transport::Subscriber;

fn pose_of(poses: &mut impl Subscriber, quality: Quality, patience: Duration) -> Option<JointPose> {
    eventually(patience, || {
        let e = poses.recv_timeout(Duration::from_millis(50)).unwrap()?;
        let pose: JointPose = codec::decode(&e.payload).unwrap();
        (pose.quality == quality).then_some(pose)
    })
}

fn signal(pid: u32, name: &str) {
    let status = Command::new("kill")
        .args([&format!("-{name}"), &pid.to_string()])
        .status()
        .expect("kill(1) runs");
    assert!(status.success(), "kill -{name} {pid}");
}

#[test]
fn an_edge_agent_stalled_two_seconds_resumes_and_its_samples_are_all_accounted_for() {
    let site = unique_site("stallededge");
    let port = free_port();
    let fusion = spawn_joint_fusion(&site, port, "ingest = \"auto\"", "");
    let observer = test_session(&endpoint(port));
    let (mut poses, mut health) = joint_poses_and_health(&observer, &site);
    let config = temp_file(
        "edge.toml",
        &format!(
            "site = \"{site}\"\nnode = \"edge-stalled\"\n[zenoh]\nconnect = [\"{}\"]\n\
             [sim]\npreset = \"joint\"\nduration_s = 16.0\n",
            endpoint(port)
        ),
    );
    let mut edge = Proc::spawn(
        "edge",
        &bin("softmesh-edge"),
        &["--config".into(), config.display().to_string()],
    );
    pose_of(&mut poses, Quality::Ok, Duration::from_secs(120)).expect("a first fresh pose");
    std::thread::sleep(Duration::from_secs(1));
    let pid = edge.pid().expect("the agent runs");
    let rss_before = (fusion.rss_kib(), edge.rss_kib());
    signal(pid, "STOP");
    let stopped = Instant::now();
    pose_of(&mut poses, Quality::Degraded, Duration::from_secs(60))
        .expect("the joint turns degraded while its agent is stopped");
    std::thread::sleep(Duration::from_secs(2).saturating_sub(stopped.elapsed()));
    while poses.try_recv().unwrap().is_some() {}
    signal(pid, "CONT");
    let resumed = Instant::now();
    let resumed_ns = softmesh_transport::now_ns();
    // The agent first publishes what its boards measured before and during
    // the stall (the simulated boards kept their schedule), so the first
    // poses are old; their age is printed.
    let pose = pose_of(&mut poses, Quality::Ok, Duration::from_secs(60))
        .expect("fresh poses come back once the agent runs again");
    eprintln!(
        "agent stopped 2 s: first fresh pose {:.0} ms after SIGCONT, measured {:.1} s before it",
        resumed.elapsed().as_secs_f64() * 1e3,
        resumed_ns.saturating_sub(pose.stamp.timestamp_ns) as f64 * 1e-9,
    );
    std::thread::sleep(Duration::from_secs(1));
    eprintln!(
        "agent stopped 2 s: RSS fusion {:?} KiB before, {:?} KiB 1 s after; agent {:?} / {:?} KiB",
        rss_before.0,
        fusion.rss_kib(),
        rss_before.1,
        edge.rss_kib()
    );
    let status = edge.wait(Duration::from_secs(120)).expect("the agent ends");
    assert!(status.success(), "{}", edge.log());
    let published = agent_samples_published(&edge.log());
    let report = once_counted(&mut health, published, |r| {
        let bad = |name: &str| r.stream(name).map_or(0, |s| s.bad);
        received(r) - bad("drop.duplicate") - bad("drop.other_route") + bad("lost.all")
    });
    let bad = |name: &str| report.stream(name).map_or(0, |s| s.bad);
    eprintln!(
        "agent stopped 2 s: {published} published, {} received ({} twice), {} lost ({} of them overwritten in shared memory)",
        received(&report),
        bad("drop.duplicate"),
        bad("lost.all"),
        bad("drop.shm_overflow")
    );
    // A copy over the second route that comes more than a second after
    // the first (the stall delays one route more than the other) is
    // refused as out of order or late rather than as a duplicate: the
    // count of distinct samples received lies between these bounds.
    // Copies: over the second route while the device switched routes.
    let once = received(&report) - bad("drop.duplicate") - bad("drop.other_route");
    let refused_by_order = bad("drop.out_of_order") + bad("drop.late");
    let lost = bad("lost.all");
    assert!(
        once - refused_by_order.min(once) + lost <= published && published <= once + lost,
        "every sample received or counted lost ({published} published, {once} received \
         once, {refused_by_order} refused by order, {lost} lost): {report:#?}"
    );
    assert!(bad("drop.shm_overflow") <= bad("lost.all"), "{report:#?}");
}
