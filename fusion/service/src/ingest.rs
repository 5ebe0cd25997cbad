//! Where raw samples come from: one subscription per configured device,
//! over iceoryx2 when the device's agent runs on this host (its liveliness
//! token names this host) and Zenoh otherwise, re-decided as agents come
//! and go (the tokens are kept by a liveliness subscriber, so re-deciding
//! never waits on the network). Every iceoryx2 subscription is drained by
//! one thread waiting on all of them at once (an iceoryx2 WaitSet,
//! [`SubscriptionWaiter`]: each ready subscription in publication order, no
//! timeouts), or, with `ingest_wait = "spin"`, polled by the fusion loop
//! itself; Zenoh
//! subscriptions (one for the whole site while every device is on Zenoh,
//! else one per Zenoh device) forward from Zenoh's receiving thread. All go
//! into one bounded channel (Zenoh samples that find it full are dropped
//! and counted; the iceoryx2 thread waits for room, and what its
//! subscribers' buffers then overwrite is counted per stream,
//! [`IngestRouter::shm_overflow`]); the engine drops a sample that arrives
//! twice. A joint's
//! subscriptions include its `raw/<device>/cycle` key, where agents that
//! batch per joint publish one ActuatorCycle per bus cycle.
//!
//! Agents that batch per bus (`batching = "bus"`) publish one BusCycle per bus
//! cycle on `bus/<node>`, holding several devices. Its route is chosen per
//! agent: iceoryx2 from every co-located agent (known from its liveliness
//! tokens) serving a device routed over iceoryx2, and one Zenoh
//! subscription to the site's `bus/*` while any device is routed over
//! Zenoh. The engine takes a device's cycle out of a BusCycle only when it
//! came on that device's route ([`IngestRouter::takes`]), so a co-located
//! agent's Zenoh copy is not ingested twice.

use std::collections::{BTreeMap, BTreeSet, HashSet};
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::TrySendError;
use std::sync::{Arc, RwLock};

use softmesh_schema::{keys, KeyExpr, Mesh, ParsedKey};
use softmesh_transport::shm::{
    AttachmentId, IceoryxSubscriber, IceoryxTransport, OtherMeshWatch, OverflowCount,
    SubscriptionWaiter,
};
use softmesh_transport::zenoh_bus::ZenohCallbackSubscriber;
use softmesh_transport::{Envelope, Subscriber, Transport, TransportError, ZenohTransport};
use tracing::{info, warn};

use crate::agents::AgentDirectory;
use crate::config::{IngestTransport, IngestWait};
use crate::ingest_queue::IngestSender;
use crate::routing::{co_located_devices, device_route, shm_bus_nodes, Identity};

/// The transport a sample came in on (the fusion library's [`Via`]).
///
/// [`Via`]: softmesh_fusion::node::Via
pub use softmesh_fusion::node::Via as Route;

/// One received raw payload and its route.
#[derive(Debug)]
pub struct Inbound {
    pub envelope: Envelope,
    pub route: Route,
}

/// The raw streams of one device.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DeviceStreams {
    pub device: String,
    pub sensors: Vec<String>,
    /// Whether the device's actuator samples may also come batched as
    /// ActuatorCycles on `raw/<device>/cycle` (joints; an agent with
    /// `batching = "joint"` or `"bus"` publishes nothing else for them).
    pub cycles: bool,
}

struct ActiveRoute {
    /// The route samples are taken from.
    route: Route,
    /// The route the plan wanted (differs after a fallback to Zenoh).
    wanted: Route,
    /// The route's iceoryx2 subscriptions (none on Zenoh).
    shm: Vec<ShmSubscription>,
}

/// One iceoryx2 subscription of the router: who drains it, and what its
/// buffer overwrote.
struct ShmSubscription {
    drained_by: Drain,
    /// `<device>/<sensor>`, `<device>/cycle` or `bus/<node>`.
    stream: String,
    overflow: OverflowCount,
}

/// Who takes a subscription's samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Drain {
    /// The iceoryx2 waiting thread.
    Waiter(AttachmentId),
    /// The fusion loop (`ingest_wait = "spin"`), by [`Polled::id`].
    Loop(u64),
}

