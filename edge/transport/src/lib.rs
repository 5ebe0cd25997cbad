//! softmesh transport: how samples move between processes.
//!
//! One small trait, [`Transport`], with two implementations:
//! [`zenoh_bus::ZenohTransport`] across machines (and between processes on
//! one host when shared memory is not wanted) and [`shm::IceoryxTransport`]
//! for co-located processes over iceoryx2 shared memory. Both carry opaque
//! payloads (the schema codec's bytes) on exact keys
//! (`softmesh/<site>/raw/<device>/<sensor>`); Zenoh also accepts wildcard
//! subscriptions. The conformance suite in `tests/conformance.rs` runs the
//! same checks against both.
//!
//! Zenoh-only features (liveliness tokens, queryables, `get`) are used by the
//! processes directly through [`zenoh_bus::ZenohTransport::session`].

mod api;
mod error;
pub mod mesh;
pub mod shm;
pub mod zenoh_bus;

pub use api::{Envelope, Publisher, Subscriber, Transport};
pub use error::TransportError;
pub use mesh::{Fanout, MeshError, MeshOutput, MeshStats, RetryPolicy};
pub use zenoh_bus::{ZenohMode, ZenohSettings, ZenohTransport};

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
