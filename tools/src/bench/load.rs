//! The benchmark's two ends: the publisher standing in for an edge agent
//! (sample sets stamped the moment they are "decoded", published the way
//! the agent publishes them) and the probe that receives the fused poses
//! (or the bare relay's echoes) and records their latency.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use softmesh_schema::codec::{self, MessageKind};
use softmesh_schema::{
    keys, ActuatorCycle, ActuatorSample, BusCycle, CycleEntry, DeviceCycle, JointPose, KeyExpr,
    Mesh, Quality, SampleStatus, SourceId, Stamp,
};
use softmesh_transport::shm::{IceoryxTransport, SubscriptionWaiter};
use softmesh_transport::{now_ns, Fanout, MeshOutput, Subscriber, Transport, ZenohTransport};

use crate::ToolError;

/// Actuators per benchmark joint (a1..a4).
pub const ACTUATORS: usize = 4;
/// Laser chords of a joint bent about 10° [m] (the criterion bench's input).
const CHORDS_M: [f32; ACTUATORS] = [0.0545, 0.0500, 0.0455, 0.0500];
const PRESSURES_PA: [f32; ACTUATORS] = [22_000.0, 20_000.0, 18_000.0, 20_000.0];

/// Joints on one benchmark bus (36 boards of one actuator each).
pub const BUS_JOINTS: usize = 9;

/// How raw samples are published, as an edge agent can.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Batch {
    /// One message per sample (the agent's default).
    Sample,
    /// One [`ActuatorCycle`] per joint (`batching = "joint"`).
    Cycle,
    /// One [`BusCycle`] per bus of [`BUS_JOINTS`] joints (`batching = "bus"`).
    Bus,
}

impl Batch {
    pub fn as_str(self) -> &'static str {
        match self {
            Batch::Sample => "sample",
            Batch::Cycle => "cycle",
            Batch::Bus => "bus",
        }
    }
}

/// Publishes one sample set per joint per cycle, like an edge agent that
/// has just decoded a bus cycle: every sample stamped now, on its raw key,
/// one message per sample, one [`ActuatorCycle`] per joint, or one
/// [`BusCycle`] per [`BUS_JOINTS`] joints (sent with the bus's last joint).
pub struct SetPublisher {
    output: MeshOutput,
    fanout: Fanout,
    sample_keys: Vec<[KeyExpr; ACTUATORS]>,
    cycle_keys: Vec<KeyExpr>,
    /// Per bus: `bus/bench-bus-<n>`.
    bus_keys: Vec<KeyExpr>,
    /// Device names `j1`.. (bus cycles name them).
    devices: Vec<String>,
    /// The joint cycles of the bus being filled, and which bus it is.
    pending_bus: Vec<DeviceCycle>,
    pending_bus_index: usize,
    /// Per joint and actuator, as the CAN decoder names boards (`ospj-<node>`).
    sources: Vec<[SourceId; ACTUATORS]>,
    /// Per joint: sets published so far.
    sequences: Vec<u64>,
    batch: Batch,
}

