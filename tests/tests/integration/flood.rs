//! A flood: while the simulated joint j1 runs at 100 Hz (co-located, on
//! the defaults), another process publishes raw samples for joint j2 over
//! Zenoh at 10,000 samples/s for 3 s, 25 times a joint's rate. The fusion
//! process keeps fusing j1 and loses none of its samples; every flood
//! sample is accepted or counted lost (a full ingest queue's drops are
//! gaps in the flood's sequences); its memory after the flood is what it
//! was before, within 10 % (the queues are bounded, and the `?at=` history,
//! 1 s here, has let go of the flood's poses).
//!
//! The opt-in case floods as fast as four publishing threads can (100,000
//! samples/s and more on a quiet machine, debug build): what the flooding
//! publisher's Zenoh send queue drops are gaps, counted lost once each
//! stream is heard again at a board's rate.

use std::time::{Duration, Instant};

use softmesh_schema::{codec, Health, JointPose, Quality, SourceId};
use softmesh_tests::fusion_health::once_counted;
use softmesh_tests::{
    bin, endpoint, eventually, free_port, joint_poses_and_health, publish_actuator_sample,
    spawn_fusion, temp_file, test_session, unique_site, ActuatorStreams, Proc,
};
use softmesh_transport::Subscriber;

const FLOOD: Duration = Duration::from_secs(3);
/// Sets of four samples a second: 10,000 samples/s, 25 times a joint's
/// 400/s and about what issue 13's Python flood reached (9,472/s): at this
/// rate nothing is lost on the way, so every sample is taken in. The
/// opt-in unpaced case floods faster than the fusion process takes in.
const FLOOD_SETS_PER_S: f64 = 2_500.0;
/// After the flood each stream goes on as a board's would, at 100 Hz.
const RESUMED_PERIOD: Duration = Duration::from_millis(10);

/// How the flood is published.
#[derive(Clone, Copy)]
enum Flood {
    /// One thread, sets of four samples on schedule.
    Paced { sets_per_s: f64 },
    /// One thread per actuator stream, each as fast as it can.
    Unpaced,
}

impl Flood {
    /// Samples each stream publishes at 100 Hz after the flood. An unpaced
    /// flood leaves seconds of backlog in the link's socket buffers, and
    /// while it drains the flooding publisher's Zenoh queue drops what it
    /// is given: its streams go on for 5 s, long enough to be heard again.
    fn resumed_samples(self) -> usize {
        match self {
            Flood::Paced { .. } => 2 * softmesh_fusion::clock::REBASE_AFTER as usize + 4,
            Flood::Unpaced => 500,
        }
    }
}

#[test]
fn a_flood_on_one_joint_never_starves_another_and_every_flood_sample_is_accounted_for() {
    flood_beside_a_running_joint(
        Flood::Paced {
            sets_per_s: FLOOD_SETS_PER_S,
        },
        None,
    );
}

/// The same flood through an ingest queue of 64 payloads, which a flood
/// keeps full: the queue's policy drops the oldest of the longest stream,
/// so only the flood's own samples go (counted per stream), and j1, whose
/// co-located samples wait for room in the same queue, loses none.
#[test]
fn a_flood_through_a_full_ingest_queue_drops_only_its_own_oldest_samples() {
    flood_beside_a_running_joint(
        Flood::Paced {
            sets_per_s: FLOOD_SETS_PER_S,
        },
        Some(64),
    );
}

#[test]
#[ignore = "opt-in fault case, machine-dependent rate: cargo test -p softmesh-tests --test integration -- --ignored flood"]
fn an_unpaced_flood_loses_samples_only_where_they_are_counted_lost() {
    flood_beside_a_running_joint(Flood::Unpaced, None);
}

