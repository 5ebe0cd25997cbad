//! Where raw samples come from: one subscription per configured device,
//! over iceoryx2 when the device's agent runs on this host (its liveliness
//! token names this host) and Zenoh otherwise, re-decided as agents come
//! and go (the tokens are kept by a liveliness subscriber, so re-deciding
//! never waits on the network). Every iceoryx2 subscription runs on its
//! own thread (or, with `ingest_wait = "spin"`, is polled by the fusion
//! loop itself); Zenoh
//! subscriptions (one for the whole site while every device is on Zenoh,
//! else one per Zenoh device) forward from Zenoh's receiving thread. All go
//! into one bounded channel (Zenoh samples that find it full are dropped
//! and counted); the engine drops a sample that arrives twice. A joint's
//! subscriptions include its `raw/<device>/cycle` key, where agents that
//! batch per joint publish one ActuatorCycle per bus cycle.
//!
//! Agents that batch per bus (`batch_bus = true`) publish one BusCycle per bus
//! cycle on `bus/<node>`, holding several devices. Its route is chosen per
//! agent: iceoryx2 from every co-located agent (known from its liveliness
//! tokens) serving a device routed over iceoryx2, and one Zenoh
//! subscription to the site's `bus/*` while any device is routed over
//! Zenoh. The engine takes a device's cycle out of a BusCycle only when it
//! came on that device's route ([`IngestRouter::takes`]), so a co-located
//! agent's Zenoh copy is not ingested twice.

use std::collections::{BTreeMap, BTreeSet, HashSet};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{SyncSender, TrySendError};
use std::sync::{Arc, RwLock};
use std::time::Duration;

use softmesh_schema::{keys, Mesh};
use softmesh_transport::shm::{IceoryxTransport, OtherMeshWatch};
use softmesh_transport::zenoh_bus::ZenohCallbackSubscriber;
use softmesh_transport::{Envelope, Subscriber, Transport, TransportError, ZenohTransport};
use tracing::{info, warn};

use crate::agents::AgentDirectory;
use crate::config::{IngestTransport, IngestWait};
use crate::routing::{co_located_devices, device_route, shm_bus_nodes, Identity};

/// The transport a sample came in on (the fusion library's [`Via`]).
///
/// [`Via`]: softmesh_fusion::node::Via
pub use softmesh_fusion::node::Via as Route;

/// One received raw payload and its route.
pub struct Inbound {
    pub envelope: Envelope,
    pub route: Route,
}

/// The raw streams of one device.
#[derive(Debug, Clone)]
pub struct DeviceStreams {
    pub device: String,
    pub sensors: Vec<String>,
    /// Whether the device's actuator samples may also come batched as
    /// ActuatorCycles on `raw/<device>/cycle` (joints; an agent with
    /// `batch_cycles` on publishes nothing else for them).
    pub cycles: bool,
}

struct ActiveRoute {
    /// The route samples are taken from.
    route: Route,
    /// The route the plan wanted (differs after a fallback to Zenoh).
    wanted: Route,
    /// Stops the route's iceoryx2 threads (or polled subscriptions).
    stop: Arc<AtomicBool>,
}

/// An iceoryx2 subscription the fusion loop polls (`ingest_wait = "spin"`).
struct Polled {
    subscriber: softmesh_transport::shm::IceoryxSubscriber,
    stop: Arc<AtomicBool>,
    /// The last poll failed: logged once, not on every turn of the spin.
    failing: bool,
}

/// Most samples taken from one polled subscription per [`IngestRouter::poll_shm`].
const POLL_BURST: usize = 256;

