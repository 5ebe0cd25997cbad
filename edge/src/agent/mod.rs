//! The edge agent: runs its sources, publishes every sample on the mesh,
//! announces itself with liveliness tokens and publishes its health.
//!
//! Sources run as tasks on the caller's tokio runtime; publishing runs on a
//! dedicated thread (the transports' send calls are synchronous), fed by a
//! bounded channel. With [`AgentOptions::batching`] `joint`, each joint's
//! actuator samples of one bus cycle go out as one ActuatorCycle (see
//! [`cycles`]); with `bus`, every joint's cycle
//! of one bus cycle goes out as one BusCycle (see [`bus`]).

pub mod bus;
pub mod cycles;
mod describe;
mod health;

use std::collections::BTreeSet;
use std::future::Future;
use std::time::{Duration, Instant};

use softmesh_codec::source::{
    Fault, FaultKind, Source, SourceError, SourceEvent, SourceInfo, TruthMessage,
};
use softmesh_schema::codec::MessageKind;
use softmesh_schema::{keys, Mesh, SchemaError, Validate};
use softmesh_transport::shm::{IceoryxTransport, OtherMeshWatch, ShmLimits};
use softmesh_transport::zenoh_bus::ZenohToken;
use softmesh_transport::{
    now_ns, Discovery, Fanout, MeshError, MeshOutput, TransportError, ZenohSettings, ZenohTransport,
};
use tokio::sync::mpsc;
use tracing::{error, info, warn};

pub use bus::BusBatcher;
pub use cycles::{CycleBatcher, ReadyCycle};
pub use health::HealthTracker;

/// Why an agent stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum AgentError {
    /// A source could not run (e.g. no SocketCAN on this machine).
    #[error("source {name}: {source}")]
    Source {
        name: String,
        #[source]
        source: SourceError,
    },
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error("invalid name for a key: {0}")]
    Key(#[from] SchemaError),
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error("the publishing thread stopped unexpectedly")]
    PublisherGone,
    #[error(transparent)]
    Describe(#[from] crate::describe::DescribeError),
}

/// Who the agent is and how it talks to the mesh.
#[derive(Debug, Clone)]
pub struct AgentOptions {
    /// The mesh every key is scoped by: site (default `lab`) and domain
    /// (default none).
    pub mesh: Mesh,
    /// Node name: the health key and liveliness tokens.
    pub node: String,
    /// Host name announced in the liveliness tokens (co-located consumers
    /// compare it with their own to choose shared memory).
    pub host: String,
    /// How often health is published.
    pub health_period: Duration,
    /// Zenoh settings, or `None` to publish on shared memory only.
    pub zenoh: Option<ZenohSettings>,
    /// Also publish raw samples on iceoryx2 shared memory.
    pub iceoryx2: bool,
    /// Publish raw samples on Zenoh (health and truth always go there).
    /// Off keeps raw samples on this host's shared memory only.
    pub raw_on_zenoh: bool,
    /// How actuator samples are grouped into messages. Default
    /// [`Batching::Sample`].
    pub batching: Batching,
    /// The config's `[[device]]` tables: what it says about its devices'
    /// geometry and place in a chain (wins over the simulator's scenario).
    pub device_tables: Vec<crate::describe::DeviceProfile>,
}

/// How an agent groups its joints' actuator samples into messages (finger
/// samples always go one by one).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Batching {
    /// One ActuatorSample per `raw/<device>/<sensor>` (the default).
    #[default]
    Sample,
    /// One ActuatorCycle per joint and bus cycle on `raw/<device>/cycle`
    /// (see [`cycles`] for when a cycle goes out).
    Joint,
    /// One BusCycle per bus cycle, every joint's cycle in it, on
    /// `bus/<node>` (see [`bus`]).
    Bus,
}

impl Batching {
    /// Whether each joint's samples of a bus cycle are gathered (`joint`
    /// and `bus`).
    pub fn gathers_joint_cycles(self) -> bool {
        self != Batching::Sample
    }
}

impl AgentOptions {
    /// Options with the documented defaults for a node name.
    pub fn new(node: &str) -> Self {
        Self {
            mesh: Mesh::default(),
            node: node.to_owned(),
            host: softmesh_transport::local_host(),
            health_period: Duration::from_secs(1),
            zenoh: Some(ZenohSettings::default()),
            iceoryx2: true,
            raw_on_zenoh: true,
            batching: Batching::Sample,
            device_tables: Vec::new(),
        }
    }
}

