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

/// A change in the presence seen by a watcher.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PresenceEvent {
    /// A token on this key was announced (or was already there when the
    /// watch started).
    Appeared(String),
    /// The token on this key was dropped, or its process is gone.
    Vanished(String),
}

/// Presence on the mesh: who is there, by key.
///
/// A process announces itself with tokens
/// (`softmesh/<site>/alive/<host>/<node>/<device>`) that live until they
/// are dropped (or the process dies or loses the mesh); any process watches
/// the tokens under a key expression.
pub trait Discovery: Send + Sync {
    /// An announced presence; dropping it withdraws the token.
    type Token: Send;
    /// A running watch; dropping it stops the events.
    type Watch: PresenceWatch;

    /// Announces presence on an exact key until the token is dropped.
    fn announce(&self, key: &KeyExpr) -> Result<Self::Token, TransportError>;

    /// Watches the tokens under `keys` (wildcards allowed). Returns once
    /// the tokens already there are known (as far as the mesh answers
    /// within a short bound); `on_change` is called for each of them
    /// ([`PresenceEvent::Appeared`]) and then for every later change, one
    /// call at a time, on the transport's own thread: it must not block.
    fn watch(
        &self,
        keys: &KeyExpr,
        on_change: impl Fn(&PresenceEvent) + Send + Sync + 'static,
    ) -> Result<Self::Watch, TransportError>;

    /// Waits up to `timeout` until this process is linked to any other
    /// (a router or a peer); whether it is.
    fn wait_for_link(&self, timeout: Duration) -> bool;
}

/// The tokens a [`Discovery::watch`] sees now.
pub trait PresenceWatch: Send {
    /// The keys of the tokens alive now, sorted.
    fn present(&self) -> Vec<String>;
}

/// A query as its server sees it: `<key_expr>?<parameters>`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct QueryRequest {
    /// The key expression asked for (wildcards allowed).
    pub key_expr: String,
    /// The selector's parameters as sent, e.g. `at=-0.5;format=json`
    /// (empty when there are none).
    pub parameters: String,
}

impl QueryRequest {
    /// Whether the query asks for `key` (its key expression intersects it).
    pub fn asks_for(&self, key: &KeyExpr) -> bool {
        crate::key_match::intersects(&self.key_expr, key.as_str())
    }
}

/// One answer to a query.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct QueryReply {
    /// The exact key the data is for.
    pub key: String,
    /// The encoded data.
    pub payload: Vec<u8>,
    /// The payload's encoding name (from the codec), e.g.
    /// `softmesh.JointPose` or its JSON form.
    pub encoding: String,
    /// How old the data behind the reply is, ns (sent as the attachment
    /// `age_ns=<n>` over Zenoh, what non-Rust clients read).
    pub age_ns: Option<u64>,
}

/// What a query got back before it completed or timed out.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Replies {
    /// The answers, in arrival order.
    pub answers: Vec<QueryReply>,
    /// The error replies (a server's reason why it could not answer).
    pub errors: Vec<String>,
}

/// A server's handler: the answers to one query, or why there are none
/// (sent to the asker as an error reply).
pub type QueryResult = Result<Vec<QueryReply>, String>;

/// Asking for state and serving it.
pub trait Query: Send + Sync {
    /// A declared server; dropping it stops serving.
    type Server: Send;

    /// Serves queries on `keys` (wildcards allowed): `handler` is called
    /// for each query, on the transport's own thread, and its answers (or
    /// its error) are sent back. A handler with no answers should say why
    /// with an error rather than reply nothing.
    fn serve(
        &self,
        keys: &KeyExpr,
        handler: impl Fn(&QueryRequest) -> QueryResult + Send + Sync + 'static,
    ) -> Result<Self::Server, TransportError>;

    /// Asks `keys` with `parameters` (e.g. `at=-0.5`, or empty) and
    /// collects the replies until every server has answered or `timeout`
    /// has passed. No server is not an error: the replies are empty.
    fn get(
        &self,
        keys: &KeyExpr,
        parameters: &str,
        timeout: Duration,
    ) -> Result<Replies, TransportError>;
}
