//! The `softmesh-fusion` process: subscribes to raw samples (iceoryx2 for
//! co-located agents, Zenoh for the rest), runs the sans-I/O
//! [`softmesh_fusion::engine::FusionEngine`], publishes the fused keys on
//! Zenoh and iceoryx2, answers state queries and reports its health.

mod agents;
pub mod cli;
pub mod config;
mod health;
mod ingest;
mod queryable;
mod routing;

use std::borrow::Cow;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, RecvTimeoutError, TryRecvError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use softmesh_fusion::clock::SourceClock;
use softmesh_fusion::engine::{EngineError, FusionEngine};
use softmesh_fusion::output::FusedOutput;
use softmesh_schema::codec::{self, MessageKind};
use softmesh_schema::keys::{self, ParsedKey};
use softmesh_schema::{
    ActuatorCycle, ActuatorSample, BusCycle, DeviceCycle, FusedKind, KeyExpr, ResistanceSample,
    SchemaError,
};
use softmesh_transport::shm::{IceoryxTransport, ShmLimits, SpinBackoff};
use softmesh_transport::{local_host, now_ns, Fanout, MeshOutput, TransportError, ZenohTransport};
use tracing::{debug, info, warn};
use zenoh::Wait;

pub use config::{IngestWait, RawServiceConfig, ServiceConfig};
pub use ingest::Route;

use health::ServiceHealth;
use ingest::{DeviceStreams, Inbound, IngestRouter};
use queryable::{declare_state_queryable, into_any, Answerable};