/// An iceoryx2 subscription the fusion loop polls (`ingest_wait = "spin"`).
struct Polled {
    id: u64,
    subscriber: IceoryxSubscriber,
    /// The last poll failed: logged once, not on every turn of the spin.
    failing: bool,
}

/// Most samples taken from one polled subscription per [`IngestRouter::poll_shm`].
const POLL_BURST: usize = 256;

/// The subscriptions of the fusion process.
pub struct IngestRouter {
    /// The site's agents (not watched with `ingest = "zenoh"`).
    agents: Option<AgentDirectory>,
    /// The directory's change count at the last route decision.
    agent_changes_seen: u64,
    /// iceoryx2 subscriptions to co-located agents' `bus/<node>` keys.
    bus_nodes: BTreeMap<String, ShmSubscription>,
    /// The Zenoh subscription to `bus/*` while any device is on Zenoh.
    zenoh_bus: Option<ZenohCallbackSubscriber>,
    /// The `bus/<node>` keys whose Zenoh copies the Zenoh bus subscription
    /// passes over: every device their agent serves is taken over
    /// iceoryx2, so a Zenoh copy would only be decoded to be dropped (and
    /// would take a place in the ingest queue).
    zenoh_bus_skipped: Arc<RwLock<HashSet<String>>>,
    /// The mesh whose keys are subscribed.
    mesh: Mesh,
    /// This process on the site: its own tokens are not agents.
    me: Identity,
    mode: IngestTransport,
    wait: IngestWait,
    /// The iceoryx2 subscriptions polled by the caller (spin mode only).
    polled: Vec<Polled>,
    next_polled: u64,
    /// The one thread draining every iceoryx2 subscription (event mode;
    /// started with the first).
    waiter: Option<SubscriptionWaiter>,
    /// Samples overwritten in the buffers of iceoryx2 subscriptions since
    /// dropped, per stream (the live ones count in their own handles).
    overflow_retired: BTreeMap<String, u64>,
    /// Set by [`IngestRouter::stop`]: the waiting thread stops waiting for
    /// room in the ingest queue.
    stopping: Arc<AtomicBool>,
    zenoh: ZenohTransport,
    shm: Option<Arc<IceoryxTransport>>,
    devices: Vec<DeviceStreams>,
    active: BTreeMap<String, ActiveRoute>,
    /// Routes a device just left, still delivering until the next
    /// reconcile, so that nothing published during a switch is lost (the
    /// engine drops what comes twice as a duplicate).
    retiring: BTreeMap<String, ActiveRoute>,
    /// The ingest queue (it counts what its drop policy dropped).
    tx: IngestSender,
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

impl IngestRouter {
    pub fn new(
        mesh: &Mesh,
        me: Identity,
        (mode, wait): (IngestTransport, IngestWait),
        zenoh: ZenohTransport,
        shm: Option<Arc<IceoryxTransport>>,
        devices: Vec<DeviceStreams>,
        tx: IngestSender,
    ) -> Result<Self, TransportError> {
        let agents = match mode {
            IngestTransport::Zenoh => None,
            _ => Some(AgentDirectory::watch(&zenoh, mesh)?),
        };
        Ok(Self {
            agent_changes_seen: 0,
            agents,
            bus_nodes: BTreeMap::new(),
            zenoh_bus: None,
            zenoh_bus_skipped: Arc::new(RwLock::new(HashSet::new())),
            mesh: mesh.clone(),
            me,
            mode,
            wait,
            polled: Vec::new(),
            next_polled: 0,
            waiter: None,
            overflow_retired: BTreeMap::new(),
            stopping: Arc::new(AtomicBool::new(false)),
            zenoh,
            shm,
            devices,
            active: BTreeMap::new(),
            retiring: BTreeMap::new(),
            tx,
            route_fallbacks: 0,
            zenoh_devices: Arc::new(RwLock::new(HashSet::new())),
            zenoh_layout: ZenohLayout::None,
            other_mesh: OtherMeshWatch::new(Vec::new()),
            other_mesh_devices: BTreeSet::new(),
        })
    }

