//! Publishing schema messages onto the mesh: a message goes to Zenoh (tagged
//! with its schema and version) and, when asked, to the iceoryx2 service of
//! the same key for co-located consumers.
//!
//! Each key's publishers are declared once, up front with
//! [`MeshOutput::declare`] (so the first message of a key is not delayed by
//! the declaration) or on the key's first message. The two transports fail
//! apart: a publisher that cannot be declared leaves the other transport's
//! publisher of the key working, its messages are skipped and counted
//! ([`MeshStats`]), and declaring it is tried again after a backoff (1 s,
//! doubling up to 30 s), so a broken transport costs one attempt per
//! backoff, not one per message.

use std::borrow::Cow;
use std::collections::HashMap;
use std::time::{Duration, Instant};

use softmesh_schema::codec::{self, AnyMessage, MessageKind, WireMessage};
use softmesh_schema::{KeyExpr, Mesh};
use tracing::{info, warn};

use crate::shm::IceoryxTransport;
use crate::{Publisher, Transport, TransportError, ZenohTransport};

/// Why a message was not published.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("cannot encode a message for {key}: {source}")]
    Encode {
        key: String,
        source: softmesh_schema::codec::CodecError,
    },
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// No transport asked for had a publisher for the key: each failed to
    /// declare one and is waiting to try again.
    #[error("no publisher for {key}: declaring it failed on every transport asked for (retrying)")]
    Unavailable { key: String },
}

/// Which transports one message goes to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fanout {
    pub zenoh: bool,
    pub shm: bool,
}

impl Fanout {
    /// Zenoh and iceoryx2.
    pub const BOTH: Fanout = Fanout {
        zenoh: true,
        shm: true,
    };
    /// Zenoh only (health, truth: nothing co-located needs them fast).
    pub const ZENOH: Fanout = Fanout {
        zenoh: true,
        shm: false,
    };
}

/// How long after a failed declaration it is tried again: `first`, then
/// doubling up to `max`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RetryPolicy {
    pub first: Duration,
    pub max: Duration,
}

impl Default for RetryPolicy {
    fn default() -> Self {
        Self {
            first: Duration::from_secs(1),
            max: Duration::from_secs(30),
        }
    }
}

/// What went wrong declaring publishers, so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MeshStats {
    /// Zenoh publisher declarations that failed.
    pub zenoh_declare_failures: u64,
    /// iceoryx2 publisher declarations that failed.
    pub shm_declare_failures: u64,
    /// Messages not sent on Zenoh because the key had no Zenoh publisher.
    pub zenoh_skipped: u64,
    /// Messages not sent on iceoryx2 because the key had no iceoryx2 publisher.
    pub shm_skipped: u64,
}

/// The two transports a process publishes on (either may be off).
pub struct MeshOutput {
    mesh: Mesh,
    zenoh: Option<ZenohTransport>,
    shm: Option<IceoryxTransport>,
    publishers: HashMap<String, KeyPublishers>,
    retry: RetryPolicy,
    stats: MeshStats,
}

/// One transport's publisher of one key.
enum Slot<P> {
    /// Not asked for yet on this transport.
    Undeclared,
    Ready(P),
    /// Declaring failed; tried again from `retry_at`.
    Failed {
        retry_at: Instant,
        backoff: Duration,
        skipped: u64,
    },
}

struct KeyPublishers {
    kind: MessageKind,
    zenoh: Slot<<ZenohTransport as Transport>::Publisher>,
    shm: Slot<<IceoryxTransport as Transport>::Publisher>,
}

impl KeyPublishers {
    fn new(kind: MessageKind) -> Self {
        Self {
            kind,
            zenoh: Slot::Undeclared,
            shm: Slot::Undeclared,
        }
    }
}

/// One transport's part in publishing a message.
enum Leg {
    /// Not asked for, or the transport is off.
    NotAsked,
    Sent,
    Skipped,
    Failed(TransportError),
}

