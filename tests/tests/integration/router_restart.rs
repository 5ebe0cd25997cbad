//! A Zenoh router stopped and restarted on the same port under a running
//! mesh: an edge agent on another "host" (its raw samples over Zenoh, as a
//! remote agent's are), the fusion process and a viewer, all clients of the
//! router. Every process reconnects by itself; fused poses come back; the
//! fusion process asks the agent's publisher caches for what it missed
//! (2 s of samples by default, `publisher_cache`), so the `?at=` history
//! holds poses fused from samples of the outage; what the caches no longer
//! held is counted lost, and exactly that: received + lost = published.
//!
//! The time from the router's return to the first fresh pose is printed
//! (the figure README's Reliability section quotes), not asserted: the
//! limit below only catches a mesh that never recovers.

use std::net::TcpStream;
use std::time::{Duration, Instant};

use softmesh_schema::{codec, keys, JointPose};
use softmesh_tests::fusion_health::{once_counted, received};
use softmesh_tests::{
    agent_samples_published, bin, endpoint, eventually, free_port, joint_poses_and_health,
    temp_file, test_session, unique_site, wait_for_remote_subscriber, Proc,
};
use softmesh_transport::{Query, Subscriber};

/// Start-up of the processes and the first fused pose, here many times
/// what it takes.
const START_UP: Duration = Duration::from_secs(120);
/// The simulated robot runs this much longer than the outage [s]: time
/// for start-up, poses before, and poses after.
const SIM_MARGIN_S: f64 = 16.0;

fn spawn_router(port: u16) -> Proc {
    let router = Proc::spawn(
        "router",
        &bin("softmesh"),
        &["router".into(), "--listen".into(), endpoint(port)],
    );
    let listening = eventually(Duration::from_secs(60), || {
        TcpStream::connect(("127.0.0.1", port)).ok()
    });
    assert!(listening.is_some(), "the router listens on {port}");
    router
}

/// What an outage costs, given the agent's publisher cache.
#[derive(Clone, Copy, PartialEq)]
enum Expect {
    /// The cache outlasts the outage: every sample is recovered.
    NoneLost,
    /// The outage outlasts the cache: its last part is recovered, the rest
    /// counted lost.
    SomeLost,
}

/// How old the fused data behind the pose the fusion process's history
/// gives for `at_ns` (`?at=`) was then: the time since the newest pose
/// fused at or before `at_ns` (between two, the history interpolates).
fn history_age_at(
    observer: &softmesh_transport::ZenohTransport,
    site: &str,
    at_ns: u64,
) -> Duration {
    let key = keys::fused(site, "j1", softmesh_schema::FusedKind::Pose).unwrap();
    let replies = observer
        .get(&key, &format!("at={at_ns}"), Duration::from_secs(10))
        .unwrap();
    let reply = replies
        .answers
        .first()
        .unwrap_or_else(|| panic!("a pose for at={at_ns}: {:?}", replies.errors));
    let age_ns = reply.age_ns.expect("replies carry their age");
    Duration::from_nanos(age_ns)
}

fn client_zenoh(port: u16) -> String {
    format!(
        "[zenoh]\nmode = \"client\"\nconnect = [\"{}\"]\n",
        endpoint(port)
    )
}

/// The next fresh (quality ok) pose newer, by its fused sequence, than `after`.
fn next_pose(poses: &mut impl Subscriber, after: u64, timeout: Duration) -> Option<JointPose> {
    eventually(timeout, || {
        let e = poses.recv_timeout(Duration::from_millis(50)).unwrap()?;
        let pose: JointPose = codec::decode(&e.payload).unwrap();
        let fresh = pose.quality == softmesh_schema::Quality::Ok;
        (fresh && pose.stamp.sequence > after).then_some(pose)
    })
}

/// The newest fused sequence among the poses already received.
fn newest_received(poses: &mut impl Subscriber, newest: u64) -> u64 {
    let mut newest = newest;
    while let Some(e) = poses.try_recv().unwrap() {
        let pose: JointPose = codec::decode(&e.payload).unwrap();
        newest = newest.max(pose.stamp.sequence);
    }
    newest
}