/// The subscriptions of the fusion process.
pub struct IngestRouter {
    /// The site's agents (not watched with `ingest = "zenoh"`).
    agents: Option<AgentDirectory>,
    /// iceoryx2 subscriptions to co-located agents' `bus/<node>` keys.
    bus_nodes: BTreeMap<String, Arc<AtomicBool>>,
    /// The Zenoh subscription to `bus/*` while any device is on Zenoh.
    zenoh_bus: Option<ZenohCallbackSubscriber>,
    /// The mesh whose keys are subscribed.
    mesh: Mesh,
    /// This process on the site: its own tokens are not agents.
    me: Identity,
    mode: IngestTransport,
    wait: IngestWait,
    /// The iceoryx2 subscriptions polled by the caller (spin mode only).
    polled: Vec<Polled>,
    zenoh: ZenohTransport,
    shm: Option<Arc<IceoryxTransport>>,
    devices: Vec<DeviceStreams>,
    active: BTreeMap<String, ActiveRoute>,
    /// Routes a device just left, still delivering until the next
    /// reconcile, so that nothing published during a switch is lost (the
    /// engine drops what comes twice as a duplicate).
    retiring: BTreeMap<String, ActiveRoute>,
    tx: SyncSender<Inbound>,
    /// Zenoh samples dropped because the ingest queue was full.
    overflow: Arc<AtomicU64>,
    /// Devices that fell back to Zenoh (iceoryx2 subscription failed).
    route_fallbacks: u64,
    /// Devices whose samples are taken from Zenoh.
    zenoh_devices: Arc<RwLock<HashSet<String>>>,
    /// How the Zenoh subscriptions are laid out now.
    zenoh_layout: ZenohLayout,
    /// Watches the iceoryx2 routes' keys for a second mesh on the same names.
    other_mesh: OtherMeshWatch,
    /// Devices a second mesh was seen publishing on the iceoryx2 keys of:
    /// taken over Zenoh from then on, so its samples are never fused.
    other_mesh_devices: BTreeSet<String>,
}

/// The Zenoh subscriptions of the devices routed over Zenoh.
enum ZenohLayout {
    None,
    /// Every device is on Zenoh: one subscription to the site's raw keys
    /// (Zenoh's key matching per sample then does not grow with devices).
    SiteWide {
        _subscription: ZenohCallbackSubscriber,
    },
    /// Some devices are on iceoryx2: one subscription per Zenoh device, so
    /// their co-located agents' Zenoh copies are not sent to this process.
    PerDevice(BTreeMap<String, ZenohCallbackSubscriber>),
}

const POLL: Duration = Duration::from_millis(100);

impl IngestRouter {
    pub fn new(
        mesh: &Mesh,
        me: Identity,
        (mode, wait): (IngestTransport, IngestWait),
        zenoh: ZenohTransport,
        shm: Option<Arc<IceoryxTransport>>,
        devices: Vec<DeviceStreams>,
        tx: SyncSender<Inbound>,
    ) -> Result<Self, TransportError> {
        let agents = match mode {
            IngestTransport::Zenoh => None,
            _ => Some(AgentDirectory::watch(&zenoh, mesh)?),
        };
        Ok(Self {
            agents,
            bus_nodes: BTreeMap::new(),
            zenoh_bus: None,
            mesh: mesh.clone(),
            me,
            mode,
            wait,
            polled: Vec::new(),
            zenoh,
            shm,
            devices,
            active: BTreeMap::new(),
            retiring: BTreeMap::new(),
            tx,
            overflow: Arc::new(AtomicU64::new(0)),
            route_fallbacks: 0,
            zenoh_devices: Arc::new(RwLock::new(HashSet::new())),
            zenoh_layout: ZenohLayout::None,
            other_mesh: OtherMeshWatch::new(Vec::new()),
            other_mesh_devices: BTreeSet::new(),
        })
    }

    /// Zenoh samples dropped so far because the ingest queue was full.
    pub fn overflow(&self) -> u64 {
        self.overflow.load(Ordering::Relaxed)
    }

    /// The liveliness tokens of the site's agents, as last heard (empty
    /// with `ingest = "zenoh"`, which needs none).
    fn agent_tokens(&self) -> Vec<keys::AliveToken> {
        self.agents
            .as_ref()
            .map_or_else(Vec::new, AgentDirectory::tokens)
    }