    /// Takes the raw streams of `devices` from now on: a device no longer
    /// in them is unsubscribed, a new one (or one whose streams changed)
    /// is subscribed where its agent is ([`IngestRouter::follow_agents`]).
    pub fn set_devices(&mut self, devices: Vec<DeviceStreams>) -> Result<(), TransportError> {
        let stale: Vec<String> = self
            .devices
            .iter()
            .filter(|old| !devices.contains(old))
            .map(|old| old.device.clone())
            .collect();
        for device in stale {
            for route in [self.active.remove(&device), self.retiring.remove(&device)]
                .into_iter()
                .flatten()
            {
                route.shm.into_iter().for_each(|s| self.release(s));
            }
            write(&self.zenoh_devices).remove(&device);
            info!(%device, "no longer ingesting");
        }
        self.devices = devices;
        self.decide_routes()
    }

    /// Zenoh payloads dropped so far because the ingest queue was full
    /// (the oldest of the longest stream each time: `ingest_queue`).
    pub fn overflow(&self) -> u64 {
        self.tx.dropped()
    }

    /// Those drops by stream (`ingest_full.<stream>` in health), for the
    /// first [`crate::ingest_queue::MAX_COUNTED_STREAMS`] keys that lost any.
    pub fn overflow_by_stream(&self) -> BTreeMap<String, u64> {
        let mut streams = BTreeMap::new();
        for (key, dropped) in self.tx.dropped_by_key() {
            *streams.entry(stream_named(&key)).or_default() += dropped;
        }
        streams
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
        self.retire_old_routes();
        self.decide_routes()
    }

    /// Whether an agent appeared or vanished since the routes were last
    /// decided.
    pub fn agents_may_have_changed(&self) -> bool {
        self.agents
            .as_ref()
            .is_some_and(|a| a.changes() != self.agent_changes_seen)
    }

    /// Re-decides the routes at once (an agent appeared or vanished: a new
    /// agent's first samples then find their route), without retiring what
    /// the last switch left delivering: that waits for the periodic
    /// [`IngestRouter::reconcile`].
    pub fn follow_agents(&mut self) -> Result<(), TransportError> {
        self.decide_routes()
    }

    fn decide_routes(&mut self) -> Result<(), TransportError> {
        if let Some(agents) = &self.agents {
            self.agent_changes_seen = agents.changes();
        }
        let tokens = self.agent_tokens();
        let local = co_located_devices(&tokens, &self.me);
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
                if let Some(older) = self.retiring.insert(streams.device.clone(), old) {
                    older.shm.into_iter().for_each(|s| self.release(s));
                }
            }
            let (route, shm) = match self.subscribe(&streams, wanted) {
                Ok(shm) => (wanted, shm),
                Err(e) if wanted == Route::Iceoryx2 => {
                    self.route_fallbacks += 1;
                    warn!(device = %streams.device, error = %e,
                        "iceoryx2 subscription failed: ingesting over Zenoh instead");
                    (Route::Zenoh, self.subscribe(&streams, Route::Zenoh)?)
                }
                Err(e) => return Err(e),
            };
            info!(device = %streams.device, route = route.as_str(), "ingesting");
            self.active
                .insert(streams.device.clone(), ActiveRoute { route, wanted, shm });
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
            old.shm.into_iter().for_each(|s| self.release(s));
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

