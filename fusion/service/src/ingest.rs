//! Where raw samples come from: one subscription per configured device,
//! over iceoryx2 when the device's agent runs on this host (its liveliness
//! token names this host) and Zenoh otherwise, re-decided as agents come
//! and go. Every subscription runs on its own thread and forwards into one
//! channel; the engine drops a sample that arrives twice. A joint's
//! subscriptions include its `raw/<device>/cycle` key, where agents that
//! batch publish one ActuatorCycle per bus cycle.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::SyncSender;
use std::sync::Arc;
use std::time::Duration;

use softmesh_schema::keys;
use softmesh_transport::shm::IceoryxTransport;
use softmesh_transport::{Envelope, Subscriber, Transport, TransportError, ZenohTransport};
use tracing::{info, warn};
use zenoh::Wait;

use crate::config::IngestTransport;

/// The transport a sample came in on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Route {
    Zenoh,
    Iceoryx2,
}

impl Route {
    pub fn as_str(self) -> &'static str {
        match self {
            Route::Zenoh => "zenoh",
            Route::Iceoryx2 => "iceoryx2",
        }
    }
}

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
    route: Route,
    stop: Arc<AtomicBool>,
}

/// The subscriptions of the fusion process.
pub struct IngestRouter {
    site: String,
    host: String,
    mode: IngestTransport,
    zenoh: ZenohTransport,
    shm: Option<Arc<IceoryxTransport>>,
    devices: Vec<DeviceStreams>,
    active: BTreeMap<String, ActiveRoute>,
    tx: SyncSender<Inbound>,
}

const POLL: Duration = Duration::from_millis(100);

impl IngestRouter {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        site: &str,
        host: &str,
        mode: IngestTransport,
        zenoh: ZenohTransport,
        shm: Option<Arc<IceoryxTransport>>,
        devices: Vec<DeviceStreams>,
        tx: SyncSender<Inbound>,
    ) -> Self {
        Self {
            site: site.to_owned(),
            host: host.to_owned(),
            mode,
            zenoh,
            shm,
            devices,
            active: BTreeMap::new(),
            tx,
        }
    }

    /// Devices whose agent announced itself on this host.
    fn co_located_devices(&self) -> BTreeSet<String> {
        let Ok(selector) = keys::alive_all(&self.site) else {
            return BTreeSet::new();
        };
        let replies = match self
            .zenoh
            .session()
            .liveliness()
            .get(selector.as_str().to_owned())
            .timeout(Duration::from_millis(300))
            .wait()
        {
            Ok(replies) => replies,
            Err(e) => {
                warn!(error = %e, "liveliness query failed; keeping routes");
                return BTreeSet::new();
            }
        };
        let mut local = BTreeSet::new();
        while let Ok(reply) = replies.recv() {
            if let Ok(sample) = reply.result() {
                if let Ok(token) = keys::parse_alive(sample.key_expr().as_str()) {
                    if token.host == self.host {
                        local.insert(token.device);
                    }
                }
            }
        }
        local
    }

    fn wanted_route(&self, device: &str, local: &BTreeSet<String>) -> Route {
        match self.mode {
            IngestTransport::Zenoh => Route::Zenoh,
            IngestTransport::Iceoryx2 => Route::Iceoryx2,
            IngestTransport::Auto if self.shm.is_some() && local.contains(device) => {
                Route::Iceoryx2
            }
            IngestTransport::Auto => Route::Zenoh,
        }
    }

    /// Makes every device's subscription match where its agent is now.
    pub fn reconcile(&mut self) -> Result<(), TransportError> {
        let local = if self.mode == IngestTransport::Auto {
            self.co_located_devices()
        } else {
            BTreeSet::new()
        };
        for streams in self.devices.clone() {
            let route = self.wanted_route(&streams.device, &local);
            if self.active.get(&streams.device).map(|a| a.route) == Some(route) {
                continue;
            }
            if let Some(old) = self.active.remove(&streams.device) {
                old.stop.store(true, Ordering::Relaxed);
            }
            let stop = Arc::new(AtomicBool::new(false));
            self.subscribe(&streams, route, &stop)?;
            info!(device = %streams.device, route = route.as_str(), "ingesting");
            self.active
                .insert(streams.device.clone(), ActiveRoute { route, stop });
        }
        Ok(())
    }

    fn subscribe(
        &self,
        streams: &DeviceStreams,
        route: Route,
        stop: &Arc<AtomicBool>,
    ) -> Result<(), TransportError> {
        match (route, &self.shm) {
            (Route::Iceoryx2, Some(shm)) => {
                for sensor in &streams.sensors {
                    let key = key_of(keys::raw(&self.site, &streams.device, sensor))?;
                    forward(shm.subscriber(&key)?, route, stop, &self.tx);
                }
                // iceoryx2 services are exact keys: the cycle key is one
                // more. (Zenoh's `raw/<device>/*` below already covers it.)
                if streams.cycles {
                    let key = key_of(keys::raw_cycle(&self.site, &streams.device))?;
                    forward(shm.subscriber(&key)?, route, stop, &self.tx);
                }
            }
            _ => {
                let key = key_of(keys::raw_device_all(&self.site, &streams.device))?;
                forward(self.zenoh.subscriber(&key)?, Route::Zenoh, stop, &self.tx);
            }
        }
        Ok(())
    }

    /// Stops every subscription thread.
    pub fn stop(&mut self) {
        for active in self.active.values() {
            active.stop.store(true, Ordering::Relaxed);
        }
        self.active.clear();
    }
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