    /// Makes every device's subscription match where its agent is now
    /// ([`crate::routing`] decides). A device whose iceoryx2 subscription
    /// cannot be made falls back to Zenoh with a warning and a count
    /// ([`IngestRouter::route_fallbacks`]) and stays there until the plan
    /// changes: a failing transport never stops the process or loses the
    /// device.
    pub fn reconcile(&mut self) -> Result<(), TransportError> {
        let tokens = self.agent_tokens();
        let local = co_located_devices(&tokens, &self.me);
        self.retire_old_routes();
        self.find_other_mesh(&local);
        for streams in self.devices.clone() {
            let wanted = if self.other_mesh_devices.contains(&streams.device) {
                Route::Zenoh
            } else {
                device_route(self.mode, self.shm.is_some(), &streams.device, &local)
            };
            if self.active.get(&streams.device).map(|a| a.wanted) == Some(wanted) {
                continue;
            }
            if let Some(old) = self.active.remove(&streams.device) {
                // Kept delivering until the next reconcile: the new route
                // is subscribed before the old one stops.
                self.retiring.insert(streams.device.clone(), old);
            }
            let stop = Arc::new(AtomicBool::new(false));
            let route = match self.subscribe(&streams, wanted, &stop) {
                Ok(()) => wanted,
                Err(e) if wanted == Route::Iceoryx2 => {
                    self.route_fallbacks += 1;
                    warn!(device = %streams.device, error = %e,
                        "iceoryx2 subscription failed: ingesting over Zenoh instead");
                    stop.store(true, Ordering::Relaxed);
                    self.subscribe(&streams, Route::Zenoh, &stop)?;
                    Route::Zenoh
                }
                Err(e) => return Err(e),
            };
            info!(device = %streams.device, route = route.as_str(), "ingesting");
            self.active.insert(
                streams.device.clone(),
                ActiveRoute {
                    route,
                    wanted,
                    stop,
                },
            );
        }
        self.lay_out_zenoh()?;
        self.lay_out_bus(&tokens)
    }

    /// Looks for a second mesh on the devices taken over iceoryx2 now;
    /// true when it found one on a device not known before: call
    /// [`IngestRouter::reconcile`] then to take it over Zenoh. Cheap (a
    /// read of each key's shared memory), so it can run often.
    pub fn watch_other_mesh(&mut self) -> bool {
        let before = self.other_mesh_devices.len();
        let taken: BTreeSet<String> = self
            .devices
            .iter()
            .filter(|d| self.takes(&d.device, Route::Iceoryx2))
            .map(|d| d.device.clone())
            .collect();
        self.find_other_mesh_on(&taken);
        self.other_mesh_devices.len() > before
    }

    /// Looks for a second mesh on the keys of the devices the plan takes
    /// over iceoryx2 (`local`: those with a co-located agent): within this
    /// mesh one agent publishes each, so a second live publisher is
    /// another mesh with the same site and domain on this host. Its
    /// devices go over Zenoh from this decision on (warned once, counted in
    /// [`IngestRouter::other_mesh_devices`]).
    fn find_other_mesh(&mut self, local: &BTreeSet<String>) {
        let planned: BTreeSet<String> = self
            .devices
            .iter()
            .filter(|d| {
                device_route(self.mode, self.shm.is_some(), &d.device, local) == Route::Iceoryx2
            })
            .map(|d| d.device.clone())
            .collect();
        self.find_other_mesh_on(&planned);
    }

    fn find_other_mesh_on(&mut self, devices: &BTreeSet<String>) {
        let Some(shm) = self.shm.clone() else {
            return;
        };
        let keys: Vec<(softmesh_schema::KeyExpr, usize)> = self
            .devices
            .iter()
            .filter(|d| devices.contains(&d.device) && !self.other_mesh_devices.contains(&d.device))
            .flat_map(|d| {
                let cycle = d
                    .cycles
                    .then(|| keys::raw_cycle(&self.mesh, &d.device).ok())
                    .flatten();
                d.sensors
                    .iter()
                    .filter_map(|sensor| keys::raw(&self.mesh, &d.device, sensor).ok())
                    .chain(cycle)
            })
            .map(|key| (key, 1))
            .collect();
        let mesh = self.mesh.to_string();
        for key in self.other_mesh.check_keys(&shm, &mesh, &keys) {
            if let Ok(parsed) = softmesh_schema::KeyExpr::parse(key.as_str()) {
                let device = match parsed {
                    softmesh_schema::ParsedKey::Raw { device, .. }
                    | softmesh_schema::ParsedKey::RawCycle { device, .. } => device,
                    _ => continue,
                };
                if self.other_mesh_devices.insert(device.clone()) {
                    warn!(%device, "a second mesh shares this device's iceoryx2 keys: ingesting it over Zenoh");
                }
            }
        }
    }