impl MeshOutput {
    /// Publishes the keys of `mesh` (its site and domain scope them, see
    /// [`softmesh_schema::mesh`]).
    pub fn new(mesh: Mesh, zenoh: Option<ZenohTransport>, shm: Option<IceoryxTransport>) -> Self {
        Self {
            mesh,
            zenoh,
            shm,
            publishers: HashMap::new(),
            retry: RetryPolicy::default(),
            stats: MeshStats::default(),
        }
    }

    /// Sets how failed declarations are retried.
    #[must_use]
    pub fn with_retry(mut self, retry: RetryPolicy) -> Self {
        self.retry = retry;
        self
    }

    /// The Zenoh session, when Zenoh is on.
    pub fn zenoh(&self) -> Option<&ZenohTransport> {
        self.zenoh.as_ref()
    }

    /// The shared-memory transport, when iceoryx2 is on.
    pub fn shm(&self) -> Option<&IceoryxTransport> {
        self.shm.as_ref()
    }

    /// The mesh every key of this output belongs to: build its keys with it.
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// Declaration failures and skipped messages so far.
    pub fn stats(&self) -> MeshStats {
        self.stats
    }

    /// Declares the publishers of `key` for messages of `kind` on the
    /// transports `fanout` names, now rather than on the first message. A
    /// transport that fails is warned about, counted and retried later;
    /// returns whether every publisher asked for is ready.
    pub fn declare(&mut self, key: &KeyExpr, kind: MessageKind, fanout: Fanout) -> bool {
        let now = Instant::now();
        let (retry, stats) = (self.retry, &mut self.stats);
        let publishers = entry(&mut self.publishers, key, kind);
        let zenoh = match (&self.zenoh, fanout.zenoh) {
            (Some(z), true) => {
                ready(&mut publishers.zenoh, z, key, kind, now, retry, stats).is_some()
            }
            _ => true,
        };
        let shm = match (&self.shm, fanout.shm) {
            (Some(s), true) => {
                ready(&mut publishers.shm, s, key, kind, now, retry, stats).is_some()
            }
            _ => true,
        };
        zenoh && shm
    }

    /// Encodes `message` once and publishes it on `key` on the transports
    /// `fanout` names (and this output has).
    pub fn publish<M: WireMessage>(
        &mut self,
        key: &KeyExpr,
        message: &M,
        fanout: Fanout,
    ) -> Result<(), MeshError> {
        let bytes = codec::encode(message).map_err(|source| MeshError::Encode {
            key: key.as_str().to_owned(),
            source,
        })?;
        self.publish_owned(key, M::KIND, Cow::Owned(bytes), fanout)
    }

    /// Like [`MeshOutput::publish`] for a message whose type is known only
    /// at run time.
    pub fn publish_any(
        &mut self,
        key: &KeyExpr,
        message: &AnyMessage,
        fanout: Fanout,
    ) -> Result<(), MeshError> {
        let bytes = message.encode().map_err(|source| MeshError::Encode {
            key: key.as_str().to_owned(),
            source,
        })?;
        self.publish_owned(key, message.kind(), Cow::Owned(bytes), fanout)
    }

    /// Publishes bytes already encoded with the schema codec (a message of
    /// `kind`) on `key`, on the transports `fanout` names: one encode
    /// serves every transport. Shared memory copies them into its sample;
    /// Zenoh takes a copy of its own.
    pub fn publish_encoded(
        &mut self,
        key: &KeyExpr,
        kind: MessageKind,
        bytes: &[u8],
        fanout: Fanout,
    ) -> Result<(), MeshError> {
        self.publish_owned(key, kind, Cow::Borrowed(bytes), fanout)
    }