type Spawner = Box<dyn FnOnce(mpsc::Sender<AgentEvent>) -> tokio::task::JoinHandle<()> + Send>;

/// The sources an agent runs.
#[derive(Default)]
pub struct SourceSet {
    spawners: Vec<Spawner>,
    infos: Vec<SourceInfo>,
    /// What the simulated robots' scenarios say about their devices.
    profiles: Vec<crate::describe::DeviceProfile>,
}

impl SourceSet {
    /// Adds a source.
    pub fn add<S: Source + 'static>(&mut self, source: S) {
        self.infos.push(source.info());
        self.spawners
            .push(Box::new(move |tx| tokio::spawn(drive_source(source, tx))));
    }

    /// Adds a simulated robot, with what its scenario says about its
    /// devices (geometry, chain).
    pub fn add_sim(&mut self, robot: crate::sim_source::SimSource) {
        self.profiles
            .extend(crate::describe::scenario_profiles(robot.scenario()));
        self.add(robot);
    }

    /// Every device of the sources, described (see [`crate::describe`]).
    pub fn describe(
        &self,
        tables: &[crate::describe::DeviceProfile],
        node: &str,
        now_ns: u64,
    ) -> Result<Vec<softmesh_schema::DeviceDescription>, crate::describe::DescribeError> {
        crate::describe::describe_devices(&self.infos, &self.profiles, tables, node, now_ns)
    }

    /// What the sources are.
    pub fn infos(&self) -> &[SourceInfo] {
        &self.infos
    }

    /// Every `(device, sensor)` actuator stream of the sources.
    fn actuator_streams(&self) -> impl Iterator<Item = (String, String)> + '_ {
        self.infos
            .iter()
            .flat_map(|i| i.actuator_streams.iter().cloned())
    }

    /// Every `(device, sensor)` finger stream of the sources.
    fn finger_streams(&self) -> impl Iterator<Item = (String, String)> + '_ {
        self.infos
            .iter()
            .flat_map(|i| i.finger_streams.iter().cloned())
    }

    fn devices(&self) -> BTreeSet<String> {
        self.infos
            .iter()
            .flat_map(|i| i.streams().map(|(d, _)| d.clone()))
            .collect()
    }
}

enum AgentEvent {
    /// What one `next_events` call of a source returned: handed over as one
    /// message so the publishing thread wakes once per batch.
    Source(Vec<SourceEvent>),
    Ended(String),
    Failed(String, SourceError),
    /// Time to publish health.
    HealthTick,
}

async fn drive_source<S: Source>(mut source: S, tx: mpsc::Sender<AgentEvent>) {
    let name = source.info().name;
    let mut batch = Vec::new();
    loop {
        let more = source.next_events(&mut batch).await;
        if !batch.is_empty()
            && tx
                .send(AgentEvent::Source(std::mem::take(&mut batch)))
                .await
                .is_err()
        {
            return;
        }
        let outcome = match more {
            Ok(true) => continue,
            Ok(false) => AgentEvent::Ended(name),
            Err(e) => AgentEvent::Failed(name, e),
        };
        let _ = tx.send(outcome).await;
        return;
    }
}

/// What an agent did, for its final log line and for tests.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AgentSummary {
    /// Raw samples published (each entry of a cycle counts as one).
    pub samples: u64,
    /// Joint cycles published (batching `joint` or `bus`), alone or in a BusCycle.
    pub cycles: u64,
    /// BusCycles published (batching `bus`).
    pub bus_cycles: u64,
    /// Truth messages published.
    pub truth: u64,
    /// Skipped bad input, by kind.
    pub faults: Vec<(FaultKind, u64)>,
    /// Health messages published.
    pub health_reports: u64,
}

