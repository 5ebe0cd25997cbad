//! The iceoryx2 shared-memory implementation of [`Transport`], for
//! processes on one host.
//!
//! Each key is one publish-subscribe service of byte slices (the schema
//! codec's bytes) plus an event service of the same name that wakes
//! subscribers, so a waiting subscriber sleeps instead of spinning. Many
//! subscriptions can share one waiting thread ([`SubscriptionWaiter`],
//! `waiter.rs`).
//!
//! Every sample carries its publisher's sequence number (the service's
//! user header): a subscriber whose buffer was full lost the oldest
//! samples to newer ones (iceoryx2's safe overflow), and the gap in the
//! sequence says how many; each subscriber counts them
//! ([`IceoryxSubscriber::overflow`]) from the first sample it receives of
//! each publisher (what a publisher sent before that cannot be told from
//! what it sent before the subscriber existed).
//!
//! Services and publishers are sized by the key and the payload kind
//! ([`ShmLimits`], see `limits.rs`); what dead processes left behind is
//! removed when the transport opens and before a failed service is tried
//! again (`cleanup.rs`, counted in [`IceoryxTransport::stats`]).

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use iceoryx2::identifiers::UniquePublisherId;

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
mod waiter;

pub use cleanup::ShmStats;
pub use foreign::OtherMeshWatch;
pub use limits::{ServiceLimits, ShmLimits};
pub use waiter::{AttachmentId, SubscriptionWaiter};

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
        .user_header::<Sequence>()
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

/// The user header of every sample: its publisher's sequence number, from
/// 0, one per sample sent.
type Sequence = u64;

struct Services {
    data: iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, [u8], Sequence>,
    wake: iceoryx2::service::port_factory::event::PortFactory<Ipc>,
}

/// Publishes on one key through shared memory.
pub struct IceoryxPublisher {
    key: String,
    max_payload: usize,
    publisher: RawPublisher<Ipc, [u8], Sequence>,
    notifier: Notifier<Ipc>,
    /// The sequence number of the next sample.
    next_sequence: AtomicU64,
    _services: Services,
}

/// Receives from shared memory, sleeping on the key's event service (or,
/// made by [`IceoryxTransport::polling_subscriber`], only polled).
pub struct IceoryxSubscriber {
    reader: ShmReader,
    /// `None` for a polling subscriber: publishers then have no listener to
    /// signal on this key for it.
    listener: Option<Listener<Ipc>>,
}

/// How many samples a subscriber lost because its buffer was full (the
/// publisher overwrote the oldest): shared with whoever reports it.
#[derive(Debug, Clone, Default)]
pub struct OverflowCount(Arc<AtomicU64>);

impl OverflowCount {
    /// Samples lost so far.
    pub fn get(&self) -> u64 {
        self.0.load(Ordering::Relaxed)
    }

    fn add(&self, lost: u64) {
        self.0.fetch_add(lost, Ordering::Relaxed);
    }
}

/// The data side of a subscription: copies samples out of shared memory
/// and counts the ones its publishers overwrote before it took them.
struct ShmReader {
    key: String,
    subscriber: RawSubscriber<Ipc, [u8], Sequence>,
    sequences: PublisherSequences,
    owner: PublisherOwner,
    counters: Arc<Counters>,
    overflow: OverflowCount,
    /// The last receive failed (logged once by whoever drains it).
    failing: bool,
    _services: Services,
}

/// The newest sequence number seen from each publisher of a key.
#[derive(Debug, Default)]
struct PublisherSequences {
    /// Most recently heard last; a restarted publisher is a new one.
    newest: Vec<(UniquePublisherId, Sequence)>,
}

/// Publishers remembered per subscription: a key has a few at once (see
/// [`ServiceLimits::max_publishers`]) plus the dead ones they replaced.
const REMEMBERED_PUBLISHERS: usize = 16;

impl PublisherSequences {
    /// Records `sequence` from `origin`; returns how many of its samples
    /// were skipped since the last one seen (none for a first sample or a
    /// repeat).
    fn observe(&mut self, origin: UniquePublisherId, sequence: Sequence) -> u64 {
        let Some(i) = self.newest.iter().position(|(id, _)| *id == origin) else {
            if self.newest.len() == REMEMBERED_PUBLISHERS {
                self.newest.remove(0);
            }
            self.newest.push((origin, sequence));
            return 0;
        };
        let (_, last) = self.newest.remove(i);
        self.newest.push((origin, sequence.max(last)));
        sequence.saturating_sub(last).saturating_sub(1)
    }
}

/// How long the publisher a subscription follows must have been silent
/// before another publisher's samples are taken instead (an agent that
/// restarted: its new publisher is another one).
pub const OWNER_SILENCE: Duration = Duration::from_millis(500);

/// The one publisher a subscription takes samples from. Within one mesh a
/// key has one publisher; a second one sending while the first still does
/// is a second mesh on the same names (two demos told the same site), whose
/// samples must not mix in during the moment before the fusion process's
/// census moves the device to Zenoh.
#[derive(Debug)]
struct PublisherOwner<Id = UniquePublisherId> {
    /// The publisher followed and when it last sent (host ns).
    followed: Option<(Id, u64)>,
}

