//! The iceoryx2 shared-memory implementation of [`Transport`], for
//! processes on one host.
//!
//! Each key is one publish-subscribe service of byte slices (the schema
//! codec's bytes) plus an event service of the same name that wakes
//! subscribers, so a waiting subscriber sleeps instead of spinning.
//!
//! Services and publishers are sized by the key and the payload kind
//! ([`ShmLimits`], see `limits.rs`); what dead processes left behind is
//! removed when the transport opens and before a failed service is tried
//! again (`cleanup.rs`, counted in [`IceoryxTransport::stats`]).

use std::sync::Arc;
use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher as RawPublisher;
use iceoryx2::port::subscriber::Subscriber as RawSubscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::{EventOpenError, EventOpenOrCreateError};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use softmesh_schema::KeyExpr;
use tracing::warn;

use crate::{now_ns, Envelope, Publisher, Subscriber, Transport, TransportError};

mod cleanup;
mod foreign;
mod limits;

pub use cleanup::ShmStats;
pub use foreign::OtherMeshWatch;
pub use limits::{ServiceLimits, ShmLimits};

use cleanup::Counters;
use limits::{BORROWED_PER_SUBSCRIBER, LOANED_PER_PUBLISHER};

const NAME: &str = "iceoryx2";
type Ipc = ipc_threadsafe::Service;

/// An iceoryx2 node used as a [`Transport`].
pub struct IceoryxTransport {
    node: Arc<Node<Ipc>>,
    limits: ShmLimits,
    counters: Arc<Counters>,
}

impl IceoryxTransport {
    /// Removes the stale resources of dead nodes (logging each), then
    /// creates a node. It installs no signal handlers (the process owns
    /// Ctrl-C).
    pub fn open(limits: ShmLimits) -> Result<Self, TransportError> {
        // iceoryx2 warns on stdout when it runs on its built-in defaults.
        set_log_level(LogLevel::Error);
        let counters = Arc::new(Counters::default());
        cleanup::remove_dead_nodes(Config::global_config(), &counters);
        let node = NodeBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Ipc>()
            .map_err(|e| TransportError::Open {
                transport: NAME,
                detail: format!("{e:?} (is /dev/shm writable?)"),
            })?;
        Ok(Self {
            node: Arc::new(node),
            limits,
            counters,
        })
    }

    /// What this transport has cleaned up and failed at so far.
    pub fn stats(&self) -> ShmStats {
        self.counters.snapshot()
    }

    /// The sizing this transport creates services with.
    pub fn limits(&self) -> &ShmLimits {
        &self.limits
    }

    fn service_name(key: &KeyExpr) -> Result<ServiceName, TransportError> {
        if key.as_str().contains('*') {
            return Err(TransportError::Key {
                transport: NAME,
                key: key.as_str().to_owned(),
                detail: "iceoryx2 services have exact names: wildcards are not supported".into(),
            });
        }
        ServiceName::new(key.as_str()).map_err(|e| TransportError::Key {
            transport: NAME,
            key: key.as_str().to_owned(),
            detail: format!("{e:?}"),
        })
    }

    /// Opens (or creates) the services of `key`. A failure is tried once
    /// more after removing what dead nodes left (and the service itself
    /// when it is stuck in creation), then reported: a warning, a count in
    /// [`IceoryxTransport::stats`] and the error.
    fn services(&self, key: &KeyExpr, role: &'static str) -> Result<Services, TransportError> {
        let name = Self::service_name(key)?;
        let limits = self.limits.for_key(key);
        let first = match open_services(&self.node, &name, limits) {
            Ok(services) => return Ok(services),
            Err(e) => e,
        };
        self.counters.retried();
        warn!(key = key.as_str(), error = ?first,
            "iceoryx2 service could not be opened: removing stale resources and trying once more");
        cleanup::remove_dead_nodes(self.node.config(), &self.counters);
        if first.hangs_in_creation() {
            cleanup::remove_stuck_service(&self.node, &name, &self.counters);
        }
        open_services(&self.node, &name, limits).map_err(|e| {
            self.counters.failed();
            warn!(key = key.as_str(), error = ?e, role,
                "iceoryx2 service could not be opened after cleanup");
            declare_err(role, key, &e)
        })
    }
}

