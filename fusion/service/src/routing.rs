//! Routing as a pure plan: from the liveliness tokens seen, this process's
//! identity and the configured mode, which transport each device's raw
//! samples are taken from, and which agents' bus cycles come over shared
//! memory. No I/O: [`crate::ingest::IngestRouter`] carries the plan out.
//!
//! Rules:
//! - a token of this process itself (same host and node: the fusion
//!   process announces its own output devices) never counts as an agent;
//! - with `ingest = "auto"`, a device comes over iceoryx2 only when an
//!   agent on this host serves it and shared memory is open; a device whose
//!   agents are all on other hosts comes over Zenoh;
//! - bus cycles come over iceoryx2 only from agents on this host.

use std::collections::BTreeSet;

use softmesh_schema::keys::AliveToken;

use crate::config::IngestTransport;
use crate::ingest::Route;

/// Who this process is on the site.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Identity {
    pub host: String,
    pub node: String,
}

impl Identity {
    fn is_self(&self, token: &AliveToken) -> bool {
        token.host == self.host && token.node == self.node
    }

    /// The token is of another process on this host.
    fn is_co_located_agent(&self, token: &AliveToken) -> bool {
        token.host == self.host && !self.is_self(token)
    }
}

/// Devices served by an agent on this host (this process excluded).
pub fn co_located_devices(tokens: &[AliveToken], me: &Identity) -> BTreeSet<String> {
    tokens
        .iter()
        .filter(|t| me.is_co_located_agent(t))
        .map(|t| t.device.clone())
        .collect()
}

/// The route wanted for `device`.
pub fn device_route(
    mode: IngestTransport,
    shm_open: bool,
    device: &str,
    co_located: &BTreeSet<String>,
) -> Route {
    match mode {
        IngestTransport::Zenoh => Route::Zenoh,
        IngestTransport::Iceoryx2 => Route::Iceoryx2,
        IngestTransport::Auto if shm_open && co_located.contains(device) => Route::Iceoryx2,
        IngestTransport::Auto => Route::Zenoh,
    }
}

/// Agent nodes on this host whose bus cycles are taken over iceoryx2: they
/// serve a device for which `on_shm` holds.
pub fn shm_bus_nodes(
    tokens: &[AliveToken],
    me: &Identity,
    on_shm: impl Fn(&str) -> bool,
) -> BTreeSet<String> {
    tokens
        .iter()
        .filter(|t| me.is_co_located_agent(t) && on_shm(&t.device))
        .map(|t| t.node.clone())
        .collect()
}

/// Of the agent nodes whose bus cycles are taken over iceoryx2
/// (`subscribed`), those whose Zenoh copies need not be taken in: no device
/// they serve is taken over Zenoh (`on_zenoh`; a device whose route is being
/// switched still is). A copy of theirs would only be decoded and dropped.
pub fn zenoh_bus_copies_unneeded(
    tokens: &[AliveToken],
    subscribed: &BTreeSet<String>,
    on_zenoh: impl Fn(&str) -> bool,
) -> BTreeSet<String> {
    subscribed
        .iter()
        .filter(|node| {
            !tokens
                .iter()
                .any(|t| &t.node == *node && on_zenoh(&t.device))
        })
        .cloned()
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn token(host: &str, node: &str, device: &str) -> AliveToken {
        AliveToken {
            site: "lab".into(),
            host: host.into(),
            node: node.into(),
            device: device.into(),
            tag: None,
        }
    }

    fn me() -> Identity {
        Identity {
            host: "fusion-pc".into(),
            node: "fusion".into(),
        }
    }

    #[test]
    fn the_fusion_process_own_tokens_never_make_a_device_co_located() {
        // The fusion process announces the devices it fuses; the agent of
        // j1 runs on another host.
        let tokens = [
            token("fusion-pc", "fusion", "j1"),
            token("robot-pc", "edge", "j1"),
        ];
        let local = co_located_devices(&tokens, &me());
        assert!(local.is_empty(), "{local:?}");
        assert_eq!(
            device_route(IngestTransport::Auto, true, "j1", &local),
            Route::Zenoh
        );
    }

    #[test]
    fn a_co_located_agent_routes_its_devices_over_shared_memory_when_open() {
        let tokens = [
            token("fusion-pc", "fusion", "j1"),
            token("fusion-pc", "fusion", "j2"),
            token("fusion-pc", "edge-a", "j1"),
            token("robot-pc", "edge-b", "j2"),
        ];
        let local = co_located_devices(&tokens, &me());
        assert_eq!(local.into_iter().collect::<Vec<_>>(), ["j1"]);
        let local = co_located_devices(&tokens, &me());
        let route = |device, shm| device_route(IngestTransport::Auto, shm, device, &local);
        assert_eq!(route("j1", true), Route::Iceoryx2);
        assert_eq!(route("j1", false), Route::Zenoh, "shared memory not open");
        assert_eq!(route("j2", true), Route::Zenoh);
        assert_eq!(
            device_route(IngestTransport::Zenoh, true, "j1", &local),
            Route::Zenoh
        );
        assert_eq!(
            device_route(IngestTransport::Iceoryx2, false, "j2", &local),
            Route::Iceoryx2,
            "a forced mode is obeyed"
        );
    }

    #[test]
    fn bus_cycles_come_over_shared_memory_only_from_agents_on_this_host() {
        let tokens = [
            token("fusion-pc", "fusion", "j1"),
            token("fusion-pc", "edge-a", "j1"),
            token("robot-pc", "edge-b", "j1"),
            token("fusion-pc", "edge-c", "j9"),
        ];
        let nodes = shm_bus_nodes(&tokens, &me(), |d| d == "j1");
        assert_eq!(nodes.into_iter().collect::<Vec<_>>(), ["edge-a"]);
    }

    #[test]
    fn zenoh_copies_of_bus_cycles_are_unneeded_only_when_no_device_of_the_node_is_on_zenoh() {
        let tokens = [
            token("fusion-pc", "edge-a", "j1"),
            token("fusion-pc", "edge-a", "j2"),
            token("fusion-pc", "edge-b", "j3"),
            token("fusion-pc", "edge-c", "j4"),
        ];
        let subscribed: BTreeSet<String> = ["edge-a", "edge-b"].map(String::from).into();
        // j2 is still (or again) taken over Zenoh; edge-c's cycles are not
        // subscribed over iceoryx2 at all.
        let unneeded = zenoh_bus_copies_unneeded(&tokens, &subscribed, |d| d == "j2" || d == "j4");
        assert_eq!(unneeded.into_iter().collect::<Vec<_>>(), ["edge-b"]);
    }
}