    /// Passes over the Zenoh bus cycles of the nodes in `subscribed` (taken
    /// over iceoryx2) that serve no device taken over Zenoh
    /// ([`crate::routing::zenoh_bus_copies_unneeded`]).
    fn skip_zenoh_bus_copies(
        &self,
        tokens: &[keys::AliveToken],
        subscribed: &BTreeSet<String>,
    ) -> Result<(), TransportError> {
        let zenoh_devices = read(&self.zenoh_devices);
        let unneeded = crate::routing::zenoh_bus_copies_unneeded(tokens, subscribed, |device| {
            zenoh_devices.contains(device)
        });
        drop(zenoh_devices);
        let skipped = unneeded
            .iter()
            .map(|node| {
                Ok(key_of(keys::bus_cycle(&self.mesh, node))?
                    .as_str()
                    .to_owned())
            })
            .collect::<Result<HashSet<String>, TransportError>>()?;
        *write(&self.zenoh_bus_skipped) = skipped;
        Ok(())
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
            let (tx, skipped) = (self.tx.clone(), self.zenoh_bus_skipped.clone());
            let key = key_of(keys::bus_all(&self.mesh))?;
            self.zenoh_bus = Some(self.zenoh.subscribe_with(&key, move |envelope| {
                if !read(&skipped).contains(&envelope.key) {
                    enqueue_zenoh(&tx, envelope);
                }
            })?);
        }
        let wanted: BTreeSet<String> = shm_bus_nodes(tokens, &self.me, |device| {
            self.takes(device, Route::Iceoryx2)
                && self.devices.iter().any(|d| d.device == device && d.cycles)
        });
        let gone: Vec<String> = self
            .bus_nodes
            .keys()
            .filter(|node| !wanted.contains(*node))
            .cloned()
            .collect();
        for node in gone {
            if let Some(subscription) = self.bus_nodes.remove(&node) {
                self.release(subscription);
            }
        }
        self.subscribe_bus_nodes(wanted)?;
        // Only the nodes actually taken over iceoryx2: one whose
        // subscription failed still comes over Zenoh.
        let subscribed: BTreeSet<String> = self.bus_nodes.keys().cloned().collect();
        self.skip_zenoh_bus_copies(tokens, &subscribed)
    }

    /// Subscribes over iceoryx2 to the bus cycles of `nodes` not yet
    /// subscribed; a failure is warned and counted, and tried again at the
    /// next reconcile.
    fn subscribe_bus_nodes(&mut self, nodes: BTreeSet<String>) -> Result<(), TransportError> {
        let Some(shm) = self.shm.clone() else {
            return Ok(());
        };
        for node in nodes {
            if self.bus_nodes.contains_key(&node) {
                continue;
            }
            let key = key_of(keys::bus_cycle(&self.mesh, &node))?;
            match self.subscribe_shm(&shm, &key) {
                Ok(subscription) => {
                    info!(%node, "ingesting bus cycles over iceoryx2");
                    self.bus_nodes.insert(node, subscription);
                }
                Err(e) => {
                    // Counted like a device's fallback; tried again next reconcile.
                    self.route_fallbacks += 1;
                    warn!(%node, error = %e, "iceoryx2 bus-cycle subscription failed");
                }
            }
        }
        Ok(())
    }

    /// One iceoryx2 subscription on `key`: attached to the waiting thread,
    /// or polled by the fusion loop (`ingest_wait = "spin"`).
    fn subscribe_shm(
        &mut self,
        shm: &IceoryxTransport,
        key: &KeyExpr,
    ) -> Result<ShmSubscription, TransportError> {
        let stream = stream_of(key);
        match self.wait {
            IngestWait::Event => {
                let subscriber = shm.subscriber(key)?;
                let overflow = subscriber.overflow();
                let id = self.waiter()?.attach(subscriber)?;
                Ok(ShmSubscription {
                    drained_by: Drain::Waiter(id),
                    stream,
                    overflow,
                })
            }
            // No listener: the agent's notify skips this process.
            IngestWait::Spin => {
                let subscriber = shm.polling_subscriber(key)?;
                let overflow = subscriber.overflow();
                let id = self.next_polled;
                self.next_polled += 1;
                self.polled.push(Polled {
                    id,
                    subscriber,
                    failing: false,
                });
                Ok(ShmSubscription {
                    drained_by: Drain::Loop(id),
                    stream,
                    overflow,
                })
            }
        }
    }

    /// The iceoryx2 waiting thread, started on first use. Its sink waits
    /// for room in the ingest queue (never drops: a full iceoryx2 buffer
    /// behind it is counted per stream instead) and stops when the fusion
    /// loop is gone or the router stops.
    fn waiter(&mut self) -> Result<&mut SubscriptionWaiter, TransportError> {
        if self.waiter.is_none() {
            let (tx, stopping) = (self.tx.clone(), self.stopping.clone());
            let waiter = SubscriptionWaiter::spawn("iceoryx2-ingest", move |envelope| {
                let inbound = Inbound {
                    envelope,
                    route: Route::Iceoryx2,
                };
                enqueue_waiting(&tx, &stopping, inbound)
            })?;
            self.waiter = Some(waiter);
        }
        Ok(self.waiter.as_mut().expect("started above"))
    }