/// Runs an agent until every source has ended, one fails, or `shutdown`
/// completes. Must be called on a multi-threaded tokio runtime.
pub async fn run_agent(
    options: AgentOptions,
    sources: SourceSet,
    shutdown: impl Future<Output = ()> + Send,
) -> Result<AgentSummary, AgentError> {
    let zenoh = match &options.zenoh {
        Some(settings) => Some(ZenohTransport::open(settings)?),
        None => None,
    };
    let shm = if options.iceoryx2 { open_shm() } else { None };
    let mut output = MeshOutput::new(options.mesh.clone(), zenoh, shm);
    // Raw samples kept off Zenoh for shared memory that cannot open would
    // go nowhere: they go on Zenoh instead.
    let shm_lost = options.iceoryx2 && output.shm().is_none();
    if shm_lost && !options.raw_on_zenoh {
        warn!("raw samples were to go over iceoryx2 only: publishing them on Zenoh instead");
    }
    let raw_fanout = Fanout {
        zenoh: options.raw_on_zenoh || shm_lost,
        shm: options.iceoryx2,
    };
    let shm_keys = declare_publishers(&mut output, &options, &sources, raw_fanout)?;
    // Announced once its publishers exist: a fusion process routing a
    // device over iceoryx2 on the token then finds this agent's publisher
    // on each key, so a second mesh's publisher beside it is seen at once
    // (before, the token came first and for up to 0.7 s a second mesh's
    // publisher could pass for this agent's).
    let descriptions = sources.describe(&options.device_tables, &options.node, now_ns())?;
    let served = describe::serve_descriptions(&output, &options.mesh, &descriptions)?;
    let tokens = declare_liveliness(&output, &options, &descriptions)?;
    // Another mesh already on this host with the same names is seen now;
    // one started later, at a health tick.
    let mut other_mesh = output
        .shm()
        .map(|_| OtherMeshWatch::new(shm_keys.into_iter().map(|key| (key, 0)).collect()));
    if let (Some(watch), Some(shm)) = (&mut other_mesh, output.shm()) {
        watch.check(shm, &options.mesh.to_string());
    }
    for info in sources.infos() {
        info!(source = %info.name, streams = info.streams().count(), "source ready");
    }
    // Let Zenoh exchange declarations with the peers just connected, so a
    // replay that starts at once loses nothing to subscribers not yet known.
    if output.zenoh().is_some() {
        tokio::time::sleep(ZENOH_SETTLE).await;
    }
    let batching = Batchers {
        other_mesh,
        joints: options
            .batching
            .gathers_joint_cycles()
            .then(|| CycleBatcher::new(sources.actuator_streams())),
        bus: options
            .batching
            .eq(&Batching::Bus)
            .then(|| keys::bus_cycle(&options.mesh, keys::to_segment(&options.node)))
            .transpose()?
            .map(|key| (key, BusBatcher::new())),
    };
    let (tx, rx) = mpsc::channel::<AgentEvent>(1024);
    let source_count = sources.spawners.len();
    let mut tasks: Vec<_> = sources
        .spawners
        .into_iter()
        .map(|s| s(tx.clone()))
        .collect();
    let period = options.health_period;
    tasks.push(tokio::spawn(async move {
        let mut tick = tokio::time::interval(period);
        tick.tick().await;
        loop {
            tick.tick().await;
            if tx.send(AgentEvent::HealthTick).await.is_err() {
                return;
            }
        }
    }));
    let node = options.node.clone();
    let publisher = std::thread::Builder::new()
        .name("softmesh-publish".into())
        .spawn(move || publish_loop(output, raw_fanout, &node, rx, source_count, batching))
        .map_err(|_| AgentError::PublisherGone)?;
    let join = tokio::task::spawn_blocking(move || publisher.join());
    tokio::pin!(join);
    let result = tokio::select! {
        joined = &mut join => joined,
        () = shutdown => {
            info!("shutting down");
            for task in &tasks { task.abort(); }
            join.await
        }
    };
    for task in &tasks {
        task.abort();
    }
    drop(tokens);
    drop(served);
    match result {
        Ok(Ok(outcome)) => outcome,
        _ => Err(AgentError::PublisherGone),
    }
}

/// The shared-memory transport, or none (with a warning) when it cannot
/// be opened: the agent then publishes on Zenoh alone.
fn open_shm() -> Option<IceoryxTransport> {
    match IceoryxTransport::open(ShmLimits::default()) {
        Ok(shm) => Some(shm),
        Err(e) => {
            warn!(error = %e, "iceoryx2 unavailable: publishing on Zenoh only");
            None
        }
    }
}