    /// Devices whose iceoryx2 keys a second mesh was seen publishing on
    /// (they are taken over Zenoh).
    pub fn other_mesh_devices(&self) -> u64 {
        self.other_mesh_devices.len() as u64
    }

    /// Stops the routes devices left at the last reconcile.
    fn retire_old_routes(&mut self) {
        for (device, old) in std::mem::take(&mut self.retiring) {
            old.stop.store(true, Ordering::Relaxed);
            let still_zenoh = self
                .active
                .get(&device)
                .is_some_and(|a| a.route == Route::Zenoh);
            if old.route == Route::Zenoh && !still_zenoh {
                write(&self.zenoh_devices).remove(&device);
            }
        }
    }

    /// Whether `device` is switching routes: both deliver until the next
    /// reconcile.
    pub fn switching(&self, device: &str) -> bool {
        self.retiring.contains_key(device)
    }

    /// Devices that fell back to Zenoh because their iceoryx2 subscription
    /// failed, so far.
    pub fn route_fallbacks(&self) -> u64 {
        self.route_fallbacks
    }

    /// Each configured device and the route it is ingested from now.
    pub fn routes(&self) -> Vec<(String, Route)> {
        self.active
            .iter()
            .map(|(device, a)| (device.clone(), a.route))
            .collect()
    }

    /// Whether a device's samples that came on `route` are ingested: the
    /// device is configured and `route` is the one chosen for it.
    pub fn takes(&self, device: &str, route: Route) -> bool {
        self.active.get(device).is_some_and(|a| a.route == route)
    }

    /// Makes the BusCycle subscriptions match the routes: iceoryx2 from
    /// each agent serving a device routed over iceoryx2, Zenoh `bus/*`
    /// while any device is routed over Zenoh.
    fn lay_out_bus(&mut self, tokens: &[keys::AliveToken]) -> Result<(), TransportError> {
        let batching = self.devices.iter().any(|d| d.cycles);
        let on_zenoh = batching && self.active.values().any(|a| a.route == Route::Zenoh);
        if !on_zenoh {
            self.zenoh_bus = None;
        } else if self.zenoh_bus.is_none() {
            let (tx, overflow) = (self.tx.clone(), self.overflow.clone());
            let key = key_of(keys::bus_all(&self.mesh))?;
            self.zenoh_bus = Some(self.zenoh.subscribe_with(&key, move |envelope| {
                enqueue_zenoh(&tx, &overflow, envelope)
            })?);
        }
        let wanted: BTreeSet<String> = shm_bus_nodes(tokens, &self.me, |device| {
            self.takes(device, Route::Iceoryx2)
                && self.devices.iter().any(|d| d.device == device && d.cycles)
        });
        self.bus_nodes.retain(|node, stop| {
            let keep = wanted.contains(node);
            if !keep {
                stop.store(true, Ordering::Relaxed);
            }
            keep
        });
        let Some(shm) = self.shm.clone() else {
            return Ok(());
        };
        for node in wanted {
            if self.bus_nodes.contains_key(&node) {
                continue;
            }
            let key = key_of(keys::bus_cycle(&self.mesh, &node))?;
            let stop = Arc::new(AtomicBool::new(false));
            if let Err(e) = self.subscribe_shm(&shm, &key, &stop) {
                // Counted like a device's fallback; tried again next reconcile.
                self.route_fallbacks += 1;
                warn!(%node, error = %e, "iceoryx2 bus-cycle subscription failed");
                continue;
            }
            info!(%node, "ingesting bus cycles over iceoryx2");
            self.bus_nodes.insert(node, stop);
        }
        Ok(())
    }

