//! The iceoryx2 shared-memory implementation of [`Transport`], for
//! processes on one host.
//!
//! Each key is one publish-subscribe service of byte slices (the schema
//! codec's bytes) plus an event service of the same name that wakes
//! subscribers, so a waiting subscriber sleeps instead of spinning.

use std::sync::Arc;
use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher as RawPublisher;
use iceoryx2::port::subscriber::Subscriber as RawSubscriber;
use iceoryx2::prelude::*;
use softmesh_schema::KeyExpr;

use crate::{now_ns, Envelope, Publisher, Subscriber, Transport, TransportError};

const NAME: &str = "iceoryx2";
type Ipc = ipc_threadsafe::Service;

/// Sizing of every softmesh service; all processes must agree on it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShmLimits {
    /// Largest payload in bytes (slices grow up to this).
    pub max_payload: usize,
    /// Messages buffered per subscriber before the oldest is overwritten.
    pub subscriber_buffer: usize,
    pub max_publishers: usize,
    pub max_subscribers: usize,
}

impl Default for ShmLimits {
    fn default() -> Self {
        Self {
            max_payload: 16 * 1024,
            subscriber_buffer: 1024,
            max_publishers: 4,
            max_subscribers: 16,
        }
    }
}

/// An iceoryx2 node used as a [`Transport`].
pub struct IceoryxTransport {
    node: Arc<Node<Ipc>>,
    limits: ShmLimits,
}

impl IceoryxTransport {
    /// Creates a node. It installs no signal handlers (the process owns Ctrl-C).
    pub fn open(limits: ShmLimits) -> Result<Self, TransportError> {
        // iceoryx2 warns on stdout when it runs on its built-in defaults.
        set_log_level(LogLevel::Error);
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
        })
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

    fn services(&self, key: &KeyExpr, role: &'static str) -> Result<Services, TransportError> {
        let name = Self::service_name(key)?;
        let err = |e: &dyn std::fmt::Debug| TransportError::Declare {
            transport: NAME,
            role,
            key: key.as_str().to_owned(),
            detail: format!("{e:?}"),
        };
        let data = self
            .node
            .service_builder(&name)
            .publish_subscribe::<[u8]>()
            .enable_safe_overflow(true)
            .subscriber_max_buffer_size(self.limits.subscriber_buffer)
            .history_size(0)
            .max_publishers(self.limits.max_publishers)
            .max_subscribers(self.limits.max_subscribers)
            .open_or_create()
            .map_err(|e| err(&e))?;
        let wake = self
            .node
            .service_builder(&name)
            .event()
            .max_notifiers(self.limits.max_publishers)
            .max_listeners(self.limits.max_subscribers)
            .open_or_create()
            .map_err(|e| err(&e))?;
        Ok(Services { data, wake })
    }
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

    fn publisher(
        &self,
        key: &KeyExpr,
        _encoding: &str,
    ) -> Result<IceoryxPublisher, TransportError> {
        let services = self.services(key, "publisher")?;
        let err = |e: &dyn std::fmt::Debug| declare_err("publisher", key, e);
        let publisher = services
            .data
            .publisher_builder()
            .initial_max_slice_len(512)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| err(&e))?;
        let notifier = services
            .wake
            .notifier_builder()
            .create()
            .map_err(|e| err(&e))?;
        Ok(IceoryxPublisher {
            key: key.as_str().to_owned(),
            max_payload: self.limits.max_payload,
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