    /// Publishes the encoded bytes of a message of `kind`; owned bytes
    /// are given away: Zenoh sends them as they are, without a copy.
    fn publish_owned(
        &mut self,
        key: &KeyExpr,
        kind: MessageKind,
        bytes: Cow<'_, [u8]>,
        fanout: Fanout,
    ) -> Result<(), MeshError> {
        let now = Instant::now();
        let (retry, stats) = (self.retry, &mut self.stats);
        let publishers = entry(&mut self.publishers, key, kind);
        // Shared memory first: its co-located consumers are the ones that
        // close fast loops. A failure on one transport does not keep the
        // message from the other; the first failure is returned.
        let shm = match (&self.shm, fanout.shm) {
            (Some(s), true) => match ready(&mut publishers.shm, s, key, kind, now, retry, stats) {
                Some(p) => p.publish(&bytes).map_or_else(Leg::Failed, |()| Leg::Sent),
                None => {
                    stats.shm_skipped += 1;
                    note_skipped(&mut publishers.shm);
                    Leg::Skipped
                }
            },
            _ => Leg::NotAsked,
        };
        let zenoh = match (&self.zenoh, fanout.zenoh) {
            (Some(z), true) => {
                match ready(&mut publishers.zenoh, z, key, kind, now, retry, stats) {
                    Some(p) => p
                        .publish_owned(bytes.into_owned())
                        .map_or_else(Leg::Failed, |()| Leg::Sent),
                    None => {
                        stats.zenoh_skipped += 1;
                        note_skipped(&mut publishers.zenoh);
                        Leg::Skipped
                    }
                }
            }
            _ => Leg::NotAsked,
        };
        match (shm, zenoh) {
            (Leg::Failed(e), _) | (_, Leg::Failed(e)) => Err(e.into()),
            (Leg::Skipped, Leg::Skipped | Leg::NotAsked) | (Leg::NotAsked, Leg::Skipped) => {
                Err(MeshError::Unavailable {
                    key: key.as_str().to_owned(),
                })
            }
            _ => Ok(()),
        }
    }
}

/// The publishers of `key`, made afresh when the key is new or now carries
/// another kind (its encoding tag and iceoryx2 slots follow the kind).
fn entry<'a>(
    publishers: &'a mut HashMap<String, KeyPublishers>,
    key: &KeyExpr,
    kind: MessageKind,
) -> &'a mut KeyPublishers {
    // Looked up by &str first: no key allocation per message.
    let current = publishers.get(key.as_str()).map(|p| p.kind);
    if current != Some(kind) {
        if let Some(was) = current {
            info!(key = key.as_str(), %was, now = %kind,
                "key carries another kind: declaring its publishers again");
        }
        publishers.insert(key.as_str().to_owned(), KeyPublishers::new(kind));
    }
    publishers
        .get_mut(key.as_str())
        .expect("the key's publishers were inserted above")
}

fn note_skipped<P>(slot: &mut Slot<P>) {
    if let Slot::Failed { skipped, .. } = slot {
        *skipped += 1;
    }
}

/// The publisher in `slot`, declaring it when it was never declared or its
/// retry time has come. `None` while it is failed.
fn ready<'a, T: Transport>(
    slot: &'a mut Slot<T::Publisher>,
    transport: &T,
    key: &KeyExpr,
    kind: MessageKind,
    now: Instant,
    retry: RetryPolicy,
    stats: &mut MeshStats,
) -> Option<&'a T::Publisher> {
    let backoff = match slot {
        Slot::Ready(_) => None,
        Slot::Undeclared => Some(retry.first),
        Slot::Failed { retry_at, .. } if now < *retry_at => return None,
        Slot::Failed { backoff, .. } => Some((*backoff * 2).min(retry.max)),
    };
    if let Some(backoff) = backoff {
        let skipped = match slot {
            Slot::Failed { skipped, .. } => *skipped,
            _ => 0,
        };
        match transport.publisher(key, &codec::encoding_name_of(kind)) {
            Ok(publisher) => {
                if skipped > 0 {
                    info!(
                        key = key.as_str(),
                        transport = transport.name(),
                        skipped,
                        "publisher declared after earlier failures"
                    );
                }
                *slot = Slot::Ready(publisher);
            }
            Err(e) => {
                match transport.name() {
                    "zenoh" => stats.zenoh_declare_failures += 1,
                    _ => stats.shm_declare_failures += 1,
                }
                warn!(key = key.as_str(), transport = transport.name(), error = %e,
                    retry_in = ?backoff, skipped,
                    "publisher not declared: its messages skip this transport until a retry succeeds");
                *slot = Slot::Failed {
                    retry_at: now + backoff,
                    backoff,
                    skipped,
                };
                return None;
            }
        }
    }
    match slot {
        Slot::Ready(publisher) => Some(publisher),
        _ => None,
    }
}
