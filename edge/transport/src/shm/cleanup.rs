//! Removing what dead iceoryx2 participants left behind.
//!
//! A process killed while it used shared memory leaves its node, its
//! ports in every service it used and its data segments. iceoryx2 can
//! tell a dead node from a live one (the node's monitor) and remove all
//! of that ([`Node::list`], [`NodeState::Dead`],
//! `DeadNodeView::try_remove_stale_resources`). A process killed while it
//! was *creating* a service leaves a service that never finishes being
//! created: everyone opening it waits iceoryx2's creation timeout and
//! fails with `HangsInCreation`, forever. That one is removed by name.

use std::sync::atomic::{AtomicU64, Ordering};

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use iceoryx2::service::service_hash::ServiceHash;
use tracing::{debug, info, warn};

use super::Ipc;

/// What the shared-memory transport has cleaned up and failed at so far.
#[derive(Debug, Default)]
pub(crate) struct Counters {
    dead_nodes_removed: AtomicU64,
    dead_nodes_failed: AtomicU64,
    stuck_services_removed: AtomicU64,
    service_retries: AtomicU64,
    service_failures: AtomicU64,
    foreign_samples: AtomicU64,
}

/// A snapshot of [`Counters`], for health reports and tests.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ShmStats {
    /// Dead nodes whose stale resources were removed.
    pub dead_nodes_removed: u64,
    /// Dead nodes whose resources could not be removed (permissions, a
    /// node of another iceoryx2 version…).
    pub dead_nodes_failed: u64,
    /// Services stuck in creation (their creator died) removed by name.
    pub stuck_services_removed: u64,
    /// Services that failed to open once and were tried again after cleanup.
    pub service_retries: u64,
    /// Services that failed again after cleanup: their port was not made.
    pub service_failures: u64,
    /// Samples a subscription dropped because another publisher than the
    /// one it follows sent them while that one was still sending (a second
    /// mesh on the same names, until it is routed over Zenoh).
    pub foreign_samples: u64,
}

impl Counters {
    pub(crate) fn snapshot(&self) -> ShmStats {
        let get = |c: &AtomicU64| c.load(Ordering::Relaxed);
        ShmStats {
            dead_nodes_removed: get(&self.dead_nodes_removed),
            dead_nodes_failed: get(&self.dead_nodes_failed),
            stuck_services_removed: get(&self.stuck_services_removed),
            service_retries: get(&self.service_retries),
            service_failures: get(&self.service_failures),
            foreign_samples: get(&self.foreign_samples),
        }
    }

    pub(crate) fn retried(&self) {
        self.service_retries.fetch_add(1, Ordering::Relaxed);
    }

    pub(crate) fn dropped_foreign(&self) {
        self.foreign_samples.fetch_add(1, Ordering::Relaxed);
    }

    pub(crate) fn failed(&self) {
        self.service_failures.fetch_add(1, Ordering::Relaxed);
    }
}

/// Removes the stale resources of every dead node on this host, logging
/// each one; returns how many were removed.
pub(crate) fn remove_dead_nodes(config: &Config, counters: &Counters) -> u64 {
    let (mut removed, mut failed) = (0, 0);
    let listed = Node::<Ipc>::list(config, |state| {
        if let NodeState::Dead(dead) = state {
            let (id, who) = (format!("{:?}", dead.id()), describe(dead.details()));
            match dead.try_remove_stale_resources() {
                Ok(()) => {
                    removed += 1;
                    counters.dead_nodes_removed.fetch_add(1, Ordering::Relaxed);
                    info!(node = %id, owner = %who, "iceoryx2: removed the stale resources of a dead node");
                }
                // Someone else is at it or was first: nothing stale is ours to report.
                Err(
                    iceoryx2::node::NodeCleanupFailure::ResourcesAlreadyCleanedUp
                    | iceoryx2::node::NodeCleanupFailure::AnotherInstanceIsCleaningUpTheNode,
                ) => {}
                Err(e) => {
                    failed += 1;
                    counters.dead_nodes_failed.fetch_add(1, Ordering::Relaxed);
                    debug!(node = %id, owner = %who, error = ?e,
                        "iceoryx2: a dead node's stale resources could not be removed");
                }
            }
        }
        CallbackProgression::Continue
    });
    if let Err(e) = listed {
        warn!(error = ?e, "iceoryx2: could not list nodes to look for dead ones");
    }
    if failed > 0 {
        // Often debris iceoryx2 itself cannot read (a node that died while
        // being created); it blocks nothing of softmesh's.
        warn!(
            failed,
            "iceoryx2: dead nodes whose resources could not be removed (RUST_LOG=debug names them)"
        );
    }
    removed
}

/// Removes `name`'s data and wake-up services when they are stuck in
/// creation: the static config file a dead creator left unfinished (its
/// permissions still the while-being-written 0600) is deleted, and the
/// rest of the service by iceoryx2. Safe then: a service is only usable
/// once its creation finished, so no process holds a port on one that
/// never did. iceoryx2's own `force_remove_service` skips such a file (it
/// cannot read it), hence the file is removed by path.
pub(crate) fn remove_stuck_service(node: &Node<Ipc>, name: &ServiceName, counters: &Counters) {
    let config = node.config();
    for pattern in [MessagingPattern::PublishSubscribe, MessagingPattern::Event] {
        let hash = ServiceHash::new::<<Ipc as iceoryx2::service::Service>::ServiceNameHasher>(
            name, pattern,
        );
        let file = std::path::Path::new(&config.global.service_dir().to_string()).join(format!(
            "{}{}{}",
            config.global.prefix,
            hash.as_str(),
            config.global.service.static_config_storage_suffix
        ));
        if !is_unfinished(&file) {
            // SAFETY: as above; only called for a service that iceoryx2
            // reported as hanging in creation after its creation timeout.
            if let Ok(true) = unsafe { node.force_remove_service(name, pattern) } {
                counters
                    .stuck_services_removed
                    .fetch_add(1, Ordering::Relaxed);
                info!(service = %name, ?pattern, "iceoryx2: removed a service stuck in creation");
            }
            continue;
        }
        match std::fs::remove_file(&file) {
            Ok(()) => {
                counters
                    .stuck_services_removed
                    .fetch_add(1, Ordering::Relaxed);
                info!(service = %name, ?pattern, file = %file.display(),
                    "iceoryx2: removed a service its dead creator left half-made");
            }
            Err(e) => warn!(service = %name, ?pattern, file = %file.display(), error = %e,
                "iceoryx2: a service stuck in creation could not be removed"),
        }
    }
}

/// A static service config still being written (or never finished).
fn is_unfinished(file: &std::path::Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    std::fs::metadata(file).is_ok_and(|m| m.permissions().mode() & 0o777 == 0o600)
}

fn describe(details: &Option<iceoryx2::node::NodeDetails>) -> String {
    match details {
        Some(d) => format!("{} ({})", d.executable(), d.name()),
        None => "unknown process".to_owned(),
    }
}