    /// Stops taking samples from `subscription`; what its buffer overwrote
    /// stays counted for its stream.
    fn release(&mut self, subscription: ShmSubscription) {
        match subscription.drained_by {
            Drain::Waiter(id) => {
                if let Some(waiter) = &mut self.waiter {
                    waiter.detach(id);
                }
            }
            Drain::Loop(id) => self.polled.retain(|p| p.id != id),
        }
        *self
            .overflow_retired
            .entry(subscription.stream)
            .or_default() += subscription.overflow.get();
    }

    /// Samples overwritten in a full iceoryx2 subscriber buffer (the oldest
    /// lost to newer ones) so far, per stream with any.
    pub fn shm_overflow(&self) -> BTreeMap<String, u64> {
        let mut counts = self.overflow_retired.clone();
        let live = self
            .active
            .values()
            .chain(self.retiring.values())
            .flat_map(|a| &a.shm)
            .chain(self.bus_nodes.values());
        for subscription in live {
            *counts.entry(subscription.stream.clone()).or_default() += subscription.overflow.get();
        }
        counts.retain(|_, n| *n > 0);
        counts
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

    /// Subscribes to one device's raw keys: one iceoryx2 subscription per
    /// key (all of them or, on a failure, none), or a place among the Zenoh
    /// devices ([`IngestRouter::lay_out_zenoh`]).
    fn subscribe(
        &mut self,
        streams: &DeviceStreams,
        route: Route,
    ) -> Result<Vec<ShmSubscription>, TransportError> {
        let Some(shm) = self.shm.clone().filter(|_| route == Route::Iceoryx2) else {
            write(&self.zenoh_devices).insert(streams.device.clone());
            return Ok(Vec::new());
        };
        let mut keys = streams
            .sensors
            .iter()
            .map(|sensor| key_of(keys::raw(&self.mesh, &streams.device, sensor)))
            .collect::<Result<Vec<_>, _>>()?;
        // iceoryx2 services are exact keys: the cycle key is one more.
        // (Zenoh's `raw/**` already covers it.)
        if streams.cycles {
            keys.push(key_of(keys::raw_cycle(&self.mesh, &streams.device))?);
        }
        let mut made = Vec::with_capacity(keys.len());
        for key in keys {
            match self.subscribe_shm(&shm, &key) {
                Ok(subscription) => made.push(subscription),
                Err(e) => {
                    made.into_iter().for_each(|s| self.release(s));
                    return Err(e);
                }
            }
        }
        Ok(made)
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
        let (tx, devices) = (self.tx.clone(), self.zenoh_devices.clone());
        self.zenoh.subscribe_with(key, move |envelope| {
            let device = envelope
                .key
                .strip_prefix(&prefix)
                .and_then(|rest| rest.split('/').next());
            if device.is_some_and(|d| read(&devices).contains(d)) {
                enqueue_zenoh(&tx, envelope);
            }
        })
    }

    /// Whether the caller polls the iceoryx2 subscriptions ([`Self::poll_shm`]).
    pub fn spins(&self) -> bool {
        self.wait == IngestWait::Spin
    }

    /// Appends what the polled iceoryx2 subscriptions hold (spin mode; at
    /// most [`POLL_BURST`] each) to `out`. A receive error is logged when
    /// it starts and the subscription kept.
    pub fn poll_shm(&mut self, out: &mut Vec<Inbound>) {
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

    /// Stops every subscription and the iceoryx2 waiting thread (which
    /// gives up waiting for room in the ingest queue).
    pub fn stop(&mut self) {
        self.stopping.store(true, Ordering::Relaxed);
        self.polled.clear();
        self.retiring.clear();
        self.active.clear();
        self.bus_nodes.clear();
        self.waiter = None;
        self.zenoh_bus = None;
        self.zenoh_layout = ZenohLayout::None;
        write(&self.zenoh_devices).clear();
    }
}

impl Drop for IngestRouter {
    fn drop(&mut self) {
        self.stop();
    }
}

/// How long the iceoryx2 thread sleeps while the ingest queue is full.
const FULL_QUEUE_PAUSE: std::time::Duration = std::time::Duration::from_micros(50);

/// Hands an iceoryx2 sample to the fusion loop, waiting while the queue is
/// full (the subscribers' buffers take up the slack, and what they
/// overwrite is counted); gives up when the loop is gone or the router
/// stops.
fn enqueue_waiting(
    tx: &IngestSender,
    stopping: &AtomicBool,
    mut inbound: Inbound,
) -> ControlFlow<()> {
    loop {
        match tx.try_push(inbound) {
            Ok(()) => return ControlFlow::Continue(()),
            Err(TrySendError::Disconnected(_)) => return ControlFlow::Break(()),
            Err(TrySendError::Full(back)) => {
                if stopping.load(Ordering::Relaxed) {
                    return ControlFlow::Break(());
                }
                inbound = back;
                std::thread::sleep(FULL_QUEUE_PAUSE);
            }
        }
    }
}

/// Hands a Zenoh sample to the fusion loop from Zenoh's receiving thread,
/// never blocking it: a full queue makes room by dropping the oldest
/// payload of its longest stream, and counts it ([`crate::ingest_queue`]).
fn enqueue_zenoh(tx: &IngestSender, envelope: Envelope) {
    let inbound = Inbound {
        envelope,
        route: Route::Zenoh,
    };
    // Counted by the queue when it drops; nothing to do when closed.
    tx.offer(inbound);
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

/// The stream an iceoryx2 key carries, as health names it:
/// `<device>/<sensor>`, `<device>/cycle` or `bus/<node>`.
fn stream_of(key: &KeyExpr) -> String {
    stream_named(key.as_str())
}

/// [`stream_of`] for a key as received.
fn stream_named(key: &str) -> String {
    match KeyExpr::parse(key) {
        Ok(ParsedKey::Raw { device, sensor, .. }) => format!("{device}/{sensor}"),
        Ok(ParsedKey::RawCycle { device, .. }) => format!("{device}/cycle"),
        Ok(ParsedKey::BusCycle { node, .. }) => format!("bus/{node}"),
        _ => key.to_owned(),
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use softmesh_transport::shm::ShmLimits;
    use softmesh_transport::{Publisher, ZenohSettings};

    use super::*;
    use crate::ingest_queue::{ingest_queue, IngestReceiver};

    fn zenoh() -> ZenohTransport {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .map(|a| a.port())
            .expect("a free loopback port");
        let listen = vec![format!("tcp/127.0.0.1:{port}")];
        ZenohTransport::open(&ZenohSettings::loopback(listen, vec![])).expect("zenoh session")
    }

    fn shm() -> Arc<IceoryxTransport> {
        Arc::new(IceoryxTransport::open(ShmLimits::default()).expect("iceoryx2 node"))
    }

    /// A router taking joint j1 (a1..a4) over iceoryx2, handing samples to
    /// a queue of `queue` slots.
    fn router(site: &str, wait: IngestWait, queue: usize) -> (IngestRouter, IngestReceiver) {
        let (tx, rx) = ingest_queue(queue);
        let me = Identity {
            host: "test-host".into(),
            node: "fusion".into(),
        };
        let devices = vec![DeviceStreams {
            device: "j1".into(),
            sensors: ["a1", "a2", "a3", "a4"].map(String::from).to_vec(),
            cycles: true,
        }];
        let mode = (IngestTransport::Iceoryx2, wait);
        let mesh = Mesh::new(site, None).expect("a valid site");
        let router =
            IngestRouter::new(&mesh, me, mode, zenoh(), Some(shm()), devices, tx).expect("router");
        (router, rx)
    }

    fn site(case: &str) -> String {
        format!("ingest{case}{}", std::process::id())
    }

    #[test]
    fn a_full_shared_memory_buffer_is_counted_on_its_stream_and_the_rest_arrives_in_order() {
        let site = site("overflow");
        // One queue slot that nobody empties yet: the waiting thread
        // stalls on it and j1/a2's subscriber buffer overflows behind it.
        let (mut router, rx) = router(&site, IngestWait::Event, 1);
        router.reconcile().unwrap();
        let agent = shm();
        let a2 = agent
            .publisher(&keys::raw(&site, "j1", "a2").unwrap(), "test")
            .unwrap();
        let a3 = agent
            .publisher(&keys::raw(&site, "j1", "a3").unwrap(), "test")
            .unwrap();
        // Counting starts at the first sample received from a publisher.
        a2.publish(&0u32.to_le_bytes()).unwrap();
        let first = rx
            .recv_timeout(Duration::from_secs(10))
            .expect("the first sample");
        assert_eq!(first.envelope.payload, 0u32.to_le_bytes());
        let sent = 1 + 3 * ShmLimits::default().streams.subscriber_buffer as u32;
        for i in 1..sent {
            a2.publish(&i.to_le_bytes()).unwrap();
        }
        a3.publish(&[7]).unwrap();
        let (mut a2_got, mut a3_got) = (vec![0], 0);
        while let Ok(inbound) = rx.recv_timeout(Duration::from_millis(500)) {
            assert_eq!(inbound.route, Route::Iceoryx2);
            if inbound.envelope.key.ends_with("/a2") {
                let n = u32::from_le_bytes(inbound.envelope.payload[..4].try_into().unwrap());
                a2_got.push(n);
            } else {
                a3_got += 1;
            }
        }
        assert!(a2_got.windows(2).all(|w| w[0] < w[1]), "{a2_got:?}");
        assert_eq!(a2_got.last(), Some(&(sent - 1)));
        assert_eq!(a3_got, 1, "the other stream loses nothing");
        let overflow = router.shm_overflow();
        let lost = overflow.get("j1/a2").copied().unwrap_or(0);
        assert!(lost > 0, "{overflow:?}");
        assert_eq!(lost + a2_got.len() as u64, u64::from(sent));
        assert_eq!(overflow.keys().collect::<Vec<_>>(), ["j1/a2"]);
        router.stop();
    }

    #[test]
    fn stopping_while_the_ingest_queue_is_full_returns() {
        let site = site("full");
        let (mut router, rx) = router(&site, IngestWait::Event, 1);
        router.reconcile().unwrap();
        let agent = shm();
        let a1 = agent
            .publisher(&keys::raw(&site, "j1", "a1").unwrap(), "test")
            .unwrap();
        for i in 0..10u32 {
            a1.publish(&i.to_le_bytes()).unwrap();
        }
        // The waiting thread fills the one slot and waits for room.
        let first = rx.recv_timeout(Duration::from_secs(10)).expect("a sample");
        assert_eq!(first.route, Route::Iceoryx2);
        // Time for it to refill the slot and be waiting for room again.
        std::thread::sleep(Duration::from_millis(200));
        // Nobody reads any more; stop must not wait for room forever.
        router.stop();
        drop(rx);
    }

    #[test]
    fn spin_mode_polls_the_same_subscriptions_and_counts_their_overflow() {
        let site = site("spin");
        let (mut router, _rx) = router(&site, IngestWait::Spin, 16);
        router.reconcile().unwrap();
        assert!(router.spins());
        let agent = shm();
        let a1 = agent
            .publisher(&keys::raw(&site, "j1", "a1").unwrap(), "test")
            .unwrap();
        // Counting starts at the first sample received from a publisher.
        a1.publish(&0u32.to_le_bytes()).unwrap();
        let mut out = Vec::new();
        router.poll_shm(&mut out);
        assert_eq!(out.len(), 1);
        let sent = 1 + ShmLimits::default().streams.subscriber_buffer as u32 + 10;
        for i in 1..sent {
            a1.publish(&i.to_le_bytes()).unwrap();
        }
        while out.len() < sent as usize {
            let before = out.len();
            router.poll_shm(&mut out);
            if out.len() == before {
                break;
            }
        }
        let got: Vec<u32> = out
            .iter()
            .map(|i| u32::from_le_bytes(i.envelope.payload[..4].try_into().unwrap()))
            .collect();
        let want: Vec<u32> = std::iter::once(0).chain(11..sent).collect();
        assert_eq!(got, want);
        assert_eq!(router.shm_overflow().get("j1/a1"), Some(&10));
    }
}
