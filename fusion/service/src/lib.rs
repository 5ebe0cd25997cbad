//! The `softmesh-fusion` process: subscribes to raw samples (iceoryx2 for
//! co-located agents, Zenoh for the rest), hands them to the sans-I/O
//! [`softmesh_fusion::FusionNode`] (which parses, decodes, checks and fuses),
//! publishes what it hands out on Zenoh and iceoryx2, answers state queries
//! through it and reports its health.

mod agents;
mod calibration;
pub mod cli;
pub mod config;
mod discovery;
mod health;
mod ingest;
mod ingest_queue;
mod queryable;
mod ros2;
mod ros2_config;
mod routing;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{RecvTimeoutError, TryRecvError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use softmesh_fusion::discovery::plan_devices;
use softmesh_fusion::encoded::{EncodedBatch, EncodedEntry};
use softmesh_fusion::engine::{DeviceSet, EngineError, FusionEngine};
use softmesh_fusion::node::{Answerable, Arrival, FusionNode};
use softmesh_schema::{codec, keys, Mesh};
use softmesh_transport::shm::{IceoryxTransport, ShmLimits, SpinBackoff};
use softmesh_transport::{
    local_host, now_ns, Discovery, Fanout, MeshOutput, TransportError, ZenohTransport,
};
use tracing::{debug, info, warn};

pub use config::{IngestWait, RawServiceConfig, ServiceConfig};
pub use ingest::Route;

use calibration::{declare_calibration_queryable, CalibrationInbox};
use discovery::DeviceWatch;
use health::{AgentHealthInbox, ServiceHealth};
use ingest::{DeviceStreams, Inbound, IngestRouter};
use ingest_queue::{ingest_queue, IngestReceiver};
use queryable::declare_state_queryable;
use ros2::Ros2Output;

/// Why the process stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error(transparent)]
    Engine(#[from] EngineError),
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

/// How often the ingest routes are re-decided from liveliness.
const RECONCILE_PERIOD: Duration = Duration::from_secs(1);
/// How often the shared-memory keys taken are looked at for a second mesh.
const OTHER_MESH_PERIOD: Duration = Duration::from_millis(100);

/// Runs until `shutdown` is set.
pub fn run(
    config: ServiceConfig,
    shutdown: Arc<AtomicBool>,
) -> Result<ServiceSummary, ServiceError> {
    let mesh = config.engine.mesh.clone();
    let host = local_host();
    let zenoh = ZenohTransport::open(&config.zenoh)?;
    let shm = Some(Arc::new(IceoryxTransport::open(ShmLimits::default())?));
    let mut engine = FusionEngine::new(config.engine.clone(), config.calibration.clone())?;
    engine.set_classifier(config.classifier.clone());
    let mut fusion_node = FusionNode::new(engine)?;
    describe_calibration(&mut fusion_node, config.calibration_text.as_deref());
    let node = Arc::new(Mutex::new(fusion_node));
    let mut served = Served::declare(&zenoh, &mesh, &host, &config.node, &node)?;
    let mut calibration_inbox = CalibrationInbox::open(&zenoh, &mesh, &config.node)?;
    let mut agent_health = AgentHealthInbox::open(&zenoh, &mesh)?;
    let outputs = lock(&node).answerable().to_vec();
    let mut ros2 = match &config.ros2 {
        Some(ros2) => Some(Ros2Output::open(&zenoh, ros2, &outputs)?),
        None => None,
    };
    let configured = lock(&node).engine().devices();
    let mut described = if config.discovery.enabled {
        info!(extras = ?config.discovery.extras, drop_after = ?config.discovery.drop_after,
            "fusing the devices the agents describe");
        Some(DeviceWatch::start(
            zenoh.clone(),
            &mesh,
            config.discovery.drop_after,
        )?)
    } else {
        None
    };
    let (tx, rx) = ingest_queue(config.ingest_queue);
    let me = routing::Identity {
        host: host.clone(),
        node: config.node.clone(),
    };
    let mut router = IngestRouter::new(
        &mesh,
        me,
        (config.ingest, config.ingest_wait),
        zenoh.clone(),
        shm.clone(),
        input_streams(&configured),
        tx,
    )?;
    router.reconcile()?;
    apply_routes(&mut lock(&node), &router);
    let shm_output = if config.publish_iceoryx2 {
        IceoryxTransport::open(ShmLimits::default()).ok()
    } else {
        None
    };
    let mut output = MeshOutput::new(mesh.clone(), Some(zenoh.clone()), shm_output);
    let health_key = keys::health(&mesh, &config.node)?;
    let mut health = ServiceHealth::new(&config.node, now_ns());
    let mut summary = ServiceSummary::default();
    // The encoded outputs of one batch of payloads, published together.
    let mut fused = EncodedBatch::new();
    let (mut next_health, mut next_reconcile) = (
        Instant::now() + config.health_period,
        Instant::now() + RECONCILE_PERIOD,
    );
    let mut next_census = Instant::now() + OTHER_MESH_PERIOD;
    info!(node = %config.node, %mesh, host = %host, ingest_wait = ?config.ingest_wait, "fusion running");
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
        calibration_inbox.deliver(&node);
        agent_health.deliver(&node);
        if let Some(descriptions) = described.as_mut().and_then(DeviceWatch::changed) {
            let changed = apply_discovery(&node, &mut router, &configured, &descriptions, &config);
            if changed {
                apply_routes(&mut lock(&node), &router);
                match Served::declare(&zenoh, &mesh, &host, &config.node, &node) {
                    Ok(now) => served = now,
                    Err(e) => warn!(error = %e, "fused outputs of the new devices not served"),
                }
            }
        }
        {
            let mut node = lock(&node);
            for inbound in inbox.drain(..) {
                summary.received += 1;
                let envelope = &inbound.envelope;
                let arrival = Arrival {
                    key: &envelope.key,
                    payload: &envelope.payload,
                    received_ns: envelope.received_ns,
                    via: inbound.route,
                };
                if let Err(reason) = node.handle_payload(arrival) {
                    summary.undecodable += 1;
                    debug!(key = %envelope.key, %reason, "undecodable payload");
                }
            }
            node.handle_timeout(now_ns());
            let refused = node.drain_encoded(&mut fused);
            if refused > 0 {
                health.unpublished += refused as u64;
                warn!(refused, "fused outputs the codec refused: not published");
            }
        }
        for (entry, bytes) in fused.iter() {
            let device = &*entry.device;
            match publish(&mut output, entry, bytes, config.publish_iceoryx2) {
                Ok(()) => summary.published += 1,
                Err(e) => {
                    health.unpublished += 1;
                    warn!(%device, error = %e, "fused output not published");
                }
            }
            if let Some(ros2) = &mut ros2 {
                // ROS 2 takes its own messages, made from the decoded one.
                let sent = codec::decode_any(bytes)
                    .map_err(|e| e.to_string())
                    .and_then(|message| ros2.publish(device, &message).map_err(|e| e.to_string()));
                if let Err(e) = sent {
                    health.unpublished += 1;
                    warn!(%device, error = %e, "fused output not published on ROS 2");
                }
            }
        }
        fused.clear();
        let now = Instant::now();
        if now >= next_health {
            health.ingest_full = router.overflow();
            health.ingest_full_streams = router.overflow_by_stream();
            health.routes = router.routes();
            health.route_fallbacks = router.route_fallbacks();
            health.other_mesh_devices = router.other_mesh_devices();
            if let Some(shm) = &shm {
                health.shm = shm.stats();
            }
            health.shm_overflow = router.shm_overflow();
            if let Some(watch) = &described {
                health.discovered = watch.discovered();
                health.descriptions_refused = watch.refused();
            }
            let (stats, counts) = {
                let node = lock(&node);
                (node.engine().stats(), node.counts().clone())
            };
            let report = health.snapshot(&stats, &counts, now_ns());
            if let Err(e) = output.publish(&health_key, &report, Fanout::ZENOH) {
                warn!(error = %e, "health not published");
            }
            next_health = now + config.health_period;
        }
        if now >= next_census {
            // A second mesh appearing on a device's shared memory: moved
            // to Zenoh at once, not at the next reconcile.
            if router.watch_other_mesh() {
                next_reconcile = now;
            }
            next_census = now + OTHER_MESH_PERIOD;
        }
        let decided = if now >= next_reconcile {
            next_reconcile = now + RECONCILE_PERIOD;
            Some(router.reconcile())
        } else if router.agents_may_have_changed() {
            Some(router.follow_agents())
        } else {
            None
        };
        if let Some(result) = decided {
            if let Err(e) = result {
                warn!(error = %e, "could not update ingest routes");
            }
            apply_routes(&mut lock(&node), &router);
        }
    }
    router.stop();
    drop(served);
    info!(
        received = summary.received,
        published = summary.published,
        undecodable = summary.undecodable,
        "fusion stopped"
    );
    Ok(summary)
}

/// Gives the node's calibration the text it was read from, so the
/// calibration queryable serves the file (a calibration computed by a
/// program, as the demo's, is served by its id alone).
fn describe_calibration(node: &mut FusionNode, text: Option<&str>) {
    let Some(text) = text else {
        return;
    };
    match softmesh_fusion::calibration_version::VersionedCalibration::from_toml(text) {
        Ok(versioned) => {
            if !node.describe_calibration(versioned) {
                debug!("the calibration in force is not the file's: served by its id alone");
            }
        }
        Err(e) => warn!(error = %e, "calibration text not served"),
    }
}

/// Tells the node which transport each device is taken from now (either,
/// while it switches: the engine drops the copy that comes twice).
fn apply_routes(node: &mut FusionNode, router: &IngestRouter) {
    for (device, route) in router.routes() {
        let via = (!router.switching(&device)).then_some(route);
        node.set_route(&device, via);
    }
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
fn wait_for_inbound(rx: &IngestReceiver, inbox: &mut Vec<Inbound>) -> Result<(), Disconnected> {
    match rx.recv_timeout(IDLE_WAIT) {
        Ok(inbound) => inbox.push(inbound),
        Err(RecvTimeoutError::Timeout) => return Ok(()),
        Err(RecvTimeoutError::Disconnected) => return Err(Disconnected),
    }
    rx.drain_into(inbox, INBOX_BURST);
    Ok(())
}

/// Polls the iceoryx2 subscriptions and the ingest channel without
/// sleeping until either has samples (or [`IDLE_WAIT`] passes); yields the
/// core now and then so co-located processes still run.
fn spin_for_inbound(
    router: &mut IngestRouter,
    rx: &IngestReceiver,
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

fn lock(node: &Mutex<FusionNode>) -> std::sync::MutexGuard<'_, FusionNode> {
    match node.lock() {
        Ok(guard) => guard,
        Err(poisoned) => poisoned.into_inner(),
    }
}

fn publish(
    output: &mut MeshOutput,
    entry: &EncodedEntry,
    bytes: &[u8],
    shm: bool,
) -> Result<(), softmesh_transport::MeshError> {
    let fanout = Fanout { zenoh: true, shm };
    output.publish_encoded(&entry.key, entry.kind, bytes, fanout)
}

/// The raw streams the engine wants, per device (joints also take their
/// actuators' samples batched on `raw/<device>/cycle`).
fn input_streams(devices: &DeviceSet) -> Vec<DeviceStreams> {
    let joints = devices.joints.iter().map(|j| DeviceStreams {
        device: j.device.clone(),
        sensors: j.actuators.clone(),
        cycles: true,
    });
    let grippers = devices.grippers.iter().map(|g| DeviceStreams {
        device: g.device.clone(),
        sensors: g.fingers.to_vec(),
        cycles: false,
    });
    joints.chain(grippers).collect()
}

/// Plans the devices from the configured ones and the described ones and
/// puts the plan in force (engine and ingest); whether the devices
/// changed. A plan that cannot be put in force is logged and the devices
/// in force stay.
fn apply_discovery(
    node: &Mutex<FusionNode>,
    router: &mut IngestRouter,
    configured: &DeviceSet,
    descriptions: &[softmesh_schema::DeviceDescription],
    config: &ServiceConfig,
) -> bool {
    let mut node = lock(node);
    let plan = plan_devices(
        configured,
        descriptions,
        config.discovery.extras,
        node.engine().calibration(),
    );
    for refusal in &plan.refused {
        warn!(device = %refusal.device, reason = %refusal.reason, "described device not fused");
    }
    if plan.devices == node.engine().devices() {
        return false;
    }
    if let Err(e) = node.set_devices(plan.devices.clone()) {
        warn!(error = %e, "the devices described cannot be fused together: devices unchanged");
        return false;
    }
    if let Err(e) = router.set_devices(input_streams(&plan.devices)) {
        warn!(error = %e, "could not subscribe to the devices described");
    }
    let names = |list: Vec<&str>| list.join(" ");
    info!(
        joints = names(plan.devices.joints.iter().map(|j| j.device.as_str()).collect()),
        grippers = names(plan.devices.grippers.iter().map(|g| g.device.as_str()).collect()),
        chains = %plan.devices.chains.iter().map(|c| format!("{}({})", c.device, c.joints.join(","))).collect::<Vec<_>>().join(" "),
        "fusing"
    );
    true
}

/// What the process serves for its devices: the state and calibration
/// queryables and one presence token per output device. Declared again
/// when the devices change.
struct Served {
    _state: <ZenohTransport as softmesh_transport::Query>::Server,
    _calibration: <ZenohTransport as softmesh_transport::Query>::Server,
    _tokens: Vec<<ZenohTransport as Discovery>::Token>,
}

impl Served {
    fn declare(
        zenoh: &ZenohTransport,
        mesh: &Mesh,
        host: &str,
        me: &str,
        node: &Arc<Mutex<FusionNode>>,
    ) -> Result<Self, ServiceError> {
        let outputs = lock(node).answerable().to_vec();
        let state = declare_state_queryable(zenoh, mesh, node.clone(), &outputs)?;
        let devices: Vec<String> = outputs
            .iter()
            .map(|o| o.device.clone())
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect();
        let calibration = declare_calibration_queryable(zenoh, mesh, node.clone(), &devices)?;
        let tokens = declare_tokens(zenoh, mesh, host, me, &outputs)?;
        Ok(Self {
            _state: state,
            _calibration: calibration,
            _tokens: tokens,
        })
    }
}

/// One presence token per device this process fuses, held while it runs
/// (the ingest router knows them as its own, never as an agent's).
fn declare_tokens(
    zenoh: &ZenohTransport,
    mesh: &Mesh,
    host: &str,
    node: &str,
    outputs: &[Answerable],
) -> Result<Vec<<ZenohTransport as Discovery>::Token>, ServiceError> {
    let devices: std::collections::BTreeSet<&str> =
        outputs.iter().map(|o| o.device.as_str()).collect();
    devices
        .into_iter()
        .map(|device| {
            let key = keys::alive(mesh, host, node, device)?;
            Ok(zenoh.announce(&key)?)
        })
        .collect()
}
