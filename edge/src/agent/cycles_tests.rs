//! Tests of cycle batching: the batcher's rules, and a whole agent
//! publishing cycles over iceoryx2.

use std::sync::atomic::{AtomicBool, AtomicU32, AtomicUsize, Ordering};
use std::sync::Arc;

use softmesh_codec::source::{Source, SourceError, SourceEvent, SourceInfo};
use softmesh_schema::{codec, SampleStatus, SourceId, Stamp};
use softmesh_transport::shm::{IceoryxTransport, ShmLimits};
use softmesh_transport::{Subscriber, Transport};

use super::*;
use crate::agent::{run_agent, AgentOptions, SourceSet};

const T0: u64 = 1_700_000_000_000_000_000;
const MS: u64 = 1_000_000;

fn joint_streams(device: &str, n: usize) -> Vec<(String, String)> {
    (1..=n)
        .map(|i| (device.to_owned(), format!("a{i}")))
        .collect()
}

fn sample(device: &str, sensor: &str, t_ns: u64, sequence: u64) -> ActuatorSample {
    ActuatorSample {
        stamp: Stamp::new(
            SourceId::new(&format!("{device}.{sensor}")).unwrap(),
            t_ns,
            sequence,
        ),
        pressure_pa: 10_000.0,
        range_m: 0.05,
        status: SampleStatus::VALID,
    }
}

fn sensors(cycle: &ReadyCycle) -> Vec<&str> {
    cycle
        .cycle
        .samples
        .iter()
        .map(|e| e.sensor.as_str())
        .collect()
}

#[test]
fn a_cycle_goes_out_when_every_actuator_of_the_device_has_a_sample() {
    let mut batcher = CycleBatcher::new(joint_streams("j1", 4));
    let (now, mut out) = (Instant::now(), Vec::new());
    for sensor in ["a3", "a1", "a4"] {
        batcher.push("j1", sensor, sample("j1", sensor, T0, 1), now, &mut out);
    }
    assert!(out.is_empty(), "three of four: {out:?}");
    assert_eq!(batcher.held(), 3);
    batcher.push("j1", "a2", sample("j1", "a2", T0, 1), now, &mut out);
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].device, "j1");
    assert_eq!(sensors(&out[0]), ["a3", "a1", "a4", "a2"], "arrival order");
    assert_eq!(out[0].cycle.samples[1].sample, sample("j1", "a1", T0, 1));
    assert!(codec::encode(&out[0].cycle).is_ok());
    assert_eq!(batcher.held(), 0);
}

#[test]
fn devices_are_batched_separately() {
    let streams = joint_streams("j1", 2)
        .into_iter()
        .chain(joint_streams("j2", 2));
    let mut batcher = CycleBatcher::new(streams);
    let (now, mut out) = (Instant::now(), Vec::new());
    batcher.push("j1", "a1", sample("j1", "a1", T0, 1), now, &mut out);
    batcher.push("j2", "a1", sample("j2", "a1", T0, 1), now, &mut out);
    batcher.push("j2", "a2", sample("j2", "a2", T0, 1), now, &mut out);
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].device, "j2");
    batcher.push("j1", "a2", sample("j1", "a2", T0, 1), now, &mut out);
    assert_eq!(out.len(), 2);
    assert_eq!(out[1].device, "j1");
}

#[test]
fn a_repeated_actuator_flushes_the_partial_cycle_and_starts_the_next() {
    let mut batcher = CycleBatcher::new(joint_streams("j1", 4));
    let (now, mut out) = (Instant::now(), Vec::new());
    batcher.push("j1", "a1", sample("j1", "a1", T0, 1), now, &mut out);
    batcher.push("j1", "a2", sample("j1", "a2", T0, 1), now, &mut out);
    batcher.push(
        "j1",
        "a1",
        sample("j1", "a1", T0 + 10 * MS, 2),
        now,
        &mut out,
    );
    assert_eq!(out.len(), 1);
    assert_eq!(sensors(&out[0]), ["a1", "a2"]);
    assert_eq!(
        batcher.held(),
        1,
        "the repeated sample starts the next cycle"
    );
    for sensor in ["a2", "a3", "a4"] {
        batcher.push(
            "j1",
            sensor,
            sample("j1", sensor, T0 + 10 * MS, 2),
            now,
            &mut out,
        );
    }
    assert_eq!(out.len(), 2);
    assert_eq!(sensors(&out[1]), ["a1", "a2", "a3", "a4"]);
    assert!(out[1]
        .cycle
        .samples
        .iter()
        .all(|e| e.sample.stamp.sequence == 2));
}