/// Why the process stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error(transparent)]
    Engine(#[from] EngineError),
    #[error("zenoh: {0}")]
    Zenoh(String),
    #[error("invalid key: {0}")]
    Key(#[from] softmesh_schema::SchemaError),
}

/// What the process did.
#[derive(Debug, Clone, Default)]
pub struct ServiceSummary {
    pub received: u64,
    pub published: u64,
    pub undecodable: u64,
}

/// How often the engine's staleness sweep runs (its cost grows with the
/// number of devices; fused outputs are handed out after every batch).
const SWEEP_PERIOD_NS: u64 = 1_000_000;

/// How often the ingest routes are re-decided from liveliness.
const RECONCILE_PERIOD: Duration = Duration::from_secs(1);

/// Runs until `shutdown` is set.
pub fn run(
    config: ServiceConfig,
    shutdown: Arc<AtomicBool>,
) -> Result<ServiceSummary, ServiceError> {
    let site = config.engine.site.clone();
    let host = local_host();
    let zenoh = ZenohTransport::open(&config.zenoh)?;
    let shm = Some(Arc::new(IceoryxTransport::open(ShmLimits::default())?));
    let mut engine = FusionEngine::new(config.engine.clone(), config.calibration.clone())?;
    engine.set_classifier(config.classifier.clone());
    let engine = Arc::new(Mutex::new(engine));
    let outputs = answerable_outputs(&config)?;
    let clock_offset = Arc::new(std::sync::atomic::AtomicI64::new(0));
    let _queryable = declare_state_queryable(
        zenoh.session(),
        &site,
        engine.clone(),
        outputs.clone(),
        clock_offset.clone(),
    )
    .map_err(|e| ServiceError::Zenoh(e.to_string()))?;
    let _tokens = declare_tokens(&zenoh, &site, &host, &config.node, &outputs)?;
    let (tx, rx) = sync_channel::<Inbound>(64 * 1024);
    let me = routing::Identity {
        host: host.clone(),
        node: config.node.clone(),
    };
    let mut router = IngestRouter::new(
        &site,
        me,
        (config.ingest, config.ingest_wait),
        zenoh.clone(),
        shm.clone(),
        input_streams(&config),
        tx,
    )?;
    router.reconcile()?;
    let shm_output = if config.publish_iceoryx2 {
        IceoryxTransport::open(ShmLimits::default()).ok()
    } else {
        None
    };
    let mut output = MeshOutput::new(&site, Some(zenoh.clone()), shm_output);
    let health_key = keys::health(&site, &config.node)?;
    let mut health = ServiceHealth::new(&config.node, now_ns());
    let mut summary = ServiceSummary::default();
    let mut fused = Vec::new();
    let fused_keys = FusedKeys::new(&site, &outputs);
    let mut clock = SourceClock::default();
    let mut next_sweep_ns = 0;
    let (mut next_health, mut next_reconcile) = (
        Instant::now() + config.health_period,
        Instant::now() + RECONCILE_PERIOD,
    );
    info!(node = %config.node, %site, host = %host, ingest_wait = ?config.ingest_wait, "fusion running");
    if router.spins() {
        info!(
            "ingest_wait = spin: the fusion loop busy-polls shared memory and keeps one core busy"
        );
    }
    let mut inbox = Vec::new();
    while !shutdown.load(Ordering::Relaxed) {
        let received = if router.spins() {
            spin_for_inbound(&mut router, &rx, &mut inbox)
        } else {
            wait_for_inbound(&rx, &mut inbox)
        };
        if received.is_err() {
            break;
        }
        {
            let mut engine = lock(&engine);
            for inbound in inbox.drain(..) {
                summary.received += 1;
                *health.received.entry(inbound.route).or_default() += 1;
                let takes = |device: &str, route| router.takes(device, route);
                if let Err(reason) = ingest(&mut engine, &mut clock, &inbound, takes) {
                    health.undecodable += 1;
                    summary.undecodable += 1;
                    debug!(key = %inbound.envelope.key, %reason, "undecodable payload");
                }
            }
            let now = now_ns();
            if now >= next_sweep_ns {
                engine.poll(clock.source_now(now), &mut fused);
                next_sweep_ns = now + SWEEP_PERIOD_NS;
            } else {
                engine.take_outputs(&mut fused);
            }
            if let Some(offset) = clock.offset_ns() {
                clock_offset.store(
                    offset.clamp(i64::MIN.into(), i64::MAX.into()) as i64,
                    Ordering::Relaxed,
                );
            }
        }
        for out in fused.drain(..) {
            match publish(&mut output, &fused_keys, out, config.publish_iceoryx2) {
                Ok(()) => summary.published += 1,
                Err(e) => {
                    health.unpublished += 1;
                    warn!(error = %e, "fused output not published");
                }
            }
        }
        let now = Instant::now();
        if now >= next_health {
            health.ingest_full = router.overflow();
            health.routes = router.routes();
            health.route_fallbacks = router.route_fallbacks();
            let stats = lock(&engine).stats();
            let report = health.snapshot(&stats, now_ns());
            if let Err(e) = output.publish(&health_key, &report, Fanout::ZENOH) {
                warn!(error = %e, "health not published");
            }
            next_health = now + config.health_period;
        }
        if now >= next_reconcile {
            if let Err(e) = router.reconcile() {
                warn!(error = %e, "could not update ingest routes");
            }
            next_reconcile = now + RECONCILE_PERIOD;
        }
    }
    router.stop();
    info!(
        received = summary.received,
        published = summary.published,
        undecodable = summary.undecodable,
        "fusion stopped"
    );
    Ok(summary)
}

/// Longest a fusion-loop wait lasts, so sweeps, health and route updates
/// keep their pace when nothing arrives.
const IDLE_WAIT: Duration = Duration::from_millis(5);
/// Most queued samples taken per loop turn.
const INBOX_BURST: usize = 4096;

/// The ingest channel closed: every sender is gone.
struct Disconnected;

/// Sleeps until the ingest channel has samples (or [`IDLE_WAIT`] passes),
/// then takes what is queued.
fn wait_for_inbound(rx: &Receiver<Inbound>, inbox: &mut Vec<Inbound>) -> Result<(), Disconnected> {
    match rx.recv_timeout(IDLE_WAIT) {
        Ok(inbound) => inbox.push(inbound),
        Err(RecvTimeoutError::Timeout) => return Ok(()),
        Err(RecvTimeoutError::Disconnected) => return Err(Disconnected),
    }
    inbox.extend(rx.try_iter().take(INBOX_BURST));
    Ok(())
}

/// Polls the iceoryx2 subscriptions and the ingest channel without
/// sleeping until either has samples (or [`IDLE_WAIT`] passes); yields the
/// core now and then so co-located processes still run.
fn spin_for_inbound(
    router: &mut IngestRouter,
    rx: &Receiver<Inbound>,
    inbox: &mut Vec<Inbound>,
) -> Result<(), Disconnected> {
    let start = Instant::now();
    let mut backoff = SpinBackoff::default();
    loop {
        router.poll_shm(inbox);
        while inbox.len() < INBOX_BURST {
            match rx.try_recv() {
                Ok(inbound) => inbox.push(inbound),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => return Err(Disconnected),
            }
        }
        if !inbox.is_empty() || start.elapsed() >= IDLE_WAIT {
            return Ok(());
        }
        backoff.idle();
    }
}

fn lock(engine: &Mutex<FusionEngine>) -> std::sync::MutexGuard<'_, FusionEngine> {
    match engine.lock() {
        Ok(guard) => guard,
        Err(poisoned) => poisoned.into_inner(),
    }
}