    /// One iceoryx2 subscription on `key`: a forwarding thread, or polled
    /// by the fusion loop (`ingest_wait = "spin"`).
    fn subscribe_shm(
        &mut self,
        shm: &IceoryxTransport,
        key: &softmesh_schema::KeyExpr,
        stop: &Arc<AtomicBool>,
    ) -> Result<(), TransportError> {
        match self.wait {
            IngestWait::Event => forward(shm.subscriber(key)?, Route::Iceoryx2, stop, &self.tx),
            // No listener: the agent's notify skips this process.
            IngestWait::Spin => self.polled.push(Polled {
                subscriber: shm.polling_subscriber(key)?,
                stop: stop.clone(),
                failing: false,
            }),
        }
        Ok(())
    }

    /// Makes the Zenoh subscriptions match the devices routed over Zenoh.
    fn lay_out_zenoh(&mut self) -> Result<(), TransportError> {
        let wanted: BTreeSet<String> = read(&self.zenoh_devices).iter().cloned().collect();
        if wanted.is_empty() {
            self.zenoh_layout = ZenohLayout::None;
            return Ok(());
        }
        if wanted.len() == self.devices.len() {
            if !matches!(self.zenoh_layout, ZenohLayout::SiteWide { .. }) {
                let key = key_of(keys::raw_all(&self.mesh))?;
                self.zenoh_layout = ZenohLayout::SiteWide {
                    _subscription: self.zenoh_forwarder(&key)?,
                };
            }
            return Ok(());
        }
        let mut per_device = match std::mem::replace(&mut self.zenoh_layout, ZenohLayout::None) {
            ZenohLayout::PerDevice(map) => map,
            _ => BTreeMap::new(),
        };
        per_device.retain(|device, _| wanted.contains(device));
        for device in wanted {
            if let std::collections::btree_map::Entry::Vacant(slot) = per_device.entry(device) {
                let key = key_of(keys::raw_device_all(&self.mesh, slot.key()))?;
                slot.insert(self.zenoh_forwarder(&key)?);
            }
        }
        self.zenoh_layout = ZenohLayout::PerDevice(per_device);
        Ok(())
    }

    /// Subscribes to one device's raw keys: a thread per iceoryx2 service,
    /// or a place among the Zenoh devices ([`IngestRouter::lay_out_zenoh`]).
    fn subscribe(
        &mut self,
        streams: &DeviceStreams,
        route: Route,
        stop: &Arc<AtomicBool>,
    ) -> Result<(), TransportError> {
        match (route, self.shm.clone()) {
            (Route::Iceoryx2, Some(shm)) => {
                let mut keys = streams
                    .sensors
                    .iter()
                    .map(|sensor| key_of(keys::raw(&self.mesh, &streams.device, sensor)))
                    .collect::<Result<Vec<_>, _>>()?;
                // iceoryx2 services are exact keys: the cycle key is one
                // more. (Zenoh's `raw/**` below already covers it.)
                if streams.cycles {
                    keys.push(key_of(keys::raw_cycle(&self.mesh, &streams.device))?);
                }
                for key in keys {
                    self.subscribe_shm(&shm, &key, stop)?;
                }
            }
            _ => {
                write(&self.zenoh_devices).insert(streams.device.clone());
            }
        }
        Ok(())
    }

    /// A Zenoh subscription on `key` forwarding the samples of the devices
    /// routed over Zenoh, from Zenoh's receiving thread and never blocking
    /// it: a full queue drops the sample and counts it.
    fn zenoh_forwarder(
        &self,
        key: &softmesh_schema::KeyExpr,
    ) -> Result<ZenohCallbackSubscriber, TransportError> {
        let prefix = format!(
            "{}/",
            key_of(keys::raw_all(&self.mesh))?
                .as_str()
                .trim_end_matches("/**")
        );
        let (tx, overflow, devices) = (
            self.tx.clone(),
            self.overflow.clone(),
            self.zenoh_devices.clone(),
        );
        self.zenoh.subscribe_with(key, move |envelope| {
            let device = envelope
                .key
                .strip_prefix(&prefix)
                .and_then(|rest| rest.split('/').next());
            if device.is_some_and(|d| read(&devices).contains(d)) {
                enqueue_zenoh(&tx, &overflow, envelope);
            }
        })
    }