impl SetPublisher {
    pub fn new(
        site: &str,
        joints: usize,
        zenoh: Option<ZenohTransport>,
        shm: Option<IceoryxTransport>,
        batch: Batch,
    ) -> Result<Self, ToolError> {
        let fanout = Fanout {
            zenoh: zenoh.is_some(),
            shm: shm.is_some(),
        };
        let key_err = |e: softmesh_schema::SchemaError| ToolError::Failed(e.to_string());
        let mut sample_keys = Vec::with_capacity(joints);
        let mut cycle_keys = Vec::with_capacity(joints);
        let mut sources = Vec::with_capacity(joints);
        for j in 1..=joints {
            let device = format!("j{j}");
            let raw = |a: usize| keys::raw(site, &device, SENSORS[a]);
            sample_keys.push([
                raw(0).map_err(key_err)?,
                raw(1).map_err(key_err)?,
                raw(2).map_err(key_err)?,
                raw(3).map_err(key_err)?,
            ]);
            cycle_keys.push(keys::raw_cycle(site, &device).map_err(key_err)?);
            let board = |a: usize| board_source((j - 1) * ACTUATORS + a + 1);
            sources.push([board(0)?, board(1)?, board(2)?, board(3)?]);
        }
        let bus_keys = (0..joints.div_ceil(BUS_JOINTS))
            .map(|b| keys::bus_cycle(site, format!("bench-bus-{b}")).map_err(key_err))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            output: MeshOutput::new(Mesh::new(site, None).map_err(key_err)?, zenoh, shm),
            fanout,
            sample_keys,
            cycle_keys,
            bus_keys,
            devices: (1..=joints).map(|j| format!("j{j}")).collect(),
            pending_bus: Vec::with_capacity(BUS_JOINTS),
            pending_bus_index: 0,
            sources,
            sequences: vec![0; joints],
            batch,
        })
    }

    pub fn joints(&self) -> usize {
        self.sample_keys.len()
    }

    fn sample(&self, joint: usize, actuator: usize, timestamp_ns: u64) -> ActuatorSample {
        let source = self.sources[joint][actuator].clone();
        bench_sample(source, actuator, timestamp_ns, self.sequences[joint])
    }

    /// Publishes one cycle: a set for every joint. Returns the samples
    /// that could not be published (counted, never fatal).
    pub fn publish_cycle(&mut self) -> u64 {
        (0..self.joints()).map(|j| self.publish_set(j)).sum()
    }

    /// Publishes one joint's set, stamped now. Returns the samples that
    /// could not be published.
    pub fn publish_set(&mut self, joint: usize) -> u64 {
        self.sequences[joint] += 1;
        let stamp_ns = now_ns();
        match self.batch {
            Batch::Sample => self.publish_samples(joint, stamp_ns),
            Batch::Cycle => {
                let cycle = cycle_of((0..ACTUATORS).map(|a| self.sample(joint, a, stamp_ns)));
                let published = self
                    .output
                    .publish(&self.cycle_keys[joint], &cycle, self.fanout);
                if published.is_ok() {
                    0
                } else {
                    ACTUATORS as u64
                }
            }
            Batch::Bus => self.add_to_bus(joint, stamp_ns),
        }
    }

    /// Adds the joint's cycle to its bus; publishes the bus with its last
    /// joint. Returns the samples that could not be published.
    fn add_to_bus(&mut self, joint: usize, stamp_ns: u64) -> u64 {
        let cycle = cycle_of((0..ACTUATORS).map(|a| self.sample(joint, a, stamp_ns)));
        self.pending_bus_index = joint / BUS_JOINTS;
        self.pending_bus.push(DeviceCycle {
            device: self.devices[joint].clone(),
            cycle,
        });
        let last_of_bus = (joint + 1).is_multiple_of(BUS_JOINTS) || joint + 1 == self.joints();
        if last_of_bus {
            self.flush()
        } else {
            0
        }
    }

    /// Publishes the bus being filled, if any (with its last joint, and at
    /// the end of an offer so every sample counted as sent has been).
    /// Returns the samples that could not be published.
    pub fn flush(&mut self) -> u64 {
        if self.pending_bus.is_empty() {
            return 0;
        }
        let cycle = BusCycle {
            devices: std::mem::take(&mut self.pending_bus),
        };
        let published =
            self.output
                .publish(&self.bus_keys[self.pending_bus_index], &cycle, self.fanout);
        if published.is_ok() {
            0
        } else {
            cycle.sample_count() as u64
        }
    }

    fn publish_samples(&mut self, joint: usize, stamp_ns: u64) -> u64 {
        let mut failed = 0;
        for a in 0..ACTUATORS {
            let sample = self.sample(joint, a, stamp_ns);
            if self
                .output
                .publish(&self.sample_keys[joint][a], &sample, self.fanout)
                .is_err()
            {
                failed += 1;
            }
        }
        failed
    }
}

/// Sensor names of a benchmark joint.
const SENSORS: [&str; ACTUATORS] = ["a1", "a2", "a3", "a4"];

/// What one [`offer`] did.
#[derive(Debug, Clone, Copy)]
pub struct Offered {
    pub sets: u64,
    pub elapsed: Duration,
    /// The most a set was published after its scheduled time: the
    /// publisher itself not running (a starved machine), which delays
    /// that set's pose by as much whatever the pipeline does.
    pub most_behind: Duration,
}

