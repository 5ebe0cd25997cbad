//! A flood: while the simulated joint j1 runs at 100 Hz (co-located, on
//! the defaults), another process publishes raw samples for joint j2 over
//! Zenoh at 10,000 samples/s for 3 s, 25 times a joint's rate. The fusion
//! process keeps fusing j1 and loses none of its samples; every flood
//! sample is accepted or counted lost (a full ingest queue's drops are
//! gaps in the flood's sequences); its memory after the flood is what it
//! was before, within 10 % (the queues are bounded, and the `?at=` history,
//! 1 s here, has let go of the flood's poses).

use std::time::{Duration, Instant};

use softmesh_schema::{
    codec, keys, ActuatorSample, Health, JointPose, Quality, SampleStatus, SourceId, Stamp,
};
use softmesh_tests::fusion_health::once_counted;
use softmesh_tests::{
    bin, endpoint, eventually, free_port, joint_poses_and_health, spawn_fusion, temp_file,
    test_session, unique_site, Proc,
};
use softmesh_transport::{Publisher, Subscriber, Transport};

const FLOOD: Duration = Duration::from_secs(3);
/// Sets of four samples a second: 10,000 samples/s, 25 times a joint's
/// 400/s and about what issue 13's Python flood reached (9,472/s). As fast
/// as a publisher can (60,000/s and more here) samples go missing with no
/// counter anywhere: open, see README's Reliability section.
const FLOOD_SETS_PER_S: f64 = 2_500.0;

fn rss_kib(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}

fn wall_clock_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

#[test]
fn a_flood_on_one_joint_never_starves_another_and_every_flood_sample_is_accounted_for() {
    let site = unique_site("flood");
    let port = free_port();
    let config = temp_file(
        "fusion.toml",
        &format!(
            "[zenoh]\nlisten = [\"{}\"]\n[engine]\nsite = \"{site}\"\n\
             history_s = 1.0\n[[engine.joints]]\ndevice = \"j1\"\n[[engine.joints]]\ndevice = \"j2\"\n",
            endpoint(port)
        ),
    );
    let fusion = spawn_fusion(&config);
    let observer = test_session(&endpoint(port));
    let (mut poses, mut health) = joint_poses_and_health(&observer, &site);
    let _edge = Proc::spawn(
        "edge",
        &bin("softmesh-edge"),
        &[
            "--sim".into(),
            "joint".into(),
            "--site".into(),
            site.clone(),
            "--node".into(),
            "edge-sim".into(),
            "--zenoh-connect".into(),
            endpoint(port),
        ],
    );
    let fresh = |poses: &mut softmesh_transport::zenoh_bus::ZenohSubscriber| {
        let mut n = 0u64;
        while let Some(e) = poses.try_recv().unwrap() {
            let pose: JointPose = codec::decode(&e.payload).unwrap();
            n += u64::from(pose.quality == Quality::Ok);
        }
        n
    };
    eventually(Duration::from_secs(120), || {
        (fresh(&mut poses) > 0).then_some(())
    })
    .expect("j1 is fused");
    std::thread::sleep(Duration::from_secs(2));
    let pid = fusion.pid().expect("fusion runs");
    let rss_before = rss_kib(pid);
    fresh(&mut poses);

    let publishers: Vec<_> = (1..=4)
        .map(|i| {
            let key = keys::raw(&site, "j2", format!("a{i}")).unwrap();
            observer.publisher(&key, "ActuatorSample").unwrap()
        })
        .collect();
    let sources: Vec<SourceId> = (1..=4)
        .map(|i| SourceId::new(&format!("flood.a{i}")).unwrap())
        .collect();
    let mut published = 0u64;
    let mut sequence = 0u64;
    let start = Instant::now();
    let publish_set = |sequence: u64| {
        let now = wall_clock_ns();
        for (publisher, source) in publishers.iter().zip(&sources) {
            let sample = ActuatorSample {
                stamp: Stamp::new(source.clone(), now, sequence),
                pressure_pa: 10_000.0,
                range_m: 0.05,
                status: SampleStatus::VALID,
            };
            publisher.publish(&codec::encode(&sample).unwrap()).unwrap();
        }
        4
    };
    while start.elapsed() < FLOOD {
        sequence += 1;
        published += publish_set(sequence);
        // On schedule: FLOOD_SETS_PER_S sets a second (sleeping when ahead).
        let due = start + Duration::from_secs_f64(sequence as f64 / FLOOD_SETS_PER_S);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    }
    let flood_s = start.elapsed().as_secs_f64();
    let during = fresh(&mut poses);
    // Sets after a pause close every gap the flood left (what Zenoh's send
    // queue could not take it dropped). Their stamps run ahead of the
    // backlog the fusion process last took from this source, so the first
    // few are refused (`drop.ahead`) until its clock re-bases on them:
    // more than REBASE_AFTER sets, then one that is taken.
    std::thread::sleep(Duration::from_millis(500));
    for _ in 0..=softmesh_fusion::clock::REBASE_AFTER + 2 {
        std::thread::sleep(Duration::from_millis(100));
        sequence += 1;
        published += publish_set(sequence);
    }
    std::thread::sleep(Duration::from_secs(1));
    let rss_after = rss_kib(pid);
    eprintln!(
        "flood: {published} samples in {flood_s:.1} s ({:.0}/s, {:.0}x a joint's 400/s); \
         j1 fused {during} fresh poses meanwhile ({:.0}/s); fusion RSS {} KiB before, {} KiB after",
        published as f64 / flood_s,
        published as f64 / flood_s / 400.0,
        during as f64 / flood_s,
        rss_before,
        rss_after
    );
    let total = |r: &Health, name: &str| r.stream(name).map_or(0, |s| s.good + s.bad);
    let flood_streams = |r: &Health, prefix: &str| -> u64 {
        (1..=4)
            .map(|i| total(r, &format!("{prefix}.j2/a{i}")))
            .sum()
    };
    let report = once_counted(&mut health, published, |r| {
        flood_streams(r, "in") + flood_streams(r, "lost")
    });
    eprintln!(
        "flood: {} of the flood's samples taken in, {} lost and counted (ingest queue full: {}, refused as ahead: {})",
        flood_streams(&report, "in"),
        flood_streams(&report, "lost"),
        total(&report, "drop.ingest_full"),
        total(&report, "drop.ahead")
    );
    assert_eq!(
        flood_streams(&report, "in") + flood_streams(&report, "lost"),
        published,
        "every flood sample taken in or counted lost: {report:#?}"
    );
    let j1_lost: u64 = (1..=4)
        .map(|i| total(&report, &format!("lost.j1/a{i}")))
        .sum();
    assert_eq!(j1_lost, 0, "the real joint lost nothing: {report:#?}");
    assert!(during > 0, "j1 kept being fused during the flood");
    assert!(
        rss_after * 10 <= rss_before * 11,
        "memory back within 10 %: {rss_before} KiB before, {rss_after} KiB after"
    );
}