/// Why the services of a key could not be opened.
#[derive(Debug)]
enum ServicesError {
    Data(PublishSubscribeOpenOrCreateError),
    Wake(EventOpenOrCreateError),
}

impl ServicesError {
    /// The service was left half-made by a creator that died.
    fn hangs_in_creation(&self) -> bool {
        matches!(
            self,
            Self::Data(
                PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                    PublishSubscribeOpenError::HangsInCreation
                )
            ) | Self::Wake(EventOpenOrCreateError::EventOpenError(
                EventOpenError::HangsInCreation
            ))
        )
    }
}

fn open_services(
    node: &Node<Ipc>,
    name: &ServiceName,
    limits: ServiceLimits,
) -> Result<Services, ServicesError> {
    let data = node
        .service_builder(name)
        .publish_subscribe::<[u8]>()
        .enable_safe_overflow(true)
        .subscriber_max_buffer_size(limits.subscriber_buffer)
        .subscriber_max_borrowed_samples(BORROWED_PER_SUBSCRIBER)
        .history_size(0)
        .max_publishers(limits.max_publishers)
        .max_subscribers(limits.max_subscribers)
        .open_or_create()
        .map_err(ServicesError::Data)?;
    let wake = node
        .service_builder(name)
        .event()
        .max_notifiers(limits.max_publishers)
        .max_listeners(limits.max_subscribers)
        .open_or_create()
        .map_err(ServicesError::Wake)?;
    Ok(Services { data, wake })
}

struct Services {
    data: iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, [u8], ()>,
    wake: iceoryx2::service::port_factory::event::PortFactory<Ipc>,
}

/// Publishes on one key through shared memory.
pub struct IceoryxPublisher {
    key: String,
    max_payload: usize,
    publisher: RawPublisher<Ipc, [u8], ()>,
    notifier: Notifier<Ipc>,
    _services: Services,
}

/// Receives from shared memory, sleeping on the key's event service (or,
/// made by [`IceoryxTransport::polling_subscriber`], only polled).
pub struct IceoryxSubscriber {
    key: String,
    subscriber: RawSubscriber<Ipc, [u8], ()>,
    /// `None` for a polling subscriber: publishers then have no listener to
    /// signal on this key for it.
    listener: Option<Listener<Ipc>>,
    _services: Services,
}

/// How long a polling subscriber's `recv_timeout` sleeps between polls.
const POLLING_STEP: Duration = Duration::from_micros(200);

/// What a thread busy-polling [`IceoryxTransport::polling_subscriber`]s
/// does between empty polls: a CPU spin hint, and every 64th idle turn a
/// yield, so co-located processes (the publisher among them) still run.
#[derive(Debug, Default)]
pub struct SpinBackoff {
    idle_turns: u32,
}

impl SpinBackoff {
    /// One turn that found nothing.
    pub fn idle(&mut self) {
        self.idle_turns = self.idle_turns.wrapping_add(1);
        if self.idle_turns.is_multiple_of(64) {
            std::thread::yield_now();
        } else {
            std::hint::spin_loop();
        }
    }

    /// A turn that found something: start counting afresh.
    pub fn reset(&mut self) {
        self.idle_turns = 0;
    }
}

impl IceoryxTransport {
    /// A subscriber for a caller that busy-polls it with `try_recv`: it
    /// declares no event listener, so publishers do not signal (a syscall
    /// each) on its behalf. Its `recv_timeout` polls every 200 µs.
    pub fn polling_subscriber(&self, key: &KeyExpr) -> Result<IceoryxSubscriber, TransportError> {
        let services = self.services(key, "subscriber")?;
        let subscriber = services
            .data
            .subscriber_builder()
            .create()
            .map_err(|e| declare_err("subscriber", key, &e))?;
        Ok(IceoryxSubscriber {
            key: key.as_str().to_owned(),
            subscriber,
            listener: None,
            _services: services,
        })
    }
}

// The thread-safe service variant makes every port Send + Sync.
impl Transport for IceoryxTransport {
    type Publisher = IceoryxPublisher;
    type Subscriber = IceoryxSubscriber;