/// Offers `rate` samples/s for `duration`, one joint's set at a time
/// evenly spaced (a bus delivers its boards' frames one after another).
pub fn offer(publisher: &mut SetPublisher, rate: f64, duration: Duration) -> Offered {
    let interval = ACTUATORS as f64 / rate;
    let joints = publisher.joints();
    let start = Instant::now();
    let mut sets = 0u64;
    let mut most_behind = Duration::ZERO;
    while start.elapsed() < duration {
        let elapsed = start.elapsed();
        let due = (elapsed.as_secs_f64() / interval) as u64 + 1;
        // The oldest set still to publish was scheduled at `sets × interval`.
        most_behind = most_behind
            .max(elapsed.saturating_sub(Duration::from_secs_f64(sets as f64 * interval)));
        while sets < due {
            publisher.publish_set((sets % joints as u64) as usize);
            sets += 1;
        }
        sleep_until(start + Duration::from_secs_f64(sets as f64 * interval));
    }
    publisher.flush();
    Offered {
        sets,
        elapsed: start.elapsed(),
        most_behind,
    }
}

fn sleep_until(deadline: Instant) {
    let now = Instant::now();
    if deadline > now {
        std::thread::sleep(deadline - now);
    }
}

/// The source id of board `node`, as the CAN decoder writes it.
fn board_source(node: usize) -> Result<SourceId, ToolError> {
    SourceId::new(&format!("ospj-{node}")).map_err(|e| ToolError::Failed(e.to_string()))
}

/// Actuator `actuator`'s sample of a benchmark joint (a joint bent about
/// 10°, the criterion bench's input).
pub(super) fn bench_sample(
    source: SourceId,
    actuator: usize,
    stamp_ns: u64,
    sequence: u64,
) -> ActuatorSample {
    ActuatorSample {
        stamp: Stamp::new(source, stamp_ns, sequence),
        pressure_pa: PRESSURES_PA[actuator],
        range_m: CHORDS_M[actuator],
        status: SampleStatus::VALID,
    }
}

/// A joint's set as one [`ActuatorCycle`], the samples in actuator order.
fn cycle_of(samples: impl Iterator<Item = ActuatorSample>) -> ActuatorCycle {
    ActuatorCycle {
        samples: samples
            .zip(SENSORS)
            .map(|(sample, sensor)| CycleEntry {
                sensor: sensor.to_owned(),
                sample,
            })
            .collect(),
    }
}

/// A sample of board 36 an hour into a run at 100 Hz (timestamps and
/// sequences are varints, so their size depends on them).
fn typical_sample(actuator: usize) -> ActuatorSample {
    bench_sample(
        SourceId::new("ospj-36").expect("literal id"),
        actuator,
        now_ns(),
        360_000,
    )
}

/// Encoded size of [`typical_sample`] [bytes].
pub fn sample_bytes() -> usize {
    codec::encode(&typical_sample(0)).map_or(0, |b| b.len())
}

/// Encoded size of one joint's [`ActuatorCycle`] of typical samples [bytes].
pub fn cycle_bytes() -> usize {
    let cycle = cycle_of((0..ACTUATORS).map(typical_sample));
    codec::encode(&cycle).map_or(0, |b| b.len())
}

/// Encoded size of one [`BusCycle`] of [`BUS_JOINTS`] joints of typical
/// samples [bytes].
pub fn bus_cycle_bytes() -> usize {
    let bus = BusCycle {
        devices: (1..=BUS_JOINTS)
            .map(|j| DeviceCycle {
                device: format!("j{j}"),
                cycle: cycle_of((0..ACTUATORS).map(typical_sample)),
            })
            .collect(),
    };
    codec::encode(&bus).map_or(0, |b| b.len())
}

/// What the probe receives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Echo {
    /// Fresh fused [`JointPose`]s (quality Ok: not the degraded repeats
    /// of a joint gone quiet): latency from the newest input's stamp.
    Pose,
    /// The bare relay's messages ([`bare_echo`]); latency from the stamp
    /// of the sample inside.
    Bare,
}

/// What the bare relay sends for one received payload: its length (u16
/// little-endian), the payload, zeros up to `echo_bytes` in all.
pub fn bare_echo(payload: &[u8], echo_bytes: usize, out: &mut Vec<u8>) {
    let len = u16::try_from(payload.len()).unwrap_or(u16::MAX);
    out.clear();
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(&payload[..usize::from(len)]);
    out.resize(echo_bytes.max(out.len()), 0);
}