/// Floods the four streams of `publishers` (one source each) for
/// [`FLOOD`]; the last sequence published on each.
fn publish_flood(
    flood: Flood,
    publishers: &[softmesh_transport::zenoh_bus::ZenohPublisher],
    sources: &[SourceId],
) -> Vec<u64> {
    let start = Instant::now();
    match flood {
        Flood::Paced { sets_per_s } => {
            let mut sequence = 0u64;
            while start.elapsed() < FLOOD {
                sequence += 1;
                for (publisher, source) in publishers.iter().zip(sources) {
                    publish_actuator_sample(publisher, source, sequence);
                }
                // On schedule: sets_per_s sets a second (sleeping when ahead).
                let due = start + Duration::from_secs_f64(sequence as f64 / sets_per_s);
                if let Some(wait) = due.checked_duration_since(Instant::now()) {
                    std::thread::sleep(wait);
                }
            }
            vec![sequence; publishers.len()]
        }
        Flood::Unpaced => std::thread::scope(|scope| {
            let threads: Vec<_> = publishers
                .iter()
                .zip(sources)
                .map(|(publisher, source)| {
                    scope.spawn(move || {
                        let mut sequence = 0u64;
                        while start.elapsed() < FLOOD {
                            sequence += 1;
                            publish_actuator_sample(publisher, source, sequence);
                        }
                        sequence
                    })
                })
                .collect();
            threads.into_iter().map(|t| t.join().unwrap()).collect()
        }),
    }
}

fn flood_beside_a_running_joint(flood: Flood, ingest_queue: Option<usize>) {
    let site = unique_site("flood");
    let port = free_port();
    let queue_line = ingest_queue.map_or(String::new(), |n| format!("ingest_queue = {n}\n"));
    let config = temp_file(
        "fusion.toml",
        &format!(
            "{queue_line}[zenoh]\nlisten = [\"{}\"]\n[engine]\nsite = \"{site}\"\n\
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
    let rss_before = fusion.rss_kib().expect("fusion runs");
    fresh(&mut poses);

    let ActuatorStreams {
        publishers,
        sources,
    } = ActuatorStreams::new(&observer, &site, "j2", "flood");
    let start = Instant::now();
    let mut last = publish_flood(flood, &publishers, &sources);
    let flood_s = start.elapsed().as_secs_f64();
    let flooded: u64 = last.iter().sum();
    let during = fresh(&mut poses);
    // Then each stream goes on as a board's would, at 100 Hz: its next
    // samples close every gap the flood left (what Zenoh's send queue
    // could not take it dropped). Their stamps run ahead of the backlog
    // the fusion process last took from this source, so the first few are
    // refused (`drop.ahead`) until its clock re-bases on them: more than
    // REBASE_AFTER, then those that are taken.
    std::thread::sleep(Duration::from_millis(500));
    for _ in 0..flood.resumed_samples() {
        for ((publisher, source), sequence) in publishers.iter().zip(&sources).zip(&mut last) {
            *sequence += 1;
            publish_actuator_sample(publisher, source, *sequence);
        }
        std::thread::sleep(RESUMED_PERIOD);
    }
    let published: u64 = last.iter().sum();
    std::thread::sleep(Duration::from_secs(1));
    let rss_after = fusion.rss_kib().expect("fusion runs");
    eprintln!(
        "flood: {flooded} samples in {flood_s:.1} s ({:.0}/s, {:.0}x a joint's 400/s), then {} at 100 Hz; \
         j1 fused {during} fresh poses meanwhile ({:.0}/s); fusion RSS {} KiB before, {} KiB after",
        flooded as f64 / flood_s,
        flooded as f64 / flood_s / 400.0,
        published - flooded,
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
        "flood: {} of the flood's samples taken in, {} lost and counted (ingest queue full: {}, \
         of them the flood's: {}; refused as ahead: {}; copies from another route: {})",
        flood_streams(&report, "in"),
        flood_streams(&report, "lost"),
        total(&report, "drop.ingest_full"),
        flood_streams(&report, "ingest_full"),
        total(&report, "drop.ahead"),
        total(&report, "drop.other_route")
    );
    assert_eq!(
        flood_streams(&report, "ingest_full"),
        total(&report, "drop.ingest_full"),
        "a full ingest queue dropped only the flood's samples: {report:#?}"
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
