//! Transport errors.

/// Why a transport operation failed.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// The transport could not be opened (bad endpoint, no shared memory…).
    #[error("cannot open {transport}: {detail}")]
    Open {
        transport: &'static str,
        detail: String,
    },
    /// A key is not valid for this transport.
    #[error("{transport} cannot use key {key:?}: {detail}")]
    Key {
        transport: &'static str,
        key: String,
        detail: String,
    },
    /// Declaring a publisher or subscriber failed.
    #[error("{transport} cannot declare a {role} on {key}: {detail}")]
    Declare {
        transport: &'static str,
        role: &'static str,
        key: String,
        detail: String,
    },
    /// Sending failed.
    #[error("{transport} cannot publish on {key}: {detail}")]
    Publish {
        transport: &'static str,
        key: String,
        detail: String,
    },
    /// Receiving failed for good (the session closed).
    #[error("{transport} subscriber on {key} failed: {detail}")]
    Receive {
        transport: &'static str,
        key: String,
        detail: String,
    },
    /// A payload larger than the transport's bound.
    #[error("payload of {len} bytes exceeds the {max}-byte limit of {transport}")]
    TooLarge {
        transport: &'static str,
        len: usize,
        max: usize,
    },
    /// A query could not be sent.
    #[error("{transport} cannot send the query {selector}: {detail}")]
    Query {
        transport: &'static str,
        selector: String,
        detail: String,
    },
}