/// Latency of one received message from its input's stamp [ns], or `None`
/// for a message the probe does not measure (a wrench, a foreign payload).
pub fn echo_latency(echo: Echo, payload: &[u8], received_ns: u64) -> Option<u64> {
    let stamp_ns = match echo {
        Echo::Pose => {
            if codec::peek_kind(payload).ok()? != MessageKind::JointPose {
                return None;
            }
            let pose = codec::decode::<JointPose>(payload).ok()?;
            if pose.quality != Quality::Ok {
                return None;
            }
            pose.stamp.timestamp_ns
        }
        Echo::Bare => {
            let len = usize::from(u16::from_le_bytes([*payload.first()?, *payload.get(1)?]));
            let sample = payload.get(2..2 + len)?;
            codec::decode::<ActuatorSample>(sample)
                .ok()?
                .stamp
                .timestamp_ns
        }
    };
    Some(received_ns.saturating_sub(stamp_ns))
}

/// Busy-polls `subscribers` round robin until `stop`, handing each message
/// to `handle` with its subscriber's index ([`SpinBackoff`] between empty
/// turns, as the fusion loop's spin mode).
///
/// [`SpinBackoff`]: softmesh_transport::shm::SpinBackoff
pub fn spin_until<S: Subscriber>(
    stop: &AtomicBool,
    subscribers: &mut [S],
    mut handle: impl FnMut(usize, softmesh_transport::Envelope),
) {
    let mut backoff = softmesh_transport::shm::SpinBackoff::default();
    while !stop.load(Ordering::Relaxed) {
        let mut got = false;
        for (i, subscriber) in subscribers.iter_mut().enumerate() {
            while let Ok(Some(envelope)) = subscriber.try_recv() {
                got = true;
                handle(i, envelope);
            }
        }
        if got {
            backoff.reset();
        } else {
            backoff.idle();
        }
    }
}

/// What a probe thread updates for every echo it measures.
struct EchoKeeper {
    recording: Arc<AtomicBool>,
    latencies: Arc<Mutex<Vec<u64>>>,
    received: Arc<std::sync::atomic::AtomicU64>,
    echo_len: Arc<std::sync::atomic::AtomicUsize>,
}

impl EchoKeeper {
    fn keep(&mut self, echo: Echo, envelope: &softmesh_transport::Envelope) {
        let Some(latency) = echo_latency(echo, &envelope.payload, envelope.received_ns) else {
            return;
        };
        self.received.fetch_add(1, Ordering::Relaxed);
        self.echo_len
            .store(envelope.payload.len(), Ordering::Relaxed);
        if self.recording.load(Ordering::Relaxed) {
            lock(&self.latencies).push(latency);
        }
    }
}

/// Receives echoes on background threads and keeps their latencies.
pub struct Probe {
    stop: Arc<AtomicBool>,
    recording: Arc<AtomicBool>,
    latencies: Arc<Mutex<Vec<u64>>>,
    received: Arc<std::sync::atomic::AtomicU64>,
    echo_len: Arc<std::sync::atomic::AtomicUsize>,
    threads: Vec<JoinHandle<()>>,
    /// The one thread waiting for every iceoryx2 pose key's events.
    waiter: Option<SubscriptionWaiter>,
}

impl Probe {
    /// A probe on Zenoh: every pose key of `site`.
    pub fn zenoh(zenoh: &ZenohTransport, site: &str, echo: Echo) -> Result<Self, ToolError> {
        let key = keys::fused_all(site).map_err(|e| ToolError::Failed(e.to_string()))?;
        let subscriber = zenoh.subscriber(&key)?;
        let mut probe = Self::empty();
        probe.spawn(subscriber, echo);
        Ok(probe)
    }

