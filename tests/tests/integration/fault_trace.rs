//! A joint's candump log with faults injected on purpose — lost, repeated,
//! reordered and delayed frames, flagged readings, far-future and far-past
//! stamps, corrupted lines — written by independent tools (cantools,
//! python-can: `tests/reference/make_fault_candump.py`), replayed by
//! `softmesh-edge` into `softmesh-fusion`, both on their default
//! configuration (`ingest = "auto"`, co-located, so the joint comes over
//! iceoryx2 shared memory), at replay speeds 1 and 10.
//!
//! A Python client (`check_fault_trace.py`, eclipse-zenoh and the
//! independent models of `models_reference.py`) asks for the pose at every
//! cycle's instant: each complete cycle gave exactly one pose, marked ok,
//! from exactly its four readings and equal to the model of their chords;
//! no incomplete cycle gave one. Every pose seen on the wire names one
//! reading per actuator within half a period of its instant, and the
//! fusion's health accounts for every sample it received. The poses' fused
//! sequence skips exactly the instants the lost and refused readings left
//! unfused, as health counts them (`unfused.j1`): a subscriber that lost
//! nothing in transport sees no other gap.

use std::time::{Duration, Instant};

use serde_json::Value;
use softmesh_schema::codec;
use softmesh_schema::{Health, JointPose, Quality};
use softmesh_tests::{
    bin, endpoint, free_port, fusion_health, joint_poses_and_health, python, spawn_joint_fusion,
    temp_file, test_session, unique_site, Proc,
};
use softmesh_transport::Subscriber;

/// Clean cycles before the faults, per unit of replay speed: 3 s of wall
/// time, for the fusion process to hear the agent and route its joint over
/// shared memory (it re-decides every second).
const LEAD_CYCLES_PER_SPEED: u32 = 300;

struct Trace {
    log: std::path::PathBuf,
    json: std::path::PathBuf,
    expected: Value,
}

fn fault_trace(lead_cycles: u32) -> Trace {
    let dir = temp_file("placeholder", "").parent().unwrap().to_owned();
    let stem = unique_site("faulttrace");
    let (log, json) = (
        dir.join(format!("{stem}.log")),
        dir.join(format!("{stem}.json")),
    );
    let out = python(
        "make_fault_candump.py",
        &[
            log.to_str().unwrap(),
            json.to_str().unwrap(),
            &lead_cycles.to_string(),
        ],
    );
    assert!(
        out.status.success(),
        "make_fault_candump.py failed (pip install -r tests/requirements.txt):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let expected = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    Trace {
        log,
        json,
        expected,
    }
}