/// Declares the publishers of every key the configured devices will
/// publish on before the first sample, so no sample waits for a
/// declaration: per-sensor keys (or the joints' cycle keys, or the bus
/// key, as batching says), each finger's sample key (fingers are never
/// batched) and the health key. Returns the keys published on shared
/// memory.
fn declare_publishers(
    output: &mut MeshOutput,
    options: &AgentOptions,
    sources: &SourceSet,
    raw: Fanout,
) -> Result<Vec<softmesh_schema::KeyExpr>, AgentError> {
    let started = Instant::now();
    let mesh = &options.mesh;
    let mut keys_wanted = Vec::new();
    if options.batching == Batching::Bus {
        let node = keys::to_segment(&options.node);
        keys_wanted.push((keys::bus_cycle(mesh, node)?, MessageKind::BusCycle, raw));
    } else if options.batching == Batching::Joint {
        for device in sources.devices() {
            keys_wanted.push((
                keys::raw_cycle(mesh, &device)?,
                MessageKind::ActuatorCycle,
                raw,
            ));
        }
    } else {
        for (device, sensor) in sources.actuator_streams() {
            let key = keys::raw(mesh, &device, &sensor)?;
            keys_wanted.push((key, MessageKind::ActuatorSample, raw));
        }
    }
    for (device, sensor) in sources.finger_streams() {
        let key = keys::raw(mesh, &device, &sensor)?;
        keys_wanted.push((key, MessageKind::ResistanceSample, raw));
    }
    let health = keys::health(mesh, keys::to_segment(&options.node))?;
    keys_wanted.push((health, MessageKind::Health, Fanout::ZENOH));
    let ready = keys_wanted
        .iter()
        .filter(|(key, kind, fanout)| output.declare(key, *kind, *fanout))
        .count();
    info!(keys = keys_wanted.len(), ready, took = ?started.elapsed(), "publishers declared");
    Ok(keys_wanted
        .into_iter()
        .filter(|(_, _, fanout)| fanout.shm)
        .map(|(key, _, _)| key)
        .collect())
}

/// One presence token per device, naming its description's tag
/// (`alive/<host>/<node>/<device>/<tag>`), held until the agent stops;
/// none without Zenoh.
fn declare_liveliness(
    output: &MeshOutput,
    options: &AgentOptions,
    descriptions: &[softmesh_schema::DeviceDescription],
) -> Result<Vec<ZenohToken>, AgentError> {
    let Some(zenoh) = output.zenoh() else {
        return Ok(Vec::new());
    };
    let mut tokens = Vec::new();
    for description in descriptions {
        let key = keys::alive_described(
            &options.mesh,
            &options.host,
            &options.node,
            &description.device,
            description.tag(),
        )?;
        tokens.push(zenoh.announce(&key)?);
    }
    Ok(tokens)
}

/// Wait after opening Zenoh before the sources start.
const ZENOH_SETTLE: Duration = Duration::from_millis(500);

/// Faults logged in full before the log is thinned to one in a hundred.
const FAULT_LOG_BURST: u64 = 20;

/// The agent's batchers: per joint (and then, optionally, per bus on the
/// agent's `bus/<node>` key).
struct Batchers {
    /// This agent's shared-memory keys, watched for a second mesh.
    other_mesh: Option<OtherMeshWatch>,
    joints: Option<CycleBatcher>,
    bus: Option<(softmesh_schema::KeyExpr, BusBatcher)>,
}

/// What the publishing thread holds besides the output.
struct Publishing {
    raw: Fanout,
    tracker: HealthTracker,
    summary: AgentSummary,
    batcher: Option<CycleBatcher>,
    ready: Vec<ReadyCycle>,
    bus: Option<(softmesh_schema::KeyExpr, BusBatcher)>,
    bus_ready: Vec<softmesh_schema::BusCycle>,
    other_mesh: Option<OtherMeshWatch>,
}

impl Publishing {
    /// Publishes the cycles held longer than the limit.
    fn flush_expired(&mut self, output: &mut MeshOutput) -> Result<(), AgentError> {
        let now = Instant::now();
        if let Some(batcher) = &mut self.batcher {
            batcher.flush_expired(now, &mut self.ready);
        }
        self.publish_ready(output)?;
        if let Some((_, bus)) = &mut self.bus {
            bus.flush_expired(now, &mut self.bus_ready);
        }
        self.publish_bus_ready(output)
    }