/// Runs the mesh through a router outage of `outage`; `edge_zenoh` is
/// more of the agent's `[zenoh]` section.
fn router_outage(outage: Duration, edge_zenoh: &str, expect: Expect) {
    let site = unique_site("routerrestart");
    let port = free_port();
    let mut router = spawn_router(port);
    let fusion_config = temp_file(
        "fusion.toml",
        &format!(
            "{}[engine]\nsite = \"{site}\"\nhistory_s = 120\n[[engine.joints]]\ndevice = \"j1\"\n",
            client_zenoh(port)
        ),
    );
    let fusion = Proc::spawn(
        "fusion",
        &bin("softmesh-fusion"),
        &["--config".into(), fusion_config.display().to_string()],
    );
    let observer = test_session(&endpoint(port));
    let (mut poses, mut health) = joint_poses_and_health(&observer, &site);
    // The agent starts once the fusion process's subscriptions are known
    // at the router, so its first samples are not lost to start-up.
    for sensor in ["a1", "a2", "a3", "a4"] {
        let raw = keys::raw(&site, "j1", sensor).unwrap();
        assert!(
            wait_for_remote_subscriber(&observer, &raw, START_UP),
            "fusion subscribed to {raw}"
        );
    }
    let edge_config = temp_file(
        "edge.toml",
        &format!(
            "site = \"{site}\"\nnode = \"edge-remote\"\nhost = \"robot-pc\"\niceoryx2 = false\n\
             {}{edge_zenoh}[sim]\npreset = \"joint\"\nduration_s = {}\n",
            client_zenoh(port),
            outage.as_secs_f64() + SIM_MARGIN_S
        ),
    );
    let mut edge = Proc::spawn(
        "edge",
        &bin("softmesh-edge"),
        &["--config".into(), edge_config.display().to_string()],
    );
    let first = next_pose(&mut poses, 0, START_UP).expect("a first pose");
    std::thread::sleep(Duration::from_secs(2));
    let before = next_pose(&mut poses, first.stamp.sequence, Duration::from_secs(30))
        .expect("poses flow before the outage");
    let rss_before = (fusion.rss_kib(), edge.rss_kib());
    router.kill();
    std::thread::sleep(outage);
    // Everything received before the router came back is old.
    let old = newest_received(&mut poses, before.stamp.sequence);
    // The last moment of the outage: within any cache's reach once the
    // agent is back.
    let outage_end_ns = softmesh_transport::now_ns() - 100_000_000;
    let _router = spawn_router(port);
    let back = Instant::now();
    let fresh = next_pose(&mut poses, old, Duration::from_secs(60))
        .expect("fused poses come back after the router does");
    eprintln!(
        "router away {:.1} s: first fresh pose {:.0} ms after it listened again",
        outage.as_secs_f64(),
        back.elapsed().as_secs_f64() * 1e3
    );
    assert!(fresh.stamp.sequence > before.stamp.sequence);
    std::thread::sleep(Duration::from_secs(2));
    let rss_after = (fusion.rss_kib(), edge.rss_kib());
    eprintln!(
        "router away {:.1} s: RSS fusion {:?} KiB before, {:?} KiB 2 s after; edge {:?} / {:?} KiB",
        outage.as_secs_f64(),
        rss_before.0,
        rss_after.0,
        rss_before.1,
        rss_after.1
    );
    let status = edge.wait(Duration::from_secs(120)).expect("the agent ends");
    assert!(status.success(), "{}", edge.log());
    let published = agent_samples_published(&edge.log());
    // Settled: two reports in a row count the same samples in.
    let report = once_counted(&mut health, published, |r| {
        received(r) + r.stream("lost.all").map_or(0, |s| s.good + s.bad)
    });
    let total = |name: &str| report.stream(name).map_or(0, |s| s.good + s.bad);
    let lost = total("lost.all");
    eprintln!(
        "router away {:.1} s: {published} samples published, {} received, {lost} lost and counted",
        outage.as_secs_f64(),
        received(&report)
    );
    let age = history_age_at(&observer, &site, outage_end_ns);
    eprintln!(
        "router away {:.1} s: ?at= 0.1 s before its return answers from a pose fused {:.1} ms before",
        outage.as_secs_f64(),
        age.as_secs_f64() * 1e3
    );
    assert!(
        age < Duration::from_millis(50),
        "the history holds poses of the outage, fused from recovered samples: {age:?} old"
    );
    match expect {
        Expect::NoneLost => assert_eq!(lost, 0, "every sample recovered: {report:#?}"),
        Expect::SomeLost => assert!(lost > 0, "the outage outlasted the cache: {report:#?}"),
    }
    assert_eq!(
        received(&report) + lost,
        published,
        "every sample received or counted lost, none twice: {report:#?}"
    );
    let per_stream: u64 = ["a1", "a2", "a3", "a4"]
        .iter()
        .map(|s| total(&format!("lost.j1/{s}")))
        .sum();
    assert_eq!(per_stream, lost, "named per stream: {report:#?}");
}

#[test]
fn a_router_away_for_one_second_costs_no_sample_the_agent_keeps_five_seconds_of() {
    router_outage(
        Duration::from_secs(1),
        "publisher_cache = 500\n",
        Expect::NoneLost,
    );
}

#[test]
fn a_router_away_for_five_seconds_costs_only_what_the_default_cache_no_longer_holds() {
    router_outage(Duration::from_secs(5), "", Expect::SomeLost);
}

#[test]
#[ignore = "long fault case (about a minute): cargo test -p softmesh-tests --test integration -- --ignored router"]
fn a_router_away_for_thirty_seconds_costs_only_what_the_default_cache_no_longer_holds() {
    router_outage(Duration::from_secs(30), "", Expect::SomeLost);
}
