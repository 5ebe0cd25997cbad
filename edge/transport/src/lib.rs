//! softmesh transport: how processes find, feed and ask each other.
//!
//! Three small roles, in the mesh's terms:
//!
//! - **publish/subscribe** ([`Transport`], [`Publisher`], [`Subscriber`]):
//!   opaque payloads (the schema codec's bytes) on exact keys
//!   (`softmesh/<site>/raw/<device>/<sensor>`); Zenoh also accepts wildcard
//!   subscriptions;
//! - **discovery** ([`Discovery`], [`PresenceWatch`]): a process announces
//!   itself with tokens (`softmesh/<site>/alive/<host>/<node>/<device>`)
//!   that live until dropped, and watches the tokens under a key
//!   expression: the set alive now and [`PresenceEvent`]s as they appear
//!   and vanish;
//! - **query** ([`Query`]): a process serves a key expression with a
//!   handler that gets each [`QueryRequest`] (its key expression and the
//!   selector's parameters, e.g. `at=-0.5;format=json`) and returns
//!   [`QueryReply`]s (key, payload, encoding, age) or an error; any process
//!   `get`s with a timeout and collects the [`Replies`].
//!
//! Two implementations: [`zenoh_bus::ZenohTransport`] implements all three,
//! across machines (and between processes on one host when shared memory is
//! not wanted); [`shm::IceoryxTransport`] implements publish/subscribe only,
//! for co-located processes over iceoryx2 shared memory (presence and
//! queries always go over Zenoh). The conformance suite in
//! `tests/conformance.rs` runs the same publish/subscribe checks against
//! both, and the discovery and query checks against Zenoh.
//!
//! No other softmesh crate names `zenoh::`: Zenoh's types stay behind these
//! roles ([`key_match`] holds the key expression rules callers need).

mod api;
mod error;
pub mod key_match;
pub mod mesh;
pub mod security;
pub mod shm;
mod zenoh_args;
pub mod zenoh_bus;

pub use api::{
    Discovery, Envelope, PresenceEvent, PresenceWatch, Publisher, Query, QueryReply, QueryRequest,
    QueryResult, Replies, Subscriber, Transport,
};
pub use error::TransportError;
pub use mesh::{Fanout, MeshError, MeshOutput, MeshStats, RetryPolicy};
pub use zenoh_args::ZenohArgs;
pub use zenoh_bus::{ZenohMode, ZenohSettings, ZenohTransport, RECONNECT_RETRY};

/// Nanoseconds since the Unix epoch, now.
pub fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// This machine's host name as a key segment: what liveliness tokens
/// announce, so a consumer can tell a co-located agent from a remote one.
pub fn local_host() -> String {
    let name = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::env::var("HOSTNAME"))
        .unwrap_or_else(|_| "localhost".to_owned());
    softmesh_schema::keys::to_segment(name.trim())
}

/// Logs to stderr for every softmesh process: `RUST_LOG` if set, else
/// `default_filter`; colours only on a terminal.
pub fn init_logging(default_filter: &str) {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| default_filter.into()),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
}