/// Decodes one raw payload by its key and hands it to the engine: an
/// ActuatorSample or ResistanceSample on `raw/<device>/<sensor>`, or an
/// ActuatorCycle on `raw/<device>/cycle`, whose every entry is ingested as
/// the sample of `<device>/<entry.sensor>` (the clock observes each
/// entry's stamp), or a BusCycle on `bus/<node>`, whose every device cycle
/// is ingested like an ActuatorCycle when `takes(device, route)` (the
/// device is routed over the transport it came on; others are skipped).
/// Anything else is undecodable.
fn ingest(
    engine: &mut FusionEngine,
    clock: &mut SourceClock,
    inbound: &Inbound,
    takes: impl Fn(&str, Route) -> bool,
) -> Result<(), String> {
    let envelope = &inbound.envelope;
    let key = KeyExpr::parse(&envelope.key).map_err(|e| e.to_string())?;
    let kind = codec::peek_kind(&envelope.payload).map_err(|e| e.to_string())?;
    match (key, kind) {
        (ParsedKey::Raw { device, sensor, .. }, MessageKind::ActuatorSample) => {
            let sample: ActuatorSample =
                codec::decode(&envelope.payload).map_err(|e| e.to_string())?;
            clock.observe(envelope.received_ns, sample.stamp.timestamp_ns);
            engine.ingest_actuator(&device, &sensor, &sample);
        }
        (ParsedKey::Raw { device, sensor, .. }, MessageKind::ResistanceSample) => {
            let sample: ResistanceSample =
                codec::decode(&envelope.payload).map_err(|e| e.to_string())?;
            clock.observe(envelope.received_ns, sample.stamp.timestamp_ns);
            engine.ingest_resistance(&device, &sensor, &sample);
        }
        (ParsedKey::RawCycle { device, .. }, MessageKind::ActuatorCycle) => {
            let cycle: ActuatorCycle =
                codec::decode(&envelope.payload).map_err(|e| e.to_string())?;
            ingest_cycle(engine, clock, envelope.received_ns, &device, &cycle);
        }
        (ParsedKey::BusCycle { .. }, MessageKind::BusCycle) => {
            let bus: BusCycle = codec::decode(&envelope.payload).map_err(|e| e.to_string())?;
            for DeviceCycle { device, cycle } in &bus.devices {
                if takes(device, inbound.route) {
                    ingest_cycle(engine, clock, envelope.received_ns, device, cycle);
                }
            }
        }
        (ParsedKey::RawCycle { .. }, other) => {
            return Err(format!("{other:?} on a cycle key, expected ActuatorCycle"))
        }
        (ParsedKey::BusCycle { .. }, other) => {
            return Err(format!("{other:?} on a bus key, expected BusCycle"))
        }
        (ParsedKey::Raw { .. }, other) => return Err(format!("{other:?} is not a raw sample")),
        (other, _) => return Err(format!("not a raw key: {other:?}")),
    }
    Ok(())
}

/// Ingests every entry of `device`'s cycle as the sample of
/// `<device>/<entry.sensor>`, the clock observing each entry's stamp.
fn ingest_cycle(
    engine: &mut FusionEngine,
    clock: &mut SourceClock,
    received_ns: u64,
    device: &str,
    cycle: &ActuatorCycle,
) {
    for entry in &cycle.samples {
        clock.observe(received_ns, entry.sample.stamp.timestamp_ns);
        engine.ingest_actuator(device, &entry.sensor, &entry.sample);
    }
}

