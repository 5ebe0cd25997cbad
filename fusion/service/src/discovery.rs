//! Zero-config fusion's eyes: the devices the site's agents describe.
//!
//! A thread watches the agents' liveliness tokens; for each token naming a
//! description's tag (`alive/<host>/<node>/<device>/<tag>`) it has not
//! seen, it asks the agent for the description
//! (`softmesh/<site>/device/<device>`). A device whose token vanishes is
//! kept (its streams go stale and its outputs degraded by the engine's
//! rules) until it has been gone `drop_after`, then dropped. The fusion
//! loop takes the descriptions whenever they changed
//! ([`DeviceWatch::changed`]) and plans its devices from them
//! ([`softmesh_fusion::discovery::plan_devices`]).

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use softmesh_schema::{codec, keys, DeviceDescription, Mesh};
use softmesh_transport::{Query, TransportError, ZenohTransport};
use tracing::{info, warn};

use crate::agents::AgentDirectory;

/// How often the watching thread looks at the tokens.
const WATCH_PERIOD: Duration = Duration::from_millis(50);
/// Longest wait for a description's answer.
const DESCRIPTION_TIMEOUT: Duration = Duration::from_millis(500);
/// Least time between two questions about one device that went unanswered.
const RETRY_AFTER: Duration = Duration::from_millis(500);

/// One described device as the watch knows it.
#[derive(Debug, Clone)]
struct Known {
    description: DeviceDescription,
    tag: String,
    /// When its token vanished; `None` while it is there.
    vanished_at: Option<Instant>,
}

#[derive(Debug, Default)]
struct Shared {
    version: u64,
    devices: BTreeMap<String, Known>,
    /// Descriptions refused (undecodable, for another device).
    refused: u64,
}

/// The watching thread and what it found.
pub struct DeviceWatch {
    shared: Arc<Mutex<Shared>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    seen_version: u64,
}

/// A discovered device's state, for health.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Discovered {
    pub device: String,
    /// Its agent's token is there.
    pub alive: bool,
}

