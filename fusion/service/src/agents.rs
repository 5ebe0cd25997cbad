//! The site's edge agents, from their liveliness tokens
//! (`softmesh/<site>/alive/<host>/<node>/<device>`), kept up to date by a
//! liveliness subscriber so the fusion loop reads them without waiting on
//! the network.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use softmesh_schema::keys::{self, AliveToken};
use softmesh_schema::Mesh;
use softmesh_transport::{TransportError, ZenohTransport};
use tracing::warn;
use zenoh::sample::SampleKind;
use zenoh::Wait;

/// The live tokens of a site, by key.
pub struct AgentDirectory {
    tokens: Arc<Mutex<BTreeMap<String, AliveToken>>>,
    _subscriber: zenoh::pubsub::Subscriber<()>,
}

/// How long the start-up query for the tokens already there may take.
const FIRST_QUERY: Duration = Duration::from_millis(300);

impl AgentDirectory {
    /// Subscribes to the site's tokens (appearing and disappearing), after
    /// one query for those already declared, so the first routing decision
    /// already knows them.
    pub fn watch(zenoh: &ZenohTransport, mesh: &Mesh) -> Result<Self, TransportError> {
        let selector = keys::alive_all(mesh).map_err(|e| TransportError::Key {
            transport: "zenoh",
            key: String::new(),
            detail: e.to_string(),
        })?;
        let tokens = Arc::new(Mutex::new(BTreeMap::new()));
        let kept = tokens.clone();
        let subscriber = zenoh
            .session()
            .liveliness()
            .declare_subscriber(selector.as_str().to_owned())
            .callback(move |sample| {
                let key = sample.key_expr().as_str();
                let mut tokens = lock(&kept);
                match sample.kind() {
                    SampleKind::Put => {
                        if let Ok(token) = keys::parse_alive(key) {
                            tokens.insert(key.to_owned(), token);
                        }
                    }
                    SampleKind::Delete => {
                        tokens.remove(key);
                    }
                }
            })
            .wait()
            .map_err(|e| TransportError::Declare {
                transport: "zenoh",
                role: "liveliness subscriber",
                key: selector.as_str().to_owned(),
                detail: e.to_string(),
            })?;
        let directory = Self {
            tokens,
            _subscriber: subscriber,
        };
        directory.query_existing(zenoh, selector.as_str());
        Ok(directory)
    }

    fn query_existing(&self, zenoh: &ZenohTransport, selector: &str) {
        let replies = match zenoh
            .session()
            .liveliness()
            .get(selector.to_owned())
            .timeout(FIRST_QUERY)
            .wait()
        {
            Ok(replies) => replies,
            Err(e) => {
                warn!(error = %e, "liveliness query failed; agents will be learnt as they announce");
                return;
            }
        };
        while let Ok(reply) = replies.recv() {
            if let Ok(sample) = reply.result() {
                let key = sample.key_expr().as_str();
                if let Ok(token) = keys::parse_alive(key) {
                    lock(&self.tokens).insert(key.to_owned(), token);
                }
            }
        }
    }

    /// The tokens alive now.
    pub fn tokens(&self) -> Vec<AliveToken> {
        lock(&self.tokens).values().cloned().collect()
    }
}

fn lock<T>(mutex: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    mutex.lock().unwrap_or_else(|p| p.into_inner())
}
