//! A second mesh on the same names: other live processes publishing a
//! key's service.
//!
//! Within one mesh every shared-memory key has one publisher: the edge
//! agent that owns the device (or the fusion process for its outputs).
//! Another live node publishing the same service is a second mesh on this
//! host with the same site and domain (or two agents claiming one device):
//! their samples would mix. iceoryx2 lists a service's publishers with the
//! node each belongs to (`dynamic_config().list_publishers`) and tells a
//! live node from a dead one (`Node::list`), which is all this needs.

use std::collections::BTreeSet;

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use softmesh_schema::KeyExpr;

use super::{IceoryxTransport, Ipc, NAME};
use crate::TransportError;

impl IceoryxTransport {
    /// How many live iceoryx2 nodes other than this transport's own publish
    /// on `key` now (the service is opened, or created, to look). Dead
    /// nodes' publishers, not yet cleaned up, do not count.
    pub fn other_publishers(&self, key: &KeyExpr) -> Result<usize, TransportError> {
        let services = self.services(key, "publisher census")?;
        let own = *self.node.id();
        let mut nodes = BTreeSet::new();
        services.data.dynamic_config().list_publishers(|publisher| {
            if publisher.node_id != own {
                nodes.insert(publisher.node_id);
            }
            CallbackProgression::Continue
        });
        if nodes.is_empty() {
            return Ok(0);
        }
        let mut alive = 0;
        Node::<Ipc>::list(self.node.config(), |state| {
            if let NodeState::Alive(node) = &state {
                alive += usize::from(nodes.contains(node.id()));
            }
            CallbackProgression::Continue
        })
        .map_err(|e| TransportError::Declare {
            transport: NAME,
            role: "publisher census",
            key: key.as_str().to_owned(),
            detail: format!("listing the iceoryx2 nodes: {e:?}"),
        })?;
        Ok(alive)
    }
}

/// Watches a process's shared-memory keys for a second mesh on the same
/// names: warns once per key (naming it and the remedy) and counts the keys.
#[derive(Debug)]
pub struct OtherMeshWatch {
    /// The keys looked at, and how many other live nodes may publish each
    /// within this mesh (0 for a key this process publishes; 1 for a key
    /// this process takes from its agent).
    keys: Vec<(KeyExpr, usize)>,
    /// Keys another mesh was seen on, so far.
    seen: BTreeSet<KeyExpr>,
}

impl OtherMeshWatch {
    /// Watches `keys`, each with the number of other publishers its own
    /// mesh has on it.
    pub fn new(keys: Vec<(KeyExpr, usize)>) -> Self {
        Self {
            keys,
            seen: BTreeSet::new(),
        }
    }

    /// Looks at every key once; returns the keys that have more publishers
    /// now than their mesh has. The first time a key does, a warning names
    /// it and the remedy. A key that cannot be looked at is skipped (its
    /// publisher or subscriber reports that failure itself).
    pub fn check(&mut self, shm: &IceoryxTransport, mesh: &str) -> Vec<KeyExpr> {
        let keys = std::mem::take(&mut self.keys);
        let crowded = self.check_keys(shm, mesh, &keys);
        self.keys = keys;
        crowded
    }

    /// [`OtherMeshWatch::check`] on `keys` instead of the watched ones
    /// (for a process whose keys change, as routes do).
    pub fn check_keys(
        &mut self,
        shm: &IceoryxTransport,
        mesh: &str,
        keys: &[(KeyExpr, usize)],
    ) -> Vec<KeyExpr> {
        let mut crowded = Vec::new();
        for (key, own) in keys {
            let Ok(others) = shm.other_publishers(key) else {
                continue;
            };
            if others <= *own {
                continue;
            }
            if self.seen.insert(key.clone()) {
                tracing::warn!(
                    key = key.as_str(),
                    publishers = others,
                    expected = own,
                    "a second mesh publishes {key} on this host's shared memory ({mesh} on both): \
                     its samples would mix with this mesh's. Give each mesh its own domain \
                     (--domain, `domain = ...` in the config, or SOFTMESH_DOMAIN)"
                );
            }
            crowded.push(key.clone());
        }
        crowded
    }

    /// How many keys another mesh was seen on so far.
    pub fn keys_seen(&self) -> u64 {
        self.seen.len() as u64
    }
}