#[test]
fn a_partial_cycle_is_flushed_once_it_is_older_than_the_hold_limit() {
    let mut batcher = CycleBatcher::new(joint_streams("j1", 4));
    assert_eq!(MAX_HOLD, Duration::from_millis(20));
    let (t, mut out) = (Instant::now(), Vec::new());
    batcher.push("j1", "a1", sample("j1", "a1", T0, 1), t, &mut out);
    batcher.push(
        "j1",
        "a2",
        sample("j1", "a2", T0, 1),
        t + Duration::from_millis(15),
        &mut out,
    );
    batcher.flush_expired(t + Duration::from_millis(19), &mut out);
    assert!(out.is_empty(), "19 ms after the first sample: still held");
    batcher.flush_expired(t + MAX_HOLD, &mut out);
    assert_eq!(out.len(), 1);
    assert_eq!(sensors(&out[0]), ["a1", "a2"]);
    // The age counts from the first sample of the next cycle.
    let later = t + Duration::from_millis(30);
    batcher.push("j1", "a3", sample("j1", "a3", T0, 1), later, &mut out);
    batcher.flush_expired(later + Duration::from_millis(10), &mut out);
    assert_eq!(out.len(), 1);
    batcher.flush_all(&mut out);
    assert_eq!(out.len(), 2);
    assert_eq!(sensors(&out[1]), ["a3"]);
    assert_eq!(batcher.held(), 0);
}

#[test]
fn unknown_devices_and_full_cycles_still_go_out() {
    let mut batcher = CycleBatcher::new(Vec::new()).with_max_hold(Duration::from_secs(1));
    let (now, mut out) = (Instant::now(), Vec::new());
    batcher.push("jx", "a1", sample("jx", "a1", T0, 1), now, &mut out);
    batcher.push("jx", "a2", sample("jx", "a2", T0, 1), now, &mut out);
    assert!(out.is_empty(), "no known set: held until repeat or timeout");
    batcher.push("jx", "a1", sample("jx", "a1", T0, 2), now, &mut out);
    assert_eq!(sensors(&out[0]), ["a1", "a2"]);
    out.clear();
    batcher.flush_all(&mut out);
    let streams = joint_streams("big", 70);
    let mut batcher = CycleBatcher::new(streams.clone());
    let mut out = Vec::new();
    for (device, sensor) in &streams {
        batcher.push(device, sensor, sample(device, sensor, T0, 1), now, &mut out);
    }
    batcher.flush_all(&mut out);
    let sizes: Vec<usize> = out.iter().map(|c| c.cycle.samples.len()).collect();
    assert_eq!(
        sizes,
        [ActuatorCycle::MAX_ENTRIES, 70 - ActuatorCycle::MAX_ENTRIES]
    );
    assert!(out.iter().all(|c| codec::encode(&c.cycle).is_ok()));
}

/// A source that yields its events at once, then waits for ever.
struct Scripted {
    streams: Vec<(String, String)>,
    events: Vec<SourceEvent>,
}

impl Source for Scripted {
    fn info(&self) -> SourceInfo {
        SourceInfo {
            name: "scripted".into(),
            actuator_streams: self.streams.clone(),
            finger_streams: Vec::new(),
        }
    }

    async fn next_events(&mut self, out: &mut Vec<SourceEvent>) -> Result<bool, SourceError> {
        if self.events.is_empty() {
            std::future::pending::<()>().await;
        }
        out.append(&mut self.events);
        Ok(true)
    }
}

fn actuator_event(sensor: &str, t_ns: u64, sequence: u64) -> SourceEvent {
    SourceEvent::Actuator {
        device: "j1".into(),
        sensor: sensor.into(),
        sample: sample("j1", sensor, t_ns, sequence),
    }
}

/// How far a collector thread has got: payloads received, and polls that
/// found its subscriber empty.
#[derive(Default)]
struct Progress {
    received: AtomicUsize,
    empty_polls: AtomicUsize,
}

/// Collects payloads on a thread until `stop` is set (an iceoryx2 sample
/// lives in its publisher's memory, so it is read while the agent runs).
fn collect(
    mut subscriber: impl Subscriber + 'static,
    stop: Arc<AtomicBool>,
    progress: Arc<Progress>,
) -> std::thread::JoinHandle<Vec<Vec<u8>>> {
    std::thread::spawn(move || {
        let mut payloads = Vec::new();
        while !stop.load(Ordering::SeqCst) {
            match subscriber.recv_timeout(Duration::from_millis(10)).unwrap() {
                Some(envelope) => {
                    payloads.push(envelope.payload);
                    progress.received.fetch_add(1, Ordering::SeqCst);
                }
                None => {
                    progress.empty_polls.fetch_add(1, Ordering::SeqCst);
                }
            }
        }
        payloads
    })
}