    /// Publishes the cycles made ready so far: alone, or handed to the bus
    /// batcher (whose completed bus cycles are published).
    fn publish_ready(&mut self, output: &mut MeshOutput) -> Result<(), AgentError> {
        if self.ready.is_empty() {
            return Ok(());
        }
        let Some((_, bus)) = &mut self.bus else {
            return cycles::publish_cycles(
                output,
                self.raw,
                &mut self.tracker,
                &mut self.summary,
                &mut self.ready,
            );
        };
        let now = Instant::now();
        for cycle in self.ready.drain(..) {
            bus.push(cycle, now, &mut self.bus_ready);
        }
        self.publish_bus_ready(output)
    }

    /// Publishes every joint cycle and bus cycle still held.
    fn flush_all(&mut self, output: &mut MeshOutput) -> Result<(), AgentError> {
        if let Some(batcher) = &mut self.batcher {
            batcher.flush_all(&mut self.ready);
        }
        self.publish_ready(output)?;
        if let Some((_, bus)) = &mut self.bus {
            bus.flush(&mut self.bus_ready);
        }
        self.publish_bus_ready(output)
    }

    fn publish_bus_ready(&mut self, output: &mut MeshOutput) -> Result<(), AgentError> {
        let Some((key, _)) = &self.bus else {
            return Ok(());
        };
        for bus in self.bus_ready.drain(..) {
            bus::publish_bus_cycle(
                output,
                (key, self.raw),
                &mut self.tracker,
                &mut self.summary,
                &bus,
            );
        }
        Ok(())
    }
}

fn publish_loop(
    mut output: MeshOutput,
    raw: Fanout,
    node: &str,
    mut rx: mpsc::Receiver<AgentEvent>,
    mut sources_left: usize,
    batching: Batchers,
) -> Result<AgentSummary, AgentError> {
    let mut state = Publishing {
        raw,
        tracker: HealthTracker::new(node, now_ns()),
        summary: AgentSummary::default(),
        batcher: batching.joints,
        ready: Vec::new(),
        bus: batching.bus,
        bus_ready: Vec::new(),
        other_mesh: batching.other_mesh,
    };
    let health_key = keys::health(output.mesh(), keys::to_segment(node))?;
    let mut outcome = Ok(());
    while sources_left > 0 {
        let Some(event) = rx.blocking_recv() else {
            break;
        };
        state.flush_expired(&mut output)?;
        match event {
            AgentEvent::Source(events) => {
                for event in events {
                    handle_event(&mut output, &mut state, event)?;
                }
                state.publish_ready(&mut output)?;
            }
            AgentEvent::Ended(name) => {
                info!(source = %name, "source ended");
                sources_left -= 1;
            }
            AgentEvent::Failed(name, source) => {
                error!(source = %name, error = %source, "source failed");
                outcome = Err(AgentError::Source { name, source });
                break;
            }
            AgentEvent::HealthTick => {
                if let (Some(watch), Some(shm)) = (&mut state.other_mesh, output.shm()) {
                    watch.check(shm, &output.mesh().to_string());
                    state.tracker.record_other_mesh(watch.keys_seen());
                }
                state.tracker.record_mesh(output.stats());
                let report = state.tracker.snapshot(now_ns());
                publish_health(&mut output, &health_key, &report, &mut state.summary);
            }
        }
    }
    state.flush_all(&mut output)?;
    let Publishing {
        mut tracker,
        mut summary,
        ..
    } = state;
    publish_health(
        &mut output,
        &health_key,
        &tracker.snapshot(now_ns()),
        &mut summary,
    );
    summary.faults = FaultKind::ALL
        .iter()
        .map(|&k| (k, tracker.faults(k)))
        .filter(|&(_, n)| n > 0)
        .collect();
    info!(samples = summary.samples, cycles = summary.cycles, bus_cycles = summary.bus_cycles, truth = summary.truth, faults = ?summary.faults, "agent stopped");
    outcome.map(|()| summary)
}