impl<Id> Default for PublisherOwner<Id> {
    fn default() -> Self {
        Self { followed: None }
    }
}

impl<Id: PartialEq + Copy> PublisherOwner<Id> {
    /// Whether a sample from `origin` received at `now_ns` is taken: from
    /// the publisher followed, or from another once the followed one was
    /// silent for [`OWNER_SILENCE`] (which it then follows).
    fn admits(&mut self, origin: Id, now_ns: u64) -> bool {
        match self.followed {
            Some((followed, last_ns))
                if followed != origin
                    && now_ns.saturating_sub(last_ns) < OWNER_SILENCE.as_nanos() as u64 =>
            {
                false
            }
            _ => {
                self.followed = Some((origin, now_ns));
                true
            }
        }
    }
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
            reader: ShmReader::new(key, subscriber, services, self.counters.clone()),
            listener: None,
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
            next_sequence: AtomicU64::new(0),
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
            reader: ShmReader::new(key, subscriber, services, self.counters.clone()),
            listener: Some(listener),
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
        let mut sample = self
            .publisher
            .loan_slice_uninit(payload.len())
            .map_err(|e| err(&e))?;
        *sample.user_header_mut() = self.next_sequence.fetch_add(1, Ordering::Relaxed);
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

impl ShmReader {
    fn new(
        key: &KeyExpr,
        subscriber: RawSubscriber<Ipc, [u8], Sequence>,
        services: Services,
        counters: Arc<Counters>,
    ) -> Self {
        Self {
            key: key.as_str().to_owned(),
            subscriber,
            sequences: PublisherSequences::default(),
            owner: PublisherOwner::default(),
            counters,
            overflow: OverflowCount::default(),
            failing: false,
            _services: services,
        }
    }

    /// The oldest sample held from the publisher this subscription
    /// follows ([`PublisherOwner`]; another's are dropped, counted and
    /// logged once), copied out; samples its publisher sent before it and
    /// this subscriber never got are counted as overflow.
    fn receive(&mut self) -> Result<Option<Envelope>, TransportError> {
        loop {
            match self.subscriber.receive() {
                Ok(Some(sample)) if !self.owner.admits(sample.origin(), now_ns()) => {
                    if self.counters.snapshot().foreign_samples == 0 {
                        warn!(
                            key = %self.key,
                            "iceoryx2: samples of a second publisher on this key dropped \
                             (a second mesh with the same site and domain on this host?)"
                        );
                    }
                    self.counters.dropped_foreign();
                }
                other => return self.take(other),
            }
        }
    }

    fn take(
        &mut self,
        received: Result<
            Option<iceoryx2::sample::Sample<Ipc, [u8], Sequence>>,
            iceoryx2::port::ReceiveError,
        >,
    ) -> Result<Option<Envelope>, TransportError> {
        match received {
            Ok(Some(sample)) => {
                let lost = self
                    .sequences
                    .observe(sample.origin(), *sample.user_header());
                if lost > 0 {
                    self.overflow.add(lost);
                }
                Ok(Some(Envelope {
                    key: self.key.clone(),
                    payload: sample.payload().to_vec(),
                    received_ns: now_ns(),
                }))
            }
            Ok(None) => Ok(None),
            Err(e) => Err(TransportError::Receive {
                transport: NAME,
                key: self.key.clone(),
                detail: format!("{e:?}"),
            }),
        }
    }
}

impl IceoryxSubscriber {
    /// The key this subscriber receives.
    pub fn key(&self) -> &str {
        &self.reader.key
    }

    /// Samples this subscriber lost so far because its buffer was full
    /// when newer ones came (iceoryx2 overwrote the oldest); the handle
    /// keeps counting after the subscriber moves to another thread.
    pub fn overflow(&self) -> OverflowCount {
        self.reader.overflow.clone()
    }

    fn receive(&mut self) -> Result<Option<Envelope>, TransportError> {
        self.reader.receive()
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
                            key: self.reader.key.clone(),
                            detail: format!("{e:?}"),
                        })?;
                }
                None => std::thread::sleep(left.min(POLLING_STEP)),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn a_second_publisher_is_refused_while_the_followed_one_still_sends() {
        let mut owner = PublisherOwner::<u32>::default();
        assert!(owner.admits(1, 0), "the first publisher heard is followed");
        assert!(owner.admits(1, 10 * MS));
        assert!(!owner.admits(2, 20 * MS), "a second mesh's sample");
        assert!(owner.admits(1, 30 * MS), "the followed one goes on");
        assert!(!owner.admits(2, 30 * MS + OWNER_SILENCE.as_nanos() as u64 - 1));
    }

    #[test]
    fn another_publisher_is_followed_once_the_first_fell_silent() {
        let mut owner = PublisherOwner::<u32>::default();
        assert!(owner.admits(1, 0));
        let later = OWNER_SILENCE.as_nanos() as u64;
        assert!(
            owner.admits(2, later),
            "an agent restarted: its new publisher is taken"
        );
        assert!(!owner.admits(1, later + MS), "and followed from then on");
    }
}
