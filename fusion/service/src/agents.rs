//! The site's edge agents, from their presence tokens
//! (`softmesh/<site>/alive/<host>/<node>/<device>`), kept up to date by a
//! presence watch so the fusion loop reads them without waiting on the
//! network.

use softmesh_schema::keys::{self, AliveToken};
use softmesh_transport::{Discovery, PresenceWatch, TransportError, ZenohTransport};

/// The live tokens of a site.
pub struct AgentDirectory {
    watch: <ZenohTransport as Discovery>::Watch,
}

impl AgentDirectory {
    /// Watches the site's tokens (appearing and vanishing); returns once
    /// those already declared are known, so the first routing decision
    /// already has them.
    pub fn watch(zenoh: &ZenohTransport, site: &str) -> Result<Self, TransportError> {
        let selector = keys::alive_all(site).map_err(|e| TransportError::Key {
            transport: "zenoh",
            key: String::new(),
            detail: e.to_string(),
        })?;
        let watch = zenoh.watch(&selector, |_| {})?;
        Ok(Self { watch })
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