/// Waits, polling every 5 ms, until `done` holds; after 30 s sets `stop`
/// (so the collectors end) and fails the test, saying what never came.
async fn wait_until(what: &str, stop: &AtomicBool, done: impl Fn() -> bool) {
    let deadline = Instant::now() + Duration::from_secs(30);
    while !done() {
        if Instant::now() >= deadline {
            stop.store(true, Ordering::SeqCst);
            panic!("after 30 s, still waiting for {what}");
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
}

/// Runs an agent (iceoryx2 only, health every 50 ms) on a site of its own
/// over the scripted events until `expected` payloads (on the cycle key,
/// on `a1`'s key) have been received; returns its summary and the
/// payloads on `raw/j1/cycle` and on `raw/j1/a1`.
fn run_scripted(
    batch_cycles: bool,
    events: Vec<SourceEvent>,
    expected: (usize, usize),
) -> (AgentSummary, Vec<Vec<u8>>, Vec<Vec<u8>>) {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    let site = format!(
        "cyc{}x{}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    );
    let shm = IceoryxTransport::open(ShmLimits::default()).expect("iceoryx2 node");
    let stop = Arc::new(AtomicBool::new(false));
    let (on_cycles, on_singles) = (Arc::new(Progress::default()), Arc::new(Progress::default()));
    let cycles = collect(
        shm.subscriber(&keys::raw_cycle(&site, "j1").unwrap())
            .unwrap(),
        stop.clone(),
        on_cycles.clone(),
    );
    let singles = collect(
        shm.subscriber(&keys::raw(&site, "j1", "a1").unwrap())
            .unwrap(),
        stop.clone(),
        on_singles.clone(),
    );
    let mut options = AgentOptions::new("edge-test");
    options.mesh = softmesh_schema::Mesh::new(&site, None).unwrap();
    options.zenoh = None;
    options.batching = if batch_cycles {
        crate::agent::Batching::Joint
    } else {
        crate::agent::Batching::Sample
    };
    options.health_period = Duration::from_millis(50);
    let mut sources = SourceSet::default();
    sources.add(Scripted {
        streams: joint_streams("j1", 4),
        events,
    });
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    // The agent stops only once the collectors hold what it must publish
    // (iceoryx2 drops a gone publisher's unread samples): this waits for
    // the messages themselves, so a slow machine only makes it longer.
    let shutdown = {
        let stop = stop.clone();
        async move {
            let received = |p: &Progress| p.received.load(Ordering::SeqCst);
            let empty = |p: &Progress| p.empty_polls.load(Ordering::SeqCst);
            wait_until("the expected payloads", &stop, || {
                received(&on_cycles) >= expected.0 && received(&on_singles) >= expected.1
            })
            .await;
            // Then each collector polls its subscriber empty once more (the
            // second empty poll from now began after now), so whatever was
            // published before the expected payloads has been read: the
            // checks that nothing else came do not depend on timing either.
            let seen = (empty(&on_cycles), empty(&on_singles));
            wait_until("the collectors to drain", &stop, || {
                empty(&on_cycles) >= seen.0 + 2 && empty(&on_singles) >= seen.1 + 2
            })
            .await;
        }
    };
    let summary = runtime
        .block_on(run_agent(options, sources, shutdown))
        .expect("the agent runs");
    stop.store(true, Ordering::SeqCst);
    (summary, cycles.join().unwrap(), singles.join().unwrap())
}

#[test]
fn a_batching_agent_publishes_complete_and_partial_cycles_on_the_cycle_key() {
    let mut events: Vec<SourceEvent> = ["a1", "a2", "a3", "a4"]
        .iter()
        .map(|s| actuator_event(s, T0, 1))
        .collect();
    // The next cycle loses a3 and a4: flushed 20 ms on, at the health tick.
    events.extend(
        ["a2", "a1"]
            .iter()
            .map(|s| actuator_event(s, T0 + 10 * MS, 2)),
    );
    let (summary, payloads, singles) = run_scripted(true, events, (2, 0));
    let cycles: Vec<ActuatorCycle> = payloads
        .iter()
        .map(|p| codec::decode(p).expect("an ActuatorCycle"))
        .collect();
    assert_eq!(cycles.len(), 2, "{cycles:?}");
    let names =
        |c: &ActuatorCycle| -> Vec<String> { c.samples.iter().map(|e| e.sensor.clone()).collect() };
    assert_eq!(names(&cycles[0]), ["a1", "a2", "a3", "a4"]);
    assert_eq!(names(&cycles[1]), ["a2", "a1"]);
    assert_eq!(
        cycles[1].samples[1].sample,
        sample("j1", "a1", T0 + 10 * MS, 2)
    );
    assert!(singles.is_empty(), "nothing on the per-sensor keys");
    assert_eq!((summary.samples, summary.cycles), (6, 2));
}

#[test]
fn without_batching_the_agent_publishes_single_samples_only() {
    let events = ["a1", "a2", "a3", "a4"]
        .iter()
        .map(|s| actuator_event(s, T0, 1))
        .collect();
    let (summary, payloads, singles) = run_scripted(false, events, (0, 1));
    assert!(payloads.is_empty());
    assert_eq!(singles.len(), 1);
    let single: ActuatorSample = codec::decode(&singles[0]).unwrap();
    assert_eq!(single, sample("j1", "a1", T0, 1));
    assert_eq!((summary.samples, summary.cycles), (4, 0));
}