impl DeviceWatch {
    /// Starts watching `mesh`'s agents; a device gone `drop_after` is
    /// dropped.
    pub fn start(
        zenoh: ZenohTransport,
        mesh: &Mesh,
        drop_after: Duration,
    ) -> Result<Self, TransportError> {
        let directory = AgentDirectory::watch(&zenoh, mesh)?;
        let shared = Arc::new(Mutex::new(Shared::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let mut watcher = Watcher {
            zenoh,
            mesh: mesh.clone(),
            directory,
            drop_after,
            shared: shared.clone(),
            unanswered: BTreeMap::new(),
        };
        let stopping = stop.clone();
        let thread = std::thread::Builder::new()
            .name("softmesh-discovery".into())
            .spawn(move || {
                while !stopping.load(Ordering::Relaxed) {
                    watcher.look();
                    std::thread::sleep(WATCH_PERIOD);
                }
            })
            .map_err(|e| TransportError::Key {
                transport: "zenoh",
                key: String::new(),
                detail: format!("discovery thread: {e}"),
            })?;
        Ok(Self {
            shared,
            stop,
            thread: Some(thread),
            seen_version: 0,
        })
    }

    /// Every description known (devices there, and those gone less than
    /// `drop_after`), when they changed since the last call.
    pub fn changed(&mut self) -> Option<Vec<DeviceDescription>> {
        let shared = lock(&self.shared);
        if shared.version == self.seen_version {
            return None;
        }
        self.seen_version = shared.version;
        Some(
            shared
                .devices
                .values()
                .map(|k| k.description.clone())
                .collect(),
        )
    }

    /// Each discovered device and whether its agent is there.
    pub fn discovered(&self) -> Vec<Discovered> {
        lock(&self.shared)
            .devices
            .iter()
            .map(|(device, known)| Discovered {
                device: device.clone(),
                alive: known.vanished_at.is_none(),
            })
            .collect()
    }

    /// Descriptions refused so far (undecodable, or not the token's device).
    pub fn refused(&self) -> u64 {
        lock(&self.shared).refused
    }
}

impl Drop for DeviceWatch {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

fn lock(shared: &Mutex<Shared>) -> std::sync::MutexGuard<'_, Shared> {
    match shared.lock() {
        Ok(guard) => guard,
        Err(poisoned) => poisoned.into_inner(),
    }
}

struct Watcher {
    zenoh: ZenohTransport,
    mesh: Mesh,
    directory: AgentDirectory,
    drop_after: Duration,
    shared: Arc<Mutex<Shared>>,
    /// When a device's description was last asked for in vain.
    unanswered: BTreeMap<String, Instant>,
}

impl Watcher {
    /// One look at the tokens: asks for new descriptions, marks vanished
    /// devices, drops those gone too long.
    fn look(&mut self) {
        let now = Instant::now();
        // device → tag, of the tokens naming one (the first in key order
        // when two agents announce one device).
        let mut present: BTreeMap<String, String> = BTreeMap::new();
        for token in self.directory.tokens() {
            if let Some(tag) = token.tag {
                present.entry(token.device).or_insert(tag);
            }
        }
        let mut changed = false;
        for (device, tag) in &present {
            let known = lock(&self.shared).devices.get(device).cloned();
            match known {
                Some(known) if &known.tag == tag => {
                    if known.vanished_at.is_some() {
                        info!(%device, "described device back");
                        if let Some(k) = lock(&self.shared).devices.get_mut(device) {
                            k.vanished_at = None;
                        }
                        changed = true;
                    }
                }
                _ => {
                    if self
                        .unanswered
                        .get(device)
                        .is_some_and(|t| now.duration_since(*t) < RETRY_AFTER)
                    {
                        continue;
                    }
                    match self.ask(device, tag) {
                        Some(description) => {
                            info!(%device, %tag, kind = description.kind.as_str(), parent = ?description.parent(), "device described");
                            self.unanswered.remove(device);
                            lock(&self.shared).devices.insert(
                                device.clone(),
                                Known {
                                    description,
                                    tag: tag.clone(),
                                    vanished_at: None,
                                },
                            );
                            changed = true;
                        }
                        None => {
                            self.unanswered.insert(device.clone(), now);
                        }
                    }
                }
            }
        }
        {
            let mut shared = lock(&self.shared);
            let drop_after = self.drop_after;
            shared.devices.retain(|device, known| {
                if present.contains_key(device) {
                    return true;
                }
                match known.vanished_at {
                    None => {
                        info!(%device, "described device gone: degraded, dropped after {drop_after:?}");
                        known.vanished_at = Some(now);
                        changed = true;
                        true
                    }
                    Some(t) if now.duration_since(t) >= drop_after => {
                        info!(%device, "described device dropped");
                        changed = true;
                        false
                    }
                    Some(_) => true,
                }
            });
            if changed {
                shared.version += 1;
            }
        }
    }

    /// Asks the agents for `device`'s description; the one whose tag is
    /// `tag` (else the first valid one), or none.
    fn ask(&mut self, device: &str, tag: &str) -> Option<DeviceDescription> {
        let key = keys::device(&self.mesh, device).ok()?;
        let replies = match self.zenoh.get(&key, "", DESCRIPTION_TIMEOUT) {
            Ok(replies) => replies,
            Err(e) => {
                warn!(%device, error = %e, "description not asked");
                return None;
            }
        };
        let mut found = Vec::new();
        for reply in &replies.answers {
            match codec::decode::<DeviceDescription>(&reply.payload) {
                Ok(d) if d.device == device => found.push(d),
                Ok(d) => {
                    lock(&self.shared).refused += 1;
                    warn!(%device, described = %d.device, "a description of another device: refused");
                }
                Err(e) => {
                    lock(&self.shared).refused += 1;
                    warn!(%device, error = %e, "undecodable description: refused");
                }
            }
        }
        let position = found.iter().position(|d| d.tag() == tag).unwrap_or(0);
        (position < found.len()).then(|| found.swap_remove(position))
    }
}
