//! Packet loss between hosts: the edge host (the simulated joint, on its
//! defaults) reaches the router and the fusion process on the fusion host
//! over a veth pair that drops one packet in ten, at random, each way (an
//! nftables rule in the edge host's namespace). The test process watches
//! from a lossless link of its own to the fusion host.
//!
//! Zenoh's TCP link retransmits what the network drops, so loss shows as
//! delay; what the agent's send queue then cannot hold it drops, and those
//! are gaps the fusion process counts lost. Asserted: every sample the
//! agent published is received or counted lost, the fused sequence never
//! repeats or goes back, fresh poses keep coming. Printed: fresh poses a
//! second, their age when they arrive (p50, p99, max) and the longest wait
//! between two fresh poses.
//!
//! Skips, saying why, where the namespaces cannot be made (not root); fails
//! where they can but `nft` is missing (`.ci/run` installs nftables).

use std::time::{Duration, Instant};

use softmesh_schema::{codec, keys, JointPose, Quality};
use softmesh_tests::fusion_health::{once_counted, received};
use softmesh_tests::hosts::{self, hosts_or_skip, HOST_HERE_SIDE};
use softmesh_tests::{
    agent_samples_published, bin, joint_poses_and_health, test_session, unique_site,
    wait_for_remote_subscriber,
};
use softmesh_transport::Subscriber;

/// One packet in this many is dropped, each way.
const DROP_ONE_IN: u32 = 10;
/// How long the simulated joint runs (the loss is on from its start).
const RUN_S: f64 = 12.0;

/// The `q`-quantile of sorted `values`.
fn quantile(sorted: &[u64], q: f64) -> u64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

#[test]
fn ten_percent_packet_loss_between_hosts_loses_only_samples_it_counts() {
    let Some(hosts) = hosts_or_skip() else { return };
    hosts
        .wire_here(&hosts.fusion)
        .unwrap_or_else(|e| panic!("wiring the test process to the fusion host: {e}"));
    let site = unique_site("packetloss");
    let (_router, fusion) = hosts.start_fusion_host(&site, "[[engine.joints]]\ndevice = \"j1\"\n");
    let observer = test_session(&format!("tcp/{HOST_HERE_SIDE}:7447"));
    let (mut poses, mut health) = joint_poses_and_health(&observer, &site);
    for sensor in ["a1", "a2", "a3", "a4"] {
        let raw = keys::raw(&site, "j1", sensor).unwrap();
        assert!(
            wait_for_remote_subscriber(&observer, &raw, Duration::from_secs(120)),
            "fusion subscribed to {raw}:\n{}",
            fusion.log()
        );
    }
    hosts
        .drop_packets(&hosts.edge, &hosts.edge_link(), DROP_ONE_IN)
        .unwrap_or_else(|e| panic!("the lossy link: {e}"));
    let mut edge = hosts.spawn(
        &hosts.edge,
        "edge",
        &bin("softmesh-edge"),
        &[
            "--sim".into(),
            "joint".into(),
            "--duration".into(),
            RUN_S.to_string(),
            "--site".into(),
            site.clone(),
            "--node".into(),
            "edge-lossy".into(),
            "--zenoh-mode".into(),
            "client".into(),
            "--zenoh-connect".into(),
            hosts::router_endpoint(),
        ],
    );
    let mut sequences = Vec::new();
    let mut ages_ns = Vec::new();
    let (mut first_fresh, mut last_fresh, mut longest_wait) = (None, None, Duration::ZERO);
    let deadline = Instant::now() + Duration::from_secs(300);
    while edge.wait(Duration::ZERO).is_none() && Instant::now() < deadline {
        let Some(e) = poses.recv_timeout(Duration::from_millis(100)).unwrap() else {
            continue;
        };
        let pose: JointPose = codec::decode(&e.payload).unwrap();
        sequences.push(pose.stamp.sequence);
        if pose.quality == Quality::Ok {
            let now = Instant::now();
            if let Some(last) = last_fresh {
                longest_wait = longest_wait.max(now.duration_since(last));
            }
            first_fresh.get_or_insert(now);
            last_fresh = Some(now);
            ages_ns.push(softmesh_transport::now_ns().saturating_sub(pose.stamp.timestamp_ns));
        }
    }
    let status = edge.wait(Duration::from_secs(60)).expect("the agent ends");
    assert!(status.success(), "{}", edge.log());
    let published = agent_samples_published(&edge.log());
    let report = once_counted(&mut health, published, |r| {
        received(r) + r.stream("lost.all").map_or(0, |s| s.good + s.bad)
    });
    let lost = report.stream("lost.all").map_or(0, |s| s.good + s.bad);
    let dropped = hosts
        .dropped_packets(&hosts.edge)
        .unwrap_or_else(|e| panic!("reading the drop counters: {e}"));
    assert!(
        !ages_ns.is_empty(),
        "fresh poses through the lossy link:\n{}",
        fusion.log()
    );
    ages_ns.sort_unstable();
    let fresh_s = last_fresh
        .zip(first_fresh)
        .map_or(0.0, |(l, f)| l.duration_since(f).as_secs_f64());
    eprintln!(
        "packet loss 1 in {DROP_ONE_IN} each way ({dropped} packets dropped): {published} samples published, {} received, \
         {lost} lost and counted; {} fresh poses ({:.0}/s), age on arrival p50 {:.1} ms, \
         p99 {:.1} ms, max {:.1} ms; longest wait between fresh poses {:.0} ms; \
         fusion RSS {:?} KiB",
        received(&report),
        ages_ns.len(),
        ages_ns.len() as f64 / fresh_s.max(1e-9),
        quantile(&ages_ns, 0.5) as f64 * 1e-6,
        quantile(&ages_ns, 0.99) as f64 * 1e-6,
        quantile(&ages_ns, 1.0) as f64 * 1e-6,
        longest_wait.as_secs_f64() * 1e3,
        fusion.rss_kib()
    );
    assert!(dropped > 0, "the link really lost packets");
    assert_eq!(
        received(&report) + lost,
        published,
        "every sample received or counted lost, none twice: {report:#?}"
    );
    assert!(
        sequences.windows(2).all(|w| w[0] < w[1]),
        "the fused sequence never repeats or goes back: {sequences:?}"
    );
}