fn replay_with_faults(speed: u32) {
    let trace = fault_trace(LEAD_CYCLES_PER_SPEED * speed);
    let site = unique_site("faulttrace");
    let port = free_port();
    // Everything default but the site, the port, a history long enough to
    // ask for every cycle of the trace afterwards, and sample-by-sample
    // estimation (each pose is checked against the model of its readings).
    let mut fusion = spawn_joint_fusion(
        &site,
        port,
        "",
        "history_s = 600\njoint_estimator = \"derivative\"",
    );
    assert!(
        fusion.wait_for_log("fusion running", Duration::from_secs(120)),
        "fusion did not start:\n{}",
        fusion.log()
    );
    let observer = test_session(&endpoint(port));
    let (mut poses, mut health) = joint_poses_and_health(&observer, &site);
    let mut edge = Proc::spawn(
        "edge",
        &bin("softmesh-edge"),
        &[
            "--replay-candump".into(),
            trace.log.display().to_string(),
            "--speed".into(),
            speed.to_string(),
            "--site".into(),
            site.clone(),
            "--zenoh-connect".into(),
            endpoint(port),
        ],
    );
    let cycles = trace.expected["cycles"].as_array().unwrap();
    let replay_s = cycles.len() as u64 / 100 / u64::from(speed);
    // The replay's own length plus start-up, many times over.
    let status = edge.wait(Duration::from_secs(120 + 10 * replay_s));
    assert!(
        status.is_some_and(|s| s.success()),
        "edge replay failed:\n{}",
        edge.log()
    );
    let published = samples_published(&edge.log());
    let on_the_wire = every_pose_names_one_reading_per_actuator_within_half_a_period(&mut poses);
    let report = health_once_everything_is_in(&mut health, &trace, published);
    let unfused = report.stream("unfused.j1").map_or(0, |s| s.bad);
    eprintln!(
        "fault trace at speed {speed}: {} poses seen, their sequence skipped {} \
         (health: unfused.j1 = {unfused}, lost.all = {})",
        on_the_wire.sequences,
        on_the_wire.skipped,
        report.stream("lost.all").map_or(0, |s| s.bad)
    );
    assert!(
        unfused > 0,
        "the trace's lost and flagged readings leave instants unfused: {report:#?}"
    );
    assert_eq!(
        on_the_wire.first,
        Some(1),
        "the subscriber saw every pose from the first"
    );
    assert_eq!(
        on_the_wire.skipped, unfused,
        "every gap in the fused sequence is an instant health counts unfused"
    );
    // Once the agent has exited its joint is routed back to Zenoh; the
    // samples show which way they came while it ran.
    let via_shm = report.stream("ingest.iceoryx2").map_or(0, |s| s.good);
    assert!(
        via_shm * 2 > published,
        "the default route of a co-located joint is shared memory: {report:#?}"
    );
    // Every cycle is checked, from the first: the agent declares its
    // publishers before its first sample and lets Zenoh exchange
    // declarations first, and the route switch to shared memory loses
    // nothing.
    let first_checked = 0u32;
    let out = python(
        "check_fault_trace.py",
        &[
            &endpoint(port),
            &site,
            trace.json.to_str().unwrap(),
            &first_checked.to_string(),
        ],
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let result: Value = serde_json::from_str(stdout.trim()).unwrap_or_else(|e| {
        panic!(
            "check_fault_trace.py printed no JSON ({e}):\n{stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    let complete = cycles
        .iter()
        .filter(|c| c["complete"] == true && c["k"].as_u64() >= Some(u64::from(first_checked)))
        .count() as u64;
    assert_eq!(result["complete"].as_u64(), Some(complete), "{result}");
    assert_eq!(
        result["exact"].as_u64(),
        Some(complete),
        "every complete cycle fused exactly once, from its own readings: {result}\nfusion:\n{}",
        fusion.log()
    );
    assert_eq!(result["incomplete_fused"], Value::Array(vec![]), "{result}");
    assert!(out.status.success(), "{result}");
    assert!(on_the_wire.ok > 0, "no pose marked ok on the wire");
}

/// What the poses on the wire showed.
struct OnTheWire {
    /// Poses marked ok.
    ok: u64,
    /// Poses of any quality.
    sequences: u64,
    /// Sequence numbers skipped between consecutive poses.
    skipped: u64,
    /// The first pose's sequence.
    first: Option<u64>,
}

/// Collects the poses published until none marked ok came for 3 s (a
/// degraded joint keeps repeating its last pose, so the stream itself never
/// goes quiet); checks each one marked ok names four readings, of four
/// actuators, all within half a period (5 ms) of its instant, and that the
/// fused sequence strictly increases.
fn every_pose_names_one_reading_per_actuator_within_half_a_period(
    poses: &mut impl Subscriber,
) -> OnTheWire {
    let (mut ok, mut sequences, mut skipped) = (0, 0, 0);
    let (mut previous, mut first): (Option<u64>, Option<u64>) = (None, None);
    let mut last_ok = Instant::now();
    while last_ok.elapsed() < Duration::from_secs(3) {
        let Some(e) = poses.recv_timeout(Duration::from_millis(200)).unwrap() else {
            continue;
        };
        let pose: JointPose = codec::decode(&e.payload).unwrap();
        let sequence = pose.stamp.sequence;
        if let Some(previous) = previous {
            assert!(
                sequence > previous,
                "the fused sequence never repeats or goes back: {previous} then {sequence}"
            );
            skipped += sequence - previous - 1;
        }
        previous = Some(sequence);
        first.get_or_insert(sequence);
        sequences += 1;
        if pose.quality != Quality::Ok {
            continue;
        }
        ok += 1;
        last_ok = Instant::now();
        let mut sources: Vec<&str> = pose.inputs.iter().map(|i| i.source.as_str()).collect();
        sources.sort_unstable();
        sources.dedup();
        assert_eq!(sources.len(), 4, "one reading per actuator: {pose:?}");
        for input in &pose.inputs {
            assert!(
                input.timestamp_ns.abs_diff(pose.stamp.timestamp_ns) <= 5_000_000,
                "an input more than half a period from the pose's instant: {pose:?}"
            );
        }
    }
    OnTheWire {
        ok,
        sequences,
        skipped,
        first,
    }
}

/// How many samples the agent says it published (its last log line).
fn samples_published(log: &str) -> u64 {
    let line = log
        .lines()
        .rfind(|l| l.contains("agent stopped"))
        .unwrap_or_else(|| panic!("the agent never said what it published:\n{log}"));
    let count = line.split("samples=").nth(1).and_then(|rest| {
        rest.split(|c: char| !c.is_ascii_digit())
            .next()
            .and_then(|n| n.parse().ok())
    });
    count.unwrap_or_else(|| panic!("no sample count in {line:?}"))
}

/// The first health report that has taken in every sample the agent
/// published, checked to account for each exactly once: accepted or
/// refused on its stream, or dropped for a named reason before reaching
/// one; and every forged stamp refused.
fn health_once_everything_is_in(
    health: &mut impl Subscriber,
    trace: &Trace,
    published: u64,
) -> Health {
    let report = fusion_health::once_settled(health, published);
    // While the joint switches from Zenoh to shared memory both deliver:
    // the later copy of a sample is refused (a duplicate, out of order or
    // late by then, or the other route's), never accepted twice.
    assert!(
        fusion_health::received(&report) >= published,
        "no sample lost between the processes: {report:#?}"
    );
    let streams = ["in.j1/a1", "in.j1/a2", "in.j1/a3", "in.j1/a4"];
    assert!(
        fusion_health::accepted(&report, &streams) <= published,
        "no sample accepted twice: {report:#?}"
    );
    fusion_health::assert_each_sample_ends_once(&report, &streams);
    let faults = &trace.expected["faults"];
    let count = |kind: &str| faults[kind].as_u64().unwrap();
    let refused = |name: &str| report.stream(name).map_or(0, |s| s.bad);
    // Each far-future copy is refused, and nothing else; one that came
    // over both routes during the switch is refused on each.
    let ahead = refused("drop.ahead");
    assert!(
        ahead >= count("future") && ahead <= 2 * count("future"),
        "every far-future stamp refused, nothing else ({ahead}): {report:#?}"
    );
    assert!(
        refused("drop.late") >= count("past")
            && refused("drop.late") + refused("drop.behind_set")
                >= count("past") + count("delayed"),
        "every far-past stamp refused as late, every delayed sample never fused: {report:#?}"
    );
    report
}

#[test]
fn a_faulty_candump_log_replayed_at_speed_1_gives_every_complete_cycle_exactly() {
    replay_with_faults(1);
}

#[test]
fn a_faulty_candump_log_replayed_at_speed_10_gives_every_complete_cycle_exactly() {
    replay_with_faults(10);
}