    /// A probe on iceoryx2: the pose service of each joint, with one
    /// thread waiting for events on all of them (as the fusion process
    /// waits for its inputs), or (`spin`) one thread busy-polling all.
    pub fn iceoryx2(
        shm: &IceoryxTransport,
        site: &str,
        joints: usize,
        echo: Echo,
        spin: bool,
    ) -> Result<Self, ToolError> {
        let mut probe = Self::empty();
        let mut subscribers = Vec::new();
        for j in 1..=joints {
            let key = keys::fused(site, format!("j{j}"), softmesh_schema::FusedKind::Pose)
                .map_err(|e| ToolError::Failed(e.to_string()))?;
            subscribers.push(if spin {
                shm.polling_subscriber(&key)?
            } else {
                shm.subscriber(&key)?
            });
        }
        if spin {
            probe.spawn_spinning(subscribers, echo);
        } else {
            let mut keeper = probe.keeper();
            let mut waiter = SubscriptionWaiter::spawn("bench-probe", move |envelope| {
                keeper.keep(echo, &envelope);
                std::ops::ControlFlow::Continue(())
            })?;
            for subscriber in subscribers {
                waiter.attach(subscriber)?;
            }
            probe.waiter = Some(waiter);
        }
        Ok(probe)
    }

    /// One thread busy-polling every subscriber.
    fn spawn_spinning<S: Subscriber + 'static>(&mut self, mut subscribers: Vec<S>, echo: Echo) {
        let stop = self.stop.clone();
        let mut keeper = self.keeper();
        self.threads.push(std::thread::spawn(move || {
            spin_until(&stop, &mut subscribers, |_, envelope| {
                keeper.keep(echo, &envelope);
            });
        }));
    }

    fn keeper(&self) -> EchoKeeper {
        EchoKeeper {
            recording: self.recording.clone(),
            latencies: self.latencies.clone(),
            received: self.received.clone(),
            echo_len: self.echo_len.clone(),
        }
    }

    fn empty() -> Self {
        Self {
            stop: Arc::new(AtomicBool::new(false)),
            recording: Arc::new(AtomicBool::new(false)),
            latencies: Arc::new(Mutex::new(Vec::new())),
            received: Arc::new(std::sync::atomic::AtomicU64::new(0)),
            echo_len: Arc::new(std::sync::atomic::AtomicUsize::new(0)),
            threads: Vec::new(),
            waiter: None,
        }
    }

    /// A thread waiting for events on `subscriber`.
    fn spawn<S: Subscriber + 'static>(&mut self, mut subscriber: S, echo: Echo) {
        let stop = self.stop.clone();
        let mut keeper = self.keeper();
        self.threads.push(std::thread::spawn(move || {
            while !stop.load(Ordering::Relaxed) {
                if let Ok(Some(envelope)) = subscriber.recv_timeout(Duration::from_millis(20)) {
                    keeper.keep(echo, &envelope);
                }
            }
        }));
    }

    /// Echoes received so far (recording or not).
    pub fn received(&self) -> u64 {
        self.received.load(Ordering::Relaxed)
    }

    /// Size of the last measured echo [bytes] (0 before the first).
    pub fn echo_bytes(&self) -> usize {
        self.echo_len.load(Ordering::Relaxed)
    }

    /// Starts keeping latencies: a measurement window opens.
    pub fn start_recording(&self) {
        lock(&self.latencies).clear();
        self.recording.store(true, Ordering::Relaxed);
    }

    /// Closes the window and returns its latencies [ns].
    pub fn take_recording(&self) -> Vec<u64> {
        self.recording.store(false, Ordering::Relaxed);
        std::mem::take(&mut *lock(&self.latencies))
    }
}

