//! Publishing schema messages onto the mesh: a message goes to Zenoh (tagged
//! with its schema and version) and, when asked, to the iceoryx2 service of
//! the same key for co-located consumers. Publishers are declared on first
//! use of a key and cached.

use std::collections::HashMap;

use softmesh_schema::codec::{self, AnyMessage, MessageKind, WireMessage};
use softmesh_schema::KeyExpr;

use crate::shm::IceoryxTransport;
use crate::zenoh_bus::ZenohPublisher;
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

/// The two transports a process publishes on (either may be off).
pub struct MeshOutput {
    site: String,
    zenoh: Option<ZenohTransport>,
    shm: Option<IceoryxTransport>,
    publishers: HashMap<String, KeyPublishers>,
}

struct KeyPublishers {
    zenoh: Option<ZenohPublisher>,
    shm: Option<<IceoryxTransport as Transport>::Publisher>,
}

impl MeshOutput {
    pub fn new(site: &str, zenoh: Option<ZenohTransport>, shm: Option<IceoryxTransport>) -> Self {
        Self {
            site: site.to_owned(),
            zenoh,
            shm,
            publishers: HashMap::new(),
        }
    }

    /// The Zenoh session, when Zenoh is on.
    pub fn zenoh(&self) -> Option<&ZenohTransport> {
        self.zenoh.as_ref()
    }

    /// The site every key of this output belongs to.
    pub fn site(&self) -> &str {
        &self.site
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
        self.publish_owned(key, M::KIND, bytes, fanout)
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
        self.publish_owned(key, message.kind(), bytes, fanout)
    }

    /// Publishes the encoded bytes of a message of `kind`, giving them
    /// away: Zenoh sends them as they are, without a copy.
    fn publish_owned(
        &mut self,
        key: &KeyExpr,
        kind: MessageKind,
        bytes: Vec<u8>,
        fanout: Fanout,
    ) -> Result<(), MeshError> {
        let publishers = self.publishers_for(key, kind, fanout)?;
        // Shared memory first: its co-located consumers are the ones that
        // close fast loops. A failure on one transport does not keep the
        // message from the other; the first failure is returned.
        let shm = publishers.shm.as_ref().map(|p| p.publish(&bytes));
        let zenoh = publishers.zenoh.as_ref().map(|p| p.publish_owned(bytes));
        shm.unwrap_or(Ok(()))?;
        zenoh.unwrap_or(Ok(()))?;
        Ok(())
    }

    fn publishers_for(
        &mut self,
        key: &KeyExpr,
        kind: MessageKind,
        fanout: Fanout,
    ) -> Result<&KeyPublishers, TransportError> {
        if !self.publishers.contains_key(key.as_str()) {
            let encoding = codec::encoding_name_of(kind);
            let zenoh = match (&self.zenoh, fanout.zenoh) {
                (Some(z), true) => Some(z.publisher(key, &encoding)?),
                _ => None,
            };
            let shm = match (&self.shm, fanout.shm) {
                (Some(s), true) => Some(s.publisher(key, &encoding)?),
                _ => None,
            };
            self.publishers
                .insert(key.as_str().to_owned(), KeyPublishers { zenoh, shm });
        }
        Ok(&self.publishers[key.as_str()])
    }
}