fn publish(
    output: &mut MeshOutput,
    keys: &FusedKeys,
    out: FusedOutput,
    shm: bool,
) -> Result<(), String> {
    let FusedOutput { device, message } = out;
    let key = keys
        .key(&device, message.kind())
        .map_err(|e| format!("{device}: {e}"))?;
    let fanout = Fanout { zenoh: true, shm };
    output
        .publish_any(&key, &into_any(message), fanout)
        .map_err(|e| format!("{device}: {e}"))
}

/// The keys of the configured outputs ([`answerable_outputs`]) by device
/// and kind: publishing one allocates no key.
struct FusedKeys {
    site: String,
    by_device: HashMap<String, [Option<KeyExpr>; FusedKind::ALL.len()]>,
}

impl FusedKeys {
    fn new(site: &str, outputs: &[Answerable]) -> Self {
        let mut by_device: HashMap<String, [Option<KeyExpr>; FusedKind::ALL.len()]> =
            HashMap::new();
        for output in outputs {
            by_device.entry(output.device.clone()).or_default()[output.kind.index()] =
                Some(output.key.clone());
        }
        Self {
            site: site.to_owned(),
            by_device,
        }
    }

    /// The key of (device, kind): the one built up front, or built now for
    /// an output no config entry names.
    fn key(&self, device: &str, kind: FusedKind) -> Result<Cow<'_, KeyExpr>, SchemaError> {
        match self
            .by_device
            .get(device)
            .and_then(|slots| slots[kind.index()].as_ref())
        {
            Some(key) => Ok(Cow::Borrowed(key)),
            None => keys::fused(&self.site, device, kind).map(Cow::Owned),
        }
    }
}

/// Every (device, kind) the configured devices produce.
fn answerable_outputs(config: &ServiceConfig) -> Result<Vec<Answerable>, ServiceError> {
    let site = &config.engine.site;
    let mut list = Vec::new();
    let mut add = |device: &str, kind: FusedKind| -> Result<(), ServiceError> {
        list.push(Answerable {
            device: device.to_owned(),
            kind,
            key: keys::fused(site, device, kind)?,
        });
        Ok(())
    };
    for joint in &config.engine.joints {
        add(&joint.device, FusedKind::Pose)?;
        add(&joint.device, FusedKind::Wrench)?;
    }
    for gripper in &config.engine.grippers {
        add(&gripper.device, FusedKind::Grasp)?;
        for finger in 0..gripper.fingers.len() {
            let device = gripper.finger_device(finger);
            add(&device, FusedKind::Shape)?;
            add(&device, FusedKind::Contact)?;
        }
    }
    for chain in &config.engine.chains {
        add(&chain.device, FusedKind::Chain)?;
    }
    Ok(list)
}

/// The raw streams the engine wants, per device (joints also take their
/// actuators' samples batched on `raw/<device>/cycle`).
fn input_streams(config: &ServiceConfig) -> Vec<DeviceStreams> {
    let joints = config.engine.joints.iter().map(|j| DeviceStreams {
        device: j.device.clone(),
        sensors: j.actuators.clone(),
        cycles: true,
    });
    let grippers = config.engine.grippers.iter().map(|g| DeviceStreams {
        device: g.device.clone(),
        sensors: g.fingers.to_vec(),
        cycles: false,
    });
    joints.chain(grippers).collect()
}

fn declare_tokens(
    zenoh: &ZenohTransport,
    site: &str,
    host: &str,
    node: &str,
    outputs: &[Answerable],
) -> Result<Vec<zenoh::liveliness::LivelinessToken>, ServiceError> {
    let devices: std::collections::BTreeSet<&str> =
        outputs.iter().map(|o| o.device.as_str()).collect();
    devices
        .into_iter()
        .map(|device| {
            let key = keys::alive(site, host, node, device)?;
            zenoh
                .session()
                .liveliness()
                .declare_token(key.as_str().to_owned())
                .wait()
                .map_err(|e| ServiceError::Zenoh(e.to_string()))
        })
        .collect()
}

#[cfg(test)]
#[path = "ingest_tests.rs"]
mod ingest_tests;