impl Drop for Probe {
    /// Stops the receiving threads (they notice within 20 ms) and waits
    /// for them, so no subscriber outlives the probe.
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        self.waiter = None;
        for thread in self.threads.drain(..) {
            let _ = thread.join();
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

#[cfg(test)]
mod tests {
    use softmesh_transport::Publisher;

    use super::*;

    fn sample(stamp_ns: u64) -> Vec<u8> {
        codec::encode(&ActuatorSample {
            stamp: Stamp::new(SourceId::new("ospj-1").unwrap(), stamp_ns, 3),
            pressure_pa: 1.0,
            range_m: 0.05,
            status: SampleStatus::VALID,
        })
        .unwrap()
    }

    #[test]
    fn bare_echo_latency_reads_the_stamp_of_the_padded_sample() {
        let payload = sample(1_000);
        let mut echo = Vec::new();
        bare_echo(&payload, 120, &mut echo);
        assert_eq!(echo.len(), 120);
        assert_eq!(echo_latency(Echo::Bare, &echo, 1_750), Some(750));
        // Truncated, or another payload: not measured.
        assert_eq!(echo_latency(Echo::Bare, &echo[..5], 9), None);
        assert_eq!(echo_latency(Echo::Bare, &payload, 9), None);
        // An echo never shrinks below what it carries.
        bare_echo(&payload, 4, &mut echo);
        assert_eq!(echo.len(), 2 + payload.len());
    }

    #[test]
    fn bus_batching_publishes_one_bus_cycle_per_nine_joints_with_the_last() {
        let shm = IceoryxTransport::open(softmesh_transport::shm::ShmLimits::default()).unwrap();
        let site = format!("bus{}", std::process::id());
        let mut subscribers: Vec<_> = (0..2)
            .map(|b| {
                let key = keys::bus_cycle(&site, format!("bench-bus-{b}")).unwrap();
                shm.polling_subscriber(&key).unwrap()
            })
            .collect();
        let mut publisher = SetPublisher::new(&site, 11, None, Some(shm), Batch::Bus).unwrap();
        for joint in 0..8 {
            assert_eq!(publisher.publish_set(joint), 0);
        }
        assert!(
            subscribers[0].try_recv().unwrap().is_none(),
            "bus 0 not complete"
        );
        assert_eq!(publisher.publish_set(8), 0);
        assert_eq!(publisher.publish_set(9), 0);
        assert_eq!(publisher.publish_set(10), 0);
        let devices = |subscriber: &mut softmesh_transport::shm::IceoryxSubscriber| {
            let envelope = subscriber.try_recv().unwrap().expect("a bus cycle");
            let bus: BusCycle = codec::decode(&envelope.payload).unwrap();
            assert!(bus
                .devices
                .iter()
                .all(|d| d.cycle.samples.len() == ACTUATORS));
            bus.devices
                .into_iter()
                .map(|d| d.device)
                .collect::<Vec<_>>()
        };
        let first = devices(&mut subscribers[0]);
        assert_eq!(first, (1..=9).map(|j| format!("j{j}")).collect::<Vec<_>>());
        assert_eq!(devices(&mut subscribers[1]), ["j10", "j11"]);
        // A bus left part-filled goes out on flush, once.
        publisher.publish_set(0);
        publisher.publish_set(1);
        assert!(subscribers[0].try_recv().unwrap().is_none());
        assert_eq!(publisher.flush(), 0);
        assert_eq!(devices(&mut subscribers[0]), ["j1", "j2"]);
        assert_eq!(publisher.flush(), 0);
        assert!(
            subscribers[0].try_recv().unwrap().is_none(),
            "nothing left to flush"
        );
        assert!(bus_cycle_bytes() > BUS_JOINTS * cycle_bytes() / 2);
    }

    #[test]
    fn pose_echo_ignores_everything_but_joint_poses() {
        assert_eq!(echo_latency(Echo::Pose, &sample(10), 20), None);
        assert_eq!(echo_latency(Echo::Pose, b"garbage", 20), None);
    }

    #[test]
    fn spinning_hands_over_every_message_of_every_subscriber_with_its_index() {
        let shm = IceoryxTransport::open(softmesh_transport::shm::ShmLimits::default()).unwrap();
        let site = format!("spin{}", std::process::id());
        let keys: Vec<_> = ["a1", "a2"]
            .iter()
            .map(|s| keys::raw(&site, "j1", s).unwrap())
            .collect();
        let mut subscribers: Vec<_> = keys
            .iter()
            .map(|k| shm.polling_subscriber(k).unwrap())
            .collect();
        let publishers: Vec<_> = keys
            .iter()
            .map(|k| shm.publisher(k, "t").unwrap())
            .collect();
        for (i, publisher) in publishers.iter().enumerate() {
            for n in 0..3u8 {
                publisher.publish(&[i as u8, n]).unwrap();
            }
        }
        let stop = AtomicBool::new(false);
        let mut seen = Vec::new();
        spin_until(&stop, &mut subscribers, |i, envelope| {
            seen.push((i, envelope.payload));
            if seen.len() == 6 {
                stop.store(true, Ordering::Relaxed);
            }
        });
        seen.sort();
        let want: Vec<_> = (0..2usize)
            .flat_map(|i| (0..3u8).map(move |n| (i, vec![i as u8, n])))
            .collect();
        assert_eq!(seen, want);
    }

    #[test]
    fn sample_sizes_are_what_the_codec_writes() {
        assert!(sample_bytes() > 0);
        assert!(cycle_bytes() > sample_bytes());
    }
}