    /// Whether the caller polls the iceoryx2 subscriptions ([`Self::poll_shm`]).
    pub fn spins(&self) -> bool {
        self.wait == IngestWait::Spin
    }

    /// Appends what the polled iceoryx2 subscriptions hold (spin mode; at
    /// most [`POLL_BURST`] each) to `out`, dropping stopped ones. A receive
    /// error is logged when it starts and the subscription kept.
    pub fn poll_shm(&mut self, out: &mut Vec<Inbound>) {
        self.polled.retain(|p| !p.stop.load(Ordering::Relaxed));
        for polled in &mut self.polled {
            for _ in 0..POLL_BURST {
                match polled.subscriber.try_recv() {
                    Ok(Some(envelope)) => {
                        polled.failing = false;
                        out.push(Inbound {
                            envelope,
                            route: Route::Iceoryx2,
                        });
                    }
                    Ok(None) => {
                        polled.failing = false;
                        break;
                    }
                    Err(e) => {
                        if !polled.failing {
                            warn!(error = %e, "subscriber failed; retrying");
                        }
                        polled.failing = true;
                        break;
                    }
                }
            }
        }
    }

    /// Stops every subscription thread.
    pub fn stop(&mut self) {
        self.polled.clear();
        for retiring in self.retiring.values() {
            retiring.stop.store(true, Ordering::Relaxed);
        }
        for active in self.active.values() {
            active.stop.store(true, Ordering::Relaxed);
        }
        self.active.clear();
        for stop in self.bus_nodes.values() {
            stop.store(true, Ordering::Relaxed);
        }
        self.bus_nodes.clear();
        self.zenoh_bus = None;
        self.zenoh_layout = ZenohLayout::None;
        write(&self.zenoh_devices).clear();
    }
}

/// Hands a Zenoh sample to the fusion loop from Zenoh's receiving thread,
/// never blocking it: a full queue drops the sample and counts it.
fn enqueue_zenoh(tx: &SyncSender<Inbound>, overflow: &AtomicU64, envelope: Envelope) {
    let inbound = Inbound {
        envelope,
        route: Route::Zenoh,
    };
    if let Err(TrySendError::Full(_)) = tx.try_send(inbound) {
        overflow.fetch_add(1, Ordering::Relaxed);
    }
}

fn read<T>(lock: &RwLock<T>) -> std::sync::RwLockReadGuard<'_, T> {
    lock.read().unwrap_or_else(|p| p.into_inner())
}

fn write<T>(lock: &RwLock<T>) -> std::sync::RwLockWriteGuard<'_, T> {
    lock.write().unwrap_or_else(|p| p.into_inner())
}

fn key_of(
    key: Result<softmesh_schema::KeyExpr, softmesh_schema::SchemaError>,
) -> Result<softmesh_schema::KeyExpr, TransportError> {
    key.map_err(|e| TransportError::Key {
        transport: "softmesh",
        key: String::new(),
        detail: e.to_string(),
    })
}

fn forward<S: Subscriber + 'static>(
    mut subscriber: S,
    route: Route,
    stop: &Arc<AtomicBool>,
    tx: &SyncSender<Inbound>,
) {
    let (stop, tx) = (stop.clone(), tx.clone());
    std::thread::spawn(move || {
        while !stop.load(Ordering::Relaxed) {
            match subscriber.recv_timeout(POLL) {
                Ok(Some(envelope)) => {
                    if tx.send(Inbound { envelope, route }).is_err() {
                        return;
                    }
                }
                Ok(None) => {}
                Err(e) => {
                    warn!(error = %e, "subscriber failed; retrying");
                    std::thread::sleep(POLL);
                }
            }
        }
    });
}
