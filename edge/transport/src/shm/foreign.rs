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

use std::collections::{BTreeSet, HashMap};

use iceoryx2::identifiers::UniqueNodeId;
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use softmesh_schema::KeyExpr;
use tracing::{debug, warn};

use super::{IceoryxTransport, Ipc, Services, NAME};
use crate::TransportError;

impl IceoryxTransport {
    /// How many live iceoryx2 nodes other than this transport's own publish
    /// on `key` now (the service is opened, or created, to look). Dead
    /// nodes' publishers, not yet cleaned up, do not count.
    pub fn other_publishers(&self, key: &KeyExpr) -> Result<usize, TransportError> {
        let services = self.services(key, "publisher census")?;
        let nodes = self.other_publisher_nodes(&services);
        self.alive_among(key, &nodes)
    }

    /// The nodes other than this transport's own with a publisher on the
    /// service (alive or not): a read of the service's shared memory.
    fn other_publisher_nodes(&self, services: &Services) -> BTreeSet<UniqueNodeId> {
        let own = *self.node.id();
        let mut nodes = BTreeSet::new();
        services.data.dynamic_config().list_publishers(|publisher| {
            if publisher.node_id != own {
                nodes.insert(publisher.node_id);
            }
            CallbackProgression::Continue
        });
        nodes
    }

    /// How many of `nodes` are alive (one listing of the host's nodes).
    fn alive_among(
        &self,
        key: &KeyExpr,
        nodes: &BTreeSet<UniqueNodeId>,
    ) -> Result<usize, TransportError> {
        Ok(self.alive_nodes(key, nodes)?.len())
    }

    /// Those of `nodes` that are alive (one listing of the host's nodes;
    /// `key` names the look in an error).
    fn alive_nodes(
        &self,
        key: &KeyExpr,
        nodes: &BTreeSet<UniqueNodeId>,
    ) -> Result<BTreeSet<UniqueNodeId>, TransportError> {
        let mut alive = BTreeSet::new();
        if nodes.is_empty() {
            return Ok(alive);
        }
        Node::<Ipc>::list(self.node.config(), |state| {
            if let NodeState::Alive(node) = &state {
                if nodes.contains(node.id()) {
                    alive.insert(*node.id());
                }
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
/// names: warns once (naming the first key and the remedy) and counts the
/// keys. Each key's service is opened once and kept, so a look is a read
/// of shared memory, and the host's nodes are listed only when a key has
/// more publishers than its mesh.
pub struct OtherMeshWatch {
    /// The keys looked at, and how many other live nodes may publish each
    /// within this mesh (0 for a key this process publishes; 1 for a key
    /// this process takes from its agent).
    keys: Vec<(KeyExpr, usize)>,
    /// Keys another mesh was seen on, so far.
    seen: BTreeSet<KeyExpr>,
    opened: HashMap<KeyExpr, Services>,
}

impl std::fmt::Debug for OtherMeshWatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OtherMeshWatch")
            .field("keys", &self.keys)
            .field("seen", &self.seen)
            .finish_non_exhaustive()
    }
}

impl OtherMeshWatch {
    /// Watches `keys`, each with the number of other publishers its own
    /// mesh has on it. Use one watch with one transport.
    pub fn new(keys: Vec<(KeyExpr, usize)>) -> Self {
        Self {
            keys,
            seen: BTreeSet::new(),
            opened: HashMap::new(),
        }
    }

    /// Looks at every watched key once; returns the keys that have more
    /// publishers now than their mesh has. The first key that does is
    /// warned about with the remedy. A key that cannot be looked at is
    /// skipped (its publisher or subscriber reports that failure itself).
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
        // Keys with more publishing nodes than their mesh has, alive or not.
        let mut suspects = Vec::new();
        for (key, own) in keys {
            let services = match self.opened.get(key) {
                Some(services) => services,
                None => match shm.services(key, "publisher census") {
                    Ok(services) => self.opened.entry(key.clone()).or_insert(services),
                    Err(_) => continue,
                },
            };
            let nodes = shm.other_publisher_nodes(services);
            if nodes.len() > *own {
                suspects.push((key, *own, nodes));
            }
        }
        let Some((first, _, _)) = suspects.first() else {
            return Vec::new();
        };
        // One listing of the host's nodes for all of them.
        let all: BTreeSet<UniqueNodeId> = suspects.iter().flat_map(|(_, _, n)| n.clone()).collect();
        let Ok(alive) = shm.alive_nodes(first, &all) else {
            return Vec::new();
        };
        let mut crowded = Vec::new();
        for (key, own, nodes) in suspects {
            let others = nodes.intersection(&alive).count();
            if others <= own {
                continue;
            }
            if self.seen.is_empty() {
                warn!(
                    key = key.as_str(),
                    publishers = others,
                    expected = own,
                    "a second mesh publishes {key} on this host's shared memory ({mesh} on both): \
                     its samples would mix with this mesh's. Give each mesh its own \
                     domain (--domain, `domain = ...` in the config, or SOFTMESH_DOMAIN)"
                );
            } else if !self.seen.contains(key) {
                debug!(key = key.as_str(), "the second mesh publishes this key too");
            }
            self.seen.insert(key.clone());
            crowded.push(key.clone());
        }
        crowded
    }

    /// How many keys another mesh was seen on so far.
    pub fn keys_seen(&self) -> u64 {
        self.seen.len() as u64
    }
}