    fn name(&self) -> &'static str {
        NAME
    }

    fn publisher(&self, key: &KeyExpr, encoding: &str) -> Result<IceoryxPublisher, TransportError> {
        let services = self.services(key, "publisher")?;
        let err = |e: &dyn std::fmt::Debug| declare_err("publisher", key, e);
        // Slots as long as the kind's largest message, allocated once.
        let max_payload = self.limits.slot_len(encoding);
        let publisher = services
            .data
            .publisher_builder()
            .initial_max_slice_len(max_payload)
            .max_loaned_samples(LOANED_PER_PUBLISHER)
            .allocation_strategy(AllocationStrategy::Static)
            .create()
            .map_err(|e| err(&e))?;
        let notifier = services
            .wake
            .notifier_builder()
            .create()
            .map_err(|e| err(&e))?;
        Ok(IceoryxPublisher {
            key: key.as_str().to_owned(),
            max_payload,
            publisher,
            notifier,
            _services: services,
        })
    }

    fn subscriber(&self, key: &KeyExpr) -> Result<IceoryxSubscriber, TransportError> {
        let services = self.services(key, "subscriber")?;
        let err = |e: &dyn std::fmt::Debug| declare_err("subscriber", key, e);
        let subscriber = services
            .data
            .subscriber_builder()
            .create()
            .map_err(|e| err(&e))?;
        let listener = services
            .wake
            .listener_builder()
            .create()
            .map_err(|e| err(&e))?;
        Ok(IceoryxSubscriber {
            key: key.as_str().to_owned(),
            subscriber,
            listener: Some(listener),
            _services: services,
        })
    }

    fn supports_wildcards(&self) -> bool {
        false
    }
}

fn declare_err(role: &'static str, key: &KeyExpr, e: &dyn std::fmt::Debug) -> TransportError {
    TransportError::Declare {
        transport: NAME,
        role,
        key: key.as_str().to_owned(),
        detail: format!("{e:?}"),
    }
}

impl Publisher for IceoryxPublisher {
    fn publish(&self, payload: &[u8]) -> Result<(), TransportError> {
        if payload.len() > self.max_payload {
            return Err(TransportError::TooLarge {
                transport: NAME,
                len: payload.len(),
                max: self.max_payload,
            });
        }
        let err = |e: &dyn std::fmt::Debug| TransportError::Publish {
            transport: NAME,
            key: self.key.clone(),
            detail: format!("{e:?}"),
        };
        let sample = self
            .publisher
            .loan_slice_uninit(payload.len())
            .map_err(|e| err(&e))?;
        sample
            .write_from_slice(payload)
            .send()
            .map_err(|e| err(&e))?;
        self.notifier.notify().map_err(|e| err(&e))?;
        Ok(())
    }

    fn key(&self) -> &str {
        &self.key
    }
}

impl IceoryxSubscriber {
    fn receive(&self) -> Result<Option<Envelope>, TransportError> {
        match self.subscriber.receive() {
            Ok(Some(sample)) => Ok(Some(Envelope {
                key: self.key.clone(),
                payload: sample.payload().to_vec(),
                received_ns: now_ns(),
            })),
            Ok(None) => Ok(None),
            Err(e) => Err(TransportError::Receive {
                transport: NAME,
                key: self.key.clone(),
                detail: format!("{e:?}"),
            }),
        }
    }
}

impl Subscriber for IceoryxSubscriber {
    fn try_recv(&mut self) -> Result<Option<Envelope>, TransportError> {
        self.receive()
    }

    fn recv_timeout(&mut self, timeout: Duration) -> Result<Option<Envelope>, TransportError> {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            if let Some(envelope) = self.receive()? {
                return Ok(Some(envelope));
            }
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            match &self.listener {
                Some(listener) => {
                    listener
                        .timed_wait(|_| {}, left)
                        .map_err(|e| TransportError::Receive {
                            transport: NAME,
                            key: self.key.clone(),
                            detail: format!("{e:?}"),
                        })?;
                }
                None => std::thread::sleep(left.min(POLLING_STEP)),
            }
        }
    }
}