/// Publishes a health report; one that cannot be sent is logged, never
/// the end of the agent.
fn publish_health(
    output: &mut MeshOutput,
    key: &softmesh_schema::KeyExpr,
    report: &softmesh_schema::Health,
    summary: &mut AgentSummary,
) {
    match output.publish(key, report, Fanout::ZENOH) {
        Ok(()) => summary.health_reports += 1,
        Err(e) => warn!(%key, error = %e, "health not published"),
    }
}

fn handle_event(
    output: &mut MeshOutput,
    state: &mut Publishing,
    event: SourceEvent,
) -> Result<(), AgentError> {
    let Publishing {
        raw,
        tracker,
        summary,
        batcher,
        ready,
        ..
    } = state;
    let raw = *raw;
    match event {
        SourceEvent::Actuator {
            device,
            sensor,
            sample,
        } => match batcher {
            Some(batcher) if sample.validate().is_ok() => {
                keys::validate_segment("device", &device)?;
                keys::validate_sensor(&sensor)?;
                batcher.push(&device, &sensor, sample, Instant::now(), ready);
            }
            _ => {
                let key = keys::raw(output.mesh(), &device, &sensor)?;
                let stream = Stream::new(&device, &sensor, sample.stamp.sequence);
                publish_sample(output, raw, tracker, summary, &key, &sample, stream);
            }
        },
        SourceEvent::Resistance {
            device,
            sensor,
            sample,
        } => {
            let key = keys::raw(output.mesh(), &device, &sensor)?;
            let stream = Stream::new(&device, &sensor, sample.stamp.sequence);
            publish_sample(output, raw, tracker, summary, &key, &sample, stream);
        }
        SourceEvent::Truth(truth) => {
            let key = keys::truth(output.mesh(), &truth.device, truth.message.kind().as_str())?;
            let published = match &truth.message {
                TruthMessage::Pose(m) => output.publish(&key, m, Fanout::ZENOH),
                TruthMessage::Wrench(m) => output.publish(&key, m, Fanout::ZENOH),
                TruthMessage::Shape(m) => output.publish(&key, m, Fanout::ZENOH),
                TruthMessage::Contact(m) => output.publish(&key, m, Fanout::ZENOH),
                TruthMessage::Grasp(m) => output.publish(&key, m, Fanout::ZENOH),
                TruthMessage::Chain(m) => output.publish(&key, m, Fanout::ZENOH),
            };
            match published {
                Ok(()) => summary.truth += 1,
                Err(e) => warn!(%key, error = %e, "truth not published"),
            }
        }
        SourceEvent::Fault(fault) => {
            tracker.record_fault(&fault);
            log_fault(&fault, tracker.faults(fault.kind));
        }
        SourceEvent::Bus(event) => {
            warn!(?event, "CAN bus event");
            tracker.record_bus(&event);
        }
    }
    Ok(())
}

/// The stream a sample is published on, and its sequence.
struct Stream<'a> {
    device: &'a str,
    sensor: &'a str,
    sequence: u64,
}

impl<'a> Stream<'a> {
    fn new(device: &'a str, sensor: &'a str, sequence: u64) -> Self {
        Self {
            device,
            sensor,
            sequence,
        }
    }
}

fn publish_sample<M: softmesh_schema::codec::WireMessage>(
    output: &mut MeshOutput,
    fanout: Fanout,
    tracker: &mut HealthTracker,
    summary: &mut AgentSummary,
    key: &softmesh_schema::KeyExpr,
    sample: &M,
    on: Stream<'_>,
) {
    let stream = format!("{}/{}", on.device, on.sensor);
    match output.publish(key, sample, fanout) {
        Ok(()) => {
            tracker.record_sample(&stream);
            summary.samples += 1;
        }
        Err(e) => {
            tracker.record_unpublished(&stream);
            warn!(%key, error = %e, "sample not published");
        }
    }
    tracker.record_sequence(&stream, on.sequence);
}

fn log_fault(fault: &Fault, count: u64) {
    if count <= FAULT_LOG_BURST || count.is_multiple_of(100) {
        let line = fault.line.map(|l| format!(" line {l}")).unwrap_or_default();
        warn!(
            stream = %fault.stream,
            origin = %fault.origin_names().join(","),
            kind = fault.kind.as_str(),
            count,
            "skipped bad input{line}: {}",
            fault.detail
        );
    }
}
