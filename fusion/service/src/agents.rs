//! The site's edge agents, from their presence tokens
//! (`softmesh/<site>/alive/<host>/<node>/<device>`), kept up to date by a
//! presence watch so the fusion loop reads them without waiting on the
//! network.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use softmesh_schema::keys::{self, AliveToken};
use softmesh_schema::Mesh;
use softmesh_transport::{Discovery, PresenceWatch, TransportError, ZenohTransport};

/// The live tokens of a site.
pub struct AgentDirectory {
    watch: <ZenohTransport as Discovery>::Watch,
    /// Tokens that appeared or vanished so far.
    changes: Arc<AtomicU64>,
}

impl AgentDirectory {
    /// Watches the site's tokens (appearing and vanishing); returns once
    /// those already declared are known, so the first routing decision
    /// already has them.
    pub fn watch(zenoh: &ZenohTransport, mesh: &Mesh) -> Result<Self, TransportError> {
        let selector = keys::alive_all(mesh).map_err(|e| TransportError::Key {
            transport: "zenoh",
            key: String::new(),
            detail: e.to_string(),
        })?;
        let changes = Arc::new(AtomicU64::new(0));
        let counter = changes.clone();
        let watch = zenoh.watch(&selector, move |_| {
            counter.fetch_add(1, Ordering::Relaxed);
        })?;
        Ok(Self { watch, changes })
    }

    /// How many tokens appeared or vanished since the watch began: a
    /// caller that saw another number re-decides its routes.
    pub fn changes(&self) -> u64 {
        self.changes.load(Ordering::Relaxed)
    }

    /// The tokens alive now, by key; keys that are not agent tokens are
    /// left out.
    pub fn tokens(&self) -> Vec<AliveToken> {
        self.watch
            .present()
            .iter()
            .filter_map(|key| keys::parse_alive(key).ok())
            .collect()
    }
}
