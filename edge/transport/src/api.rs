//! The transport abstraction.

use std::time::Duration;

use softmesh_schema::KeyExpr;

use crate::TransportError;

/// One received message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Envelope {
    /// The exact key it was published on.
    pub key: String,
    /// The encoded message (schema codec bytes).
    pub payload: Vec<u8>,
    /// When this process received it, ns since the Unix epoch.
    pub received_ns: u64,
}

/// A way to move payloads between processes.
///
/// Implementations are cheap to share (`Send + Sync`); publishers and
/// subscribers are declared per key and live until dropped.
pub trait Transport: Send + Sync {
    type Publisher: Publisher;
    type Subscriber: Subscriber;

    /// Short name for logs: `zenoh` or `iceoryx2`.
    fn name(&self) -> &'static str;

    /// Declares a publisher on an exact key. `encoding` names the payload's
    /// schema (from the codec); transports that can carry it do.
    fn publisher(&self, key: &KeyExpr, encoding: &str) -> Result<Self::Publisher, TransportError>;

    /// Declares a subscriber. Wildcards (`*`, `**`) only where
    /// [`Transport::supports_wildcards`].
    fn subscriber(&self, key: &KeyExpr) -> Result<Self::Subscriber, TransportError>;

    /// Whether `subscriber` accepts wildcard key expressions.
    fn supports_wildcards(&self) -> bool;
}

/// Sends payloads on one key.
pub trait Publisher: Send + Sync {
    /// Publishes one payload. Never blocks on slow subscribers: a full
    /// subscriber queue drops the oldest data of that subscriber.
    fn publish(&self, payload: &[u8]) -> Result<(), TransportError>;
    /// Like [`Publisher::publish`], for a payload the caller gives away:
    /// transports that send owned buffers take it without a copy.
    fn publish_owned(&self, payload: Vec<u8>) -> Result<(), TransportError> {
        self.publish(&payload)
    }
    /// The key this publisher sends on.
    fn key(&self) -> &str;
}

/// Receives payloads on one key expression, in publication order per publisher.
pub trait Subscriber: Send {
    /// The next message if one is waiting, without blocking.
    fn try_recv(&mut self) -> Result<Option<Envelope>, TransportError>;
    /// The next message, waiting at most `timeout`.
    fn recv_timeout(&mut self, timeout: Duration) -> Result<Option<Envelope>, TransportError>;
}
